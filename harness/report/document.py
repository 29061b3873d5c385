"""`sphbench report`: regenerate reports/ from results alone.

Takes the studies (the newest of each kind under results/, or the folders
given), has harness/analysis/summaries.py recompute every statistic from their
runs.csv, and renders n_sweep.png, threads.png, phases.png, bench.png,
effects.png, roofline.png (harness/analysis/roofline.py) and REPORT.md. Nothing is rerun.
"""

from __future__ import annotations

import json
import shlex
import textwrap
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.analysis.summaries import (
    PHASES,
    REPEAT_TOLERANCE,
    AccuracyReport,
    BenchReport,
    EffectReport,
    NSweepReport,
    ThreadReport,
    accuracy_report,
    bench_report,
    effect_report,
    n_sweep_report,
    ranking,
    thread_report,
)
from harness.analysis.cases import CASES, SPHBENCH, TANK_END, TANK_WINDOW, AccuracyCase
from harness.build import REPO_ROOT
from harness.errors import HarnessInputError
from harness.analysis.fit import MIN_RESOLUTIONS_FOR_INTERVAL
from harness.files import prepare_folder, remove_empty, write_text_atomically, written_together
from harness.report.plot import (plot_accuracy, plot_bench, plot_convergence, plot_dam_break_strip, plot_drop,
                                 plot_effects, plot_n_sweep, plot_ns_per_particle_step, plot_phases, plot_roofline,
                                 plot_ladder, plot_skin, plot_tank_energy, plot_threads, variant_colours)
from harness.analysis.peer_report import peer_section
from harness.analysis.load import load_check, load_note
from harness.analysis.roofline import RooflineModel, RooflineReport, roofline_report
from harness.analysis.ladder import LadderReport, ladder_report
from harness.analysis.skin import SkinReport, skin_report
from harness.provenance import in_repository, sources_changed_since
from harness.registry import Registry
from harness.analysis.stats import MIN_REPETITIONS_FOR_INTERVAL
from harness.study import Study, one_machine, study_status


# The kinds with a section, in the report's order.
@dataclass(frozen=True)
class ReportSection:
    """A study kind's part of the report, declared in its row of the study kinds
    (harness/kinds.py, StudyKind.report): its statistics from its study (`analyse`, all of
    them before any file is written), its section's text (`text`, given its study, its result
    and every reported kind's (study, result), for the numbers it sets beside its own), the
    figures it draws (`draw`, into the report's folder, with the one colour per variant) and
    its place in the report. A kind's section is this one place."""

    kind: str
    place: int                                  # sections appear in increasing place
    analyse: Callable[[Study], Any]
    text: Callable[[Study, Any, Mapping[str, tuple[Study, Any]]], str]
    draw: Callable[[Study, Any, Path, Mapping[str, str]], list[Path]] = lambda *_: []
    coloured: bool = True          # its variants take part in the one colour per variant
    names_its_machine: bool = False  # its text says its machine itself (the accuracy section)
    absent: Callable[[], str] | None = None  # its text when there is no study of it; None: no section


# The roofline is the report's own, drawn from the studies of these kinds together; it follows
# the last of their sections.
ROOFLINE_INPUTS = ("bench", "n_sweep", "thread_sweep", "ladder")


def write_report(studies: Mapping[str, Study], reports_dir: Path, sections: Sequence[ReportSection],
                 roofline_model: RooflineModel | None = None, readme: Path | None = None) -> list[Path]:
    """Write the plots and REPORT.md from the study of each kind (meta.json's kind) that has a
    section (`sections`: harness/kinds.py's REPORT_SECTIONS; a kind missing has no section, or
    one that says how to make it); returns the files written. The roofline's points need the
    driver's model of its variants (RooflineModel); without it the section says so. With
    `readme` (and an accuracy study) that README's accuracy summary is rewritten too, with the
    report's files: all of them new, or, should one fail, none."""
    if all(studies.get(section.kind) is None for section in sections):
        raise HarnessInputError("no study to report: run `make sweep` (or name results folders)")
    machines = {kind: one_machine(study) for kind, study in studies.items() if study is not None}
    made = prepare_folder(Path(reports_dir))
    try:
        return _write_report_files({kind: kept for kind, (kept, _) in machines.items()}, Path(reports_dir),
                                   sorted(sections, key=lambda section: section.place), roofline_model, readme,
                                   {kind: left for kind, (_, left) in machines.items() if left})
    except BaseException:
        remove_empty(made)
        raise


def _machines_note(studies: Mapping[str, Study], left_out: Mapping[str, dict[str, int]]) -> list[str]:
    """Which rows of a study from several kinds of machine the report leaves out
    (harness/study.py one_machine; docs/cluster.md)."""
    lines = []
    for kind, models in left_out.items():
        kept = studies[kind].runs["cpu_model"].dropna()
        shown = str(kept.iloc[0]) if len(kept) else "unknown"
        others = "; ".join(f"{model} ({count} rows)" for model, count in models.items())
        lines.append(f"- `{studies[kind].folder.name}` ran on several CPU models: this report draws its rows from "
                     f"{shown} only and leaves out {others}. Numbers are never pooled across machines; report "
                     "each machine's rows on their own (docs/cluster.md).")
    return ["**Machines.**\n", "\n".join(lines) + "\n"] if lines else []


def _result(results: Mapping[str, tuple[Study, Any]], kind: str) -> Any:
    """The result of a reported kind, None where it has no study."""
    return results[kind][1] if kind in results else None


def _study_of(results: Mapping[str, tuple[Study, Any]], kind: str) -> Study | None:
    return results[kind][0] if kind in results else None


