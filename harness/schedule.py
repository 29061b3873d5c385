"""How many steps each sweep point runs, and which points are skipped.

Variants differ in cost by orders of magnitude (naive is O(n^2), the binned
ones O(n)), so steps are chosen per variant: each point aims at
`target_seconds` of timed work, predicted from the variant's own earlier,
smaller points (extrapolated with the slope of its last two, or 2 when only
one is known, the O(n^2) worst case). A point whose prediction at the minimum
step count already exceeds `point_budget` seconds is skipped and recorded as
skipped, and so is every larger point of that variant. The first repetition
makes these decisions, in increasing n; later repetitions repeat them, so
every repetition of a point runs the same number of steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

# Slope used to extrapolate from a single known point: the worst case.
WORST_CASE_SLOPE = 2.0
SLOPE_RANGE = (0.5, 2.5)


def clamp_steps(steps: float, min_steps: int, max_steps: int) -> int:
    """A step count rounded and kept within [min_steps, max_steps]: every study's clamp."""
    return int(min(max(round(steps), min_steps), max_steps))


@dataclass(frozen=True)
class StepPlan:
    """Run `steps` steps, or skip (steps is None) for `reason`."""

    steps: int | None
    predicted_seconds: float | None = None
    reason: str = ""

    @property
    def skipped(self) -> bool:
        return self.steps is None


@dataclass
class StepSchedule:
    target_seconds: float
    point_budget: float
    min_steps: int
    max_steps: int
    first_point_steps: int
    fixed_steps: int | None = None
    # With it, a variant's first point at any n runs steps_for(n, pair_budget): a cluster's jobs
    # start together, each with no smaller point to predict from (docs/cluster.md); here the
    # first point is the smallest n, where it gives first_point_steps.
    pair_budget: float | None = None
    _history: dict[str, list[tuple[int, float]]] = field(default_factory=dict)
    _plans: dict[tuple[str, int], StepPlan] = field(default_factory=dict)

    def plan(self, variant: str, n: int) -> StepPlan:
        """The decision for (variant, n), made once and then repeated."""
        key = (variant, n)
        if key not in self._plans:
            self._plans[key] = self._decide(variant, n)
        return self._plans[key]

    def record(self, variant: str, n: int, seconds_per_step: float) -> None:
        """A measured point (status ok) that later predictions extrapolate from."""
        if seconds_per_step > 0:
            self._history.setdefault(variant, []).append((n, seconds_per_step))

    def predict(self, variant: str, n: int) -> float | None:
        """Predicted seconds per step at n from the variant's points so far, or None."""
        known = sorted(self._history.get(variant, []))
        if not known:
            return None
        last_n, last_time = known[-1]
        slope = WORST_CASE_SLOPE
        if len(known) >= 2 and known[-2][0] < last_n:
            (n0, t0), (n1, t1) = known[-2], known[-1]
            measured = (math.log(t1) - math.log(t0)) / (math.log(n1) - math.log(n0))
            slope = min(max(measured, SLOPE_RANGE[0]), SLOPE_RANGE[1])
        return last_time * (n / last_n) ** slope

    def _decide(self, variant: str, n: int) -> StepPlan:
        if any(plan.skipped for (name, size), plan in self._plans.items() if name == variant and size < n):
            return StepPlan(None, None, "a smaller n of this variant was already over the point budget")
        predicted = self.predict(variant, n)
        if predicted is None:
            first = steps_for(n, self.pair_budget, self.min_steps, self.max_steps) if self.pair_budget \
                else self.first_point_steps
            return StepPlan(self.fixed_steps or first)
        if predicted * (self.fixed_steps or self.min_steps) > self.point_budget:
            return StepPlan(
                None,
                predicted * (self.fixed_steps or self.min_steps),
                f"predicted {predicted * (self.fixed_steps or self.min_steps):.3g} s > point budget "
                f"{self.point_budget:g} s",
            )
        if self.fixed_steps:
            return StepPlan(self.fixed_steps, predicted * self.fixed_steps)
        steps = clamp_steps(self.target_seconds / predicted, self.min_steps, self.max_steps)
        return StepPlan(steps, predicted * steps)


def steps_for(n: int, pair_budget: float, min_steps: int, max_steps: int) -> int:
    """Steps giving about `pair_budget` pair candidates (n^2 per step), clamped."""
    return clamp_steps(pair_budget / n**2, min_steps, max_steps)
