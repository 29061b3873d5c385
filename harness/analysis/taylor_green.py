"""The 2D Taylor-Green vortex in a periodic box of side L (issue 23): its exact decaying
solution and the errors PySPH measures of it, plus the pressure error with the mean removed.

The exact solution of the incompressible Navier-Stokes equations (Taylor & Green 1937), in
the form of PySPH 1.0b2's examples/taylor_green.py `exact_solution` (L = 1, rho0 = 1):

    u = -U e^{bt} cos(2 pi x / L) sin(2 pi y / L)
    v =  U e^{bt} sin(2 pi x / L) cos(2 pi y / L)
    p = -rho0 (U e^{bt})^2 / 4 (cos(4 pi x / L) + cos(4 pi y / L))
    b = -8 pi^2 / Re,  Re = U L / nu

The errors, as that example's `post_process` defines them at each output time:

- `linf`: the decay of the largest speed, |max|v| - U e^{bt}| / (U e^{bt});
- `l1`: the speed's, mean | |v| - |v_e| | / mean |v_e|;
- `p_l1_local`: the pressure's, mean |(p - pavg) - p_e| / max |p_e|, where pavg is each
  particle's plain average of p over its neighbours strictly within the kernel's support,
  itself included (PySPH's ComputeAveragePressure, with a QuinticSpline of support 3 h). The
  local average also removes most of the exact pressure's own wave: on the exact field
  the error is far from zero (pysph_pressure_floor says how far), so it is applied to the
  initial state as well, its floor;
- `p_l1_mean`: the same with the global mean removed instead, mean |(p - mean p) - p_e| /
  max |p_e|, zero on the exact field: the issue's "pressure with its mean removed".

Every function takes the particles' positions in [0, L) (a periodic box's) and returns plain
numbers; nothing here runs anything."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# PySPH's QuinticSpline: the kernel's support is 3 h.
PYSPH_SUPPORT_SCALE = 3.0


def decay_rate(reynolds: float, length: float = 1.0) -> float:
    """b = -8 pi^2 / Re for the box of side 1; -8 pi^2 / (Re L) in general (nu = U L / Re and
    b = -8 pi^2 nu / L^2, with U = 1 per unit of its own)."""
    if not reynolds > 0:
        raise ValueError(f"the Reynolds number must be > 0, got {reynolds}")
    return -8.0 * np.pi**2 / (reynolds * length)


def exact(x: np.ndarray, y: np.ndarray, t: float, speed: float, rate: float, length: float = 1.0,
          rho0: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, p) of the vortex at time t (decay rate `rate`, see decay_rate)."""
    k = 2.0 * np.pi / length
    factor = speed * np.exp(rate * t)
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    u = -factor * np.cos(k * x) * np.sin(k * y)
    v = factor * np.sin(k * x) * np.cos(k * y)
    p = -0.25 * rho0 * factor**2 * (np.cos(2 * k * x) + np.cos(2 * k * y))
    return u, v, p


def local_average(x: np.ndarray, y: np.ndarray, values: np.ndarray, radius: float,
                  length: float = 1.0) -> np.ndarray:
    """Each particle's plain average of `values` over the particles strictly within `radius`
    of it in the periodic box, itself included (PySPH's ComputeAveragePressure over its
    neighbour search, r^2 < (3h)^2). A lattice at hdx = 1 puts neighbours at exactly 3 h,
    which rounding would otherwise decide: a relative margin of 1e-9 leaves them out."""
    from scipy.spatial import cKDTree

    points = np.column_stack([np.mod(x, length), np.mod(y, length)])
    if not 0 < radius < length / 2:
        raise ValueError(f"the averaging radius must be in (0, L/2), got {radius} for L = {length}")
    tree = cKDTree(points, boxsize=[length, length])
    neighbours = tree.query_ball_point(points, r=radius * (1 - 1e-9))
    values = np.asarray(values, dtype=np.float64)
    return np.array([values[indices].mean() for indices in neighbours])


@dataclass(frozen=True)
class TaylorGreenErrors:
    """The errors of one state against the exact solution (module docstring)."""

    linf: float
    l1: float
    p_l1_local: float
    p_l1_mean: float


def errors(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray, p: np.ndarray, t: float, speed: float,
           reynolds: float, h: float, length: float = 1.0, rho0: float = 1.0) -> TaylorGreenErrors:
    """The four errors of a state (positions, velocities, pressures) at time t, of a run with
    smoothing length h (PySPH's local average reaches PYSPH_SUPPORT_SCALE h)."""
    rate = decay_rate(reynolds, length)
    u_e, v_e, p_e = exact(x, y, t, speed, rate, length, rho0)
    speed_now = np.hypot(u, v)
    speed_exact = np.hypot(u_e, v_e)
    top = speed * np.exp(rate * t)
    p = np.asarray(p, dtype=np.float64)
    scale = np.abs(p_e).max()
    local = p - local_average(x, y, p, PYSPH_SUPPORT_SCALE * h, length)
    return TaylorGreenErrors(
        linf=float(abs(speed_now.max() - top) / top),
        l1=float(np.mean(np.abs(speed_now - speed_exact)) / np.mean(speed_exact)),
        p_l1_local=float(np.mean(np.abs(local - p_e)) / scale),
        p_l1_mean=float(np.mean(np.abs((p - p.mean()) - p_e)) / scale))


def lattice(nx: int, length: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """PySPH's initial positions: the centres of an nx x nx grid of cells of side L / nx."""
    if nx < 2:
        raise ValueError(f"nx must be >= 2, got {nx}")
    dx = length / nx
    centres = (np.arange(nx) + 0.5) * dx
    x, y = np.meshgrid(centres, centres, indexing="ij")
    return x.ravel(), y.ravel()


def pysph_pressure_floor(nx: int, hdx: float = 1.0) -> float:
    """p_l1_local of the exact solution itself on PySPH's initial lattice (h = hdx L / nx):
    what the local average takes from the exact pressure, the metric's own floor."""
    x, y = lattice(nx)
    u, v, p = exact(x, y, 0.0, 1.0, decay_rate(100.0))
    return errors(x, y, u, v, p, 0.0, 1.0, 100.0, hdx / nx).p_l1_local
