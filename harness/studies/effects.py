"""`sphbench sweep-effects`: what each effect costs. Every variant
runs the dam break of each scheme with each meaningful subset of that
scheme's effects, at one particle count, in fresh processes with
repetitions, so that the report can show the cost of every effect and that
a left-out effect costs nothing (docs/design.md section 5: with no pair
effect on, no binning, no density and no neighbour loop run).

Each (scheme, variant) runs the same number of timed steps with every
subset, chosen from one untimed pilot run with all of its effects; the
pilot's speed of sound is passed to every subset, so that an adaptive dt
and the wcsph pressure stay defined without gravity."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.driver import Driver, RunError, openmp_environment
from harness.flags import Scheme
from harness.options import names, option
from harness.studies.points import Point, run_point
from harness.provenance import physical_cores
from harness.registry import Registry
from harness.studies.executor import executor_for
from harness.studies.runner import (DEFAULT_REPETITIONS, DamBreakOptions, SpacingPreset, check_options,
                                    dam_break_scenes, open_study, run_plan)
from harness.scene import BODY_FORCE, WALL_EFFECTS, Scene, with_effects, with_params
from harness.schedule import clamp_steps
from harness.analysis.stats import warn_few_repetitions
from harness.study import RUN_COLUMNS, Study, StudyOutput

PILOT_STEPS = 5
COLUMNS = (*RUN_COLUMNS, "effect_set")
FULL_SET = "all"



def effect_sets(scheme: Scheme) -> dict[str, tuple[str, ...]]:
    """The subsets of a scheme's effects worth timing, by name, from its row of the driver's
    table (--list-flags): "all" first (its own "all", the base of the shares); each pair term
    left out in turn, but not pressure where boundary particles are the walls (they act only
    through it: without it the fluid falls through them); the scheme's other kind of wall in
    place of its own; the body force and walls alone (no pair loop runs); none."""
    full = scheme.all
    sets: dict[str, tuple[str, ...]] = {FULL_SET: full}
    for effect in full:
        if effect == BODY_FORCE or effect in WALL_EFFECTS:
            continue
        if effect == "pressure" and "boundary_particles" in full:
            continue
        sets[f"no {effect}"] = tuple(other for other in full if other != effect)
    for wall in (kind for kind in WALL_EFFECTS if kind in full):
        for other in (kind for kind in WALL_EFFECTS if kind != wall and kind in scheme.effects):
            sets[f"{other} for {wall}"] = tuple(other if effect == wall else effect for effect in full)
    if "walls" in scheme.effects:
        sets[f"{BODY_FORCE}+walls"] = (BODY_FORCE, "walls")
    sets["none"] = ()
    return sets


# Fill spacings of 197 and 407 points a side in the dam breaks' 0.5-wide column.
EFFECT_PRESETS = {
    "quick": SpacingPreset(2.5385e-3, DEFAULT_REPETITIONS, "dam breaks of n = 38809, 5 repetitions"),
    "full": SpacingPreset(1.2308e-3, 7, "dam breaks of n = 165649, 7 repetitions"),
}


@dataclass(frozen=True, kw_only=True)
class EffectSweepConfig(DamBreakOptions):
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="effects")
    variants: tuple[str, ...] = option("--variants", "comma list", default=(), parse=names,
                                       default_text="every O(n) variant, by the registry's cost_exponent")
    steps: int | None = option("--steps", "timed steps per run", default=None, parse=int,
                               default_text="from a pilot run per scheme and variant")


def default_variants(registry: Registry) -> tuple[str, ...]:
    """The O(n) variants: an O(n^2) one takes minutes per step at these sizes."""
    return registry.linear()


@dataclass(frozen=True)
class _Case:
    """One (scheme's scene, variant): its step count and speed of sound from the pilot."""

    scene: Scene
    variant: str
    steps: int
    n: int
    c0: float | None


def run_effect_sweep(config: EffectSweepConfig, progress: bool = True,
                     resume: Study | None = None) -> tuple[Path, pd.DataFrame, bool]:
    """Run the sweep into a new study folder (or finish the interrupted one `resume`, with the
    steps, n and speed of sound its pilots found); returns (folder, rows, interrupted)."""
    driver, scenes, variants, output = _set_up(config)
    warn_few_repetitions(config.repetitions)
    piloted = resume.meta["settings"].get("pilots", {}) if resume is not None else {}
    cases = [_Case(scene, variant, **piloted[f"{scene.name}/{variant}"]) if f"{scene.name}/{variant}" in piloted
             else _pilot(config, driver, scene, variant) for scene in scenes for variant in variants]
    sets = {scene.scheme: effect_sets(driver.flags.scheme(scene.scheme)) for scene in scenes}
    plan = [(repetition, case, label) for repetition in range(config.repetitions) for case in cases
            for label in sets[case.scene.scheme]]
    settings = {**config.settings(), "cores": physical_cores(),
                "effect_sets": {scheme: {k: list(v) for k, v in labelled.items()} for scheme, labelled in sets.items()},
                "pilots": {f"{case.scene.name}/{case.variant}": {"steps": case.steps, "n": case.n, "c0": case.c0}
                           for case in cases}}
    writer, done = open_study(output, "effect_sweep", settings, config.repo_root, resume, COLUMNS)
    cores = physical_cores()

    def run_one(item: tuple[int, _Case, str], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, case, label = item
        scene = with_effects(case.scene, sets[case.scene.scheme][label])
        if case.c0 is not None:
            scene = with_params(scene, c0=case.c0)
        point = Point(config.name, scene, case.variant, scene.params["h"], case.n, 1, case.steps,
                      config.warmup, repetition)
        row, build = run_point(point, driver, cores, config.timeout, bar)
        row["effect_set"] = label
        return row, build

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(scheme=item[1].scene.scheme, variant=item[1].variant,
                                                   effect_set=item[2], repetition=item[0]), progress, done,
                                 executor=executor_for(config))
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def _set_up(config: EffectSweepConfig) -> tuple[Driver, list[Scene], tuple[str, ...], StudyOutput]:
    output = check_options(config)
    driver = Driver.load(config.binary)
    scenes = dam_break_scenes(config, driver)
    variants = config.variants or default_variants(driver.registry)
    driver.registry.check(variants)
    return driver, scenes, tuple(variants), output


def _pilot(config: EffectSweepConfig, driver: Driver, scene: Scene, variant: str) -> _Case:
    """Steps for about target_seconds with every effect on, from an untimed run that also
    gives the scene's n and speed of sound."""
    command = driver.command(scene, variant, steps=PILOT_STEPS, warmup=config.warmup)
    try:
        pilot = driver.run(command, config.timeout, env=openmp_environment(1))
    except RunError as exc:
        raise RunError(f"pilot run of {variant} on {scene.name}: {exc}", exc.returncode, exc.result,
                       exc.stderr) from exc
    per_step = pilot["seconds"] / max(pilot["steps"], 1)
    steps = config.steps or clamp_steps(config.target_seconds / per_step, config.min_steps, config.max_steps)
    return _Case(scene, variant, steps, int(pilot["n"]), pilot.get("c0"))
