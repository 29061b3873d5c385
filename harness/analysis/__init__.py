"""The analysis family: what the harness computes from results, reading nothing but them: the
statistics (stats), the scaling fits (fit), the comparisons of positions and forces (compare),
the accuracy metrics and cases (accuracy, cases), the roofline model (roofline), and the
summaries of each study kind (summaries, peer_report). It imports the foundation only."""
