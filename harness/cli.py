"""Command line: `sphbench SUBCOMMAND ...` (the console script pyproject.toml installs), or `python -m harness SUBCOMMAND ...`.

Subcommands: run; one per study kind (harness/kinds.py: sweep-n, sweep-threads, sweep-effects,
accuracy, stress, peers, bench, ab); animate, compare, check, fit, resume, baseline, report.
Exit status: 0 success; 1 the build or a driver run failed, a run went unstable,
a sweep could not fit a variant or was interrupted (its outputs are still
written), `check` found a variant outside the tolerances, or `compare`/`ab` found a
significant slowdown; 2 bad input to the
harness (bad scene, unknown variant, empty h list, unwritable output, corrupt
results folder, bad option). Every error is one line on stderr.
"""

from __future__ import annotations

import argparse
import errno
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from harness.analysis.comparison import DEFAULT_THRESHOLD, Comparison, compare_studies, compare_variants
from harness.analysis.load import load_check
from harness.analysis.roofline import RooflineModel, RooflineModelError
from harness.build import REPO_ROOT, BuildError, ensure_built
from harness.driver import Driver, RunError
from harness.errors import DISK_ERRORS, HarnessInputError, WriteError, check_timeout
from harness.files import prepare_folder, remove_empty, written_together
from harness.kinds import REPORT_SECTIONS, STUDY_KINDS, Outcome, StudyKind, kind_of, load_any, print_end
from harness.options import add_options, config_from, config_from_settings, fraction, names
from harness.provenance import cpu_model
from harness.report.comparison import plot_comparison, print_table, write_markdown
from harness.report.document import check_readme, write_report
from harness.studies.animate import COLOURS, animate
from harness.studies.bench import BenchError
from harness.studies.check import check_scene
from harness.studies.run import run_scene, summarise
from harness.studies.runner import DEFAULT_TIMEOUT
from harness.study import (Study, StudyError, load_for_resume, load_study, read_baseline, report_studies, study_status,
                           succeeded, write_baseline)

