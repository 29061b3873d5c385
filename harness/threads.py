"""`python -m harness sweep-threads`: time per step against thread count at
one size. Parallel variants run at every thread count; serial variants run
at one thread, as the baseline "best serial variant" that speedups are
measured against (besides each parallel variant's own one-thread run).
Every variant runs the same number of steps at every thread count, chosen
from one untimed pilot run, so speedups compare equal work. Thread counts
above the number of physical cores are run and marked oversubscribed."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import RunError, check_variants, list_variants, openmp_environment, run_driver
from harness.errors import HarnessInputError, check_positive
from harness.points import Point, run_point
from harness.provenance import physical_cores
from harness.scene import Scene, driver_command, load_scene, with_params
from harness.stats import MIN_REPETITIONS_FOR_INTERVAL, warn_few_repetitions
from harness.study import StudyWriter, check_study_output

# The O(n^2) oracle is never the best serial variant at these sizes.
EXCLUDED_BY_DEFAULT = ("naive",)
PILOT_STEPS = 5


@dataclass(frozen=True)
class ThreadPreset:
    h: float
    repetitions: int
    description: str


THREAD_PRESETS = {
    "quick": ThreadPreset(0.0033, MIN_REPETITIONS_FOR_INTERVAL, "dam break n = 38809, 5 repetitions"),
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


@dataclass(frozen=True)
class ThreadSweepConfig:
    scene_path: Path
    binary: Path
    results_dir: Path
    h: float
    thread_counts: tuple[int, ...]
    variants: tuple[str, ...] = ()
    repetitions: int = MIN_REPETITIONS_FOR_INTERVAL
    steps: int | None = None
    target_seconds: float = 0.3
    min_steps: int = 10
    max_steps: int = 2000
    warmup: int = 2
    name: str = "threads"
    timeout: float = 3600.0
    repo_root: Path = REPO_ROOT

    def settings(self) -> dict[str, Any]:
        return {key: (str(value) if isinstance(value, Path) else value)
                for key, value in self.__dict__.items() if key not in ("binary", "repo_root")}


def run_thread_sweep(config: ThreadSweepConfig, progress: bool = True) -> tuple[Path, pd.DataFrame, bool]:
    """Run the sweep into a new study folder; returns (folder, rows, interrupted)."""
    scene, variants = validate_thread_config(config)
    warn_few_repetitions(config.repetitions)
    cores = physical_cores()
    parallel = {variant: _is_parallel(config, scene, variant) for variant in variants}
    steps = {variant: config.steps or _pilot_steps(config, scene, variant) for variant in variants}
    n = _size(config, scene, variants)
    plan = [(variant, threads) for variant in variants
            for threads in (config.thread_counts if parallel[variant] else (1,))]
    writer = StudyWriter(config.results_dir, config.name, "thread_sweep",
                         {**config.settings(), "cores": cores, "steps": steps}, config.repo_root)
    rows, interrupted = [], False
    try:
        with tqdm(total=len(plan) * config.repetitions, desc=f"sweep {config.name}", unit="run",
                  file=sys.stderr, disable=not progress) as bar:
            for repetition in range(config.repetitions):
                for variant, threads in plan:
                    bar.set_postfix(variant=variant, threads=threads, rep=repetition)
                    point = Point(config.name, scene, variant, config.h, n, threads, steps[variant],
                                  config.warmup, repetition)
                    row, build = run_point(point, config.binary, cores, config.timeout, bar)
                    writer.append(row, build)
                    rows.append(row)
                    bar.update()
    except KeyboardInterrupt:
        interrupted = True
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def validate_thread_config(config: ThreadSweepConfig) -> tuple[Scene, tuple[str, ...]]:
    if not config.thread_counts:
        raise HarnessInputError("the thread list is empty")
    if any(count < 1 for count in config.thread_counts):
        raise HarnessInputError(f"every thread count must be >= 1, got {list(config.thread_counts)}")
    if 1 not in config.thread_counts:
        raise HarnessInputError("the thread list must include 1: speedups are measured against it")
    if config.repetitions < 1:
        raise HarnessInputError(f"--repetitions must be >= 1, got {config.repetitions}")
    if config.steps is not None and config.steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {config.steps}")
    if config.warmup < 0:
        raise HarnessInputError(f"--warmup must be >= 0, got {config.warmup}")
    check_positive(("--target-seconds", config.target_seconds), ("--timeout", config.timeout))
    check_study_output(config.name, config.results_dir)
    scene = load_scene(Path(config.scene_path))
    scene = with_params(scene, h=config.h, dt=scene.params.dt * config.h / scene.params.h)
    registered = tuple(list_variants(config.binary))
    variants = config.variants or tuple(v for v in registered if v not in EXCLUDED_BY_DEFAULT)
    check_variants(config.binary, variants)
    return scene, variants


def _probe(config: ThreadSweepConfig, scene: Scene, variant: str, steps: int | None) -> dict[str, Any]:
    extra = ["--init-only"] if steps is None else ["--warmup", str(config.warmup)]
    command = driver_command(scene, config.binary, variant, steps=steps, extra=extra)
    try:
        return run_driver(command, config.timeout, env=openmp_environment(1))
    except RunError as exc:
        raise RunError(f"pilot run of {variant}: {exc}", exc.returncode, exc.result, exc.stderr) from exc


def _is_parallel(config: ThreadSweepConfig, scene: Scene, variant: str) -> bool:
    return bool(_probe(config, scene, variant, None).get("parallel"))


def _size(config: ThreadSweepConfig, scene: Scene, variants: tuple[str, ...]) -> int:
    """n of the scene, filled and normalised by binned (naive's O(n^2) set-up is slow)."""
    return int(_probe(config, scene, "binned" if "binned" in list_variants(config.binary) else variants[0], None)["n"])


def _pilot_steps(config: ThreadSweepConfig, scene: Scene, variant: str) -> int:
    """Steps for about target_seconds at one thread, from an untimed pilot run."""
    pilot = _probe(config, scene, variant, PILOT_STEPS)
    per_step = pilot["seconds"] / max(pilot["steps"], 1)
    return int(min(max(round(config.target_seconds / per_step), config.min_steps), config.max_steps))
