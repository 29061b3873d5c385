"""`sphbench sweep-ladder`: the optimisation ladder in one study (issue 22,
item 5). Every O(n) variant runs each scheme's dam break at one n, from a
developed flow (harness/studies/developed.py: a variant with Verlet lists
pays its rebuilds as it would mid-run), on one thread and, for the parallel
variants, on each of `--threads`, in fresh processes with repetitions,
interleaved (every repetition runs every case once before the next begins),
so that the report can set every rung's ns per particle-step, ns per real
interaction and checked pairs per real pair side by side, measured in one
run. Each (scheme, variant) times the same steps at every thread count, from
one pilot on one thread."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.driver import Driver
from harness.errors import HarnessInputError
from harness.options import ints, names, option
from harness.provenance import physical_cores
from harness.scene import Scene
from harness.studies.developed import (DevelopedOptions, developed_scenes, developed_study_scenes, development_variant,
                                        pilot_steps)
from harness.studies.points import Point, run_point
from harness.studies.executor import executor_for
from harness.studies.runner import DEFAULT_REPETITIONS, SpacingPreset, check_options, open_study, run_plan
from harness.analysis.stats import warn_few_repetitions
from harness.study import RUN_COLUMNS, Study, StudyOutput


# Fill spacings of 197 and 407 points a side in the dam breaks' 0.5-wide column.
LADDER_PRESETS = {
    "quick": SpacingPreset(2.5385e-3, DEFAULT_REPETITIONS, "dam breaks of n = 38809, 5 repetitions"),
    "full": SpacingPreset(1.2308e-3, DEFAULT_REPETITIONS, "dam breaks of n = 165649, 5 repetitions"),
}


@dataclass(frozen=True, kw_only=True)
class LadderConfig(DevelopedOptions):
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="ladder")
    variants: tuple[str, ...] = option("--variants", "comma list", default=(), parse=names,
                                       default_text="every O(n) variant, by the registry's cost_exponent")
    steps: int | None = option("--steps", "timed steps per run", default=None, parse=int,
                               default_text="from a pilot run per scheme and variant on one thread")
    target_seconds: float = option("--target-seconds", "timed seconds each run aims at on one thread",
                                   default=1.0, parse=float)
    thread_counts: tuple[int, ...] = option("--threads", "comma list of thread counts for the parallel variants, "
                                            "including 1", parse=ints, default=(1, 2))
    base_variant: str | None = option("--base-variant", "a variant of the study every row's time is divided by, "
                                      "at the same scheme and thread count (a column 'vs BASE')", default=None,
                                      default_text="none")


def run_ladder(config: LadderConfig, progress: bool = True,
               resume: Study | None = None) -> tuple[Path, pd.DataFrame, bool]:
    """Run the ladder into a new study folder; returns (folder, rows, interrupted)."""
    driver, scenes, variants, output = _set_up(config)
    registry = driver.registry
    with developed_scenes(driver, scenes, development_variant(config, registry.recommended.name),
                          config.develop_time, config.timeout, config.developed_from,
                          config.settings()) as (states, keep):
        warn_few_repetitions(config.repetitions)
        steps = {(scene.name, variant): config.steps or pilot_steps(
            driver, scene, variant, states[scene.name], config.warmup, config.target_seconds, config.min_steps,
            config.max_steps, config.timeout) for scene in scenes for variant in variants}
        settings = {**config.settings(), "cores": physical_cores(),
                    "pilot_steps": {f"{scene}/{variant}": count for (scene, variant), count in steps.items()},
                    "developed": {name: developed.settings() for name, developed in states.items()},
                    # What the analysis needs of each variant and scheme, from the driver: a real
                    # interaction is one particle's neighbour within h, once per force evaluation.
                    "pair_visits": {variant: registry[variant].pair_visits for variant in variants},
                    "pair_passes": {scene.scheme: 2 if driver.flags.scheme(scene.scheme).sums_density else 1
                                    for scene in scenes}}
        writer, done = open_study(output, "ladder", settings, config.repo_root, resume, RUN_COLUMNS)
        keep(writer)
    cases = [(scene, variant, threads) for scene in scenes for variant in variants
             for threads in (config.thread_counts if registry[variant].parallel else (1,))]
    plan = [(repetition, *case) for repetition in range(config.repetitions) for case in cases]
    cores = physical_cores()

    def run_one(item: tuple[int, Scene, str, int], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, scene, variant, threads = item
        developed = states[scene.name]
        point = Point(config.name, scene, variant, scene.params["h"], developed.n, threads,
                      steps[(scene.name, variant)], config.warmup, repetition, developed.state, developed.options())
        return run_point(point, driver, cores, config.timeout, bar)

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(scheme=item[1].scheme, variant=item[2], threads=item[3],
                                                   repetition=item[0]), progress, done, executor=executor_for(config))
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def _set_up(config: LadderConfig) -> tuple[Driver, list[Scene], tuple[str, ...], StudyOutput]:
    output = check_options(config)
    if 1 not in config.thread_counts or any(count < 1 for count in config.thread_counts):
        raise HarnessInputError(f"--threads must be counts >= 1 including 1, got {list(config.thread_counts)}")
    driver = Driver.load(config.binary)
    scenes = developed_study_scenes(config, driver)
    variants = config.variants or driver.registry.linear()
    driver.registry.check(variants)
    if config.base_variant is not None and config.base_variant not in variants:
        raise HarnessInputError(f"--base-variant {config.base_variant!r} is not among the study's variants "
                                f"({', '.join(variants)})")
    return driver, scenes, tuple(variants), output
