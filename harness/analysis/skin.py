"""The skin study's statistics (harness/studies/skin.py): per scheme, variant and
skin, the time per particle-step (median and its order-statistics interval over
the repetitions), and the deterministic counts of the timed steps, each one
value whatever the repetitions (a run from the same state on one thread builds
the same lists): the rebuild interval (timed steps per list build) and the
checked pairs per real pair. The skin chosen is the one whose worst slowdown
against each scheme's fastest skin is least."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from harness.analysis.stats import median_interval, one_value
from harness.study import Study, StudyError

COUNT_COLUMNS = ("steps", "list_builds", "pair_candidates", "pair_interactions")


@dataclass(frozen=True)
class SkinReport:
    summary: pd.DataFrame  # one row per scheme, variant and skin
    choice: float          # the skin of the least worst slowdown over the schemes
    worst_slowdown: float  # that slowdown (1: the fastest skin of every scheme)
    driver_default: float | None  # the driver's --skin default when the study ran


def skin_summary(runs: pd.DataFrame, folder: str = "study") -> pd.DataFrame:
    """One row per (scheme, variant, skin) of the successful runs."""
    ok = runs[runs["status"] == "ok"]
    rows = []
    for (scheme, variant, skin), group in ok.groupby(["scheme", "variant", "skin"], sort=True):
        where = f"{folder}: {scheme} {variant} skin {skin:g}"
        counts = {column: one_value(group, column, where) for column in COUNT_COLUMNS}
        interval = median_interval(group["ns_per_particle_step"].to_numpy(dtype=float))
        prepare = float(np.median(group["phases_prepare"].to_numpy(dtype=float) / group["seconds"].to_numpy(dtype=float)))
        rows.append(dict(
            scheme=scheme, variant=variant, skin=float(skin), n=int(one_value(group, "n", where)),
            steps=int(counts["steps"]), list_builds=int(counts["list_builds"]),
            rebuild_interval=counts["steps"] / counts["list_builds"] if counts["list_builds"] else float("inf"),
            checked_per_real=(counts["pair_candidates"] / counts["pair_interactions"]
                              if counts["pair_interactions"] else float("nan")),
            median=interval.median, low=interval.low, high=interval.high, samples=interval.samples,
            prepare_share=prepare))
    return pd.DataFrame(rows)


def skin_choice(summary: pd.DataFrame) -> tuple[float, float]:
    """The skin whose worst slowdown against the fastest skin of each (scheme, variant) is least,
    among the skins every one of them ran; and that slowdown."""
    fastest = summary.groupby(["scheme", "variant"])["median"].transform("min")
    slowdown = summary.assign(slowdown=summary["median"] / fastest)
    cases = slowdown.groupby(["scheme", "variant"]).ngroups
    worst = slowdown.groupby("skin")["slowdown"].agg(["max", "count"])
    worst = worst[worst["count"] == cases]
    if worst.empty:
        raise StudyError("no skin was run for every scheme and variant")
    choice = float(worst["max"].idxmin())
    return choice, float(worst.loc[choice, "max"])


def skin_report(study: Study) -> SkinReport:
    summary = skin_summary(study.runs, study.folder.name)
    if summary.empty:
        raise StudyError(f"{study.folder}: no successful runs to report")
    summary["slowdown"] = summary["median"] / summary.groupby(["scheme", "variant"])["median"].transform("min")
    choice, worst = skin_choice(summary)
    default = study.meta.get("settings", {}).get("driver_default_skin")
    return SkinReport(summary, choice, worst, float(default) if default is not None else None)
