"""The sweep's step schedule (harness/schedule.py) on synthetic costs."""

from __future__ import annotations

import pytest

from harness.schedule import StepSchedule


def schedule(**overrides) -> StepSchedule:
    settings = dict(target_seconds=1.0, point_budget=10.0, min_steps=10, max_steps=1000, first_point_steps=50)
    settings.update(overrides)
    return StepSchedule(**settings)


def test_first_point_uses_the_first_point_steps() -> None:
    assert schedule().plan("v", 100).steps == 50


def test_steps_aim_at_the_target_from_a_measured_slope() -> None:
    plans = schedule()
    plans.record("v", 1000, 1e-3)
    plans.record("v", 2000, 2e-3)  # slope 1
    plan = plans.plan("v", 4000)
    assert plans.predict("v", 4000) == pytest.approx(4e-3)
    assert plan.steps == 250 and plan.predicted_seconds == pytest.approx(1.0)


def test_one_point_extrapolates_as_n_squared() -> None:
    plans = schedule()
    plans.record("v", 1000, 1e-3)
    assert plans.predict("v", 2000) == pytest.approx(4e-3)


def test_over_budget_is_skipped_and_stays_skipped() -> None:
    plans = schedule(point_budget=1.0)
    plans.record("v", 1000, 1e-2)
    plans.record("v", 2000, 4e-2)  # slope 2
    big = plans.plan("v", 4000)  # 0.16 s/step * 10 steps > 1 s
    assert big.skipped and "budget" in big.reason
    assert plans.plan("v", 3000).steps is not None  # smaller than a skipped one, still predicted
    assert plans.plan("v", 8000).skipped
    assert plans.plan("v", 4000) is big  # the decision is repeated, not remade
    assert not plans.plan("other", 8000).skipped


def test_steps_are_clamped() -> None:
    plans = schedule(min_steps=10, max_steps=100)
    plans.record("v", 10, 1e-9)
    assert plans.plan("v", 20).steps == 100
    plans.record("w", 10, 0.02)
    plans.record("w", 20, 0.04)
    assert plans.plan("w", 40).steps == 12  # round(1.0 / 0.08)


def test_fixed_steps_override_the_target() -> None:
    plans = schedule(fixed_steps=7)
    assert plans.plan("v", 10).steps == 7
    plans.record("v", 10, 1e-3)
    assert plans.plan("v", 20).steps == 7
