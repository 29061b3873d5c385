"""Tolerances of the cross-variant checks, measured on this code (the tests
in tests/test_physics.py and tests/test_variants.py state how) and shared by
the tests and `python -m harness check`."""

# One force evaluation, float variant vs the double naive oracle: max relative
# rho error and max |a - a_oracle| / max |a_oracle|.
RHO_TOLERANCE = 1e-5
ACCEL_TOLERANCE = 1e-4
# Max position difference after 50 steps of the dam break, float vs double.
POSITION_TOLERANCE_50_STEPS = 1e-6
