"""`sphbench compare`'s outputs: the terminal table (rich), the plot of each point's ratio
with its interval, and the Markdown section (reports/COMPARE.md), all from one Comparison
(harness/analysis/comparison.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from harness.analysis.comparison import MATCH_KEYS, Comparison
from harness.files import write_atomically, write_text_atomically
from harness.report.plot import new_figure

VERDICT_STYLES = {"slower": "bold red", "faster": "bold green", "no change": ""}


def _shown_keys(points: pd.DataFrame) -> list[str]:
    """The variant, n, and the other match keys that tell the points apart."""
    return ["variant", *(key for key in MATCH_KEYS if key != "variant" and key in points and (
        points[key].astype(str).nunique() > 1 or (key == "n" and points[key].astype(str).ne("").any())))]


def _label(row: pd.Series, keys: list[str]) -> str:
    return " ".join(f"{row[key]}" if key == "variant" else f"{key}={row[key]}" for key in keys)


def named_points(points: pd.DataFrame, among: pd.DataFrame) -> str:
    """`points` (rows of a comparison's table) each by the keys that tell it apart among all
    the table's points `among`, with its ratio and interval, for a one-line message:
    'gather scene=dam_break_wcsph n=164836 1.21x [1.18, 1.25]; ...'."""
    keys = _shown_keys(among)
    return "; ".join(f"{_label(row, keys)} {row['ratio']:.3g}x [{row['low']:.3g}, {row['high']:.3g}]"
                     for _, row in points.iterrows())


def header_lines(comparison: Comparison) -> list[str]:
    """Who is A and who is B: the study, the machine, the commit and the build, never hidden."""
    lines = []
    for name, side in (("A", comparison.a), ("B", comparison.b)):
        dirty = " (dirty)" if side.get("dirty") else ""
        lines.append(f"{name}: {side['study']} ({side['kind']}), {side['cpu_model']}, commit "
                     f"{str(side['commit'])[:12]}{dirty}, {side['compiler']} {side['flags']}")
    return lines


def _interval(row: pd.Series) -> str:
    if not (np.isfinite(row["low"]) and np.isfinite(row["high"])):
        return "too few runs"
    return f"[{row['low']:.3f}, {row['high']:.3f}]"


def print_table(comparison: Comparison, console: Console | None = None) -> None:
    """The comparison on the terminal: the header, one row per point, the notes."""
    # A pipe or a CI log gets a wide table rather than 80 wrapped columns.
    console = console or Console(highlight=False, width=None if sys.stdout.isatty() else 160)
    for line in header_lines(comparison):
        console.print(line, soft_wrap=True)
    points = comparison.points
    keys = _shown_keys(points)
    title = "B / A, ns per particle-step" + (", paired by repetition" if comparison.paired else "")
    table = Table(title=f"{title} (threshold {comparison.threshold:.0%})")
    runs, test = _runs_and_test(comparison)
    for column in ("point", runs, "median A", "median B", "B/A (pairs, HL)" if comparison.paired else "B/A",
                   f"95% interval (HL{', paired' if comparison.paired else ''})", test, "verdict"):
        table.add_column(column, justify="left" if column in ("point", "verdict") else "right")
    for _, row in points.iterrows():
        count = f"{row['samples_a']}" if comparison.paired else f"{row['samples_a']}/{row['samples_b']}"
        table.add_row(_label(row, keys), count, f"{row['median_a']:.4g}",
                      f"{row['median_b']:.4g}", f"{row['ratio']:.3f}", _interval(row), f"{row['p_value']:.3g}",
                      f"[{VERDICT_STYLES[row['verdict']]}]{row['verdict']}[/]" if VERDICT_STYLES[row["verdict"]]
                      else row["verdict"])
    console.print(table)
    for note in comparison.notes:
        console.print(f"note: {note}", soft_wrap=True)


def _runs_and_test(comparison: Comparison) -> tuple[str, str]:
    return ("pairs", "p (signed rank)") if comparison.paired else ("runs A/B", "p")


def markdown(comparison: Comparison, plot_name: str | None = None) -> str:
    """The comparison as a report section."""
    points = comparison.points
    keys = _shown_keys(points)
    lines = ["## B against A\n", *[f"- {line}" for line in header_lines(comparison)], ""]
    if comparison.paired:
        pairs = ("one of each build back to back" if comparison.sides_are == "build" else
                 f"each repetition of the study ran every {comparison.sides_are} of a point in turn")
        lines.append(f"Per point, the medians of ns per particle-step; the runs pair by repetition ({pairs}), "
                     f"so B/A is the Hodges-Lehmann estimate of the pairs' ratios (the median "
                     f"of their Walsh averages) with its distribution-free 95% interval (from the Wilcoxon "
                     f"signed-rank statistic, its exact coverage at or above 95%), and p the two-sided signed-rank "
                     f"test; `slower` or `faster` where p < 0.05 and the ratio is beyond the "
                     f"{comparison.threshold:.0%} threshold.\n")
    else:
        lines.append(f"Per point, B's median over A's of ns per particle-step, the Hodges-Lehmann ratio's "
                     f"distribution-free 95% interval (from the Mann-Whitney U, its exact coverage at or above 95%) "
                     f"and the two-sided Mann-Whitney p; `slower` or `faster` where p < 0.05 and the ratio is beyond "
                     f"the {comparison.threshold:.0%} threshold.\n")
    if plot_name:
        lines.append(f"![B over A]({plot_name})\n")
    runs, test = _runs_and_test(comparison)
    lines.append(f"| point | {runs} | median A | median B | B/A | 95% interval | {test} | verdict |")
    lines.append("|---|---:|---:|---:|---:|---|---:|---|")
    for _, row in points.iterrows():
        count = row['samples_a'] if comparison.paired else f"{row['samples_a']}/{row['samples_b']}"
        lines.append(f"| {_label(row, keys)} | {count} | {row['median_a']:.4g} | "
                     f"{row['median_b']:.4g} | {row['ratio']:.3f} | {_interval(row)} | {row['p_value']:.3g} | "
                     f"{row['verdict']} |")
    lines += [f"\nNote: {note}." for note in comparison.notes]
    return "\n".join(lines) + "\n"


def write_markdown(comparison: Comparison, path: Path, plot_name: str | None) -> None:
    write_text_atomically(Path(path), "# sphbench comparison\n\n" + markdown(comparison, plot_name))


def plot_comparison(comparison: Comparison, path: Path) -> None:
    """Each point's B/A ratio (log scale) with its interval, 1 and the threshold marked."""
    points = comparison.points
    keys = _shown_keys(points)
    height = max(2.5, 0.28 * len(points) + 1.5)
    figure = new_figure((8.0, height))
    axes = figure.add_subplot()
    y = np.arange(len(points))
    colours = {"slower": "tab:red", "faster": "tab:green", "no change": "tab:gray"}
    for index, (_, row) in enumerate(points.iterrows()):
        colour = colours[row["verdict"]]
        if np.isfinite(row["low"]) and np.isfinite(row["high"]):
            axes.plot([row["low"], row["high"]], [index, index], color=colour, linewidth=2)
        axes.plot([row["ratio"]], [index], marker="o", color=colour)
    axes.axvline(1.0, color="black", linewidth=0.8)
    for bound in (1 + comparison.threshold, 1 / (1 + comparison.threshold)):
        axes.axvline(bound, color="black", linewidth=0.6, linestyle=":")
    axes.set_yticks(y, [_label(row, keys) for _, row in points.iterrows()], fontsize="x-small")
    axes.invert_yaxis()
    axes.set_xscale("log")
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda value, _: f"{value:g}")
    axes.xaxis.set_major_formatter(plain)
    axes.xaxis.set_minor_formatter(plain)
    axes.tick_params(axis="x", which="minor", labelsize="x-small")
    values = pd.concat([points["ratio"], points["low"], points["high"]]).replace([np.inf, -np.inf], np.nan).dropna()
    if not values.empty:
        low, high = float(values.min()), float(values.max())
        low, high = min(low, 1 / (1 + comparison.threshold)), max(high, 1 + comparison.threshold)
        pad = math.exp(0.05 * (math.log(high) - math.log(low)))
        axes.set_xlim(low / pad, high * pad)
    dots = "the pairs' Hodges-Lehmann ratio" if comparison.paired else "ratio of medians"
    axes.set_xlabel(f"B / A, ns per particle-step (dots: {dots}; bars: 95% interval)")
    loaded = [note for note in comparison.notes if note.startswith("measured under load")]
    axes.set_title(f"{comparison.b['study']} over {comparison.a['study']}"
                   + ("\nMEASURED UNDER LOAD: these verdicts are not findings" if loaded else ""),
                   fontsize="small", color="tab:red" if loaded else "black")
    axes.grid(True, axis="x", which="both", alpha=0.25)
    from matplotlib.lines import Line2D

    axes.legend(handles=[Line2D([], [], color=colour, marker="o", label=verdict)
                         for verdict, colour in colours.items()], fontsize="x-small", loc="upper left",
                bbox_to_anchor=(1.01, 1.0), title="verdict", title_fontsize="x-small")
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))
