"""Was the machine quiet? Each run's row records the 1-minute load average as it started
(`load_1m`, harness/studies/points.py); a study's own runs keep up to its largest thread
count busy, and the 1-minute average trails them, so a run that began above that plus
BUSY_MARGIN shared the cores with something else. A study with such runs is marked in the
report: its ratios, speed-ups, fits and targets are not findings."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

BUSY_MARGIN = 0.5


@dataclass(frozen=True)
class LoadCheck:
    busy: int          # runs that began above the threshold
    total: int         # runs with a recorded load
    threshold: float   # the study's largest thread count + BUSY_MARGIN
    highest: float


def load_check(runs: pd.DataFrame) -> LoadCheck | None:
    """None for a study that recorded no load (from before the machine check)."""
    if "load_1m" not in runs.columns:
        return None
    loads = pd.to_numeric(runs["load_1m"], errors="coerce")
    if loads.isna().all():
        return None
    threads = pd.to_numeric(runs["threads"], errors="coerce") if "threads" in runs.columns else pd.Series([1.0])
    threshold = float(threads.max() if threads.notna().any() else 1.0) + BUSY_MARGIN
    recorded = loads.dropna()
    return LoadCheck(int((recorded > threshold).sum()), len(recorded), threshold, float(recorded.max()))


def under_load(runs: pd.DataFrame) -> bool:
    check = load_check(runs)
    return check is not None and check.busy > 0


def load_note(runs: pd.DataFrame) -> str:
    """One sentence for a report section: how busy the machine was while the study ran."""
    check = load_check(runs)
    if check is None:
        return "The study recorded no load average (it predates the machine check)."
    if check.busy == 0:
        return (f"The machine was quiet: every run began at a 1-minute load average of at most {check.threshold:g} "
                f"(the study's own threads + {BUSY_MARGIN:g}); the highest was {check.highest:.2f}.")
    return (f"**Measured under load**: {check.busy} of {check.total} runs began at a 1-minute load average above "
            f"{check.threshold:g} (the study's own threads + {BUSY_MARGIN:g}), up to {check.highest:.2f}: something "
            "else shared the cores, so the ratios, speed-ups, fits and targets here are not findings; rerun on a "
            "quiet machine.")
