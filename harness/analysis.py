"""The report's analysis: studies in, summary frames and fits out, every
statistic recomputed from runs.csv (medians with their intervals, slopes,
speedups, Amdahl, Karp-Flatt). Nothing here runs or draws anything: the
rendering is harness/report.py and harness/plot.py."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from harness.fit import DEFAULT_MIN_N, AmdahlFit, FitError, SlopeFit, amdahl_fit, fit_variants, karp_flatt, loglog_slope
from harness.roofline import MACHINE_KERNELS
from harness.stats import median_interval
from harness.study import Study, StudyError

PHASES = ("prepare", "density", "accel", "integrate")


def point_summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (variant, n, threads): median seconds per step with its interval, and medians of the rest."""
    records = []
    ok = runs[runs["status"] == "ok"]
    for (variant, n, threads), rows in ok.groupby(["variant", "n", "threads"], sort=True):
        interval = median_interval(rows["seconds_per_step"].to_numpy())
        steps = rows["steps"].to_numpy(dtype=float)
        record: dict[str, Any] = dict(
            variant=variant, n=int(n), threads=int(threads), samples=interval.samples,
            median=interval.median, low=interval.low, high=interval.high, coverage=interval.coverage,
            noisy=interval.noisy, ns_per_particle_step=float(rows["ns_per_particle_step"].median()),
            parallel=bool(rows["parallel"].astype(str).str.lower().eq("true").any()) if "parallel" in rows else False,
            oversubscribed=bool(rows["oversubscribed"].astype(str).str.lower().eq("true").any()) if "oversubscribed" in rows else False,
        )
        for phase in PHASES:
            column = f"phases_{phase}"
            record[phase] = float(np.median(rows[column].to_numpy(dtype=float) / steps)) if column in rows else float("nan")
        records.append(record)
    return pd.DataFrame(records)


@dataclass(frozen=True)
class NSweepReport:
    summary: pd.DataFrame
    fits: dict[str, SlopeFit]
    fit_errors: dict[str, str]
    common_n: int | None
    skipped: pd.DataFrame
    min_n: float


def n_sweep_report(study: Study) -> NSweepReport:
    min_n = float(study.meta.get("settings", {}).get("min_n", DEFAULT_MIN_N))
    if study.ok_runs.empty:
        raise StudyError(f"{study.folder}: no successful runs to report")
    summary = point_summary(study.runs)
    fits, errors = fit_variants(study.runs, min_n)
    common_n = None
    if not summary.empty:
        per_variant = [set(rows["n"]) for _, rows in summary.groupby("variant")]
        common = set.intersection(*per_variant)
        common_n = max(common) if common else None
    skipped = study.runs[study.runs["status"] == "skipped"]
    return NSweepReport(summary, fits, errors, common_n, skipped, min_n)


@dataclass(frozen=True)
class ThreadReport:
    summary: pd.DataFrame
    amdahl: dict[str, AmdahlFit]
    amdahl_errors: dict[str, str]
    best_serial: str | None
    cores: int


