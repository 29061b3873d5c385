"""`python -m harness sweep-n`: time per step against particle count.

The scene (the dam break by default) is run at several smoothing lengths h
(or at h chosen for a list of target n); the fill spacing is h/1.3, so n
grows like 1/h^2. The time step shrinks with h, dt = dt_scene * h / h_scene:
at a fixed geometry the pair accelerations grow like 1/h, so a fixed dt that
is stable at h = 0.05 throws particles out of the box at h = 0.002 within
tens of steps (measured), while dt ~ h keeps a dt^2 / h, the step's
displacement in units of h, the same at every size.

Every (h, variant, repetition) is a fresh driver process with OpenMP pinned
(harness/driver.py), after `warmup` untimed steps. Repetitions are
interleaved (all of rep 0, then all of rep 1, ...) so slow drift of the
machine spreads over every point instead of biasing one. Steps per point are
chosen per variant (harness/schedule.py) to give each run about the same
timed work; points over the time budget are skipped and recorded as such.
Results go to a study folder (harness/study.py).
"""

from __future__ import annotations

import math
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import check_variants, list_variants
from harness.errors import HarnessInputError, check_positive
from harness.fit import DEFAULT_MIN_N, FitError, SlopeFit, loglog_slope
from harness.particles import load_particles
from harness.points import Point, run_point, skipped_row
from harness.provenance import physical_cores
from harness.scene import Box, Circle, Scene, load_scene, with_params, write_initial_state
from harness.schedule import StepSchedule
from harness.stats import MIN_REPETITIONS_FOR_INTERVAL, warn_few_repetitions
from harness.study import StudyWriter, check_study_output

# n = 169 ... 165649 for the dam break. naive costs ~0.7 ns per n^2 pair
# candidate per step on the 2-core development Xeon, so it reaches n = 19321
# within the quick point budget and is skipped beyond; the binned variants
# cost ~150 ns per particle-step and run every point.
DEFAULT_HS = (0.05, 0.035, 0.025, 0.018, 0.0125, 0.009, 0.0065, 0.0047, 0.0033, 0.0023, 0.0016)
FULL_HS = DEFAULT_HS + (0.0011, 0.00065)
DEFAULT_REPETITIONS = MIN_REPETITIONS_FOR_INTERVAL


@dataclass(frozen=True)
class Preset:
    """A named sweep size; explicit options override it."""

    hs: tuple[float, ...]
    repetitions: int
    point_budget: float
    description: str


# `make sweep` runs `--preset $(SWEEP)`, quick by default.
PRESETS = {
    "quick": Preset(DEFAULT_HS, DEFAULT_REPETITIONS, 6.0,
                    "n = 169..165649, 5 repetitions, 6 s point budget: a few minutes"),
    "full": Preset(FULL_HS, 7, 60.0, "n up to 1.0e6, 7 repetitions, 60 s point budget: about half an hour"),
}
# The first (smallest) point of a variant has no history to predict from:
# it runs clamp(pair_budget / n^2) steps, safe even for an O(n^2) variant.
DEFAULT_PAIR_BUDGET = 2e8
DEFAULT_MIN_STEPS = 10
DEFAULT_MAX_STEPS = 2000
DEFAULT_TARGET_SECONDS = 0.3
DEFAULT_WARMUP = 2
# mass normalisation and the --init-only fill use this variant when it is
# registered: naive's O(n^2) density would dominate set-up at large n.
INIT_VARIANT = "binned"
FIT_NOTE = (
    "Theil-Sen fit of log(seconds_per_step) on log(n) over every repetition with status ok and "
    "n >= min_n; below min_n the O(n) integrator and per-step overheads flatten the curve"
)


