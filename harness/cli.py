"""Command line: `python -m harness SUBCOMMAND ...`.

Exit status: 0 success; 1 the build or a driver run failed, a run went unstable,
or a sweep could not fit a variant (its outputs are still written);
2 bad input to the harness (bad scene, unknown variant, empty h list,
unwritable output, bad option). Every error is one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from harness.build import REPO_ROOT, BuildError, ensure_built
from harness.driver import RunError
from harness.fit import DEFAULT_MIN_N
from harness.run import run_scene, summarise
from harness.sweep import (
    DEFAULT_HS,
    DEFAULT_MAX_STEPS,
    DEFAULT_MIN_STEPS,
    DEFAULT_PAIR_BUDGET,
    DEFAULT_TARGET_SECONDS,
    PRESETS,
    SweepConfig,
    describe_outcome,
    run_n_sweep,
)

BAD_INPUT_EXIT = 2
FAILED_EXIT = 1


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except ValueError as exc:
        # SceneError, ParticleFileError, HarnessInputError, FitError: all bad input.
        return _fail(str(exc), BAD_INPUT_EXIT)
    except (BuildError, RunError) as exc:
        return _fail(str(exc), FAILED_EXIT)
    except KeyboardInterrupt:
        return _fail("interrupted", FAILED_EXIT)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (argparse's wrapped usage text is not)."""

    def error(self, message: str) -> NoReturn:
        self.exit(BAD_INPUT_EXIT, f"harness: error: {self.prog}: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="python -m harness", description="sphbench harness")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run one scene and store run.json + final.npy")
    run.add_argument("scene", type=Path, help="scene file (TOML)")
    run.add_argument("--variant", default="naive", help="variant name (default: naive)")
    run.add_argument("--steps", type=int, help="number of steps (default: the scene's run length)")
    run.add_argument("--threads", type=int, default=1, help="threads (default: 1)")
    run.add_argument("--out-dir", type=Path, help="folder for run.json and final.npy "
                     "(default: results/runs/<scene>-<variant>-<UTC time>)")
    run.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                     help="where results/runs/ lives (default: the repository's results/)")
    _add_driver_options(run)
    run.set_defaults(handler=_run_command)

    sweep = commands.add_parser("sweep-n", help="time per step vs n over several h, fit the log-log slope")
    sweep.add_argument("--variants", type=_names, default=(),
                       help="comma list (default: every registered variant)")
    sweep.add_argument("--scene", type=Path, default=REPO_ROOT / "scenes" / "dam_break.toml",
                       help="scene to sweep (default: scenes/dam_break.toml)")
    sweep.add_argument("--preset", choices=sorted(PRESETS), default="quick",
                       help="sweep size: " + "; ".join(f"{name}: {p.description}" for name, p in PRESETS.items())
                       + " (default: quick)")
    sweep.add_argument("--h", dest="hs", type=_floats,
                       help=f"comma list of h (default: the preset's; quick: {','.join(map(str, DEFAULT_HS))})")
    sweep.add_argument("--repetitions", type=int,
                       help="fresh processes per point (default: the preset's; quick: 3)")
    sweep.add_argument("--name", default="n_sweep", help="output name (default: n_sweep)")
    sweep.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                       help="for <name>.csv and <name>_fit.json (default: results/)")
    sweep.add_argument("--reports-dir", type=Path, default=REPO_ROOT / "reports",
                       help="for <name>.png (default: reports/)")
    sweep.add_argument("--threads", type=int, default=1, help="threads per run (default: 1)")
    sweep.add_argument("--pair-budget", type=float, default=DEFAULT_PAIR_BUDGET,
                       help="steps of a variant's first (smallest) point = clamp(budget / n^2); later points "
                       f"are predicted from the earlier ones (default: {DEFAULT_PAIR_BUDGET:g})")
    sweep.add_argument("--point-budget", type=float,
                       help="skip a point whose predicted timed seconds exceed this, and the larger points "
                       "of that variant (default: the preset's; quick: 12)")
    sweep.add_argument("--target-seconds", type=float, default=DEFAULT_TARGET_SECONDS,
                       help=f"timed seconds each run aims at (default: {DEFAULT_TARGET_SECONDS:g})")
    sweep.add_argument("--min-steps", type=int, default=DEFAULT_MIN_STEPS,
                       help=f"lower clamp on steps (default: {DEFAULT_MIN_STEPS})")
    sweep.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS,
                       help=f"upper clamp on steps (default: {DEFAULT_MAX_STEPS})")
    sweep.add_argument("--steps", type=int, help="fixed steps for every point (overrides the budget)")
    sweep.add_argument("--min-n", type=float, default=DEFAULT_MIN_N,
                       help=f"fit only n >= this (default: {DEFAULT_MIN_N})")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_driver_options(sweep)
    sweep.set_defaults(handler=_sweep_command)
    return parser


def _add_driver_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--precision", choices=("float", "double"), default="float",
                        help="which build to run (default: float)")
    parser.add_argument("--binary", type=Path,
                        help="driver to run, skipping `make` (default: build, then bin/sph or bin/sph-double)")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds per driver run (default: 3600)")


def _run_command(args: argparse.Namespace) -> int:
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
    preset = PRESETS[args.preset]
    config = SweepConfig(
        scene_path=args.scene,
        binary=_binary(args),
        results_dir=args.results_dir,
        reports_dir=args.reports_dir,
        variants=args.variants,
        hs=preset.hs if args.hs is None else args.hs,
        repetitions=preset.repetitions if args.repetitions is None else args.repetitions,
        point_budget=preset.point_budget if args.point_budget is None else args.point_budget,
        target_seconds=args.target_seconds,
        name=args.name,
        threads=args.threads,
        pair_budget=args.pair_budget,
        min_steps=args.min_steps,
        max_steps=args.max_steps,
        steps=args.steps,
        min_n=args.min_n,
        timeout=args.timeout,
    )
    outcome = run_n_sweep(config, progress=not args.no_progress)
    print(describe_outcome(outcome))
    print(f"wrote {config.csv_path}, {config.fit_path}, {config.plot_path}")
    if outcome.fit_errors:
        # The outputs are written either way; a sweep without its slope has still failed.
        return _fail(f"no fit for {', '.join(outcome.fit_errors)}: see {config.fit_path}", FAILED_EXIT)
    return 0


def _binary(args: argparse.Namespace) -> Path:
    if args.binary is not None:
        return args.binary
    return ensure_built(REPO_ROOT)[args.precision]


def _names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma list of numbers: {text!r}") from None


def _fail(message: str, status: int) -> int:
    # One line: multi-line messages (make's output) are joined so callers can grep.
    print("harness: error: " + " | ".join(line for line in message.splitlines() if line.strip()), file=sys.stderr)
    return status
