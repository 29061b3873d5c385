"""`sphbench sweep-skin`: what a Verlet list's skin costs and buys (issue 22,
item 4). Every variant with skinned lists (the registry's `skin_lists`) runs
each scheme's dam break at each skin, in fresh processes with repetitions,
one thread, so that the report can show the rebuild interval, the checked
pairs per real pair and the time per particle-step against the skin, and
choose the driver's default.

The lists are rebuilt once a particle has moved half the skin, so the
interval depends on how fast the flow is: each scheme's dam break is timed
from its state at `--develop-time` (harness/studies/developed.py), so every
skin times the same steps of the same moving flow."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.driver import Driver, RunError
from harness.errors import HarnessInputError
from harness.options import floats, names, option
from harness.provenance import physical_cores
from harness.scene import Scene
from harness.studies.developed import (DevelopedOptions, developed_scenes, developed_study_scenes, development_variant,
                                        pilot_steps)
from harness.studies.points import Point, run_point
from harness.studies.executor import executor_for
from harness.studies.runner import DEFAULT_REPETITIONS, SpacingPreset, check_options, open_study, run_plan
from harness.analysis.stats import warn_few_repetitions
from harness.study import RUN_COLUMNS, Study, StudyOutput

# Timed seconds per run: at 0.3 s (the other studies' aim) the reference dam break at n = 38809
# took 153 steps, 2 rebuilds at a skin of h, too few to time what a rebuild costs.
DEFAULT_TARGET_SECONDS = 2.0
DEFAULT_SKINS = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0)


# Fill spacings of 99 and 407 points a side in the dam breaks' 0.5-wide column.
SKIN_PRESETS = {
    "quick": SpacingPreset(5.0505e-3, DEFAULT_REPETITIONS, "dam breaks of n = 9801, 5 repetitions"),
    "full": SpacingPreset(1.2308e-3, DEFAULT_REPETITIONS, "dam breaks of n = 165649, 5 repetitions"),
}


@dataclass(frozen=True, kw_only=True)
class SkinSweepConfig(DevelopedOptions):
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="skin")
    variants: tuple[str, ...] = option("--variants", "comma list", default=(), parse=names,
                                       default_text="every variant with skinned lists (skin_lists)")
    steps: int | None = option("--steps", "timed steps per run", default=None, parse=int,
                               default_text="from a pilot run per scheme and variant at the driver's default skin")
    target_seconds: float = option("--target-seconds", "timed seconds each run aims at (at the driver's default "
                                   "skin): long enough for many rebuilds at the widest skin",
                                   default=DEFAULT_TARGET_SECONDS, parse=float)
    skins: tuple[float, ...] = option("--skins", "comma list of skins, fractions of h", default=DEFAULT_SKINS,
                                      parse=floats, default_text=",".join(f"{skin:g}" for skin in DEFAULT_SKINS))


def run_skin_sweep(config: SkinSweepConfig, progress: bool = True,
                   resume: Study | None = None) -> tuple[Path, pd.DataFrame, bool]:
    """Run the sweep into a new study folder; returns (folder, rows, interrupted)."""
    driver, scenes, variants, output = _set_up(config)
    with developed_scenes(driver, scenes, development_variant(config, variants[0]), config.develop_time,
                          config.timeout, config.developed_from, config.settings()) as (states, keep):
        warn_few_repetitions(config.repetitions)
        steps = {(scene.name, variant): config.steps or pilot_steps(
            driver, scene, variant, states[scene.name], config.warmup, config.target_seconds, config.min_steps,
            config.max_steps, config.timeout) for scene in scenes for variant in variants}
        settings = {**config.settings(), "cores": physical_cores(),
                    "driver_default_skin": float(driver.flags.by_key("skin").default_value),
                    "pilot_steps": {f"{scene}/{variant}": count for (scene, variant), count in steps.items()},
                    "developed": {name: developed.settings() for name, developed in states.items()}}
        writer, done = open_study(output, "skin_sweep", settings, config.repo_root, resume, RUN_COLUMNS)
        keep(writer)
    plan = [(repetition, scene, variant, skin) for repetition in range(config.repetitions) for scene in scenes
            for variant in variants for skin in config.skins]
    cores = physical_cores()

    def run_one(item: tuple[int, Scene, str, float], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, scene, variant, skin = item
        developed = states[scene.name]
        point = Point(config.name, scene, variant, scene.params["h"], developed.n, 1, steps[(scene.name, variant)],
                      config.warmup, repetition, developed.state, (("skin", skin), *developed.options()))
        return run_point(point, driver, cores, config.timeout, bar)

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(scheme=item[1].scheme, variant=item[2], skin=item[3],
                                                   repetition=item[0]), progress, done, executor=executor_for(config))
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def _set_up(config: SkinSweepConfig) -> tuple[Driver, list[Scene], tuple[str, ...], StudyOutput]:
    output = check_options(config)
    if not config.skins:
        raise HarnessInputError("the skin list is empty")
    driver = Driver.load(config.binary)
    scenes = developed_study_scenes(config, driver)
    variants = config.variants or driver.registry.skinned()
    if not variants:
        raise HarnessInputError("the driver registers no variant with skinned lists (skin_lists)")
    driver.registry.check(variants)
    plain = [name for name in variants if not driver.registry[name].skin_lists]
    if plain:
        raise HarnessInputError(f"{plain[0]} keeps no lists with a skin: --skin does not apply to it")
    for skin in config.skins:
        _check_skin(driver, scenes[0], variants[0], skin, config.timeout)
    return driver, scenes, tuple(variants), output


def _check_skin(driver: Driver, scene: Scene, variant: str, skin: float, timeout: float) -> None:
    """HarnessInputError with the driver's own line for a skin it refuses (its flag table
    holds the bounds), from a run that only fills."""
    try:
        driver.run(driver.command(scene, variant, init_only=True, skin=skin), timeout)
    except RunError as exc:
        raise HarnessInputError(f"--skins {skin:g}: {exc}") from None
