"""`sphbench peers` (`make peers`): sphbench's WCSPH dam break beside
PySPH's dam_break_2d example at the same particles and neighbours, on each
thread count, in one study folder of kind `peers` (docs/peers.md).

PySPH. tools/pysph_dam_break.py runs the example's own DamBreak2D (WCSPH,
Wendland quintic, h = 1.3 dx, so a support 2h = 2.6 dx and about 21
neighbours; PEC integrator, adaptive dt) with `--openmp`, OMP_NUM_THREADS
threads, `--max-steps` and PySPH's debug log, which stamps every iteration
(`Iteration=K, time=..., timestep=...`, millisecond clock). The timed part is
read from that log: from the stamp of iteration `warmup` to that of the last
iteration, so PySPH's set-up, its kernel compilation (done once, by an
untimed priming run, and cached in ~/.pysph), its first force evaluation and
the warm-up steps are all outside it. n is PySPH's fluid count; its boundary
count (4 layers, open top) is a column of its own. The interactions per step
are counted once per run, at the start, by PySPH's own nearest-neighbour
search over the pair loops the scheme runs (fluid <- fluid and boundary,
boundary <- fluid), the particle itself left out.

sphbench. scenes/dam_break_wcsph.toml with PySPH's geometry in the unit
box: its 4 x 4 tank scaled by 1/4, so the 1 x 2 column becomes about
[0, 0.25] x [0, 0.5], at dx/4 and h = spacing_factor * dx/4 (2.6 dx/4, the
same 21 neighbours), with as many cells a side as PySPH's block has particles
(the same fluid n, in whole cells; PySPH stretches its block to span the column exactly).
The variant is the fastest registered one (`gather` when the driver has it,
else `parallel3`), its steps chosen by an untimed pilot per resolution, its
time the driver's timed step loop (after its warm-up steps).
Its interactions are the JSON line's pair terms as ordered pairs (x2 for a
variant that computes each pair once).

Runs are fresh processes, pinned (OMP_PROC_BIND=close, OMP_PLACES=cores),
interleaved: every repetition runs every resolution and thread count, PySPH
and then sphbench, before the next repetition starts.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import Driver, RunError, openmp_environment
from harness.errors import HarnessInputError, check_positive
from harness.files import portable
from harness.studies.points import Point, run_point
from harness.provenance import physical_cores, utc_now
from harness.registry import Registry
from harness.options import floats, ints, option
from harness.studies.executor import executor_for
from harness.studies.runner import DEFAULT_REPETITIONS, DEFAULT_WARMUP, StudyOptions, check_options, run_plan
from harness.scene import Box, Scene, load_scene, scene_at_h, validate_geometry
from harness.schedule import clamp_steps
from harness.analysis.stats import warn_few_repetitions
from harness.study import RUN_COLUMNS, StudyOutput, StudyWriter

PYSPH_VERSION = "1.0b2"  # requirements-peers.txt
PYSPH_APP = REPO_ROOT / "tools" / "pysph_dam_break.py"
DEFAULT_PYTHON = REPO_ROOT / ".venv" / "bin" / "python"
DEFAULT_SCENE = REPO_ROOT / "scenes" / "dam_break_wcsph.toml"
CODES = ("pysph", "sphbench")

# PySPH's dam_break_2d geometry (metres): a 1 x 2 column in a 4 x 4 tank.
PYSPH_TANK = 4.0
PYSPH_COLUMN = (1.0, 2.0)
# A cap on PySPH's simulated time: the stock example blows up near t = 0.93 s
# here; the timed runs end far earlier, at their step count (t ~ 0.03-0.05 s).
PYSPH_END_TIME = 0.3
PYSPH_WARMUP = 20
PILOT_STEPS = 5
DEFAULT_TARGET_SECONDS = 1.0
DEFAULT_MAX_STEPS = 20000

COLUMNS = (*RUN_COLUMNS, "code", "resolution", "dx", "total_particles", "interactions_per_step",
           "ns_per_interaction", "ns_per_total_particle_step", "time_reached", "pysph_run_seconds",
           "pysph_setup_seconds", "log")


class PeersUnavailable(HarnessInputError):
    """PySPH cannot be imported with the interpreter given: one line, saying why."""


@dataclass(frozen=True)
class PeersPreset:
    dxs: tuple[float, ...]
    repetitions: int
    pysph_steps: int
    description: str


PEERS_PRESETS = {
    "quick": PeersPreset((0.03, 0.02, 0.015), 5, 200,
                         "PySPH dx = 0.03, 0.02, 0.015 (fluid n = 2278, 5151, 8978), 5 repetitions, 200 PySPH "
                         "steps: about 4 minutes here"),
    "full": PeersPreset((0.03, 0.02, 0.01), 7, 500,
                        "PySPH dx = 0.03, 0.02, 0.01 (fluid n = 2278, 5151, 20301), 7 repetitions, 500 PySPH "
                        "steps: about 12 minutes here"),
    # At scale (issue 22): PySPH's timed window kept to 100 steps (15-30 s a run at n = 103740).
    "large": PeersPreset((0.015, 0.0044), 3, 100,
                         "PySPH dx = 0.015, 0.0044 (fluid n = 8978, 103740), 3 repetitions, 100 PySPH steps: "
                         "about 3 minutes here"),
}


@dataclass(frozen=True, kw_only=True)
class PeersConfig(StudyOptions):
    """StudyOptions' scene is the sphbench scene; `steps` fixes sphbench's timed steps."""

    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="peers")
    scene_path: Path = option("--scene", "sphbench's scene, given PySPH's geometry", default=DEFAULT_SCENE,
                              parse=Path, default_text="scenes/dam_break_wcsph.toml")
    variants: tuple[str, ...] = ()  # one variant: --variant
    repetitions: int = option("--repetitions", "fresh processes per point and code", default=DEFAULT_REPETITIONS,
                              parse=int, preset=True)
    steps: int | None = option("--steps", "sphbench's timed steps per run", default=None, parse=int,
                               default_text="from a pilot run per resolution, aiming at --target-seconds")
    target_seconds: float = option("--target-seconds", "timed seconds each sphbench run aims at",
                                   default=DEFAULT_TARGET_SECONDS, parse=float)
    warmup: int = option("--warmup", "sphbench's untimed steps before the timed ones", default=DEFAULT_WARMUP,
                         parse=int)
    python: Path = option("--python", "interpreter that imports PySPH", default=DEFAULT_PYTHON, parse=Path,
                          default_text=".venv/bin/python, where make peers installs it")
    dxs: tuple[float, ...] = option("--dx", "comma list of PySPH particle spacings (its --dx; sphbench runs at "
                                    "dx/4 in its unit box)", default=PEERS_PRESETS["quick"].dxs, parse=floats,
                                    preset=True)
    thread_counts: tuple[int, ...] = option("--threads", "comma list of thread counts", default=(1, 2), parse=ints)
    variant: str | None = option("--variant", "sphbench variant", default=None,
                                 default_text="the registry's recommended one")
    pysph_steps: int = option("--pysph-steps", "PySPH's timed steps per run", default=PEERS_PRESETS["quick"].pysph_steps,
                              parse=int, preset=True)
    pysph_warmup: int = option("--pysph-warmup", "PySPH's untimed steps before the timed ones",
                               default=PYSPH_WARMUP, parse=int)
    max_steps: int = DEFAULT_MAX_STEPS


@dataclass(frozen=True)
class PlannedRun:
    """One process of the study."""

    repetition: int
    dx: float  # PySPH's particle spacing, the resolution's label
    threads: int
    code: str  # "pysph" or "sphbench"


@dataclass(frozen=True)
class Resolution:
    """sphbench's side of one resolution: the matched scene, its n and its timed steps."""

    dx: float
    scene: Scene
    n: int
    steps: int


