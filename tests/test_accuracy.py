"""The accuracy metrics of harness/analysis/accuracy.py on synthetic states with known
answers: a known front, a hydrostatic column, Monaghan's ellipse, a known
integral and a known Pareto set (the accuracy study's own metrics and
statistics: tests/test_cases.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.analysis.accuracy import (ErrorSummary, elastic_energy, ellipse_semi_axes, front_error, hydrostatic_error,
                              pareto_front, surge_front, tait_pressure, weight_above, weight_error)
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


def test_the_weight_above_a_lattice_at_rest_density_is_rho0_g_depth() -> None:
    """A 50 x 30 lattice of cells dx = 0.01 at mass rho0 dx^2: the weight per unit width above each
    particle is rho0 g (top - y); the column sunk by 0.3 dx keeps that weight, where rho0 g (top - y)
    grows by 0.3 rho0 g dx; uneven rows keep their rows' weight."""
    rho0, gravity, c0, dx, width = 1000.0, 9.8, 20.0, 0.01, 0.5
    mass, top = rho0 * dx * dx, 0.3
    x, y = [a.ravel() for a in np.meshgrid(np.arange(dx / 2, width, dx), np.arange(dx / 2, top, dx), indexing="ij")]
    lattice = particles(x, y)
    assert weight_above(lattice, mass, gravity, width, dx) == pytest.approx(rho0 * gravity * (top - y))
    sunk = particles(x, y - 0.3 * dx)
    assert weight_above(sunk, mass, gravity, width, dx) == pytest.approx(rho0 * gravity * (top - y))
    # Rows made uneven by up to 0.1 dx: each particle's weight follows its own height, rho0 g (top -
    # y) within 0.05 rho0 g dx (the rest of its row's unevenness), where a count of the particles
    # strictly above would step by up to a whole row across each.
    jittered = particles(x, y + np.random.default_rng(1).uniform(-0.1, 0.1, y.size) * dx)
    deviation = weight_above(jittered, mass, gravity, width, dx) - rho0 * gravity * (top - jittered["y"])
    assert np.abs(deviation).max() < 0.05 * rho0 * gravity * dx
    # Densities hydrostatic for the sunk heights: rho0 g (top - y) sees no error; the weight sees the
    # 0.3 rho0 g dx the sinking added.
    b = c0 * c0 * rho0 / 7
    sunk["rho"] = rho0 * (1 + rho0 * gravity * (top - sunk["y"]) / b) ** (1 / 7)
    assert hydrostatic_error(sunk, rho0, gravity, c0, top, 0.05).max < 1e-9
    error = weight_error(sunk, rho0, gravity, c0, mass, width, dx, top, 0.05)
    assert error.bias == pytest.approx(0.3 * dx / top) and error.max == pytest.approx(0.3 * dx / top)
    with pytest.raises(ValueError, match="deeper"):
        weight_error(sunk, rho0, gravity, c0, mass, width, dx, top, 1.0)


def test_ellipse_semi_axes_follow_monaghan() -> None:
    """At t = 0 a unit circle; the area pi a b stays pi (a b = 1 by construction); the published
    semi-major axis at t = 0.0076 is about 1.94 (Monaghan 1994, fig. 2)."""
    assert ellipse_semi_axes(1e-12) == pytest.approx((1.0, 1.0))
    minor, major = ellipse_semi_axes(0.0076)
    assert minor * major == pytest.approx(1.0) and major == pytest.approx(1.9445, abs=1e-3)
    # Early on a' = -a A with A ~ 100: a ~ exp(-100 t).
    assert ellipse_semi_axes(1e-4)[0] == pytest.approx(np.exp(-1e-2), rel=1e-4)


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
