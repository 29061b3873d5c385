"""`python -m harness report`: regenerate reports/ from results alone.

Reads the newest n-sweep and thread-sweep study under results/ (or the
folders given), recomputes every statistic from runs.csv, and writes
n_sweep.png, threads.png, phases.png and REPORT.md. Nothing is rerun.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.errors import HarnessInputError
from harness.files import check_writable_dir, write_text_atomically
from harness.fit import DEFAULT_MIN_N, AmdahlFit, FitError, SlopeFit, amdahl_fit, karp_flatt, loglog_slope
from harness.plot import plot_bench, plot_n_sweep, plot_phases, plot_threads
from harness.stats import MIN_REPETITIONS_FOR_INTERVAL, median_interval
from harness.study import Study, StudyError, latest_study, load_study, require_kind
from harness.sweep import fit_variants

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
    outcome = fit_variants(study.folder, study.runs, min_n)
    fits, errors = outcome.fits, outcome.fit_errors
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


def write_report(n_study: Study | None, thread_study: Study | None, reports_dir: Path,
                 bench_study: Study | None = None) -> list[Path]:
    """Write the plots and REPORT.md; returns the files written."""
    if n_study is None and thread_study is None and bench_study is None:
        raise HarnessInputError("no study to report: run `make sweep` (or name results folders)")
    try:
        check_writable_dir(Path(reports_dir))
    except OSError as exc:
        raise HarnessInputError(f"cannot write to {reports_dir}: {exc.strerror or exc}") from exc
    written: list[Path] = []
    sections = [f"# sphbench report\n\nRegenerated by `make report` from the results alone; nothing is rerun.\n"]
    # Every statistic first, so that a study that cannot be reported leaves no file half-updated.
    n_result = n_sweep_report(n_study) if n_study is not None else None
    thread_result = thread_report(thread_study) if thread_study is not None else None
    bench_result = bench_report(bench_study) if bench_study is not None else None
    if n_study is not None:
        ok = n_study.ok_runs
        path = Path(reports_dir) / "n_sweep.png"
        plot_n_sweep(ok, n_result.fits, path, title=f"{_scene(n_study)}: time per step vs n")
        written.append(path)
        if n_result.common_n is not None:
            phases = n_result.summary[n_result.summary["n"] == n_result.common_n]
            path = Path(reports_dir) / "phases.png"
            plot_phases(phases.reset_index(drop=True), n_result.common_n, path)
            written.append(path)
    if thread_study is not None:
        path = Path(reports_dir) / "threads.png"
        plot_threads(thread_result.summary, thread_result.amdahl, thread_result.cores, path)
        written.append(path)
    if bench_study is not None:
        path = Path(reports_dir) / "bench.png"
        plot_bench(bench_result.summary, path)
        written.append(path)
    study_for_machine = n_study or thread_study or bench_study
    sections.append(machine_section(study_for_machine))
    if n_study is not None:
        sections.append(n_sweep_section(n_study, n_result))
    if thread_study is not None:
        sections.append(thread_section(thread_study, thread_result))
    if bench_study is not None:
        sections.append(bench_section(bench_study, bench_result, n_result))
    report = Path(reports_dir) / "REPORT.md"
    write_text_atomically(report, "\n".join(sections))
    written.append(report)
    return written


def find_studies(results_dir: Path, n_folder: Path | None, thread_folder: Path | None) -> tuple[Study | None, Study | None]:
    n_study = load_study(n_folder) if n_folder else latest_study(results_dir, "n_sweep")
    thread_study = load_study(thread_folder) if thread_folder else latest_study(results_dir, "thread_sweep")
    return require_kind(n_study, "n_sweep"), require_kind(thread_study, "thread_sweep")


def _scene(study: Study) -> str:
    scenes = study.runs["scene"].dropna().unique() if "scene" in study.runs else []
    return ", ".join(map(str, scenes)) or "scene"


def _table(frame: pd.DataFrame) -> str:
    """A pandas frame as a Markdown table (no extra dependency)."""
    header = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "|".join("---:" if pd.api.types.is_numeric_dtype(frame[c]) else "---" for c in frame.columns) + "|"
    lines = [header, rule]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(value) for value in row) + " |")
    return "\n".join(lines)


def _cell(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else ""
    if isinstance(value, (float, np.floating)):
        return "" if not np.isfinite(value) else f"{value:.4g}"
    return str(value)


def machine_section(study: Study) -> str:
    meta, machine = study.meta, study.meta.get("machine", {})
    build = meta.get("build") or {}
    caches = ", ".join(f"L{c.get('level')} {c.get('type')} {c.get('size')}" for c in machine.get("caches", []))
    libraries = ", ".join(f"{k} {v}" for k, v in (machine.get("libraries") or {}).items())
    rows = [
        ("CPU", machine.get("cpu_model")), ("cores / logical CPUs", f"{machine.get('cores')} / {machine.get('logical_cpus')}"),
        ("caches", caches or "unknown"), ("memory", f"{(machine.get('memory_bytes') or 0) / 2**30:.1f} GiB"),
        ("governor", machine.get("governor") or "not readable"), ("kernel", machine.get("kernel")),
        ("compiler", build.get("compiler")), ("flags", build.get("flags")),
        ("Python and libraries", f"{machine.get('python')}; {libraries}"),
        ("git commit", f"{meta.get('git_commit')} (dirty: {meta.get('git_dirty')})"),
        ("date", meta.get("created")),
    ]
    lines = ["## Machine\n", "| | |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines) + "\n"


def _repetition_note(summary: pd.DataFrame) -> str:
    fewest = int(summary["samples"].min()) if not summary.empty else 0
    if fewest >= MIN_REPETITIONS_FOR_INTERVAL:
        coverage = summary["coverage"].min()
        return (f"Medians of {fewest} or more repetitions in fresh processes; intervals are distribution-free "
                f"order-statistics intervals of the median with coverage at least {coverage:.1%}.")
    return (f"WARNING: some points have only {fewest} repetitions (fewer than {MIN_REPETITIONS_FOR_INTERVAL}): "
            "their intervals are [min, max] with the low coverage stated per point, or none.")


def n_sweep_section(study: Study, result: NSweepReport) -> str:
    lines = [f"## Time per step against n ({_scene(study)})\n",
             f"Study `{study.folder.name}`; {_repetition_note(result.summary)} "
             f"A point is flagged noisy when its interval is wider than 10% of its median.\n",
             "![n sweep](n_sweep.png)\n",
             f"### Log-log slopes (Theil-Sen over n >= {result.min_n:g}, 95% interval)\n"]
    fits = pd.DataFrame([dict(variant=v, slope=f.slope, low=f.ci_low, high=f.ci_high, points=f.points,
                              n_from=int(f.n_min), n_to=int(f.n_max)) for v, f in result.fits.items()])
    lines.append(_table(fits) if not fits.empty else "No variant could be fitted.")
    for variant, error in result.fit_errors.items():
        lines.append(f"\n- {variant}: not fitted: {error}")
    if result.common_n is not None:
        at = result.summary[result.summary["n"] == result.common_n].copy()
        base = at.loc[at["median"].idxmax()]
        at["speedup_vs_slowest"] = base["median"] / at["median"]
        lines += [f"\n### Figure of merit at the largest common n = {result.common_n}\n",
                  f"Base case: `{base['variant']}` takes {base['median']:.4g} s per step "
                  f"(interval [{base['low']:.4g}, {base['high']:.4g}]).\n",
                  _table(at[["variant", "ns_per_particle_step", "median", "low", "high", "samples", "noisy",
                             "speedup_vs_slowest"]].rename(columns={"median": "seconds_per_step"})),
                  "\n### Where the time goes at n = {}\n".format(result.common_n),
                  "![phases](phases.png)\n",
                  _table(at[["variant", *PHASES]].assign(**{p: at[p] / at[list(PHASES)].sum(axis=1) for p in PHASES})
                         .rename(columns={p: f"{p} share" for p in PHASES}))]
    largest = result.summary.sort_values("n").groupby("variant").tail(1)
    lines += ["\n### Every variant at its largest n\n",
              _table(largest[["variant", "n", "ns_per_particle_step", "median", "low", "high", "samples", "noisy"]]
                     .rename(columns={"median": "seconds_per_step"}))]
    if not result.skipped.empty:
        skipped = result.skipped.groupby("variant")["n"].min()
        lines.append("\nSkipped (over the point budget), from n = : " +
                     ", ".join(f"{v} {int(n)}" for v, n in skipped.items()))
    noisy = result.summary[result.summary["noisy"]]
    lines.append(f"\nNoisy points: {len(noisy)} of {len(result.summary)}.\n")
    return "\n".join(lines)


def thread_section(study: Study, result: ThreadReport) -> str:
    n = int(result.summary["n"].iloc[0])
    lines = [f"## Threads ({_scene(study)}, n = {n})\n",
             f"Study `{study.folder.name}`; {_repetition_note(result.summary)} Threads are pinned "
             f"(OMP_PROC_BIND=close, OMP_PLACES=cores); {result.cores} physical cores, so more threads "
             "are oversubscribed. Speedup is given against the best serial variant at one thread "
             f"(`{result.best_serial}`) and against the variant's own one-thread run; Karp-Flatt is "
             "computed from the latter. The ideal line in the plot is the upper bound.\n",
             "![threads](threads.png)\n"]
    columns = ["variant", "threads", "median", "low", "high", "speedup_vs_best_serial", "speedup_vs_own",
               "efficiency_vs_best_serial", "efficiency_vs_own", "karp_flatt", "oversubscribed", "noisy"]
    lines.append(_table(result.summary[columns].rename(columns={"median": "seconds_per_step"})))
    if result.amdahl:
        lines.append("\n### Amdahl fits (thread counts up to the core count; bootstrap 95% interval)\n")
        fits = pd.DataFrame([dict(variant=v, serial_fraction=f.serial_fraction, low=f.ci_low, high=f.ci_high,
                                  max_speedup=(1 / f.serial_fraction if f.serial_fraction > 0 else float("inf")),
                                  runs=f.points) for v, f in result.amdahl.items()])
        lines.append(_table(fits))
    for variant, error in result.amdahl_errors.items():
        lines.append(f"\n- {variant}: no Amdahl fit: {error}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class BenchReport:
    summary: pd.DataFrame
    fits: pd.DataFrame


def bench_report(study: Study) -> BenchReport:
    """Per (kernel, variant, scene, n, threads): medians with intervals; per family: a Theil-Sen slope."""
    ok = study.ok_runs
    if ok.empty or "kernel" not in ok.columns:
        raise StudyError(f"{study.folder}: no successful benchmark runs to report")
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


def bench_section(study: Study, result: BenchReport, n_result: NSweepReport | None) -> str:
    summary = result.summary
    meta = study.meta
    lines = ["## Kernel microbenchmarks (Google Benchmark)\n",
             f"Study `{study.folder.name}`; Google Benchmark {meta.get('library_version')} "
             f"(version from {meta.get('library_version_source')}), flags `{' '.join(meta.get('settings', {}).get('flags', []))}`. "
             "Times are real time per kernel call; intervals as above, over the library's repetitions. "
             "A candidate is a pair whose distance was computed, an interaction a pair term evaluated; "
             "`sort` includes the rebin that must follow it.\n",
             "![kernels](bench.png)\n"]
    if summary.empty:
        return "\n".join(lines + ["No successful benchmark runs."])
    dam_break = summary[summary["scene"] == "dam_break"]
    target = dam_break.loc[(dam_break["n"] - 1e5).abs().idxmin(), "n"] if not dam_break.empty else 0
    at = dam_break[dam_break["n"] == target]
    if not at.empty:
        table = at.pivot_table(index=["variant", "threads"], columns="kernel",
                               values=["ns_per_particle", "ns_per_candidate", "ns_per_interaction"], aggfunc="first")
        rows = []
        for (variant, threads), values in table.iterrows():
            row = dict(variant=variant, threads=threads)
            for kernel in ("density", "accel"):
                for metric in ("ns_per_particle", "ns_per_candidate", "ns_per_interaction"):
                    row[f"{kernel} {metric.replace('ns_per_', 'ns/')}"] = values.get((metric, kernel), float("nan"))
            rows.append(row)
        lines += [f"### Density and acceleration at n = {int(target)} (dam break)\n", _table(pd.DataFrame(rows))]
        if n_result is not None:
            whole = n_result.summary.assign(distance=(n_result.summary["n"] - target).abs())
            nearest = whole[whole["distance"] == whole["distance"].min()]
            if not nearest.empty:
                lines += [f"\nWhole-run figures of the n sweep at its nearest n = {int(nearest['n'].iloc[0])} "
                          "(ns per particle-step, all phases):\n",
                          _table(nearest[["variant", "ns_per_particle_step"]])]
    if not result.fits.empty:
        lines += ["\n### Slopes of time per call against n (Theil-Sen, 95% interval; the library's BigO beside, "
                  "which fits no intercept)\n", _table(result.fits)]
    return "\n".join(lines) + "\n"
