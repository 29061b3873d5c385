"""The study kinds, each registered once (STUDY_KINDS): its meta.json kind, its command and
options (a config dataclass, harness/options.py), the build it runs, its runner, its terminal
summary, the report's option for it, and whether `sphbench resume` can finish it.

The command line (harness/cli.py) makes one subcommand per kind and one `report` option per
reported kind from this list; `fit` and `resume` look a study's kind up in it; `report` and
`baseline` discover the studies of every reported kind through it. A new study kind is one
module under harness/studies/ and one row here (docs/adding-a-study.md).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.analysis.cases import CASES as ACCURACY_CASES
from harness.analysis.comparison import Comparison, compare_sides, compare_variants
from harness.analysis.fit import fit_variants
from harness.analysis.load import load_note, under_load
from harness.analysis.peer_report import peer_summary
from harness.analysis.ladder import ladder_report
from harness.analysis.skin import skin_report
from harness.analysis.summaries import bench_report, effect_report, n_sweep_report, ranking, thread_report
from harness.errors import check_timeout
from harness.report.comparison import named_points, plot_comparison, print_table, write_markdown
from harness.report.document import (ACCURACY_SECTION, BENCH_SECTION, EFFECT_SECTION, LADDER_SECTION, N_SWEEP_SECTION,
                                     PEER_SECTION, SKIN_SECTION, THREAD_SECTION, ReportSection)
from harness.studies.ab import AbConfig, run_ab
from harness.studies.accuracy import ACCURACY_PRESETS, AccuracyConfig, run_accuracy_study
from harness.studies.bench import BenchConfig, run_bench_study
from harness.studies.effects import EFFECT_PRESETS, EffectSweepConfig, run_effect_sweep
from harness.studies.ladder import LADDER_PRESETS, LadderConfig, run_ladder
from harness.studies.skin import SKIN_PRESETS, SkinSweepConfig, run_skin_sweep
from harness.studies.peers import PEERS_PRESETS, PeersConfig, run_peers_study
from harness.studies.stress import StressConfig, outcome_table, run_stress_study
from harness.studies.sweep import PRESETS, SweepConfig, SweepOutcome, describe_outcome, run_n_sweep
from harness.studies.threads import THREAD_PRESETS, ThreadSweepConfig, run_thread_sweep
from harness.study import TIMED_COLUMNS, Study, StudyError, load_study, study_status


@dataclass(frozen=True)
class Outcome:
    """How a study's command ended: its folder, and why it failed (None: it did not)."""

    folder: Path
    interrupted: bool = False
    failure: str | None = None
    files: tuple[str, ...] = ("runs.csv", "meta.json")  # what it wrote in its folder


@dataclass(frozen=True)
class StudyKind:
    kind: str                 # meta.json's "kind"
    command: str              # the subcommand that runs it
    help: str
    config: type              # its options (harness/options.py)
    run: Callable[[Any, bool, Study | None], Outcome]   # (config, progress, the study to resume or None)
    summarise: Callable[[Study], None]                  # its terminal summary, at its end and for `fit`
    presets: Mapping[str, Any] | None = None
    builds: str = "driver"    # "driver": --precision/--binary; "both": both precisions; "none": its own
    report_option: str | None = None  # `report --OPTION FOLDER`; None: the report has no section for it
    report: ReportSection | None = None  # its section of the report (harness/report/document.py)
    resumable: bool = False   # `sphbench resume` finishes an interrupted one
    positional: tuple[str, str] | None = None  # (field, help) of a trailing argument list
    columns: tuple[str, ...] = TIMED_COLUMNS    # what its runs.csv must have
    timed: bool = True        # its times are findings, so how busy the machine was is said with them


def _ended(result: tuple[Path, Any, bool]) -> Outcome:
    """A timed study's (folder, rows, interrupted) as its outcome: failed where no run succeeded."""
    folder, _, interrupted = result
    failure = None if not load_study(folder).ok_runs.empty else f"no successful runs: see {folder}/runs.csv"
    return Outcome(folder, interrupted, failure)


def _run_sweep(config: SweepConfig, progress: bool, resume: Study | None) -> Outcome:
    outcome = run_n_sweep(config, progress, resume)
    failure = f"no fit for {', '.join(outcome.fit_errors)}: see {outcome.folder}/meta.json" \
        if outcome.fit_errors else None
    return Outcome(outcome.folder, outcome.interrupted, failure)