def thread_report(study: Study) -> ThreadReport:
    cores = int(study.meta.get("settings", {}).get("cores") or study.meta.get("machine", {}).get("cores") or 1)
    summary = point_summary(study.runs)
    if summary.empty:
        raise StudyError(f"{study.folder}: no successful runs to report")
    one_thread = summary[summary["threads"] == 1]
    if one_thread.empty:
        raise StudyError(f"{study.folder}: no successful 1-thread run: speedups are measured against one")
    serial = one_thread[~one_thread["parallel"]]
    baseline_rows = serial if not serial.empty else one_thread
    best = baseline_rows.loc[baseline_rows["median"].idxmin()]
    best_time = float(best["median"])
    own = one_thread.set_index("variant")["median"]
    summary["speedup_vs_best_serial"] = best_time / summary["median"]
    summary["speedup_vs_own"] = summary["variant"].map(own) / summary["median"]
    # The interval of the speedup from the intervals of this point's time.
    summary["speedup_own_low"] = summary["variant"].map(own) / summary["high"]
    summary["speedup_own_high"] = summary["variant"].map(own) / summary["low"]
    summary["efficiency_vs_best_serial"] = summary["speedup_vs_best_serial"] / summary["threads"]
    summary["efficiency_vs_own"] = summary["speedup_vs_own"] / summary["threads"]
    summary["karp_flatt"] = karp_flatt(summary["speedup_vs_own"].to_numpy(), summary["threads"].to_numpy())
    amdahl, errors = {}, {}
    for variant, rows in study.ok_runs.groupby("variant", sort=True):
        if not summary.loc[summary["variant"] == variant, "parallel"].any():
            continue
        within_cores = rows[pd.to_numeric(rows["threads"]) <= cores]
        try:
            amdahl[str(variant)] = amdahl_fit(within_cores)
        except FitError as exc:
            errors[str(variant)] = str(exc)
    return ThreadReport(summary, amdahl, errors, str(best["variant"]), cores)


@dataclass(frozen=True)
class BenchReport:
    summary: pd.DataFrame
    fits: pd.DataFrame


def bench_report(study: Study) -> BenchReport:
    """Per (kernel, variant, scene, n, threads): medians with intervals; per family: a Theil-Sen slope."""
    ok = study.ok_runs
    if ok.empty or "kernel" not in ok.columns:
        raise StudyError(f"{study.folder}: no successful benchmark runs to report")
    # The triad and peak rows measure the machine (the roofline's roofs, harness/roofline.py).
    ok = ok[~ok["kernel"].isin(MACHINE_KERNELS)]
    records = []
    for key, rows in ok.groupby(["kernel", "variant", "scene", "n", "threads"], sort=True):
        interval = median_interval(rows["seconds_per_step"].to_numpy())
        records.append(dict(zip(("kernel", "variant", "scene", "n", "threads"), key),
                            samples=interval.samples, median=interval.median, low=interval.low, high=interval.high,
                            noisy=interval.noisy, ns_per_particle=1e9 * interval.median / key[3],
                            ns_per_candidate=float(rows["ns_per_candidate"].median()),
                            ns_per_interaction=float(rows["ns_per_interaction"].median())))
    summary = pd.DataFrame(records)
    big_o = study.meta.get("google_benchmark_big_o", {})
    fits = []
    for (kernel, variant, scene, threads), rows in ok.groupby(["kernel", "variant", "scene", "threads"], sort=True):
        try:
            fit = loglog_slope(rows, min_n=0)
        except FitError:
            continue
        library = big_o.get(f"{kernel}/{variant}/{scene}/real_time", {}).get("BigO", {})
        fits.append(dict(kernel=kernel, variant=variant, scene=scene, threads=int(threads), slope=fit.slope,
                         low=fit.ci_low, high=fit.ci_high, google_benchmark_big_o=library.get("big_o", "")))
    return BenchReport(summary, pd.DataFrame(fits))


@dataclass(frozen=True)
class EffectReport:
    """Per (scheme, variant, effect set): ns per particle-step (median, interval), its
    share of the same variant's full step, the phases per step and pair candidates."""

    summary: pd.DataFrame


