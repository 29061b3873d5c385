"""Accuracy metrics computed from frames and final states: the dam break's
surge front (the farthest particle, or the connected leading edge near the
floor) against Martin & Moyce (1952), the still tank's pressure against
hydrostatics, the elliptical drop against Monaghan's (1994) ODE for its
semi-axes, the Tait fluid's stored elastic energy, and the Pareto front of
cost against error (the building blocks of issue 10's accuracy study).
Tests check each metric on synthetic states with known answers
(tests/test_accuracy.py); docs/physics.md quotes what they measure."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial import cKDTree

TAIT_GAMMA = 7
# Monaghan's elliptical drop: A(0) = 100 (the initial strain rate), a(0) = 1.
ELLIPSE_STRAIN_RATE = 100.0


@dataclass(frozen=True)
class ErrorSummary:
    """Signed errors summarised: root mean square, largest magnitude, mean (the bias)."""

    rms: float
    max: float
    bias: float

    @classmethod
    def of(cls, errors: np.ndarray) -> ErrorSummary:
        errors = np.asarray(errors, dtype=np.float64)
        return cls(float(np.sqrt(np.mean(errors**2))), float(np.max(np.abs(errors))), float(np.mean(errors)))


def surge_front(frames: np.ndarray, column_width: float) -> np.ndarray:
    """Z = x_front / a per frame, the front being the farthest fluid particle in x
    (as in tests/test_physics.py's reference-scheme check)."""
    return frames["x"].astype(np.float64).max(axis=1) / column_width


def front_error(times: np.ndarray, front: np.ndarray, experiment: np.ndarray, gravity: float,
                column_width: float) -> ErrorSummary:
    """Z(T) interpolated at the experiment's rows (T, Z), T = t sqrt(g / a), minus Z."""
    dimensionless = np.asarray(times) * np.sqrt(gravity / column_width)
    if experiment[:, 0].max() > dimensionless.max():
        raise ValueError("the frames end before the last experimental time")
    return ErrorSummary.of(np.interp(experiment[:, 0], dimensionless, front) - experiment[:, 1])


def tait_pressure(rho: np.ndarray, rho0: float, c0: float) -> np.ndarray:
    """p = B ((rho/rho0)^7 - 1), B = c0^2 rho0 / 7 (docs/design.md section 2b)."""
    b = c0 * c0 * rho0 / TAIT_GAMMA
    return b * ((np.asarray(rho, dtype=np.float64) / rho0) ** TAIT_GAMMA - 1)


def hydrostatic_error(particles: np.ndarray, rho0: float, gravity: float, c0: float, top: float,
                      depth_from: float) -> ErrorSummary:
    """(p - rho0 g (top - y)) / (rho0 g top) over the particles deeper than depth_from
    below the surface `top` (the surface layer, where the kernel is cut, is left out)."""
    y = particles["y"].astype(np.float64)
    deep = y < top - depth_from
    if not deep.any():
        raise ValueError("no particle lies deeper than depth_from below the surface")
    pressure = tait_pressure(particles["rho"][deep], rho0, c0)
    return ErrorSummary.of((pressure - rho0 * gravity * (top - y[deep])) / (rho0 * gravity * top))


def ellipse_semi_axes(time: float) -> tuple[float, float]:
    """(semi-minor a along x, semi-major 1/a along y) of Monaghan's elliptical drop at
    `time`: A' = A^2 (a^4 - 1)/(a^4 + 1), a' = -a A, A(0) = 100, a(0) = 1."""
    def rate(_: float, state: np.ndarray) -> list[float]:
        strain, minor = state
        return [strain**2 * (minor**4 - 1) / (minor**4 + 1), -minor * strain]

    solution = solve_ivp(rate, (0.0, time), [ELLIPSE_STRAIN_RATE, 1.0], rtol=1e-10, atol=1e-12)
    minor = float(solution.y[1, -1])
    return minor, 1.0 / minor


def semi_major_axis(particles: np.ndarray, spacing: float, stretch: float) -> float:
    """The drop's extent along y: the farthest particle plus the half spacing a particle
    stands for, stretched as the drop is (the fill's points lie up to spacing/2 inside
    the disc it fills)."""
    return float(np.abs(particles["y"].astype(np.float64)).max() + stretch * spacing / 2)


def floor_front(frames: np.ndarray, column_width: float, spacing: float, band: float | None = None,
                neighbours: int = 2) -> np.ndarray:
    """Z = x_front / a per frame: the farthest fluid particle lower than `band` (default two
    fill spacings) above the floor that has at least `neighbours` other particles within
    1.5 spacings. The surge's connected leading edge, unlike surge_front's farthest particle,
    which a droplet thrown ahead decides; and unlike a percentile of x, it does not lag the
    tip by a share of the surge's length."""
    band = 2 * spacing if band is None else band
    fronts = np.full(len(frames), np.nan)
    for index, frame in enumerate(frames):
        points = np.column_stack([frame["x"], frame["y"]]).astype(np.float64)
        low = points[:, 1] < band
        if not low.any():
            continue
        counts = np.array([len(found) - 1 for found in
                           cKDTree(points).query_ball_point(points[low], 1.5 * spacing)])
        connected = points[low][counts >= neighbours]
        if connected.size:
            fronts[index] = connected[:, 0].max()
    return fronts / column_width


def elastic_energy(rho: np.ndarray, mass: float, rho0: float, c0: float) -> float:
    """The energy the Tait fluid stores in compression, sum m e(rho) with
    e(rho) = integral from rho0 to rho of p / rho'^2 d rho'
           = B / rho0^7 (rho^6 - rho0^6) / 6 + B (1/rho - 1/rho0),
    so that kinetic + gravitational + elastic energy is conserved without dissipation."""
    rho = np.asarray(rho, dtype=np.float64)
    b = c0 * c0 * rho0 / TAIT_GAMMA
    gamma = TAIT_GAMMA
    per_mass = b / rho0**gamma * (rho ** (gamma - 1) - rho0 ** (gamma - 1)) / (gamma - 1) + b * (1 / rho - 1 / rho0)
    return float(mass * per_mass.sum())


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Which points no other point beats in both cost and error (lower is better in both;
    ties keep both); non-finite points are never on the front."""
    cost, error = np.asarray(cost, dtype=np.float64), np.asarray(error, dtype=np.float64)
    usable = np.isfinite(cost) & np.isfinite(error)
    front = np.zeros(cost.shape, dtype=bool)
    for index in np.flatnonzero(usable):
        others = usable.copy()
        others[index] = False
        dominated = others & (cost <= cost[index]) & (error <= error[index]) & (
            (cost < cost[index]) | (error < error[index]))
        front[index] = not dominated.any()
    return front
