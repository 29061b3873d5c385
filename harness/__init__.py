"""sphbench harness: build, run, sweep and fit the C SPH variants."""
