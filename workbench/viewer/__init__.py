"""The browser workbench on Viser: `workbench view RUN [RUN ...]`."""
