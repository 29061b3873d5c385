"""Scaling fits: the log-log slope of time per step against particle count,
and for thread sweeps speedup, efficiency, Amdahl's serial fraction and the
Karp-Flatt metric. No fit assumes normally distributed timings: the slope is
Theil-Sen's (the median of pairwise slopes, with its distribution-free
interval), and the Amdahl interval is a bootstrap over the repetitions."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from harness.errors import HarnessInputError

# Below about a thousand particles the O(n) integrator, the walls and the
# per-step overheads are a visible share of a step, which flattens the curve
# and would bias an O(n^2) slope low; the fit starts above that.
DEFAULT_MIN_N = 1000
MIN_POINTS = 3
FIT_NOTE = (
    "Theil-Sen fit of log(seconds_per_step) on log(n) over every repetition with status ok and "
    "n >= min_n; below min_n the O(n) integrator and per-step overheads flatten the curve"
)


class FitError(HarnessInputError):
    """Too few usable points for a fit with an interval."""


@dataclass(frozen=True)
class SlopeFit:
    """log(y) = intercept + slope * log(x), with a distribution-free interval on the slope."""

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
    """Theil-Sen fit of log(y) on log(x) over every row with x >= min_n.

    Every repetition is its own point, so the interval reflects run-to-run noise;
    the interval is the one from Kendall's tau, which assumes no distribution.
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
    from scipy import stats

    slope, intercept, low, high = stats.theilslopes(np.log(ys), np.log(xs), alpha=confidence)
    return SlopeFit(
        slope=float(slope),
        intercept=float(intercept),
        ci_low=float(low),
        ci_high=float(high),
        confidence=confidence,
        points=int(xs.size),
        n_min=float(xs.min()),
        n_max=float(xs.max()),
        min_n=float(min_n),
    )


def fit_variants(frame: pd.DataFrame, min_n: float) -> tuple[dict[str, SlopeFit], dict[str, str]]:
    """One log-log fit per variant over its ok rows; for the variants that cannot be
    fitted, why."""
    fits, errors = {}, {}
    if not frame.empty:
        for variant, rows in frame.groupby("variant", sort=True):
            try:
                fits[str(variant)] = loglog_slope(rows[rows["status"] == "ok"], min_n=min_n)
            except FitError as exc:
                errors[str(variant)] = str(exc)
    return fits, errors


@dataclass(frozen=True)
class AmdahlFit:
    """T(p) = T1 (f + (1 - f) / p): the serial fraction f with a bootstrap interval."""

    serial_fraction: float
    ci_low: float
    ci_high: float
    one_thread_seconds: float
    confidence: float
    points: int

    def predict(self, threads: np.ndarray | float) -> np.ndarray | float:
        """Predicted time at `threads`."""
        return self.one_thread_seconds * (self.serial_fraction + (1 - self.serial_fraction) / np.asarray(threads))

    def speedup(self, threads: np.ndarray | float) -> np.ndarray | float:
        return self.one_thread_seconds / self.predict(threads)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _amdahl_least_squares(threads: np.ndarray, seconds: np.ndarray) -> tuple[float, float]:
    """T = a + b / p by least squares; returns (f, T1) with f = a / (a + b) clipped to [0, 1]."""
    design = np.column_stack([np.ones_like(threads), 1 / threads])
    (a, b), *_ = np.linalg.lstsq(design, seconds, rcond=None)
    one_thread = a + b
    fraction = float(np.clip(a / one_thread, 0.0, 1.0)) if one_thread > 0 else float("nan")
    return fraction, float(one_thread)


def amdahl_fit(
    frame: pd.DataFrame,
    threads: str = "threads",
    y: str = "seconds_per_step",
    confidence: float = 0.95,
    resamples: int = 2000,
    seed: int = 0,
) -> AmdahlFit:
    """Fit Amdahl's law to the time of one variant over thread counts.

    Only thread counts up to the number of cores belong in the frame:
    oversubscribed points measure contention, not the serial fraction. The
    interval resamples the repetitions within each thread count.
    """
    times = pd.to_numeric(frame[y], errors="coerce").to_numpy(dtype=float)
    counts = pd.to_numeric(frame[threads], errors="coerce").to_numpy(dtype=float)
    usable = np.isfinite(times) & np.isfinite(counts) & (times > 0) & (counts >= 1)
    times, counts = times[usable], counts[usable]
    if np.unique(counts).size < 2 or times.size < 3:
        raise FitError(
            f"too few points for an Amdahl fit: need 2 or more thread counts and 3 or more runs, "
            f"got {times.size} run(s) at {np.unique(counts).size} thread count(s)"
        )
    fraction, one_thread = _amdahl_least_squares(counts, times)
    rng = np.random.default_rng(seed)
    groups = [np.flatnonzero(counts == value) for value in np.unique(counts)]
    fractions = []
    for _ in range(resamples):
        picked = np.concatenate([rng.choice(group, size=group.size, replace=True) for group in groups])
        fractions.append(_amdahl_least_squares(counts[picked], times[picked])[0])
    low, high = np.nanquantile(fractions, [(1 - confidence) / 2, (1 + confidence) / 2])
    return AmdahlFit(fraction, float(low), float(high), one_thread, confidence, int(times.size))


