"""Scaling fits: the log-log slope of time per step against particle count."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

# Below about a thousand particles the O(n) integrator, the walls and the
# per-step overheads are a visible share of a step, which flattens the curve
# and would bias an O(n^2) slope low; the fit starts above that.
DEFAULT_MIN_N = 1000
MIN_POINTS = 3


class FitError(ValueError):
    """Too few usable points for a fit with an interval."""


@dataclass(frozen=True)
class SlopeFit:
    """log(y) = intercept + slope * log(x), with a t-based interval on the slope."""

    slope: float
    intercept: float
    ci_low: float
    ci_high: float
    confidence: float
    points: int
    n_min: float
    n_max: float
    min_n: float

    def predict(self, n: np.ndarray | float) -> np.ndarray | float:
        """The fitted y at x = n."""
        return np.exp(self.intercept) * np.power(n, self.slope)

    def describe(self) -> str:
        return (
            f"slope {self.slope:.3f}, {self.confidence:.0%} interval [{self.ci_low:.3f}, {self.ci_high:.3f}], "
            f"{self.points} points, n {self.n_min:g}..{self.n_max:g} (fitted over n >= {self.min_n:g})"
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def loglog_slope(
    frame: pd.DataFrame,
    x: str = "n",
    y: str = "seconds_per_step",
    min_n: float = DEFAULT_MIN_N,
    confidence: float = 0.95,
) -> SlopeFit:
    """Ordinary least squares of log(y) on log(x) over every row with x >= min_n.

    Every repetition is its own point, so the interval reflects run-to-run noise.
    Rows with a non-positive or non-finite x or y cannot be logged and are dropped.
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    for column in (x, y):
        if column not in frame.columns:
            raise FitError(f"no column {column!r} to fit (columns: {', '.join(map(str, frame.columns))})")
    xs = pd.to_numeric(frame[x], errors="coerce").to_numpy(dtype=float)
    ys = pd.to_numeric(frame[y], errors="coerce").to_numpy(dtype=float)
    usable = np.isfinite(xs) & np.isfinite(ys) & (xs > 0) & (ys > 0) & (xs >= min_n)
    xs, ys = xs[usable], ys[usable]
    distinct = np.unique(xs).size
    if xs.size < MIN_POINTS or distinct < 2:
        raise FitError(
            f"too few points to fit: need at least {MIN_POINTS} points at 2 or more distinct {x} "
            f"with {x} >= {min_n:g}, got {xs.size} point(s) at {distinct} distinct {x}"
        )
    line = stats.linregress(np.log(xs), np.log(ys))
    half_width = stats.t.ppf(0.5 + confidence / 2, df=xs.size - 2) * line.stderr
    return SlopeFit(
        slope=float(line.slope),
        intercept=float(line.intercept),
        ci_low=float(line.slope - half_width),
        ci_high=float(line.slope + half_width),
        confidence=confidence,
        points=int(xs.size),
        n_min=float(xs.min()),
        n_max=float(xs.max()),
        min_n=float(min_n),
    )
