"""Errors shared across the harness; the CLI maps each kind to an exit status."""

import math


class HarnessInputError(ValueError):
    """Bad input to the harness itself (unknown variant, empty h list, ...): exit 2."""


def check_positive(*options: tuple[str, float]) -> None:
    """HarnessInputError naming the first option that is not a finite number > 0."""
    for label, value in options:
        if not (math.isfinite(value) and value > 0):
            raise HarnessInputError(f"{label} must be a number > 0, got {value}")
