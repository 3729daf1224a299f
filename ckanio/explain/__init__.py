"""Seeing inside runs and models: why a run drifts (drift.py: heading vs scale; motion_context.py;
analysis.py across runs), input attribution (attribution.py, captum), EKSA map statistics
(attention_stats.py), and the Chebyshev-KAN's edges, symbolic fits, pruning and per-epoch
snapshots (kan/). Reads run folders; writes only the files it is asked for."""
