"""Running bin/sph as a subprocess and reading its one JSON line."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from harness.errors import HarnessInputError

# The driver's exit status for a run that went unstable (NaN/Inf or an escape);
# it still prints its JSON line, with status and the failing step and particle.
UNSTABLE_EXIT = 3


class RunError(RuntimeError):
    """The driver failed. `result` holds its JSON line when it printed one."""

    def __init__(self, message: str, returncode: int | None, result: dict[str, Any] | None, stderr: str) -> None:
        super().__init__(message)
        self.returncode = returncode
        self.result = result
        self.stderr = stderr

    @property
    def unstable(self) -> bool:
        """True for a run that was set up fine but blew up (the result is still a measurement)."""
        return self.returncode == UNSTABLE_EXIT and self.result is not None


def run_driver(command: Sequence[str], timeout: float, env: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Run the driver and return its parsed JSON line; RunError on any failure.

    `env` adds to (not replaces) the inherited environment.
    """
    command = [str(part) for part in command]
    full_env = {**os.environ, **env} if env else None
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False, env=full_env)
    except FileNotFoundError:
        raise RunError(f"driver not found: {command[0]} (build it with `make`)", None, None, "") from None
    except subprocess.TimeoutExpired as exc:
        raise RunError(f"driver timed out after {timeout:g} s: {' '.join(command)}", None, None, _text(exc.stderr)) from None
    result = _parse_json_line(done.stdout)
    if done.returncode != 0:
        raise RunError(_failure_message(done, result), done.returncode, result, done.stderr)
    if result is None:
        raise RunError(
            f"driver exited 0 but did not print exactly one JSON line on stdout: {done.stdout[:200]!r}",
            0,
            None,
            done.stderr,
        )
    return result


def list_variants(binary: Path, timeout: float = 60.0) -> dict[str, str]:
    """The variant registry as the driver reports it: name -> description."""
    command = [str(binary), "--list-variants", "--json"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)
    except FileNotFoundError:
        raise RunError(f"driver not found: {binary} (build it with `make`)", None, None, "") from None
    if done.returncode != 0:
        raise RunError(f"{binary} --list-variants failed: {_last_line(done.stderr)}", done.returncode, None, done.stderr)
    return {row["name"]: row["description"] for row in json.loads(done.stdout)["variants"]}


def _parse_json_line(stdout: str) -> dict[str, Any] | None:
    lines = [line for line in stdout.splitlines() if line.strip()]
    if len(lines) != 1:
        return None
    try:
        value = json.loads(lines[0])
    except json.JSONDecodeError:
        return None
    return value if isinstance(value, dict) else None


def _failure_message(done: subprocess.CompletedProcess[str], result: dict[str, Any] | None) -> str:
    if done.returncode == UNSTABLE_EXIT and result is not None:
        return (
            f"run unstable: status {result.get('status')!r} at step {result.get('failed_step')}, "
            f"particle {result.get('failed_particle')}"
        )
    reason = _last_line(done.stderr) or f"exit status {done.returncode}"
    return f"driver failed (exit {done.returncode}): {reason}"


def _last_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1].strip() if lines else ""


def _text(stream: bytes | str | None) -> str:
    if stream is None:
        return ""
    return stream.decode(errors="replace") if isinstance(stream, bytes) else stream


def check_variants(binary: Path, variants: Sequence[str]) -> None:
    """HarnessInputError unless every name is in the driver's registry."""
    known = list_variants(binary)
    unknown = [name for name in variants if name not in known]
    if unknown:
        raise HarnessInputError(
            f"unknown variant {', '.join(map(repr, unknown))} (the driver knows: {', '.join(known) or 'none'})"
        )


def openmp_environment(threads: int) -> dict[str, str]:
    """Threads set explicitly and pinned, one per core, packed: every run alike."""
    return {"OMP_NUM_THREADS": str(threads), "OMP_PROC_BIND": "close", "OMP_PLACES": "cores"}