BAD_INPUT_EXIT = 2
FAILED_EXIT = 1
# A full or failing disk (errors.DISK_ERRORS) where a write did not go through harness/files.py's
# helper (a library's own file) is one line, exit 1, like a WriteError; so is a read-only one
# found only then. Any other OSError is a bug.
UNWRITABLE = DISK_ERRORS | {errno.EROFS}


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.handler(args)
    except HarnessInputError as exc:
        # SceneError, ParticleFileError, StudyError, FitError: the user's input; anything
        # else that escapes is a bug and keeps its traceback.
        return _fail(str(exc), BAD_INPUT_EXIT)
    except (BuildError, RunError, BenchError, WriteError) as exc:
        return _fail(str(exc), FAILED_EXIT)
    except OSError as exc:
        if exc.errno not in UNWRITABLE:
            raise
        return _fail(f"cannot write {exc.filename or 'a file'}: {exc.strerror or exc}", FAILED_EXIT)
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

    # The studies, one subcommand per registered kind (harness/kinds.py): each option is a field
    # of the kind's config (harness/options.py).
    for kind in STUDY_KINDS:
        _add_study(commands.add_parser(kind.command, help=kind.help), kind)

    film = commands.add_parser("animate", help="a film (MP4 with ffmpeg, else GIF) of a scene's run or a frames file")
    film.add_argument("source", type=Path, help="scene file (.toml, run first) or frames file (.npy)")
    film.add_argument("--out", type=Path, help="film path (default: the source's name in the working folder, .mp4 or .gif)")
    film.add_argument("--colour", choices=COLOURS, default="speed", help="what colours the particles (default: speed)")
    film.add_argument("--fps", type=int, default=20, help="frames per second (default: 20)")
    film.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_driver_options(film)
    film.set_defaults(handler=_animate_command)

    compare = commands.add_parser("compare", help="study B against study A, or variant B against variant A of one "
                                  "study (--variants), point by point: the ratio, its interval, a verdict; exit 1 "
                                  "on a significant slowdown beyond the threshold")
    compare.add_argument("a", type=Path, help="study folder A, the baseline (with --variants: the one study)")
    compare.add_argument("b", type=Path, nargs="?", default=None, help="study folder B (none with --variants)")
    compare.add_argument("--variants", type=names, default=(),
                         help="A,B: two variants of study a, paired by point and repetition (default: two studies)")
    compare.add_argument("--threshold", type=fraction, default=DEFAULT_THRESHOLD,
                         help=f"change that counts, as 5%% or 0.05 (default: {DEFAULT_THRESHOLD:.0%}%)")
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

    fit = commands.add_parser("fit", help="print a study's summary again (the fits of an n sweep, the speed-ups of a "
                              "thread sweep, ...) from its results folder")
    fit.add_argument("folder", type=Path, help="a study folder results/<name>-<time>/")
    fit.set_defaults(handler=_fit_command)

    resume = commands.add_parser("resume", help="finish an interrupted study: only its missing points and "
                                 "repetitions run, appended to its runs.csv (each row names its session)")
    resume.add_argument("folder", type=Path, help="the interrupted study's folder")
    resume.add_argument("--binary", type=Path, help="driver to run (default: built as the study's runs were)")
    resume.add_argument("--no-progress", action="store_true", help="no progress bar")
    resume.set_defaults(handler=_resume_command)

    baseline = commands.add_parser("baseline", help="pin the studies the report uses (results/baseline.toml), or "
                                   "show which it uses")
    baseline.add_argument("action", choices=("set", "unset", "show"), nargs="?", default="show",
                          help="set FOLDER...: pin each study for its kind; unset KIND...: unpin; show: what "
                          "the report would use (default: show)")
    baseline.add_argument("items", nargs="*", help="study folders (set) or kinds (unset)")
    baseline.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                          help="the results folder whose baseline.toml it is (default: results/)")
    baseline.add_argument("--field", choices=("folder", "commit"),
                          help="with show KIND: print only that study's folder, or the commit it was measured at "
                          "(for scripts: make perf-check)")
    baseline.set_defaults(handler=_baseline_command)

    report = commands.add_parser("report", help="regenerate reports/ from results (no reruns)")
    report.add_argument("--results-dir", type=Path, default=REPO_ROOT / "results",
                        help="where to find the newest studies (default: results/)")
    reported = [kind.kind for kind in STUDY_KINDS if kind.report_option]
    for kind in STUDY_KINDS:
        if kind.report_option:
            report.add_argument(kind.report_option, type=Path, dest=kind.kind,
                                help=f"{kind.command} study folder (default: the baseline's, else the newest "
                                "complete one from this machine)")
    report.add_argument("--newest", type=names, nargs="?", const=tuple(reported), default=(), metavar="KINDS",
                        help="for these kinds (comma list; alone: every kind) the newest complete, successful study "
                        "from this machine, whatever results/baseline.toml pins (make sweep: the studies it just ran)")
    report.add_argument("--reports-dir", type=Path, default=REPO_ROOT / "reports",
                        help="output folder (default: reports/)")
    report.add_argument("--readme", type=Path, help="also rewrite this README's accuracy summary block from the "
                        "accuracy study (make report: README.md)")
    report.set_defaults(handler=_report_command)
    return parser


def _add_study(parser: argparse.ArgumentParser, kind: StudyKind) -> None:
    """A study's options (its config's fields), progress, and the build it runs."""
    add_options(parser, kind.config, kind.presets)
    if kind.positional:
        parser.add_argument(kind.positional[0], nargs="*", help=kind.positional[1])
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    if kind.builds == "driver":
        _add_build_options(parser)
    parser.set_defaults(handler=lambda args: _study_command(kind, args))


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


def _study_command(kind: StudyKind, args: argparse.Namespace) -> int:
    given = _builds(kind, args)
    if kind.positional:
        given[kind.positional[0]] = tuple(getattr(args, kind.positional[0]))
    return _finish(kind.run(config_from(args, kind.config, kind.presets, **given), not args.no_progress, None))


def _builds(kind: StudyKind, args: argparse.Namespace, precision: str | None = None) -> dict[str, Any]:
    """The config fields a study's build fills: its driver, both drivers, or none (it builds its own)."""
    if kind.builds == "driver":
        return {"binary": args.binary if args.binary is not None else ensure_built(REPO_ROOT)[precision or args.precision]}
    if kind.builds == "both":
        return {"binaries": ensure_built(REPO_ROOT)}
    return {}


def _finish(outcome: Outcome) -> int:
    """A study's end: its summary, where it is, and its exit status."""
    print_end(load_any(outcome.folder))
    *first, last = outcome.files
    print(f"wrote {outcome.folder}/{', '.join(first)} and {last}")
    if outcome.interrupted:
        return _fail(f"interrupted: `sphbench resume {outcome.folder}` finishes it", FAILED_EXIT)
    if outcome.failure:
        return _fail(outcome.failure, FAILED_EXIT)
    return 0


