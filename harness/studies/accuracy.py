"""`sphbench accuracy`: what accuracy costs in time.

Every configuration runs a case to its physical time in fresh processes, with
repetitions, and becomes rows of `results/accuracy-<UTC time>/runs.csv`: the
knobs, the errors the harness computes from its frames (the case's metrics,
harness/analysis/cases.py), the time to solution (the driver's timed step loop, and the
whole process) and the JSON line's fields. A configuration that blows up is a
row with its status, never a crash of the study. The cases, their
resolutions, knobs and metrics are data in harness/analysis/cases.py; this module only
plans and runs them. Repetitions measure time: the errors are deterministic,
and the report checks that every repetition gave the same.

A case's peers (PySPH 1.0b2's own applications, harness/analysis/cases.py PeerSeries) run
after every repetition of sphbench, once per resolution, when the interpreter
imports PySPH (`make peers`): tools/pysph_accuracy.py runs the application, one
thread, and measures its frames with the case's metrics, the same code; its row
has code `pysph` and the time PySPH's solve took. Without PySPH the study runs
sphbench alone and says so in one line.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.analysis.cases import (BASE, CASE_NAMES, CASES, SPHBENCH, SYMMETRIC, AccuracyCase, PeerSeries, case_named,
                           metric_columns)
from harness.driver import Driver, RunError, openmp_environment
from harness.errors import HarnessInputError
from harness.files import write_npy_atomically, write_text_atomically
from harness.options import names, option
from harness.particles import load_particles
from harness.studies.executor import ExecutorOptions, executor_for
from harness.studies.peers import DEFAULT_PYTHON, PeersUnavailable, check_pysph
from harness.studies.points import flatten_result
from harness.provenance import run_fields, run_stamp
from harness.studies.runner import run_plan, wait_quiet_option
from harness.scene import Scene, load_scene
from harness.analysis.stats import warn_few_repetitions
from harness.study import RUN_COLUMNS, StudyWriter, check_study_output

PYSPH_TOOL = REPO_ROOT / "tools" / "pysph_accuracy.py"
PYSPH_MODES = ("auto", "yes", "no")
ACCURACY_COLUMNS = (*RUN_COLUMNS, "code", "case", "knob", "value", "variant_knob", "sort_every", "time_to_solution",
                    *metric_columns())


@dataclass(frozen=True)
class Configuration:
    """One case at one setting of one knob (the others at the case's base)."""

    case: str
    scene: Scene
    knob: str
    value: str
    precision: str = "float"
    variant: str = SYMMETRIC  # the study's variant, chosen once in harness/analysis/cases.py
    options: dict[str, Any] = field(default_factory=dict)
    picture: str | None = None  # keep frames under this name for the report's pictures (first repetition)
    label: str | None = None  # the rows' scheme column when not the scheme's name (Series.label)


@dataclass(frozen=True)
class PeerRun:
    """A peer's application at one resolution: `cells` across its sphbench series' first
    region, that series' scene (the problem both codes solve) and its h there."""

    case: str
    peer: PeerSeries
    scene: str
    cells: int
    h: float


@dataclass(frozen=True)
class AccuracyPreset:
    """A preset's repetitions; each case's series give their resolutions per preset name."""

    description: str
    repetitions: int


ACCURACY_PRESETS = {
    "quick": AccuracyPreset("4 resolutions per case at small n (dam break up to 50 spacings across the column), "
                            "5 repetitions (about 7 minutes on a 2-core EPYC VM, 8 with PySPH)", 5),
    "full": AccuracyPreset("4 resolutions per case up to 100-104 spacings across the dam-break column, "
                           "5 repetitions (about 50 minutes on a 2-core EPYC VM, 70 with PySPH)", 5),
}


@dataclass(frozen=True, kw_only=True)
class AccuracyConfig(ExecutorOptions):
    binaries: dict[str, Path]
    results_dir: Path = option("--results-dir", "parent of the study folder", default=REPO_ROOT / "results",
                               parse=Path, default_text="results/")
    preset: str = "quick"  # --preset (harness/options.py): ACCURACY_PRESETS' name
    cases: tuple[str, ...] = option("--cases", "comma list of cases", default=CASE_NAMES, parse=names,
                                    default_text=f"all of {', '.join(CASE_NAMES)}")
    repetitions: int | None = option("--repetitions", "fresh processes per configuration", default=None, parse=int,
                                     default_text="the preset's")
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="accuracy")
    timeout: float = option("--timeout", "seconds per driver run", default=3600.0, parse=float)
    # PYSPH_MODES: run the peers when `python` imports PySPH, always (else fail), never
    pysph: str = option("--pysph", "run PySPH's own applications beside the cases that have them: auto (when "
                        "--python imports PySPH, `make peers`), yes (fail without it) or no (never)", default="auto",
                        choices=PYSPH_MODES)
    python: Path = option("--python", "interpreter that imports PySPH", default=DEFAULT_PYTHON, parse=Path,
                          default_text=".venv/bin/python")
    wait_quiet: float = wait_quiet_option()
    repo_root: Path = REPO_ROOT

    def settings(self) -> dict[str, Any]:
        return {"preset": self.preset, "cases": list(self.cases), "repetitions": self.repetitions,
                "name": self.name, "timeout": self.timeout, "pysph": self.pysph, "wait_quiet": self.wait_quiet,
                **self.executor_settings()}


