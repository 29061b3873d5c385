"""`sphbench ab` (`make compare BASE=<rev> [HEAD=<rev>]`): did a commit make the code faster?

Two builds of the driver run the same points in one study: BASE, a commit built in a git
worktree under build/ab/ (kept for the next time), and HEAD, the working tree as it is (or
another commit, in its worktree). `--base-make` and `--head-make` set make variables for a
side's build, so one commit built two ways (a compile flag, a build slowed on purpose)
compares the same way.

The points are the n sweep's (harness/studies/sweep.py): the scene at each h, each variant,
each repetition a fresh process, steps from the same schedule for both sides. With
`--developed-from` a ladder or skin study's developed states instead (harness/studies/developed.py):
each scheme's dam break at that study's n, mid-flow, every O(n) variant by default, each
(scheme, variant) timing the steps one pilot of the head build chose (`make perf-check`). The two sides
alternate process by process, and which goes first alternates with the repetition (base, head;
head, base; ...), so slow drift of the machine falls on both alike (Hoefler & Belli,
"Scientific benchmarking of parallel computing systems", SC15, rule 9: interleave what you
compare). Each row names its side and its build's commit. The comparison is `sphbench
compare`'s (harness/analysis/comparison.py), base as A and head as B, but paired: a
repetition's two runs ran back to back, so the test is on their ratios (compare_sides), which
a slow spell of the machine, falling on both runs of a pair, leaves as they are.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Sequence
from typing import Any

from tqdm import tqdm

from harness.build import REGISTRY, REPO_ROOT, build_revision, ensure_built, resolve_revision, variants_at
from harness.driver import Driver, RunError
from harness.errors import HarnessInputError
from harness.files import portable
from harness.options import floats, fraction, option
from harness.provenance import git_state
from harness.schedule import StepSchedule, steps_for
from harness.analysis.comparison import DEFAULT_THRESHOLD
from harness.studies.developed import (Developed, check_same_flow, check_source, developed_scenes, pilot_steps,
                                        source_scenes)
from harness.studies.points import Point, run_point, skipped_row
from harness.studies.executor import executor_for
from harness.studies.runner import DEFAULT_MAX_STEPS, DEFAULT_MIN_STEPS, StudyOptions, open_study, run_plan, set_up
from harness.studies.sweep import DEFAULT_PAIR_BUDGET, SweepSize, measure_sizes
from harness.scene import Scene, scene_at_h
from harness.study import RUN_COLUMNS, Study

COLUMNS = (*RUN_COLUMNS, "side")
SIDES = ("base", "head")
# n = 169 ... 38809 for the dam break: every variant but the O(n^2) one at every size within a
# few minutes for both sides.
DEFAULT_HS = (0.05, 0.018, 0.0065, 0.0033)
DEFAULT_WORKTREES = REPO_ROOT / "build" / "ab"
# The pairs are tested with the signed-rank test, whose smallest two-sided p is 2 / 2^pairs:
# 0.0625 at 5 pairs, 0.0156 at 7 (one pair the other way round still gives 0.031).
DEFAULT_PAIRS = 7
MIN_PAIRS = 6


def make_variables(text: str) -> tuple[str, ...]:
    """'NAME=VALUE ...' (shell-quoted) as make's command-line variables."""
    try:
        words = tuple(shlex.split(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc}: {text!r}") from None
    bad = [word for word in words if "=" not in word or not word.split("=", 1)[0].isidentifier()]
    if bad:
        raise argparse.ArgumentTypeError(f"make variables are NAME=VALUE, got {bad[0]!r}")
    return words


@dataclass(frozen=True, kw_only=True)
class AbConfig(StudyOptions):
    binary: Path | None = None  # built here, from the sides
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="ab")
    base: str = option("--base", "the commit to compare against (a hash, branch, tag or HEAD~1), built in a git "
                       "worktree under build/ab/", default="HEAD")
    head: str | None = option("--head", "the commit to compare (default: the working tree as it is, built by make)",
                              default=None, default_text="the working tree")
    base_make: tuple[str, ...] = option("--base-make", "make variables for the base build, shell-quoted, e.g. "
                                        "\"CFLAGS_COMMON='-std=c11 -O1 -fopenmp'\"", default=(), parse=make_variables,
                                        default_text="none")
    head_make: tuple[str, ...] = option("--head-make", "make variables for the head build (with --head: the working "
                                        "tree builds as the Makefile says)", default=(), parse=make_variables,
                                        default_text="none")
    precision: str = option("--precision", "which build both sides run", default="float",
                            choices=("float", "double"))
    hs: tuple[float, ...] = option("--h", "comma list of h", default=DEFAULT_HS, parse=floats)
    point_budget: float = option("--point-budget", "skip a point whose predicted timed seconds exceed this",
                                 default=6.0, parse=float)
    threads: int = option("--threads", "threads per run", default=1, parse=int)
    threshold: float = option("--threshold", "change that counts, as 5% or 0.05", default=DEFAULT_THRESHOLD,
                              parse=fraction, default_text=f"{DEFAULT_THRESHOLD:.0%}")
    worktrees: Path = option("--worktrees", "where the commits' worktrees are built", default=DEFAULT_WORKTREES,
                             parse=Path, default_text="build/ab/")
    repetitions: int = option("--repetitions", "pairs of fresh processes (one per side) per point; 6 or more for "
                              "a significant verdict", default=DEFAULT_PAIRS, parse=int)
    developed_from: Path | None = option("--developed-from", "a ladder or skin study folder: both builds time its "
                                         "developed states (each scheme's dam break at its n, mid-flow; every O(n) "
                                         "variant by default) instead of the scene at each --h", default=None,
                                         parse=Path)
    min_steps: int = DEFAULT_MIN_STEPS
    max_steps: int = DEFAULT_MAX_STEPS