def _resume_command(args: argparse.Namespace) -> int:
    study = load_for_resume(args.folder)
    kind = kind_of(study)
    if not kind.resumable:
        resumable = ", ".join(other.command for other in STUDY_KINDS if other.resumable)
        raise HarnessInputError(f"{study.folder}: {kind.command} studies cannot be resumed (only {resumable} "
                                "ones can; docs/harness.md says why); run it again")
    if study.meta.get("complete"):
        raise HarnessInputError(f"{study.folder}: the study is complete; nothing to resume")
    given = _builds(kind, args, _precision_of(study)) if kind.builds == "driver" else {}
    config = config_from_settings(kind.config, study.meta.get("settings", {}), REPO_ROOT, **given)
    return _finish(kind.run(config, not args.no_progress, study))


def _precision_of(study: Study) -> str:
    """The build a study's rows ran (float where none says)."""
    precisions = study.runs["precision"].dropna().unique() if "precision" in study.runs else []
    return str(precisions[0]) if len(precisions) else "float"


def _animate_command(args: argparse.Namespace) -> int:
    check_timeout(args.timeout)
    path = animate(args.source, args.out, args.colour, Driver.load(_binary(args)), args.fps,
                   progress=not args.no_progress, timeout=args.timeout)
    print(f"wrote {path}")
    return 0


def _compare_command(args: argparse.Namespace) -> int:
    comparison = _comparison(args)
    if comparison.points.empty:
        between = (f"{comparison.a['study']} and {comparison.b['study']}")
        raise HarnessInputError(f"{between} share no point with ok runs (a point is a scene, variant, scheme, "
                                "effects, n, threads and precision both ran; with --variants, all but the variant)")
    made = prepare_folder(Path(args.reports_dir))
    plot = Path(args.reports_dir) / "compare.png"
    try:
        with written_together(Path(args.reports_dir)) as stage:  # compare.png with COMPARE.md, or neither
            plot_comparison(comparison, stage / plot.name)
            write_markdown(comparison, stage / "COMPARE.md", plot.name)
    except BaseException:
        remove_empty(made)
        raise
    print_table(comparison)
    print(f"wrote {plot} and {Path(args.reports_dir) / 'COMPARE.md'}")
    slower = comparison.regressions
    if not slower.empty:
        return _fail(f"{len(slower)} of {len(comparison.points)} points significantly slower beyond "
                     f"{args.threshold:.0%}", FAILED_EXIT)
    return 0


def _comparison(args: argparse.Namespace) -> Comparison:
    """Two studies, or (--variants A,B) two variants of one."""
    if args.variants:
        if args.b is not None:
            raise HarnessInputError("--variants compares two variants of one study: give one study folder, not two")
        if len(args.variants) != 2:
            raise HarnessInputError(f"--variants takes two variants, A,B; got {len(args.variants)}")
        return compare_variants(load_study(args.a), *args.variants, threshold=args.threshold)
    if args.b is None:
        raise HarnessInputError("compare needs two study folders, A and B, or one with --variants A,B")
    return compare_studies(load_study(args.a), load_study(args.b), args.threshold)


def _check_command(args: argparse.Namespace) -> int:
    table = check_scene(args.scene, ensure_built(REPO_ROOT), args.variants, args.steps, args.timeout)
    print(table.drop(columns=["failures", "forces_within_tolerance"])
          .to_string(index=False, float_format=lambda value: f"{value:.3g}"))
    failed = table[table["verdict"] != "ok"]
    if not failed.empty:
        return _fail(f"check: {len(failed)} of {len(table)} rows failed (tolerances: harness/tolerances.py): " +
                     "; ".join(f"{row.variant} from the {row.state} state: {row.failures}"
                               for row in failed.itertuples(index=False)), FAILED_EXIT)
    return 0


