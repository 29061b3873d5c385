"""What every study shares (sweep-n, sweep-threads, and the studies that
come after them): the options and their checks, the set-up (the driver, the
scene, the variants), and the loop that runs the planned points with a
progress bar, appends each row to runs.csv as it ends and turns Ctrl-C into
an interrupted, still readable study."""

from __future__ import annotations

import dataclasses
import math
import signal
import sys
import threading
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import Driver
from harness.errors import HarnessInputError, check_positive, check_timeout
from harness.files import portable
from harness.options import names, option, paths
from harness.provenance import physical_cores, settle
from harness.registry import Registry
from harness.scene import Scene, load_scene, scene_at_h
from harness.analysis.stats import MIN_REPETITIONS_FOR_INTERVAL
from harness.study import RUN_COLUMNS, Study, StudyError, StudyOutput, StudyWriter, check_study_output
from harness.studies.executor import Executor, ExecutorOptions, LocalExecutor, SubmitError, executor_for

DEFAULT_REPETITIONS = MIN_REPETITIONS_FOR_INTERVAL
DEFAULT_TARGET_SECONDS = 0.3
DEFAULT_MIN_STEPS = 10
DEFAULT_MAX_STEPS = 2000
DEFAULT_WARMUP = 2
DEFAULT_TIMEOUT = 3600.0
DEFAULT_SCENE = REPO_ROOT / "scenes" / "dam_break.toml"

Item = TypeVar("Item")


# A machine with more than this many threads runnable on average over the last minute, before a
# study's timed runs start, is busy: something else shares the cores the runs will time.
BUSY_BEFORE = 1.0


def wait_quiet_option() -> Any:
    """--wait-quiet, the same field in every timed study's config."""
    return option("--wait-quiet", "wait up to this many seconds for a quiet machine (1-minute load average at most "
                  f"{BUSY_BEFORE:g}) before the timed runs", default=0.0, parse=float)


@dataclass(frozen=True, kw_only=True)
class StudyOptions(ExecutorOptions):
    """The options of every study; a study's config adds its own, and redefines a field where
    its default or its help differs (harness/options.py: each field is its option). Where
    the runs go: ExecutorOptions (harness/studies/executor.py)."""

    scene_path: Path = option("--scene", "scene", default=DEFAULT_SCENE, parse=Path,
                              default_text="scenes/dam_break.toml")
    binary: Path
    results_dir: Path = option("--results-dir", "parent of the study folder", default=REPO_ROOT / "results",
                               parse=Path, default_text="results/")
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="study")
    variants: tuple[str, ...] = option("--variants", "comma list", default=(), parse=names,
                                       default_text="every registered variant")
    repetitions: int = option("--repetitions", "fresh processes per point", default=DEFAULT_REPETITIONS, parse=int,
                              preset=True)
    steps: int | None = option("--steps", "fixed timed steps for every point", default=None, parse=int,
                               default_text="from the schedule")
    target_seconds: float = option("--target-seconds", "timed seconds each run aims at",
                                   default=DEFAULT_TARGET_SECONDS, parse=float)
    min_steps: int = DEFAULT_MIN_STEPS
    max_steps: int = DEFAULT_MAX_STEPS
    warmup: int = option("--warmup", "untimed steps before the timed ones", default=DEFAULT_WARMUP, parse=int)
    timeout: float = option("--timeout", "seconds per driver run", default=DEFAULT_TIMEOUT, parse=float)
    wait_quiet: float = wait_quiet_option()
    repo_root: Path = REPO_ROOT

    def settings(self) -> dict[str, Any]:
        """Every option as stored in meta.json (paths relative to the repository)."""
        return {item.name: portable(getattr(self, item.name), self.repo_root)
                for item in dataclasses.fields(self) if item.name not in ("binary", "repo_root")}


DEFAULT_SCENES = (REPO_ROOT / "scenes/dam_break.toml", REPO_ROOT / "scenes/dam_break_wcsph.toml")


@dataclass(frozen=True)
class SpacingPreset:
    spacing: float  # the fill spacing h / spacing_factor, one for every scheme (their n can differ by a row)
    repetitions: int
    description: str