@dataclass(frozen=True)
class SweepConfig:
    scene_path: Path
    binary: Path
    results_dir: Path
    variants: tuple[str, ...] = ()
    hs: tuple[float, ...] = DEFAULT_HS
    ns: tuple[float, ...] = ()
    repetitions: int = DEFAULT_REPETITIONS
    point_budget: float = 6.0
    target_seconds: float = DEFAULT_TARGET_SECONDS
    name: str = "n_sweep"
    threads: int = 1
    pair_budget: float = DEFAULT_PAIR_BUDGET
    min_steps: int = DEFAULT_MIN_STEPS
    max_steps: int = DEFAULT_MAX_STEPS
    steps: int | None = None
    warmup: int = DEFAULT_WARMUP
    min_n: float = DEFAULT_MIN_N
    timeout: float = 3600.0
    repo_root: Path = REPO_ROOT

    def settings(self) -> dict[str, Any]:
        return {key: (str(value) if isinstance(value, Path) else value)
                for key, value in self.__dict__.items() if key not in ("binary", "repo_root")}


@dataclass(frozen=True)
class SweepSize:
    """One size of the sweep: the scene at one h, and its particle count."""

    scene: Scene
    h: float
    n: int


@dataclass(frozen=True)
class SweepOutcome:
    folder: Path
    frame: pd.DataFrame
    fits: dict[str, SlopeFit]
    fit_errors: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False


def steps_for(n: int, pair_budget: float, min_steps: int, max_steps: int) -> int:
    """Steps giving about `pair_budget` pair candidates (n^2 per step), clamped."""
    return int(min(max(round(pair_budget / n**2), min_steps), max_steps))


def region_area(scene: Scene) -> float:
    """Sum of the fluid regions' areas (overlaps counted twice: n is approximate)."""
    area = 0.0
    for region in scene.fluid:
        if isinstance(region, Box):
            area += (region.hi[0] - region.lo[0]) * (region.hi[1] - region.lo[1])
        elif isinstance(region, Circle):
            area += math.pi * region.radius**2
    return area


def h_for_n(scene: Scene, n: float) -> float:
    """The h whose fill puts about n particles in the scene: n ~ area / (h / spacing_factor)^2."""
    return scene.params.spacing_factor * math.sqrt(region_area(scene) / n)


def run_n_sweep(config: SweepConfig, progress: bool = True) -> SweepOutcome:
    """Run the sweep into a new study folder; return the rows and fits."""
    scenes, hs, variants = validate_config(config)
    sizes = measure_sizes(config, scenes, hs, variants)
    warn_few_repetitions(config.repetitions)
    cores = physical_cores()
    schedule = StepSchedule(
        target_seconds=config.target_seconds,
        point_budget=config.point_budget,
        min_steps=config.min_steps,
        max_steps=config.max_steps,
        first_point_steps=steps_for(sizes[0].n, config.pair_budget, config.min_steps, config.max_steps),
        fixed_steps=config.steps,
    )
    writer = StudyWriter(config.results_dir, config.name, "n_sweep", config.settings(), config.repo_root)
    rows, interrupted = [], False
    total = len(sizes) * len(variants) * config.repetitions
    try:
        with tqdm(total=total, desc=f"sweep {config.name}", unit="run", file=sys.stderr, disable=not progress) as bar:
            for repetition in range(config.repetitions):
                for size in sizes:
                    for variant in variants:
                        bar.set_postfix(variant=variant, n=size.n, rep=repetition)
                        row, build = _run_planned(size, variant, repetition, schedule, config, cores, bar)
                        writer.append(row, build)
                        rows.append(row)
                        bar.update()
    except KeyboardInterrupt:
        interrupted = True
    frame = pd.DataFrame(rows)
    outcome = fit_variants(writer.folder, frame, config.min_n, interrupted)
    writer.finish(interrupted, extra={"fits": {v: fit.to_dict() for v, fit in outcome.fits.items()},
                                      "fit_errors": outcome.fit_errors, "fit_note": FIT_NOTE})
    return outcome


