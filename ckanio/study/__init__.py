"""Studies of many runs: the method x dataset matrix behind Table 1 (matrix.py), its launchers
(local workers, submitit, Slurm: launch.py), the paired hierarchical bootstrap (stats.py) and the
comparison of methods scored on the same test walks (comparison.py). The top of the core."""
