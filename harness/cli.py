"""Command line: `sphbench SUBCOMMAND ...` (the console script pyproject.toml installs), or `python -m harness SUBCOMMAND ...`.

Subcommands: run, sweep-n, sweep-threads, sweep-effects, accuracy, peers, stress, animate, compare, check, fit,
bench, report.
Exit status: 0 success; 1 the build or a driver run failed, a run went unstable,
a sweep could not fit a variant or was interrupted (its outputs are still
written), or `check` found a variant outside the tolerances; 2 bad input to the
harness (bad scene, unknown variant, empty h list, unwritable output, corrupt
results folder, bad option). Every error is one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from harness.studies.accuracy import ACCURACY_PRESETS, AccuracyConfig, run_accuracy_study
from harness.analysis.summaries import ThreadReport, bench_report, effect_report, thread_report
from harness.studies.animate import COLOURS, animate
from harness.studies.bench import BenchError, run_bench
from harness.build import REPO_ROOT, BuildError, ensure_built
from harness.analysis.cases import CASES as ACCURACY_CASE_LIST
from harness.analysis.comparison import DEFAULT_THRESHOLD, compare_studies
from harness.studies.check import check_scene
from harness.driver import Driver, RunError
from harness.studies.effects import EFFECT_PRESETS, EffectSweepConfig, run_effect_sweep
from harness.errors import HarnessInputError, check_timeout
from harness.analysis.fit import DEFAULT_MIN_N, fit_variants
from harness.options import add_options, config_from, names
from harness.analysis.peer_report import peer_summary
from harness.studies.peers import PEERS_PRESETS, PeersConfig, run_peers_study
from harness.files import check_writable_dir
from harness.report.comparison import plot_comparison, print_table, write_markdown
from harness.report.document import check_readme, write_readme_summary, write_report
from harness.analysis.roofline import RooflineModel, RooflineModelError
from harness.studies.run import run_scene, summarise
from harness.studies.runner import DEFAULT_TIMEOUT
from harness.studies.stress import StressConfig, outcome_table, run_stress_study
from harness.study import find_studies, latest_study, load_study, require_kind
from harness.studies.sweep import PRESETS, SweepConfig, SweepOutcome, describe_outcome, run_n_sweep
from harness.studies.threads import THREAD_PRESETS, ThreadSweepConfig, run_thread_sweep

BAD_INPUT_EXIT = 2
FAILED_EXIT = 1


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except HarnessInputError as exc:
        # SceneError, ParticleFileError, StudyError, FitError: the user's input; anything
        # else that escapes is a bug and keeps its traceback.
        return _fail(str(exc), BAD_INPUT_EXIT)
    except (BuildError, RunError, BenchError) as exc:
        return _fail(str(exc), FAILED_EXIT)
    except KeyboardInterrupt:
        return _fail("interrupted", FAILED_EXIT)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (argparse's wrapped usage text is not)."""

    def error(self, message: str) -> NoReturn:
        self.exit(BAD_INPUT_EXIT, f"harness: error: {self.prog}: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="sphbench", description="sphbench: performance studies of 2D SPH variants")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run one scene and store run.json + final.npy")
    run.add_argument("scene", type=Path, help="scene file (TOML)")
    run.add_argument("--variant", help="variant name (default: the driver's, see bin/sph --help)")
    run.add_argument("--steps", type=int, help="number of steps (default: the scene's run length)")
    run.add_argument("--threads", type=int, default=1, help="threads (default: 1)")
    run.add_argument("--out-dir", type=Path, help="folder for run.json and final.npy "
                     "(default: results/runs/<scene>-<variant>-<UTC time>)")
    run.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                     help="where results/runs/ lives (default: the repository's results/)")
    _add_driver_options(run)
    run.set_defaults(handler=_run_command)

    # The studies: each option is a field of the study's config (harness/options.py).
    sweep = commands.add_parser("sweep-n", help="time per step vs n over several h; a study folder in results/")
    _add_study(sweep, SweepConfig, PRESETS, driver=True)
    sweep.set_defaults(handler=_sweep_command)

    threads = commands.add_parser("sweep-threads", help="time per step vs threads at one n; a study folder")
    _add_study(threads, ThreadSweepConfig, THREAD_PRESETS, driver=True)
    threads.set_defaults(handler=_threads_command)

    effects = commands.add_parser("sweep-effects", help="time per step of every effect subset, both schemes; "
                                  "a study folder")
    _add_study(effects, EffectSweepConfig, EFFECT_PRESETS, driver=True)
    effects.set_defaults(handler=_effects_command)

    accuracy = commands.add_parser("accuracy", help="error and time to solution of every case and knob; "
                                   "a study folder in results/")
    _add_study(accuracy, AccuracyConfig, ACCURACY_PRESETS)
    accuracy.set_defaults(handler=_accuracy_command)

    stress = commands.add_parser("stress", help="the stress suite: hard cases on every variant, scheme and build, "
                                 "each with its expected outcome; a study folder in results/")
    _add_study(stress, StressConfig)
    stress.set_defaults(handler=_stress_command)

    film = commands.add_parser("animate", help="a film (MP4 with ffmpeg, else GIF) of a scene's run or a frames file")
    film.add_argument("source", type=Path, help="scene file (.toml, run first) or frames file (.npy)")
    film.add_argument("--out", type=Path, help="film path (default: the source's name in the working folder, .mp4 or .gif)")
    film.add_argument("--colour", choices=COLOURS, default="speed", help="what colours the particles (default: speed)")
    film.add_argument("--fps", type=int, default=20, help="frames per second (default: 20)")
    film.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_driver_options(film)
    film.set_defaults(handler=_animate_command)

    peers = commands.add_parser("peers", help="sphbench's wcsph dam break beside PySPH's dam_break_2d at the same "
                                "n and neighbours; a study folder in results/ (make peers)")
    _add_study(peers, PeersConfig, PEERS_PRESETS, driver=True)
    peers.set_defaults(handler=_peers_command)

    compare = commands.add_parser("compare", help="study B against study A, point by point: the ratio, its interval, "
                                  "a verdict; exit 1 on a significant slowdown beyond the threshold")
    compare.add_argument("a", type=Path, help="study folder A, the baseline")
    compare.add_argument("b", type=Path, help="study folder B")
    compare.add_argument("--threshold", type=_fraction, default=DEFAULT_THRESHOLD,
                         help=f"change that counts, as 5%% or 0.05 (default: {DEFAULT_THRESHOLD:.0%})")
    compare.add_argument("--reports-dir", type=Path, default=REPO_ROOT / "reports",
                         help="where compare.png and COMPARE.md go (default: reports/)")
    compare.set_defaults(handler=_compare_command)

    check = commands.add_parser("check", help="every variant vs the double-precision oracle on a scene")
    check.add_argument("scene", type=Path, help="scene file (TOML)")
    check.add_argument("--variants", type=names, default=(), help="comma list (default: all)")
    check.add_argument("--steps", type=int, default=50, help="steps of the short run (default: 50)")
    check.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT,
                       help=f"seconds per driver run (default: {DEFAULT_TIMEOUT:g})")
    check.set_defaults(handler=_check_command)

    fit = commands.add_parser("fit", help="print the fits of a results folder")
    fit.add_argument("folder", type=Path, help="a study folder results/<name>-<time>/")
    fit.add_argument("--min-n", type=float, help="fit only n >= this (default: the study's)")
    fit.set_defaults(handler=_fit_command)

    bench = commands.add_parser("bench", help="run the Google Benchmark kernel benchmarks into results/bench-<time>/")
    bench.add_argument("--binary", type=Path, default=REPO_ROOT / "bin" / "sph-bench",
                       help="benchmark binary (default: bin/sph-bench; `make bin/sph-bench` builds it)")
    bench.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                       help="parent of the study folder (default: results/)")
    bench.add_argument("flags", nargs="*", help="after --: flags for the benchmark binary "
                       "(e.g. --benchmark_filter=..., --benchmark_repetitions=5)")
    bench.set_defaults(handler=_bench_command)

    report = commands.add_parser("report", help="regenerate reports/ from results (no reruns)")
    report.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                        help="where to find the newest studies (default: results/)")
    report.add_argument("--n-sweep", type=Path, help="n-sweep study folder (default: the newest)")
    report.add_argument("--thread-sweep", type=Path, help="thread-sweep study folder (default: the newest)")
    report.add_argument("--bench", type=Path, help="benchmark study folder (default: the newest)")
    report.add_argument("--effects", type=Path, help="effect-sweep study folder (default: the newest)")
    report.add_argument("--accuracy", type=Path, help="accuracy study folder (default: the newest)")
    report.add_argument("--peers", type=Path, help="peers study folder (default: the newest)")
    report.add_argument("--reports-dir", type=Path, default=REPO_ROOT / "reports",
                        help="output folder (default: reports/)")
    report.add_argument("--readme", type=Path, help="also rewrite this README's accuracy summary block from the "
                        "accuracy study (make report: README.md)")
    report.set_defaults(handler=_report_command)
    return parser