@dataclass(frozen=True, kw_only=True)
class DamBreakOptions(StudyOptions):
    """The options of a study of one dam break per scheme at one fill spacing: scene_paths replaces
    StudyOptions' one scene."""

    scene_path: Path | None = None
    scene_paths: tuple[Path, ...] = option("--scenes", "comma list of scene files, one per scheme",
                                           default=DEFAULT_SCENES, parse=paths,
                                           default_text="scenes/dam_break.toml,scenes/dam_break_wcsph.toml")
    spacing: float = option("--spacing", "fill spacing h/spacing_factor, one for every scheme (the schemes fill differently, so their n can differ by a row)", parse=float,
                            preset=True)


def dam_break_scenes(options: DamBreakOptions, driver: Driver) -> list[Scene]:
    """The scenes at the options' spacing; HarnessInputError for an empty or repeated list."""
    if not options.scene_paths:
        raise HarnessInputError("the scene list is empty")
    if not options.spacing > 0:
        raise HarnessInputError(f"--spacing must be > 0, got {options.spacing}")
    scenes = []
    for path in options.scene_paths:
        scene = load_scene(Path(path), driver.flags)
        scenes.append(scene_at_h(scene, options.spacing * scene.params["spacing_factor"]))
    if len({scene.name for scene in scenes}) < len(scenes):
        raise HarnessInputError("--scenes names one scene twice")
    return scenes


@dataclass(frozen=True)
class StudySetup:
    driver: Driver
    scene: Scene
    variants: tuple[str, ...]
    cores: int
    output: StudyOutput  # checked once, by check_options


def check_options(options: StudyOptions) -> StudyOutput:
    """HarnessInputError for the first option no study can run with; the study's output."""
    for label, value in (("--repetitions", options.repetitions), ("--min-steps", options.min_steps),
                         ("--max-steps", options.max_steps)):
        if value < 1:
            raise HarnessInputError(f"{label} must be >= 1, got {value}")
    if options.warmup < 0:
        raise HarnessInputError(f"--warmup must be >= 0, got {options.warmup}")
    if options.min_steps > options.max_steps:
        raise HarnessInputError(f"--min-steps {options.min_steps} exceeds --max-steps {options.max_steps}")
    if options.steps is not None and options.steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {options.steps}")
    check_positive(("--target-seconds", options.target_seconds))
    check_timeout(options.timeout)
    executor_for(options)  # its checks, before the study makes its folder
    return check_study_output(options.name, options.results_dir)


def set_up(options: StudyOptions, default_variants: Callable[[Registry], tuple[str, ...]]) -> StudySetup:
    """The driver, the scene and the variants to run (the options' or the default ones)."""
    output = check_options(options)
    driver = Driver.load(options.binary)
    scene = load_scene(Path(options.scene_path), driver.flags)
    variants = options.variants or default_variants(driver.registry)
    driver.registry.check(variants)
    return StudySetup(driver, scene, tuple(variants), physical_cores(), output)


def before_runs(writer: StudyWriter) -> None:
    """Wait (up to the study's --wait-quiet seconds) for a quiet machine, record its state in
    meta.json (machine_state.before_runs: the load, what else is busy, how long it waited), and
    warn in one line when it is busy as the timed runs start."""
    state, warning = settle(float(writer.meta["settings"].get("wait_quiet") or 0), BUSY_BEFORE, physical_cores(),
                            say=lambda line: print(line, file=sys.stderr))
    writer.note_state("before_runs", state)
    if warning:
        print(f"harness: warning: {warning}", file=sys.stderr)


def open_study(output: StudyOutput, kind: str, settings: dict[str, Any], repo_root: Path,
               resume: Study | None = None, columns: tuple[str, ...] = RUN_COLUMNS) -> tuple[StudyWriter, list[dict[str, Any]]]:
    """A new study folder, or with `resume` the interrupted study reopened: the writer, and the
    rows it already has (in plan order from a local run, in the order its jobs ended from a
    cluster: run_plan matches them to the plan either way)."""
    if resume is None:
        return StudyWriter(output, kind, settings, repo_root, columns), []
    if resume.kind != kind:
        raise StudyError(f"{resume.folder}: is a {resume.kind} study, not a {kind} one")
    return StudyWriter.reopen(resume, repo_root), resume.runs.to_dict("records")


