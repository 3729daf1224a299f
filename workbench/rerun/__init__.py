"""Rerun: the recording of runs (recording.py, with its blueprint), the bundled web viewer's process
(web_viewer.py) and the live training stream (live.py). Inside this package ``import rerun`` is the
rerun-sdk (absolute imports)."""