@dataclass(frozen=True)
class Side:
    name: str
    driver: Driver
    commit: str | None
    dirty: bool | None
    source: str  # what was built: "working tree" or the worktree's folder


def build_sides(config: AbConfig) -> tuple[AbConfig, dict[str, Side]]:
    """Both drivers, and the config with the revisions resolved to commits (so that a resume
    builds exactly these, wherever HEAD has moved since)."""
    root = config.repo_root
    if config.head_make and config.head is None:
        raise HarnessInputError("--head-make needs --head: the working tree is built as the Makefile says")
    base_commit = resolve_revision(root, config.base)
    head_commit = resolve_revision(root, config.head) if config.head is not None else None
    config = dataclasses.replace(config, base=base_commit, head=head_commit)
    for name, commit in (("base", base_commit), ("head", head_commit)):
        if commit is not None:
            _check_registry(root, name, commit, config.variants)
    try:
        Path(config.worktrees).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessInputError(f"--worktrees {config.worktrees}: {exc.strerror or exc}") from exc
    base = build_revision(root, base_commit, config.worktrees, config.precision, config.base_make)
    sides = {"base": Side("base", _driver(base.binary, base_commit), base_commit, False, str(base.worktree))}
    if head_commit is None:
        commit, dirty = git_state(root)
        sides["head"] = Side("head", Driver.load(ensure_built(root)[config.precision]), commit, dirty, "working tree")
    else:
        head = build_revision(root, head_commit, config.worktrees, config.precision, config.head_make)
        sides["head"] = Side("head", _driver(head.binary, head_commit), head_commit, False, str(head.worktree))
    return config, sides


def _driver(binary: Path, commit: str) -> Driver:
    """The driver a commit built; HarnessInputError where it does not describe itself as this
    harness reads it (a commit from before its --list-flags or --list-variants)."""
    try:
        return Driver.load(binary)
    except RunError as exc:
        raise HarnessInputError(f"the driver of {commit[:12]} is too old for this harness (its --list-flags or "
                                f"--list-variants lacks what ab reads: {str(exc).split(' (rebuild')[0]}); compare "
                                "commits from after the flag table and the registry's JSON") from exc


@dataclass(frozen=True)
class Case:
    """What a point runs: the scene at one h and its n, or a developed state of it."""

    scene: Scene
    h: float
    n: int
    developed: Developed | None = None


