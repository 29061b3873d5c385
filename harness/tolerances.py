"""Tolerances of the cross-variant checks, measured on this code (the tests
in tests/test_physics.py and tests/test_variants.py state how) and shared by
the tests and `sphbench check`."""

# One force evaluation, float variant vs the double naive oracle: max relative
# rho error and max |a - a_oracle| / max |a_oracle|.
RHO_TOLERANCE = 1e-5
ACCEL_TOLERANCE = 1e-4
# wcsph's drho/dt, max |drho - drho_oracle| / max |drho_oracle|. Measured (dam
# break h = 0.05, 0.03, with boundary particles and with walls; elliptical
# drop h = 0.15): 4.3e-4 in float, 6e-16 in double. The density diffusion
# multiplies rho_i - rho_j, hydrostatic differences about 1e-4 of rho that
# float holds to ~6e-8 of rho: a few 1e-4 lost to cancellation.
DRHO_TOLERANCE = 2e-3
# `sphbench check` judges a float variant against the tolerances above or, where the float
# build of the oracle's own algorithm is already beyond one (round-off in a state near rest,
# whose net forces are small differences of large pair terms), against this many times that
# float oracle's error: a variant that computes other sums than the oracle's is still far
# beyond it, float arithmetic's own limit is not.
FLOAT_FLOOR_FACTOR = 2.0
# Max position difference after 50 steps of the dam break, float vs double.
POSITION_TOLERANCE_50_STEPS = 1e-6
