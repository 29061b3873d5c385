"""The accuracy study's cases as data: one AccuracyCase per case, in CASES, which
the study (harness/studies/accuracy.py), the analysis (harness/analysis/summaries.py), the
report and the tests loop over. A case names its scenes and their resolutions
per preset, the knobs it varies, its end time and frames, its metrics (the
functions below, built from harness/analysis/accuracy.py) with the columns they write,
the errors it is judged by, their error levels and the pictures the report
draws. A new case is one entry here plus its metric.

Every metric takes the geometry from the run's initial state (the column's
width and height, the drop's radius, the tank's width and depth), never a
constant, and a metric with a nonzero value at t = 0 also reports it (its
floor). docs/accuracy.md says what each measures and why.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from harness.analysis import taylor_green
from harness.analysis.accuracy import (Column, ErrorSummary, at_experiment, cloud_axes, elastic_energy, ellipse_semi_axes, floor_front,
                              file_pressure, hydrostatic_error, linear_map_distance, residual_height, tank_regions, weight_error)
from harness.build import REPO_ROOT
from harness.particles import kinetic_energy, potential_energy
from harness.scene import UNIT_BOX, Box, Scene, scene_at_h, with_effects, with_params
from harness.study import OWN_CODE

# The experiments' data, copied into the repository with their sources (tests/data).
DATA = REPO_ROOT / "tests" / "data"
# The dam break runs to T = t sqrt(g / a) = 3, the end of Martin & Moyce's front rows that
# fit the unit box and past the residual height's rows up to 2.57.
DAM_BREAK_END_T = 3.0
# The still tank starts hydrostatic, but its lattice and walls set off a slosh whose kinetic
# energy peaks near t = 1.5 and has fallen to 1/5-1/10 of that by t = 3 (measured at h = 0.043
# to 0.087 to t = 4, docs/accuracy.md): it runs to t = 3 and its pressure is measured over the
# last third, t >= 2, every frame's error averaged (RMS) or taken at its worst (max).
TANK_END = 3.0
TANK_WINDOW = 1 / 3
# The drop's frames for its distance from the exact map: the start, and then FRAMES more.
SYMMETRIC = "symmetric"
# The code of the study's own rows; a peer's rows name theirs (PeerSeries.code).
SPHBENCH = OWN_CODE
ENERGY_GAIN = 1.05


@dataclass(frozen=True)
class Series:
    """One scheme's runs of a case along h: the scene, and per preset the number of fill
    spacings across its first region (coarse to fine), h = spacing_factor * width / cells,
    so that the region holds whole cells at every resolution. `scale_dt`: the scheme's
    fixed time step scales with h (scene_at_h); adaptive ones keep the scene's first dt.
    `picture`: the name under which the report's frames are kept, at the base resolution.
    `along_h`: False for a series that only gives its base to the variations. `change` sets
    the series apart from its scene (another wall treatment), and `label` then names it in
    the rows' scheme column, where a case runs one scheme twice. `path` sets what else
    follows the resolution (the refinement path, given the cells)."""

    scene: str
    cells: Mapping[str, tuple[int, ...]]
    scale_dt: bool = False
    picture: str | None = None
    along_h: bool = True
    change: Callable[[Scene], Scene] | None = None
    label: str | None = None
    path: Callable[[Scene, int], Scene] | None = None

    def h(self, scene: Scene, cells: int) -> float:
        region = scene.fluid[0]
        width = region.hi[0] - region.lo[0] if isinstance(region, Box) else 2 * region.radius
        return float(scene.params["spacing_factor"]) * width / cells

    def at(self, scene: Scene, cells: int) -> Scene:
        h = self.h(scene, cells)
        at = scene_at_h(scene, h) if self.scale_dt else with_params(scene, h=h)
        at = self.path(at, cells) if self.path else at
        return self.change(at) if self.change else at


@dataclass(frozen=True)
class Variation:
    """One knob set off a series' base (its resolution BASE): `change` makes the scene;
    precision, variant and driver options are knobs too."""

    series: int
    knob: str
    value: str
    change: Callable[[Scene], Scene] = lambda scene: scene
    precision: str = "float"
    variant: str = SYMMETRIC
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PeerSeries:
    """Another code's own application on a case, its scheme untouched (docs/accuracy.md,
    "PySPH on the same problems"): `code` names it in the rows, `application` is its
    --case in tools/pysph_accuracy.py; it runs at every resolution of the sphbench series
    `series`, at the same spacing, and its rows take that series' h, so that the report
    pairs them. It runs once per resolution: its time is one measurement. `scheme` names the
    peer's scheme in the rows where a case runs more than one (the code's name otherwise);
    `most_cells` leaves out the resolutions finer than it, where the peer would take hours."""

    code: str
    application: str
    series: int
    scheme: str | None = None
    most_cells: int | None = None

    @property
    def scheme_name(self) -> str:
        return self.scheme or self.code


Metrics = Callable[[Scene, dict[str, Any], np.ndarray], dict[str, Any]]
Picture = Callable[[Scene, dict[str, Any], np.ndarray], tuple[np.ndarray, dict[str, Any]]]


@dataclass(frozen=True)
class AccuracyCase:
    """A case of the accuracy study. `errors` are what it is judged by (the first is its
    main error: the cheapest-configuration table's; the Pareto front is over all of them),
    signed columns whose magnitude is the error; `floors` maps an error to the column with
    the same metric applied to the initial state; `quantities` are the columns (a number or
    a JSON series) whose self-convergence and Richardson order the report gives; `side` the
    other columns the report shows; `columns` every column `metrics` writes."""

    name: str
    description: str
    series: tuple[Series, ...]
    variations: tuple[Variation, ...]
    end: Callable[[Scene], float]
    frames: int
    metrics: Metrics
    columns: tuple[str, ...]
    errors: tuple[str, ...]
    levels: tuple[float, ...]
    floors: Mapping[str, str] = field(default_factory=dict)
    quantities: tuple[str, ...] = ()
    side: tuple[str, ...] = ()
    picture: Picture | None = None
    peers: tuple[PeerSeries, ...] = ()


# The variations' base: each series' second resolution.
BASE = 1


def _experiment(name: str, column: str) -> np.ndarray:
    frame = pd.read_csv(DATA / name, comment="#")
    return frame[["T", column]].to_numpy(dtype=float)


def surge_front_rows() -> np.ndarray:
    """Martin & Moyce's (T, Z) front rows (tests/data/martin_moyce_1952_surge_front.csv)."""
    return _experiment("martin_moyce_1952_surge_front.csv", "Z")


def residual_height_rows() -> np.ndarray:
    """Martin & Moyce's (T, H) residual height rows (tests/data/martin_moyce_1952_residual_height.csv)."""
    return _experiment("martin_moyce_1952_residual_height.csv", "H")


def _frame_times(result: dict[str, Any], frames: np.ndarray) -> np.ndarray:
    return np.linspace(0.0, float(result["time"]), len(frames))


def _front_rows_in_box(scene: Scene, column: Column) -> np.ndarray:
    """The front rows that fit before the box's far wall, Z <= (1 - wall) / a with a the
    scene's column width: the same rows at every resolution (the run's own width, a little
    narrower in the reference lattice, would let a coarse run keep one more row), so that
    the front series of two resolutions compare point by point."""
    region = scene.fluid[0]
    assert isinstance(region, Box), "the dam break's column is a box"
    rows = surge_front_rows()
    return rows[rows[:, 1] <= (UNIT_BOX[1] - column.wall) / (region.hi[0] - region.lo[0])]


def dam_break_column(frames: np.ndarray, spacing: float) -> Column:
    """The column as the run filled it, against the box's back wall and floor."""
    return Column.of(frames[0], spacing, wall=UNIT_BOX[0], floor=UNIT_BOX[0])


def _dam_break_end(scene: Scene) -> float:
    region = scene.fluid[0]
    assert isinstance(region, Box), "the dam break's column is a box"
    return DAM_BREAK_END_T * float(np.sqrt((region.hi[0] - region.lo[0]) / scene.params["g"]))


def dam_break_metrics(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    """The connected front against Martin & Moyce's rows up to the far wall, and the residual
    height at the back wall against theirs after T = 0 (both RMS and bias, and the series at
    the experiment's times for self-convergence); the column's geometry; the energy ratio."""
    spacing = scene.spacing
    column = dam_break_column(frames, spacing)
    times = _frame_times(result, frames)
    front_rows = _front_rows_in_box(scene, column)
    front = at_experiment(times, floor_front(frames, column, spacing), front_rows, result["g"], column.width)
    height_rows = residual_height_rows()
    height_rows = height_rows[(height_rows[:, 0] > 0) & (height_rows[:, 0] <= times[-1] * np.sqrt(
        result["g"] / column.width) * (1 + 1e-9))]
    height = at_experiment(times, residual_height(frames, column, spacing), height_rows, result["g"], column.width)
    # Kinetic + gravitational energy at the end over the start: walls and viscosity only take
    # energy out, so a ratio above 1 is a blow-up that no NaN shows (the reference at h/dx 1.5).
    energy = [float(kinetic_energy(frame, result["mass"]) + potential_energy(frame, result["mass"], result["g"]))
              for frame in (frames[0], frames[-1])]
    return {"front_rms": float(np.sqrt(np.mean((front - front_rows[:, 1]) ** 2))),
            "front_bias": float(np.mean(front - front_rows[:, 1])),
            "front_at_experiment": json.dumps(front.round(6).tolist()),
            "height_rms": float(np.sqrt(np.mean((height - height_rows[:, 1]) ** 2))),
            "height_bias": float(np.mean(height - height_rows[:, 1])),
            "height_at_experiment": json.dumps(height.round(6).tolist()),
            "column_width": column.width, "column_height": column.height,
            "energy_ratio": energy[1] / energy[0]}


# The experiment's times the report's dam-break strip shows (front rows with Z <= 2), and the end.
STRIP_TIMES = (0.43, 0.80, 1.14, 3.0)


def dam_break_picture(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
    """The frames at STRIP_TIMES with the measured front and residual height and the
    experiment's (interpolated where its rows reach)."""
    column = dam_break_column(frames, scene.spacing)
    dimensionless = _frame_times(result, frames) * np.sqrt(result["g"] / column.width)
    picked = [int(np.argmin(np.abs(dimensionless - t))) for t in STRIP_TIMES]
    fronts = floor_front(frames[picked], column, scene.spacing)
    heights = residual_height(frames[picked], column, scene.spacing)

    def experiment(rows: np.ndarray) -> list[float | None]:
        return [float(np.interp(t, rows[:, 0], rows[:, 1])) if rows[0, 0] <= t <= rows[-1, 0] else None
                for t in STRIP_TIMES]

    return frames[picked], {"T": [float(dimensionless[i]) for i in picked], "front_Z": [float(z) for z in fronts],
                            "height_H": [float(value) for value in heights],
                            "experiment_Z": experiment(_front_rows_in_box(scene, column)),
                            "experiment_H": experiment(residual_height_rows()),
                            "column_width": column.width, "column_height": column.height,
                            "wall": column.wall, "scheme": scene.scheme, "h": scene.params["h"]}


def tank_metrics(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    """Pressure deeper than h below the surface, in the interior (farther than h from the floor
    and the side walls) and in the bottom corners (within h of the floor and a side wall), h
    being the kernel's reach, over the frames of the last TANK_WINDOW of the run, against two
    references: rho0 g (H - y) (pressure_*, corner_*) and the weight of the fluid above each
    particle (weight_*, weight_corner_*: the fair one where a column sinks, as it does over
    dynamic boundary particles); RMS of the frames' RMS errors and the worst frame's max; each
    RMS's floor, the same metric on the initial state; the kinetic energy per frame (its
    curve), at the end and at its peak."""
    spacing, h = scene.spacing, float(scene.params["h"])
    tank = Column.of(frames[0], spacing, wall=UNIT_BOX[0], floor=UNIT_BOX[0])
    top = tank.floor + tank.height
    rho0, gravity, c0, mass = result["rho0"], result["g"], result["c0"], result["mass"]
    tait = bool(result["tait"])
    window = frames[_frame_times(result, frames) >= (1 - TANK_WINDOW) * result["time"] * (1 - 1e-9)]

    def errors(frame: np.ndarray) -> tuple[ErrorSummary, ErrorSummary, ErrorSummary, ErrorSummary]:
        inside, corner = tank_regions(frame, tank.width, h)
        return (hydrostatic_error(frame, rho0, gravity, c0, top, h, inside, tait),
                hydrostatic_error(frame, rho0, gravity, c0, top, h, corner, tait),
                weight_error(frame, rho0, gravity, c0, mass, tank.width, spacing, top, h, inside, tait),
                weight_error(frame, rho0, gravity, c0, mass, tank.width, spacing, top, h, corner, tait))

    measured = [errors(frame) for frame in window]
    start = errors(frames[0])
    kinetic = np.asarray(kinetic_energy(frames, result["mass"]), dtype=float)
    metrics: dict[str, Any] = {}
    for k, name in enumerate(("pressure", "corner", "weight", "weight_corner")):
        metrics[f"{name}_rms"] = float(np.sqrt(np.mean([e[k].rms**2 for e in measured])))
        metrics[f"{name}_max"] = max(e[k].max for e in measured)
        metrics[f"{name}_rms_floor"] = start[k].rms
    return {**metrics, "kinetic_final": float(kinetic[-1]), "kinetic_peak": float(kinetic.max()),
            "kinetic_curve": json.dumps([float(f"{value:.4g}") for value in kinetic]),
            "column_width": tank.width, "column_height": tank.height}


def drop_metrics(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    """The semi-axes (x: minor, y: major) and area pi a b of the cloud's second moments at the
    end against Monaghan's ODE, each with its floor (the same metric on the initial circle
    against radius 1), and the particles' RMS distance from the exact linear map of their
    start over the initial radius."""
    minor, major = ellipse_semi_axes(result["time"])
    start_minor, start_major = cloud_axes(frames[0])
    end_small, end_large = cloud_axes(frames[-1])
    radius = (start_minor + start_major) / 2
    return {"major_error": end_large / major - 1, "minor_error": end_small / minor - 1,
            "area_error": end_small * end_large / (minor * major) - 1,
            "major_floor": start_major - 1, "minor_floor": start_minor - 1,
            "area_floor": start_minor * start_major - 1,
            "map_rms": linear_map_distance(frames[0], frames[-1], (minor, major), radius),
            "axes": json.dumps([round(end_small, 7), round(end_large, 7)])}


def drop_picture(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
    minor, major = ellipse_semi_axes(result["time"])
    measured = cloud_axes(frames[-1])
    return frames[-1:], {"t": result["time"], "minor": minor, "major": major, "measured_minor": measured[0],
                         "measured_major": measured[1], "h": scene.params["h"]}


def energy_metrics(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    """Kinetic + elastic energy drift per unit time, relative to the start (the drop has no
    gravity: its gravitational energy is 0)."""
    def total(frame: np.ndarray) -> float:
        return float(kinetic_energy(frame, result["mass"])) + elastic_energy(frame["rho"], result["mass"],
                                                                             result["rho0"], result["c0"])

    start, end = total(frames[0]), total(frames[-1])
    return {"energy_drift_per_time": (end - start) / start / result["time"]}


def vortex_measures(times: np.ndarray, frames: np.ndarray, pressures: np.ndarray, speed: float, reynolds: float,
                    radius: float, side: float) -> dict[str, Any]:
    """The Taylor-Green errors (harness/analysis/taylor_green.py) of frames at `times`, their
    pressures given (a code's own, or Tait's from rho): at the end, the floors at the start,
    and the largest speed's decay per frame over the exact U e^{bt} (its self-convergence).
    `radius` is the reach of PySPH's local pressure average: the run's kernel support."""
    def at(index: int) -> taylor_green.TaylorGreenErrors:
        frame = frames[index]
        x, y = np.mod(frame["x"].astype(float), side), np.mod(frame["y"].astype(float), side)
        return taylor_green.errors(x, y, frame["vx"].astype(float), frame["vy"].astype(float), pressures[index],
                                   float(times[index]), speed, reynolds, radius / taylor_green.PYSPH_SUPPORT_SCALE,
                                   side)

    start, end = at(0), at(len(frames) - 1)
    rate = taylor_green.decay_rate(reynolds, side)
    top = [float(np.hypot(frame["vx"].astype(float), frame["vy"].astype(float)).max()) for frame in frames]
    decay = [value / (speed * np.exp(rate * t)) for value, t in zip(top, times)]
    return {"tg_linf": end.linf, "tg_l1": end.l1, "tg_p_l1": end.p_l1_mean, "tg_p_l1_local": end.p_l1_local,
            "tg_linf_floor": start.linf, "tg_p_l1_local_floor": start.p_l1_local,
            "tg_decay": json.dumps([round(value, 6) for value in decay])}


def taylor_green_metrics(scene: Scene, result: dict[str, Any], frames: np.ndarray) -> dict[str, Any]:
    """The vortex's errors against its exact decay, as PySPH's example measures them (its speed's
    decay, L1 of the speed, L1 of the pressure with the mean removed, and with PySPH's local
    average removed, over the run's kernel support h): U from the scene's region, Re = U L / nu
    from the run's nu and the box's side."""
    speed = float(scene.fluid[0].taylor_green)
    side = UNIT_BOX[1] - UNIT_BOX[0]
    reynolds = speed * side / float(result["nu"])
    pressures = file_pressure(frames["rho"], float(result["rho0"]), float(result["c0"]), bool(result["tait"]))
    return vortex_measures(_frame_times(result, frames), frames, pressures, speed, reynolds, float(result["h"]), side)


WCSPH_WALLS = ("gravity", "pressure", "viscosity", "density_diffusion", "walls")
# Adami, Hu & Adams's wall pressure on the boundary particles (docs/physics.md).
GENERALIZED_WALLS = "generalized_walls"
# The wcsph series again with that wall pressure, along h: its rows' scheme column.
GENERALIZED_LABEL = "wcsph-generalized"
DAM_BREAK_WCSPH_CELLS = {"quick": (16, 25, 36, 50), "full": (25, 50, 72, 100)}
TANK_CELLS = {"quick": (30, 40, 50, 60), "full": (40, 50, 80, 100)}


# The vortex's cells across where edac's background pressure is the scene's own: PySPH's
# taylor_green.py at nx = 50 with pb = rho0 c0^2.
BACKGROUND_PRESSURE_CELLS = 50


def background_pressure_along_h(scene: Scene, cells: int) -> Scene:
    """edac's refinement path: pb proportional to h, the scene's pb at BACKGROUND_PRESSURE_CELLS.
    The transport velocity's amplitude error grows with pb dt / h and does not fall along nx
    at a fixed pb (docs/physics.md, "What the background pressure buys"): pb in proportion to
    h makes it first order."""
    return with_params(scene, pb=float(scene.params["pb"]) * BACKGROUND_PRESSURE_CELLS / cells)


def with_generalized_walls(scene: Scene) -> Scene:
    return with_effects(scene, (*scene.effects, GENERALIZED_WALLS))

DROP_CELLS = {"quick": (26, 40, 60, 80), "full": (26, 40, 80, 160)}

CASES: tuple[AccuracyCase, ...] = (
    AccuracyCase(
        name="dam_break",
        description="the connected surge front and the residual height at the back wall against Martin & "
                    "Moyce (1952), RMS over their rows (front: Z up to the far wall; height: T > 0 to T = 3)",
        series=(Series("dam_break", {"quick": (13, 18, 26, 36), "full": (13, 26, 52, 104)}, scale_dt=True,
                       picture="dam_break-reference"),
                Series("dam_break_wcsph", DAM_BREAK_WCSPH_CELLS, picture="dam_break-wcsph"),
                Series("dam_break_wcsph", DAM_BREAK_WCSPH_CELLS, change=with_generalized_walls,
                       label=GENERALIZED_LABEL),
                Series("dam_break_edac", DAM_BREAK_WCSPH_CELLS)),
        variations=(
            Variation(0, "spacing_factor", "1.5", lambda s: with_params(s, spacing_factor=1.5)),
            # The reference scheme's fixed dt, halved (its base dt scales with h).
            Variation(0, "dt", "base/2", lambda s: with_params(s, dt=s.params["dt"] / 2)),
            Variation(1, "spacing_factor", "4", lambda s: with_params(s, spacing_factor=4.0)),
            *(Variation(1, "cfl", f"{c:g}", lambda s, c=c: with_params(s, cfl=c)) for c in (0.1, 0.4)),
            *(Variation(1, "alpha", f"{a:g}", lambda s, a=a: with_params(s, alpha=a)) for a in (0.05, 0.2)),
            Variation(1, "delta", "0", lambda s: with_params(s, delta=0.0)),
            Variation(1, "walls", "walls", lambda s: with_effects(s, WCSPH_WALLS)),
            Variation(1, "walls", "generalized", with_generalized_walls),
            Variation(1, "precision", "double", precision="double"),
            # Knobs that must not change accuracy beyond round-off.
            Variation(1, "variant", "binned", variant="binned"),
            Variation(1, "sort_every", "1", options={"sort_every": 1}),
        ),
        end=_dam_break_end, frames=60, metrics=dam_break_metrics,
        columns=("front_rms", "front_bias", "front_at_experiment", "height_rms", "height_bias",
                 "height_at_experiment", "column_width", "column_height", "energy_ratio"),
        errors=("front_rms", "height_rms"), levels=(0.15, 0.1, 0.06),
        quantities=("front_at_experiment", "height_at_experiment"),
        side=("front_bias", "height_bias", "column_width", "energy_ratio"), picture=dam_break_picture,
        peers=(PeerSeries("pysph", "dam_break", series=1),)),
    AccuracyCase(
        name="still_tank",
        description="pressure against rho0 g (H - y) over rho0 g H, deeper than h below the surface, in the "
                    "interior and the bottom corners (within h of the floor and a side wall), over t >= 2 of 3",
        series=(Series("still_tank_wcsph", TANK_CELLS),
                Series("still_tank_wcsph", TANK_CELLS, change=with_generalized_walls, label=GENERALIZED_LABEL),
                Series("still_tank_edac", TANK_CELLS)),
        variations=(Variation(0, "walls", "walls", lambda s: with_effects(s, WCSPH_WALLS)),
                    Variation(0, "walls", "generalized", with_generalized_walls),
                    # The kernel's lattice sum, 0.974 of exact at h/dx 2.6, is 0.999 at 4: a
                    # pressure gradient on the lattice 2.6% short, or 0.1% (issue 38).
                    Variation(0, "spacing_factor", "4", lambda s: with_params(s, spacing_factor=4.0)),
                    Variation(0, "spacing_factor", "4 generalized",
                              lambda s: with_generalized_walls(with_params(s, spacing_factor=4.0)))),
        end=lambda scene: TANK_END, frames=30, metrics=tank_metrics,
        columns=("pressure_rms", "pressure_max", "corner_rms", "corner_max", "weight_rms", "weight_max",
                 "weight_corner_rms", "weight_corner_max", "pressure_rms_floor", "corner_rms_floor",
                 "weight_rms_floor", "weight_corner_rms_floor", "kinetic_final", "kinetic_peak",
                 "kinetic_curve", "column_width", "column_height"),
        errors=("pressure_rms", "corner_rms"), levels=(0.05, 0.02),
        side=("pressure_max", "corner_max", "weight_rms", "weight_corner_rms", "weight_max", "weight_corner_max",
              "kinetic_final", "kinetic_peak"),
        floors={"pressure_rms": "pressure_rms_floor", "corner_rms": "corner_rms_floor",
                "weight_rms": "weight_rms_floor", "weight_corner_rms": "weight_corner_rms_floor"}),
    AccuracyCase(
        name="elliptical_drop",
        description="the semi-axes and area of the cloud's second moments at t = 0.0076 against Monaghan's "
                    "(1994) ODE, and the RMS distance from the exact linear map over the radius",
        series=(Series("elliptical_drop", DROP_CELLS, picture="elliptical_drop"),
                Series("elliptical_drop_edac", DROP_CELLS)),
        variations=(
            # The drop stretches its lattice 3.8x along y, to h/dy = 1.34 at h/dx 2.6: its area then
            # grows (measured at dx 0.05 and 0.025); more neighbours keep it.
            Variation(0, "spacing_factor", "4", lambda s: with_params(s, spacing_factor=4.0)),
        ),
        end=lambda scene: float(scene.run["time"]), frames=4, metrics=drop_metrics,
        columns=("major_error", "minor_error", "area_error", "major_floor", "minor_floor", "area_floor", "map_rms",
                 "axes"),
        # The minor axis first: the major is within 0.5% at every h, the minor 11-13% wide down to
        # h = 0.065 and 4% at 0.0325 (the lattice stretched 3.8x along y leaves too few neighbours
        # across it; h/dx 4 keeps it within 2%).
        errors=("minor_error", "major_error"), levels=(0.12, 0.02),
        floors={"major_error": "major_floor", "minor_error": "minor_floor", "area_error": "area_floor"},
        quantities=("axes",), side=("area_error", "map_rms", "minor_floor", "major_floor"), picture=drop_picture,
        peers=(PeerSeries("pysph", "elliptical_drop", series=0),)),
    AccuracyCase(
        name="taylor_green",
        description="the Taylor-Green vortex at Re = 100 against its exact decay at t = 2, as PySPH's "
                    "examples/taylor_green.py measures it: the largest speed's decay (L-inf), the speed's L1 and "
                    "the pressure's L1 with the mean removed, each relative",
        series=(Series("taylor_green", {"quick": (20, 25, 32, 40), "full": (25, 50, 100, 200)}),
                Series("taylor_green_edac", {"quick": (20, 25, 32, 40), "full": (25, 50, 100, 200)},
                       path=background_pressure_along_h)),
        variations=(
            Variation(0, "delta", "0.1", lambda s: with_effects(s, (*s.effects, "density_diffusion"))),
            Variation(0, "alpha", "0.02", lambda s: with_params(with_effects(s, (*s.effects, "viscosity")), alpha=0.02)),
            Variation(0, "spacing_factor", "4", lambda s: with_params(s, spacing_factor=4.0)),
            Variation(0, "pb", "5", lambda s: with_params(s, pb=5.0)),
            # edac: its base's pb halved and doubled (the transport velocity's strength is pb dt,
            # docs/physics.md, "What the background pressure buys"), and PySPH's two
            # corrections of it.
            *(Variation(1, "pb", label, lambda s, f=factor: with_params(s, pb=f * float(s.params["pb"])))
              for label, factor in (("base/2", 0.5), ("base*2", 2.0))),
            Variation(1, "cfl", "0.1", lambda s: with_params(s, cfl=0.1)),
            *(Variation(1, "effects", f"+{effect}", lambda s, e=effect: with_effects(s, (*s.effects, e)))
              for effect in ("average_pressure", "artificial_stress")),
        ),
        end=lambda scene: float(scene.run["time"]), frames=20, metrics=taylor_green_metrics,
        columns=("tg_linf", "tg_l1", "tg_p_l1", "tg_p_l1_local", "tg_linf_floor", "tg_p_l1_local_floor", "tg_decay"),
        # 0.02: the decay error PySPH's edac reaches at nx = 50, so the table says which code
        # gets there in less time.
        errors=("tg_linf", "tg_l1", "tg_p_l1"), levels=(0.8, 0.1, 0.02),
        floors={"tg_linf": "tg_linf_floor"}, quantities=("tg_decay",),
        side=("tg_p_l1_local", "tg_p_l1_local_floor", "tg_linf_floor"),
        # PySPH takes 7 minutes at nx = 50 on one core of the 2-core machine and about 8 times
        # that at each doubling of nx.
        peers=(PeerSeries("pysph", "taylor_green", series=0, scheme="pysph-wcsph", most_cells=50),
               PeerSeries("pysph", "taylor_green_edac", series=0, scheme="pysph-edac", most_cells=50))),
    AccuracyCase(
        name="energy",
        description="relative drift of kinetic + elastic energy per unit time of the drop with pressure only "
                    "(no gravity, viscosity, diffusion or walls)",
        series=(Series("elliptical_drop", DROP_CELLS, along_h=False),),
        variations=tuple(Variation(0, "cfl", f"{c:g}", lambda s, c=c: with_params(with_effects(s, ("pressure",)),
                                                                                  cfl=c))
                         for c in (0.1, 0.2)),
        end=lambda scene: float(scene.run["time"]), frames=8, metrics=energy_metrics,
        columns=("energy_drift_per_time",), errors=("energy_drift_per_time",), levels=(0.01, 0.001)),
)

CASE_NAMES = tuple(case.name for case in CASES)


def case_named(name: str) -> AccuracyCase:
    for case in CASES:
        if case.name == name:
            return case
    raise KeyError(f"no accuracy case {name!r} (known: {', '.join(CASE_NAMES)})")


def metric_columns() -> tuple[str, ...]:
    """Every column some case's metrics write, each once, in case order."""
    return tuple(dict.fromkeys(column for case in CASES for column in case.columns))
