"""The report's analysis: studies in, summary frames and fits out, every
statistic recomputed from runs.csv (medians with their intervals, slopes,
speedups, Amdahl, Karp-Flatt). Nothing here runs or draws anything: the
rendering is harness/report/document.py and harness/report/plot.py."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from harness.analysis.accuracy import pareto_front
from harness.analysis.cases import CASES, ENERGY_GAIN, SPHBENCH, case_named
from harness.analysis.fit import (DEFAULT_MIN_N, AmdahlFit, FitError, SlopeFit, amdahl_fit, fit_variants, karp_flatt,
                         loglog_slope, order_fit, richardson_order)
from harness.analysis.roofline import MACHINE_KERNELS
from harness.analysis.stats import median_interval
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


def ranking(summary: pd.DataFrame) -> pd.DataFrame:
    """ns per particle-step of every variant at every n (one thread count: the sweep's), a row per
    n in increasing order, a column per variant, and `fastest`: the variant with the least."""
    if summary.empty:
        return pd.DataFrame(columns=["n", "fastest"])
    table = summary.pivot_table(index="n", columns="variant", values="ns_per_particle_step", aggfunc="median")
    table = table.sort_index()
    fastest = table.idxmin(axis=1, skipna=True)
    table.columns = [str(column) for column in table.columns]
    return table.assign(fastest=fastest.values).reset_index()


@dataclass(frozen=True)
class NSweepReport:
    summary: pd.DataFrame
    fits: dict[str, SlopeFit]
    fit_errors: dict[str, str]
    common_n: int | None
    skipped: pd.DataFrame
    min_n: float


def n_sweep_report(study: Study) -> NSweepReport:
    min_n = study.number("min_n", DEFAULT_MIN_N)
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
    cores = int(study.number("cores", study.meta.get("machine", {}).get("cores") or 1) or 1)
    # On a cluster, the nodes' own cores (the rows' node_cores), not the submitting machine's.
    node_cores = pd.to_numeric(study.runs.get("node_cores", pd.Series(dtype=float)), errors="coerce").dropna()
    if len(node_cores):
        cores = int(node_cores.min())
    summary = point_summary(study.runs)
    if summary.empty:
        raise StudyError(f"{study.folder}: no successful runs to report")
    if summary.groupby(["variant", "threads"])["n"].nunique().max() > 1:
        raise StudyError(f"{study.folder}: its rows are not a thread sweep's (several n per variant and thread "
                         f"count): meta.json's kind {study.kind!r} does not fit its runs.csv")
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
    # The triad and peak rows measure the machine (the roofline's roofs, harness/analysis/roofline.py).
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


NO_EFFECT_KNOBS = ("variant", "sort_every", "precision")
# Two repetitions of one configuration give the same error when they agree to this share:
# the runs are deterministic (one thread, a fixed fill), so any spread is a defect.
REPEAT_TOLERANCE = 1e-12


@dataclass(frozen=True)
class AccuracyReport:
    """summary: per configuration (case, code, scheme, knob, value) the median time to solution
    with its interval, the errors of its case (one value: the first repetition's; `repeats` says
    whether every repetition gave it), `error` the main one's magnitude, n, status and whether
    it is on its case's Pareto front over time and all its errors. convergence: per (case,
    scheme, measure) along h the least-squares order over one error per resolution with its
    t-interval from 4 resolutions on, and for a case's quantities the self-convergence (against
    the finest run) with Richardson's order from the three finest. halving: the factor in time
    to solution that halves an error along h, only where its order's interval excludes 0.
    cheapest: per case, error level and code the cheapest configuration under it (main error).
    no_effect: the knobs that must not change the error, against their base. codes: where a
    case has a peer's rows, per error of the case and level each code's cheapest configuration
    under it on that error (every error beside it) and which code is cheaper, by how much.
    equal: the runs along h of every code at the scene and h where a peer ran (the same problem
    at the same spacing)."""

    summary: pd.DataFrame
    convergence: pd.DataFrame
    halving: pd.DataFrame
    cheapest: pd.DataFrame
    no_effect: pd.DataFrame
    codes: pd.DataFrame = field(default_factory=pd.DataFrame)
    equal: pd.DataFrame = field(default_factory=pd.DataFrame)


def _numbers(rows: pd.DataFrame, column: str) -> np.ndarray:
    if column not in rows:
        return np.full(len(rows), np.nan)
    return pd.to_numeric(rows[column], errors="coerce").to_numpy(dtype=float)


def _repeats(rows: pd.DataFrame, columns: tuple[str, ...]) -> bool:
    """Whether every ok repetition gave the first one's value of every column."""
    for column in columns:
        values = _numbers(rows, column)
        if values.size and not np.allclose(values, values[0], rtol=REPEAT_TOLERANCE, atol=0, equal_nan=True):
            return False
    return True