def validate_config(config: SweepConfig) -> tuple[list[Scene], list[float], tuple[str, ...]]:
    """Check everything that can be checked before the first run.

    Returns one scene per h (dt scaled with h), the h list, and the variants
    to run: the configured ones, or every registered variant.
    """
    if not config.hs and not config.ns:
        raise HarnessInputError("the h list is empty" if not config.ns else "the n list is empty")
    for label, value in (("--repetitions", config.repetitions), ("--threads", config.threads),
                         ("--min-steps", config.min_steps), ("--max-steps", config.max_steps)):
        if value < 1:
            raise HarnessInputError(f"{label} must be >= 1, got {value}")
    if config.warmup < 0:
        raise HarnessInputError(f"--warmup must be >= 0, got {config.warmup}")
    if config.min_steps > config.max_steps:
        raise HarnessInputError(f"--min-steps {config.min_steps} exceeds --max-steps {config.max_steps}")
    if config.steps is not None and config.steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {config.steps}")
    check_positive(("--pair-budget", config.pair_budget), ("--point-budget", config.point_budget),
                   ("--target-seconds", config.target_seconds), ("--timeout", config.timeout))
    if not (math.isfinite(config.min_n) and config.min_n >= 0):
        raise HarnessInputError(f"--min-n must be a number >= 0, got {config.min_n}")
    if any(not n >= 1 for n in config.ns):
        raise HarnessInputError(f"every n must be >= 1, got {list(config.ns)}")
    check_study_output(config.name, config.results_dir)
    scene = load_scene(Path(config.scene_path))
    hs = [h_for_n(scene, n) for n in config.ns] if config.ns else list(config.hs)
    if len(set(hs)) != len(hs):
        raise HarnessInputError(f"the h list repeats a value: {hs}")
    scenes = [with_params(scene, h=h, dt=scene.params.dt * h / scene.params.h) for h in hs]
    registered = tuple(list_variants(config.binary))
    variants = config.variants or registered
    check_variants(config.binary, variants)
    return scenes, hs, variants


def measure_sizes(config: SweepConfig, scenes: list[Scene], hs: Sequence[float], variants: Sequence[str]) -> list[SweepSize]:
    """n at every h from an --init-only run, smallest n first (the schedule predicts upwards)."""
    registered = list_variants(config.binary)
    init_variant = INIT_VARIANT if INIT_VARIANT in registered else variants[0]
    sizes = []
    with tempfile.TemporaryDirectory(prefix="sphbench-init-") as folder:
        for index, (scene, h) in enumerate(zip(scenes, hs)):
            path = Path(folder) / f"init-{index}.npy"
            write_initial_state(scene, config.binary, path, timeout=config.timeout, variant=init_variant)
            sizes.append(SweepSize(scene, h, len(load_particles(path))))
    return sorted(sizes, key=lambda size: size.n)


def _run_planned(size: SweepSize, variant: str, repetition: int, schedule: StepSchedule,
                 config: SweepConfig, cores: int, bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Run one point as the schedule says, or record it as skipped."""
    plan = schedule.plan(variant, size.n)
    point = Point(config.name, size.scene, variant, size.h, size.n, config.threads,
                  plan.steps or 0, config.warmup, repetition)
    if plan.skipped:
        return skipped_row(point, plan.reason, cores), None
    row, build = run_point(point, config.binary, cores, config.timeout, bar)
    if repetition == 0 and row.get("status") == "ok":
        schedule.record(variant, size.n, row["seconds_per_step"])
    return row, build


def fit_variants(folder: Path, frame: pd.DataFrame, min_n: float, interrupted: bool = False) -> SweepOutcome:
    """One log-log fit per variant over its ok rows; variants that cannot be fitted say why."""
    fits, errors = {}, {}
    if not frame.empty:
        for variant, rows in frame.groupby("variant", sort=True):
            try:
                fits[str(variant)] = loglog_slope(rows[rows["status"] == "ok"], min_n=min_n)
            except FitError as exc:
                errors[str(variant)] = str(exc)
    return SweepOutcome(folder, frame, fits, errors, interrupted)


def describe_outcome(outcome: SweepOutcome) -> str:
    lines = [f"{variant}: {fit.describe()}" for variant, fit in outcome.fits.items()]
    lines += [f"{variant}: no fit: {error}" for variant, error in outcome.fit_errors.items()]
    if outcome.interrupted:
        lines.append(f"interrupted: the runs finished so far are in {outcome.folder}/runs.csv")
    return "\n".join(lines)
