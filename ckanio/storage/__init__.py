"""On disk: the run folder contract (run_folder.py: config, checkpoints, predictions, metrics),
ownership markers (ckanio writes only into folders it created, and deletes only those), and
atomic writes (a crash leaves the old file or the new one)."""