def effect_report(study: Study, full_set: str = "all") -> EffectReport:
    if study.ok_runs.empty:
        raise StudyError(f"{study.folder}: no successful runs to report")
    order = {(scheme, name): index for scheme, sets in study.meta.get("settings", {}).get("effect_sets", {}).items()
             for index, name in enumerate(sets)}
    records = []
    for (scheme, variant, label), rows in study.ok_runs.groupby(["scheme", "variant", "effect_set"], sort=True):
        interval = median_interval(rows["ns_per_particle_step"].to_numpy(dtype=float))
        steps = rows["steps"].to_numpy(dtype=float)
        record: dict[str, Any] = dict(
            scheme=scheme, variant=variant, effect_set=label, effects=str(rows["effects"].iloc[0]),
            n=int(rows["n"].iloc[0]), samples=interval.samples, ns_per_particle_step=interval.median,
            low=interval.low, high=interval.high, noisy=interval.noisy,
            candidates_per_step=float(np.median(rows["pair_candidates"].to_numpy(dtype=float) / steps)),
            order=order.get((scheme, label), len(order)))
        for phase in PHASES:
            record[phase] = float(np.median(rows[f"phases_{phase}"].to_numpy(dtype=float) / steps))
        records.append(record)
    summary = pd.DataFrame(records).sort_values(["scheme", "variant", "order"]).drop(columns="order")
    full = summary[summary["effect_set"] == full_set].set_index(["scheme", "variant"])["ns_per_particle_step"]
    keys = list(zip(summary["scheme"], summary["variant"]))
    summary["share_of_all"] = [row / full.get(key, float("nan")) for row, key in zip(summary["ns_per_particle_step"], keys)]
    return EffectReport(summary.reset_index(drop=True))


# The error each accuracy case is judged by, and the error levels its cheapest-configuration
# table asks for.
ACCURACY_ERRORS = {"dam_break": "front_rms", "still_tank": "pressure_rms", "elliptical_drop": "semi_major_error",
                   "energy": "energy_drift_per_time"}
ERROR_LEVELS = {"dam_break": (0.15, 0.1, 0.06), "still_tank": (0.05, 0.02), "elliptical_drop": (0.02, 0.005),
                "energy": (0.01, 0.001)}
NO_EFFECT_KNOBS = ("variant", "sort_every", "precision")
# What else each case measures, shown beside its error: the dam break's energy at the end over
# its start (above 1: it gained energy, a blow-up that no NaN shows), the tank's kinetic energy
# left, the drop's area error.
SIDE_MEASURES = ("energy_ratio", "kinetic_final", "area_error")
ENERGY_GAIN = 1.05


@dataclass(frozen=True)
class AccuracyReport:
    """summary: per configuration (case, scheme, knob, value) the median time to solution with
    its interval, the median error (its case's, as a magnitude), n and whether every run was ok,
    and whether it is on its case's Pareto front. convergence: per (case, scheme) the observed
    order of error in h with its interval (none from fewer than 3 resolutions); halving: the
    factor in time to solution that halves the error along h, where the error falls with h; cheapest: per case and error level the cheapest configuration under it;
    no_effect: the knobs that must not change the error, against their base."""

    summary: pd.DataFrame
    convergence: pd.DataFrame
    halving: pd.DataFrame
    cheapest: pd.DataFrame
    no_effect: pd.DataFrame


def _self_convergence(rows: pd.DataFrame) -> pd.DataFrame | None:
    """Dam break rows with `error` replaced by the RMS distance of their front, at the
    experiment's times, from the finest run's (self-convergence); None for other cases."""
    if "front_at_experiment" not in rows or rows["front_at_experiment"].isna().all():
        return None
    finest = rows.loc[rows["h"].idxmin()]
    reference = np.array(json.loads(finest["front_at_experiment"]))
    coarser = rows[rows["h"] > finest["h"]].copy()
    coarser["error"] = [float(np.sqrt(np.mean((np.array(json.loads(text)) - reference) ** 2)))
                        for text in coarser["front_at_experiment"]]
    return coarser


