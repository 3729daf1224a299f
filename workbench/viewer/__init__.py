"""The browser workbench on Viser: `workbench view RUN [RUN ...]`; app.py serves it, data.py loads
the runs, session.py builds one tab's GUI, panels/ the drift and KAN panels."""