def _summarise_sweep(study: Study) -> None:
    fits, errors = fit_variants(study.runs, study.number("min_n", 0))
    text = describe_outcome(SweepOutcome(study.folder, study.runs, fits, errors))
    if text:
        print(text)
    if study.ok_runs.empty:
        return
    summary = n_sweep_report(study).summary
    if not summary.empty:
        print("ns per particle-step (median of the repetitions; * the fastest at each n):")
        print(_ranked(ranking(summary)))


def _ranked(table: Any) -> str:
    """The ranking (a row per n, a column per variant, `fastest`) with the fastest starred."""
    variants = [column for column in table.columns if column not in ("n", "fastest")]
    shown = table[["n"]].astype(int).astype(str)
    for variant in variants:
        shown[variant] = [("" if value != value else f"{value:.4g}" + ("*" if best == variant else ""))
                          for value, best in zip(table[variant], table["fastest"])]
    return shown.to_string(index=False)


def _run_threads(config: ThreadSweepConfig, progress: bool, resume: Study | None) -> Outcome:
    return _ended(run_thread_sweep(config, progress, resume))


def _summarise_threads(study: Study) -> None:
    if study.ok_runs.empty:
        return
    result = thread_report(study)
    print(result.summary[["variant", "threads", "median", "speedup_vs_best_serial", "speedup_vs_own",
                          "efficiency_vs_own", "karp_flatt", "oversubscribed"]].to_string(index=False))
    for variant, fit in result.amdahl.items():
        print(f"{variant}: Amdahl serial fraction {fit.serial_fraction:.3f} [{fit.ci_low:.3f}, {fit.ci_high:.3f}]")


def _run_effects(config: EffectSweepConfig, progress: bool, resume: Study | None) -> Outcome:
    return _ended(run_effect_sweep(config, progress, resume))


def _summarise_effects(study: Study) -> None:
    if study.ok_runs.empty:
        return
    print(effect_report(study).summary[["scheme", "variant", "effect_set", "ns_per_particle_step", "share_of_all",
                                        "candidates_per_step"]].to_string(index=False))


def _run_skin(config: SkinSweepConfig, progress: bool, resume: Study | None) -> Outcome:
    return _ended_developed(run_skin_sweep(config, progress, resume))


