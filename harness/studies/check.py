"""`sphbench check SCENE`: every variant against the double-precision
oracle on any scene, as a table of deviations: one force evaluation (rho, a)
and the state after a short run (positions, kinetic energy). Both builds
start from the same float state, so the table shows arithmetic, not the
rounding of the fill."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from harness.analysis.compare import drho_floor_of, force_errors, max_position_error
from harness.driver import Driver
from harness.errors import HarnessInputError, check_timeout
from harness.particles import load_particles
from harness.scene import BODY_FORCE, Scene, load_scene


def check_scene(scene_path: Path, binaries: dict[str, Path], variants: tuple[str, ...], steps: int,
                timeout: float = 3600.0) -> pd.DataFrame:
    if steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {steps}")
    check_timeout(timeout)
    driver, oracle_driver = Driver.load(binaries["float"]), Driver.load(binaries["double"])
    scene = load_scene(Path(scene_path), driver.flags)
    variants = variants or driver.registry.names
    driver.registry.check(variants)
    with tempfile.TemporaryDirectory(prefix="sphbench-check-") as folder:
        folder = Path(folder)
        start = folder / "start.npy"
        driver.write_initial_state(scene, start, timeout=timeout)
        oracle = _evaluate(oracle_driver, scene, oracle_driver.registry.oracle.name, start, steps,
                           folder / "oracle", timeout)
        rows = [_compare(variant, _evaluate(driver, scene, variant, start, steps, folder / variant, timeout),
                         oracle, steps) for variant in variants]
    return pd.DataFrame(rows)


def _evaluate(driver: Driver, scene: Scene, variant: str, start: Path, steps: int, prefix: Path,
              timeout: float) -> dict:
    forces, final = prefix.with_suffix(".forces.npy"), prefix.with_suffix(".final.npy")
    command = driver.command(scene, variant, initial_state=start, steps=steps, forces_out=forces, out=final)
    result = driver.run(command, timeout)
    return {"result": result, "forces": np.load(forces), "final": load_particles(final)}


def _compare(variant: str, got: dict, oracle: dict, steps: int) -> dict:
    # The scale of the terms that cancel where the fluid is at rest: |g|, as the run reports it,
    # where gravity acts (harness/analysis/compare.py force_errors).
    run = oracle["result"]
    floor = abs(float(run.get("g") or 0.0)) if BODY_FORCE in (run.get("effects") or []) else 0.0
    errors = force_errors(got["forces"], oracle["forces"], floor, drho_floor_of(run, oracle["final"]))
    oracle_energy = oracle["result"]["kinetic_energy"]
    return {
        "variant": variant,
        "n": got["result"]["n"],
        "rho_rel_error": errors.rho,
        "accel_rel_error": errors.accel,
        "drho_rel_error": errors.drho,
        "forces_within_tolerance": errors.within_tolerance,
        "failures": "; ".join(errors.failures),
        f"position_error_after_{steps}_steps": max_position_error(got["final"], oracle["final"],
                                                                  run.get("periodic") or ()),
        "kinetic_energy_ratio": got["result"]["kinetic_energy"] / oracle_energy if oracle_energy else float("nan"),
        "status": got["result"]["status"],
    }
