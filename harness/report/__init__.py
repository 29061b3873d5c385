"""The report family: reports/REPORT.md (document) and its plots (plot), from the analysis
family's summaries. It runs nothing."""