def run_ab(config: AbConfig, progress: bool = True, resume: Study | None = None) -> tuple[Path, bool]:
    """Run both builds over the points, alternating; returns (folder, interrupted)."""
    if config.threads < 1:
        raise HarnessInputError(f"--threads must be >= 1, got {config.threads}")
    if not config.hs:
        raise HarnessInputError("the h list is empty")
    if not 0 <= config.threshold < 1:
        raise HarnessInputError(f"--threshold must be in [0, 1), got {config.threshold}")
    developed = config.developed_from is not None
    if developed:
        check_source(Path(config.developed_from), config.precision)  # before any build
    config, sides = build_sides(config)
    setup = set_up(dataclasses.replace(config, binary=sides["head"].driver.binary),
                   default_variants=lambda registry: registry.linear() if developed else registry.names)
    if not config.variants:
        setup = dataclasses.replace(setup, variants=_shared_variants(sides, setup.variants))
    for side in sides.values():
        _check_variants(side, setup.variants)
    if config.repetitions < MIN_PAIRS:
        print(f"harness: warning: {config.repetitions} pair{'s' if config.repetitions != 1 else ''}: fewer than "
              f"{MIN_PAIRS}, so the signed-rank test cannot reach p < 0.05 and every verdict will be no change",
              file=sys.stderr)
    settings = {**config.settings(),
                "sides": {name: {"commit": side.commit, "dirty": side.dirty,
                                 "built_in": portable(side.source, config.repo_root),
                                 "make_variables": list(config.base_make if name == "base" else config.head_make)}
                          for name, side in sides.items()}}
    head = sides["head"].driver
    if developed:
        scenes, theirs = source_scenes(Path(config.developed_from), head)
        for scene in scenes:
            check_same_flow(scene, head, sides["base"].driver, f"commit {(sides['base'].commit or '')[:12]}")
        with developed_scenes(head, scenes, "", 0.0, config.timeout, config.developed_from,
                              theirs) as (states, keep):
            # A resumed study times the steps its pilots chose, not new pilots'.
            piloted = (resume.meta.get("settings") or {}).get("pilot_steps", {}) if resume is not None else {}
            fixed = {(scene.name, variant): config.steps or piloted.get(f"{scene.name}/{variant}") or pilot_steps(
                head, scene, variant, states[scene.name], config.warmup, config.target_seconds, config.min_steps,
                config.max_steps, config.timeout) for scene in scenes for variant in setup.variants}
            settings = {**settings, "pilot_steps": {f"{scene}/{variant}": count
                                                    for (scene, variant), count in fixed.items()},
                        "developed": {name: state.settings() for name, state in states.items()}}
            writer, done = open_study(setup.output, "ab", settings, config.repo_root, resume, COLUMNS)
            keep(writer)
        cases = [Case(scene, scene.params["h"], states[scene.name].n, states[scene.name]) for scene in scenes]
        schedule = None
    else:
        scenes = [scene_at_h(setup.scene, h) for h in config.hs]
        sizes = measure_sizes(config, setup, scenes)
        _check_same_sizes(sizes, sides["base"].driver, config.timeout)
        schedule = StepSchedule(target_seconds=config.target_seconds, point_budget=config.point_budget,
                                min_steps=config.min_steps, max_steps=config.max_steps,
                                first_point_steps=steps_for(sizes[0].n, DEFAULT_PAIR_BUDGET, config.min_steps,
                                                            config.max_steps),
                                fixed_steps=config.steps, pair_budget=DEFAULT_PAIR_BUDGET)
        writer, done = open_study(setup.output, "ab", settings, config.repo_root, resume, COLUMNS)
        cases, fixed = [Case(size.scene, size.h, size.n) for size in sizes], {}
    plan = [(repetition, case, variant, side) for repetition in range(config.repetitions) for case in cases
            for variant in setup.variants for side in (SIDES if repetition % 2 == 0 else SIDES[::-1])]

    def run_one(item: tuple[int, Case, str, str], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, case, variant, name = item
        side = sides[name]
        state = case.developed
        if state is not None:
            point = Point(config.name, case.scene, variant, case.h, case.n, config.threads,
                          fixed[(case.scene.name, variant)], config.warmup, repetition, state.state, state.options())
            row, build = run_point(point, side.driver, setup.cores, config.timeout, bar)
            return {**row, "side": name, "git_commit": side.commit}, build
        assert schedule is not None
        steps = schedule.plan(variant, case.n)
        point = Point(config.name, case.scene, variant, case.h, case.n, config.threads, steps.steps or 0,
                      config.warmup, repetition)
        if steps.skipped:
            row, build = skipped_row(point, steps.reason, setup.cores), None
        else:
            row, build = run_point(point, side.driver, setup.cores, config.timeout, bar)
            _learn(schedule, item, row)
        return {**row, "side": name, "git_commit": side.commit}, build

    def replay(item: tuple[int, Case, str, str], row: dict[str, Any]) -> None:
        if schedule is not None:
            schedule.plan(item[2], item[1].n)
            _learn(schedule, item, row)

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(side=item[3], scene=item[1].scene.name, variant=item[2],
                                                   n=item[1].n, repetition=item[0]),
                                 progress, done, replay,
                                 # Both sides of a point share its job (its node), interleaved as planned.
                                 executor=executor_for(config), point=lambda item: (item[1].scene.name, item[2],
                                                                                    item[1].n))
    writer.finish(interrupted)
    return writer.folder, interrupted


