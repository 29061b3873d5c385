"""The median interval (harness/analysis/stats.py) on simulated samples with a known median."""

from __future__ import annotations

import numpy as np
import pytest

from harness.analysis.stats import median_interval


@pytest.mark.parametrize("m", [6, 9, 15, 40])
@pytest.mark.parametrize("distribution", ["lognormal", "exponential", "bimodal"])
def test_interval_covers_the_true_median_at_the_stated_rate(m: int, distribution: str) -> None:
    rng = np.random.default_rng(m)
    draws = {
        "lognormal": (lambda size: rng.lognormal(0.0, 0.5, size), 1.0),
        "exponential": (lambda size: rng.exponential(1.0, size), np.log(2)),
        "bimodal": (lambda size: np.where(rng.random(size) < 0.5, rng.normal(1, 0.1, size), rng.normal(3, 0.1, size)), None),
    }
    draw, true_median = draws[distribution]
    if true_median is None:
        true_median = 2.0  # two equal, well-separated modes at 1 and 3
    trials = 2000
    covered = 0
    coverage = None
    for _ in range(trials):
        interval = median_interval(draw(m))
        covered += interval.low <= true_median <= interval.high
        coverage = interval.coverage
    assert coverage >= 0.95
    # The binomial standard error of the rate over 2000 trials is <= 0.011.
    assert covered / trials >= coverage - 0.035


def test_five_samples_give_min_max_with_their_exact_coverage() -> None:
    interval = median_interval([5.0, 1.0, 4.0, 2.0, 3.0])
    assert (interval.median, interval.low, interval.high) == (3.0, 1.0, 5.0)
    assert interval.coverage == pytest.approx(1 - 2 / 32)


def test_narrowest_interval_reaching_the_confidence() -> None:
    interval = median_interval(np.arange(1.0, 21.0))
    # m = 20: [x_(6), x_(15)] covers with 95.9%; [x_(7), x_(14)] only 88.5%.
    assert (interval.low, interval.high) == (6.0, 15.0)
    assert interval.coverage == pytest.approx(0.9586, abs=1e-4)


def test_noisy_flag() -> None:
    assert not median_interval([1.0, 1.01, 0.99, 1.0, 1.02, 0.98]).noisy
    assert median_interval([1.0, 1.5, 0.7, 1.0, 1.3, 0.8]).noisy


def test_single_and_empty_samples() -> None:
    single = median_interval([2.0])
    assert single.low == single.high == 2.0 and single.coverage == 0
    with pytest.raises(ValueError):
        median_interval([np.nan])
