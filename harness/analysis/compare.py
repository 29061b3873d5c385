"""How far one run is from the oracle's: the comparisons that `harness check`
and the tests share, with the tolerances in harness/tolerances.py."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.tolerances import ACCEL_TOLERANCE, DRHO_TOLERANCE, FLOAT_FLOOR_FACTOR, RHO_TOLERANCE


@dataclass(frozen=True)
class ForceErrors:
    """One force evaluation against the oracle's, both --forces-out records (id, rho, ax, ay, drho)."""

    rho: float    # max |rho - rho_oracle| / rho_oracle
    accel: float  # max |a - a_oracle| / max(max |a_oracle|, the floor: |g| where gravity acts)
    drho: float = 0.0  # wcsph: max |drho - drho_oracle| / max(max |drho_oracle|, its floor), likewise

    @property
    def within_tolerance(self) -> bool:
        return not self.failures

    @property
    def failures(self) -> list[str]:
        """Each error beyond its tolerance, as 'field error > tolerance'."""
        return self.failures_beyond(None)

    def failures_beyond(self, floor: ForceErrors | None) -> list[str]:
        """Each error beyond its tolerance or, where the float build of the oracle's own
        algorithm (`floor`, its errors against the double oracle) is already beyond that,
        beyond FLOAT_FLOOR_FACTOR times the floor's: float arithmetic's limit, not the variant's."""
        limits = {"rho_rel_error": RHO_TOLERANCE, "accel_rel_error": ACCEL_TOLERANCE,
                  "drho_rel_error": DRHO_TOLERANCE}
        values = {"rho_rel_error": self.rho, "accel_rel_error": self.accel, "drho_rel_error": self.drho}
        floors = ({} if floor is None else
                  {"rho_rel_error": floor.rho, "accel_rel_error": floor.accel, "drho_rel_error": floor.drho})
        failures = []
        for name, value in values.items():
            limit = max(limits[name], FLOAT_FLOOR_FACTOR * floors.get(name, 0.0))
            if not value < limit:
                failures.append(f"{name} {value:.3g} > {limit:.3g}")
        return failures


def force_errors(forces: np.ndarray, oracle: np.ndarray, accel_floor: float = 0.0,
                 drho_floor: float = 0.0) -> ForceErrors:
    """The errors of one force evaluation against the oracle's. The acceleration's is relative
    to the largest of the oracle's, or to `accel_floor` where that is larger: in a fluid at rest
    the pressure force cancels gravity, the net acceleration is nearly 0, and an error relative
    to it measures float's cancellation of two terms of size |g|, not a wrong force (the still
    tank, 2 steps: 7.5e-4 of max |a| = 1.1, 8.4e-5 of |g| = 9.8). drho/dt's likewise, with
    `drho_floor` (drho_floor_of): in a divergence-free flow on a lattice the continuity terms
    cancel (the Taylor-Green vortex, 2 steps: the oracle's max |drho| is 2e-14, float's round-off
    far above it)."""
    if not np.array_equal(forces["id"], oracle["id"]):
        raise ValueError("the two force records hold different particles")
    rho = float(np.max(np.abs(forces["rho"] - oracle["rho"]) / oracle["rho"]))
    accel = _relative_error(np.stack([forces["ax"], forces["ay"]]), np.stack([oracle["ax"], oracle["ay"]]),
                            accel_floor)
    return ForceErrors(rho, accel, _relative_error(forces["drho"], oracle["drho"], drho_floor))


def drho_floor_of(run: dict, particles: np.ndarray) -> float:
    """rho0 v_rms / D, v_rms from the run's kinetic energy and D the particles' extent (the
    larger side of their bounding box): the rate of density change of a flow that varies over
    the fluid's extent, what drho/dt's error is measured against where the continuity terms
    cancel (force_errors). It stays below the measured max |drho| where the terms do not
    cancel (2 steps, the double oracle: the dam break 0.46 of it, the elliptical drop 1.26x, the
    still tank 0.004x) and far above it where they do (the Taylor-Green vortex: 0.72 against
    2e-14). 0 for a run without those numbers or particles."""
    try:
        speed2 = 2 * float(run["kinetic_energy"]) / (float(run["mass"]) * float(run["n"]))
        extent = max(float(np.ptp(particles["x"])), float(np.ptp(particles["y"])))
        return float(run["rho0"]) * float(np.sqrt(speed2)) / extent if extent > 0 else 0.0
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        return 0.0


def _relative_error(values: np.ndarray, oracle: np.ndarray, floor: float = 0.0) -> float:
    """max |values - oracle| / max(max |oracle|, floor); max |values| where both are 0."""
    values, oracle = values.astype(np.float64), oracle.astype(np.float64)
    scale = max(float(np.max(np.abs(oracle))), floor)
    error = float(np.max(np.abs(values - oracle)))
    return error / scale if scale > 0 else float(np.max(np.abs(values)))


def max_position_error(particles: np.ndarray, oracle: np.ndarray, periodic: Sequence[str] = (),
                       side: float = 1.0) -> float:
    """The largest distance between a particle and the oracle's same particle (id order); along
    a periodic axis ("x", "y") of a box of this side, by the minimum image, as a particle on a
    seam may be written on either side of it."""
    def offset(axis: str) -> np.ndarray:
        difference = particles[axis].astype(float) - oracle[axis].astype(float)
        return difference - side * np.round(difference / side) if axis in periodic else difference
    return float(np.max(np.hypot(offset("x"), offset("y"))))