def _shared_variants(sides: dict[str, Side], variants: Sequence[str]) -> tuple[str, ...]:
    """The default variants the base build has too, with a note naming those left out (a variant
    added since the base's commit has nothing to compare with)."""
    base = sides["base"]
    left_out = [variant for variant in variants if base.driver.registry.get(variant) is None]
    if left_out:
        print(f"harness: note: the base build (commit {(base.commit or '')[:12]}) has no variant "
              f"{', '.join(left_out)}: left out", file=sys.stderr)
    return tuple(variant for variant in variants if variant not in left_out)


def _check_registry(root: Path, name: str, commit: str, variants: Sequence[str]) -> None:
    """Before any build: each variant asked for is in the commit's registry; HarnessInputError
    naming the side and its commit where not (a variant added after the base's commit)."""
    known = variants_at(root, commit)
    missing = [variant for variant in variants if known is not None and variant not in known]
    if missing:
        raise HarnessInputError(f"the {name} commit {commit[:12]} has no variant {', '.join(map(repr, missing))} in "
                                f"its {REGISTRY} (it lists: {', '.join(known or ())}); choose --variants both "
                                "commits have, or a --base from after the variant was added")


def _check_variants(side: Side, variants: Sequence[str]) -> None:
    """Each variant is one the side's driver has; HarnessInputError naming the side and its
    commit where not (a variant added after the base's commit)."""
    missing = [variant for variant in variants if side.driver.registry.get(variant) is None]
    if missing:
        built = "the working tree" if side.source == "working tree" else f"commit {(side.commit or '')[:12]}"
        raise HarnessInputError(f"the {side.name} build ({built}) has no variant {', '.join(map(repr, missing))} "
                                f"(its driver knows: {', '.join(side.driver.registry.names)}); choose --variants "
                                "both builds have")


def _learn(schedule: StepSchedule, item: tuple[int, Case, str, str], row: dict[str, Any]) -> None:
    """The schedule predicts the steps of larger points from the head's first repetition."""
    repetition, case, variant, name = item
    if repetition == 0 and name == "head" and row.get("status") == "ok":
        schedule.record(variant, case.n, float(row["seconds_per_step"]))


def _check_same_sizes(sizes: list[SweepSize], base: Driver, timeout: float) -> None:
    """Both builds must fill each h with the same particles, or their points are not the same problem."""
    for size in sizes:
        n = base.particle_count(size.scene, timeout)
        if n != size.n:
            raise HarnessInputError(f"at h={size.h:g} the base build fills {n} particles and the head {size.n}: the "
                                    "two builds do not run the same problem, so their times do not compare")
