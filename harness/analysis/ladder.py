"""The ladder study's statistics (harness/studies/ladder.py): per scheme, variant
and thread count, the time per particle-step (median and its order-statistics
interval over the repetitions) and what the pair counts make of it, each count
one value whatever the repetitions:

- real interactions per fluid particle-step: one particle's neighbours within
  h, once per force evaluation (pair_interactions, which a pair-once variant
  counts once for both particles and a scheme with a density pass counts in
  both passes, times 2 / pair_visits / passes; both from the driver, in
  meta.json's settings);
- ns per real interaction: the time per particle-step over those;
- checked pairs per real pair: every distance computed (a list build's and a
  padded lane's included) over the pairs within h;
- list builds per timed step, and the speed-up of a parallel variant on its
  thread counts against its own one-thread run;
- with a base variant (the study's --base-variant), each row's median over the
  base's at the same scheme and thread count (the base on one thread where it
  is serial): above 1 slower. `sphbench compare --variants BASE,NAME` gives
  the paired interval and verdict of the same runs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from harness.analysis.stats import median_interval, one_value
from harness.study import Study, StudyError

COUNT_COLUMNS = ("n", "steps", "list_builds", "pair_candidates", "pair_interactions")


@dataclass(frozen=True)
class LadderReport:
    summary: pd.DataFrame  # one row per scheme, variant and thread count


def ladder_summary(runs: pd.DataFrame, settings: dict[str, Any], folder: str = "study") -> pd.DataFrame:
    """One row per (scheme, variant, threads) of the successful runs."""
    visits, passes = settings.get("pair_visits", {}), settings.get("pair_passes", {})
    ok = runs[runs["status"] == "ok"]
    rows = []
    for (scheme, variant, threads), group in ok.groupby(["scheme", "variant", "threads"], sort=False):
        where = f"{folder}: {scheme} {variant} on {threads} threads"
        if variant not in visits or scheme not in passes:
            raise StudyError(f"{where}: meta.json's settings lack its pair_visits or pair_passes")
        counts = {column: one_value(group, column, where) for column in COUNT_COLUMNS}
        interval = median_interval(group["ns_per_particle_step"].to_numpy(dtype=float))
        particle_steps = counts["n"] * counts["steps"]
        real = counts["pair_interactions"] * 2 / visits[variant] / passes[scheme] / particle_steps
        rows.append(dict(
            scheme=scheme, variant=variant, threads=int(threads), n=int(counts["n"]), steps=int(counts["steps"]),
            median=interval.median, low=interval.low, high=interval.high, samples=interval.samples,
            real_per_particle_step=real,
            ns_per_real_interaction=interval.median / real if real else float("nan"),
            checked_per_real=(counts["pair_candidates"] / counts["pair_interactions"]
                              if counts["pair_interactions"] else float("nan")),
            builds_per_step=counts["list_builds"] / counts["steps"]))
    summary = pd.DataFrame(rows)
    if summary.empty:
        return summary
    one_thread = summary[summary["threads"] == 1].set_index(["scheme", "variant"])["median"]
    keys = list(zip(summary["scheme"], summary["variant"]))
    summary["speedup_vs_own"] = [one_thread.get(key, float("nan")) / median
                                 for key, median in zip(keys, summary["median"])]
    base = settings.get("base_variant")
    if base is not None:
        summary["vs_base"] = _against(summary, base)
    return summary


def _against(summary: pd.DataFrame, base: str) -> list[float]:
    """Each row's median over the base variant's at its scheme and thread count, or on one
    thread where the base ran on no other; NaN where the base has no row of the scheme."""
    rows = summary[summary["variant"] == base].set_index(["scheme", "threads"])["median"]
    ratios = []
    for scheme, threads, median in zip(summary["scheme"], summary["threads"], summary["median"]):
        reference = rows.get((scheme, threads), rows.get((scheme, 1), float("nan")))
        ratios.append(median / reference)
    return ratios


def ladder_report(study: Study) -> LadderReport:
    summary = ladder_summary(study.runs, study.meta.get("settings", {}), study.folder.name)
    if summary.empty:
        raise StudyError(f"{study.folder}: no successful runs to report")
    return LadderReport(summary)
