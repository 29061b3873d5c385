"""`python -m harness sweep-n`: time per step against particle count.

The scene (the dam break by default) is run at several smoothing lengths h;
the fill spacing is h/1.3, so n grows like 1/h^2. Every (h, variant,
repetition) is a fresh driver process, repetitions interleaved (all of rep 0,
then all of rep 1, ...) so slow drift of the machine spreads over every point
instead of biasing one. Each point runs enough steps for roughly a fixed
amount of pair work, so small n are not lost in timer noise and large n do
not take forever.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import RunError, check_variants, run_driver
from harness.errors import HarnessInputError
from harness.files import check_writable_dir, write_atomically, write_text_atomically
from harness.fit import DEFAULT_MIN_N, FitError, SlopeFit, loglog_slope
from harness.particles import load_particles
from harness.plot import plot_n_sweep
from harness.provenance import provenance, utc_now
from harness.scene import NAME_PATTERN, Scene, driver_command, load_scene, with_params, write_initial_state

# n = 169 ... 38809 for the dam break. naive was measured at ~0.7 ns per n^2
# pair candidate per step (1.4 ns per i<j pair) on the 2-core development
# Xeon, so the smallest h (10 steps at n = 38809) takes ~11 s and the whole
# default sweep (3 repetitions) about a minute.
DEFAULT_HS = (0.05, 0.035, 0.025, 0.018, 0.0125, 0.009, 0.0065, 0.0047, 0.0033)
DEFAULT_REPETITIONS = 3


@dataclass(frozen=True)
class Preset:
    """A named sweep size; explicit --h / --repetitions override it."""

    hs: tuple[float, ...]
    repetitions: int
    description: str


# `make sweep` runs `--preset $(SWEEP)`, quick by default.
PRESETS = {
    "quick": Preset(DEFAULT_HS, DEFAULT_REPETITIONS, "n = 169..38809, 3 repetitions: about a minute"),
    "full": Preset(DEFAULT_HS + (0.0025,), 5, "n up to 67600, 5 repetitions: about five minutes"),
}
DEFAULT_PAIR_BUDGET = 2e8
DEFAULT_MIN_STEPS = 10
DEFAULT_MAX_STEPS = 2000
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
    variants: tuple[str, ...] = ("naive",)
    hs: tuple[float, ...] = DEFAULT_HS
    repetitions: int = DEFAULT_REPETITIONS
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
    scenes = validate_config(config)
    points = plan_points(config, scenes)
    meta = provenance(config.repo_root)
    rows = []
    with tqdm(total=len(points), desc=f"sweep {config.name}", unit="run", file=sys.stderr, disable=not progress) as bar:
        for point in points:
            bar.set_postfix(variant=point.variant, n=point.n, rep=point.repetition)
            rows.append(_run_point(point, config, meta, bar))
            bar.update()
    frame = results_frame(rows)
    write_atomically(config.csv_path, lambda tmp: frame.to_csv(tmp, index=False))
    outcome = fit_variants(frame, config.min_n)
    write_text_atomically(config.fit_path, json.dumps(_fit_record(config, outcome), indent=2) + "\n")
    fitted_rows = frame[frame["status"] == "ok"]
    plot_n_sweep(fitted_rows, outcome.fits, config.plot_path, title=f"{scenes[0].name}: time per step vs n")
    return outcome


def validate_config(config: SweepConfig) -> list[Scene]:
    """Check everything that can be checked before the first run; one scene per h."""
    if not config.hs:
        raise HarnessInputError("the h list is empty")
    if not config.variants:
        raise HarnessInputError("the variant list is empty")
    for label, value in (("--repetitions", config.repetitions), ("--threads", config.threads),
                         ("--min-steps", config.min_steps), ("--max-steps", config.max_steps)):
        if value < 1:
            raise HarnessInputError(f"{label} must be >= 1, got {value}")
    if config.min_steps > config.max_steps:
        raise HarnessInputError(f"--min-steps {config.min_steps} exceeds --max-steps {config.max_steps}")
    if config.steps is not None and config.steps < 1:
        raise HarnessInputError(f"--steps must be >= 1, got {config.steps}")
    if not config.pair_budget > 0:
        raise HarnessInputError(f"--pair-budget must be > 0, got {config.pair_budget}")
    if not NAME_PATTERN.fullmatch(config.name):
        raise HarnessInputError(f"--name must be letters, digits, '_' or '-', got {config.name!r}")
    if len(set(config.hs)) != len(config.hs):
        raise HarnessInputError(f"the h list repeats a value: {list(config.hs)}")
    scene = load_scene(Path(config.scene_path))
    scenes = [with_params(scene, h=h) for h in config.hs]
    for folder in (config.results_dir, config.reports_dir):
        try:
            check_writable_dir(Path(folder))
        except OSError as exc:
            raise HarnessInputError(f"cannot write to {folder}: {exc.strerror or exc}") from exc
    check_variants(config.binary, config.variants)
    return scenes


def plan_points(config: SweepConfig, scenes: list[Scene]) -> list[SweepPoint]:
    """Learn n at every h from an --init-only run, then list the runs, repetitions outermost."""
    sizes = []
    with tempfile.TemporaryDirectory(prefix="sphbench-init-") as folder:
        for index, scene in enumerate(scenes):
            path = Path(folder) / f"init-{index}.npy"
            write_initial_state(scene, config.binary, path, timeout=config.timeout)
            sizes.append(len(load_particles(path)))
    points = []
    for repetition in range(config.repetitions):
        for scene, h, n in zip(scenes, config.hs, sizes):
            steps = config.steps or steps_for(n, config.pair_budget, config.min_steps, config.max_steps)
            points += [SweepPoint(scene, variant, h, n, steps, repetition) for variant in config.variants]
    return points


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
