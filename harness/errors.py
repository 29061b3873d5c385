"""The harness's own input errors. Every error a user can cause with a bad
scene, option, particle file or results folder is a HarnessInputError (or a
subclass, SceneError, ParticleFileError, StudyError, FitError), and only that
class maps to the CLI's exit status 2; anything else that escapes is a bug
and is reported as one."""

import errno
import math

# What a full or failing disk raises: a write that ran out of room, not the user's input (exit 1).
DISK_ERRORS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO})


class HarnessInputError(Exception):
    """Bad input to the harness itself (unknown variant, empty h list, ...): exit 2."""


class WriteError(OSError):
    """A file or folder the harness could not write, whole (a full disk, a read-only or vanished
    folder): one line and exit 1. Nothing of it is left half-written (harness/files.py). An
    OSError, so that code which handles one handles this too; its errno and strerror are the
    cause's."""

    def __init__(self, message: str, cause: OSError | None = None) -> None:
        super().__init__(message)
        self.message = message
        if cause is not None:
            self.errno, self.strerror, self.filename = cause.errno, cause.strerror, cause.filename

    def __str__(self) -> str:
        return self.message


def write_error(path: object, exc: OSError) -> WriteError:
    """The WriteError for `exc`, raised writing `path`: 'cannot write PATH: REASON'."""
    return WriteError(f"cannot write {path}: {exc.strerror or exc}", exc)


def folder_error(path: object, exc: OSError) -> Exception:
    """The error for an output folder that could not be made or written: a full disk is a
    WriteError (exit 1); anything else is the user's path (missing, read-only, /proc, a file):
    a HarnessInputError (exit 2). Either says 'cannot write to PATH: REASON'."""
    message = f"cannot write to {path}: {exc.strerror or exc}"
    return WriteError(message, exc) if exc.errno in DISK_ERRORS else HarnessInputError(message)


def check_positive(*options: tuple[str, float]) -> None:
    """HarnessInputError naming the first option that is not a finite number > 0."""
    for label, value in options:
        if not (math.isfinite(value) and value > 0):
            raise HarnessInputError(f"{label} must be a number > 0, got {value}")


# The longest --timeout: about 115 days. Python's clocks refuse timeouts near 2^31 s
# ("timeout is too large"), and no run of this harness needs more than hours.
LONGEST_TIMEOUT = 1e7


def check_timeout(value: float) -> None:
    """HarnessInputError unless --timeout is a number of seconds in (0, LONGEST_TIMEOUT]."""
    if not (math.isfinite(value) and 0 < value <= LONGEST_TIMEOUT):
        raise HarnessInputError(f"--timeout must be a number of seconds in (0, {LONGEST_TIMEOUT:g}], got {value:g}")
