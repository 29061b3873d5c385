"""The accuracy study's metrics (harness/analysis/accuracy.py, harness/analysis/cases.py) on
synthetic states with known answers: a filled column measuring its own
geometry, a connected front, a residual column with a film stuck above it, a
hydrostatic layer with bad corners, a uniform ellipse, an exact linear map, a
Pareto set in two errors; and the report's statistics on known rows (one point
per resolution, intervals only from four, Richardson's order from the three
finest, halving only where the order's interval excludes 0, repetitions that
disagree flagged)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from harness.analysis.accuracy import (Column, cloud_axes, floor_front, hydrostatic_error, linear_map_distance, pareto_front,
                              residual_height, surge_front, tank_regions)
from harness.analysis.summaries import accuracy_report
from harness.analysis.cases import CASES, metric_columns
from harness.analysis.fit import FitError, order_fit, richardson_order
from harness.particles import particle_dtype
from harness.study import Study, migrated


def particles(x: np.ndarray, y: np.ndarray, rho: np.ndarray | float = 1000.0) -> np.ndarray:
    records = np.zeros(np.shape(x), particle_dtype("double"))
    records["x"], records["y"], records["rho"] = x, y, rho
    records["id"] = np.arange(records.size, dtype=np.uint32).reshape(records.shape)
    return records


def test_floor_front_is_the_connected_leading_edge() -> None:
    """A floor layer of two rows, x = 0..1 at spacing 0.01, and a droplet thrown to x = 1.8:
    the farthest particle says 1.8, the connected front 1.0 plus the half spacing its particle
    stands for; a particle above the floor band does not count, however far it is."""
    x = np.tile(np.linspace(0.0, 1.0, 101), 2)
    y = np.repeat([0.0, 0.01], 101)
    column = Column(wall=0.0, floor=0.0, width=0.5, height=0.5)
    splash = particles(np.append(x, 1.8), np.append(y, 0.0))[None, :]
    assert surge_front(splash, 0.5)[0] == pytest.approx(3.6)
    assert floor_front(splash, column, spacing=0.01)[0] == pytest.approx(2.01)
    lifted = particles(np.append(x, [1.8, 1.81, 1.82]), np.append(y, [0.5, 0.5, 0.5]))[None, :]
    assert floor_front(lifted, column, spacing=0.01)[0] == pytest.approx(2.01)
    # Two frames: the front follows each; a wall elsewhere shifts it.
    moved = np.concatenate([splash, particles(np.append(x + 0.2, 1.9), np.append(y, 0.0))[None, :]])
    assert floor_front(moved, column, spacing=0.01).tolist() == pytest.approx([2.01, 2.41])
    assert floor_front(splash, Column(0.1, 0.0, 0.5, 0.5), spacing=0.01)[0] == pytest.approx(1.81)


@pytest.mark.parametrize("cells", [13, 25, 26, 50])
def test_a_filled_column_measures_its_own_geometry(cells: int) -> None:
    """A cell fill of the square column of side 0.5: width and height 0.5, front Z = 1 and
    residual height 1 at t = 0 (the metrics' floor is 0 by construction); the seed's lattice
    (points from the wall) is half a spacing narrower, and the metrics divide by that."""
    dx = 0.5 / cells
    centres = (np.arange(cells) + 0.5) * dx
    x, y = np.meshgrid(centres, centres, indexing="ij")
    fill = particles(x.ravel(), y.ravel())
    column = Column.of(fill, dx, wall=0.0, floor=0.0)
    assert column.width == pytest.approx(0.5) and column.height == pytest.approx(0.5)
    assert floor_front(fill[None, :], column, dx)[0] == pytest.approx(1.0)
    assert residual_height(fill[None, :], column, dx)[0] == pytest.approx(1.0)
    lattice = particles((x - dx / 2).ravel(), (y - dx / 2).ravel())
    seed = Column.of(lattice, dx, wall=0.0, floor=0.0)
    assert seed.width == pytest.approx(0.5 - dx / 2) and seed.height == pytest.approx(0.5 - dx / 2)
    assert floor_front(lattice[None, :], seed, dx)[0] == pytest.approx(1.0)


def test_residual_height_is_cut_at_the_first_gap() -> None:
    """Two columns of particles at the wall up to y = 0.2, then a film from 0.3 to 0.6 stuck
    higher up: the height is the column's top face, 0.2 + dx/2, over H0; the film does not
    count, nor does a particle farther than two spacings from the wall; nothing near the
    floor gives 0."""
    dx = 0.01
    column = Column(wall=0.0, floor=0.0, width=0.5, height=0.5)
    lower = np.arange(0.005, 0.2001, dx)
    film = np.arange(0.3, 0.6, dx)
    ys = np.concatenate([lower, lower, film])
    xs = np.concatenate([np.full(lower.size, 0.005), np.full(lower.size, 0.015), np.full(film.size, 0.005)])
    frame = particles(np.append(xs, 0.4), np.append(ys, 0.9))
    assert residual_height(frame[None, :], column, dx)[0] == pytest.approx((lower[-1] + dx / 2) / 0.5)
    lifted = particles(np.full(film.size, 0.005), film)
    assert residual_height(lifted[None, :], column, dx)[0] == 0.0


def test_tank_regions_split_the_interior_from_the_corners() -> None:
    """A hydrostatic layer whose bottom corners are 10% over: the interior shows no error, the
    corners 0.1 at most; a particle near a side wall but high up is in neither."""
    rho0, gravity, c0, top, band = 1000.0, 9.8, 20.0, 0.3, 0.05
    x, y = [a.ravel() for a in np.meshgrid(np.arange(0.005, 1.0, 0.01), np.arange(0.005, 0.3, 0.01),
                                           indexing="ij")]
    layer = particles(x, y)
    interior, corners = tank_regions(layer, 1.0, band)
    pressure = rho0 * gravity * (top - y) + np.where(corners, 0.1 * rho0 * gravity * top, 0.0)
    layer["rho"] = rho0 * (1 + pressure / (c0 * c0 * rho0 / 7)) ** (1 / 7)
    assert hydrostatic_error(layer, rho0, gravity, c0, top, 0.0, interior).max < 1e-9
    assert hydrostatic_error(layer, rho0, gravity, c0, top, 0.0, corners).max == pytest.approx(0.1)
    side_high = (x < band) & (y > band)
    assert side_high.any() and not (interior | corners)[side_high].any()


def test_second_moments_give_a_uniform_ellipse_its_semi_axes() -> None:
    """A fine cell fill of x^2/a^2 + y^2/b^2 < 1 (a = 0.5, b = 2): semi-axes 2 sqrt(eigenvalue)
    within the fill's resolution, smaller first; rotated, the same."""
    dx = 0.004
    grid = np.arange(-2.0 + dx / 2, 2.0, dx)
    x, y = np.meshgrid(grid, grid, indexing="ij")
    inside = (x / 0.5) ** 2 + (y / 2.0) ** 2 < 1
    assert cloud_axes(particles(x[inside], y[inside])) == pytest.approx((0.5, 2.0), rel=2e-3)
    angle = 0.7
    turned = particles(np.cos(angle) * x[inside] - np.sin(angle) * y[inside],
                       np.sin(angle) * x[inside] + np.cos(angle) * y[inside])
    assert cloud_axes(turned) == pytest.approx((0.5, 2.0), rel=2e-3)


def test_linear_map_distance_is_zero_for_the_exact_flow() -> None:
    rng = np.random.default_rng(7)
    start = particles(rng.uniform(-1, 1, 200), rng.uniform(-1, 1, 200))
    mapped = particles(0.5 * start["x"], 2.0 * start["y"])
    assert linear_map_distance(start, mapped, (0.5, 2.0), 1.0) == pytest.approx(0.0, abs=1e-12)
    shifted = particles(mapped["x"] + 0.03, mapped["y"] - 0.04)
    assert linear_map_distance(start, shifted, (0.5, 2.0), 2.0) == pytest.approx(0.025)


def test_pareto_front_over_two_errors_keeps_what_is_better_in_either() -> None:
    """Cheap and good in the front but bad in the height (damped walls): it stays on the
    front, and so does the costlier one good in both; one worse in both than another at the
    same cost goes. On the front error alone, only the cheap one stays."""
    cost = np.array([1.0, 2.0, 2.0])
    errors = np.array([[0.05, 0.30], [0.08, 0.04], [0.09, 0.05]])
    assert pareto_front(cost, errors).tolist() == [True, True, False]
    assert pareto_front(cost, errors[:, 0]).tolist() == [True, False, False]
    # A knob that changes only round-off (1e-7 better, dearer) ties with its base: off the front.
    assert pareto_front(np.array([1.0, 1.2]), np.array([0.1152, 0.1152 - 1e-7])).tolist() == [True, False]
    assert pareto_front(np.array([1.0, 1.2]), np.array([0.1152, 0.1]), tie=1e-3).tolist() == [True, True]


def test_order_fit_has_an_interval_only_from_four_resolutions() -> None:
    h = np.array([0.08, 0.04, 0.02, 0.01])
    error = 3 * h**1.5 * np.array([1.02, 0.99, 1.01, 0.98])
    four = order_fit(h, error)
    assert four.order == pytest.approx(1.5, abs=0.05) and four.low < 1.5 < four.high and four.excludes_zero
    three = order_fit(h[:3], error[:3])
    assert np.isnan(three.low) and np.isnan(three.high) and not three.excludes_zero
    with pytest.raises(FitError, match="copies"):
        order_fit(np.repeat(h, 2), np.repeat(error, 2))
    flat = order_fit(h, np.array([0.1, 0.12, 0.09, 0.11]))
    assert flat.low < 0 < flat.high and not flat.excludes_zero


def test_richardson_order_from_the_three_finest() -> None:
    h = np.array([0.1, 0.05, 0.03, 0.02])
    # A series of two numbers converging at order 1.3, unequal ratios; the coarsest is off the
    # power law and must not matter.
    values = [np.array([1.0, 2.0]) + np.array([0.5, -0.2]) * value**1.3 for value in h]
    values[0] = values[0] + 5
    assert richardson_order(h, values) == pytest.approx(1.3, rel=1e-6)
    # Differences that grow with refinement fit no positive order.
    assert np.isnan(richardson_order(h, [np.array([value**-1.0]) for value in h]))
    assert np.isnan(richardson_order(h[:2], values[:2]))


def accuracy_rows(repetitions: int = 3) -> list[dict]:
    """Known rows: the drop's minor-axis error 2 h (order 1) at four resolutions, time 4x per
    halving; a knob that must not matter; a blow-up; a configuration that gained energy."""
    rows = []
    for repetition in range(repetitions):
        for h, seconds in ((0.08, 0.25), (0.04, 1.0), (0.02, 4.0), (0.01, 16.0)):
            rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="h", value=f"{h:g}", h=h, n=int(1 / h**2),
                             status="ok", repetition=repetition, time_to_solution=seconds * (1 + 0.01 * repetition),
                             ns_per_particle_step=100.0, minor_error=-2 * h, major_error=h, map_rms=h,
                             axes=json.dumps([1 - 2 * h, 2 + h * h])))
        rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="variant", value="binned", h=0.04, n=625,
                         status="ok", repetition=repetition, time_to_solution=5.0, ns_per_particle_step=120.0,
                         minor_error=-0.0800001, major_error=0.04))
        rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="cfl", value="0.9", h=0.04, n=625,
                         status="non_finite", repetition=repetition, time_to_solution=0.5, ns_per_particle_step=90.0,
                         minor_error=None))
        # Cheap and accurate-looking, but it gained energy: off the front, with its status.
        rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="alpha", value="0", h=0.04, n=625,
                         status="ok", repetition=repetition, time_to_solution=0.1, ns_per_particle_step=90.0,
                         minor_error=0.001, major_error=0.001, energy_ratio=7.0))
    return rows


