"""Scoring: a model's velocities over windows (predict.py), their integration into a trajectory
(integrate.py), the metrics ATE, RTE and PDE in both conventions (metrics.py), and per-sequence
evaluation with the trivial baselines (evaluate.py)."""