def _configuration_summary(runs: pd.DataFrame) -> pd.DataFrame:
    records = []
    for (name, code, scheme, knob, value), rows in runs.groupby(["case", "code", "scheme", "knob", "value"],
                                                                sort=False):
        case = case_named(str(name))
        ok = rows[rows["status"] == "ok"].sort_values("repetition") if "repetition" in rows else rows[
            rows["status"] == "ok"]
        times = ok["time_to_solution"].to_numpy(dtype=float)
        interval = median_interval(times) if times.size else None
        # The energy ratio, where a case records one, is the blow-up check of every configuration.
        measured = (*case.errors, *case.side, *case.floors.values(), *(("energy_ratio",) if "energy_ratio" in rows else ()))
        record: dict[str, Any] = dict(
            case=name, code=code, scheme=scheme, scene=str(rows["scene"].iloc[0]) if "scene" in rows else "", knob=knob, value=str(value),
            h=float(rows["h"].iloc[0]),
            n=int(rows["n"].iloc[0]) if np.isfinite(rows["n"].iloc[0]) else 0,
            runs=len(rows), status="ok" if len(ok) == len(rows) else ",".join(sorted(set(rows["status"]) - {"ok"})),
            time=interval.median if interval else float("nan"), low=interval.low if interval else float("nan"),
            high=interval.high if interval else float("nan"), noisy=interval.noisy if interval else True,
            ns_per_particle_step=float(ok["ns_per_particle_step"].median()) if len(ok) else float("nan"),
            # Whether the repetitions agree; with one run there is nothing to compare (False).
            repeats=_repeats(ok, measured) if len(ok) > 1 else False,
            # Why a run that did not finish stopped, where its row says (a peer's failure).
            reason=next((text for text in rows[rows["status"] != "ok"].get("skip_reason", pd.Series(dtype=object))
                         if isinstance(text, str) and text), ""))
        for column in dict.fromkeys(measured):
            record[column] = float(_numbers(ok, column)[0]) if len(ok) else float("nan")
        record["error"] = abs(record[case.errors[0]])
        records.append(record)
    summary = pd.DataFrame(records)
    if "energy_ratio" in summary:
        gained = summary["energy_ratio"] > ENERGY_GAIN
        summary.loc[gained & (summary["status"] == "ok"), "status"] = "energy_gain"
    summary["pareto"] = False
    for name, rows in summary[summary["status"] == "ok"].groupby("case"):
        case = case_named(str(name))
        errors = np.abs(rows[list(case.errors)].to_numpy(dtype=float))
        summary.loc[rows.index, "pareto"] = pareto_front(rows["time"].to_numpy(), errors)
    return summary


def _series(rows: pd.DataFrame, column: str) -> list[np.ndarray]:
    return [np.atleast_1d(np.asarray(json.loads(text) if isinstance(text, str) else text, dtype=float))
            for text in rows[column]]


