"""The log-log slope fit on synthetic timings with a known exponent."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from harness.analysis.fit import FitError, loglog_slope


def synthetic(power: float, noise: float, seed: int, ns=np.geomspace(1000, 30000, 8), repetitions: int = 3) -> pd.DataFrame:
    """T = c * n^power times log-normal noise, several repetitions per n, like a sweep."""
    rng = np.random.default_rng(seed)
    n = np.repeat(ns.round(), repetitions)
    seconds = 3e-9 * n**power * rng.lognormal(0.0, noise, n.size)
    return pd.DataFrame({"n": n, "seconds_per_step": seconds})


@pytest.mark.parametrize("power", [2.0, 1.0])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_known_slope_inside_interval(power: float, seed: int) -> None:
    fit = loglog_slope(synthetic(power, noise=0.05, seed=seed))
    assert fit.ci_low <= power <= fit.ci_high
    # 24 points with 5% noise over a 30x range pin the slope to a few hundredths.
    assert fit.ci_high - fit.ci_low < 0.1
    assert fit.points == 24 and fit.confidence == 0.95
    assert fit.n_min == 1000 and fit.n_max == 30000


def test_exact_power_law_recovers_constant() -> None:
    fit = loglog_slope(synthetic(2.0, noise=0.0, seed=0))
    assert fit.slope == pytest.approx(2.0, abs=1e-9)
    assert np.exp(fit.intercept) == pytest.approx(3e-9, rel=1e-6)
    assert fit.predict(2000.0) == pytest.approx(3e-9 * 2000.0**2, rel=1e-6)


def test_points_below_min_n_are_ignored() -> None:
    # Small n dominated by a constant overhead would drag the slope down if fitted.
    flat = pd.DataFrame({"n": [100.0, 200.0, 400.0] * 3, "seconds_per_step": [1e-3] * 9})
    frame = pd.concat([flat, synthetic(2.0, noise=0.02, seed=4)], ignore_index=True)
    fit = loglog_slope(frame, min_n=1000)
    assert fit.ci_low <= 2.0 <= fit.ci_high and fit.points == 24
    assert loglog_slope(frame, min_n=0).slope < 1.9


def test_wider_confidence_gives_wider_interval() -> None:
    frame = synthetic(2.0, noise=0.1, seed=5)
    narrow, wide = loglog_slope(frame, confidence=0.5), loglog_slope(frame, confidence=0.99)
    assert wide.ci_high - wide.ci_low > narrow.ci_high - narrow.ci_low
    assert narrow.slope == wide.slope


def test_other_columns() -> None:
    frame = synthetic(1.0, noise=0.0, seed=0).rename(columns={"n": "threads", "seconds_per_step": "t"})
    assert loglog_slope(frame, x="threads", y="t").slope == pytest.approx(1.0)


@pytest.mark.parametrize(
    "frame",
    [
        pd.DataFrame({"n": [2000.0, 4000.0], "seconds_per_step": [1.0, 4.0]}),  # two points
        pd.DataFrame({"n": [2000.0] * 5, "seconds_per_step": [1.0, 1.1, 0.9, 1.0, 1.2]}),  # one n
        pd.DataFrame({"n": [10.0, 20.0, 40.0, 2000.0], "seconds_per_step": [1.0, 2.0, 4.0, 8.0]}),  # below min_n
        pd.DataFrame({"n": [2000.0, 4000.0, 8000.0], "seconds_per_step": [1.0, 0.0, np.nan]}),  # unloggable
        pd.DataFrame({"n": [], "seconds_per_step": []}),
    ],
)
def test_too_few_points_is_a_clear_error(frame: pd.DataFrame) -> None:
    with pytest.raises(FitError, match="too few points to fit: need at least 3 points"):
        loglog_slope(frame)


def test_missing_column_is_a_clear_error() -> None:
    with pytest.raises(FitError, match="no column 'seconds_per_step'"):
        loglog_slope(pd.DataFrame({"n": [1000, 2000, 3000]}))


def test_confidence_must_be_a_probability() -> None:
    with pytest.raises(ValueError, match="confidence"):
        loglog_slope(synthetic(2.0, 0.0, 0), confidence=1.5)


def amdahl_series(fraction: float, noise: float, seed: int, threads=(1, 2, 3, 4, 6, 8), repetitions: int = 5) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    p = np.repeat(np.asarray(threads, dtype=float), repetitions)
    seconds = 2.0 * (fraction + (1 - fraction) / p) * rng.lognormal(0.0, noise, p.size)
    return pd.DataFrame({"threads": p, "seconds_per_step": seconds})


def test_amdahl_serial_fraction_is_recovered() -> None:
    from harness.analysis.fit import amdahl_fit

    exact = amdahl_fit(amdahl_series(0.1, noise=0.0, seed=0))
    assert exact.serial_fraction == pytest.approx(0.1, abs=1e-9)
    assert exact.one_thread_seconds == pytest.approx(2.0)
    assert exact.speedup(4) == pytest.approx(1 / (0.1 + 0.9 / 4))
    for seed in (1, 2, 3):
        noisy = amdahl_fit(amdahl_series(0.1, noise=0.02, seed=seed))
        assert noisy.ci_low <= 0.1 <= noisy.ci_high
        assert abs(noisy.serial_fraction - 0.1) < 0.03


def test_karp_flatt_of_an_amdahl_series_is_its_serial_fraction() -> None:
    from harness.analysis.fit import karp_flatt

    threads = np.array([1.0, 2.0, 4.0, 8.0])
    speedup = 1 / (0.1 + 0.9 / threads)
    metric = karp_flatt(speedup, threads)
    assert np.isnan(metric[0])
    assert metric[1:] == pytest.approx([0.1, 0.1, 0.1])


def test_amdahl_needs_two_thread_counts() -> None:
    from harness.analysis.fit import amdahl_fit

    with pytest.raises(FitError, match="Amdahl"):
        amdahl_fit(pd.DataFrame({"threads": [1, 1, 1], "seconds_per_step": [1.0, 1.1, 0.9]}))