def _add_study(parser: argparse.ArgumentParser, config_type: type, presets: Mapping[str, Any] | None = None,
               driver: bool = False) -> None:
    """A study's options (its config's fields), progress, and with `driver` the build it runs."""
    add_options(parser, config_type, presets)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    if driver:
        _add_build_options(parser)


def _add_build_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--precision", choices=("float", "double"), default="float",
                        help="which build to run (default: float)")
    parser.add_argument("--binary", type=Path,
                        help="driver to run, skipping `make` (default: build, then bin/sph or bin/sph-double)")


def _add_driver_options(parser: argparse.ArgumentParser) -> None:
    _add_build_options(parser)
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT,
                        help=f"seconds per driver run (default: {DEFAULT_TIMEOUT:g})")


def _run_command(args: argparse.Namespace) -> int:
    check_timeout(args.timeout)
    record = run_scene(
        args.scene,
        _binary(args),
        variant=args.variant,
        steps=args.steps,
        threads=args.threads,
        out_dir=args.out_dir,
        results_dir=args.results_dir,
        timeout=args.timeout,
    )
    print(summarise(record))
    if not record.ok:
        result = record.record["result"]
        return _fail(
            f"run unstable: status {result.get('status')} at step {result.get('failed_step')}, "
            f"particle {result.get('failed_particle')} (run.json kept in {record.directory})",
            FAILED_EXIT,
        )
    return 0