def report_of(rows: list[dict], folder) -> object:
    """The report of rows written as a format-1 study (sphbench's rows without a code), read as
    load_study reads one: through its migration."""
    meta, runs = migrated(folder, {"kind": "accuracy", "settings": {}}, pd.DataFrame(rows))
    return accuracy_report(Study(folder, meta, runs))


def test_accuracy_report_on_known_rows(tmp_path) -> None:
    """One point per resolution whatever the repetitions (the same order and interval from 1 or
    3 copies); halving the error costs 4x; a knob that must not matter shows its difference
    from the base; a blow-up stays a row; Richardson's order of the axes from the three
    finest, and no interval for their self-convergence from three coarser runs."""
    once, report = report_of(accuracy_rows(1), tmp_path), report_of(accuracy_rows(3), tmp_path)
    orders = report.convergence.set_index("measure")
    assert orders.loc["minor_error", "resolutions"] == 4
    assert orders.loc["minor_error", "order"] == pytest.approx(1.0)
    assert orders.loc["minor_error", ["low", "high"]].tolist() == pytest.approx(
        once.convergence.set_index("measure").loc["minor_error", ["low", "high"]].tolist())
    # (1 - 2h, 2 + h^2) against the finest: the linear part dominates the three finest's differences.
    assert np.isnan(orders.loc["axes (self)", "low"]) and orders.loc["axes (self)", "resolutions"] == 3
    assert 1.0 <= orders.loc["axes (self)", "richardson"] <= 1.2
    halving = report.halving.set_index("measure")
    assert halving.loc["minor_error", "falls_with_h"]
    assert halving.loc["minor_error", "halving_factor"] == pytest.approx(4.0, rel=0.02)
    assert not halving.loc["axes (self)", "falls_with_h"] and np.isnan(halving.loc["axes (self)", "halving_factor"])
    assert report.no_effect["difference"].iloc[0] == pytest.approx(1e-7)
    assert report.summary.loc[report.summary["status"] == "ok", "repeats"].all()
    blown = report.summary[report.summary["knob"] == "cfl"].iloc[0]
    assert blown["status"] == "non_finite" and not blown["pareto"]
    gained = report.summary[report.summary["knob"] == "alpha"].iloc[0]
    assert gained["status"] == "energy_gain" and not gained["pareto"]
    assert set(report.summary.loc[report.summary["pareto"], "value"]) == {"0.08", "0.04", "0.02", "0.01"}
    cheapest = report.cheapest[report.cheapest["case"] == "elliptical_drop"].set_index("error_at_most")
    assert cheapest.loc[0.12, "configuration"] == "wcsph h=0.04" and cheapest.loc[0.02, "configuration"] == "wcsph h=0.01"
    assert json.dumps(report.cheapest.to_dict())  # plain values, printable