@dataclass(frozen=True)
class PysphLog:
    """What PySPH's log says: one row per iteration (`iteration`, `time`, `dt`, and `stamp`,
    its log time in seconds after the first iteration's), the particle counts, and the set-up
    and run times it reports (None if absent)."""

    iterations: pd.DataFrame
    particles: dict[str, int]
    setup_seconds: float | None
    run_seconds: float | None


def plan_runs(dxs: tuple[float, ...], thread_counts: tuple[int, ...], repetitions: int) -> list[PlannedRun]:
    """Repetition by repetition, every resolution and thread count, PySPH then sphbench."""
    return [PlannedRun(repetition, dx, threads, code) for repetition in range(repetitions) for dx in dxs
            for threads in thread_counts for code in CODES]


def default_variant(registry: Registry) -> str:
    """The registry's recommended variant (bin/sph's default, a trait of its row)."""
    return registry.recommended.name


def pysph_fluid_shape(dx: float) -> tuple[int, int]:
    """Columns and rows of PySPH's fluid block (pysph.tools.geometry.get_2d_block: int(side / dx) + 1
    points spanning each side exactly, so its spacing is side / int(side / dx), dx or a little more)."""
    return tuple(int(side / dx) + 1 for side in PYSPH_COLUMN)  # type: ignore[return-value]


