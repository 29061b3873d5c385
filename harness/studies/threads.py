"""`sphbench sweep-threads`: time per step against thread count at
one size. Parallel variants run at every thread count; serial variants run
at one thread, as the baseline "best serial variant" that speedups are
measured against (besides each parallel variant's own one-thread run).
Every variant runs the same number of steps at every thread count, chosen
from one untimed pilot run, so speedups compare equal work. Thread counts
above the number of physical cores are run and marked oversubscribed."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.driver import RunError, openmp_environment
from harness.errors import HarnessInputError
from harness.studies.points import Point, run_point
from harness.provenance import physical_cores
from harness.registry import Registry
from harness.options import ints, names, option
from harness.studies.executor import executor_for
from harness.studies.runner import (DEFAULT_REPETITIONS, StudyOptions, StudySetup, open_study, run_plan,
                                    set_up)
from harness.scene import Scene, scene_at_h
from harness.schedule import clamp_steps
from harness.analysis.stats import warn_few_repetitions
from harness.study import Study

PILOT_STEPS = 5


@dataclass(frozen=True)
class ThreadPreset:
    h: float
    repetitions: int
    description: str


THREAD_PRESETS = {
    "quick": ThreadPreset(0.0033, DEFAULT_REPETITIONS, "dam break n = 38809, 5 repetitions"),
    "full": ThreadPreset(0.0016, 7, "dam break n = 165649, 7 repetitions"),
}


def default_thread_counts(cores: int) -> tuple[int, ...]:
    """1, 2, 3, the core count, powers of two up to twice it, and twice it."""
    counts = {1, 2, 3, cores, 2 * cores}
    power = 1
    while power <= 2 * cores:
        counts.add(power)
        power *= 2
    return tuple(sorted(counts))


def default_variants(registry: Registry) -> tuple[str, ...]:
    """The O(n) variants: an O(n^2) one is never the best serial variant at these sizes."""
    return registry.linear()


@dataclass(frozen=True, kw_only=True)
class ThreadSweepConfig(StudyOptions):
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="threads")
    variants: tuple[str, ...] = option("--variants", "comma list", default=(), parse=names,
                                       default_text="every O(n) variant, by the registry's cost_exponent")
    steps: int | None = option("--steps", "timed steps per run", default=None, parse=int,
                               default_text="from a pilot run per variant")
    h: float = option("--h", "h of the scene", parse=float, preset=True)
    thread_counts: tuple[int, ...] = option("--threads", "comma list of thread counts, including 1", parse=ints,
                                            default_factory=lambda: default_thread_counts(physical_cores()),
                                            default_text="1, 2, 3, the cores, powers of two up to twice the cores")


def run_thread_sweep(config: ThreadSweepConfig, progress: bool = True,
                     resume: Study | None = None) -> tuple[Path, pd.DataFrame, bool]:
    """Run the sweep into a new study folder (or finish the interrupted one `resume`, with the
    steps its pilots chose); returns (folder, rows, interrupted)."""
    setup, scene = validate_thread_config(config)
    warn_few_repetitions(config.repetitions)
    registry = setup.driver.registry
    piloted = resume.meta["settings"].get("pilot_steps", {}) if resume is not None else {}
    steps = {variant: config.steps or piloted.get(variant) or _pilot_steps(config, setup, scene, variant)
             for variant in setup.variants}
    n = setup.driver.particle_count(scene, config.timeout)
    runs = [(variant, threads) for variant in setup.variants
            for threads in (config.thread_counts if registry[variant].parallel else (1,))]
    plan = [(repetition, variant, threads) for repetition in range(config.repetitions) for variant, threads in runs]
    writer, done = open_study(setup.output, "thread_sweep",
                              {**config.settings(), "cores": setup.cores, "pilot_steps": steps}, config.repo_root, resume)

    def run_one(item: tuple[int, str, int], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, variant, threads = item
        point = Point(config.name, scene, variant, config.h, n, threads, steps[variant], config.warmup, repetition)
        return run_point(point, setup.driver, setup.cores, config.timeout, bar)

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(variant=item[1], threads=item[2], repetition=item[0]), progress,
                                 done, executor=executor_for(config))
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def validate_thread_config(config: ThreadSweepConfig) -> tuple[StudySetup, Scene]:
    if not config.thread_counts:
        raise HarnessInputError("the thread list is empty")
    if any(count < 1 for count in config.thread_counts):
        raise HarnessInputError(f"every thread count must be >= 1, got {list(config.thread_counts)}")
    if 1 not in config.thread_counts:
        raise HarnessInputError("the thread list must include 1: speedups are measured against it")
    setup = set_up(config, default_variants)
    return setup, scene_at_h(setup.scene, config.h)


def _pilot_steps(config: ThreadSweepConfig, setup: StudySetup, scene: Scene, variant: str) -> int:
    """Steps for about target_seconds at one thread, from an untimed pilot run."""
    command = setup.driver.command(scene, variant, steps=PILOT_STEPS, warmup=config.warmup)
    try:
        pilot = setup.driver.run(command, config.timeout, env=openmp_environment(1))
    except RunError as exc:
        raise RunError(f"pilot run of {variant}: {exc}", exc.returncode, exc.result, exc.stderr) from exc
    per_step = pilot["seconds"] / max(pilot["steps"], 1)
    return clamp_steps(config.target_seconds / per_step, config.min_steps, config.max_steps)