def _baseline_command(args: argparse.Namespace) -> int:
    results = Path(args.results_dir)
    pinned = read_baseline(results)
    reported = [kind.kind for kind in STUDY_KINDS if kind.report_option]
    if args.action == "show" and len(args.items) > 1:
        raise HarnessInputError(f"baseline show takes at most one kind, got {len(args.items)}")
    if args.action == "show" and args.items and args.items[0] not in reported:
        raise HarnessInputError(f"baseline show: no kind {args.items[0]!r} (the report's kinds: "
                                f"{', '.join(reported)})")
    if args.field is not None and (args.action != "show" or not args.items):
        raise HarnessInputError("--field goes with show KIND")
    if args.field is not None:
        study = report_studies(results, {args.items[0]: None}, cpu_model()).get(args.items[0])
        if study is None:
            raise HarnessInputError(f"no {args.items[0]} study in {results}")
        commit = study.meta.get("git_commit")
        if args.field == "commit" and not commit:
            raise HarnessInputError(f"{study.folder}: its meta.json names no commit")
        if args.field == "commit" and study.meta.get("git_dirty"):
            print(f"harness: warning: {study.folder.name} was measured with uncommitted changes beside commit "
                  f"{commit[:12]}: that commit is not quite what it measured", file=sys.stderr)
        print(study.folder if args.field == "folder" else commit)
        return 0
    if args.action == "set":
        if not args.items:
            raise HarnessInputError("baseline set: name at least one study folder")
        for folder in args.items:
            study = load_any(folder)
            if study.kind not in reported:
                raise HarnessInputError(f"{study.folder}: the report has no {study.kind} section, so there is "
                                        f"nothing to pin it for (a baseline pins {', '.join(reported)})")
            if not succeeded(study.meta):
                raise HarnessInputError(f"{study.folder}: {study_status(study.meta, len(study.runs))}; not a baseline")
            if study.folder.resolve().parent != results.resolve():
                raise HarnessInputError(f"{study.folder} is not in the results folder {results}: a baseline names "
                                        "a folder there (--results-dir names another)")
            pinned[study.kind] = study.folder.name
        print(f"wrote {write_baseline(results, pinned)}")
    elif args.action == "unset":
        unknown = [kind for kind in args.items if kind not in reported]
        if unknown or not args.items:
            raise HarnessInputError(f"baseline unset: name kinds among {', '.join(reported)}")
        unpinned = [kind for kind in args.items if kind not in pinned]
        for kind in unpinned:
            print(f"{kind} was not pinned")
        if len(unpinned) < len(args.items):
            for kind in args.items:
                pinned.pop(kind, None)
            print(f"wrote {write_baseline(results, pinned)}")
    used = report_studies(results, dict.fromkeys(reported), cpu_model())
    here = cpu_model()
    for kind in args.items if args.action == "show" and args.items else reported:
        study = used.get(kind)
        how = "pinned" if kind in pinned else "newest from this machine" if study is not None and \
            _cpu(study) == here else "newest, from another machine"
        print(f"{kind}: {study.folder.name} ({how})" if study is not None else f"{kind}: none")
    return 0


def _fit_command(args: argparse.Namespace) -> int:
    print_end(load_any(args.folder))
    return 0


def _report_command(args: argparse.Namespace) -> int:
    studies = report_studies(args.results_dir, {kind.kind: getattr(args, kind.kind) for kind in STUDY_KINDS
                                                if kind.report_option}, cpu_model(), _kinds(args.newest))
    accuracy_study = studies.get("accuracy")
    if args.readme is not None and accuracy_study is not None:
        check_readme(args.readme)  # before anything is written: a README without the block is bad input
    written = write_report(studies, args.reports_dir, REPORT_SECTIONS, roofline_model=_roofline_model(),
                           readme=args.readme)
    _print_used(studies, read_baseline(args.results_dir), args)
    for path in written:
        print(f"wrote {path}")
    if args.readme is not None and accuracy_study is None:
        print(f"{args.readme}: its accuracy summary left as it is (no accuracy study; `make accuracy` makes one)")
    return 0


def _print_used(studies: dict[str, Study], pinned: dict[str, str], args: argparse.Namespace) -> None:
    """Which study of each reported kind the report used, and why; how busy it ran."""
    here = cpu_model()
    for kind in (kind.kind for kind in STUDY_KINDS if kind.report_option):
        study = studies.get(kind)
        if study is None:
            print(f"{kind}: none")
            continue
        how = "given" if getattr(args, kind, None) else "pinned" if kind in pinned and kind not in args.newest \
            else "newest from this machine" if _cpu(study) == here else "newest, from another machine"
        status = study_status(study.meta, len(study.runs))
        print(f"{kind}: {study.folder.name} ({how}), {_cpu(study)}; {_load_word(study)}"
              + (f"; {status}" if status else ""))


def _cpu(study: Study) -> str | None:
    return (study.meta.get("machine") or {}).get("cpu_model")


def _load_word(study: Study) -> str:
    check = load_check(study.runs)
    return "load not recorded" if check is None else "measured under load" if check.busy else "quiet"


def _kinds(given: Sequence[str]) -> tuple[str, ...]:
    """HarnessInputError for a name that is no reported study kind."""
    reported = [kind.kind for kind in STUDY_KINDS if kind.report_option]
    unknown = [kind for kind in given if kind not in reported]
    if unknown:
        raise HarnessInputError(f"--newest: {unknown[0]!r} is no reported study kind ({', '.join(reported)})")
    return tuple(given)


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