def matched_scene(scene: Scene, dx: float) -> Scene:
    """sphbench's scene at PySPH's dx: the tank scaled into the unit box (1/4), spacing dx / 4,
    and a column from the origin holding as many cells a side as PySPH's block has columns and
    rows of particles (so the same fluid n; its cells span columns dx / 4, as PySPH's particles,
    each standing for its dx cell, span its side plus dx, scaled by 1/4)."""
    if "boundary_particles" not in scene.effects:
        raise HarnessInputError(f"{scene.path or scene.name}: the peers study needs a wcsph scene with "
                                "boundary_particles (scenes/dam_break_wcsph.toml)")
    spacing = dx / PYSPH_TANK
    at_h = scene_at_h(scene, spacing * scene.params["spacing_factor"])
    columns, rows = pysph_fluid_shape(dx)
    column = Box((0.0, 0.0), (columns * spacing, rows * spacing))
    matched = dataclasses.replace(at_h, fluid=(column,))
    validate_geometry(matched)
    return matched


def check_pysph(python: Path, timeout: float = 300.0) -> str:
    """PySPH's version as `python` imports it; PeersUnavailable (one line) when it cannot."""
    code = "import pysph, pysph.examples.dam_break_2d, cyarray, compyle; print(pysph.__version__)"
    how = "(`make peers` installs it from requirements-peers.txt)"
    try:
        done = subprocess.run([str(python), "-c", code], capture_output=True, text=True, timeout=timeout,
                              check=False)
    except (FileNotFoundError, PermissionError) as exc:
        raise PeersUnavailable(f"PySPH is not available: no Python interpreter at {python} "
                               f"({exc.strerror or exc}) {how}") from None
    except subprocess.TimeoutExpired:
        raise PeersUnavailable(f"PySPH is not available: importing it with {python} took over {timeout:g} s") from None
    if done.returncode != 0:
        lines = [line.strip() for line in done.stderr.splitlines() if line.strip()]
        raise PeersUnavailable(f"PySPH cannot be imported with {python}: {lines[-1] if lines else 'exit ' + str(done.returncode)} "
                               f"{how}")
    return done.stdout.strip().splitlines()[-1]


LOG_LINE = re.compile(r"^(?P<level>[A-Z]+)\|(?P<stamp>\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3})\|(?P<logger>[\w.]+)\|"
                      r"(?P<message>.*)$")
NUMBER = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|nan|inf)"
ITERATION = re.compile(rf"^Iteration=(\d+), time=({NUMBER}), timestep=({NUMBER})$")
TOOK = re.compile(rf"^(Setup|Run) took: ({NUMBER}) secs$")
PARTICLE_COUNT = re.compile(r"^\s+(\w+): (\d+)$")


