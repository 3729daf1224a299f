"""Inside the Chebyshev-KAN layers: each edge's activation and importance (edges.py), their
inspection from a run folder with symbolic fits and pruning (inspection.py), and the per-epoch
snapshots the trainer writes (snapshots.py)."""
