"""Statistics of repeated timings, assuming no distribution (Hoefler & Belli,
SC15): the median with a distribution-free confidence interval from order
statistics, and a flag for points whose interval is wide."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pandas as pd

from harness.study import StudyError

# Fewer repetitions cannot give an order-statistics interval of the median
# with useful coverage: with 5 samples, [min, max] covers it with 93.75%.
MIN_REPETITIONS_FOR_INTERVAL = 5
# A point whose interval is wider than this fraction of its median is noisy.
NOISY_RELATIVE_WIDTH = 0.10


@dataclass(frozen=True)
class MedianInterval:
    """The sample median and an interval [low, high] that covers the true
    median with probability at least `coverage` (exact, from the binomial
    distribution of how many samples fall below the median)."""

    median: float
    low: float
    high: float
    coverage: float
    samples: int

    @property
    def relative_width(self) -> float:
        return (self.high - self.low) / self.median if self.median > 0 else float("inf")

    @property
    def noisy(self) -> bool:
        """Wider than NOISY_RELATIVE_WIDTH of the median, or no interval at all (one sample)."""
        return self.samples < 2 or not self.relative_width <= NOISY_RELATIVE_WIDTH


def median_interval(samples: np.ndarray | list[float], confidence: float = 0.95) -> MedianInterval:
    """Median and its order-statistics interval.

    For m sorted samples x_(1) <= ... <= x_(m), the interval [x_(j), x_(m+1-j)]
    covers the median with probability 1 - 2 P(B <= j - 1), B ~ Binomial(m, 1/2),
    whatever the distribution. The narrowest symmetric interval reaching
    `confidence` is taken; when even [min, max] falls short (m < 6 for 95%),
    [min, max] is returned with its lower, exact coverage. With fewer than 2
    samples there is no interval: low = high = median, coverage 0.
    """
    values = np.sort(np.asarray(samples, dtype=float))
    values = values[np.isfinite(values)]
    m = values.size
    if m == 0:
        raise ValueError("no finite samples")
    median = float(np.median(values))
    if m < 2:
        return MedianInterval(median, median, median, 0.0, m)
    rank, coverage = order_statistic_rank(m, confidence)
    return MedianInterval(median, float(values[rank - 1]), float(values[m - rank]), coverage, m)


@lru_cache(maxsize=256)
def order_statistic_rank(m: int, confidence: float) -> tuple[int, float]:
    """The largest j with [x_(j), x_(m+1-j)] covering the median at `confidence`
    (1 when none does), and that interval's exact coverage."""
    from scipy import stats

    rank = 1
    for j in range(1, m // 2 + 1):
        if 1 - 2 * stats.binom.cdf(j - 1, m, 0.5) >= confidence:
            rank = j
        else:
            break
    return rank, float(1 - 2 * stats.binom.cdf(rank - 1, m, 0.5))


def warn_few_repetitions(repetitions: int) -> None:
    """Say on stderr when a study's repetitions are too few for a median interval."""
    if repetitions < MIN_REPETITIONS_FOR_INTERVAL:
        print(f"harness: warning: {repetitions} repetitions: fewer than {MIN_REPETITIONS_FOR_INTERVAL}, so the "
              "median intervals are [min, max] with low coverage (stated in the report)", file=sys.stderr)


def one_value(rows: pd.DataFrame, column: str, where: str) -> float:
    """The one value a deterministic count has in every repetition of a point (a run from the
    same state builds the same lists whatever the repetition); StudyError where they differ."""
    values = pd.to_numeric(rows[column]).dropna().unique()
    if len(values) != 1:
        raise StudyError(f"{where}: {column} differs between repetitions ({sorted(values)[:3]}): the runs did "
                         "not time the same steps")
    return float(values[0])
