"""`python -m harness check SCENE`: every variant against the double naive
oracle on any scene, as a table of deviations: one force evaluation (rho, a)
and the state after a short run (positions, kinetic energy). Both builds
start from the same float state, so the table shows arithmetic, not the
rounding of the fill."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from harness.driver import check_variants, list_variants, run_driver
from harness.errors import HarnessInputError, check_positive
from harness.particles import load_particles
from harness.scene import Scene, driver_command, load_scene, write_initial_state
from harness.tolerances import ACCEL_TOLERANCE, RHO_TOLERANCE


def check_scene(scene_path: Path, binaries: dict[str, Path], variants: tuple[str, ...], steps: int,
                timeout: float = 3600.0) -> pd.DataFrame:
    if steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {steps}")
    check_positive(("--timeout", timeout))
    scene = load_scene(Path(scene_path))
    variants = variants or tuple(list_variants(binaries["float"]))
    check_variants(binaries["float"], variants)
    with tempfile.TemporaryDirectory(prefix="sphbench-check-") as folder:
        folder = Path(folder)
        start = folder / "start.npy"
        write_initial_state(scene, binaries["float"], start, timeout=timeout,
                            variant="binned" if "binned" in variants else variants[0])
        oracle = _evaluate(scene, binaries["double"], "naive", start, steps, folder / "oracle", timeout)
        rows = []
        for variant in variants:
            got = _evaluate(scene, binaries["float"], variant, start, steps, folder / variant, timeout)
            rows.append(_compare(variant, got, oracle, steps))
    return pd.DataFrame(rows)


def _evaluate(scene: Scene, binary: Path, variant: str, start: Path, steps: int, prefix: Path,
              timeout: float) -> dict:
    forces, final = prefix.with_suffix(".forces.npy"), prefix.with_suffix(".final.npy")
    extra = ["--in", str(start), "--forces-out", str(forces), "--out", str(final)]
    command = _without_regions(driver_command(scene, binary, variant, steps=steps)) + extra
    result = run_driver(command, timeout)
    return {"result": result, "forces": np.load(forces), "final": load_particles(final)}


def _without_regions(command: list[str]) -> list[str]:
    """The scene's command without its fill flags (the state comes from --in)."""
    kept, skip = [], False
    for part in command:
        if skip:
            skip = False
            continue
        if part in ("--box", "--circle"):
            skip = True
            continue
        kept.append(part)
    return kept


def _compare(variant: str, got: dict, oracle: dict, steps: int) -> dict:
    forces, reference = got["forces"], oracle["forces"]
    rho_error = float(np.max(np.abs(forces["rho"] - reference["rho"]) / reference["rho"]))
    accel = np.stack([forces["ax"], forces["ay"]]).astype(float)
    accel_reference = np.stack([reference["ax"], reference["ay"]])
    scale = float(np.max(np.abs(accel_reference)))
    accel_error = float(np.max(np.abs(accel - accel_reference)) / scale) if scale > 0 else float(np.max(np.abs(accel)))
    final, final_reference = got["final"], oracle["final"]
    position_error = float(np.max(np.hypot(final["x"] - final_reference["x"], final["y"] - final_reference["y"])))
    kinetic = got["result"]["kinetic_energy"] / oracle["result"]["kinetic_energy"] if oracle["result"]["kinetic_energy"] else float("nan")
    return {
        "variant": variant,
        "n": got["result"]["n"],
        "rho_rel_error": rho_error,
        "accel_rel_error": accel_error,
        "forces_within_tolerance": rho_error < RHO_TOLERANCE and accel_error < ACCEL_TOLERANCE,
        f"position_error_after_{steps}_steps": position_error,
        "kinetic_energy_ratio": kinetic,
        "status": got["result"]["status"],
    }