def _write_report_files(studies: Mapping[str, Study], reports_dir: Path, sections: Sequence[ReportSection],
                        roofline_model: RooflineModel | None, readme: Path | None,
                        left_out: Mapping[str, dict[str, int]]) -> list[Path]:
    present = [section for section in sections if studies.get(section.kind) is not None]
    # Every statistic first, so that a study that cannot be reported leaves no file half-updated.
    results = {section.kind: (studies[section.kind], section.analyse(studies[section.kind])) for section in present}
    accuracy_study, accuracy_result = results.get("accuracy", (None, None))
    beside = {} if readme is None or accuracy_study is None else {readme: readme_with_summary(
        Path(readme).read_text(encoding="utf-8"), readme_accuracy(accuracy_study, accuracy_result))}
    inputs = [_study_of(results, kind) for kind in ROOFLINE_INPUTS]
    bench, n_sweep, threads, ladder = inputs
    roofline_result = roofline_report(bench, n_sweep, threads, roofline_model, ladder)
    # Into a staging folder, moved into place together (with the README): REPORT.md and its plots
    # are all new or, when a write fails (a full disk), all as they were.
    with written_together(Path(reports_dir), beside) as out:
        # One colour per variant in every figure.
        colours = variant_colours(variant for section in present if section.coloured
                                  for study in (studies[section.kind],) if "variant" in study.runs
                                  for variant in study.runs["variant"].dropna())
        written: list[Path] = []
        for section in present:
            study, result = results[section.kind]
            written += section.draw(study, result, out, colours)
        used = [studies[section.kind] for section in present]
        study_for_machine = used[0]
        header_cpu = _cpu_of(study_for_machine)
        n_study = _study_of(results, "n_sweep")
        texts = ["# sphbench report\n\nRegenerated by `make report` from the results alone; nothing is rerun.\n",
                 summary_section(_result(results, "ladder"), _result(results, "n_sweep"),
                                 _scene(n_study) if n_study is not None else "", roofline_result, accuracy_study,
                                 accuracy_result),
                 *_machines_note(studies, left_out),
                 machine_section(study_for_machine) + machines_note(used, study_for_machine)]
        if roofline_model is not None:
            texts.append(variants_section(roofline_model.registry, used))
        last_input = max((index for index, section in enumerate(sections) if section.kind in ROOFLINE_INPUTS
                          and section in present), default=-1)
        for index, section in enumerate(sections):
            study = studies.get(section.kind)
            if study is not None:
                text = section.text(study, results[section.kind][1], results)
                texts.append(_on_machine(text, study, None if section.names_its_machine else header_cpu))
            elif section.absent is not None:
                texts.append(section.absent())
            if index == last_input and roofline_result is not None:
                path = out / "roofline.png"
                plot_roofline(roofline_result.roofs, roofline_result.points, roofline_result.precision, path, colours)
                written.append(path)
                texts.append(_sourced(roofline_section(roofline_result, *inputs),
                                      [study for study in inputs if study is not None]))
        report = out / "REPORT.md"
        write_text_atomically(report, "\n".join(texts))
        written.append(report)
    return [Path(reports_dir) / path.name for path in written] + list(beside)


def _load_mark(study: Study) -> str | None:
    """The mark a figure of a study measured under load carries (plot.load_mark), else None."""
    check = load_check(study.runs) if "threads" in study.runs else None
    if check is None or not check.busy:
        return None
    return (f"measured under load: {check.busy} of {check.total} runs of {study.folder.name} shared the machine; "
            "these times are not findings")