def _sweep_command(args: argparse.Namespace) -> int:
    config = config_from(args, SweepConfig, PRESETS, binary=_binary(args))
    outcome = run_n_sweep(config, progress=not args.no_progress)
    print(describe_outcome(outcome))
    print(f"wrote {outcome.folder}/runs.csv and meta.json")
    if outcome.interrupted:
        return _fail("interrupted", FAILED_EXIT)
    if outcome.fit_errors:
        # The results are written either way; a sweep without its slope has still failed.
        return _fail(f"no fit for {', '.join(outcome.fit_errors)}: see {outcome.folder}/meta.json", FAILED_EXIT)
    return 0


def _threads_command(args: argparse.Namespace) -> int:
    config = config_from(args, ThreadSweepConfig, THREAD_PRESETS, binary=_binary(args))
    folder, _, interrupted = run_thread_sweep(config, progress=not args.no_progress)
    study = load_study(folder)
    if study.ok_runs.empty:
        return _fail(f"no successful runs: see {folder}/runs.csv", FAILED_EXIT)
    _print_threads(thread_report(study), ["variant", "threads", "median", "speedup_vs_best_serial", "speedup_vs_own",
                                          "efficiency_vs_own", "karp_flatt", "oversubscribed"])
    print(f"wrote {folder}/runs.csv and meta.json")
    return _fail("interrupted", FAILED_EXIT) if interrupted else 0


def _print_threads(result: ThreadReport, columns: list[str]) -> None:
    print(result.summary[columns].to_string(index=False))
    for variant, fit in result.amdahl.items():
        print(f"{variant}: Amdahl serial fraction {fit.serial_fraction:.3f} [{fit.ci_low:.3f}, {fit.ci_high:.3f}]")


