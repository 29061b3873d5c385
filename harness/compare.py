"""How far one run is from the oracle's: the comparisons that `harness check`
and the tests share, with the tolerances in harness/tolerances.py."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.tolerances import ACCEL_TOLERANCE, RHO_TOLERANCE


@dataclass(frozen=True)
class ForceErrors:
    """One force evaluation against the oracle's, both --forces-out records (id, rho, ax, ay)."""

    rho: float    # max |rho - rho_oracle| / rho_oracle
    accel: float  # max |a - a_oracle| / max |a_oracle| (max |a| where the oracle's a is 0)

    @property
    def within_tolerance(self) -> bool:
        return self.rho < RHO_TOLERANCE and self.accel < ACCEL_TOLERANCE


def force_errors(forces: np.ndarray, oracle: np.ndarray) -> ForceErrors:
    if not np.array_equal(forces["id"], oracle["id"]):
        raise ValueError("the two force records hold different particles")
    rho = float(np.max(np.abs(forces["rho"] - oracle["rho"]) / oracle["rho"]))
    accel = np.stack([forces["ax"], forces["ay"]]).astype(np.float64)
    accel_oracle = np.stack([oracle["ax"], oracle["ay"]]).astype(np.float64)
    scale = float(np.max(np.abs(accel_oracle)))
    error = np.max(np.abs(accel - accel_oracle))
    return ForceErrors(rho, float(error / scale if scale > 0 else np.max(np.abs(accel))))


def max_position_error(particles: np.ndarray, oracle: np.ndarray) -> float:
    """The largest distance between a particle and the oracle's same particle (id order)."""
    return float(np.max(np.hypot(particles["x"] - oracle["x"], particles["y"] - oracle["y"])))
