"""The viewer's panels that explain a model: why it drifts (drift.py) and its KAN graph (kan.py)."""
