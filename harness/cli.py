"""Command line: `sphbench SUBCOMMAND ...` (the console script pyproject.toml installs), or `python -m harness SUBCOMMAND ...`.

Subcommands: run, sweep-n, sweep-threads, sweep-effects, accuracy, peers, animate, check, fit, bench, report.
Exit status: 0 success; 1 the build or a driver run failed, a run went unstable,
a sweep could not fit a variant or was interrupted (its outputs are still
written), or `check` found a variant outside the tolerances; 2 bad input to the
harness (bad scene, unknown variant, empty h list, unwritable output, corrupt
results folder, bad option). Every error is one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from harness.accuracy_study import ACCURACY_PRESETS, PYSPH_MODES, AccuracyConfig, run_accuracy_study
from harness.cases import CASE_NAMES as ACCURACY_CASES
from harness.cases import CASES as ACCURACY_CASE_LIST
from harness.analysis import ThreadReport, bench_report, effect_report, thread_report
from harness.animate import COLOURS, animate
from harness.bench import BenchError, run_bench
from harness.build import REPO_ROOT, BuildError, ensure_built
from harness.check import check_scene
from harness.driver import Driver, RunError
from harness.effects import DEFAULT_SCENES, EFFECT_PRESETS, EffectSweepConfig, run_effect_sweep
from harness.errors import HarnessInputError, check_timeout
from harness.fit import DEFAULT_MIN_N, fit_variants
from harness.peer_report import peer_summary
from harness.peers import DEFAULT_PYTHON, PEERS_PRESETS, PYSPH_WARMUP, PeersConfig, run_peers_study
from harness.peers import DEFAULT_TARGET_SECONDS as PEERS_TARGET_SECONDS
from harness.provenance import physical_cores
from harness.report import check_readme, write_readme_summary, write_report
from harness.roofline import RooflineModel, RooflineModelError
from harness.run import run_scene, summarise
from harness.runner import (
    DEFAULT_MAX_STEPS,
    DEFAULT_MIN_STEPS,
    DEFAULT_TARGET_SECONDS,
    DEFAULT_TIMEOUT,
    DEFAULT_WARMUP,
)
from harness.stress import CASE_NAMES, LONG_SCENE_STEPS, PRECISIONS, StressConfig, outcome_table, run_stress_study
from harness.study import find_studies, latest_study, load_study, require_kind
from harness.sweep import DEFAULT_HS, DEFAULT_PAIR_BUDGET, PRESETS, SweepConfig, SweepOutcome, describe_outcome, run_n_sweep
from harness.threads import THREAD_PRESETS, ThreadSweepConfig, default_thread_counts, run_thread_sweep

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

    sweep = commands.add_parser("sweep-n", help="time per step vs n over several h; a study folder in results/")
    sweep.add_argument("--preset", choices=sorted(PRESETS), default="quick",
                       help="sweep size: " + "; ".join(f"{name}: {p.description}" for name, p in PRESETS.items())
                       + " (default: quick)")
    sweep.add_argument("--h", dest="hs", type=_floats,
                       help=f"comma list of h (default: the preset's; quick: {','.join(map(str, DEFAULT_HS))})")
    sweep.add_argument("--n", dest="ns", type=_floats,
                       help="comma list of target particle counts instead of --h (h is chosen to give about n)")
    sweep.add_argument("--threads", type=int, default=1, help="threads per run (default: 1)")
    sweep.add_argument("--point-budget", type=float,
                       help="skip a point whose predicted timed seconds exceed this, and the larger points "
                       "of that variant (default: the preset's; quick: 6)")
    sweep.add_argument("--pair-budget", type=float, default=DEFAULT_PAIR_BUDGET,
                       help="steps of a variant's first (smallest) point = clamp(budget / n^2); later points "
                       f"are predicted from the earlier ones (default: {DEFAULT_PAIR_BUDGET:g})")
    sweep.add_argument("--min-steps", type=int, default=DEFAULT_MIN_STEPS,
                       help=f"lower clamp on steps (default: {DEFAULT_MIN_STEPS})")
    sweep.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS,
                       help=f"upper clamp on steps (default: {DEFAULT_MAX_STEPS})")
    sweep.add_argument("--min-n", type=float, default=DEFAULT_MIN_N,
                       help=f"fit only n >= this (default: {DEFAULT_MIN_N})")
    _add_study_options(sweep, "n_sweep", variants="every registered variant",
                       steps="fixed timed steps for every point (default: from the schedule)")
    sweep.set_defaults(handler=_sweep_command)

    threads = commands.add_parser("sweep-threads", help="time per step vs threads at one n; a study folder")
    threads.add_argument("--preset", choices=sorted(THREAD_PRESETS), default="quick",
                         help="; ".join(f"{name}: {p.description}" for name, p in THREAD_PRESETS.items())
                         + " (default: quick)")
    threads.add_argument("--h", type=float, help="h of the scene (default: the preset's)")
    threads.add_argument("--threads", dest="thread_counts", type=_ints,
                         help="comma list of thread counts, including 1 (default: 1, 2, 3, the cores, powers "
                         "of two up to twice the cores)")
    _add_study_options(threads, "threads", variants="every O(n) variant, by the registry's cost_exponent",
                       steps="timed steps per run (default: from a pilot run per variant)")
    threads.set_defaults(handler=_threads_command)

    effects = commands.add_parser("sweep-effects", help="time per step of every effect subset, both schemes; "
                                  "a study folder")
    effects.add_argument("--preset", choices=sorted(EFFECT_PRESETS), default="quick",
                         help="; ".join(f"{name}: {p.description}" for name, p in EFFECT_PRESETS.items())
                         + " (default: quick)")
    effects.add_argument("--scenes", type=_paths, default=DEFAULT_SCENES,
                         help="comma list of scene files, one per scheme (default: scenes/dam_break.toml,"
                         "scenes/dam_break_wcsph.toml)")
    effects.add_argument("--spacing", type=float,
                         help="fill spacing h/spacing_factor, the same n in every scheme (default: the preset's)")
    _add_study_options(effects, "effects", variants="every O(n) variant, by the registry's cost_exponent",
                       steps="timed steps per run (default: from a pilot run per scheme and variant)", scene=False)
    effects.set_defaults(handler=_effects_command)

    accuracy = commands.add_parser("accuracy", help="error and time to solution of every case and knob; "
                                   "a study folder in results/")
    accuracy.add_argument("--preset", choices=sorted(ACCURACY_PRESETS), default="quick",
                          help="; ".join(f"{name}: {p.description}" for name, p in ACCURACY_PRESETS.items())
                          + " (default: quick)")
    accuracy.add_argument("--cases", type=_names, default=ACCURACY_CASES,
                          help=f"comma list of cases (default: all of {', '.join(ACCURACY_CASES)})")
    accuracy.add_argument("--repetitions", type=int, help="fresh processes per configuration (default: the preset's)")
    accuracy.add_argument("--pysph", choices=PYSPH_MODES, default="auto",
                          help="run PySPH's own applications beside the cases that have them: auto (when --python "
                          "imports PySPH, `make peers`), yes (fail without it) or no (never); default: auto")
    accuracy.add_argument("--python", type=Path, default=DEFAULT_PYTHON,
                          help="interpreter that imports PySPH (default: .venv/bin/python)")
    _add_study_output_options(accuracy, "accuracy")
    accuracy.set_defaults(handler=_accuracy_command)

    stress = commands.add_parser("stress", help="the stress suite: hard cases on every variant, scheme and build, "
                                 "each with its expected outcome; a study folder in results/")
    stress.add_argument("--form", choices=("short", "long"), default="short",
                        help="short: each case a few steps (as make test runs it); long (make stress): 50x the "
                        f"steps, every shipped scene for {LONG_SCENE_STEPS} steps and a few steps at n = 3e6 with "
                        "peak memory (default: short)")
    stress.add_argument("--cases", type=_names, default=CASE_NAMES,
                        help=f"comma list (default: all of {', '.join(CASE_NAMES)})")
    stress.add_argument("--variants", type=_names, default=(), help="comma list (default: every registered variant)")
    stress.add_argument("--precisions", type=_names, default=PRECISIONS, help="comma list (default: float,double)")
    _add_study_output_options(stress, "stress")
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
    peers.add_argument("--preset", choices=sorted(PEERS_PRESETS), default="quick",
                       help="; ".join(f"{name}: {p.description}" for name, p in PEERS_PRESETS.items())
                       + " (default: quick)")
    peers.add_argument("--dx", dest="dxs", type=_floats, help="comma list of PySPH particle spacings (its --dx; "
                       "sphbench runs at dx/4 in its unit box) (default: the preset's)")
    peers.add_argument("--threads", dest="thread_counts", type=_ints, default=(1, 2),
                       help="comma list of thread counts (default: 1,2)")
    peers.add_argument("--repetitions", type=int, help="fresh processes per point and code (default: the preset's)")
    peers.add_argument("--variant", help="sphbench variant (default: gather if the driver has it, else parallel3)")
    peers.add_argument("--python", type=Path, default=DEFAULT_PYTHON,
                       help="interpreter that imports PySPH (default: .venv/bin/python, where make peers installs it)")
    peers.add_argument("--pysph-steps", type=int, help="PySPH's timed steps per run (default: the preset's)")
    peers.add_argument("--pysph-warmup", type=int, default=PYSPH_WARMUP,
                       help=f"PySPH's untimed steps before the timed ones (default: {PYSPH_WARMUP})")
    peers.add_argument("--steps", type=int, help="sphbench's timed steps per run (default: from a pilot run per "
                       "resolution, aiming at --target-seconds)")
    peers.add_argument("--target-seconds", type=float, default=PEERS_TARGET_SECONDS,
                       help=f"timed seconds each sphbench run aims at (default: {PEERS_TARGET_SECONDS:g})")
    peers.add_argument("--warmup", type=int, default=DEFAULT_WARMUP,
                       help=f"sphbench's untimed steps before the timed ones (default: {DEFAULT_WARMUP})")
    peers.add_argument("--scene", type=Path, default=REPO_ROOT / "scenes" / "dam_break_wcsph.toml",
                       help="sphbench's scene, given PySPH's geometry (default: scenes/dam_break_wcsph.toml)")
    peers.add_argument("--name", default="peers", help="study name: results/<name>-<UTC time>/ (default: peers)")
    peers.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                       help="parent of the study folder (default: results/)")
    peers.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_driver_options(peers)
    peers.set_defaults(handler=_peers_command)

    check = commands.add_parser("check", help="every variant vs the double-precision oracle on a scene")
    check.add_argument("scene", type=Path, help="scene file (TOML)")
    check.add_argument("--variants", type=_names, default=(), help="comma list (default: all)")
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


def _add_study_options(parser: argparse.ArgumentParser, name: str, variants: str, steps: str,
                       scene: bool = True) -> None:
    """The options every sweep shares (StudyOptions, harness/runner.py), progress and the driver;
    `variants` and `steps` say what the study does without them; `scene` adds --scene."""
    parser.add_argument("--variants", type=_names, default=(), help=f"comma list (default: {variants})")
    parser.add_argument("--repetitions", type=int,
                        help="fresh processes per point (default: the preset's; quick: 5, the fewest that give "
                        "a median interval)")
    parser.add_argument("--steps", type=int, help=steps)
    parser.add_argument("--target-seconds", type=float, default=DEFAULT_TARGET_SECONDS,
                        help=f"timed seconds each run aims at (default: {DEFAULT_TARGET_SECONDS:g})")
    if scene:
        parser.add_argument("--scene", type=Path, default=REPO_ROOT / "scenes" / "dam_break.toml",
                            help="scene (default: scenes/dam_break.toml)")
    parser.add_argument("--name", default=name, help=f"study name: results/<name>-<UTC time>/ (default: {name})")
    parser.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                        help="parent of the study folder (default: results/)")
    parser.add_argument("--warmup", type=int, default=DEFAULT_WARMUP,
                        help=f"untimed steps before the timed ones (default: {DEFAULT_WARMUP})")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_driver_options(parser)


def _add_study_output_options(parser: argparse.ArgumentParser, name: str) -> None:
    """--name, --results-dir, --timeout and --no-progress of a study that builds its own drivers."""
    parser.add_argument("--name", default=name, help="study name: results/<name>-<UTC time>/")
    parser.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                        help="parent of the study folder (default: results/)")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT,
                        help=f"seconds per driver run (default: {DEFAULT_TIMEOUT:g})")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_driver_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--precision", choices=("float", "double"), default="float",
                        help="which build to run (default: float)")
    parser.add_argument("--binary", type=Path,
                        help="driver to run, skipping `make` (default: build, then bin/sph or bin/sph-double)")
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


def _study_options(args: argparse.Namespace, preset_repetitions: int) -> dict[str, Any]:
    """The StudyOptions every sweep takes, from the options _add_study_options adds."""
    return dict(
        scene_path=getattr(args, "scene", None),
        binary=_binary(args),
        results_dir=args.results_dir,
        variants=args.variants,
        repetitions=preset_repetitions if args.repetitions is None else args.repetitions,
        steps=args.steps,
        target_seconds=args.target_seconds,
        warmup=args.warmup,
        name=args.name,
        timeout=args.timeout,
    )


def _sweep_command(args: argparse.Namespace) -> int:
    preset = PRESETS[args.preset]
    config = SweepConfig(
        **_study_options(args, preset.repetitions),
        hs=preset.hs if args.hs is None else args.hs,
        ns=args.ns or (),
        point_budget=preset.point_budget if args.point_budget is None else args.point_budget,
        threads=args.threads,
        pair_budget=args.pair_budget,
        min_steps=args.min_steps,
        max_steps=args.max_steps,
        min_n=args.min_n,
    )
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
    preset = THREAD_PRESETS[args.preset]
    config = ThreadSweepConfig(
        **_study_options(args, preset.repetitions),
        h=preset.h if args.h is None else args.h,
        thread_counts=default_thread_counts(physical_cores()) if args.thread_counts is None else args.thread_counts,
    )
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
    preset = EFFECT_PRESETS[args.preset]
    config = EffectSweepConfig(**_study_options(args, preset.repetitions), scene_paths=args.scenes,
                               spacing=preset.spacing if args.spacing is None else args.spacing)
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
    check_timeout(args.timeout)
    config = AccuracyConfig(binaries=ensure_built(REPO_ROOT), results_dir=args.results_dir, preset=args.preset,
                            cases=args.cases, repetitions=args.repetitions, name=args.name, timeout=args.timeout,
                            pysph=args.pysph, python=args.python)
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
    check_timeout(args.timeout)
    config = StressConfig(binaries=ensure_built(REPO_ROOT), results_dir=args.results_dir, form=args.form,
                          cases=args.cases, variants=args.variants, precisions=args.precisions, name=args.name,
                          timeout=args.timeout)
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
    preset = PEERS_PRESETS[args.preset]
    config = PeersConfig(
        scene_path=args.scene, binary=_binary(args), results_dir=args.results_dir, name=args.name,
        repetitions=preset.repetitions if args.repetitions is None else args.repetitions, steps=args.steps,
        target_seconds=args.target_seconds, warmup=args.warmup, timeout=args.timeout, python=args.python,
        dxs=preset.dxs if args.dxs is None else args.dxs, thread_counts=args.thread_counts, variant=args.variant,
        pysph_steps=preset.pysph_steps if args.pysph_steps is None else args.pysph_steps,
        pysph_warmup=args.pysph_warmup)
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


def _paths(text: str) -> tuple[Path, ...]:
    return tuple(Path(item.strip()) for item in text.split(",") if item.strip())


def _names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def _ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma list of whole numbers: {text!r}") from None


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma list of numbers: {text!r}") from None


def _fail(message: str, status: int) -> int:
    # One line: multi-line messages (make's output) are joined so callers can grep.
    print("harness: error: " + " | ".join(line for line in message.splitlines() if line.strip()), file=sys.stderr)
    return status
