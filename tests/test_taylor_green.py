"""The Taylor-Green vortex's exact solution and errors (harness/analysis/taylor_green.py): the
solution solves the incompressible Navier-Stokes equations, the errors of the exact field are
their floors (zero, or what PySPH's lattice and local pressure average make of it, computed
independently here), and a known perturbation gives a known error."""

from __future__ import annotations

import numpy as np
import pytest

from harness.analysis.taylor_green import (PYSPH_SUPPORT_SCALE, decay_rate, errors, exact, lattice,
                                           local_average, pysph_pressure_floor)


def _grid(count: int, length: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
    step = length / count
    x, y = np.meshgrid(np.arange(count) * step, np.arange(count) * step, indexing="ij")
    return x, y, step


def _d(field: np.ndarray, step: float, axis: int) -> np.ndarray:
    """Central difference, periodic: second order."""
    return (np.roll(field, -1, axis) - np.roll(field, 1, axis)) / (2 * step)


@pytest.mark.parametrize("length", [1.0, 2.5])
def test_the_exact_field_solves_the_navier_stokes_equations(length: float) -> None:
    """Divergence-free, and du/dt + (u . grad) u = -grad p / rho0 + nu lap u with
    nu = U L / Re (b = -8 pi^2 nu / L^2), by central differences on a fine periodic grid."""
    speed, reynolds, rho0, t = 1.3, 100.0, 2.0, 0.05
    rate = decay_rate(reynolds, length)
    nu = -rate * length**2 / (8 * np.pi**2)
    x, y, step = _grid(400, length)
    u, v, p = exact(x, y, t, speed, rate, length, rho0)
    assert np.abs(_d(u, step, 0) + _d(v, step, 1)).max() < 1e-12 * speed / step
    lap_u = (np.roll(u, -1, 0) + np.roll(u, 1, 0) + np.roll(u, -1, 1) + np.roll(u, 1, 1) - 4 * u) / step**2
    dt = 1e-6
    u_later = exact(x, y, t + dt, speed, rate, length, rho0)[0]
    residual = ((u_later - u) / dt + u * _d(u, step, 0) + v * _d(u, step, 1) + _d(p, step, 0) / rho0
                - nu * lap_u)
    scale = np.abs(u * _d(u, step, 0)).max()
    assert np.abs(residual).max() < 1e-3 * scale


def test_the_errors_of_the_exact_field_are_their_floors() -> None:
    """On PySPH's cell-centre lattice the speed's largest value misses U by the lattice's
    offset from the maxima (at x = 0, y = L/4): that is linf's floor; l1 and the pressure error
    with the mean removed are zero."""
    nx = 50
    x, y = lattice(nx)
    rate = decay_rate(100.0)
    t = 0.3
    u, v, p = exact(x, y, t, 1.0, rate)
    found = errors(x, y, u, v, p, t, 1.0, 100.0, h=1.0 / nx)
    # |v|^2 = cos^2 a sin^2 b + sin^2 a cos^2 b (a = 2 pi x, b = 2 pi y) is largest at (0, L/4): the
    # nearest centres are half a cell off x = 0 (a = pi / nx) and, at nx = 50, on y = L/4 (centre 12,
    # b = pi / 2), so the lattice's largest speed is cos(pi / nx)
    assert found.linf == pytest.approx(1 - np.cos(np.pi / nx), rel=1e-9)
    assert found.l1 == pytest.approx(0, abs=1e-12) and found.p_l1_mean == pytest.approx(0, abs=1e-12)


def test_pysph_s_local_pressure_average_takes_most_of_the_exact_pressure() -> None:
    """On a lattice every neighbour offset comes with its mirror, so the local average of
    cos(k x) is s cos(k x_i), s the mean of cos(k dx) over the offsets within 3 h: the exact
    field's error is then s mean|p_e| / max|p_e|, however fine the lattice (s -> 1)."""
    for nx in (25, 100):
        x, y = lattice(nx)
        u, v, p = exact(x, y, 0.0, 1.0, decay_rate(100.0))
        radius = PYSPH_SUPPORT_SCALE / nx
        reach = int(np.ceil(radius * nx))
        offsets = np.array([(i, j) for i in range(-reach, reach + 1) for j in range(-reach, reach + 1)
                            if np.hypot(i, j) < radius * nx * (1 - 1e-9)]) / nx
        s = np.mean(np.cos(4 * np.pi * offsets[:, 0]))
        expected = s * np.mean(np.abs(p)) / np.abs(p).max()
        assert pysph_pressure_floor(nx) == pytest.approx(expected, rel=1e-9)
    assert pysph_pressure_floor(200) > 0.4 > pysph_pressure_floor(25) > 0.25


def test_a_known_perturbation_gives_its_error() -> None:
    nx, epsilon = 40, 0.03
    x, y = lattice(nx)
    u, v, p = exact(x, y, 0.0, 1.0, decay_rate(100.0))
    perfect = errors(x, y, u, v, p, 0.0, 1.0, 100.0, 1.0 / nx)
    scaled = errors(x, y, (1 + epsilon) * u, (1 + epsilon) * v, (1 + epsilon) * p + 5.0, 0.0, 1.0, 100.0,
                    1.0 / nx)
    assert scaled.l1 == pytest.approx(epsilon, rel=1e-9)
    assert scaled.linf == pytest.approx(abs((1 + epsilon) * (1 - perfect.linf) - 1), rel=1e-9)
    # a constant pressure offset is removed with the mean; the scaling remains
    assert scaled.p_l1_mean == pytest.approx(epsilon * np.mean(np.abs(p)) / np.abs(p).max(), rel=1e-9)


def test_the_local_average_wraps_the_box() -> None:
    """A particle at a seam averages over its neighbours on the other side."""
    x = np.array([0.01, 0.99, 0.5])
    y = np.array([0.5, 0.5, 0.5])
    averaged = local_average(x, y, np.array([1.0, 3.0, 100.0]), radius=0.05)
    assert averaged.tolist() == [2.0, 2.0, 100.0]
    with pytest.raises(ValueError, match="radius"):
        local_average(x, y, np.ones(3), radius=0.6)


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="Reynolds"):
        decay_rate(0.0)
    with pytest.raises(ValueError, match="nx"):
        lattice(1)
    assert decay_rate(100.0) == pytest.approx(-8 * np.pi**2 / 100)