def accuracy_report(study: Study) -> AccuracyReport:
    from harness.accuracy import pareto_front

    runs = study.runs.copy()
    if runs.empty:
        raise StudyError(f"{study.folder}: no runs to report")
    runs["error"] = [abs(float(row[ACCURACY_ERRORS[row["case"]]])) if row["status"] == "ok" else float("nan")
                     for _, row in runs.iterrows()]
    records = []
    for (case, scheme, knob, value), rows in runs.groupby(["case", "scheme", "knob", "value"], sort=False):
        ok = rows[rows["status"] == "ok"]
        times = ok["time_to_solution"].to_numpy(dtype=float)
        interval = median_interval(times) if times.size else None
        records.append(dict(case=case, scheme=scheme, knob=knob, value=str(value), h=float(rows["h"].iloc[0]),
                            n=int(rows["n"].iloc[0]), runs=len(rows), status="ok" if len(ok) == len(rows) else
                            ",".join(sorted(set(rows["status"]) - {"ok"})),
                            time=interval.median if interval else float("nan"),
                            low=interval.low if interval else float("nan"),
                            high=interval.high if interval else float("nan"),
                            noisy=interval.noisy if interval else True,
                            ns_per_particle_step=float(ok["ns_per_particle_step"].median()) if len(ok) else float("nan"),
                            error=float(ok["error"].median()) if len(ok) else float("nan"),
                            **{column: float(pd.to_numeric(ok[column], errors="coerce").median())
                               if column in ok and len(ok) else float("nan") for column in SIDE_MEASURES}))
    summary = pd.DataFrame(records)
    gained = summary["energy_ratio"] > ENERGY_GAIN
    summary.loc[gained & (summary["status"] == "ok"), "status"] = "energy_gain"
    summary["pareto"] = False
    for case, rows in summary[summary["status"] == "ok"].groupby("case"):
        summary.loc[rows.index, "pareto"] = pareto_front(rows["time"].to_numpy(), rows["error"].to_numpy())
    convergence, halving = [], []
    along_h = runs[(runs["knob"] == "h") & (runs["status"] == "ok")]
    for (case, scheme), rows in along_h.groupby(["case", "scheme"]):
        for label, frame in ((case, rows), (f"{case} (self)", _self_convergence(rows))):
            if frame is None:
                continue
            try:
                order = loglog_slope(frame, x="h", y="error", min_n=0)
                cost = loglog_slope(frame, x="error", y="time_to_solution", min_n=0)
            except FitError:
                continue
            # Two resolutions give a slope but no interval (repetitions repeat the same error).
            resolutions = int(frame["h"].nunique())
            interval = resolutions >= 3
            falls = interval and order.ci_low > 0
            convergence.append(dict(case=label, scheme=scheme, order=order.slope,
                                    low=order.ci_low if interval else float("nan"),
                                    high=order.ci_high if interval else float("nan"),
                                    resolutions=resolutions, h_from=order.n_min, h_to=order.n_max))
            # Time ~ error^k along h: halving the error costs 2^-k, where the error falls with h at all.
            halving.append(dict(case=label, scheme=scheme, falls_with_h=falls,
                                halving_factor=2.0 ** -cost.slope if falls else float("nan"),
                                low=2.0 ** -cost.ci_high if falls else float("nan"),
                                high=2.0 ** -cost.ci_low if falls else float("nan")))
    cheapest = []
    for case, levels in ERROR_LEVELS.items():
        rows = summary[(summary["case"] == case) & (summary["status"] == "ok")]
        for level in levels:
            under = rows[rows["error"] <= level]
            best = under.loc[under["time"].idxmin()] if not under.empty else None
            cheapest.append(dict(case=case, error_at_most=level,
                                 configuration=f"{best['scheme']} {best['knob']}={best['value']}" if best is not None else "none",
                                 time=best["time"] if best is not None else float("nan"),
                                 error=best["error"] if best is not None else float("nan")))
    no_effect = []
    for _, row in summary[summary["knob"].isin(NO_EFFECT_KNOBS)].iterrows():
        base = summary[(summary["case"] == row["case"]) & (summary["scheme"] == row["scheme"]) &
                       (summary["knob"] == "h") & np.isclose(summary["h"], row["h"])]
        if not base.empty:
            no_effect.append(dict(case=row["case"], scheme=row["scheme"], knob=row["knob"], value=row["value"],
                                  error=row["error"], base_error=float(base["error"].iloc[0]),
                                  difference=abs(row["error"] - float(base["error"].iloc[0]))))
    return AccuracyReport(summary, pd.DataFrame(convergence), pd.DataFrame(halving), pd.DataFrame(cheapest),
                          pd.DataFrame(no_effect))