def _effects_command(args: argparse.Namespace) -> int:
    config = config_from(args, EffectSweepConfig, EFFECT_PRESETS, binary=_binary(args))
    folder, _, interrupted = run_effect_sweep(config, progress=not args.no_progress)
    study = load_study(folder)
    if study.ok_runs.empty:
        return _fail(f"no successful runs: see {folder}/runs.csv", FAILED_EXIT)
    summary = effect_report(study).summary
    print(summary[["scheme", "variant", "effect_set", "ns_per_particle_step", "share_of_all",
                   "candidates_per_step"]].to_string(index=False))
    print(f"wrote {folder}/runs.csv and meta.json")
    return _fail("interrupted", FAILED_EXIT) if interrupted else 0


def _accuracy_command(args: argparse.Namespace) -> int:
    config = config_from(args, AccuracyConfig, ACCURACY_PRESETS, binaries=ensure_built(REPO_ROOT))
    check_timeout(config.timeout)
    folder, rows, interrupted = run_accuracy_study(config, progress=not args.no_progress)
    errors = dict.fromkeys(column for case in ACCURACY_CASE_LIST for column in case.errors)
    columns = [c for c in ("case", "code", "knob", "value", "scheme", "n", "status", "time_to_solution", *errors)
               if c in rows]
    if not rows.empty:
        print(rows[columns].groupby(["case", "code", "knob", "value", "scheme"], sort=False).median(numeric_only=True)
              .to_string(float_format=lambda value: f"{value:.4g}"))
    print(f"wrote {folder}/runs.csv and meta.json")
    return _fail("interrupted", FAILED_EXIT) if interrupted else 0


def _stress_command(args: argparse.Namespace) -> int:
    config = config_from(args, StressConfig, binaries=ensure_built(REPO_ROOT))
    check_timeout(config.timeout)
    folder, rows, interrupted = run_stress_study(config, progress=not args.no_progress)
    if not rows.empty:
        print(outcome_table(rows).to_string(index=False))
    mismatches = int((~rows["matches"].astype(bool)).sum()) if not rows.empty else 0
    print(f"wrote {folder}/runs.csv and meta.json; {len(rows)} runs, {mismatches} not as expected")
    if interrupted:
        return _fail("interrupted", FAILED_EXIT)
    return _fail(f"{mismatches} stress outcomes not as expected (see {folder}/runs.csv)", FAILED_EXIT) \
        if mismatches else 0


def _peers_command(args: argparse.Namespace) -> int:
    config = config_from(args, PeersConfig, PEERS_PRESETS, binary=_binary(args))
    folder, _, interrupted = run_peers_study(config, progress=not args.no_progress)
    study = load_study(folder)
    if study.ok_runs.empty:
        return _fail(f"no successful runs: see {folder}/runs.csv", FAILED_EXIT)
    print(peer_summary(study.runs).to_string(index=False, float_format=lambda value: f"{value:.4g}"))
    print(f"wrote {folder}/runs.csv and meta.json")
    return _fail("interrupted", FAILED_EXIT) if interrupted else 0


def _animate_command(args: argparse.Namespace) -> int:
    check_timeout(args.timeout)
    path = animate(args.source, args.out, args.colour, Driver.load(_binary(args)), args.fps,
                   progress=not args.no_progress, timeout=args.timeout)
    print(f"wrote {path}")
    return 0