def karp_flatt(speedup: np.ndarray | float, threads: np.ndarray | float) -> np.ndarray | float:
    """The experimentally determined serial fraction e = (1/S - 1/p) / (1 - 1/p), for p > 1."""
    speedup, threads = np.asarray(speedup, dtype=float), np.asarray(threads, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(threads > 1, (1 / speedup - 1 / threads) / (1 - 1 / threads), np.nan)


# An order's interval needs a fit with at least two degrees of freedom left: from three
# resolutions a "95% interval" is only the spread of three pairwise slopes (issue 18).
MIN_RESOLUTIONS_FOR_INTERVAL = 4


@dataclass(frozen=True)
class OrderFit:
    """log(error) = intercept + order * log(h) over one error per resolution (least squares),
    with the t-interval of the slope from MIN_RESOLUTIONS_FOR_INTERVAL resolutions on (NaN
    below: a point estimate without an interval)."""

    order: float
    low: float
    high: float
    resolutions: int
    h_from: float
    h_to: float

    @property
    def has_interval(self) -> bool:
        return bool(np.isfinite(self.low) and np.isfinite(self.high))

    @property
    def excludes_zero(self) -> bool:
        """Whether the interval shows the error changes with h at all (false without one)."""
        return self.has_interval and (self.low > 0 or self.high < 0)


def order_fit(h: np.ndarray, error: np.ndarray, confidence: float = 0.95) -> OrderFit:
    """Least squares of log |error| on log h, one point per resolution. Deterministic errors
    repeat exactly, so the caller passes each resolution once: copies would shrink the
    interval without adding information. The slope's t-interval (n - 2 degrees of freedom)
    is valid for few points if the log residuals are roughly normal, unlike Theil-Sen's,
    whose distribution-free interval needs many."""
    h, error = np.asarray(h, dtype=float), np.abs(np.asarray(error, dtype=float))
    usable = np.isfinite(h) & np.isfinite(error) & (h > 0) & (error > 0)
    h, error = h[usable], error[usable]
    if np.unique(h).size != h.size:
        raise FitError("order_fit takes one error per resolution; repeated h values are copies")
    if h.size < 2:
        raise FitError(f"{h.size} usable resolution(s): an order needs two")
    from scipy import stats

    fit = stats.linregress(np.log(h), np.log(error))
    low = high = float("nan")
    if h.size >= MIN_RESOLUTIONS_FOR_INTERVAL:
        half = float(stats.t.ppf(0.5 + confidence / 2, h.size - 2)) * float(fit.stderr)
        low, high = float(fit.slope) - half, float(fit.slope) + half
    return OrderFit(float(fit.slope), low, high, int(h.size), float(h.max()), float(h.min()))


def richardson_order(h: np.ndarray, values: list[np.ndarray]) -> float:
    """The observed order p from the three finest resolutions h1 > h2 > h3 of a quantity f
    (a number or a series, e.g. the front at the experiment's times), with f(h) = f* + C h^p:
    ||f1 - f2|| / ||f2 - f3|| = (h1^p - h2^p) / (h2^p - h3^p), solved for p (for a constant
    ratio r it is log(||f1 - f2|| / ||f2 - f3||) / log r). NaN when the differences do not
    shrink (no positive p fits) or fewer than three resolutions are given."""
    from scipy.optimize import brentq

    order = np.argsort(np.asarray(h, dtype=float))[::-1]
    if order.size < 3:
        return float("nan")
    (h1, f1), (h2, f2), (h3, f3) = [(float(h[i]), np.asarray(values[i], dtype=float)) for i in order[-3:]]
    ratio = float(np.linalg.norm(np.atleast_1d(f1 - f2)) / np.linalg.norm(np.atleast_1d(f2 - f3)))
    if not np.isfinite(ratio) or ratio <= 0:
        return float("nan")

    def mismatch(p: float) -> float:
        return np.log((h1**p - h2**p) / (h2**p - h3**p)) - np.log(ratio)

    low, high = 1e-6, 20.0
    if mismatch(low) * mismatch(high) > 0:
        return float("nan")
    return float(brentq(mismatch, low, high, xtol=1e-10))