def test_repetitions_that_differ_are_flagged(tmp_path) -> None:
    rows = accuracy_rows(2)
    second_finest = [row for row in rows if row["repetition"] == 1 and row.get("value") == "0.01"][0]
    second_finest["minor_error"] = -0.0200001
    report = report_of(rows, tmp_path)
    flagged = report.summary[~report.summary["repeats"] & (report.summary["status"] == "ok")]
    assert flagged["value"].tolist() == ["0.01"]


def test_every_case_is_one_entry_with_its_metric() -> None:
    """Each case's errors, floors, quantities and side columns are columns its metrics write;
    every series has resolutions for every preset, at least 4 where it runs along h (an order's
    interval needs 4)."""
    from harness.studies.accuracy import ACCURACY_PRESETS

    assert len({case.name for case in CASES}) == len(CASES)
    for case in CASES:
        written = set(case.columns)
        assert set(case.errors) | set(case.floors) | set(case.floors.values()) | set(case.quantities) | set(
            case.side) <= written, case.name
        for series in case.series:
            for preset in ACCURACY_PRESETS:
                cells = series.cells[preset]
                assert list(cells) == sorted(cells) and (len(cells) >= 4 or not series.along_h), (case.name, preset)
    assert len(metric_columns()) == len(set(metric_columns()))