def parse_pysph_log(text: str) -> PysphLog:
    """PySPH's log (`-v debug`): its iterations with their stamps, particle counts and times.

    RunError when it logged no iteration (the run failed before its first step)."""
    iterations = []
    particles: dict[str, int] = {}
    took: dict[str, float] = {}
    in_counts = False
    first: datetime | None = None
    for line in text.splitlines():
        match = LOG_LINE.match(line)
        if match is None:
            count = PARTICLE_COUNT.match(line) if in_counts else None
            if count:
                particles[count.group(1).lower()] = int(count.group(2))
            elif line.startswith("No of particles:"):
                in_counts = True
            elif line.startswith("---") and particles:
                in_counts = False
            continue
        in_counts = False
        message = match.group("message")
        if step := ITERATION.match(message):
            stamp = datetime.strptime(match.group("stamp"), "%Y-%m-%d %H:%M:%S,%f")
            first = first or stamp
            iterations.append(dict(iteration=int(step.group(1)), time=float(step.group(2)),
                                   dt=float(step.group(3)), stamp=(stamp - first).total_seconds()))
        elif timing := TOOK.match(message):
            took[timing.group(1)] = float(timing.group(2))
    if not iterations:
        raise RunError("PySPH's log has no iteration (was it run with `-v debug`, and did it start?)", None, None, "")
    frame = pd.DataFrame(iterations, columns=["iteration", "time", "dt", "stamp"])
    return PysphLog(frame, particles, took.get("Setup"), took.get("Run"))


def timed_span(iterations: pd.DataFrame, warmup: int) -> tuple[int, float]:
    """(steps, seconds) from the start of iteration `warmup` to the start of the last one logged."""
    first = iterations[iterations["iteration"] == warmup]
    last = iterations.loc[iterations["iteration"].idxmax()]
    if first.empty or int(last["iteration"]) <= warmup:
        raise RunError(f"PySPH's log ends at iteration {int(last['iteration'])}, not past the {warmup} warm-up "
                       "steps: nothing timed", None, None, "")
    return int(last["iteration"]) - warmup, float(last["stamp"] - first["stamp"].iloc[0])


def pysph_command(python: Path, dx: float, hdx: float, steps: int, warmup: int, out_dir: Path,
                  result: Path) -> list[str]:
    """The PySPH run: `warmup` untimed iterations, then `steps` timed ones, then one more
    whose stamp ends the timed span (iterations are stamped as they start)."""
    return [str(python), str(PYSPH_APP), "--result", str(result), "--",
            "--dx", f"{dx:g}", "--hdx", f"{hdx:g}", "--openmp", "--max-steps", str(warmup + steps + 1),
            "--tf", f"{PYSPH_END_TIME:g}", "--disable-output", "-q", "-v", "debug", "-d", str(out_dir)]


def pysph_row(log: PysphLog, result: dict[str, Any], run: PlannedRun, warmup: int, cores: int,
              scheme: str) -> dict[str, Any]:
    """The runs.csv row of one PySPH run: n is its fluid count (the headline divides by it);
    `scheme` is the sphbench scene's, the scheme PySPH's WCSPH is compared with."""
    steps, seconds = timed_span(log.iterations, warmup)
    n, boundary = int(result["fluid"]), int(result["boundary"])
    interactions = int(sum(result["neighbours"].values()))
    timed = log.iterations[log.iterations["iteration"] >= warmup]
    return dict(
        code="pysph", variant="pysph", scene="dam_break_2d", scheme=scheme, resolution=run.dx, dx=float(result["dx"]),
        h=float(result["h"]), n=n, boundary_particles=boundary, total_particles=n + boundary, threads=run.threads,
        oversubscribed=run.threads > cores, steps=steps, warmup_steps=warmup, repetition=run.repetition,
        status=result["status"], seconds=seconds, seconds_per_step=seconds / steps,
        ns_per_particle_step=1e9 * seconds / (n * steps),
        ns_per_total_particle_step=1e9 * seconds / ((n + boundary) * steps),
        interactions_per_step=interactions, pair_interactions=interactions * steps,
        ns_per_interaction=1e9 * seconds / (interactions * steps) if interactions else math.nan,
        precision="double", parallel=bool(result["openmp"]), dt=float(timed["dt"].median()),
        mass=1000.0 * float(result["dx"]) ** 2, time_reached=float(result["time"]),
        pysph_run_seconds=log.run_seconds, pysph_setup_seconds=log.setup_seconds,
        build_compiler=f"PySPH {result['pysph_version']} (compyle, Cython)",
    )


