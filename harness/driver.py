"""Running bin/sph: its command lines, built from its own flag table; its
variant registry; one run as a subprocess and its one JSON line."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import HarnessInputError
from harness.flags import FlagTable, FlagTableError
from harness.particles import load_particles, save_particles
from harness.registry import Registry, RegistryError
from harness.scene import Scene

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


@dataclass(frozen=True)
class Driver:
    """One driver binary and what it says about itself (its flags and variants)."""

    binary: Path
    flags: FlagTable
    registry: Registry

    @classmethod
    def load(cls, binary: Path, timeout: float = 60.0) -> Driver:
        """Ask the binary for its flag table and registry; HarnessInputError for a path that is a
        folder or a file that cannot be executed (the user's --binary)."""
        path = Path(binary)
        if path.is_dir() or (path.exists() and not os.access(path, os.X_OK)):
            raise HarnessInputError(f"{binary}: not an executable file (a driver is bin/sph or bin/sph-double, "
                                    "which `make` builds)")
        try:
            flags = FlagTable.from_json(_query(binary, ["--list-flags"], timeout))
            registry = Registry.from_json(_query(binary, ["--list-variants", "--json"], timeout))
        except (FlagTableError, RegistryError) as exc:
            raise RunError(f"{binary}: {exc} (rebuild it with `make`)", None, None, "") from None
        return cls(Path(binary), flags, registry)

    def command(self, scene: Scene, variant: str, initial_state: Path | None = None,
                **options: Any) -> list[str]:
        """The command line that runs `scene` with `variant`.

        Every flag with a scene key gets the scene's value, passed explicitly so
        that the command alone reproduces the run; `initial_state` replaces the
        scene's fluid regions (--in); `options` are flags by key (`steps=5`,
        `threads=2`, `init_only=True`, `out=path`) and override the scene's,
        except where they are None (not given); a number of steps replaces the
        scene's run length, its `time` included.

        A scene whose regions set initial velocities needs `initial_state`
        (Driver.initial_state writes it), as the driver fills at rest.
        """
        if scene.has_velocity and initial_state is None and not options.get("init_only"):
            raise HarnessInputError(
                f"scene {scene.name} sets initial velocities: run it from the initial state "
                "that Driver.initial_state writes")
        values: dict[str, Any] = {}
        for flag in self.flags:
            if flag.scene_key is not None:
                values[flag.key] = scene.value_for(flag)
        if initial_state is not None:
            for flag in self.flags.scene_flags("fluid"):
                values.pop(flag.key)
            values["in"] = initial_state
        if options.get("steps") is not None:
            values.pop("time", None)
        values.update({key: value for key, value in options.items() if value is not None}, variant=variant)
        command = [str(self.binary)]
        for key, value in values.items():
            flag = self.flags.by_key(key)
            if flag.kind in ("box", "circle"):
                for region in value:
                    command += [flag.name, flag.text(region)]
            else:
                command += self.flags.arguments(**{key: value})
        return command

    def run(self, command: Sequence[str], timeout: float, env: Mapping[str, str] | None = None) -> dict[str, Any]:
        return run_driver(command, timeout, env)

    def write_initial_state(self, scene: Scene, path: Path, timeout: float = 600.0) -> dict[str, Any]:
        """Have the driver fill the scene's regions and set the mass and densities, writing
        `path`, with the scene's initial velocities where it sets them.

        Returns the driver's JSON line (n, mass, ...). The driver fills, so Python and
        C never disagree on which grid points a region holds; the registry's setup
        variant computes the densities (an O(n^2) one would be slow at large n).
        """
        command = self.command(scene, self.registry.setup.name, init_only=True, out=path)
        result = run_driver(command, timeout)
        pressure = scene.has_pressure and self.flags.scheme(scene.scheme).pressure_from_density
        if scene.has_velocity or pressure or scene.has_perturbation:
            particles = load_particles(path)
            x, y = particles["x"].astype(np.float64), particles["y"].astype(np.float64)
            if scene.has_perturbation:
                # Moved first: the velocity and pressure are the field's at the particle.
                x, y = scene.perturbed_positions(x, y)
                particles["x"], particles["y"] = x, y
            particles["vx"], particles["vy"] = scene.initial_velocity(x, y)
            if pressure:
                # The scheme reads p = c0^2 (rho - rho0) from the file (its row's trait).
                rho0, c0 = float(scene.params["rho0"]), float(scene.params["c0"])
                particles["rho"] = rho0 + scene.initial_pressure(x, y) / (c0 * c0)
            save_particles(path, particles)
        return result

    def initial_state(self, scene: Scene, directory: Path, timeout: float = 600.0) -> Path | None:
        """The initial state a run of `scene` needs written, in `directory`: for a scene
        with initial velocities or a perturbed fill `initial.npy` (written here), otherwise
        None (the driver fills the regions itself)."""
        if not (scene.has_velocity or scene.has_pressure or scene.has_perturbation):
            return None
        path = Path(directory) / "initial.npy"
        self.write_initial_state(scene, path, timeout)
        return path

    def particle_count(self, scene: Scene, timeout: float = 600.0) -> int:
        """n of the scene's fill, from an --init-only run that writes nothing."""
        return int(run_driver(self.command(scene, self.registry.setup.name, init_only=True), timeout)["n"])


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
    except OSError as exc:
        raise RunError(f"cannot run {command[0]}: {exc.strerror or exc}", None, None, "") from None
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


def openmp_environment(threads: int) -> dict[str, str]:
    """Threads set explicitly and pinned, one per core, packed: every run alike."""
    return {"OMP_NUM_THREADS": str(threads), "OMP_PROC_BIND": "close", "OMP_PLACES": "cores"}


def _query(binary: Path, arguments: list[str], timeout: float) -> Any:
    """The JSON a driver prints for an information flag."""
    command = [str(binary), *arguments]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)
    except FileNotFoundError:
        raise RunError(f"driver not found: {binary} (build it with `make`)", None, None, "") from None
    except OSError as exc:
        raise RunError(f"cannot run {binary}: {exc.strerror or exc}", None, None, "") from None
    except subprocess.TimeoutExpired:
        raise RunError(f"{' '.join(command)} timed out after {timeout:g} s", None, None, "") from None
    if done.returncode != 0:
        raise RunError(f"{' '.join(command)} failed: {_last_line(done.stderr)}", done.returncode, None, done.stderr)
    try:
        return json.loads(done.stdout)
    except json.JSONDecodeError:
        raise RunError(f"{' '.join(command)} printed no JSON: {done.stdout[:200]!r}", 0, None, done.stderr) from None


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