def test_a_study_of_another_version_is_one_clear_error(tmp_path) -> None:
    """An accuracy study from before issue 18 (its drop judged by `semi_major_error`) or with a
    case this version does not know is refused with a reason, not reported with NaNs."""
    from harness.study import StudyError

    old = [dict(case="elliptical_drop", scheme="wcsph", knob="h", value="0.13", h=0.13, n=1245, status="ok",
                repetition=0, time_to_solution=1.0, ns_per_particle_step=1.0, semi_major_error=0.01)]
    with pytest.raises(StudyError, match="older sphbench"):
        report_of(old, tmp_path)
    with pytest.raises(StudyError, match="tsunami"):
        report_of([{**old[0], "case": "tsunami"}], tmp_path)


def test_a_resolution_that_blew_up_leaves_the_fits_to_the_rest(tmp_path) -> None:
    """One resolution gaining energy (or failing one repetition) is off every fit, the
    self-convergence's included, and the report still reports: the others remain."""
    rows = accuracy_rows(2)
    for row in rows:
        if row.get("value") == "0.04" and row["knob"] == "h":
            row["energy_ratio"] = 1.2
    report = report_of(rows, tmp_path)
    orders = report.convergence.set_index("measure")
    assert orders.loc["minor_error", "resolutions"] == 3 and orders.loc["axes (self)", "resolutions"] == 2
    failed = accuracy_rows(2)
    next(row for row in failed if row.get("value") == "0.02" and row["repetition"] == 1)["status"] = "non_finite"
    assert report_of(failed, tmp_path).convergence.set_index("measure").loc["minor_error", "resolutions"] == 3