def sphbench_extras(row: dict[str, Any], resolution: float, spacing: float, pair_visits: int) -> dict[str, Any]:
    """The peers columns of a sphbench row (its JSON line flattened): its pair terms as
    ordered pairs per step (a variant that computes each pair once, pair_visits 1, counts
    half of them); `resolution` is PySPH's dx, `spacing` sphbench's own."""
    steps = row.get("steps") or 0
    n, boundary = int(row["n"]), int(row.get("boundary_particles") or 0)
    interactions = row.get("pair_interactions", 0) * 2 / pair_visits / steps if steps else math.nan
    seconds = row.get("seconds") or 0.0
    return dict(code="sphbench", resolution=resolution, dx=spacing, total_particles=n + boundary,
                interactions_per_step=interactions,
                ns_per_interaction=1e9 * seconds / (interactions * steps) if steps and interactions else math.nan,
                ns_per_total_particle_step=1e9 * seconds / ((n + boundary) * steps) if steps else math.nan,
                time_reached=row.get("time"))


def run_pysph(config: PeersConfig, dx: float, hdx: float, threads: int, steps: int, warmup: int,
              log_copy: Path | None) -> tuple[PysphLog, dict[str, Any]]:
    """One PySPH process; its parsed log and result file. RunError if it fails."""
    with tempfile.TemporaryDirectory(prefix="sphbench-pysph-") as scratch:
        out_dir, result_path = Path(scratch) / "out", Path(scratch) / "result.json"
        command = pysph_command(config.python, dx, hdx, steps, warmup, out_dir, result_path)
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=config.timeout, check=False,
                                  env={**os.environ, **openmp_environment(threads)})
        except subprocess.TimeoutExpired:
            raise RunError(f"PySPH timed out after {config.timeout:g} s: {' '.join(command)}", None, None, "") from None
        log_path = out_dir / "dam_break_2d.log"
        if log_copy is not None and log_path.exists():
            log_copy.parent.mkdir(parents=True, exist_ok=True)
            log_copy.write_bytes(log_path.read_bytes())
        if done.returncode != 0 or not result_path.exists():
            lines = [line.strip() for line in done.stderr.splitlines() if line.strip()]
            raise RunError(f"PySPH failed (exit {done.returncode}) at dx={dx:g} threads={threads}: "
                           f"{lines[-1] if lines else 'no result file'}", done.returncode, None, done.stderr)
        return parse_pysph_log(log_path.read_text(encoding="utf-8")), json.loads(result_path.read_text())


