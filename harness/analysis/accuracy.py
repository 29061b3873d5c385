"""Accuracy metrics computed from frames and final states: the dam break's
column as the run filled it, its surge front (the farthest particle, or the
connected leading edge near the floor) and its residual height at the back
wall against Martin & Moyce (1952), the still tank's pressure against
hydrostatics in the interior and the corners, the elliptical drop's
semi-axes and area from the cloud's second moments and its distance from
the exact linear map against Monaghan's (1994) ODE, the Tait fluid's stored
elastic energy, and the Pareto front of cost against errors (the building
blocks of the accuracy study, harness/analysis/cases.py). Tests check each metric on
synthetic states with known answers (tests/test_accuracy.py);
docs/accuracy.md says what they measure."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
    return ErrorSummary.of(at_experiment(times, front, experiment, gravity, column_width) - experiment[:, 1])


def tait_pressure(rho: np.ndarray, rho0: float, c0: float) -> np.ndarray:
    """p = B ((rho/rho0)^7 - 1), B = c0^2 rho0 / 7 (docs/design.md section 2b)."""
    b = c0 * c0 * rho0 / TAIT_GAMMA
    return b * ((np.asarray(rho, dtype=np.float64) / rho0) ** TAIT_GAMMA - 1)


def file_pressure(rho: np.ndarray, rho0: float, c0: float, tait: bool = True) -> np.ndarray:
    """The pressure a particle file's rho stands for: Tait's p (tait_pressure) under a scheme
    with Tait's equation; else, under a scheme whose pressure is a field of its own (its row's
    pressure_from_density: edac), the rho0 + p/c0^2 its files hold, p = c0^2 (rho - rho0)."""
    if tait:
        return tait_pressure(rho, rho0, c0)
    return c0 * c0 * (np.asarray(rho, dtype=np.float64) - rho0)


def hydrostatic_error(particles: np.ndarray, rho0: float, gravity: float, c0: float, top: float,
                      depth_from: float, where: np.ndarray | None = None, tait: bool = True) -> ErrorSummary:
    """(p - rho0 g (top - y)) / (rho0 g top) over the particles deeper than depth_from
    below the surface `top` (the surface layer, where the kernel is cut, is left out), and
    among those only the ones `where` marks when given; p the file's (file_pressure)."""
    y = particles["y"].astype(np.float64)
    deep = _deep(y, top, depth_from, where)
    pressure = file_pressure(particles["rho"][deep], rho0, c0, tait)
    return ErrorSummary.of((pressure - rho0 * gravity * (top - y[deep])) / (rho0 * gravity * top))


def _deep(y: np.ndarray, top: float, depth_from: float, where: np.ndarray | None) -> np.ndarray:
    """The particles deeper than depth_from below `top`, among those `where` marks when given."""
    deep = y < top - depth_from
    if where is not None:
        deep &= where
    if not deep.any():
        raise ValueError("no particle lies deeper than depth_from below the surface (in the region asked)")
    return deep


def weight_above(particles: np.ndarray, mass: float, gravity: float, width: float, spacing: float) -> np.ndarray:
    """The weight per unit width of the fluid above each particle, g m C_i / width: the pressure
    hydrostatics asks of it whatever height its column has settled to. C_i = sum_j
    clip((y_j - y_i)/spacing + 1/2, 0, 1) counts the particles higher than it, those within
    half a fill spacing of its height (its own row, itself included) by the share of their
    row above its centre: half, on a lattice. On cells at rest density this is rho0 g (top - y);
    a column that sinks keeps its weight, where rho0 g (top - y) grows with the sinking; a row
    the flow has made uneven (its particles a little above and below each other) keeps its
    row's weight too, where a count of the particles strictly above would step by a whole row
    across it."""
    y = particles["y"].astype(np.float64).ravel()
    order = np.sort(y)
    prefix = np.concatenate([[0.0], np.cumsum(order)])
    low = np.searchsorted(order, y - spacing / 2, side="right")
    high = np.searchsorted(order, y + spacing / 2, side="left")
    # Particles above the band count 1 each; those in it (y - s/2, y + s/2) count (y_j - y)/s + 1/2.
    band = high - low
    ramp = (prefix[high] - prefix[low] - band * y) / spacing + band / 2
    return gravity * mass * ((y.size - high) + ramp) / width


