"""`sphbench check SCENE`: every variant against the double-precision
oracle on a scene, as a table of deviations: one force evaluation (rho, a)
and the state after a short run (positions, kinetic energy). Both builds
start from the same float state, so the table shows arithmetic, not the
rounding of the fill.

A scene's own start is often a lattice at rest with few particles, where a
variant that drops some neighbours can still give every particle the
oracle's sums (no pair within h falls where it looks wrong). So each
variant is also checked from states where every direction holds pairs, at
n >= CLOUD_N (docs/harness.md, `check`):

- `cloud`: the scene's fill at that n, each particle moved by up to
  CLOUD_JITTER spacings within the fill's extent and given a random
  velocity (seeded: the same
  cloud every time), its fluid only (the driver adds the boundary
  particles the effects ask for);
- `mid-flight`: the scene at that n after MID_FLIGHT_STEPS steps of the
  registry's recommended variant (a moving, disordered flow);
- `periodic`: the cloud in a box periodic on both axes, without the
  effects a periodic box refuses (walls, boundary particles, gravity),
  where the scene is not periodic already and its fluid fits the box;
- `generalized walls`: the cloud with the scheme's boundary particles and
  generalized walls, where its scheme has them, the scene does not and is
  not periodic.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from harness.analysis.compare import ForceErrors, drho_floor_of, force_errors, max_position_error
from harness.driver import Driver, RunError
from harness.errors import HarnessInputError, check_timeout
from harness.particles import load_particles, save_particles
from harness.scene import BODY_FORCE, Scene, SceneError, load_scene, scene_at_h, validate_geometry, with_effects, with_params

CLOUD_N = 1000
CLOUD_JITTER = 0.3  # of the fill spacing: a pair can come within 0.4 spacings, none coincide
CLOUD_STEP = 0.02  # spacings a particle's random velocity moves it in a step
CLOUD_SEED = 20261225
MID_FLIGHT_STEPS = 200
# What a periodic box refuses (docs/physics.md, "Periodic boxes"), and the walls' effects.
NOT_PERIODIC = ("walls", "boundary_particles", "generalized_walls", BODY_FORCE)
GENERALIZED_WALLS = ("boundary_particles", "generalized_walls")


@dataclass(frozen=True)
class CheckState:
    """One start every variant and the oracle run from: its name, the scene it runs and the
    particle file it starts from."""

    name: str
    scene: Scene
    start: Path


class CheckUnstable(HarnessInputError):
    """The oracle itself went unstable from a state: the state, not a variant, is at fault."""


def check_scene(scene_path: Path, binaries: dict[str, Path], variants: tuple[str, ...], steps: int,
                timeout: float = 3600.0) -> pd.DataFrame:
    """One row per state and variant (docs/harness.md, `check`): its errors against the oracle
    and its verdict, `ok`, `failed` (outside the tolerances, or twice the float build's own
    oracle's error where that is beyond them: ForceErrors.failures_beyond) or `unstable` (its
    run blew up where the oracle's did not), so that a failing variant never stops the table."""
    if steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {steps}")
    check_timeout(timeout)
    driver, oracle_driver = Driver.load(binaries["float"]), Driver.load(binaries["double"])
    scene = load_scene(Path(scene_path), driver.flags)
    variants = variants or driver.registry.names
    driver.registry.check(variants)
    oracle_name = oracle_driver.registry.oracle.name
    rows = []
    with tempfile.TemporaryDirectory(prefix="sphbench-check-") as folder:
        for state in check_states(driver, scene, Path(folder), timeout):
            prefix = Path(folder) / state.name.replace(" ", "_")
            try:
                oracle = _evaluate(oracle_driver, state, oracle_name, steps, prefix.with_name(f"{prefix.name}-oracle"),
                                   timeout)
            except RunError as exc:
                raise CheckUnstable(f"the oracle ({oracle_name}, double) failed from the {state.name} state of "
                                    f"{scene.name}: {exc}") from None
            floor = _float_floor(driver, state, oracle_name, oracle, steps, prefix, timeout)
            for variant in variants:
                try:
                    got = _evaluate(driver, state, variant, steps, prefix.with_name(f"{prefix.name}-{variant}"),
                                    timeout)
                except RunError as exc:
                    rows.append(_unstable(variant, state, exc, steps))
                    continue
                rows.append(_compare(variant, state, got, oracle, steps, floor))
    return pd.DataFrame(rows)


def check_states(driver: Driver, scene: Scene, folder: Path, timeout: float) -> list[CheckState]:
    """The scene's own start and the states at n >= CLOUD_N the module's docstring lists."""
    own = folder / "start.npy"
    driver.write_initial_state(scene, own, timeout=timeout)
    states = [CheckState("start", scene, own)]
    big = _at_least(driver, scene, CLOUD_N, timeout)
    fill = folder / "fill.npy"
    driver.write_initial_state(big, fill, timeout=timeout)
    # One step of the scene gives its n, its step (a CFL scheme's own) and its speed of sound.
    first = driver.run(driver.command(big, driver.registry.recommended.name, initial_state=fill, steps=1), timeout)
    cloud = _cloud(big, fill, folder / "cloud.npy", first)
    states.append(CheckState("cloud", big, cloud))
    flown = folder / "mid_flight.npy"
    driver.run(driver.command(big, driver.registry.recommended.name, initial_state=fill, steps=MID_FLIGHT_STEPS,
                              out=flown), timeout)
    states.append(CheckState("mid-flight", big, flown))
    periodic = _periodic(big, first)
    if periodic is not None:
        states.append(CheckState("periodic", periodic, cloud))
    walls = _generalized_walls(driver, big)
    if walls is not None:
        states.append(CheckState("generalized walls", walls, cloud))
    return states


def _at_least(driver: Driver, scene: Scene, count: int, timeout: float) -> Scene:
    """The scene at an h whose fill holds at least `count` particles (the scene itself where it
    does), n growing like 1/h^2."""
    n = driver.particle_count(scene, timeout)
    h = float(scene.params["h"])
    while n < count:
        h *= 0.95 * math.sqrt(n / count) if n else 0.5
        scene = scene_at_h(scene, h)
        n = driver.particle_count(scene, timeout)
    return scene


def _cloud(scene: Scene, fill: Path, path: Path, first: dict) -> Path:
    """The fill's fluid with every particle moved by up to CLOUD_JITTER spacings (kept within
    the fill's own extent) and given a random velocity that moves it CLOUD_STEP spacings a step
    of the scene's first (`first`, its JSON line), seeded; the driver adds the boundary
    particles a scene's effects ask for."""
    particles = load_particles(fill)
    particles = particles[particles["id"] < int(first["n"])]
    rng = np.random.default_rng(CLOUD_SEED)
    spacing = scene.spacing
    for axis in ("x", "y"):
        low, high = float(particles[axis].min()), float(particles[axis].max())
        moved = particles[axis] + rng.uniform(-CLOUD_JITTER, CLOUD_JITTER, len(particles)) * spacing
        particles[axis] = np.clip(moved, low, high)
    step = float(first.get("dt_min") or first["dt"])
    if not step > 0:
        raise HarnessInputError(f"{scene.name}: its first step reports dt = {step:g}: no velocity scale for the cloud")
    speed = CLOUD_STEP * spacing / step
    particles["vx"] = rng.normal(0.0, speed, len(particles))
    particles["vy"] = rng.normal(0.0, speed, len(particles))
    save_particles(path, particles)
    return path


def _periodic(scene: Scene, first: dict) -> Scene | None:
    """The scene in a box periodic on both axes, less what such a box refuses, with the speed of
    sound of its first step (a default from gravity would be 0 without it); None where the
    scene is periodic already, no effect is left, or its fluid does not fit the unit box."""
    effects = [effect for effect in scene.effects if effect not in NOT_PERIODIC]
    if scene.periodic or not effects:
        return None
    try:
        periodic = dataclasses.replace(with_effects(scene, effects), periodic=("x", "y"))
        if "c0" in periodic.params and first.get("c0"):
            periodic = with_params(periodic, c0=float(first["c0"]))
        validate_geometry(periodic)
    except SceneError:
        return None
    return periodic


def _generalized_walls(driver: Driver, scene: Scene) -> Scene | None:
    """The scene with its scheme's boundary particles and generalized walls, where the scheme
    has them, the scene has not both and is not periodic, and its fluid fits the box; None
    otherwise."""
    row = driver.flags.scheme(scene.scheme)
    if scene.periodic or not all(effect in row.effects for effect in GENERALIZED_WALLS) or all(
            effect in scene.effects for effect in GENERALIZED_WALLS):
        return None
    effects = [effect for effect in scene.effects if effect != "walls"]
    try:
        return with_effects(scene, [*effects, *(effect for effect in GENERALIZED_WALLS if effect not in effects)])
    except SceneError:
        return None


def _evaluate(driver: Driver, state: CheckState, variant: str, steps: int, prefix: Path, timeout: float) -> dict:
    forces, final = prefix.with_suffix(".forces.npy"), prefix.with_suffix(".final.npy")
    command = driver.command(state.scene, variant, initial_state=state.start, steps=steps, forces_out=forces,
                             out=final)
    result = driver.run(command, timeout)
    return {"result": result, "forces": np.load(forces), "final": load_particles(final)}


def _errors(got: dict, oracle: dict) -> ForceErrors:
    # The scale of the terms that cancel where the fluid is at rest: |g|, as the run reports it,
    # where gravity acts (harness/analysis/compare.py force_errors).
    run = oracle["result"]
    floor = abs(float(run.get("g") or 0.0)) if BODY_FORCE in (run.get("effects") or []) else 0.0
    return force_errors(got["forces"], oracle["forces"], floor, drho_floor_of(run, oracle["final"]))


def _float_floor(driver: Driver, state: CheckState, oracle_name: str, oracle: dict, steps: int, prefix: Path,
                 timeout: float) -> ForceErrors | None:
    """The float build's oracle against the double one from the state: float arithmetic's own
    error there (ForceErrors.failures_beyond); None where that run fails (each variant's row
    then says how it fares against the tolerances alone)."""
    try:
        return _errors(_evaluate(driver, state, oracle_name, steps, prefix.with_name(f"{prefix.name}-float"),
                                 timeout), oracle)
    except RunError:
        return None


def _compare(variant: str, state: CheckState, got: dict, oracle: dict, steps: int,
             floor: ForceErrors | None) -> dict:
    run = oracle["result"]
    errors = _errors(got, oracle)
    failures = errors.failures_beyond(floor)
    oracle_energy = oracle["result"]["kinetic_energy"]
    return {
        "state": state.name,
        "variant": variant,
        "n": got["result"]["n"],
        "rho_rel_error": errors.rho,
        "accel_rel_error": errors.accel,
        "drho_rel_error": errors.drho,
        "forces_within_tolerance": not failures,
        "failures": "; ".join(failures),
        f"position_error_after_{steps}_steps": max_position_error(got["final"], oracle["final"],
                                                                  run.get("periodic") or ()),
        "kinetic_energy_ratio": got["result"]["kinetic_energy"] / oracle_energy if oracle_energy else float("nan"),
        "status": got["result"]["status"],
        "verdict": "ok" if not failures else "failed",
    }


def _unstable(variant: str, state: CheckState, error: RunError, steps: int) -> dict:
    """The row of a variant whose run failed where the oracle's did not: its status, step and
    particle, or the driver's message."""
    result = error.result or {}
    if error.unstable:
        reason = (f"run unstable: status {result.get('status')!r} at step {result.get('failed_step')}, particle "
                  f"{result.get('failed_particle')}")
    else:
        reason = str(error).splitlines()[0]
    nan = float("nan")
    return {"state": state.name, "variant": variant, "n": result.get("n"), "rho_rel_error": nan,
            "accel_rel_error": nan, "drho_rel_error": nan, "forces_within_tolerance": False, "failures": reason,
            f"position_error_after_{steps}_steps": nan, "kinetic_energy_ratio": nan,
            "status": result.get("status", "error"), "verdict": "unstable"}
