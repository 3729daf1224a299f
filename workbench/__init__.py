"""The CKANIO workbench: everything a person looks at, built from run folders. The ``workbench``
command line (cli/), Rerun recordings and the live stream (rerun/), the Viser browser workbench
(viewer/), plotly figures and colours (figures/), reports and tables (reports/), and ``RunView``
(run_view.py), a run folder loaded once for all of them. The only place that imports rerun, viser
or plotly."""

__version__ = "0.1.0"