def weight_error(particles: np.ndarray, rho0: float, gravity: float, c0: float, mass: float, width: float,
                 spacing: float, top: float, depth_from: float, where: np.ndarray | None = None,
                 tait: bool = True) -> ErrorSummary:
    """(p - weight_above) / (rho0 g top) over the particles deeper than depth_from below the
    surface `top` (among those `where` marks, when given): hydrostatic_error against the weight
    of the fluid above each particle (weight_above, over every particle of the frame)."""
    deep = _deep(particles["y"].astype(np.float64), top, depth_from, where)
    weight = weight_above(particles, mass, gravity, width, spacing)[deep]
    pressure = file_pressure(particles["rho"][deep], rho0, c0, tait)
    return ErrorSummary.of((pressure - weight) / (rho0 * gravity * top))


def tank_regions(particles: np.ndarray, width: float, band: float) -> tuple[np.ndarray, np.ndarray]:
    """(interior, corners) masks of a tank [0, width] x [0, ...]: the interior farther than
    `band` from the floor and both side walls; the corners within `band` of the floor and of a
    side wall, where the boundary particles' pressure is least like the fluid's."""
    x, y = particles["x"].astype(np.float64), particles["y"].astype(np.float64)
    near_side = (x < band) | (x > width - band)
    interior = ~near_side & (y > band)
    return interior, near_side & (y < band)


def ellipse_semi_axes(time: float) -> tuple[float, float]:
    """(semi-minor a along x, semi-major 1/a along y) of Monaghan's elliptical drop at
    `time`: A' = A^2 (a^4 - 1)/(a^4 + 1), a' = -a A, A(0) = 100, a(0) = 1."""
    def rate(_: float, state: np.ndarray) -> list[float]:
        strain, minor = state
        return [strain**2 * (minor**4 - 1) / (minor**4 + 1), -minor * strain]

    from scipy.integrate import solve_ivp

    solution = solve_ivp(rate, (0.0, time), [ELLIPSE_STRAIN_RATE, 1.0], rtol=1e-10, atol=1e-12)
    minor = float(solution.y[1, -1])
    return minor, 1.0 / minor


@dataclass(frozen=True)
class Column:
    """A fluid column as the run filled it, every particle standing for its spacing x spacing
    cell: the back wall's x, the width from the wall to the front face of the first particle
    column, and the height from the floor (y = floor) to the top face of the top row."""

    wall: float
    floor: float
    width: float
    height: float

    @classmethod
    def of(cls, initial: np.ndarray, spacing: float, wall: float, floor: float) -> Column:
        return cls(wall, floor, float(initial["x"].astype(np.float64).max() + spacing / 2 - wall),
                   float(initial["y"].astype(np.float64).max() + spacing / 2 - floor))


def floor_front(frames: np.ndarray, column: Column, spacing: float, band: float | None = None,
                neighbours: int = 2) -> np.ndarray:
    """Z = (x_front - wall) / width per frame, x_front being the front face (+ spacing/2) of
    the farthest fluid particle lower than `band` (default two fill spacings) above the floor
    that has at least `neighbours` other particles within 1.5 spacings: the surge's connected
    leading edge, unlike surge_front's farthest particle, which a droplet thrown ahead decides;
    and unlike a percentile of x, it does not lag the tip by a share of the surge's length.
    At t = 0 it is 1 exactly (the column's own front face)."""
    from scipy.spatial import cKDTree

    band = 2 * spacing if band is None else band
    fronts = np.full(len(frames), np.nan)
    for index, frame in enumerate(frames):
        points = np.column_stack([frame["x"], frame["y"]]).astype(np.float64)
        low = points[:, 1] < column.floor + band
        if not low.any():
            continue
        counts = np.array([len(found) - 1 for found in
                           cKDTree(points).query_ball_point(points[low], 1.5 * spacing)])
        connected = points[low][counts >= neighbours]
        if connected.size:
            fronts[index] = connected[:, 0].max() + spacing / 2
    return (fronts - column.wall) / column.width


