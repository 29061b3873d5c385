"""The accuracy metrics of harness/accuracy.py on synthetic states with known
answers: a known front, a hydrostatic column, Monaghan's ellipse, a known
integral and a known Pareto set."""

from __future__ import annotations

import numpy as np
import pytest

from harness.accuracy import (ErrorSummary, elastic_energy, ellipse_semi_axes, floor_front, front_error,
                              hydrostatic_error, pareto_front, semi_major_axis, surge_front, tait_pressure)
from harness.particles import particle_dtype


def particles(x: np.ndarray, y: np.ndarray, rho: np.ndarray | float = 1000.0) -> np.ndarray:
    records = np.zeros(np.shape(x), particle_dtype("double"))
    records["x"], records["y"], records["rho"] = x, y, rho
    return records


def test_error_summary() -> None:
    summary = ErrorSummary.of(np.array([0.3, -0.4]))
    assert summary.rms == pytest.approx(np.sqrt(0.125)) and summary.max == 0.4 and summary.bias == pytest.approx(-0.05)


def test_surge_front_is_the_farthest_particle_over_the_column_width() -> None:
    frames = np.stack([particles(np.array([0.1, 0.4, 0.2]), np.zeros(3)),
                       particles(np.array([0.5, 0.9, 0.3]), np.zeros(3))])
    assert surge_front(frames, 0.5).tolist() == [0.8, 1.8]


def test_front_error_against_a_known_front() -> None:
    """A front Z = 1 + T read at the experiment's times, against rows shifted by 0.1: bias -0.1."""
    gravity, width = 9.8, 0.5
    times = np.linspace(0.0, 1.0, 201)
    front = 1 + times * np.sqrt(gravity / width)
    experiment = np.array([[0.5, 1.6], [1.0, 2.1], [2.0, 3.1]])
    error = front_error(times, front, experiment, gravity, width)
    assert error.bias == pytest.approx(-0.1) and error.rms == pytest.approx(0.1) and error.max == pytest.approx(0.1)
    with pytest.raises(ValueError, match="end before"):
        front_error(times[:50], front[:50], experiment, gravity, width)


def test_hydrostatic_column_has_no_error() -> None:
    """Densities from the inverse Tait law of rho0 g (top - y): zero error below the surface layer;
    a uniform 1% overpressure of rho0 g top shows as bias 0.01."""
    rho0, gravity, c0, top = 1000.0, 9.8, 20.0, 0.3
    y = np.linspace(0.0, 0.29, 30)
    b = c0 * c0 * rho0 / 7
    pressure = rho0 * gravity * (top - y)
    exact = particles(np.zeros_like(y), y, rho0 * (1 + pressure / b) ** (1 / 7))
    assert tait_pressure(exact["rho"], rho0, c0) == pytest.approx(pressure)
    assert hydrostatic_error(exact, rho0, gravity, c0, top, 0.05).max < 1e-9
    over = particles(np.zeros_like(y), y, rho0 * (1 + (pressure + 0.01 * rho0 * gravity * top) / b) ** (1 / 7))
    assert hydrostatic_error(over, rho0, gravity, c0, top, 0.05).bias == pytest.approx(0.01)
    with pytest.raises(ValueError, match="deeper"):
        hydrostatic_error(exact, rho0, gravity, c0, top, 1.0)


def test_ellipse_semi_axes_follow_monaghan() -> None:
    """At t = 0 a unit circle; the area pi a b stays pi (a b = 1 by construction); the published
    semi-major axis at t = 0.0076 is about 1.94 (Monaghan 1994, fig. 2)."""
    assert ellipse_semi_axes(1e-12) == pytest.approx((1.0, 1.0))
    minor, major = ellipse_semi_axes(0.0076)
    assert minor * major == pytest.approx(1.0) and major == pytest.approx(1.9445, abs=1e-3)
    # Early on a' = -a A with A ~ 100: a ~ exp(-100 t).
    assert ellipse_semi_axes(1e-4)[0] == pytest.approx(np.exp(-1e-2), rel=1e-4)


def test_semi_major_axis_adds_the_stretched_half_spacing() -> None:
    drop = particles(np.zeros(3), np.array([-1.9, 0.0, 1.92]))
    assert semi_major_axis(drop, 0.02, 2.0) == pytest.approx(1.94)


