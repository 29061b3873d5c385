"""The stress suite: hard cases run on every variant, both schemes and both
builds, each with the outcome it must have (issue 11).

A case is a row of CASES: driver flags (and, where a fill cannot make it, a
particle file written here) and whether its physics is well defined enough to
agree with the naive variant after its steps. Each scheme has its block in
EXPECTED: its outcome of every case (`ok`, a clean stop with its status, or
`error`: bad input, exit 1) and the flags the case adds under it. `sphbench stress` runs them all into
`results/stress-<UTC time>/` and prints the table case x variant x scheme;
`--form long` (`make stress`) runs every case for more steps, every shipped
scene for 20,000 steps, and a few steps at n = 3e6 with the peak memory of
each process. tests/test_stress.py runs the short form in `make test`.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.driver import Driver, run_driver
from harness.errors import HarnessInputError
from harness.flags import FlagTable
from harness.options import names, option
from harness.particles import particle_dtype
from harness.scene import load_scene
from harness.study import JOB_COLUMNS, StudyOutput, StudyWriter, check_study_output
from harness.studies.executor import ExecutorOptions, executor_for
from harness.studies.runner import run_plan

PRECISIONS = ("float", "double")
BUILD_QUERY_TIMEOUT = 600.0  # only a hang: the query fills 36 particles
RHO0 = 1000.0
# Positions after the short form's steps within this many h of naive's (both
# from the same bits): the variants sum pairs in other orders, so round-off
# grows over the steps; measured at most 2e-4 h (float) on these cases.
AGREEMENT_IN_H = {"float": 5e-3, "double": 1e-9}
COLUMNS = ("study", "case", "variant", "scheme", "precision", "form", "steps", "expected", "outcome",
           "matches", "returncode", "failed_step", "failed_particle", "n", "naive_deviation_in_h",
           "wall_seconds", "peak_memory_mib", "message", "build_compiler", "build_flags", "cpu_model",
           "git_commit", "status", *JOB_COLUMNS)


class Fill(NamedTuple):
    """Where a case's particles go: the fill spacing and h of the driver's defaults under a scheme."""

    spacing: float
    h: float


# (path, precision, fill of the scheme): writes a particle file.
Writer = Callable[[Path, str, Fill], None]


def _lattice(lo: tuple[float, float], count: tuple[int, int], spacing: float) -> np.ndarray:
    xs, ys = np.meshgrid(lo[0] + spacing * np.arange(count[0]), lo[1] + spacing * np.arange(count[1]))
    return np.column_stack([xs.ravel(), ys.ravel()])


def _save(path: Path, precision: str, positions: np.ndarray, velocities: np.ndarray | None = None) -> None:
    particles = np.zeros(len(positions), particle_dtype(precision))
    particles["id"] = np.arange(len(positions), dtype=np.uint32)
    particles["x"], particles["y"] = positions[:, 0], positions[:, 1]
    if velocities is not None:
        particles["vx"], particles["vy"] = velocities[:, 0], velocities[:, 1]
    particles["rho"] = RHO0
    np.save(path, particles)


def _coincident(path: Path, precision: str, fill: Fill) -> None:
    """A 6 x 6 block with its last particle moved onto its first."""
    positions = _lattice((0.4, 0.4), (6, 6), fill.spacing)
    positions[-1] = positions[0]
    _save(path, precision, positions)


def _on_walls_and_corners(path: Path, precision: str, fill: Fill) -> None:
    """Particles exactly on the four corners and the four wall midpoints, beside a block."""
    edges = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0, 0.5], [1, 0.5], [0.5, 0], [0.5, 1]], dtype=float)
    _save(path, precision, np.vstack([edges, _lattice((0.3, 0.3), (8, 8), fill.spacing)]))


def _towards_the_wall(speed: float) -> Writer:
    """A block near the right wall moving at `speed` towards it."""
    def write(path: Path, precision: str, fill: Fill) -> None:
        positions = _lattice((0.7, 0.4), (6, 6), fill.spacing)
        _save(path, precision, positions, np.tile([speed, 0.0], (len(positions), 1)))
    return write


def _flying_apart(path: Path, precision: str, fill: Fill) -> None:
    """A block whose particles move outwards at 10 |r|: walls off, the bins must follow."""
    positions = _lattice((0.3, 0.3), (12, 12), fill.spacing)
    outward = 10 * (positions - positions.mean(axis=0))
    _save(path, precision, positions, outward)


def _closing_pair(path: Path, precision: str, fill: Fill) -> None:
    """Two particles 10.002 apart closing at 2 m/s (tests/test_wcsph.py's dt collapse)."""
    _save(path, precision, np.array([[-5.001, 0.5], [5.001, 0.5]]), np.array([[1.0, 0.0], [-1.0, 0.0]]))


def _two_close(path: Path, precision: str, fill: Fill) -> None:
    _save(path, precision, np.array([[0.5, 0.5], [0.5 + 0.3 * fill.h, 0.5]]))


@dataclass(frozen=True)
class StressCase:
    """A hard case: its flags under every scheme, and the file it runs from where a fill cannot make it."""

    name: str
    description: str
    args: tuple[str, ...]
    writer: Writer | None = None      # writes the --in file where the fill cannot make the case
    steps: int = 20
    agrees_with_naive: bool = False


@dataclass(frozen=True)
class Expect:
    """A scheme's outcome of a case (ok | error | a stop status), and the flags the case adds under it."""

    outcome: str
    args: tuple[str, ...] = ()


FIXED_DT = ("-t", "1e-4")
CASES: tuple[StressCase, ...] = (
    StressCase("coincident", "two particles on one point in a block (walls off)",
               ("--effects", "pressure,viscosity"), _coincident, agrees_with_naive=True),
    StressCase("clump", "400 particles inside one h x h square (h/dx = 20)",
               ("--box", "0.4,0.4,0.45,0.45", "--spacing-factor", "20")),
    StressCase("walls-and-corners", "particles exactly on the corners and walls of the box", (),
               _on_walls_and_corners, agrees_with_naive=True),
    StressCase("wall-fast", "a block hitting the wall at 200 m/s (|v| dt = 0.4 h)", (), _towards_the_wall(200.0)),
    StressCase("wall-tunnelling", "a block at 2e4 m/s: 2 box widths per step", (), _towards_the_wall(2e4)),
    StressCase("dt-beyond-cfl", "the dam break at dt = 1e-2, 100x the reference's step", ("-t", "1e-2"), steps=200),
    # --cfl is a scheme knob: a scheme without an adaptive dt refuses it.
    StressCase("dt-collapse", "an adaptive dt that falls 1e4-fold in one step (c0 = 1e-3, a closing pair)",
               ("--effects", "pressure,viscosity", "--c0", "0.001", "--cfl", "0.2"), _closing_pair, steps=5),
    StressCase("tiny-h", "h = 1e-4 in a box of 1e-3", ("--box", "0.5,0.5,0.501,0.501", "-s", "1e-4", "-t", "1e-7"),
               agrees_with_naive=True),
    StressCase("huge-h", "h = 100: every particle sees every other",
               ("--box", "0,0,1,1", "-s", "100", "--spacing-factor", "400"), agrees_with_naive=True),
    StressCase("single", "one particle", ("--box", "0.5,0.5,0.51,0.51"), agrees_with_naive=True),
    StressCase("two", "two particles 0.3 h apart (walls off)", ("--effects", "pressure,viscosity"), _two_close,
               agrees_with_naive=True),
    StressCase("one-row", "one row of particles", ("--box", "0,0.5,1,0.51"), agrees_with_naive=True),
    StressCase("empty", "a region that holds no grid point", ("--box", "0.51,0.51,0.5101,0.5101")),
    StressCase("flying-apart", "walls off, a disc bursting outwards at 10 |r|", ("--effects", "pressure,viscosity"),
               _flying_apart, agrees_with_naive=True),
    StressCase("stiff", "k = 1e9 (reference) / c0 = 1e5 (wcsph) at a fixed dt = 1e-4", FIXED_DT),
    StressCase("stiff-adaptive", "c0 = 1e5 (wcsph) at its default, the CFL's dt", ()),
    StressCase("viscous", "mu = 1e6 (reference) / alpha = 100 (wcsph) at a fixed dt = 1e-4", FIXED_DT),
    StressCase("gravity-1e6", "g = 1e6 at a fixed dt = 1e-4", ("-g", "1e6", *FIXED_DT)),
    StressCase("rho0-tiny", "rho0 = 1e-6", ("-d", "1e-6"), agrees_with_naive=True),
    StressCase("rho0-huge", "rho0 = 1e12", ("-d", "1e12"), agrees_with_naive=True),
    StressCase("sort-every-1", "re-sort every step", ("--sort-every", "1"), agrees_with_naive=True),
    StressCase("sort-never", "--sort-every 1e18", ("--sort-every", "1000000000000000000"), agrees_with_naive=True),
    StressCase("threads-64", "64 threads on 2 cores", ("--threads", "64"), agrees_with_naive=True),
)

WCSPH_NO_GRAVITY = ("--c0", "20")
# Reflecting walls where boundary particles would be too many or too deep for the case.
WCSPH_WALLS = ("--effects", "gravity,pressure,viscosity,walls")
EDAC_NO_GRAVITY = ("--c0", "20")
# The cases' pressure and viscosity, in edac's terms (it has no artificial viscosity).
EDAC_PRESSURE = ("--effects", "pressure,pressure_evolution,pressure_damping")
EDAC_WALLS = ("--effects", "gravity,pressure,pressure_evolution,pressure_damping,walls")
# Each scheme's block: its outcome of every case and the flags each adds under it. A new scheme is one
# block (docs/adding-a-scheme.md); the suite refuses to start while a scheme the driver lists has none.
EXPECTED: dict[str, dict[str, Expect]] = {
    "reference": {
        "coincident": Expect("ok"),
        "clump": Expect("energy_growth"),
        "walls-and-corners": Expect("ok"),
        "wall-fast": Expect("ok"),
        "wall-tunnelling": Expect("escaped"),
        "dt-beyond-cfl": Expect("escaped"),
        "dt-collapse": Expect("error"),
        "tiny-h": Expect("ok"),
        "huge-h": Expect("ok"),
        "single": Expect("ok"),
        "two": Expect("ok"),
        "one-row": Expect("ok"),
        "empty": Expect("error"),
        "flying-apart": Expect("ok"),
        "stiff": Expect("escaped", ("-k", "1e9")),
        "stiff-adaptive": Expect("ok"),
        "viscous": Expect("escaped", ("-v", "1e6")),
        # Its walls hold the first 20 steps (g dt^2 = 0.01 per step).
        "gravity-1e6": Expect("ok"),
        # Its k stays 1e3: at rho0 = 1e-6 its pressure is 1e9 times stiffer relative to rho.
        "rho0-tiny": Expect("escaped"),
        "rho0-huge": Expect("ok"),
        "sort-every-1": Expect("ok"),
        "sort-never": Expect("ok"),
        "threads-64": Expect("ok"),
    },
    "wcsph": {
        "coincident": Expect("ok", WCSPH_NO_GRAVITY),
        # Boundary particles at h/20 would stand in 20 layers (3e4 of them).
        "clump": Expect("ok", WCSPH_WALLS),
        # Its boundary particles are cell centres outside the box, their first layer half a spacing
        # beyond each wall, so a particle on a wall or corner lies inside it and runs.
        "walls-and-corners": Expect("ok", ("--effects", "gravity,pressure,viscosity,boundary_particles")),
        # At Mach 0.1 (c0 = 2000) with the adaptive dt, for as many steps as take it to the wall: at its
        # default c0 = 10 sqrt(g H) of a 0.1-high block the impact is supersonic, and whether that ends in
        # energy_growth depended on the build (measured: float ok, double not).
        "wall-fast": Expect("ok", (*WCSPH_WALLS, "--c0", "2000", "--cfl", "0.2", "--steps", "800")),
        "wall-tunnelling": Expect("escaped", WCSPH_WALLS),
        "dt-beyond-cfl": Expect("escaped"),
        "dt-collapse": Expect("dt_collapse"),
        # Boundary particles at h/2.6 = 4e-5 round the unit box would be 3e5.
        "tiny-h": Expect("ok", WCSPH_WALLS),
        # Boundary particles would stand in h/dx = 400 layers.
        "huge-h": Expect("ok", WCSPH_WALLS),
        "single": Expect("ok"),
        "two": Expect("ok", WCSPH_NO_GRAVITY),
        "one-row": Expect("ok"),
        "empty": Expect("error"),
        "flying-apart": Expect("ok", WCSPH_NO_GRAVITY),
        # A fixed dt of 1e-4 (the reference's default; its default is the CFL's, which holds these).
        "stiff": Expect("escaped", ("--c0", "1e5")),
        "stiff-adaptive": Expect("ok", ("--c0", "1e5")),
        "viscous": Expect("escaped", ("--alpha", "100")),
        # Its fixed dt at its default c0 = 10 sqrt(g H) is 2e4 dt / (h/2) past its acoustic limit.
        "gravity-1e6": Expect("escaped"),
        "rho0-tiny": Expect("ok"),
        "rho0-huge": Expect("ok"),
        "sort-every-1": Expect("ok"),
        "sort-never": Expect("ok"),
        "threads-64": Expect("ok"),
    },
    "edac": {
        "coincident": Expect("ok", (*EDAC_NO_GRAVITY, *EDAC_PRESSURE)),
        # Reflecting walls where wcsph's block takes them (too many or too deep boundary particles).
        "clump": Expect("ok", EDAC_WALLS),
        "walls-and-corners": Expect("ok"),
        "wall-fast": Expect("ok", (*EDAC_WALLS, "--c0", "2000", "--cfl", "0.2", "--steps", "800")),
        "wall-tunnelling": Expect("escaped", EDAC_WALLS),
        "dt-beyond-cfl": Expect("escaped"),
        # Without an artificial viscosity (wcsph's |mu| in the CFL's c0 + max |mu|) the closing pair
        # keeps its dt within the case's 5 steps.
        "dt-collapse": Expect("ok", EDAC_PRESSURE),
        "tiny-h": Expect("ok", EDAC_WALLS),
        # 16 particles summed with h = 100 weigh 1e-4 rho0: its pressure term's 1/rho^2 blows up.
        "huge-h": Expect("energy_growth", EDAC_WALLS),
        "single": Expect("ok"),
        "two": Expect("ok", (*EDAC_NO_GRAVITY, *EDAC_PRESSURE)),
        "one-row": Expect("ok"),
        "empty": Expect("error"),
        "flying-apart": Expect("ok", (*EDAC_NO_GRAVITY, *EDAC_PRESSURE)),
        "stiff": Expect("escaped", ("--c0", "1e5")),
        "stiff-adaptive": Expect("ok", ("--c0", "1e5")),
        "viscous": Expect("escaped", ("--effects", "gravity,pressure,pressure_evolution,pressure_damping,walls,"
                                      "laminar_viscosity", "--nu", "1e4")),
        "gravity-1e6": Expect("escaped"),
        "rho0-tiny": Expect("ok"),
        "rho0-huge": Expect("ok"),
        "sort-every-1": Expect("ok"),
        "sort-never": Expect("ok"),
        "threads-64": Expect("ok"),
    },
}
CASE_NAMES = tuple(case.name for case in CASES)


def check_expectations(schemes: Sequence[str]) -> None:
    """Refuses, in one line, a scheme without its block in EXPECTED or a block that misses a case."""
    for scheme in schemes:
        block = EXPECTED.get(scheme)
        if block is None:
            raise HarnessInputError(f"the stress suite has no expected outcomes for scheme '{scheme}': add its block "
                                    "to EXPECTED in harness/studies/stress.py (docs/adding-a-scheme.md)")
        missing = [name for name in CASE_NAMES if name not in block]
        if missing:
            raise HarnessInputError(f"the stress suite's block for scheme '{scheme}' has no outcome for "
                                    f"{', '.join(missing)} (EXPECTED in harness/studies/stress.py)")


def expectation(case: str, scheme: str) -> Expect:
    """What `scheme` must do in `case` (check_expectations first)."""
    check_expectations((scheme,))
    return EXPECTED[scheme][case]


def default_fill(flags: FlagTable, scheme: str) -> Fill:
    """The fill of the driver's defaults under `scheme`: its --h, and h over its --spacing-factor."""
    h = float(flags.by_key("h").default_for(scheme))
    return Fill(h / float(flags.by_key("spacing_factor").default_for(scheme)), h)


def case_command(case: StressCase, binary: Path, variant: str, scheme: str, folder: Path, precision: str,
                 steps: int, flags: FlagTable) -> list[str]:
    """The driver command of `case` (writing its input file into `folder`, laid out at the
    driver's default fill spacing of `scheme`)."""
    command = [str(binary), "--scheme", scheme, "--variant", variant, "--steps", str(steps),
               *case.args, *expectation(case.name, scheme).args]
    if case.writer is not None:
        path = folder / f"{case.name}-{scheme}-{precision}.npy"
        if not path.exists():
            case.writer(path, precision, default_fill(flags, scheme))
        command += ["--in", str(path)]
    return command


@dataclass(frozen=True)
class Outcome:
    outcome: str
    returncode: int
    result: dict[str, Any] | None
    message: str
    wall_seconds: float
    peak_memory_mib: float


class TimedOut(Exception):
    """A case's process killed at --timeout: its row says `timeout`, never the expected outcome."""


def run_process(command: Sequence[str], timeout: float) -> tuple[subprocess.CompletedProcess[str], float, float]:
    """Run one process; its wall seconds and its own peak resident memory in MiB (wait4's
    ru_maxrss of that child alone, not the running maximum over all children). TimedOut when
    it ran to `timeout` (and was killed)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        started = time.monotonic()
        process = subprocess.Popen(command, stdout=out, stderr=err, text=True)
        timer = threading.Timer(timeout, process.kill)
        timer.start()
        try:
            _, status, usage = os.wait4(process.pid, 0)
        finally:
            timer.cancel()
        process.returncode = os.waitstatus_to_exitcode(status)
        wall = time.monotonic() - started
        if wall >= timeout:
            raise TimedOut(f"no result within --timeout {timeout:g} s")
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(command, process.returncode, out.read(), err.read()), wall, \
            usage.ru_maxrss / 1024


def outcome_of(command: Sequence[str], timeout: float) -> Outcome:
    """How one run ended: its status (`ok`, an unstable one's), `error` (exit 1), `timeout`, or
    a crash."""
    started = time.monotonic()
    try:
        done, wall, peak = run_process(command, timeout)
    except TimedOut as exc:
        return Outcome("timeout", -9, None, str(exc), time.monotonic() - started, float("nan"))
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    result = json.loads(lines[-1]) if lines else None
    last = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ""
    if done.returncode == 1:
        outcome = "error"
    elif done.returncode in (0, 3) and result is not None:
        outcome = result["status"]
    else:
        outcome = f"crash (exit {done.returncode})"
    return Outcome(outcome, done.returncode, result, last, wall, peak)


def _final_positions(command: list[str], out: Path, timeout: float) -> tuple[Outcome, np.ndarray | None]:
    outcome = outcome_of([*command, "--out", str(out)], timeout)
    if outcome.outcome != "ok":
        return outcome, None
    particles = np.load(out)
    return outcome, np.column_stack([particles["x"], particles["y"]]).astype(np.float64)


def run_case(case: StressCase, binaries: dict[str, Path], variant: str, scheme: str, precision: str,
             folder: Path, oracle: str, flags: FlagTable, form: str = "short", timeout: float = 120.0) -> dict[str, Any]:
    """One case on one variant, scheme and build: its row, with the deviation from the oracle
    (the registry's, `Registry.oracle`)."""
    steps = case.steps * (50 if form == "long" else 1)
    command = case_command(case, binaries[precision], variant, scheme, folder, precision, steps, flags)
    outcome, positions = _final_positions(command, folder / f"out-{variant}.npy", timeout)
    deviation = None
    # Only the short form is compared: over 50x the steps round-off differences between summation
    # orders grow to O(h) in the cases with a free surface (measured: coincident, walls-and-corners).
    if positions is not None and case.agrees_with_naive and variant != oracle and form == "short":
        oracle_command = case_command(case, binaries[precision], oracle, scheme, folder, precision, steps, flags)
        _, oracle_positions = _final_positions(oracle_command, folder / "out-oracle.npy", timeout)
        if oracle_positions is not None:
            deviation = float(np.abs(positions - oracle_positions).max() / float(outcome.result["h"]))
    expected = expectation(case.name, scheme).outcome
    matches = outcome.outcome == expected and (
        deviation is None or deviation <= AGREEMENT_IN_H[precision])
    result = outcome.result or {}
    return {"case": case.name, "variant": variant, "scheme": scheme, "precision": precision, "form": form,
            "steps": steps, "expected": expected, "outcome": outcome.outcome, "matches": matches,
            "returncode": outcome.returncode, "failed_step": result.get("failed_step"),
            "failed_particle": result.get("failed_particle"), "n": result.get("n"),
            "naive_deviation_in_h": deviation, "wall_seconds": outcome.wall_seconds,
            "peak_memory_mib": outcome.peak_memory_mib, "message": outcome.message}


# --form long: every shipped scene this many steps, and a few steps at about this n.
LONG_SCENE_STEPS = 20_000
LARGE_N = 3_000_000
LARGE_N_STEPS = 3
# Naive runs a shipped scene's 20,000 steps only up to this n (it is O(n^2)).
NAIVE_LONG_MAX_N = 1000


@dataclass(frozen=True, kw_only=True)
class StressConfig(ExecutorOptions):
    binaries: dict[str, Path]
    results_dir: Path = option("--results-dir", "parent of the study folder", default=REPO_ROOT / "results",
                               parse=Path, default_text="results/")
    form: str = option("--form", "short: each case a few steps (as make test runs it); long (make stress): 50x the "
                       f"steps, every shipped scene for {LONG_SCENE_STEPS} steps and a few steps at n = 3e6 with "
                       "peak memory", default="short", choices=("short", "long"))
    cases: tuple[str, ...] = option("--cases", "comma list", default=CASE_NAMES, parse=names,
                                    default_text=f"all of {', '.join(CASE_NAMES)}")
    variants: tuple[str, ...] = option("--variants", "comma list", default=(), parse=names,
                                       default_text="every registered variant")
    precisions: tuple[str, ...] = option("--precisions", "comma list", default=PRECISIONS, parse=names)
    name: str = option("--name", "study name: results/<name>-<UTC time>/", default="stress")
    timeout: float = option("--timeout", "seconds per driver run", default=600.0, parse=float)
    repo_root: Path = REPO_ROOT

    def settings(self) -> dict[str, Any]:
        return {"form": self.form, "cases": list(self.cases), "variants": list(self.variants),
                "precisions": list(self.precisions), "timeout": self.timeout, **self.executor_settings()}


def check_config(config: StressConfig, driver: Driver) -> tuple[tuple[str, ...], StudyOutput]:
    """The variants to run; HarnessInputError for an unknown case, variant, precision or form."""
    if config.form not in ("short", "long"):
        raise HarnessInputError(f"--form must be short or long, got {config.form!r}")
    unknown = [name for name in config.cases if name not in CASE_NAMES]
    if unknown or not config.cases:
        raise HarnessInputError(f"unknown or no cases {', '.join(unknown) or '(empty)'} "
                                f"(known: {', '.join(CASE_NAMES)})")
    variants = config.variants or driver.registry.names
    missing = [name for name in variants if name not in driver.registry.names]
    if missing:
        raise HarnessInputError(f"unknown variant {', '.join(missing)} (known: {', '.join(driver.registry.names)})")
    if not config.precisions or any(p not in PRECISIONS for p in config.precisions):
        raise HarnessInputError(f"--precisions must be a list of {', '.join(PRECISIONS)}")
    executor_for(config)  # its checks, before the study makes its folder
    return tuple(variants), check_study_output(config.name, config.results_dir)


def _long_row(case: str, variant: str, scheme: str, steps: int, outcome: Outcome) -> dict[str, Any]:
    """A long-form row of a float run that must end ok (a shipped scene, the large n)."""
    result = outcome.result or {}
    return {"case": case, "variant": variant, "scheme": scheme, "precision": "float", "form": "long",
            "steps": steps, "expected": "ok", "outcome": outcome.outcome, "matches": outcome.outcome == "ok",
            "returncode": outcome.returncode, "failed_step": result.get("failed_step"),
            "failed_particle": result.get("failed_particle"), "n": result.get("n"),
            "wall_seconds": outcome.wall_seconds, "peak_memory_mib": outcome.peak_memory_mib,
            "message": outcome.message}


def _shipped_scene_rows(config: StressConfig, driver: Driver, variants: tuple[str, ...], folder: Path,
                        bar: tqdm) -> list[dict[str, Any]]:
    rows = []
    for path in sorted((config.repo_root / "scenes").glob("*.toml")):
        scene = load_scene(path, driver.flags)
        initial = driver.initial_state(scene, folder, config.timeout)
        n = driver.particle_count(scene, config.timeout)
        for variant in variants:
            if variant == driver.registry.oracle.name and n > NAIVE_LONG_MAX_N:
                continue
            command = driver.command(scene, variant, initial, steps=LONG_SCENE_STEPS, threads=2)
            bar.set_postfix(case=f"scene {scene.name}", variant=variant)
            rows.append(_long_row(f"scene:{scene.name}", variant, scene.scheme, LONG_SCENE_STEPS,
                                  outcome_of(command, config.timeout)))
    return rows


def _large_n_rows(config: StressConfig, flags: FlagTable, variants: tuple[str, ...], linear: tuple[str, ...],
                  bar: tqdm) -> list[dict[str, Any]]:
    """A few steps of the dam break at n ~ LARGE_N: wall time and the process's peak memory, for
    the variants whose work grows as n (`linear`, the registry's cost exponent 1): an O(n^2)
    one would take hours there."""
    rows = []
    for scheme in (known.name for known in flags.schemes):
        spacing = (0.25 / LARGE_N) ** 0.5
        h = float(flags.by_key("spacing_factor").default_for(scheme)) * spacing
        # The driver's default dt scaled with h, the sweeps' rule (harness/scene.py, scene_at_h).
        dt = float(flags.by_key("dt").default_for(scheme)) * h / float(flags.by_key("h").default_for(scheme))
        for variant in variants:
            if variant not in linear:
                continue
            command = [str(config.binaries["float"]), "--scheme", scheme, "--variant", variant, "-s", f"{h:.6g}",
                       "-t", f"{dt:.6g}", "--steps", str(LARGE_N_STEPS), "--threads", "2"]
            bar.set_postfix(case=f"n=3e6 {scheme}", variant=variant)
            rows.append(_long_row("large-n", variant, scheme, LARGE_N_STEPS, outcome_of(command, config.timeout)))
    return rows


def run_stress_study(config: StressConfig, progress: bool = True) -> tuple[Path, pd.DataFrame, bool]:
    """Every case x variant x scheme x build (and, long, the shipped scenes and n = 3e6) into
    results/<name>-<UTC time>/; Ctrl-C leaves the rows so far, marked interrupted."""
    driver = Driver.load(config.binaries["float"])
    check_expectations([scheme.name for scheme in driver.flags.schemes])
    variants, output = check_config(config, driver)
    cases = [case for case in CASES if case.name in config.cases]
    plan = [(case, variant, scheme.name, precision) for case in cases for scheme in driver.flags.schemes
            for precision in config.precisions for variant in variants]
    # Each build's compiler and flags, asked of it before the cases (which may all fail or time
    # out; --timeout is theirs, and this run of a few particles is instant).
    builds = {precision: run_driver([str(config.binaries[precision]), "--init-only", "--box", "0.5,0.5,0.51,0.51"],
                                    BUILD_QUERY_TIMEOUT)["build"] for precision in config.precisions}
    writer = StudyWriter(output, "stress", config.settings(), config.repo_root, COLUMNS)
    writer.meta["builds"] = builds

    def stamped(row: dict[str, Any]) -> dict[str, Any]:
        build = builds[row["precision"]]
        return {"study": config.name, **row, "build_compiler": build["compiler"], "build_flags": build["flags"]}

    def run_one(item: tuple[Any, str, str, str], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        case, variant, scheme, precision = item
        # Each run's own scratch folder: on a cluster the job runs where this machine's is not.
        with tempfile.TemporaryDirectory(prefix="sphbench-stress-") as folder:
            row = run_case(case, config.binaries, variant, scheme, precision, Path(folder),
                           driver.registry.oracle.name, driver.flags, config.form, config.timeout)
        return stamped(row), builds[precision]

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(case=item[0].name, variant=item[1], scheme=item[2],
                                                   precision=item[3]), progress, executor=executor_for(config))
    if config.form == "long" and not interrupted:
        with tempfile.TemporaryDirectory(prefix="sphbench-stress-") as folder, \
                tqdm(desc="stress, long form", unit="run", disable=not progress) as bar:
            try:
                for row in (_shipped_scene_rows(config, driver, variants, Path(folder), bar)
                            + _large_n_rows(config, driver.flags, variants, driver.registry.linear(), bar)):
                    rows.append(stamped(row))
                    writer.append(rows[-1], builds[row["precision"]])
            except KeyboardInterrupt:
                interrupted = True
    table = pd.DataFrame(rows)
    # A run whose job ended without it (no `matches`) is a mismatch too.
    mismatches = int((table["matches"] != True).sum()) if not table.empty else 0  # noqa: E712
    writer.finish(interrupted, {"mismatches": mismatches})
    return writer.folder, table, interrupted


def outcome_table(rows: pd.DataFrame) -> pd.DataFrame:
    """case x scheme (x precision) rows, a column per variant: the outcome, with `!` where it
    is not the expected one and the largest deviation from naive in h where it was measured."""
    def cell(group: pd.DataFrame) -> str:
        outcomes = sorted(set(group["outcome"]))
        text = "/".join(outcomes) + ("" if group["matches"].astype(bool).all() else " !")
        deviation = pd.to_numeric(group.get("naive_deviation_in_h"), errors="coerce").max()
        return text + (f" ({deviation:.0e} h)" if pd.notna(deviation) and deviation > 0 else "")
    table = (rows.groupby(["case", "scheme", "expected", "variant"], sort=False)[list(rows.columns)]
             .apply(cell).unstack("variant"))
    return table.reset_index()