def residual_height(frames: np.ndarray, column: Column, spacing: float) -> np.ndarray:
    """H / H0 per frame: the top face (+ spacing/2) of the column left at the back wall, over
    the column's initial height. The column is the particles within two spacings of the wall
    (x < wall + 2 spacing), climbed from the floor and cut at the first vertical gap wider than
    two spacings, so that a film or droplets stuck higher up the wall do not count; 0 when
    nothing stands within two spacings of the floor. Martin & Moyce's second measurement,
    sharper than the front, which the experiment's gate biases."""
    heights = np.zeros(len(frames))
    for index, frame in enumerate(frames):
        near = frame["x"].astype(np.float64) < column.wall + 2 * spacing
        ys = np.sort(frame["y"].astype(np.float64)[near])
        if ys.size == 0 or ys[0] > column.floor + 2 * spacing:
            continue
        gaps = np.flatnonzero(np.diff(ys) > 2 * spacing)
        top = ys[gaps[0]] if gaps.size else ys[-1]
        heights[index] = top + spacing / 2 - column.floor
    return heights / column.height


def at_experiment(times: np.ndarray, values: np.ndarray, experiment: np.ndarray, gravity: float,
                  length: float) -> np.ndarray:
    """A per-frame series interpolated at the experiment's rows' T, T = t sqrt(g / length)."""
    dimensionless = np.asarray(times) * np.sqrt(gravity / length)
    if experiment[:, 0].max() > dimensionless.max() * (1 + 1e-9):
        raise ValueError("the frames end before the last experimental time")
    return np.interp(experiment[:, 0], dimensionless, values)


def cloud_axes(frame: np.ndarray) -> tuple[float, float]:
    """(smaller, larger) semi-axis of the ellipse with the particle cloud's second moments:
    a uniform ellipse of semi-axes a, b has covariance eigenvalues a^2/4 and b^2/4, so each
    semi-axis is 2 sqrt(eigenvalue). Every particle counts, none decides alone (unlike the
    farthest particle, which carries the fill's shortfall at the edge)."""
    points = np.column_stack([frame["x"], frame["y"]]).astype(np.float64)
    eigenvalues = np.linalg.eigvalsh(np.cov(points, rowvar=False, bias=True))
    return float(2 * np.sqrt(eigenvalues[0])), float(2 * np.sqrt(eigenvalues[1]))


def linear_map_distance(initial: np.ndarray, frame: np.ndarray, stretch: tuple[float, float],
                        radius: float) -> float:
    """RMS distance of the particles (matched by id) from where the exact flow takes their
    start, over the radius: the drop's exact flow is linear, x(t) = diag(sx, sy) x0."""
    dx = frame["x"].astype(np.float64) - stretch[0] * initial["x"].astype(np.float64)
    dy = frame["y"].astype(np.float64) - stretch[1] * initial["y"].astype(np.float64)
    return float(np.sqrt(np.mean(dx**2 + dy**2)) / radius)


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


# Errors within this share of each other are a tie: knobs that change nothing but round-off
# (the variant, --sort-every, the double build move the dam-break front by ~1e-7) must not
# land on the Pareto front by beating their base in the seventh digit.
PARETO_TIE = 1e-3


def pareto_front(cost: np.ndarray, error: np.ndarray, tie: float = PARETO_TIE) -> np.ndarray:
    """Which points no other point beats (lower is better in cost and in every error: `error`
    is one error per point, or a (points, errors) array). A point is beaten by one no more
    expensive and no worse in any error, and cheaper or better in one; errors within `tie`
    (relative) of each other count as equal, costs are compared as they are. Exact ties keep
    both; non-finite points are never on the front."""
    cost = np.asarray(cost, dtype=np.float64)
    errors = np.asarray(error, dtype=np.float64).reshape(len(cost), -1)
    usable = np.isfinite(cost) & np.isfinite(errors).all(axis=1)
    front = np.zeros(cost.shape, dtype=bool)
    for index in np.flatnonzero(usable):
        others = usable.copy()
        others[index] = False
        own = errors[index]
        no_worse = (cost <= cost[index]) & (errors <= own * (1 + tie)).all(axis=1)
        better = (cost < cost[index]) | (errors < own * (1 - tie)).any(axis=1)
        front[index] = not (others & no_worse & better).any()
    return front