def test_floor_front_is_the_connected_leading_edge() -> None:
    """A floor layer of two rows, x = 0..1 at spacing 0.01, and a droplet thrown to x = 1.8:
    the farthest particle says 1.8, the connected front 1.0; a particle above the floor band
    does not count, however far it is."""
    x = np.tile(np.linspace(0.0, 1.0, 101), 2)
    y = np.repeat([0.0, 0.01], 101)
    splash = particles(np.append(x, 1.8), np.append(y, 0.0))[None, :]
    assert surge_front(splash, 0.5)[0] == pytest.approx(3.6)
    assert floor_front(splash, 0.5, spacing=0.01)[0] == pytest.approx(2.0)
    lifted = particles(np.append(x, [1.8, 1.81, 1.82]), np.append(y, [0.5, 0.5, 0.5]))[None, :]
    assert floor_front(lifted, 0.5, spacing=0.01)[0] == pytest.approx(2.0)
    # Two frames: the front follows each.
    moved = np.concatenate([splash, particles(np.append(x + 0.2, 1.9), np.append(y, 0.0))[None, :]])
    assert floor_front(moved, 0.5, spacing=0.01).tolist() == pytest.approx([2.0, 2.4])


def test_elastic_energy_is_the_integral_of_p_over_rho_squared() -> None:
    from scipy.integrate import quad

    rho0, c0, mass = 1000.0, 20.0, 0.37
    for rho in (950.0, 1000.0, 1012.0):
        exact = mass * quad(lambda r: tait_pressure(r, rho0, c0) / r**2, rho0, rho)[0]
        assert elastic_energy(np.array([rho]), mass, rho0, c0) == pytest.approx(exact, rel=1e-9, abs=1e-12)
    assert elastic_energy(np.array([990.0, 1010.0]), mass, rho0, c0) > 0


def test_pareto_front_on_a_known_set() -> None:
    cost = np.array([1.0, 2.0, 3.0, 2.5, 4.0, np.nan, 1.0])
    error = np.array([5.0, 3.0, 1.0, 3.5, 1.0, 0.1, 5.0])
    # (2.5, 3.5) is beaten by (2, 3); (4, 1) by (3, 1); the NaN point is never on it; ties stay.
    assert pareto_front(cost, error).tolist() == [True, True, True, False, False, False, True]


def test_accuracy_report_on_known_rows(tmp_path) -> None:
    """Errors halving with h (order 1), time growing 4x per halving: halving the error costs 4x;
    a knob that must not matter shows its difference from the base; a blow-up stays a row."""
    import json

    import pandas as pd

    from harness.analysis import accuracy_report
    from harness.study import Study

    rows = []
    for repetition in range(3):
        for h, error, seconds in ((0.04, 0.08, 1.0), (0.02, 0.04, 4.0), (0.01, 0.02, 16.0)):
            rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="h", value=f"{h:g}", h=h, n=int(1 / h**2),
                             status="ok", time_to_solution=seconds * (1 + 0.01 * repetition), ns_per_particle_step=100.0,
                             semi_major_error=-error))
        rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="variant", value="binned", h=0.02, n=2500,
                         status="ok", time_to_solution=5.0, ns_per_particle_step=120.0, semi_major_error=-0.0400001))
        rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="cfl", value="0.9", h=0.02, n=2500,
                         status="non_finite", time_to_solution=0.5, ns_per_particle_step=90.0, semi_major_error=None))
        # Cheap and accurate-looking, but it gained energy: off the front, with its status.
        rows.append(dict(case="elliptical_drop", scheme="wcsph", knob="alpha", value="0", h=0.02, n=2500,
                         status="ok", time_to_solution=0.1, ns_per_particle_step=90.0, semi_major_error=0.001,
                         energy_ratio=7.0))
    study = Study(tmp_path, {"kind": "accuracy", "settings": {}}, pd.DataFrame(rows))
    report = accuracy_report(study)
    order = report.convergence.set_index("case").loc["elliptical_drop"]
    assert order["resolutions"] == 3 and order["low"] <= 1.0 <= order["high"]
    assert order["order"] == pytest.approx(1.0)
    halving = report.halving.set_index("case").loc["elliptical_drop"]
    assert halving["falls_with_h"] and halving["halving_factor"] == pytest.approx(4.0, rel=0.02)
    assert report.no_effect["difference"].iloc[0] == pytest.approx(1e-7)
    blown = report.summary[report.summary["knob"] == "cfl"].iloc[0]
    assert blown["status"] == "non_finite" and not blown["pareto"]
    gained = report.summary[report.summary["knob"] == "alpha"].iloc[0]
    assert gained["status"] == "energy_gain" and not gained["pareto"]
    assert set(report.summary.loc[report.summary["pareto"], "value"]) == {"0.04", "0.02", "0.01"}
    cheapest = report.cheapest[report.cheapest["case"] == "elliptical_drop"].set_index("error_at_most")
    assert cheapest.loc[0.02, "configuration"] == "wcsph h=0.01" and cheapest.loc[0.005, "configuration"] == "none"
    assert json.dumps(report.cheapest.to_dict())  # plain values, printable
