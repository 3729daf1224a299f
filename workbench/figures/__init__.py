"""Plotly figures and the fixed model colours shared by the viewer, the reports and the recording."""