def plan_case(case: AccuracyCase, preset: str, load: Callable[[str], Scene]) -> list[Configuration]:
    """A case's configurations: each series along h (value: its h), then each variation
    off its series' base resolution."""
    configurations: list[Configuration] = []
    bases: list[Scene] = []
    for series in case.series:
        scene = load(series.scene)
        cells = series.cells[preset]
        bases.append(series.at(scene, cells[BASE]))
        if not series.along_h:
            continue
        for index, count in enumerate(cells):
            at = series.at(scene, count)
            configurations.append(Configuration(case.name, at, "h", f"{at.params['h']:g}",
                                                picture=series.picture if index == BASE else None,
                                                label=series.label))
    for variation in case.variations:
        configurations.append(Configuration(case.name, variation.change(bases[variation.series]), variation.knob,
                                            variation.value, precision=variation.precision,
                                            variant=variation.variant, options=dict(variation.options)))
    return configurations


def plan_peers(case: AccuracyCase, preset: str, load: Callable[[str], Scene]) -> list[PeerRun]:
    """A case's peer runs: each peer at every resolution of its sphbench series up to its most_cells."""
    runs = []
    for peer in case.peers:
        series = case.series[peer.series]
        scene = load(series.scene)
        runs += [PeerRun(case.name, peer, series.scene, cells, series.h(scene, cells)) for cells in series.cells[preset]
                 if peer.most_cells is None or cells <= peer.most_cells]
    return runs


def plan_configurations(driver: Driver, preset: str, cases: tuple[str, ...],
                        scenes_dir: Path = REPO_ROOT / "scenes") -> list[Configuration]:
    """Every configuration of the preset, case by case."""
    def load(name: str) -> Scene:
        return load_scene(scenes_dir / f"{name}.toml", driver.flags)

    return [configuration for case in CASES if case.name in cases for configuration in plan_case(case, preset, load)]


def plan_peer_runs(driver: Driver, preset: str, cases: tuple[str, ...],
                   scenes_dir: Path = REPO_ROOT / "scenes") -> list[PeerRun]:
    """Every peer run of the preset, case by case."""
    def load(name: str) -> Scene:
        return load_scene(scenes_dir / f"{name}.toml", driver.flags)

    return [run for case in CASES if case.name in cases for run in plan_peers(case, preset, load)]


def pysph_version(config: AccuracyConfig) -> str | None:
    """PySPH's version when the study runs its peers, else None (having said why, in auto)."""
    if config.pysph not in PYSPH_MODES:
        raise HarnessInputError(f"--pysph must be one of {', '.join(PYSPH_MODES)}, got {config.pysph!r}")
    if config.pysph == "no" or not any(case.peers for case in CASES if case.name in config.cases):
        return None
    try:
        return check_pysph(config.python)
    except PeersUnavailable as exc:
        if config.pysph == "yes":
            raise
        print(f"note: {exc}; the accuracy study runs sphbench alone", file=sys.stderr)
        return None


