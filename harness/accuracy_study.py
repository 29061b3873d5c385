"""`python -m harness accuracy`: what accuracy costs in time (issue 10).

Every configuration runs a case to its physical time in fresh processes, with
repetitions, and becomes rows of `results/accuracy-<UTC time>/runs.csv`: the
knobs, the errors the harness computes from its frames (harness/accuracy.py),
the time to solution (the driver's timed step loop, and the whole process)
and the JSON line's fields. A configuration that blows up is a row with its
status, never a crash of the study.

Cases (each configuration varies one knob from its case's base):
- dam_break, both schemes: the connected surge front Z(T) against Martin &
  Moyce (1952), rows with Z <= 2, RMS and mean bias; the front at the
  experiment's times is stored so that self-convergence can be computed
  against the finest run of the same scheme.
- still_tank (wcsph): pressure against rho0 g (H - y) deeper than 2h below
  the surface at the end; kinetic energy left.
- elliptical_drop (wcsph): the semi-major axis at t = 0.0076 against
  Monaghan's ODE, and the drop's area (convex hull) against pi.
- energy (wcsph): kinetic + gravitational + elastic energy drift per unit
  time of the elliptical drop with pressure only (no viscosity, no diffusion,
  no walls).
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial import ConvexHull
from tqdm import tqdm

from harness.accuracy import (elastic_energy, ellipse_semi_axes, floor_front, front_error, hydrostatic_error,
                              semi_major_axis)
from harness.build import REPO_ROOT
from harness.driver import Driver, RunError, openmp_environment
from harness.errors import HarnessInputError
from harness.files import write_atomically, write_text_atomically
from harness.particles import kinetic_energy, load_particles, potential_energy
from harness.points import flatten_result
from harness.provenance import utc_now
from harness.runner import run_plan
from harness.scene import Scene, load_scene, scene_at_h, with_effects, with_params
from harness.stats import warn_few_repetitions
from harness.study import RUN_COLUMNS, StudyWriter, check_study_output

COLUMN_WIDTH, GRAVITY, DAM_BREAK_T3 = 0.5, 9.8, 0.6776
STILL_TANK_TIME = 1.0
ACCURACY_COLUMNS = (*RUN_COLUMNS, "case", "knob", "value", "variant_knob", "sort_every", "time_to_solution",
                    "front_rms", "front_bias", "front_at_experiment", "energy_ratio", "pressure_rms", "pressure_max",
                    "kinetic_final", "semi_major_error", "area_error", "energy_drift_per_time")
CASES = ("dam_break", "still_tank", "elliptical_drop", "energy")
FRAMES = {"dam_break": 60, "still_tank": 10, "elliptical_drop": 4, "energy": 8}


@dataclass(frozen=True)
class Configuration:
    """One case at one setting of one knob (the others at the case's base)."""

    case: str
    scene: Scene
    knob: str
    value: str
    precision: str = "float"
    variant: str = "symmetric"
    options: dict[str, Any] = field(default_factory=dict)
    picture: str | None = None  # keep frames under this name for the report's pictures (first repetition)


@dataclass(frozen=True)
class AccuracyPreset:
    description: str
    repetitions: int
    reference_hs: tuple[float, ...]
    wcsph_hs: tuple[float, ...]
    tank_hs: tuple[float, ...]
    drop_hs: tuple[float, ...]


ACCURACY_PRESETS = {
    "quick": AccuracyPreset("3-4 resolutions per case at small n, 5 repetitions (4 minutes on a 2-core EPYC VM, "
                            "11 on a 2-core 2.0 GHz Xeon)", 5,
                            (0.05, 0.035, 0.025, 0.018), (0.08, 0.052, 0.037, 0.026), (0.08, 0.05, 0.035),
                            (0.2, 0.13, 0.065)),
    "full": AccuracyPreset("4 resolutions per case up to dx = 0.005, 5 repetitions (about an hour)", 5,
                           (0.05, 0.02, 0.01, 0.005), (0.052, 0.026, 0.018, 0.013), (0.08, 0.05, 0.03),
                           (0.2, 0.13, 0.065, 0.0325)),
}


@dataclass(frozen=True, kw_only=True)
class AccuracyConfig:
    binaries: dict[str, Path]
    results_dir: Path
    preset: str = "quick"
    cases: tuple[str, ...] = CASES
    repetitions: int | None = None
    name: str = "accuracy"
    timeout: float = 3600.0
    repo_root: Path = REPO_ROOT

    def settings(self) -> dict[str, Any]:
        return {"preset": self.preset, "cases": list(self.cases), "repetitions": self.repetitions,
                "name": self.name, "timeout": self.timeout}


def plan_configurations(driver: Driver, preset: AccuracyPreset, cases: tuple[str, ...],
                        scenes_dir: Path = REPO_ROOT / "scenes") -> list[Configuration]:
    """Every configuration of the preset, case by case (the knob tables of the issue)."""
    load = lambda name: load_scene(scenes_dir / f"{name}.toml", driver.flags)  # noqa: E731
    configurations: list[Configuration] = []
    if "dam_break" in cases:
        reference, wcsph = load("dam_break"), load("dam_break_wcsph")
        configurations += [Configuration("dam_break", scene_at_h(reference, h), "h", f"{h:g}",
                                         picture="dam_break-reference" if h == preset.reference_hs[1] else None)
                           for h in preset.reference_hs]
        middle = scene_at_h(reference, preset.reference_hs[1])
        configurations += [
            Configuration("dam_break", with_params(middle, spacing_factor=1.5), "spacing_factor", "1.5"),
            # The reference scheme's fixed dt, halved (its base dt scales with h).
            Configuration("dam_break", with_params(middle, dt=middle.params["dt"] / 2), "dt", "base/2"),
        ]
        configurations += [Configuration("dam_break", with_params(wcsph, h=h), "h", f"{h:g}",
                                         picture="dam_break-wcsph" if h == preset.wcsph_hs[1] else None)
                           for h in preset.wcsph_hs]
        base = with_params(wcsph, h=preset.wcsph_hs[1])
        configurations += [
            Configuration("dam_break", with_params(base, spacing_factor=4.0), "spacing_factor", "4"),
            *(Configuration("dam_break", with_params(base, cfl=c), "cfl", f"{c:g}") for c in (0.1, 0.4)),
            *(Configuration("dam_break", with_params(base, alpha=a), "alpha", f"{a:g}") for a in (0.05, 0.2)),
            Configuration("dam_break", with_params(base, delta=0.0), "delta", "0"),
            Configuration("dam_break", with_effects(base, ("gravity", "pressure", "viscosity", "density_diffusion",
                                                           "walls")), "walls", "walls"),
            Configuration("dam_break", base, "precision", "double", precision="double"),
            # Knobs that must not change accuracy beyond round-off.
            Configuration("dam_break", base, "variant", "binned", variant="binned"),
            Configuration("dam_break", base, "sort_every", "1", options={"sort_every": 1}),
        ]
    if "still_tank" in cases:
        tank = load("still_tank_wcsph")
        configurations += [Configuration("still_tank", with_params(tank, h=h), "h", f"{h:g}") for h in preset.tank_hs]
        configurations.append(Configuration(
            "still_tank", with_effects(with_params(tank, h=preset.tank_hs[-1]),
                                       ("gravity", "pressure", "viscosity", "density_diffusion", "walls")),
            "walls", "walls"))
    drop = load("elliptical_drop")
    if "elliptical_drop" in cases:
        configurations += [Configuration("elliptical_drop", with_params(drop, h=h), "h", f"{h:g}",
                                         picture="elliptical_drop" if h == min(preset.drop_hs) else None)
                           for h in preset.drop_hs]
        # The drop stretches its lattice 3.8x along y, to h/dy = 1.34 at h/dx 2.6: its area then
        # grows 9% (measured at dx 0.05 and 0.025); more neighbours keep it (0.4% at h/dx 4).
        configurations.append(Configuration("elliptical_drop", with_params(drop, h=preset.drop_hs[1],
                                                                           spacing_factor=4.0),
                                            "spacing_factor", "4"))
    if "energy" in cases:
        conservative = with_effects(with_params(drop, h=preset.drop_hs[1]), ("pressure",))
        configurations += [Configuration("energy", with_params(conservative, cfl=c), "cfl", f"{c:g}")
                           for c in (0.1, 0.2)]
    return configurations


def run_accuracy_study(config: AccuracyConfig, progress: bool = True) -> tuple[Path, pd.DataFrame, bool]:
    """Run every configuration into a new study folder; returns (folder, rows, interrupted)."""
    if config.preset not in ACCURACY_PRESETS:
        raise HarnessInputError(f"unknown preset {config.preset!r} (known: {', '.join(ACCURACY_PRESETS)})")
    unknown = [case for case in config.cases if case not in CASES]
    if unknown or not config.cases:
        raise HarnessInputError(f"unknown or no cases {unknown or []!r} (known: {', '.join(CASES)})")
    preset = ACCURACY_PRESETS[config.preset]
    repetitions = preset.repetitions if config.repetitions is None else config.repetitions
    if repetitions < 1:
        raise HarnessInputError(f"--repetitions must be >= 1, got {repetitions}")
    check_study_output(config.name, config.results_dir)
    drivers = {precision: Driver.load(binary) for precision, binary in config.binaries.items()}
    configurations = plan_configurations(drivers["float"], preset, config.cases)
    warn_few_repetitions(repetitions)
    plan = [(repetition, item) for repetition in range(repetitions) for item in configurations]
    writer = StudyWriter(config.results_dir, config.name, "accuracy",
                         {**config.settings(), "repetitions": repetitions, "configurations": len(configurations)},
                         config.repo_root, ACCURACY_COLUMNS)

    pictures = writer.folder / "frames"

    def run_one(item: tuple[int, Configuration], bar: tqdm) -> tuple[dict[str, Any], dict[str, Any] | None]:
        repetition, configuration = item
        keep = pictures if repetition == 0 and configuration.picture else None
        return run_configuration(configuration, drivers[configuration.precision], repetition, config, bar, keep)

    rows, interrupted = run_plan(writer, plan, run_one,
                                 lambda item: dict(case=item[1].case, knob=item[1].knob, value=item[1].value,
                                                   rep=item[0]), progress)
    writer.finish(interrupted)
    return writer.folder, pd.DataFrame(rows), interrupted


def run_configuration(configuration: Configuration, driver: Driver, repetition: int, config: AccuracyConfig,
                      bar: tqdm | None = None, pictures: Path | None = None) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """One fresh process to the case's physical time; its row with the errors, an unstable run's too.
    With `pictures`, the frames the report draws are kept there (keep_pictures)."""
    scene = configuration.scene
    with tempfile.TemporaryDirectory(prefix="sphbench-accuracy-") as folder:
        work = Path(folder)
        initial = driver.initial_state(scene, work, config.timeout)
        frames_path, final_path = work / "frames.npy", work / "final.npy"
        end = DAM_BREAK_T3 if configuration.case == "dam_break" else (
            STILL_TANK_TIME if configuration.case == "still_tank" else scene.run["time"])
        command = driver.command(scene, configuration.variant, initial, time=end, frame_count=FRAMES[configuration.case],
                                 frames=frames_path, out=final_path, **configuration.options)
        started = time.monotonic()
        try:
            result = driver.run(command, config.timeout, env=openmp_environment(1))
            frames = load_particles(frames_path)
            errors = ERRORS[configuration.case](scene, result, frames)
            if pictures is not None and configuration.picture:
                keep_pictures(pictures, configuration, scene, result, frames)
        except RunError as exc:
            if not exc.unstable:
                raise
            (bar.write if bar else print)(f"warning: {configuration.case} {configuration.knob}={configuration.value}: "
                                          f"{exc}")
            result, errors = exc.result, {}
        wall = time.monotonic() - started
    row = flatten_result(result)
    row.update(study=config.name, scene=scene.name, case=configuration.case, knob=configuration.knob,
               value=configuration.value, variant_knob=configuration.variant,
               sort_every=configuration.options.get("sort_every"), repetition=repetition, threads=1,
               h=scene.params["h"], time_to_solution=result.get("seconds"), wall_seconds=wall,
               seconds_per_step=result["seconds"] / result["steps"] if result.get("steps") else float("nan"),
               date=utc_now().isoformat(timespec="seconds"), **errors)
    return row, result.get("build")


# The experiment's times the report's dam-break strip shows (Z <= 2 rows), and the end.
STRIP_TIMES = (0.43, 0.80, 1.14, 3.0)


def keep_pictures(folder: Path, configuration: Configuration, scene: Scene, result: dict[str, Any],
                  frames: np.ndarray) -> None:
    """The few frames the report draws: the dam break at STRIP_TIMES with its front, or the
    drop's last frame with its exact semi-axes; an .npy and a .json each, written atomically."""
    folder.mkdir(exist_ok=True)
    times = np.linspace(0.0, result["time"], len(frames))
    if configuration.case == "dam_break":
        dimensionless = times * np.sqrt(GRAVITY / COLUMN_WIDTH)
        picked = [int(np.argmin(np.abs(dimensionless - t))) for t in STRIP_TIMES]
        fronts = floor_front(frames[picked], COLUMN_WIDTH, scene.spacing)
        rows = _experiment_rows()
        experiment = [float(np.interp(t, rows[:, 0], rows[:, 1])) if rows[0, 0] <= t <= rows[-1, 0] else None
                      for t in STRIP_TIMES]
        meta = {"T": [float(dimensionless[i]) for i in picked], "front_Z": [float(z) for z in fronts],
                "experiment_Z": experiment, "column_width": COLUMN_WIDTH, "scheme": scene.scheme,
                "h": scene.params["h"]}
    else:
        picked = [len(frames) - 1]
        minor, major = ellipse_semi_axes(result["time"])
        meta = {"t": result["time"], "minor": minor, "major": major, "h": scene.params["h"]}
    write_atomically(folder / f"{configuration.picture}.npy",
                     lambda tmp: _save(tmp, frames[picked]))
    write_text_atomically(folder / f"{configuration.picture}.json", json.dumps(meta, indent=2) + "\n")


def _save(path: Path, array: np.ndarray) -> None:
    with open(path, "wb") as stream:
        np.save(stream, array, allow_pickle=False)


def _experiment_rows() -> np.ndarray:
    """Martin & Moyce's (T, Z) rows that apply in the unit box (Z <= 2)."""
    experiment = pd.read_csv(REPO_ROOT / "tests/data/martin_moyce_1952_surge_front.csv", comment="#")
    return experiment.loc[experiment["Z"] <= 2, ["T", "Z"]].to_numpy()


def _dam_break_errors(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    rows = _experiment_rows()
    times = np.linspace(0.0, result["time"], len(frames))
    front = floor_front(frames, COLUMN_WIDTH, scene.spacing)
    error = front_error(times, front, rows, GRAVITY, COLUMN_WIDTH)
    at = np.interp(rows[:, 0], times * np.sqrt(GRAVITY / COLUMN_WIDTH), front)
    # Kinetic + gravitational energy at the end over the start: walls and viscosity only take
    # energy out, so a ratio above 1 is a blow-up that no NaN shows (the reference at h/dx 1.5).
    energy = [float(kinetic_energy(frame, result["mass"]) + potential_energy(frame, result["mass"], result["g"]))
              for frame in (frames[0], frames[-1])]
    return {"front_rms": error.rms, "front_bias": error.bias, "front_at_experiment": json.dumps(at.round(6).tolist()),
            "energy_ratio": energy[1] / energy[0]}


def _still_tank_errors(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    top = float(frames[0]["y"].max()) + scene.spacing / 2
    error = hydrostatic_error(frames[-1], result["rho0"], result["g"], result["c0"], top, 2 * scene.params["h"])
    return {"pressure_rms": error.rms, "pressure_max": error.max,
            "kinetic_final": float(kinetic_energy(frames[-1], result["mass"]))}


def _drop_errors(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    _, exact = ellipse_semi_axes(result["time"])
    measured = semi_major_axis(frames[-1], scene.spacing, exact)
    area = ConvexHull(np.column_stack([frames[-1]["x"], frames[-1]["y"]]).astype(np.float64)).volume
    start = ConvexHull(np.column_stack([frames[0]["x"], frames[0]["y"]]).astype(np.float64)).volume
    return {"semi_major_error": (measured - exact) / exact, "area_error": area / start - 1}


def _energy_errors(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    def total(frame: np.ndarray) -> float:
        return (float(kinetic_energy(frame, result["mass"])) + float(potential_energy(frame, result["mass"], 0.0))
                + elastic_energy(frame["rho"], result["mass"], result["rho0"], result["c0"]))

    start, end = total(frames[0]), total(frames[-1])
    return {"energy_drift_per_time": (end - start) / start / result["time"]}


ERRORS: dict[str, Callable[[Scene, dict[str, Any], np.ndarray], dict[str, Any]]] = {
    "dam_break": _dam_break_errors, "still_tank": _still_tank_errors,
    "elliptical_drop": _drop_errors, "energy": _energy_errors,
}
