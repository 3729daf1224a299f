"""The CKANIO workbench: the ``workbench`` CLI and everything visual (tables now; Rerun
recordings, the Viser viewer and plotly figures build on the same run folders)."""

__version__ = "0.1.0"
