"""`python -m harness sweep-n`: time per step against particle count.

The scene (the dam break by default) is run at several smoothing lengths h;
the fill spacing is h/1.3, so n grows like 1/h^2. The time step shrinks with
h, dt = dt_scene * h / h_scene: at a fixed geometry the pair accelerations
grow like 1/h, so a fixed dt that is stable at h = 0.05 throws particles
out of the box at h = 0.002 within tens of steps (measured), while dt ~ h
keeps a dt^2 / h, the step's displacement in units of h, the same at every
size. Every (h, variant, repetition) is a fresh driver process, repetitions
interleaved (all of rep 0, then all of rep 1, ...) so slow drift of the
machine spreads over every point instead of biasing one. Steps per point are
chosen per variant (harness/schedule.py) to give each run about the same
timed work; points over the time budget are skipped and recorded as such.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Sequence
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import RunError, check_variants, list_variants, run_driver
from harness.errors import HarnessInputError
from harness.files import check_writable_dir, write_atomically, write_text_atomically
from harness.fit import DEFAULT_MIN_N, FitError, SlopeFit, loglog_slope
from harness.particles import load_particles
from harness.plot import plot_n_sweep
from harness.provenance import provenance, utc_now
from harness.schedule import StepSchedule
from harness.scene import NAME_PATTERN, Scene, driver_command, load_scene, with_params, write_initial_state

# n = 169 ... 165649 for the dam break. naive costs ~0.7 ns per n^2 pair
# candidate per step on the 2-core development Xeon, so it reaches n = 38809
# (10 steps, ~9 s) within the quick point budget and is skipped beyond; the
# binned variants cost ~150 ns per particle-step and run every point.
DEFAULT_HS = (0.05, 0.035, 0.025, 0.018, 0.0125, 0.009, 0.0065, 0.0047, 0.0033, 0.0023, 0.0016)
FULL_HS = DEFAULT_HS + (0.0011, 0.00065)
DEFAULT_REPETITIONS = 3


@dataclass(frozen=True)
class Preset:
    """A named sweep size; explicit --h / --repetitions override it."""

    hs: tuple[float, ...]
    repetitions: int
    point_budget: float
    description: str


# `make sweep` runs `--preset $(SWEEP)`, quick by default.
PRESETS = {
    "quick": Preset(DEFAULT_HS, DEFAULT_REPETITIONS, 12.0,
                    "n = 169..165649, 3 repetitions, 12 s point budget: a few minutes"),
    "full": Preset(FULL_HS, 5, 60.0, "n up to 1.0e6, 5 repetitions, 60 s point budget: about half an hour"),
}
# The first (smallest) point of a variant has no history to predict from:
# it runs clamp(pair_budget / n^2) steps, safe even for an O(n^2) variant.
DEFAULT_PAIR_BUDGET = 2e8
DEFAULT_MIN_STEPS = 10
DEFAULT_MAX_STEPS = 2000
DEFAULT_TARGET_SECONDS = 0.4
# mass normalisation and the --init-only fill use this variant when it is
# registered: naive's O(n^2) density would dominate set-up at large n.
INIT_VARIANT = "binned"
LEADING_COLUMNS = (
    "variant",
    "scene",
    "h",
    "n",
    "steps",
    "threads",
    "repetition",
    "seconds",
    "seconds_per_step",
    "ns_per_particle_step",
    "status",
    "precision",
)
FIT_NOTE = (
    "OLS of log(seconds_per_step) on log(n) over every repetition with status ok and n >= min_n; "
    "below min_n the O(n) integrator and per-step overheads flatten the curve"
)


@dataclass(frozen=True)
class SweepConfig:
    scene_path: Path
    binary: Path
    results_dir: Path
    reports_dir: Path
    variants: tuple[str, ...] = ()
    hs: tuple[float, ...] = DEFAULT_HS
    repetitions: int = DEFAULT_REPETITIONS
    point_budget: float = 12.0
    target_seconds: float = DEFAULT_TARGET_SECONDS
    name: str = "n_sweep"
    threads: int = 1
    pair_budget: float = DEFAULT_PAIR_BUDGET
    min_steps: int = DEFAULT_MIN_STEPS
    max_steps: int = DEFAULT_MAX_STEPS
    steps: int | None = None
    min_n: float = DEFAULT_MIN_N
    timeout: float = 3600.0
    repo_root: Path = REPO_ROOT

    @property
    def csv_path(self) -> Path:
        return Path(self.results_dir) / f"{self.name}.csv"

    @property
    def fit_path(self) -> Path:
        return Path(self.results_dir) / f"{self.name}_fit.json"

    @property
    def plot_path(self) -> Path:
        return Path(self.reports_dir) / f"{self.name}.png"


@dataclass(frozen=True)
class SweepSize:
    """One size of the sweep: the scene at one h, and its particle count."""

    scene: Scene
    h: float
    n: int


@dataclass(frozen=True)
class SweepPoint:
    """One driver process to run."""

    scene: Scene
    variant: str
    h: float
    n: int
    steps: int
    repetition: int


@dataclass(frozen=True)
class SweepOutcome:
    frame: pd.DataFrame
    fits: dict[str, SlopeFit]
    fit_errors: dict[str, str] = field(default_factory=dict)


def steps_for(n: int, pair_budget: float, min_steps: int, max_steps: int) -> int:
    """Steps giving about `pair_budget` pair candidates (n^2 per step), clamped."""
    return int(min(max(round(pair_budget / n**2), min_steps), max_steps))


def run_n_sweep(config: SweepConfig, progress: bool = True) -> SweepOutcome:
    """Run the sweep, write the CSV, the fit JSON and the plot; return the rows and fits."""
    scenes, variants = validate_config(config)
    sizes = measure_sizes(config, scenes, variants)
    meta = provenance(config.repo_root)
    schedule = StepSchedule(
        target_seconds=config.target_seconds,
        point_budget=config.point_budget,
        min_steps=config.min_steps,
        max_steps=config.max_steps,
        first_point_steps=steps_for(sizes[0].n, config.pair_budget, config.min_steps, config.max_steps),
        fixed_steps=config.steps,
    )
    rows = []
    total = len(sizes) * len(variants) * config.repetitions
    with tqdm(total=total, desc=f"sweep {config.name}", unit="run", file=sys.stderr, disable=not progress) as bar:
        for repetition in range(config.repetitions):
            for size in sizes:
                for variant in variants:
                    bar.set_postfix(variant=variant, n=size.n, rep=repetition)
                    rows.append(_run_planned(size, variant, repetition, schedule, config, meta, bar))
                    bar.update()
    frame = results_frame(rows)
    write_atomically(config.csv_path, lambda tmp: frame.to_csv(tmp, index=False))
    outcome = fit_variants(frame, config.min_n)
    write_text_atomically(config.fit_path, json.dumps(_fit_record(config, outcome), indent=2) + "\n")
    fitted_rows = frame[frame["status"] == "ok"]
    plot_n_sweep(fitted_rows, outcome.fits, config.plot_path, title=f"{scenes[0].name}: time per step vs n")
    return outcome


def validate_config(config: SweepConfig) -> tuple[list[Scene], tuple[str, ...]]:
    """Check everything that can be checked before the first run.

    Returns one scene per h (dt scaled with h) and the variants to run: the
    configured ones, or every registered variant when none are configured.
    """
    if not config.hs:
        raise HarnessInputError("the h list is empty")
    for label, value in (("--repetitions", config.repetitions), ("--threads", config.threads),
                         ("--min-steps", config.min_steps), ("--max-steps", config.max_steps)):
        if value < 1:
            raise HarnessInputError(f"{label} must be >= 1, got {value}")
    if config.min_steps > config.max_steps:
        raise HarnessInputError(f"--min-steps {config.min_steps} exceeds --max-steps {config.max_steps}")
    if config.steps is not None and config.steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {config.steps}")
    for label, value in (("--pair-budget", config.pair_budget), ("--point-budget", config.point_budget),
                         ("--target-seconds", config.target_seconds)):
        if not value > 0:
            raise HarnessInputError(f"{label} must be > 0, got {value}")
    if not NAME_PATTERN.fullmatch(config.name):
        raise HarnessInputError(f"--name must be letters, digits, '_' or '-', got {config.name!r}")
    if len(set(config.hs)) != len(config.hs):
        raise HarnessInputError(f"the h list repeats a value: {list(config.hs)}")
    scene = load_scene(Path(config.scene_path))
    scenes = [with_params(scene, h=h, dt=scene.params.dt * h / scene.params.h) for h in config.hs]
    for folder in (config.results_dir, config.reports_dir):
        try:
            check_writable_dir(Path(folder))
        except OSError as exc:
            raise HarnessInputError(f"cannot write to {folder}: {exc.strerror or exc}") from exc
    registered = tuple(list_variants(config.binary))
    variants = config.variants or registered
    check_variants(config.binary, variants)
    return scenes, variants


def measure_sizes(config: SweepConfig, scenes: list[Scene], variants: Sequence[str]) -> list[SweepSize]:
    """n at every h from an --init-only run, smallest n first (the schedule predicts upwards)."""
    registered = list_variants(config.binary)
    init_variant = INIT_VARIANT if INIT_VARIANT in registered else variants[0]
    sizes = []
    with tempfile.TemporaryDirectory(prefix="sphbench-init-") as folder:
        for index, (scene, h) in enumerate(zip(scenes, config.hs)):
            path = Path(folder) / f"init-{index}.npy"
            write_initial_state(scene, config.binary, path, timeout=config.timeout, variant=init_variant)
            sizes.append(SweepSize(scene, h, len(load_particles(path))))
    return sorted(sizes, key=lambda size: size.n)


def _run_planned(size: SweepSize, variant: str, repetition: int, schedule: StepSchedule,
                 config: SweepConfig, meta: dict[str, Any], bar: tqdm) -> dict[str, Any]:
    """Run one point as the schedule says, or record it as skipped."""
    plan = schedule.plan(variant, size.n)
    if plan.skipped:
        return dict(variant=variant, scene=size.scene.name, h=size.h, n=size.n, steps=0,
                    threads=config.threads, repetition=repetition, status="skipped",
                    skip_reason=plan.reason, **meta)
    point = SweepPoint(size.scene, variant, size.h, size.n, plan.steps, repetition)
    row = _run_point(point, config, meta, bar)
    if repetition == 0 and row.get("status") == "ok":
        schedule.record(variant, size.n, row["seconds_per_step"])
    return row


def results_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """Rows as a frame, the documented columns first and the rest in first-seen order."""
    frame = pd.DataFrame(rows)
    leading = [column for column in LEADING_COLUMNS if column in frame.columns]
    return frame[leading + [column for column in frame.columns if column not in leading]]


def fit_variants(frame: pd.DataFrame, min_n: float) -> SweepOutcome:
    """One log-log fit per variant over its ok rows; variants that cannot be fitted say why."""
    fits, errors = {}, {}
    for variant, rows in frame.groupby("variant", sort=True):
        try:
            fits[str(variant)] = loglog_slope(rows[rows["status"] == "ok"], min_n=min_n)
        except FitError as exc:
            errors[str(variant)] = str(exc)
    return SweepOutcome(frame, fits, errors)


def flatten_result(result: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """The driver's JSON line as flat CSV columns.

    Nested tables become prefix_key; [x, y] pairs become key_x, key_y; lists of
    names (effects) become one comma-joined string.
    """
    flat: dict[str, Any] = {}
    for key, value in result.items():
        name = prefix + key
        if isinstance(value, dict):
            flat.update(flatten_result(value, prefix=name + "_"))
        elif isinstance(value, list) and all(isinstance(item, str) for item in value):
            flat[name] = ",".join(value)
        elif isinstance(value, list) and len(value) == 2:
            flat[name + "_x"], flat[name + "_y"] = value
        elif isinstance(value, list):
            flat[name] = json.dumps(value)
        else:
            flat[name] = value
    return flat


def describe_outcome(outcome: SweepOutcome) -> str:
    lines = [f"{variant}: {fit.describe()}" for variant, fit in outcome.fits.items()]
    lines += [f"{variant}: no fit: {error}" for variant, error in outcome.fit_errors.items()]
    return "\n".join(lines)


def _run_point(point: SweepPoint, config: SweepConfig, meta: dict[str, Any], bar: tqdm) -> dict[str, Any]:
    command = driver_command(point.scene, config.binary, point.variant, steps=point.steps,
                             extra=["--threads", str(config.threads)])
    date = utc_now().isoformat(timespec="seconds")
    started = time.monotonic()
    try:
        result = run_driver(command, config.timeout)
    except RunError as exc:
        if not exc.unstable:
            raise RunError(f"sweep point h={point.h:g} variant={point.variant}: {exc}",
                           exc.returncode, exc.result, exc.stderr) from exc
        # An unstable run is kept as a row (its status says so) but never fitted.
        bar.write(f"warning: h={point.h:g} n={point.n} {point.variant} rep {point.repetition}: {exc}",
                  file=sys.stderr)
        result = exc.result
    wall = time.monotonic() - started
    row = flatten_result(result)
    steps = row.get("steps") or 0
    row.update(meta)
    row.update(
        scene=point.scene.name,
        h=point.h,
        repetition=point.repetition,
        seconds_per_step=row["seconds"] / steps if steps else float("nan"),
        wall_seconds=wall,
        date=date,
    )
    return row


def _fit_record(config: SweepConfig, outcome: SweepOutcome) -> dict[str, Any]:
    return {
        "name": config.name,
        "scene": str(config.scene_path),
        "x": "n",
        "y": "seconds_per_step",
        "min_n": config.min_n,
        "note": FIT_NOTE,
        "fits": {variant: fit.to_dict() for variant, fit in outcome.fits.items()},
        "errors": outcome.fit_errors,
        "csv": str(config.csv_path),
        "plot": str(config.plot_path),
    }