def _draw_n_sweep(study: Study, result: NSweepReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    paths, mark = [out / "n_sweep.png", out / "ns_per_particle_step.png"], _load_mark(study)
    plot_n_sweep(study.ok_runs, result.fits, paths[0], title=f"{_scene(study)}: time per step vs n", colours=colours,
                 mark=mark)
    plot_ns_per_particle_step(result.summary, paths[1], f"{_scene(study)}: ns per particle-step vs n "
                              f"({study.folder.name})", colours, mark)
    if result.common_n is not None:
        phases = result.summary[result.summary["n"] == result.common_n]
        paths.append(out / "phases.png")
        plot_phases(phases.reset_index(drop=True), result.common_n, paths[-1], mark)
    return paths


def _draw_threads(study: Study, result: ThreadReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    plot_threads(result.summary, result.amdahl, result.cores, out / "threads.png", colours, _load_mark(study))
    return [out / "threads.png"]


def _draw_bench(study: Study, result: BenchReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    plot_bench(result.summary, out / "bench.png", colours, _load_mark(study))
    return [out / "bench.png"]


def _draw_effects(study: Study, result: EffectReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    plot_effects(result.summary, out / "effects.png", colours, _load_mark(study))
    return [out / "effects.png"]


def _draw_accuracy(study: Study, result: AccuracyReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    panels = accuracy_panels(result.summary)
    plot_accuracy(result.summary, panels, out / "accuracy.png")
    plot_convergence(result.summary, result.convergence, panels, out / "convergence.png")
    return [out / "accuracy.png", out / "convergence.png", *_accuracy_pictures(study, out)]


def _draw_skin(study: Study, result: SkinReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    plot_skin(result.summary, result.choice, out / "skin.png")
    return [out / "skin.png"]


def _draw_ladder(study: Study, result: LadderReport, out: Path, colours: Mapping[str, str]) -> list[Path]:
    plot_ladder(result.summary, out / "ladder.png", colours, _load_mark(study))
    return [out / "ladder.png"]


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces as '-'."""
    kept = "".join(char for char in heading.lower() if char.isalnum() or char in " -_")
    return "#" + kept.replace(" ", "-")


def summary_section(ladder: LadderReport | None, n_sweep: NSweepReport | None, n_scene: str,
                    roofline: RooflineReport | None, accuracy_study: Study | None,
                    accuracy: AccuracyReport | None) -> str:
    """The report's opening table: each section's headline number, in the order a reader asks
    (what is fastest, how it scales, what bounds it, what accuracy costs), linked to its
    section; a question no study answers says which command does."""
    n_heading = f"Time per step against n ({n_scene})"
    rows = [("What is fastest?", _fastest(ladder, n_sweep),
             "The optimisation ladder" if ladder is not None else n_heading),
            ("How does it scale?", _scaling(n_sweep), n_heading),
            ("What bounds it?", _bounds(roofline), "Roofline"),
            ("What does accuracy cost?", _accuracy_headline(accuracy_study, accuracy), "What accuracy costs")]
    lines = ["## Summary\n", "Each answer is its section's headline, from the study that section names.\n",
             "| question | answer | section |", "|---|---|---|"]
    lines += [f"| {question} | {_escaped(answer)} | [{_escaped(heading)}]({_anchor(heading)}) |"
              for question, answer, heading in rows]
    return "\n".join(lines) + "\n"


def _fastest(ladder: LadderReport | None, n_sweep: NSweepReport | None) -> str:
    """Per scheme, the variant with the least ns per particle-step on one thread and on the most
    threads the ladder ran (or the n sweep's at its common n)."""
    if ladder is not None:
        parts = []
        for scheme, rows in ladder.summary.groupby("scheme", sort=True):
            for threads in sorted({1, int(rows["threads"].max())}):
                at = rows[rows["threads"] == threads]
                if not at.empty:
                    best = at.loc[at["median"].idxmin()]
                    parts.append(f"{scheme} on {threads} thread{'s' if threads > 1 else ''}: {best['variant']} "
                                 f"{best['median']:.4g} ns per particle-step")
        return "; ".join(parts) + f" (n = {int(ladder.summary['n'].max())})"
    if n_sweep is not None and n_sweep.common_n is not None:
        at = n_sweep.summary[n_sweep.summary["n"] == n_sweep.common_n]
        if not at.empty and "ns_per_particle_step" in at:
            best = at.loc[at["ns_per_particle_step"].idxmin()]
            return f"{best['variant']} {best['ns_per_particle_step']:.4g} ns per particle-step at n = {n_sweep.common_n}"
    return "no ladder or n sweep: `make ladder`"


def _scaling(n_sweep: NSweepReport | None) -> str:
    """Each fitted variant's exponent of time per step in n, with its interval."""
    if n_sweep is None or not n_sweep.fits:
        return "no n sweep fit: `make sweep`"
    return ", ".join(f"{variant} n^{fit.slope:.2f} [{fit.ci_low:.2f}, {fit.ci_high:.2f}]"
                     for variant, fit in sorted(n_sweep.fits.items(), key=lambda item: item[1].slope))


def _bounds(roofline: RooflineReport | None) -> str:
    """How many points each roof bounds, and the nearest and farthest from their roof."""
    if roofline is None or roofline.points.empty or "distance" not in roofline.points:
        return "no roofline: `make bench` and a sweep"
    points = roofline.points.dropna(subset=["distance"])
    if points.empty:
        return "no point with a roof: `make bench`"
    counts = points["bound"].value_counts()
    # distance: the attainable rate over the achieved one, 1 on the roof.
    near, far = points.loc[points["distance"].idxmin()], points.loc[points["distance"].idxmax()]

    def name(row: pd.Series) -> str:
        threads = int(row["threads"])
        return f"{row['variant']} {row['scheme']} on {threads} thread{'s' if threads > 1 else ''}"
    return (", ".join(f"{count} points {bound}-bound" for bound, count in counts.items())
            + f"; nearest its roof {name(near)}, {near['distance']:.2f}x below it; farthest {name(far)}, "
            f"{far['distance']:.3g}x below")


def _accuracy_headline(study: Study | None, accuracy: AccuracyReport | None) -> str:
    """The smallest main error each case reached, and by what."""
    if study is None or accuracy is None:
        return "no accuracy study: `make accuracy`"
    return ("the smallest main error each case reached: " + ("; ".join(_reached(accuracy)) or "none")
            + f" (`results/{study.folder.name}`)")


def _reached(accuracy: AccuracyReport) -> list[str]:
    """Per case, the smallest magnitude of its main error (its first) over the ok runs along h,
    with the scheme and h that reached it."""
    summary = accuracy.summary
    along = summary[(summary["knob"] == "h") & (summary["status"] == "ok")]
    reached = []
    for case in CASES:
        rows = along[along["case"] == case.name]
        main = case.errors[0]
        if rows.empty or main not in rows:
            continue
        magnitude = pd.to_numeric(rows[main], errors="coerce").abs()
        if magnitude.notna().any():
            best = rows.loc[magnitude.idxmin()]
            reached.append(f"{case.name} {main} {abs(float(best[main])):.3g} ({best['scheme']}, h = {best['h']:.3g})")
    return reached


def _escaped(text: str) -> str:
    """Text for a Markdown table's cell: a '|' would end the cell."""
    return text.replace("|", "\\|")


def _scene(study: Study) -> str:
    scenes = study.runs["scene"].dropna().unique() if "scene" in study.runs else []
    return ", ".join(map(str, scenes)) or "scene"


# A table longer than this is a detail: it folds under <details>, its row count shown.
FOLD_ROWS = 12


def _table(frame: pd.DataFrame) -> str:
    """A pandas frame as a Markdown table (no extra dependency), every cell's '|' escaped; a
    long one folded under <details>."""
    header = "| " + " | ".join(_escaped(str(column)) for column in frame.columns) + " |"
    rule = "|" + "|".join("---:" if pd.api.types.is_numeric_dtype(frame[c]) else "---" for c in frame.columns) + "|"
    lines = [header, rule]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(value) for value in row) + " |")
    table = "\n".join(lines)
    if len(frame) <= FOLD_ROWS:
        return table
    return f"<details><summary>the table: {len(frame)} rows</summary>\n\n{table}\n\n</details>"


def _cell(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else ""
    if isinstance(value, (float, np.floating)):
        return "" if not np.isfinite(value) else f"{value:.4g}"
    return _escaped(str(value))


def _cpu_of(study: Study) -> str:
    return str((study.meta.get("machine") or {}).get("cpu_model") or "an unrecorded machine")


def machines_note(studies: list[Study], header: Study) -> str:
    """Which machine each study ran on, said once under the Machine table when they differ."""
    machines = {_cpu_of(study) for study in studies}
    if len(machines) <= 1:
        return ""
    listing = "; ".join(f"`{study.folder.name}` on {_cpu_of(study)}" for study in studies)
    return (f"\n**{len(machines)} machines**: the table above is `{header.folder.name}`'s; {listing}. Numbers "
            "from different machines are never comparable; each section names its machine.\n")


def _on_machine(section: str, study: Study, header_cpu: str | None) -> str:
    """The section with its machine named under its heading, a warning when it is not the
    Machine section's, the commit it was measured at (and whether its sources changed since:
    provenance_line), and a warning when the study did not complete and succeed."""
    heading, _, body = section.partition("\n")
    cpu = _cpu_of(study)
    line = "" if header_cpu is None else f"Measured on {cpu}." if cpu == header_cpu else (
        f"**Another machine**: measured on {cpu}, not on the Machine section's {header_cpu}: do not set its "
        "numbers beside the other sections'.")
    line += (" " if line else "") + provenance_line(study)
    status = study_status(study.meta, len(study.runs))
    if status:
        word = status.split()[0].rstrip(":")
        line += (" " if line else "") + (f"**Study {word}**: `{study.folder.name}` was {status}; what follows "
                                         "is what it reached, not the study it planned.")
    return f"{heading}\n\n{line}\n{body}" if line else section


# Changed files named in a staleness line before the rest are counted.
NAMED_CHANGES = 8


def provenance_line(study: Study, repo_root: Path = REPO_ROOT) -> str:
    """The commit the study was measured at, and, where the timed sources (the variants and
    their core: provenance.TIMED_SOURCES) changed since, which, with the command that measures
    it again: 'Measured at `f229f87`; `variants/gather.c` changed since: `sphbench sweep-ladder
    ...`.'"""
    commit = study.meta.get("git_commit")
    if not commit:
        return "Measured at an unrecorded commit."
    dirty = bool(study.meta.get("git_dirty"))
    text = f"Measured at `{commit[:7]}`{' with uncommitted changes' if dirty else ''}"
    changed = sources_changed_since(repo_root, commit)
    if changed is None:
        why = "this clone lacks that commit" if in_repository(repo_root) else "the report was made outside git"
        return f"{text}; whether its sources changed since cannot be told here ({why})."
    if not changed:
        if dirty:
            return f"{text}, which git cannot show: whether its sources differ from the report's cannot be told."
        return f"{text}; the report's sources are the same."
    named = ", ".join(f"`{path}`" for path in changed[:NAMED_CHANGES])
    more = f" and {len(changed) - NAMED_CHANGES} more" if len(changed) > NAMED_CHANGES else ""
    return f"{text}; **{named}{more} changed since**, so its numbers may be stale: `{_again(study)}` measures " \
           "it again."


def _sourced(section: str, studies: list[Study]) -> str:
    """A section drawn from several studies (the roofline) with each study's provenance line
    under its heading."""
    heading, _, body = section.partition("\n")
    lines = "\n".join(f"- `{study.folder.name}`: {provenance_line(study)}" for study in studies)
    return f"{heading}\n\n{lines}\n{body}" if studies else section


def _again(study: Study) -> str:
    """The command that ran the study, as a user would type it (sphbench ...)."""
    words = [str(word) for word in study.meta.get("command_line") or []]
    arguments = [word for word in words[1:] if word != "--no-progress"]
    return shlex.join(["sphbench", *arguments]) if arguments else f"sphbench {study.kind}"


def variants_section(registry: Registry, studies: list[Study]) -> str:
    """Every variant the driver registers, and which of the report's studies measured it: a
    variant registered after the committed studies is named, not silently left out."""
    measured = {variant: [study.folder.name for study in studies if "variant" in study.runs
                          and variant in set(study.runs["variant"].dropna())] for variant in registry.names}
    frame = pd.DataFrame({
        "variant": list(registry.names),
        "description": [info.description for info in registry],
        "measured in": [", ".join(f"`{name}`" for name in measured[name]) or
                        "none of these studies: registered after them" for name in registry.names],
    })
    return "## Variants (`bin/sph --list-variants`)\n\n" + _table(frame) + "\n"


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
    lines = ["## Machine\n", "| | |", "|---|---|"] + [f"| {_escaped(str(k))} | {_escaped(str(v))} |" for k, v in rows]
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
             f"A point is flagged noisy when its interval is wider than 10% of its median. {load_note(study.runs)}\n",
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
    ranked = ranking(result.summary)
    if not ranked.empty:
        shown = ranked.copy()
        for variant in (column for column in shown.columns if column not in ("n", "fastest")):
            shown[variant] = [("" if not np.isfinite(value) else f"**{value:.4g}**" if variant == best
                               else f"{value:.4g}") for value, best in zip(ranked[variant], ranked["fastest"])]
        lines += ["\n### Ranking: ns per particle-step of every variant at every n (the fastest in bold)\n",
                  "![ns per particle-step](ns_per_particle_step.png)\n",
                  _table(shown)]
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
             f"computed from the latter. The ideal line in the plot is the upper bound. {load_note(study.runs)}\n",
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


def roofline_section(result: RooflineReport, bench_study: Study | None, n_study: Study | None,
                     thread_study: Study | None, ladder_study: Study | None = None) -> str:
    """The roofs of the newest bench study and the points of the newest n sweep, thread sweep
    and ladder of its machine, with the model of docs/roofline.md."""
    lines = ["## Roofline\n",
             "The model of [docs/roofline.md](../docs/roofline.md): flops per particle-step from the pair "
             "counts (candidates and interactions) times the flops of each pair term, plus the per-particle "
             "work; bytes per particle-step the traffic of the variant's passes over its arrays. Each point "
             "is judged against the bandwidth of the memory level its working set fits (the bytes its "
             "largest pass touches times its particles, a lower bound of what a step touches, against the L2s of its "
             "threads, the L3, else DRAM; a triad at each level measures it), so the roof it meets is the "
             "highest it could claim. Intensity = flops / bytes; achieved = the "
             "model's flops / the measured ns per particle-step. The compute roof of a point is its own "
             "instruction mix's: its flops over max(other flops / FMA peak, square roots / vector sqrt rate + "
             "divides / vector divide rate), the divider working beside the FMA pipes. Attainable = "
             "min(that roof, intensity x its level's bandwidth) at the point's thread count; distance = "
             "attainable / achieved.\n"]
    sources = []
    if bench_study is not None and result.has_roofs:
        vector = result.roofs["kernel"].isin(["peak_vsqrt", "peak_vdiv"]).any()
        sources.append(f"roofs from the bench study `{bench_study.folder.name}` (`make bench`: the triad and the "
                       f"peak{', vector square root and divide' if vector else ''} benchmarks, medians over "
                       "repetitions)")
    shown = set(result.points["source"])
    point_sources = [text for study, source, text in (
        (n_study, "n sweep", "the n sweep `{}` (each variant, scheme and thread count at its largest n)"),
        (thread_study, "thread sweep", "the thread sweep `{}` (parallel variants at their highest thread count "
                                       "within the cores)"),
        (ladder_study, "ladder", "the ladder `{}` (every variant, scheme and thread count, developed flows)"))
        if study is not None and source in shown for text in [text.format(study.folder.name)]]
    if point_sources:
        sources.append("points from " + " and ".join(point_sources))
    if sources:
        lines.append("Sources: " + "; ".join(sources) + ".\n")
    if not result.has_roofs:
        where = f"the bench study `{bench_study.folder.name}` has" if bench_study is not None else "there is"
        lines.append(f"No roofs: {where} no triad and peak rows. Run `make bench` (it runs them, "
                     "`triad/...` and `peak_fma/...`), then `sphbench report`; attainable and distance "
                     "stay empty until then.\n")
    lines.append("![roofline](roofline.png)\n")
    roofs = result.roofs
    if result.has_roofs:
        rows = []
        for threads in sorted(set(roofs["threads"])):
            def rate(kernel: str, precision: str | None = None) -> float:
                match = roofs[(roofs["kernel"] == kernel) & (roofs["threads"] == threads)
                              & ((roofs["precision"] == precision) if precision else True)]
                return float(match["rate"].iloc[0]) if not match.empty else float("nan")
            bandwidth = rate("triad") / 1e9
            peak = rate("peak_fma", result.precision) / 1e9
            rows.append({"threads": int(threads), "L2 triad GB/s": rate("triad_l2") / 1e9,
                         "L3 triad GB/s": rate("triad_l3") / 1e9, "triad GB/s (4 arrays)": bandwidth,
                         "STREAM GB/s (3 arrays)": 0.75 * bandwidth,
                         f"{result.precision} FMA peak GFLOP/s": peak,
                         "scalar mul+add GFLOP/s": rate("peak_scalar", result.precision) / 1e9,
                         f"{result.precision} sqrt G/s": rate("peak_sqrt", result.precision) / 1e9,
                         f"{result.precision} divide G/s": rate("peak_div", result.precision) / 1e9,
                         f"{result.precision} vector sqrt G/s": rate("peak_vsqrt", result.precision) / 1e9,
                         f"{result.precision} vector divide G/s": rate("peak_vdiv", result.precision) / 1e9,
                         "ridge flop/byte": peak / bandwidth})
        lines += [f"### Roofs ({result.precision})\n", _table(pd.DataFrame(rows)),
                  "\nThe triad's bytes count the write-allocate read of the stored array (4 arrays x 8 B per "
                  "element), as the byte model counts writes; STREAM's convention (3 arrays) beside it; the "
                  "DRAM triad's arrays are far beyond the last-level cache, the L2 one's fill half of each "
                  "thread's L2, the L3 one's half of the L3 (empty: a bench study older than them). The "
                  "scalar ceiling is the rate of scalar multiplies and adds, the kind of code the variants' pair "
                  "loops compile to where they do not vectorise (no FMA contraction in ISO C mode). The "
                  "sqrt and divide rates are scalar throughputs (independent chains), the vector ones per lane "
                  "of vector chains (the vectorised pair loops'): the price of the pair terms' distance, 1/rho "
                  "and 1/r, for a roof from the kernel's instruction mix; a bench study from before them has "
                  "none (empty).\n"]
    points = result.points
    if points.empty:
        lines.append("No points of this machine: run `make sweep` (or `sphbench sweep-n`) here for an n sweep with "
                     "pair counts." if any("left out" in note for note in result.notes) else
                     "No points: run `make sweep` (or `sphbench sweep-n`) for an n sweep with pair counts.")
        lines += [f"\nNote: {note}." for note in result.notes]
        return "\n".join(lines) + "\n"
    table = points.rename(columns={"flops_per_particle_step": "flops/particle-step",
                                   "bytes_per_particle_step": "bytes/particle-step",
                                   "sqrts_per_particle_step": "sqrt", "divides_per_particle_step": "divide",
                                   "intensity": "intensity flop/B", "achieved_gflops": "achieved GFLOP/s",
                                   "mix_gflops": "mix roof GFLOP/s", "attainable_gflops": "attainable GFLOP/s",
                                   "working_set_mb": "working set MB", "bandwidth_gbs": "its GB/s"})
    columns = ["variant", "scheme", "threads", "n", "flops/particle-step", "bytes/particle-step",
               "intensity flop/B", "achieved GFLOP/s", "working set MB", "level", "its GB/s", "attainable GFLOP/s",
               "bound", "distance", "sqrt", "divide", "mix roof GFLOP/s", "source"]
    lines += ["### Points\n", _table(table[columns])]
    for note in result.notes:
        lines.append(f"\nNote: {note}.")
    return "\n".join(lines) + "\n"


def ladder_section(study: Study, result: LadderReport) -> str:
    """The optimisation ladder: every rung's time, ns per real interaction, checked pairs per real
    pair and rebuilds, on each thread count, both schemes, measured in one study."""
    developed = study.meta.get("settings", {}).get("developed", {})
    times = ", ".join(f"{name} to t = {run.get('time', float('nan')):.3g}" for name, run in developed.items())
    table = result.summary.rename(columns={
        "median": "ns per particle-step", "real_per_particle_step": "real interactions per particle-step",
        "ns_per_real_interaction": "ns per real interaction", "checked_per_real": "checked per real pair",
        "builds_per_step": "list builds per step", "speedup_vs_own": "vs its 1 thread"})
    base = study.meta.get("settings", {}).get("base_variant")
    table = table.rename(columns={"vs_base": f"vs {base}"})
    columns = ["scheme", "variant", "threads", "n", "ns per particle-step", "low", "high",
               "real interactions per particle-step", "ns per real interaction", "checked per real pair",
               "list builds per step", "vs its 1 thread", *([f"vs {base}"] if base is not None else [])]
    lines = ["## The optimisation ladder\n",
             f"Every O(n) variant on both dam breaks at one n, each timed from its dam break developed untimed "
             f"({times}) so that the flow moves as it does mid-run, the parallel variants on each thread count, "
             "repetitions interleaved in one study. Time: the median of the repetitions with its 95% "
             "order-statistics interval. A real interaction is one particle's neighbour within h, once per force "
             "evaluation; the checked pairs count every distance computed (a list build's and a padded lane's "
             "included). The counts are one value per row (identical in every repetition).\n",
             _table(table[columns]), "\n![ladder](ladder.png)\n"]
    return "\n".join(lines)


def skin_section(study: Study, result: SkinReport) -> str:
    """The Verlet skin: time, rebuild interval and checked pairs per real pair against the skin,
    and the skin chosen from them beside the driver's default."""
    developed = study.meta.get("settings", {}).get("developed", {})
    times = ", ".join(f"{name} to t = {run.get('time', float('nan')):.3g}" for name, run in developed.items())
    table = result.summary.rename(columns={"median": "ns per particle-step", "low": "low", "high": "high",
                                           "rebuild_interval": "steps per build",
                                           "checked_per_real": "checked per real pair",
                                           "prepare_share": "prepare share", "slowdown": "vs fastest skin"})
    columns = ["scheme", "variant", "skin", "n", "ns per particle-step", "low", "high", "vs fastest skin",
               "steps per build", "checked per real pair", "prepare share"]
    default = result.driver_default
    verdict = ("the driver's default" if default is not None and np.isclose(default, result.choice) else
               f"**not the driver's default {default:g}**: set SPH_DEFAULT_SKIN (core/variant.h) to it"
               if default is not None else "the driver's default was not recorded")
    lines = ["## Verlet skin\n",
             f"Every variant with skinned lists, one thread, from each dam break developed untimed ({times}), "
             "so that the flow moves as it does mid-run; the same timed steps at every skin. Time per "
             "particle-step: the median of the repetitions with its 95% order-statistics interval. The rebuild "
             "interval and the checked pairs per real pair are counts, one value per skin (identical in every "
             "repetition); a blank steps per build: no rebuild in the timed steps.\n",
             _table(table[columns]),
             f"\n**Skin chosen: {result.choice:g}**, at most {result.worst_slowdown:.3f} times each scheme's "
             f"fastest skin; {verdict}.\n",
             "![skin](skin.png)\n"]
    return "\n".join(lines)


def effect_section(study: Study, result: EffectReport) -> str:
    summary = result.summary
    lines = ["## What each effect costs\n",
             f"Study `{study.folder.name}` (`sphbench sweep-effects`): every variant on the dam break "
             "of each scheme with each subset of its effects, one thread, the same steps for every subset of a "
             "variant; medians over fresh processes with their 95% interval. A left-out effect costs nothing: "
             "with no pair effect on (`gravity+walls`, `none`) no binning, no density and no neighbour loop run, "
             "so those rows cost the integrator alone (their pair candidates are 0). The share is of the same "
             f"variant's full step (`all`). {load_note(study.runs)}\n",
             "![effects](effects.png)\n"]
    for scheme, rows in summary.groupby("scheme", sort=False):
        table = rows.pivot_table(index="variant", columns="effect_set", values="ns_per_particle_step", sort=False)
        share = rows.pivot_table(index="variant", columns="effect_set", values="share_of_all", sort=False)
        labels = list(dict.fromkeys(rows["effect_set"]))
        frame = pd.DataFrame({"variant": table.index})
        for label in labels:
            frame[f"{label} ns"] = table[label].to_numpy()
            if label != "all":
                frame[f"{label} share"] = share[label].to_numpy()
        lines += [f"\n### {scheme} (n = {int(rows['n'].iloc[0])}): ns per particle-step\n", _table(frame)]
        free = rows[rows["candidates_per_step"] == 0]
        if not free.empty:
            lines.append(f"\nWithout a pair effect the step costs {free['share_of_all'].min():.1%} to "
                         f"{free['share_of_all'].max():.1%} of the full step (pair candidates per step: 0).")
    noisy = summary[summary["noisy"]]
    lines.append(f"\nNoisy points: {len(noisy)} of {len(summary)}.\n")
    return "\n".join(lines)


def accuracy_panels(summary: pd.DataFrame) -> list[tuple[str, str]]:
    """(case, error) for every error of every case the study ran, in case order."""
    ran = set(summary["case"]) if not summary.empty else set()
    return [(case.name, column) for case in CASES if case.name in ran for column in case.errors]


def _pictures(study: Study, name: str) -> tuple[np.ndarray, dict] | None:
    """The frames and their JSON that an accuracy study kept under frames/, or None."""
    folder = study.folder / "frames"
    try:
        return np.load(folder / f"{name}.npy", allow_pickle=False), json.loads((folder / f"{name}.json").read_text())
    except (OSError, ValueError):
        return None


def tank_curves(runs: pd.DataFrame) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The still tank's kinetic energy per frame along h (the first ok repetition of each), its
    frames evenly spaced to the case's end."""
    rows = runs[(runs["case"] == "still_tank") & (runs["knob"] == "h") & (runs["status"] == "ok")]
    if rows.empty or "kinetic_curve" not in rows:
        return []
    curves = []
    for _, row in rows.sort_values("repetition").drop_duplicates("value").sort_values("h", ascending=False).iterrows():
        energy = np.asarray(json.loads(row["kinetic_curve"]), dtype=float)
        curves.append((f"h = {float(row['h']):.4g}, n = {int(row['n'])}",
                       np.linspace(0.0, TANK_END, len(energy)), energy))
    return curves


def _accuracy_pictures(study: Study, reports_dir: Path) -> list[Path]:
    written = []
    strips = [found for found in (_pictures(study, "dam_break-reference"), _pictures(study, "dam_break-wcsph")) if found]
    if strips:
        plot_dam_break_strip(strips, reports_dir / "dam_break_frames.png")
        written.append(reports_dir / "dam_break_frames.png")
    drop = _pictures(study, "elliptical_drop")
    if drop:
        plot_drop(drop[0][-1], drop[1], reports_dir / "elliptical_drop.png")
        written.append(reports_dir / "elliptical_drop.png")
    curves = tank_curves(study.runs)
    if curves:
        plot_tank_energy(curves, (1 - TANK_WINDOW) * TANK_END, reports_dir / "still_tank_energy.png")
        written.append(reports_dir / "still_tank_energy.png")
    return written


def _repetition_statement(summary: pd.DataFrame) -> str:
    ok = summary[summary["status"] == "ok"]
    repeated = ok[ok["runs"] > 1]
    if repeated.empty:
        return "Each configuration ran once: nothing shows whether its errors repeat."
    differ = repeated[~repeated["repeats"]]
    if differ.empty:
        return (f"Repetitions measure time only: in all {len(repeated)} repeated configurations every repetition "
                f"gave the same errors (to {REPEAT_TOLERANCE:g} relative), so each error below is one value per "
                "configuration, and every fit takes one point per resolution.")
    return (f"In {len(differ)} of {len(repeated)} repeated configurations the repetitions' errors differ (beyond "
            f"{REPEAT_TOLERANCE:g} relative): " + ", ".join(f"{r.case} {r.scheme} {r.knob}={r.value}"
                                                            for r in differ.itertuples())
            + "; the first repetition's error is shown.")


def _interval(low: float, high: float, resolutions: int) -> str:
    if np.isfinite(low) and np.isfinite(high):
        return f"[{low:.2f}, {high:.2f}]"
    return f"none ({resolutions} resolutions; an interval needs {MIN_RESOLUTIONS_FOR_INTERVAL})"


def _richardson(measure: str, order: float) -> str:
    if not measure.endswith("(self)"):
        return ""
    return f"{order:.2f}" if np.isfinite(order) else "none (no positive order fits the three finest)"


def _codes_section(case: AccuracyCase, result: AccuracyReport) -> list[str]:
    """The case against its peers: both codes at the same spacing, and per error and level
    which code reaches it in less time."""
    equal = result.equal[result.equal["case"] == case.name] if not result.equal.empty else pd.DataFrame()
    versus = result.codes[result.codes["case"] == case.name] if not result.codes.empty else pd.DataFrame()
    if equal.empty and versus.empty:
        return []
    peers = sorted({peer.code for peer in case.peers})
    lines = [f"\n#### Against {', '.join(peers)} (its own application, its scheme untouched, one thread; one run "
             "per resolution, its time the solve's, set-up and compilation left out; the same metrics, the same "
             "code: docs/accuracy.md)\n"]
    if not equal.empty:
        shown = [column for column in dict.fromkeys((*case.errors, *case.side)) if column in equal]
        lines += ["At the same spacing (h is sphbench's at that spacing):\n",
                  _table(equal[["h", "code", "scheme", "n", "status", "time", *shown]]
                         .rename(columns={"time": "seconds"}))]
    if not versus.empty:
        codes = list(dict.fromkeys(result.summary[result.summary["case"] == case.name]["code"]))
        columns = ["error", "error_at_most",
                   *(f"{code}_{what}" for code in codes for what in ("configuration", "seconds", *case.errors)),
                   "cheaper", "ratio", "at_coarsest"]
        lines += ["\nWhich code is cheaper, per error and level: each code's cheapest configuration with that error "
                  "at most the level (any knob), its errors beside it (the others are not held to the level); "
                  "`ratio`: the other code's seconds over the cheaper's; `at_coarsest`: the codes whose pick is "
                  "their coarsest run, not tried coarser, so that the ratio is a bound:\n",
                  _table(versus[[column for column in columns if column in versus]])]
    return lines


def _case_section(case: AccuracyCase, summary: pd.DataFrame, result: AccuracyReport) -> list[str]:
    rows = summary[summary["case"] == case.name]
    lines = [f"\n### {case.name}\n", f"Error: {case.description}.\n"]
    along = rows[rows["knob"] == "h"].sort_values(["scheme", "h"], ascending=[True, False])
    # A column the study did not measure (one added to the case since) is left out, not shown empty.
    shown = [column for column in dict.fromkeys((*case.errors, *case.side, *case.floors.values()))
             if column in rows and rows[column].notna().any()]
    if not along.empty:
        lines += ["Per resolution (one value per h; the time is the median of the repetitions):\n",
                  _table(along[["scheme", "h", "n", "status", "time", *shown]].rename(columns={"time": "seconds"}))]
    orders = result.convergence[result.convergence["case"] == case.name] if not result.convergence.empty else None
    if orders is not None and not orders.empty:
        table = orders.assign(interval=[_interval(r.low, r.high, r.resolutions) for r in orders.itertuples()],
                              richardson=[_richardson(r.measure, r.richardson) for r in orders.itertuples()])
        lines += ["\nObserved order in h (least squares over one error per resolution, 95% t-interval; "
                  "`(self)`: the distance from the finest run, with Richardson's order from the three finest):\n",
                  _table(table[["scheme", "measure", "order", "interval", "resolutions", "h_from", "h_to",
                                "richardson"]])]
    halving = result.halving[(result.halving["case"] == case.name) & result.halving["falls_with_h"]] \
        if not result.halving.empty else pd.DataFrame()
    if orders is not None and not orders.empty:
        if halving.empty:
            lines.append("\nWhat halving an error costs along h: not given, as no order's interval excludes 0 (or "
                         "none has an interval): resolution is not shown to buy accuracy here.")
        else:
            lines += ["\nWhat halving an error costs along h (the factor in time to solution, 2^-k with k the "
                      "least-squares slope of log time on log error; only where the order's interval excludes 0):\n",
                      _table(halving[["scheme", "measure", "halving_factor", "low", "high"]])]
    cheapest = result.cheapest[result.cheapest["case"] == case.name] if not result.cheapest.empty else None
    if cheapest is not None and not cheapest.empty:
        lines += [f"\nThe cheapest configuration of each code with {case.errors[0]} at most a level (every error "
                  "of the case beside it):\n", _table(cheapest[["error_at_most", "code", "configuration", "time",
                                                                *case.errors]].rename(columns={"time": "seconds"}))]
    lines += _codes_section(case, result)
    front = rows[rows["pareto"]].sort_values("time")
    if not front.empty:
        lines += [f"\nPareto front over time and {', '.join(case.errors)} (no other configuration is no worse in "
                  "all and better in one; errors within 0.1% of each other tie):\n",
                  _table(front[["scheme", "knob", "value", "n", "time", "low", "high", *case.errors]]
                         .rename(columns={"time": "seconds"}))]
    failed = rows[rows["status"] != "ok"]
    if not failed.empty:
        lines.append("\nBlew up or did not finish: " + ", ".join(
            f"{r.scheme} {r.knob}={r.value} ({r.status}" + (f": {r.reason}" if getattr(r, "reason", "") else "") + ")"
            for r in failed.itertuples()))
    return lines


def accuracy_section(study: Study, result: AccuracyReport) -> str:
    summary = result.summary
    # Repetitions are sphbench's: a peer's application runs once per resolution.
    own = summary[summary["code"] == SPHBENCH]
    repetitions = int(own["runs"].min()) if not own.empty else 0
    peers = sorted(set(summary["code"]) - {SPHBENCH})
    lines = ["## What accuracy costs\n", f"Measured on {_cpu_of(study)}.\n",
             f"Study `{study.folder.name}` (`make accuracy`, `sphbench accuracy`): every case to its physical "
             "time with each knob varied from the case's base, one thread, in fresh processes. Time to solution is "
             "the driver's timed step loop (median, 95% interval; frame output left out). Every metric takes the "
             "geometry from the run's initial state (docs/accuracy.md). A configuration that blew up is a row with "
             "its status.\n",
             _repetition_statement(own) + "\n",
             *([f"With {repetitions} repetition(s) per configuration, fewer than "
                f"{MIN_REPETITIONS_FOR_INTERVAL}, the time intervals are [min, max] with less than 95% coverage "
                "(or none, from one run).\n"] if repetitions < MIN_REPETITIONS_FOR_INTERVAL else []),
             *([f"{', '.join(peers)} ran once per resolution: its time is one measurement, that of its solve "
                "(set-up and compilation left out, its output files in).\n"] if peers else []),
             "![accuracy](accuracy.png)\n", "![convergence](convergence.png)\n",
             "In short, per case and scheme: its errors at the finest resolution, its orders in h and what "
             "halving an error costs, and which code reaches each error level in less time:\n",
             accuracy_summary(study, result) + "\n"]
    if (study.folder / "frames").is_dir():
        lines += ["The dam break at Martin & Moyce's times (the base resolution of each scheme), the measured "
                  "front and residual height solid, the experiment's dashed; the elliptical drop's last frame under "
                  "the exact ellipse and the second moments' ellipse:\n", "![dam break frames](dam_break_frames.png)\n",
                  "![elliptical drop](elliptical_drop.png)\n"]
    if tank_curves(study.runs):
        lines += ["The still tank's kinetic energy (the start-up slosh) and the window its pressure is measured "
                  "in:\n", "![still tank energy](still_tank_energy.png)\n"]
    for case in CASES:
        if case.name in set(summary["case"]):
            lines += _case_section(case, summary, result)
    if not result.no_effect.empty:
        lines += ["\n### Knobs that must not change the error (against the base at the same h)\n",
                  _table(result.no_effect)]
    lines += ["\n### Every configuration\n",
              _table(summary[["case", "scheme", "knob", "value", "n", "status", "time", "noisy", "ns_per_particle_step",
                              "error", "repeats", "pareto"]].rename(columns={"time": "seconds"})),
              "\n`error`: the magnitude of the case's main error; `repeats`: every repetition gave the same errors. "
              "A dam break whose kinetic + gravitational energy ends above 1.05 of its start has status "
              "`energy_gain`, a blow-up no NaN shows, kept off the Pareto front."]
    return "\n".join(lines) + "\n"


# README.md's accuracy sentence and figure lie between these lines; `make report` (`report --readme`)
# rewrites them from the study, and tests/test_readme_figures.py checks them against it.
SUMMARY_BEGIN = "<!-- accuracy summary: generated by `make report` from the study it names; do not edit -->"
SUMMARY_END = "<!-- accuracy summary: end -->"


def _order_text(row: pd.Series) -> str:
    text = f"{row['measure']} {row['order']:+.2f}"
    if np.isfinite(row["low"]):
        text += f" [{row['low']:+.2f}, {row['high']:+.2f}]"
    else:
        text += f" (no interval: {int(row['resolutions'])} resolutions)"
    if np.isfinite(row.get("richardson", float("nan"))):
        text += f", Richardson {row['richardson']:.2f}"
    return text


def _coarsest_text(codes: str) -> str:
    """Which codes' picks were their coarsest runs (the ratio a bound), for README's line."""
    named = [code for code in codes.split(", ") if code]
    if not named:
        return ""
    return " (both at their coarsest runs)" if len(named) > 1 else f" ({named[0]} at its coarsest run)"


# The README's sentence is wrapped to this width: the README keeps its lines short.
README_WIDTH = 118


def readme_accuracy(study: Study, result: AccuracyReport) -> str:
    """README's accuracy block: one sentence, the smallest main error each case reached (its
    first error, over every ok run along h, sphbench's and a peer's) and by what, with a link
    to the report's section; and the figure. Every number from the study."""
    preset = study.meta.get("settings", {}).get("preset", "?")
    sentence = (f"What accuracy costs (`results/{study.folder.name}`, `make accuracy` preset {preset}): the smallest "
                f"main error each case reached is {', '.join(_reached(result)) or 'none'}; each case's orders in h, "
                "what halving an error costs in time and PySPH beside it are in "
                "[REPORT.md](reports/REPORT.md#what-accuracy-costs).")
    lines = textwrap.wrap(sentence, README_WIDTH, break_long_words=False, break_on_hyphens=False)
    return "\n".join(lines) + "\n\n![error against time to solution](reports/accuracy.png)"


def accuracy_summary(study: Study, result: AccuracyReport) -> str:
    """The report's bullets of accuracy figures: per case and scheme its errors at the finest
    resolution and its orders in h (with their intervals, or none), and what halving an error
    costs where its order's interval excludes 0; every number from the study."""
    summary = result.summary
    along = summary[(summary["knob"] == "h") & (summary["status"] == "ok")]
    preset = study.meta.get("settings", {}).get("preset", "?")
    lines = [f"- What accuracy costs (`results/{study.folder.name}`, `make accuracy` preset {preset}; one error "
             "per resolution, the orders least squares with 95% t-intervals from 4 resolutions, so none for "
             "the self-convergence, which leaves out the finest run; [docs/accuracy.md](docs/accuracy.md)):"]
    for case in CASES:
        for scheme, rows in along[along["case"] == case.name].groupby("scheme", sort=True):
            finest = rows.loc[rows["h"].idxmin()]
            errors = ", ".join(f"{column} {finest[column]:+.3g}" for column in case.errors)
            orders = result.convergence[(result.convergence["case"] == case.name)
                                        & (result.convergence["scheme"] == scheme)] if not result.convergence.empty \
                else pd.DataFrame()
            halving = result.halving[(result.halving["case"] == case.name) & (result.halving["scheme"] == scheme)
                                     & result.halving["falls_with_h"]] if not result.halving.empty else pd.DataFrame()
            text = (f"  - {case.name}, {scheme}, finest h = {finest['h']:.4g} (n = {int(finest['n'])}): {errors}; "
                    "order in h: " + ("; ".join(_order_text(row) for _, row in orders.iterrows()) or "none"))
            if not halving.empty:
                text += "; halving " + ", ".join(
                    f"{row['measure']} costs {row['halving_factor']:.3g}x"
                    + (f" [{row['low']:.3g}, {row['high']:.3g}]" if np.isfinite(row["low"]) else "")
                    for _, row in halving.iterrows())
            lines.append(text)
        versus = result.codes[result.codes["case"] == case.name] if not result.codes.empty else pd.DataFrame()
        if not versus.empty:
            lines.append(f"  - {case.name}, the code that reaches each error level in less time, and how many "
                         "times faster than the other's cheapest configuration there (that error alone; "
                         "REPORT.md gives the others beside it): " + "; ".join(
                             f"{row['error']} <= {row['error_at_most']:g}: {row['cheaper']}"
                             + (f" {row['ratio']:.3g}x" if np.isfinite(row["ratio"]) else "")
                             + _coarsest_text(row["at_coarsest"])
                             for _, row in versus.iterrows()))
    return "\n".join(lines)


def _split_readme(readme: str) -> tuple[str, str, str]:
    """(before the block, the block, after it); HarnessInputError without the markers."""
    if SUMMARY_BEGIN not in readme or SUMMARY_END not in readme:
        raise HarnessInputError(f"the README has no accuracy summary block ({SUMMARY_BEGIN!r} ... {SUMMARY_END!r})")
    head, rest = readme.split(SUMMARY_BEGIN, 1)
    block, tail = rest.split(SUMMARY_END, 1)
    return head, block, tail


def readme_with_summary(readme: str, summary: str) -> str:
    """README's text with the block between SUMMARY_BEGIN and SUMMARY_END replaced."""
    head, _, tail = _split_readme(readme)
    return f"{head}{SUMMARY_BEGIN}\n{summary}\n{SUMMARY_END}{tail}"


def readme_summary(readme: str) -> str:
    """The block README.md holds between the markers (without them)."""
    return _split_readme(readme)[1].strip("\n")


def check_readme(readme_path: Path) -> None:
    """HarnessInputError (one line) unless the README can be read and holds the block."""
    try:
        readme_summary(Path(readme_path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise HarnessInputError(f"--readme {readme_path}: cannot read it: {exc.strerror or exc}") from None
    except HarnessInputError as exc:
        raise HarnessInputError(f"--readme {readme_path}: {exc}") from None


# Each reporting kind's section (harness/kinds.py names each in its StudyKind row), in the order a
# reader asks: what is fastest, how it scales, what bounds it (the roofline follows the timing
# sections), what the effects and the skin cost, what accuracy costs, against a second code.
LADDER_SECTION = ReportSection("ladder", 10, ladder_report, lambda study, result, _: ladder_section(study, result),
                               _draw_ladder)
N_SWEEP_SECTION = ReportSection("n_sweep", 20, n_sweep_report,
                                lambda study, result, _: n_sweep_section(study, result), _draw_n_sweep)
THREAD_SECTION = ReportSection("thread_sweep", 30, thread_report,
                               lambda study, result, _: thread_section(study, result), _draw_threads)
BENCH_SECTION = ReportSection("bench", 40, bench_report,
                              lambda study, result, results: bench_section(study, result, _result(results, "n_sweep")),
                              _draw_bench)
EFFECT_SECTION = ReportSection("effect_sweep", 50, effect_report,
                               lambda study, result, _: effect_section(study, result), _draw_effects)
SKIN_SECTION = ReportSection("skin_sweep", 60, skin_report, lambda study, result, _: skin_section(study, result),
                             _draw_skin, coloured=False)
ACCURACY_SECTION = ReportSection("accuracy", 70, accuracy_report,
                                 lambda study, result, _: accuracy_section(study, result), _draw_accuracy,
                                 coloured=False, names_its_machine=True)
PEER_SECTION = ReportSection("peers", 80, lambda study: None, lambda study, result, _: peer_section(study, _table),
                             coloured=False, absent=lambda: peer_section(None, _table))
