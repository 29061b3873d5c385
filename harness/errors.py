"""The harness's own input errors. Every error a user can cause with a bad
scene, option, particle file or results folder is a HarnessInputError (or a
subclass, SceneError, ParticleFileError, StudyError, FitError), and only that
class maps to the CLI's exit status 2; anything else that escapes is a bug
and is reported as one."""

import math


class HarnessInputError(Exception):
    """Bad input to the harness itself (unknown variant, empty h list, ...): exit 2."""


def check_positive(*options: tuple[str, float]) -> None:
    """HarnessInputError naming the first option that is not a finite number > 0."""
    for label, value in options:
        if not (math.isfinite(value) and value > 0):
            raise HarnessInputError(f"{label} must be a number > 0, got {value}")
