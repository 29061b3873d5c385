"""Was the machine quiet? Each run's row records two measures of what else was running:

- `other_cores`: the cores something other than the harness and the run's own driver kept
  busy, on average, while the run ran (every CPU's non-idle time, steal included, less the
  harness's and the driver's own CPU time; harness/provenance.py other_cores). It sees a
  competitor the moment it runs. A run beside more than OTHER_CORES of them (plus what the
  counters' ticks cannot tell over a short run, TICK_NOISE / its wall time) shared the machine.
- `load_1m`: the 1-minute load average as the run started (harness/studies/points.py). It
  trails by about a minute, and a study's own runs keep up to its largest thread count busy,
  so a run that began above that plus BUSY_MARGIN shared the cores with something else.

A study with such runs is marked in the report: its ratios, speed-ups, fits and targets
are not findings. Studies from before `other_cores` are judged by the load alone."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

BUSY_MARGIN = 0.5
# Half a core of other work beside a run, the load average's margin: a busy loop shows as
# 1.0; the development machine between 0.00 and 0.05 when quiet, and up to 0.34 in an A/B
# study beside other sessions' occasional work (7 of 322 runs above 0.25).
OTHER_CORES = BUSY_MARGIN
# /proc/stat counts CPU time in clock ticks (10 ms at Linux's USER_HZ of 100), so over a run of
# w seconds on 2 CPUs other_cores is off by up to about 3 ticks / w: 1.8 cores over a 17 ms run
# (an effect study's smallest subsets came out at 0.5-0.8 cores on a quiet machine). A run is
# judged beside more than OTHER_CORES + TICK_NOISE / w cores: 0.5 for a long run, 0.89 for a
# 77 ms one, whose busy loop beside it shows as 1.07.
TICK_NOISE = 0.03  # core-seconds: 3 ticks of 10 ms


@dataclass(frozen=True)
class LoadCheck:
    busy: int              # runs that shared the machine, by either measure
    total: int             # runs with a recorded measure
    threshold: float       # the study's largest thread count + BUSY_MARGIN (load_1m)
    highest: float         # the highest load_1m
    highest_other: float | None  # the most cores other work kept busy beside a run, beyond the counters'
                                 # resolution, of the runs long enough to tell (None: not recorded)
    too_short: int = 0           # runs too short for the counters to tell half a core (TICK_NOISE / wall
                                 # above OTHER_CORES): judged by the load average alone


def load_check(runs: pd.DataFrame) -> LoadCheck | None:
    """None for a study that recorded neither measure (from before the machine check)."""
    loads = pd.to_numeric(runs["load_1m"], errors="coerce") if "load_1m" in runs.columns else None
    others = pd.to_numeric(runs["other_cores"], errors="coerce") if "other_cores" in runs.columns else None
    if (loads is None or loads.isna().all()) and (others is None or others.isna().all()):
        return None
    threads = pd.to_numeric(runs["threads"], errors="coerce") if "threads" in runs.columns else pd.Series([1.0])
    threshold = float(threads.max() if threads.notna().any() else 1.0) + BUSY_MARGIN
    loads = loads if loads is not None else pd.Series(float("nan"), index=runs.index)
    others = others if others is not None else pd.Series(float("nan"), index=runs.index)
    wall = (pd.to_numeric(runs["wall_seconds"], errors="coerce") if "wall_seconds" in runs.columns
            else pd.Series(float("nan"), index=runs.index))
    noise = (TICK_NOISE / wall.where(wall > 0)).fillna(0.0)
    recorded = loads.notna() | others.notna()
    busy = recorded & ((loads > threshold) | (others > OTHER_CORES + noise))
    # What the counters can tell of other work: beyond their ticks' resolution, in the runs long
    # enough for it to be below half a core.
    short = others.notna() & (noise > OTHER_CORES)
    others = (others - noise).clip(lower=0.0).where(~short)
    return LoadCheck(int(busy.sum()), int(recorded.sum()), threshold,
                     float(loads.max()) if loads.notna().any() else float("nan"),
                     float(others.max()) if others.notna().any() else None, int(short.sum()))


def under_load(runs: pd.DataFrame) -> bool:
    check = load_check(runs)
    return check is not None and check.busy > 0


def load_note(runs: pd.DataFrame) -> str:
    """One sentence for a report section: how busy the machine was while the study ran."""
    check = load_check(runs)
    if check is None:
        return ("The study's runs recorded no load average (its runs predate their machine check; meta.json "
                "keeps the load as the study began).")
    others = (f"; other work kept at most {check.highest_other:.2f} cores busy beside a run"
              if check.highest_other is not None else "")
    if check.too_short:
        others += (f" ({check.too_short} runs under {TICK_NOISE / OTHER_CORES * 1000:.0f} ms, too short for the "
                   "CPU counters' 10 ms ticks, judged by the load average alone)")
    if check.busy == 0:
        return (f"The machine was quiet: every run began at a 1-minute load average of at most {check.threshold:g} "
                f"(the study's own threads + {BUSY_MARGIN:g}); the highest was {check.highest:.2f}{others}.")
    return (f"**Measured under load**: {check.busy} of {check.total} runs shared the machine (a 1-minute load "
            f"average above {check.threshold:g} as they began, the study's own threads + {BUSY_MARGIN:g}, up to "
            f"{check.highest:.2f}, or other work beside them on more than {OTHER_CORES:g} cores{others}), so the "
            "ratios, speed-ups, fits and targets here are not findings; rerun on a quiet machine.")