def _summarise_skin(study: Study) -> None:
    if study.ok_runs.empty:
        return
    result = skin_report(study)
    print(result.summary[["scheme", "variant", "skin", "median", "slowdown", "rebuild_interval",
                          "checked_per_real", "prepare_share"]].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    default = "" if result.driver_default is None else f"; the driver's default: {result.driver_default:g}"
    print(f"skin chosen: {result.choice:g} (at most {result.worst_slowdown:.3f}x each scheme's fastest skin){default}")


def _ended_developed(result: tuple[Path, Any, bool]) -> Outcome:
    """_ended, naming the developed states (harness/studies/developed.py) among its files."""
    outcome = _ended(result)
    developed = tuple(sorted(path.name for path in outcome.folder.glob("*-developed.npy")))
    return Outcome(outcome.folder, outcome.interrupted, outcome.failure, ("runs.csv", "meta.json", *developed))


def _run_ladder(config: LadderConfig, progress: bool, resume: Study | None) -> Outcome:
    return _ended_developed(run_ladder(config, progress, resume))


def _summarise_ladder(study: Study) -> None:
    if study.ok_runs.empty:
        return
    summary = ladder_report(study).summary
    base = study.meta.get("settings", {}).get("base_variant")
    columns = ["scheme", "variant", "threads", "median", "ns_per_real_interaction", "checked_per_real",
               "builds_per_step", "speedup_vs_own", *(["vs_base"] if base is not None else [])]
    print(summary[columns].rename(columns={"vs_base": f"vs {base}"})
          .to_string(index=False, float_format=lambda value: f"{value:.4g}"))
    if base is not None:
        # The verdict of each variant against the base, paired by repetition: the one command
        # that answers "is my variant better?" (docs/adding-a-variant.md, "Measure it").
        for variant in dict.fromkeys(summary["variant"]):
            if variant != base:
                print_table(compare_variants(study, base, str(variant)))


def _run_accuracy(config: AccuracyConfig, progress: bool, resume: Study | None) -> Outcome:
    check_timeout(config.timeout)
    folder, _, interrupted = run_accuracy_study(config, progress)
    return Outcome(folder, interrupted)


def _summarise_accuracy(study: Study) -> None:
    rows = study.runs
    errors = dict.fromkeys(column for case in ACCURACY_CASES for column in case.errors)
    columns = [column for column in ("case", "code", "knob", "value", "scheme", "n", "status", "time_to_solution",
                                     *errors) if column in rows]
    keys = [key for key in ("case", "code", "knob", "value", "scheme") if key in rows]
    if not rows.empty:
        print(rows[columns].groupby(keys, sort=False, dropna=False)
              .median(numeric_only=True).to_string(float_format=lambda value: f"{value:.4g}"))


def _run_stress(config: StressConfig, progress: bool, resume: Study | None) -> Outcome:
    check_timeout(config.timeout)
    folder, rows, interrupted = run_stress_study(config, progress)
    mismatches = int((~rows["matches"].astype(bool)).sum()) if not rows.empty else 0
    return Outcome(folder, interrupted, f"{mismatches} stress outcomes not as expected (see {folder}/runs.csv)"
                   if mismatches else None)


def _summarise_stress(study: Study) -> None:
    rows = study.runs
    if not rows.empty:
        print(outcome_table(rows).to_string(index=False))
    mismatches = int((~rows["matches"].astype(bool)).sum()) if not rows.empty else 0
    print(f"{len(rows)} runs, {mismatches} not as expected")


def _run_peers(config: PeersConfig, progress: bool, resume: Study | None) -> Outcome:
    return _ended(run_peers_study(config, progress))


def _summarise_peers(study: Study) -> None:
    if not study.ok_runs.empty:
        print(peer_summary(study.runs).to_string(index=False, float_format=lambda value: f"{value:.4g}"))


def _run_bench(config: BenchConfig, progress: bool, resume: Study | None) -> Outcome:
    return Outcome(run_bench_study(config), files=("bench.json", "runs.csv", "meta.json"))


def _summarise_bench(study: Study) -> None:
    print(bench_report(study).fits.to_string(index=False))


def _run_ab(config: AbConfig, progress: bool, resume: Study | None) -> Outcome:
    folder, interrupted = run_ab(config, progress, resume)
    comparison = write_ab(folder)
    if comparison.points.empty:
        return Outcome(folder, interrupted, f"no point ran on both builds: see {folder}/runs.csv")
    slower = comparison.regressions
    caveat = "; measured under load, so not a finding: rerun on a quiet machine (--wait-quiet)" \
        if under_load(load_study(folder).runs) else ""
    return Outcome(folder, interrupted, f"{len(slower)} of {len(comparison.points)} points significantly slower at "
                   f"head beyond {comparison.threshold:.0%}: {named_points(slower, comparison.points)} (see "
                   f"{folder}/AB.md){caveat}"
                   if not slower.empty else None, ("runs.csv", "meta.json", "AB.md", "ab.png"))


def write_ab(folder: Path) -> Comparison:
    """An A/B study's comparison, and beside its runs (an A/B run is its own report) AB.md and
    ab.png where it has a point both builds ran."""
    comparison = compare_sides(load_study(folder))
    if not comparison.points.empty:
        plot_comparison(comparison, folder / "ab.png")
        write_markdown(comparison, folder / "AB.md", "ab.png")
    return comparison


def _summarise_ab(study: Study) -> None:
    print_table(compare_sides(study))


STUDY_KINDS: tuple[StudyKind, ...] = (
    StudyKind("n_sweep", "sweep-n", "time per step vs n over several h; a study folder in results/",
              SweepConfig, _run_sweep, _summarise_sweep, PRESETS, report_option="--n-sweep", resumable=True,
              report=N_SWEEP_SECTION),
    StudyKind("thread_sweep", "sweep-threads", "time per step vs threads at one n; a study folder",
              ThreadSweepConfig, _run_threads, _summarise_threads, THREAD_PRESETS, report_option="--thread-sweep",
              resumable=True, report=THREAD_SECTION),
    StudyKind("effect_sweep", "sweep-effects", "time per step of every effect subset, both schemes; a study folder",
              EffectSweepConfig, _run_effects, _summarise_effects, EFFECT_PRESETS, report_option="--effects",
              resumable=True, report=EFFECT_SECTION),
    StudyKind("ladder", "sweep-ladder", "every O(n) variant on both dam breaks at one n, from a developed flow, on "
              "1 and 2 threads, interleaved in one study: the optimisation ladder; a study folder", LadderConfig,
              _run_ladder, _summarise_ladder, LADDER_PRESETS, report_option="--ladder", report=LADDER_SECTION),
    StudyKind("skin_sweep", "sweep-skin", "time, rebuild interval and checked pairs against the Verlet skin, "
              "both schemes, from a developed dam break; a study folder", SkinSweepConfig, _run_skin,
              _summarise_skin, SKIN_PRESETS, report_option="--skin", report=SKIN_SECTION),
    StudyKind("accuracy", "accuracy", "error and time to solution of every case and knob; a study folder in "
              "results/", AccuracyConfig, _run_accuracy, _summarise_accuracy, ACCURACY_PRESETS, builds="both",
              report_option="--accuracy", report=ACCURACY_SECTION),
    StudyKind("stress", "stress", "the stress suite: hard cases on every variant, scheme and build, each with its "
              "expected outcome; a study folder in results/", StressConfig, _run_stress, _summarise_stress,
              builds="both", columns=("case", "variant", "scheme", "outcome", "matches"), timed=False),
    StudyKind("peers", "peers", "sphbench's wcsph dam break beside PySPH's dam_break_2d at the same n and "
              "neighbours; a study folder in results/ (make peers)", PeersConfig, _run_peers, _summarise_peers,
              PEERS_PRESETS, report_option="--peers", report=PEER_SECTION),
    StudyKind("bench", "bench", "run the Google Benchmark kernel benchmarks into results/bench-<time>/",
              BenchConfig, _run_bench, _summarise_bench, builds="none", report_option="--bench", report=BENCH_SECTION,
              positional=("flags", "after --: flags for the benchmark binary (e.g. --benchmark_filter=..., "
                                   "--benchmark_repetitions=5)")),
    StudyKind("ab", "ab", "two commits (or builds) of the driver on the same points, interleaved process by process "
              "in one study, then compared (make compare BASE=<rev>); exit 1 on a significant slowdown",
              AbConfig, _run_ab, _summarise_ab, builds="none", resumable=True),
)
BY_KIND = {kind.kind: kind for kind in STUDY_KINDS}


def kind_of(study: Study) -> StudyKind:
    """The registered kind of a study; StudyError for a kind this version does not know, or a
    runs.csv without its kind's columns."""
    if study.kind not in BY_KIND:
        raise StudyError(f"{study.folder}: its kind {study.kind!r} is none of {', '.join(BY_KIND)}")
    kind = BY_KIND[study.kind]
    missing = [column for column in kind.columns if column not in study.runs.columns]
    if missing:
        raise StudyError(f"{study.folder}: runs.csv lacks the column(s) {', '.join(missing)}")
    return kind


def load_any(folder: Path) -> Study:
    """A study of any registered kind, checked against its kind's columns."""
    study = load_study(folder, required=())
    kind_of(study)
    return study


def machine_line(study: Study) -> str:
    """The machine, and, for a timed study, how busy it was while the study ran (the report's
    own sentence); a study whose times are no finding (stress: outcomes, with wall times only
    to find hangs) says so instead."""
    machine = f"machine: {(study.meta.get('machine') or {}).get('cpu_model')}."
    if not kind_of(study).timed:
        return f"{machine} Not a timing study: its findings are outcomes, not times."
    return f"{machine} {load_note(study.runs)}"


def print_end(study: Study, stream: Any = sys.stdout) -> None:
    """A study's terminal summary when it ends (and for `fit`): its own table, the machine's
    state, and what went wrong with it, if anything (with the `resume` that finishes it)."""
    kind = kind_of(study)
    kind.summarise(study)
    print(machine_line(study), file=stream)
    status = study_status(study.meta, len(study.runs))
    if status:
        finish = f"; `sphbench resume {study.folder}` finishes it" if kind.resumable and \
            not study.meta.get("complete") else ""
        print(f"study {status}{finish}", file=stream)

# The report's sections, each declared in its kind's row above.
REPORT_SECTIONS: tuple[ReportSection, ...] = tuple(kind.report for kind in STUDY_KINDS if kind.report is not None)