def run_plan(writer: StudyWriter, plan: Sequence[Item],
             run_one: Callable[[Item, tqdm], tuple[dict[str, Any], dict[str, Any] | None]],
             label: Callable[[Item], dict[str, Any]], progress: bool, done: Sequence[dict[str, Any]] = (),
             replay: Callable[[Item, dict[str, Any]], None] | None = None,
             executor: Executor | None = None,
             point: Callable[[Item], Hashable] | None = None) -> tuple[list[dict[str, Any]], bool]:
    """Run every planned item, each row appended to runs.csv as it ends: here in plan order,
    or on the cluster as each job ends (`executor`: executor_for(the study's config);
    harness/studies/executor.py), one job per `point` (default: the label without the
    repetition), its items in plan order.

    `done` are the rows a resumed study already has: each must be one of the plan's items (each
    label's values are the row's columns), `replay` gives each to the study (a schedule learns
    from it as if it had just run), and only the rest of the plan runs.
    Returns every row and whether Ctrl-C stopped the plan (the rows so far stay written).
    """
    executor = executor or LocalExecutor()
    had = match_done(plan, done, label, writer.folder)
    writer.note_plan(len(plan))
    for index in sorted(had):
        if replay is not None:
            replay(plan[index], had[index])
    rows: list[dict[str, Any]] = list(done)
    if executor.local:
        before_runs(writer)
    missing = [item for index, item in enumerate(plan) if index not in had]
    try:
        with tqdm(total=len(plan), initial=len(done), desc=f"sweep {writer.meta['study']}", unit="run",
                  file=sys.stderr, disable=not progress) as bar:
            for _, row, build in executor.run(missing, run_one, label, bar, writer.folder, point):
                row = {"study": writer.meta["study"], **row}  # a job that ended without its run has none
                writer.append(row, build)
                rows.append(row)
                bar.update()
    except KeyboardInterrupt:
        ignore_further_interrupts()
        return rows, True
    except SubmitError:
        if not rows:  # a new study that the cluster refused: nothing ran, no folder stays
            writer.discard()
        raise
    return rows, False


def ignore_further_interrupts() -> None:
    """After the first Ctrl-C the study is being closed (its rows written, its meta marked
    interrupted, its summary printed): a second one must not kill the harness half-way through
    that (a key held down sends several). Only the main thread may set a handler."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def match_done(plan: Sequence[Item], done: Sequence[dict[str, Any]], label: Callable[[Item], dict[str, Any]],
               folder: Path) -> dict[int, dict[str, Any]]:
    """{plan index: its row} for the rows a study has; StudyError unless each row is one of
    its plan's items (in plan order, as a local study writes them, or in any order, as jobs
    end on a cluster), none of them twice."""
    if len(done) > len(plan):
        raise StudyError(f"{folder}: runs.csv has {len(done)} rows, its settings plan {len(plan)}")
    labels = [label(item) for item in plan]
    taken: set[int] = set()
    had: dict[int, dict[str, Any]] = {}
    for index, row in enumerate(done):
        # A local study's rows are its plan's first items: row i is item i, found at once.
        match = index if index not in taken and _matches(row, labels[index]) else \
            next((at for at in range(len(plan)) if at not in taken and _matches(row, labels[at])), None)
        if match is None:
            shown = ", ".join(f"{key}={row.get(key)}" for key in labels[0] if key in row) if labels else ""
            raise StudyError(f"{folder}: runs.csv row {index + 1} ({shown}) is none of its settings' planned runs, "
                             "or one of them twice: not a study these settings made")
        taken.add(match)
        had[match] = row
    return had


def _matches(row: dict[str, Any], planned: dict[str, Any]) -> bool:
    return all(_same(row[key], value) for key, value in planned.items() if key in row)


def _same(stored: Any, planned: Any) -> bool:
    if isinstance(planned, (int, float)) and not isinstance(planned, bool):
        try:
            return math.isclose(float(stored), float(planned), rel_tol=1e-9)
        except (TypeError, ValueError):
            return False
    return str(stored) == str(planned)
