"""Files a person reads: Table 1 (Markdown, CSV, LaTeX, HTML, with intervals), per-run metric
tables for the terminal, and the drift report (HTML + Markdown)."""
