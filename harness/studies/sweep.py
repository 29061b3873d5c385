"""`sphbench sweep-n`: time per step against particle count.

The scene (the dam break by default) is run at several kernel radii h (or at
h chosen for a list of target n); the fill spacing is h/1.3, so n grows like
1/h^2. The time step shrinks with h (harness/scene.py, scene_at_h): at a fixed
geometry the pair accelerations grow like 1/h, so a fixed dt that is stable
at h = 0.05 throws particles out of the box at h = 0.002 within tens of steps
(measured), while dt ~ h keeps a dt^2 / h the same at every size.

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.errors import HarnessInputError, check_positive
from harness.analysis.fit import DEFAULT_MIN_N, FIT_NOTE, SlopeFit, fit_variants
from harness.studies.points import Point, run_point, skipped_row
from harness.options import floats, option
from harness.studies.executor import executor_for
from harness.studies.runner import (DEFAULT_MAX_STEPS, DEFAULT_MIN_STEPS, DEFAULT_REPETITIONS, StudyOptions, StudySetup,
                            open_study, run_plan, set_up)
from harness.scene import Box, Circle, Scene, scene_at_h
from harness.schedule import StepSchedule, steps_for
from harness.analysis.stats import warn_few_repetitions
from harness.study import Study

# n = 169 ... 165649 for the dam break. naive costs ~0.8 ns per pair
# candidate on the 2-core development machine, so it reaches n = 19321 within
# the quick point budget and is skipped beyond; the cell-list variants cost
# ~110-135 ns per particle-step and run every point
# (results/n_sweep-20261213T025623Z).
DEFAULT_HS = (0.05, 0.035, 0.025, 0.018, 0.0125, 0.009, 0.0065, 0.0047, 0.0033, 0.0023, 0.0016)
FULL_HS = DEFAULT_HS + (0.0011, 0.00065)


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


@dataclass(frozen=True, kw_only=True)
class SweepConfig(StudyOptions):
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="n_sweep")
    hs: tuple[float, ...] = option("--h", "comma list of h", default=DEFAULT_HS, parse=floats, preset=True)
    ns: tuple[float, ...] = option("--n", "comma list of target particle counts instead of --h (h is chosen to "
                                   "give about n)", default=(), parse=floats, default_text="")
    point_budget: float = option("--point-budget", "skip a point whose predicted timed seconds exceed this, and "
                                 "the larger points of that variant", default=6.0, parse=float, preset=True)
    threads: int = option("--threads", "threads per run", default=1, parse=int)
    pair_budget: float = option("--pair-budget", "steps of a variant's first (smallest) point = clamp(budget / "
                                "n^2); later points are predicted from the earlier ones",
                                default=DEFAULT_PAIR_BUDGET, parse=float)
    min_steps: int = option("--min-steps", "lower clamp on steps", default=DEFAULT_MIN_STEPS, parse=int)
    max_steps: int = option("--max-steps", "upper clamp on steps", default=DEFAULT_MAX_STEPS, parse=int)
    min_n: float = option("--min-n", "fit only n >= this", default=DEFAULT_MIN_N, parse=float)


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
    return scene.params["spacing_factor"] * math.sqrt(region_area(scene) / n)


def run_n_sweep(config: SweepConfig, progress: bool = True, resume: Study | None = None) -> SweepOutcome:
    """Run the sweep into a new study folder (or finish the interrupted one `resume`, whose
    settings `config` holds); return the rows and fits."""
    setup, scenes = validate_config(config)
    sizes = measure_sizes(config, setup, scenes)
    warn_few_repetitions(config.repetitions)
    schedule = StepSchedule(
        target_seconds=config.target_seconds,
        point_budget=config.point_budget,
        min_steps=config.min_steps,
        max_steps=config.max_steps,
        first_point_steps=steps_for(sizes[0].n, config.pair_budget, config.min_steps, config.max_steps),
        fixed_steps=config.steps,
        pair_budget=config.pair_budget,
    )
    writer, done = open_study(setup.output, "n_sweep", config.settings(), config.repo_root, resume)
    plan = [(repetition, size, variant) for repetition in range(config.repetitions)
            for size in sizes for variant in setup.variants]

    def run_one(item: tuple[int, SweepSize, str], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, size, variant = item
        return _run_planned(size, variant, repetition, schedule, config, setup, bar)

    def replay(item: tuple[int, SweepSize, str], row: dict[str, Any]) -> None:
        repetition, size, variant = item
        _replay(schedule, size, variant, repetition, row)

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(variant=item[2], n=item[1].n, repetition=item[0]), progress,
                                 done, replay, executor=executor_for(config))
    frame = pd.DataFrame(rows)
    fits, errors = fit_variants(frame, config.min_n)
    writer.finish(interrupted, extra={"fits": {v: fit.to_dict() for v, fit in fits.items()},
                                      "fit_errors": errors, "fit_note": FIT_NOTE},
                  failure=f"no fit for {', '.join(errors)}" if errors else None)
    return SweepOutcome(writer.folder, frame, fits, errors, interrupted)


def validate_config(config: SweepConfig) -> tuple[StudySetup, list[Scene]]:
    """Check everything that can be checked before the first run.

    Returns the study's set-up and one scene per h (dt scaled with h).
    """
    if not config.hs and not config.ns:
        raise HarnessInputError("the h list is empty" if not config.ns else "the n list is empty")
    if config.threads < 1:
        raise HarnessInputError(f"--threads must be >= 1, got {config.threads}")
    check_positive(("--pair-budget", config.pair_budget), ("--point-budget", config.point_budget))
    if not (math.isfinite(config.min_n) and config.min_n >= 0):
        raise HarnessInputError(f"--min-n must be a number >= 0, got {config.min_n}")
    if any(not n >= 1 for n in config.ns):
        raise HarnessInputError(f"every n must be >= 1, got {list(config.ns)}")
    setup = set_up(config, default_variants=lambda registry: registry.names)
    hs = [h_for_n(setup.scene, n) for n in config.ns] if config.ns else list(config.hs)
    if len(set(hs)) != len(hs):
        raise HarnessInputError(f"the h list repeats a value: {hs}")
    return setup, [scene_at_h(setup.scene, h) for h in hs]


def measure_sizes(config: SweepConfig, setup: StudySetup, scenes: list[Scene]) -> list[SweepSize]:
    """n at every h from an --init-only run, smallest n first (the schedule predicts upwards)."""
    sizes = [SweepSize(scene, scene.params["h"], setup.driver.particle_count(scene, config.timeout))
             for scene in scenes]
    return sorted(sizes, key=lambda size: size.n)


def _run_planned(size: SweepSize, variant: str, repetition: int, schedule: StepSchedule,
                 config: SweepConfig, setup: StudySetup, bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Run one point as the schedule says, or record it as skipped."""
    plan = schedule.plan(variant, size.n)
    point = Point(config.name, size.scene, variant, size.h, size.n, config.threads,
                  plan.steps or 0, config.warmup, repetition)
    if plan.skipped:
        return skipped_row(point, plan.reason, setup.cores), None
    row, build = run_point(point, setup.driver, setup.cores, config.timeout, bar)
    if repetition == 0 and row.get("status") == "ok":
        schedule.record(variant, size.n, row["seconds_per_step"])
    return row, build


def _replay(schedule: StepSchedule, size: SweepSize, variant: str, repetition: int, row: dict[str, Any]) -> None:
    """What _run_planned taught the schedule at a point a resumed sweep already has."""
    schedule.plan(variant, size.n)
    if repetition == 0 and row.get("status") == "ok":
        schedule.record(variant, size.n, float(row["seconds_per_step"]))


def describe_outcome(outcome: SweepOutcome) -> str:
    lines = [f"{variant}: {fit.describe()}" for variant, fit in outcome.fits.items()]
    lines += [f"{variant}: no fit: {error}" for variant, error in outcome.fit_errors.items()]
    if outcome.interrupted:
        lines.append(f"interrupted: the runs finished so far are in {outcome.folder}/runs.csv")
    return "\n".join(lines)
