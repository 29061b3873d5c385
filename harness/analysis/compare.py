"""How far one run is from the oracle's: the comparisons that `harness check`
and the tests share, with the tolerances in harness/tolerances.py."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.tolerances import ACCEL_TOLERANCE, DRHO_TOLERANCE, RHO_TOLERANCE


@dataclass(frozen=True)
class ForceErrors:
    """One force evaluation against the oracle's, both --forces-out records (id, rho, ax, ay, drho)."""

    rho: float    # max |rho - rho_oracle| / rho_oracle
    accel: float  # max |a - a_oracle| / max |a_oracle| (max |a| where the oracle's a is 0)
    drho: float = 0.0  # wcsph: max |drho - drho_oracle| / max |drho_oracle|, likewise

    @property
    def within_tolerance(self) -> bool:
        return self.rho < RHO_TOLERANCE and self.accel < ACCEL_TOLERANCE and self.drho < DRHO_TOLERANCE


def force_errors(forces: np.ndarray, oracle: np.ndarray) -> ForceErrors:
    if not np.array_equal(forces["id"], oracle["id"]):
        raise ValueError("the two force records hold different particles")
    rho = float(np.max(np.abs(forces["rho"] - oracle["rho"]) / oracle["rho"]))
    accel = _relative_error(np.stack([forces["ax"], forces["ay"]]), np.stack([oracle["ax"], oracle["ay"]]))
    return ForceErrors(rho, accel, _relative_error(forces["drho"], oracle["drho"]))


def _relative_error(values: np.ndarray, oracle: np.ndarray) -> float:
    """max |values - oracle| / max |oracle|; max |values| where the oracle is all 0."""
    values, oracle = values.astype(np.float64), oracle.astype(np.float64)
    scale = float(np.max(np.abs(oracle)))
    error = float(np.max(np.abs(values - oracle)))
    return error / scale if scale > 0 else float(np.max(np.abs(values)))


def max_position_error(particles: np.ndarray, oracle: np.ndarray) -> float:
    """The largest distance between a particle and the oracle's same particle (id order)."""
    return float(np.max(np.hypot(particles["x"] - oracle["x"], particles["y"] - oracle["y"])))