def _orders(along_h: pd.DataFrame, runs: pd.DataFrame) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The convergence and halving rows of every (case, scheme) along h: one point per h."""
    convergence, halving = [], []
    first = runs[runs["status"] == "ok"].sort_values("repetition") if "repetition" in runs else runs
    for (name, scheme), rows in along_h.groupby(["case", "scheme"], sort=False):
        case = case_named(str(name))
        rows = rows.sort_values("h", ascending=False)
        measures: list[tuple[str, np.ndarray, np.ndarray, np.ndarray, float]] = []
        for column in case.errors:
            measures.append((column, rows["h"].to_numpy(), np.abs(rows[column].to_numpy(dtype=float)),
                             rows["time"].to_numpy(), float("nan")))
        for column in case.quantities:
            picked = first[(first["case"] == name) & (first["scheme"] == scheme) & (first["knob"] == "h")]
            picked = picked.drop_duplicates("value").sort_values("h", ascending=False)
            # Only the resolutions whose every repetition was ok (a blow-up or an energy gain is
            # no point of the fit), and a series the same length at each (the same experiment rows).
            picked = picked[picked["value"].astype(str).isin(set(rows["value"].astype(str)))]
            if len(picked) < 2 or column not in picked:
                continue
            values = _series(picked, column)
            if len({value.size for value in values}) != 1:
                continue
            distance = np.array([np.sqrt(np.mean((value - values[-1]) ** 2)) for value in values[:-1]])
            times = rows.set_index("value").loc[picked["value"].astype(str), "time"].to_numpy()[:-1]
            measures.append((f"{column} (self)", picked["h"].to_numpy()[:-1], distance, times,
                             richardson_order(picked["h"].to_numpy(), values)))
        for measure, h, error, times, richardson in measures:
            try:
                order = order_fit(h, error)
            except FitError:
                continue
            convergence.append(dict(case=name, scheme=scheme, measure=measure, order=order.order, low=order.low,
                                    high=order.high, resolutions=order.resolutions, h_from=order.h_from,
                                    h_to=order.h_to, richardson=richardson))
            falls = order.excludes_zero and order.low > 0
            cost = None
            if falls:
                try:
                    cost = order_fit(error, times)
                except FitError:
                    cost = None
            halving.append(dict(case=name, scheme=scheme, measure=measure, falls_with_h=falls,
                                halving_factor=2.0 ** -cost.order if cost else float("nan"),
                                low=2.0 ** -cost.high if cost and cost.has_interval else float("nan"),
                                high=2.0 ** -cost.low if cost and cost.has_interval else float("nan")))
    return convergence, halving


def _cheapest(rows: pd.DataFrame, column: str, level: float) -> pd.Series | None:
    under = rows[np.abs(rows[column]) <= level]
    return under.loc[under["time"].idxmin()] if not under.empty else None


def _configuration(row: pd.Series | None) -> str:
    return f"{row['scheme']} {row['knob']}={row['value']}" if row is not None else "none"


def _coarsest(rows: pd.DataFrame, row: pd.Series) -> bool:
    """Whether `row` is the coarsest run along h of its code and scheme."""
    series = rows[(rows["code"] == row["code"]) & (rows["scheme"] == row["scheme"]) & (rows["knob"] == "h")]
    return row["knob"] == "h" and not series.empty and bool(np.isclose(row["h"], series["h"].max()))


def code_comparison(summary: pd.DataFrame) -> tuple[list[dict[str, Any]], pd.DataFrame]:
    """Per case with a peer's rows: per error and level each code's cheapest configuration
    under it and the cheaper code (`ratio`: the other's time over its); and the runs of
    every code along h of the scene and h a peer ran (the same problem and spacing)."""
    versus, equal = [], []
    ok = summary[summary["status"] == "ok"]
    for case in CASES:
        rows = ok[ok["case"] == case.name]
        codes = list(dict.fromkeys(rows["code"]))
        if len(codes) < 2:
            continue
        # The same problem at the same spacing: the peer's scene (its sphbench series') and h.
        along = summary[(summary["case"] == case.name) & (summary["knob"] == "h")]
        peer = along[along["code"] != SPHBENCH]
        same = np.zeros(len(along), dtype=bool)
        for scene, h in zip(peer["scene"], peer["h"]):
            same |= (along["scene"].to_numpy() == scene) & np.isclose(along["h"].to_numpy(), h, rtol=1e-9)
        equal.append(along[same])
        for column in case.errors:
            for level in case.levels:
                best = {code: _cheapest(rows[rows["code"] == code], column, level) for code in codes}
                met = sorted((row["time"], code) for code, row in best.items() if row is not None)
                record: dict[str, Any] = dict(case=case.name, error=column, error_at_most=level,
                                              cheaper=met[0][1] if len(met) > 1 else f"only {met[0][1]}" if met
                                              else "neither",
                                              ratio=met[1][0] / met[0][0] if len(met) > 1 else float("nan"),
                                              # A pick at its series' coarsest run: that code was not tried
                                              # coarser, so the ratio bounds the comparison, one way.
                                              at_coarsest=", ".join(code for code, row in best.items()
                                                                    if row is not None and _coarsest(rows, row)))
                for code, row in best.items():
                    record[f"{code}_configuration"] = _configuration(row)
                    record[f"{code}_seconds"] = row["time"] if row is not None else float("nan")
                    for other in case.errors:
                        record[f"{code}_{other}"] = abs(row[other]) if row is not None else float("nan")
                versus.append(record)
    frame = pd.concat(equal, ignore_index=True).sort_values(["case", "h", "code"], ascending=[True, False, True]) \
        if equal else pd.DataFrame()
    return versus, frame


def accuracy_report(study: Study) -> AccuracyReport:
    runs = study.runs.copy()
    if runs.empty:
        raise StudyError(f"{study.folder}: no runs to report")
    unknown = sorted(set(runs["case"].astype(str)) - set(case.name for case in CASES))
    if unknown:
        raise StudyError(f"{study.folder}: cases {', '.join(unknown)} are not this sphbench's "
                         f"({', '.join(case.name for case in CASES)}): a study from another version?")
    missing = sorted({column for case in CASES if case.name in set(runs["case"]) for column in case.errors}
                     - set(runs.columns))
    if missing:
        raise StudyError(f"{study.folder}: no column {', '.join(missing)}: a study from an older sphbench, "
                         "whose metrics this one does not report (rerun `make accuracy`)")
    summary = _configuration_summary(runs)
    along_h = summary[(summary["knob"] == "h") & (summary["status"] == "ok")]
    convergence, halving = _orders(along_h, runs)
    cheapest = []
    for case in CASES:
        rows = summary[(summary["case"] == case.name) & (summary["status"] == "ok")]
        if rows.empty:
            continue
        for level in case.levels:
            for code, coded in rows.groupby("code", sort=False):
                best = _cheapest(coded, case.errors[0], level)
                cheapest.append(dict(case=case.name, code=code, error=case.errors[0], error_at_most=level,
                                     configuration=_configuration(best),
                                     time=best["time"] if best is not None else float("nan"),
                                     # Every error of the case, so that one met by dissipation shows the other.
                                     **{column: abs(best[column]) if best is not None else float("nan")
                                        for column in case.errors}))
    no_effect = []
    for _, row in summary[summary["knob"].isin(NO_EFFECT_KNOBS)].iterrows():
        base = summary[(summary["case"] == row["case"]) & (summary["scheme"] == row["scheme"]) &
                       (summary["knob"] == "h") & np.isclose(summary["h"], row["h"])]
        if not base.empty:
            no_effect.append(dict(case=row["case"], scheme=row["scheme"], knob=row["knob"], value=row["value"],
                                  error=row["error"], base_error=float(base["error"].iloc[0]),
                                  difference=abs(row["error"] - float(base["error"].iloc[0]))))
    versus, equal = code_comparison(summary)
    return AccuracyReport(summary, pd.DataFrame(convergence), pd.DataFrame(halving), pd.DataFrame(cheapest),
                          pd.DataFrame(no_effect), pd.DataFrame(versus), equal)
