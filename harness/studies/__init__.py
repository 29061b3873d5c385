"""The studies family: one module per study kind (sweep, threads, effects, accuracy, peers,
stress, bench, check, run, animate) and what they share (runner: options, set-up and the
plan loop; points: one timed point). They run the driver and write study folders."""