def _fraction(text: str) -> float:
    """'5%' or '0.05': a fraction in [0, 1)."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a fraction or a percentage: {text!r}") from None
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"must be in [0%, 100%), got {text!r}")
    return value


def _compare_command(args: argparse.Namespace) -> int:
    a, b = load_study(args.a), load_study(args.b)
    comparison = compare_studies(a, b, args.threshold)
    if comparison.points.empty:
        raise HarnessInputError(f"{a.folder.name} and {b.folder.name} share no point with ok runs (a point is a "
                                "scene, variant, scheme, effects, n, threads and precision both ran)")
    try:
        check_writable_dir(Path(args.reports_dir))
    except OSError as exc:
        raise HarnessInputError(f"cannot write to {args.reports_dir}: {exc.strerror or exc}") from exc
    plot = Path(args.reports_dir) / "compare.png"
    plot_comparison(comparison, plot)
    write_markdown(comparison, Path(args.reports_dir) / "COMPARE.md", plot.name)
    print_table(comparison)
    print(f"wrote {plot} and {Path(args.reports_dir) / 'COMPARE.md'}")
    slower = comparison.regressions
    if not slower.empty:
        return _fail(f"{len(slower)} of {len(comparison.points)} points significantly slower beyond "
                     f"{args.threshold:.0%}", FAILED_EXIT)
    return 0


def _check_command(args: argparse.Namespace) -> int:
    table = check_scene(args.scene, ensure_built(REPO_ROOT), args.variants, args.steps, args.timeout)
    print(table.to_string(index=False, float_format=lambda value: f"{value:.3g}"))
    return 0 if table["forces_within_tolerance"].all() else FAILED_EXIT


def _fit_command(args: argparse.Namespace) -> int:
    study = load_study(args.folder)
    if study.kind == "n_sweep":
        min_n = args.min_n if args.min_n is not None else study.meta.get("settings", {}).get("min_n", DEFAULT_MIN_N)
        fits, errors = fit_variants(study.runs, float(min_n))
        print(describe_outcome(SweepOutcome(study.folder, study.runs, fits, errors)))
        return 0
    if study.kind == "bench":
        print(bench_report(study).fits.to_string(index=False))
        return 0
    if study.kind == "effect_sweep":
        print(effect_report(study).summary.to_string(index=False))
        return 0
    if study.kind == "peers":
        print(peer_summary(study.runs).to_string(index=False))
        return 0
    _print_threads(thread_report(study), ["variant", "threads", "median", "speedup_vs_own", "karp_flatt"])
    return 0


def _bench_command(args: argparse.Namespace) -> int:
    folder = run_bench(args.binary, args.results_dir, list(args.flags))
    print(f"wrote {folder}/bench.json, runs.csv and meta.json")
    return 0


def _report_command(args: argparse.Namespace) -> int:
    n_study, thread_study, bench_study, effect_study, accuracy_study = find_studies(
        args.results_dir, args.n_sweep, args.thread_sweep, args.bench, args.effects, args.accuracy)
    peer_study = require_kind(load_study(args.peers) if args.peers else latest_study(args.results_dir, "peers"), "peers")
    if args.readme is not None and accuracy_study is not None:
        check_readme(args.readme)  # before anything is written: a README without the block is bad input
    for path in write_report(n_study, thread_study, args.reports_dir, bench_study, effect_study, accuracy_study,
                             peer_study=peer_study, roofline_model=_roofline_model()):
        print(f"wrote {path}")
    if args.readme is not None and accuracy_study is not None:
        print(f"wrote {write_readme_summary(args.readme, accuracy_study)}")
    elif args.readme is not None:
        print(f"{args.readme}: its accuracy summary left as it is (no accuracy study; `make accuracy` makes one)")
    return 0


def _roofline_model() -> RooflineModel | None:
    """The driver's description of its variants and builds, for the roofline's points; None
    (the report says so) when the driver cannot be built here."""
    try:
        drivers = {precision: Driver.load(path) for precision, path in ensure_built(REPO_ROOT).items()}
        first = next(iter(drivers.values()))
        return RooflineModel.from_driver(first.flags, {precision: driver.registry for precision, driver in drivers.items()})
    except (BuildError, RunError, RooflineModelError) as exc:
        print(f"harness: warning: no roofline points: {exc}", file=sys.stderr)
        return None


def _binary(args: argparse.Namespace) -> Path:
    if args.binary is not None:
        return args.binary
    return ensure_built(REPO_ROOT)[args.precision]


def _fail(message: str, status: int) -> int:
    # One line: multi-line messages (make's output) are joined so callers can grep.
    print("harness: error: " + " | ".join(line for line in message.splitlines() if line.strip()), file=sys.stderr)
    return status