def run_accuracy_study(config: AccuracyConfig, progress: bool = True) -> tuple[Path, pd.DataFrame, bool]:
    """Run every configuration into a new study folder; returns (folder, rows, interrupted)."""
    if config.preset not in ACCURACY_PRESETS:
        raise HarnessInputError(f"unknown preset {config.preset!r} (known: {', '.join(ACCURACY_PRESETS)})")
    unknown = [case for case in config.cases if case not in CASE_NAMES]
    if unknown or not config.cases:
        raise HarnessInputError(f"unknown or no cases {unknown or []!r} (known: {', '.join(CASE_NAMES)})")
    preset = ACCURACY_PRESETS[config.preset]
    repetitions = preset.repetitions if config.repetitions is None else config.repetitions
    if repetitions < 1:
        raise HarnessInputError(f"--repetitions must be >= 1, got {repetitions}")
    executor = executor_for(config)
    output = check_study_output(config.name, config.results_dir)
    drivers = {precision: Driver.load(binary) for precision, binary in config.binaries.items()}
    configurations = plan_configurations(drivers["float"], config.preset, config.cases)
    version = pysph_version(config)
    peer_runs = plan_peer_runs(drivers["float"], config.preset, config.cases) if version else []
    warn_few_repetitions(repetitions)
    plan: list[tuple[int, Configuration | PeerRun]] = [
        *((repetition, item) for repetition in range(repetitions) for item in configurations),
        *((0, run) for run in peer_runs)]
    writer = StudyWriter(output, "accuracy",
                         {**config.settings(), "repetitions": repetitions, "configurations": len(configurations),
                          "peer_runs": len(peer_runs), "pysph_version": version},
                         config.repo_root, ACCURACY_COLUMNS)

    pictures = writer.folder / "frames"

    def run_one(item: tuple[int, Configuration | PeerRun], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, planned = item
        if isinstance(planned, PeerRun):
            return run_peer(planned, config, bar), None
        keep = pictures if repetition == 0 and planned.picture else None
        return run_configuration(planned, drivers[planned.precision], repetition, config, bar, keep)

    def label(item: tuple[int, Configuration | PeerRun]) -> dict[str, Any]:
        repetition, planned = item
        if isinstance(planned, PeerRun):
            return dict(case=planned.case, code=planned.peer.code, cells=planned.cells)
        return dict(case=planned.case, knob=planned.knob, value=planned.value, repetition=repetition)

    rows, interrupted = run_plan(writer, plan, run_one, label, progress, executor=executor)
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def run_configuration(configuration: Configuration, driver: Driver, repetition: int, config: AccuracyConfig,
                      bar: tqdm | None = None, pictures: Path | None = None) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """One fresh process to the case's physical time; its row with the errors, an unstable run's too.
    With `pictures`, the frames the report draws are kept there (keep_pictures)."""
    scene = configuration.scene
    case = case_named(configuration.case)
    with tempfile.TemporaryDirectory(prefix="sphbench-accuracy-") as folder:
        work = Path(folder)
        initial = driver.initial_state(scene, work, config.timeout)
        frames_path, final_path = work / "frames.npy", work / "final.npy"
        command = driver.command(scene, configuration.variant, initial, time=case.end(scene), frame_count=case.frames,
                                 frames=frames_path, out=final_path, **configuration.options)
        start = run_stamp()  # the date, and how busy the machine was as the run started
        started = time.monotonic()
        try:
            result = driver.run(command, config.timeout, env=openmp_environment(1))
            stamp = run_fields(start)
            frames = load_particles(frames_path)
            # The metrics also read the scheme's equation of state (its row's tait).
            errors = case.metrics(scene, {**result, "tait": driver.flags.scheme(scene.scheme).tait}, frames)
            if pictures is not None and configuration.picture and case.picture is not None:
                keep_pictures(pictures / configuration.picture, *case.picture(scene, result, frames))
        except RunError as exc:
            if not exc.unstable:
                raise
            (bar.write if bar else print)(f"warning: {configuration.case} {configuration.knob}={configuration.value}: "
                                          f"{exc}")
            result, errors, stamp = exc.result, {}, run_fields(start)
    wall = time.monotonic() - started
    row = flatten_result(result)
    row.update(study=config.name, code=SPHBENCH, scene=scene.name, case=configuration.case, knob=configuration.knob,
               value=configuration.value, variant_knob=configuration.variant,
               sort_every=configuration.options.get("sort_every"), repetition=repetition, threads=1,
               h=scene.params["h"], time_to_solution=result.get("seconds"), wall_seconds=wall,
               seconds_per_step=result["seconds"] / result["steps"] if result.get("steps") else float("nan"),
               **stamp, **errors)
    if configuration.label:
        row["scheme"] = configuration.label
    return row, result.get("build")


def pysph_command(config: AccuracyConfig, run: PeerRun, out: Path) -> list[str]:
    return [str(config.python), str(PYSPH_TOOL), "--case", run.peer.application, "--cells", str(run.cells),
            "--out", str(out)]


def run_peer(run: PeerRun, config: AccuracyConfig, bar: tqdm | None = None) -> dict[str, Any]:
    """One run of a peer's application (a fresh process, one thread) and its row: the case's
    metrics on its frames, its solve's seconds as the time to solution. A run that fails
    or times out is a row with its status and the reason, and a warning line."""
    row: dict[str, Any] = dict(study=config.name, code=run.peer.code, scheme=run.peer.scheme_name, case=run.case,
                               scene=run.scene, variant=run.peer.application, knob="h", value=f"{run.h:g}", h=run.h, repetition=0,
                               threads=1, precision="double")
    start = run_stamp()
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="sphbench-pysph-accuracy-") as folder:
        command = pysph_command(config, run, Path(folder) / "out")
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=config.timeout, check=False,
                                  env={**os.environ, **openmp_environment(1)})
        except subprocess.TimeoutExpired:
            done = None
    row.update(wall_seconds=time.monotonic() - started, **run_fields(start))
    lines = [] if done is None else [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done is None or done.returncode != 0 or not lines:
        reason = (f"timed out after {config.timeout:g} s" if done is None else
                  next((line.strip() for line in reversed(done.stderr.splitlines()) if line.strip()),
                       f"exit {done.returncode}, no result line"))
        (bar.write if bar else print)(f"warning: {run.case} {run.peer.scheme_name} cells={run.cells}: {reason}")
        return {**row, "status": "timeout" if done is None else "failed", "skip_reason": reason}
    measured = json.loads(lines[-1])
    steps, n, seconds = int(measured["steps"]), int(measured["n"]), float(measured["seconds"])
    metrics = {column: measured[column] for column in case_named(run.case).columns if column in measured}
    if measured.get("reason"):
        (bar.write if bar else print)(f"warning: {run.case} {run.peer.scheme_name} cells={run.cells}: "
                                      f"{measured.get('status')}: {measured['reason']}")
    return {**row, **metrics, "status": measured.get("status", "ok"), "skip_reason": measured.get("reason"),
            "n": n, "steps": steps, "seconds": seconds,
            "time_to_solution": seconds, "seconds_per_step": seconds / steps if steps else float("nan"),
            "ns_per_particle_step": 1e9 * seconds / (steps * n) if steps and n else float("nan")}


def keep_pictures(stem: Path, frames: np.ndarray, meta: dict[str, Any]) -> None:
    """The few frames the report draws and what it says about them: stem.npy and stem.json,
    each written atomically."""
    stem.parent.mkdir(exist_ok=True)
    write_npy_atomically(stem.with_suffix(".npy"), frames)
    write_text_atomically(stem.with_suffix(".json"), json.dumps(meta, indent=2) + "\n")