def run_peers_study(config: PeersConfig, progress: bool = True) -> tuple[Path, pd.DataFrame, bool]:
    """Prime PySPH, pilot sphbench, run the interleaved plan; returns (folder, rows, interrupted)."""
    driver, variant, pysph_version, output = _set_up(config)
    warn_few_repetitions(config.repetitions)
    scene = load_scene(Path(config.scene_path), driver.flags)
    hdx = float(scene.params["spacing_factor"]) / 2  # PySPH's support 2h = sphbench's h, in spacings
    started = time.monotonic()
    primed, _ = run_pysph(config, max(config.dxs), hdx, 1, 1, 0, None)  # compiles PySPH's kernels, untimed
    prime_seconds = time.monotonic() - started
    resolutions = {dx: _pilot(config, driver, matched_scene(scene, dx), dx, variant) for dx in config.dxs}
    cores = physical_cores()
    settings = {**config.settings(), "python": portable(config.python, config.repo_root), "variant": variant,
                "pysph_version": pysph_version, "pysph_hdx": hdx, "cores": cores,
                "pysph_prime_setup_seconds": primed.setup_seconds, "pysph_prime_wall_seconds": prime_seconds,
                "sphbench_steps": {f"{dx:g}": resolution.steps for dx, resolution in resolutions.items()}}
    writer = StudyWriter(output, "peers", settings, config.repo_root, COLUMNS)
    pair_visits = driver.registry[variant].pair_visits

    def run_one(run: PlannedRun, bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        date = utc_now().isoformat(timespec="seconds")
        begun = time.monotonic()
        if run.code == "pysph":
            log_copy = writer.folder / "pysph-logs" / f"rep{run.repetition}-dx{run.dx:g}-t{run.threads}.log"
            log, result = run_pysph(config, run.dx, hdx, run.threads, config.pysph_steps, config.pysph_warmup,
                                    log_copy)
            row = pysph_row(log, result, run, config.pysph_warmup, cores, scene.scheme)
            row.update(log=portable(log_copy, config.repo_root), wall_seconds=time.monotonic() - begun, date=date)
            if row["status"] != "ok":
                bar.write(f"harness: warning: PySPH dx={run.dx:g} rep {run.repetition}: {row['status']}",
                          file=sys.stderr)
            return row, None
        resolution = resolutions[run.dx]
        point = Point(config.name, resolution.scene, variant, resolution.scene.params["h"], resolution.n,
                      run.threads, resolution.steps, config.warmup, run.repetition)
        row, build = run_point(point, driver, cores, config.timeout, bar)
        row.update(sphbench_extras(row, run.dx, resolution.scene.spacing, pair_visits))
        return row, build

    plan = plan_runs(config.dxs, config.thread_counts, config.repetitions)
    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda run: dict(code=run.code, dx=run.dx, threads=run.threads,
                                                  repetition=run.repetition), progress,
                                 executor=executor_for(config))
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def _set_up(config: PeersConfig) -> tuple[Driver, str, str, StudyOutput]:
    """Check the options, PySPH and the driver before anything runs."""
    output = check_options(config)
    if not config.dxs:
        raise HarnessInputError("the --dx list is empty")
    for dx in config.dxs:
        check_positive(("--dx", dx))
    if len(set(config.dxs)) != len(config.dxs):
        raise HarnessInputError(f"the --dx list repeats a value: {list(config.dxs)}")
    if not config.thread_counts or any(threads < 1 for threads in config.thread_counts):
        raise HarnessInputError(f"--threads must be a list of counts >= 1, got {list(config.thread_counts)}")
    for label, value, least in (("--pysph-steps", config.pysph_steps, 1), ("--pysph-warmup", config.pysph_warmup, 0)):
        if value < least:
            raise HarnessInputError(f"{label} must be >= {least}, got {value}")
    driver = Driver.load(config.binary)
    scene = load_scene(Path(config.scene_path), driver.flags)
    for dx in config.dxs:
        matched_scene(scene, dx)
    variant = config.variant or default_variant(driver.registry)
    driver.registry.check([variant])
    version = check_pysph(config.python)
    if version != PYSPH_VERSION:
        print(f"harness: warning: PySPH {version} at {config.python}, not the pinned {PYSPH_VERSION}", file=sys.stderr)
    return driver, variant, version, output


def _pilot(config: PeersConfig, driver: Driver, scene: Scene, dx: float, variant: str) -> Resolution:
    """sphbench's n and timed steps at one resolution, from an untimed one-thread run."""
    command = driver.command(scene, variant, steps=PILOT_STEPS, warmup=config.warmup)
    try:
        pilot = driver.run(command, config.timeout, env=openmp_environment(1))
    except RunError as exc:
        raise RunError(f"sphbench pilot at dx={dx:g}: {exc}", exc.returncode, exc.result, exc.stderr) from exc
    per_step = pilot["seconds"] / max(pilot["steps"], 1)
    steps = config.steps or clamp_steps(config.target_seconds / per_step, config.min_steps, config.max_steps)
    return Resolution(dx, scene, int(pilot["n"]), steps)

