"""`sphbench run`: one scene in one driver process, stored with its provenance.

A run folder holds `run.json` (the driver's JSON line under "result", plus the
scene file, the exact command, commit, host, CPU and date) and `final.npy`
(the final state, written by the driver).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.build import REPO_ROOT
from harness.driver import Driver, RunError
from harness.errors import HarnessInputError, folder_error
from harness.files import prepare_folder, remove_empty, write_text_atomically
from harness.provenance import provenance, utc_now
from harness.scene import load_scene


@dataclass(frozen=True)
class RunRecord:
    """Where a run was stored and what run.json holds."""

    directory: Path
    record: dict[str, Any]

    @property
    def ok(self) -> bool:
        return self.record["result"].get("status") == "ok"


def run_scene(
    scene_path: Path,
    binary: Path,
    variant: str | None = None,
    steps: int | None = None,
    threads: int = 1,
    out_dir: Path | None = None,
    results_dir: Path = REPO_ROOT / "results",
    timeout: float = 3600.0,
    repo_root: Path = REPO_ROOT,
) -> RunRecord:
    """Run a scene once and store run.json + final.npy.

    An unstable run (NaN, escape) is still a result: its run.json is written and
    the record says so. Any other failure (the driver's, a full disk writing
    run.json) leaves nothing of this run: not its initial.npy, not its final.npy,
    not the folder it made; and raises.
    """
    driver = Driver.load(binary)
    scene = load_scene(Path(scene_path), driver.flags)
    if steps is not None and steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {steps}")
    if threads < 1:
        raise HarnessInputError(f"--threads must be >= 1, got {threads}")
    variant = variant or str(driver.flags.by_key("variant").default_value)
    driver.registry.check([variant])
    directory, made = _prepare_directory(out_dir, Path(results_dir), scene.name, variant)
    final = directory / "final.npy"
    # What this run writes, removed unless run.json joins it (initial.npy before the driver
    # makes it: a full disk can stop the velocities' second write).
    written: list[Path] = [directory / "initial.npy"] if scene.has_velocity else []
    try:
        initial = driver.initial_state(scene, directory, timeout)
        command = driver.command(scene, variant, initial, steps=steps, threads=threads, out=final)
        meta = provenance(repo_root)
        started = time.monotonic()
        try:
            result = driver.run(command, timeout)
            # The new final.npy replaced any earlier run's: that run's run.json goes with it
            # should this run's not be written.
            written += [final, directory / "run.json"]
        except RunError as exc:
            if not exc.unstable:
                raise
            result = exc.result
            # An unstable run writes no final state: one left by an earlier run in this folder
            # would stand beside a run.json that is not its own.
            final.unlink(missing_ok=True)
        record = {
            "scene": scene.name,
            "scene_file": str(scene_path),
            "command": command,
            "wall_seconds": time.monotonic() - started,
            **meta,
            "result": result,
        }
        write_text_atomically(directory / "run.json", json.dumps(record, indent=2) + "\n")
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        remove_empty(made)
        raise
    return RunRecord(directory, record)


def summarise(run: RunRecord) -> str:
    """A few human lines about a stored run."""
    result = run.record["result"]
    lines = [
        f"{run.record['scene']} / {result.get('variant')} ({result.get('precision')}, "
        f"{result.get('threads')} thread(s)): n = {result.get('n')}, {result.get('steps')} steps, "
        f"{_number(result.get('seconds'))} s = {_number(result.get('ns_per_particle_step'))} ns per particle-step",
        f"  status {result.get('status')}"
        + ("" if run.ok else f" at step {result.get('failed_step')}, particle {result.get('failed_particle')}"),
        f"  kinetic {_number(result.get('kinetic_energy'))}, potential {_number(result.get('potential_energy'))}, "
        f"momentum {_vector(result.get('momentum'))}, max |rho - rho0|/rho0 "
        f"{_number(result.get('max_abs_density_deviation'))}",
        f"  stored in {run.directory}",
    ]
    return "\n".join(lines)


def _prepare_directory(out_dir: Path | None, results_dir: Path, scene: str, variant: str) -> tuple[Path, list[Path]]:
    """The run folder, and the folders this call made (it among them unless --out-dir existed),
    for remove_empty should the run fail."""
    if out_dir is not None:
        return Path(out_dir), prepare_folder(Path(out_dir))
    runs = results_dir / "runs"
    made = prepare_folder(runs)
    stamp = utc_now().strftime("%Y%m%dT%H%M%SZ")
    # Two runs in the same second get -2, -3, ...; mkdir without exist_ok
    # makes the claim atomic even between concurrent harness processes.
    for attempt in range(1, 1000):
        suffix = "" if attempt == 1 else f"-{attempt}"
        directory = runs / f"{scene}-{variant}-{stamp}{suffix}"
        try:
            directory.mkdir()
            return directory, [*made, directory]
        except FileExistsError:
            continue
        except OSError as exc:
            remove_empty(made)
            raise folder_error(directory, exc) from exc
    raise HarnessInputError(f"too many runs named {scene}-{variant}-{stamp} in {runs}")


def _number(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def _vector(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_number(v) for v in value) + "]"
    return str(value)
