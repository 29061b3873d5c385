"""Errors shared across the harness; the CLI maps each kind to an exit status."""


class HarnessInputError(ValueError):
    """Bad input to the harness itself (unknown variant, empty h list, ...): exit 2."""
