"""Report plots, drawn with matplotlib's Agg canvas (no display, no pyplot state)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from harness.analysis.cases import SPHBENCH
from harness.files import write_atomically
from harness.analysis.fit import AmdahlFit, SlopeFit

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


Colours = Mapping[str, str]


def new_figure(size: tuple[float, float]) -> Figure:
    """A constrained-layout figure on its own Agg canvas. matplotlib is imported here, when a
    figure is drawn, not when the harness starts (with scipy, it made every command start in 3.7 s)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


# Paul Tol's "muted" palette (personal.sron.nl/~pault, 2021): nine colours that stay apart
# under every common colour-vision deficiency, and none of them black or grey, the colours of
# the guides and the roofs.
TOL_MUTED = ("#CC6677", "#332288", "#DDCC77", "#117733", "#88CCEE", "#882255", "#44AA99", "#999933", "#AA4499")
# A marker per variant beside its colour, so that two lines stay apart in grey print too.
VARIANT_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">", "p")


def colour_table(count: int) -> tuple:
    """Tol's nine muted colours, tab20's beyond nine lines."""
    import matplotlib

    return TOL_MUTED if count <= len(TOL_MUTED) else matplotlib.colormaps["tab20"].colors


def variant_colours(variants: Iterable[str]) -> dict[str, str]:
    """One colour per variant, in name order (colour_table): a report draws every figure with
    the one mapping, so a variant keeps its colour from plot to plot."""
    from matplotlib.colors import to_hex

    names = sorted({str(name) for name in variants})
    table = colour_table(len(names))
    return {name: to_hex(table[index % len(table)]) for index, name in enumerate(names)}


def variant_markers(variants: Iterable[str]) -> dict[str, str]:
    """One marker per variant, in name order, as variant_colours."""
    names = sorted({str(name) for name in variants})
    return {name: VARIANT_MARKERS[index % len(VARIANT_MARKERS)] for index, name in enumerate(names)}


def _colours(colours: Colours | None, variants: Iterable[str]) -> Colours:
    return colours if colours is not None else variant_colours(variants)


def load_mark(figure: Figure, mark: str | None) -> None:
    """A study measured under load says so on its figure, in red under the axes (the report's
    load check, harness/analysis/load.py): its times are not findings."""
    if mark:
        figure.supxlabel(mark, color="tab:red", fontsize="small")


def plot_n_sweep(
    frame: pd.DataFrame,
    fits: dict[str, SlopeFit],
    path: Path,
    title: str = "time per step vs particle count",
    colours: Colours | None = None,
    mark: str | None = None,
) -> None:
    """Log-log time per step vs n: every repetition, the median, the fit, O(n) and O(n^2) guides.

    `frame` needs columns variant, n, seconds_per_step (only rows to show);
    `fits` maps a variant to its fit and may miss variants that could not be fitted.
    """
    figure = new_figure((9.0, 5.0))
    axes = figure.add_subplot()
    palette = _colours(colours, frame["variant"] if not frame.empty else [])
    shapes = variant_markers(frame["variant"] if not frame.empty else [])
    for variant, rows in frame.groupby("variant", sort=True):
        colour = palette[str(variant)]
        fit = fits.get(variant)
        label = f"{variant}: slope {fit.slope:.2f} [{fit.ci_low:.2f}, {fit.ci_high:.2f}]" if fit else f"{variant}: not fitted"
        # One legend entry per variant: the points are every repetition, the
        # solid line their median, the dashed line the fit over its range.
        axes.scatter(rows["n"], rows["seconds_per_step"], s=16, alpha=0.55, color=colour, marker=shapes[str(variant)],
                     label=label)
        median = rows.groupby("n")["seconds_per_step"].median()
        axes.plot(median.index, median.to_numpy(), color=colour, linewidth=1.5)
        if fit is not None:
            ns = np.geomspace(fit.n_min, fit.n_max, 50)
            axes.plot(ns, fit.predict(ns), color=colour, linestyle="--", linewidth=1.2)
    _guides(axes, frame)
    _unfitted_band(axes, frame, fits)
    axes.set_xscale("log")
    axes.set_yscale("log")
    if not frame.empty:
        # The data's range, not the guides': an O(n^2) line from the largest n falls decades
        # below every point at the smallest.
        times = frame["seconds_per_step"][frame["seconds_per_step"] > 0]
        if len(times):
            axes.set_ylim(float(times.min()) / 2, float(times.max()) * 2)
    axes.set_xlabel("particles n")
    axes.set_ylabel("time per step [s]")
    min_ns = sorted({fit.min_n for fit in fits.values()})
    note = f" (fits over n >= {min_ns[0]:g})" if len(min_ns) == 1 else ""
    axes.set_title(title + note)
    axes.grid(True, which="both", alpha=0.25)
    if frame.empty:
        axes.text(0.5, 0.5, "no successful runs to plot", transform=axes.transAxes, ha="center")
    else:
        axes.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0),
                    title="points: runs; solid: median;\ndashed: fit (95% interval)", title_fontsize="small")
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=120))


def plot_ns_per_particle_step(summary: pd.DataFrame, path: Path, title: str, colours: Colours | None = None,
                              mark: str | None = None) -> None:
    """ns per particle-step against n, a line per variant (its median at each n, the median's
    interval as a band): the cost per particle that time per step hides, where the O(n)
    variants are flat lines apart rather than one squashed bundle."""
    figure = new_figure((9.0, 5.0))
    axes = figure.add_subplot()
    palette = _colours(colours, summary["variant"] if not summary.empty else [])
    shapes = variant_markers(summary["variant"] if not summary.empty else [])
    for variant, rows in summary.groupby("variant", sort=True):
        rows = rows.sort_values("n")
        colour = palette[str(variant)]
        scale = rows["ns_per_particle_step"] / rows["median"]
        # Error bars rather than bands: bands of eight variants overlap into one cloud.
        axes.errorbar(rows["n"], rows["ns_per_particle_step"],
                      yerr=[rows["ns_per_particle_step"] - rows["low"] * scale,
                            rows["high"] * scale - rows["ns_per_particle_step"]],
                      color=colour, marker=shapes[str(variant)], markersize=4, capsize=2, linewidth=1.2,
                      elinewidth=0.8, label=variant)
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("particles n")
    axes.set_ylabel("ns per particle-step (median, its 95% interval)")
    axes.set_title(title, fontsize="small")
    axes.grid(True, which="both", alpha=0.25)
    if summary.empty:
        axes.text(0.5, 0.5, "no successful runs to plot", transform=axes.transAxes, ha="center")
    else:
        axes.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=120))


def _guides(axes: Axes, frame: pd.DataFrame) -> None:
    """O(n) and O(n^2) lines through the median at the largest n, for reading slopes by eye."""
    if frame.empty:
        return
    largest = frame["n"].max()
    anchor = frame.loc[frame["n"] == largest, "seconds_per_step"].median()
    ns = np.geomspace(frame["n"].min(), largest, 50)
    for power, style in ((1, ":"), (2, "-.")):
        label = "O(n) guide" if power == 1 else "O(n^2) guide"
        axes.plot(ns, anchor * (ns / largest) ** power, color="grey", linestyle=style, linewidth=1.0, label=label)


def _unfitted_band(axes: Axes, frame: pd.DataFrame, fits: dict[str, SlopeFit]) -> None:
    """Shade the small-n range the fits leave out, so the reader sees why the curve bends there."""
    min_n = min((fit.min_n for fit in fits.values()), default=0.0)
    smallest = frame["n"].min() if not frame.empty else min_n
    if smallest < min_n:
        axes.axvspan(smallest * 0.9, min_n, color="grey", alpha=0.08, label=f"not fitted (n < {min_n:g})")


def plot_ladder(summary: pd.DataFrame, path: Path, colours: Colours | None = None, mark: str | None = None) -> None:
    """A panel per scheme: each variant's ns per particle-step (median, 95% interval) on each
    thread count, a bar each from 0, in the registry's order from the top."""
    schemes = list(dict.fromkeys(summary["scheme"]))
    figure = new_figure((10.0, 1.2 + 0.35 * summary.groupby("scheme").size().max()))
    panels = figure.subplots(1, len(schemes), squeeze=False)[0]
    palette = _colours(colours, summary["variant"])
    for axes, scheme in zip(panels, schemes):
        rows = summary[summary["scheme"] == scheme].reset_index(drop=True)
        positions = np.arange(len(rows))[::-1]
        error = [rows["median"] - rows["low"], rows["high"] - rows["median"]]
        bars = axes.barh(positions, rows["median"], xerr=error, capsize=3,
                         color=[palette[str(variant)] for variant in rows["variant"]])
        for bar, threads in zip(bars, rows["threads"]):
            if threads > 1:
                bar.set_hatch("//")
                bar.set_edgecolor("white")
        axes.set_yticks(positions, [f"{row.variant} ({row.threads} thr)" for row in rows.itertuples()])
        axes.set_xlabel("ns per particle-step")
        axes.set_title(f"{scheme}, n = {int(rows['n'].iloc[0])}")
        axes.grid(True, axis="x", alpha=0.3)
    figure.suptitle("median of the repetitions, 95% interval; hatched: more than one thread", fontsize="small")
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=120))


def plot_skin(summary: pd.DataFrame, choice: float, path: Path) -> None:
    """Against the skin, per scheme and variant: ns per particle-step (median, 95% interval)
    and the rebuild interval (timed steps per list build; none in the timed steps is drawn at
    the run's length, an open marker), the chosen skin marked."""
    figure = new_figure((10.0, 4.5))
    time_axes, interval_axes = figure.subplots(1, 2)
    for (scheme, variant), rows in summary.groupby(["scheme", "variant"], sort=True):
        rows = rows.sort_values("skin")
        label = f"{variant}, {scheme}"
        error = [rows["median"] - rows["low"], rows["high"] - rows["median"]]
        time_axes.errorbar(rows["skin"], rows["median"], yerr=error, marker="o", capsize=3, label=label)
        finite = np.isfinite(rows["rebuild_interval"])
        line, = interval_axes.plot(rows["skin"][finite], rows["rebuild_interval"][finite], marker="o", label=label)
        interval_axes.plot(rows["skin"][~finite], rows["steps"][~finite], marker="o", linestyle="none",
                           markerfacecolor="none", color=line.get_color())
    for axes in (time_axes, interval_axes):
        axes.axvline(choice, color="grey", linestyle=":", label=f"chosen skin {choice:g}")
        axes.set_xlabel("skin (fraction of h)")
        axes.grid(True, alpha=0.3)
        axes.legend(fontsize="x-small")
    time_axes.set_ylabel("ns per particle-step")
    time_axes.set_title("time (median, 95% interval)")
    interval_axes.set_yscale("log")
    interval_axes.set_ylabel("timed steps per list build")
    interval_axes.set_title("rebuild interval\n(open: no rebuild in the timed steps)", fontsize="medium")
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=120))


def plot_threads(summary: pd.DataFrame, amdahl: dict[str, AmdahlFit], cores: int, path: Path,
                 colours: Colours | None = None, mark: str | None = None) -> None:
    """Speedup (against each variant's own one-thread run) and efficiency vs threads,
    with the ideal line (the upper bound) and the fitted Amdahl curve."""
    figure = new_figure((10.0, 6.0))
    speedup_axes, efficiency_axes = figure.subplots(1, 2)
    parallel = summary[summary["parallel"]]
    top = max(int(summary["threads"].max()), 1)
    ideal = np.arange(1, top + 1)
    speedup_axes.plot(ideal, ideal, color="grey", linestyle=":", label="ideal (upper bound)")
    palette = _colours(colours, summary["variant"])
    for variant, rows in parallel.groupby("variant", sort=True):
        colour = palette[str(variant)]
        rows = rows.sort_values("threads")
        error = [rows["speedup_vs_own"] - rows["speedup_own_low"], rows["speedup_own_high"] - rows["speedup_vs_own"]]
        speedup_axes.errorbar(rows["threads"], rows["speedup_vs_own"], yerr=error, color=colour, marker="o",
                              capsize=3, label=f"{variant} (vs its 1 thread)")
        speedup_axes.plot(rows["threads"], rows["speedup_vs_best_serial"], color=colour, marker="s",
                          linestyle="--", label=f"{variant} (vs best serial)")
        fit = amdahl.get(variant)
        if fit is not None:
            ps = np.linspace(1, top, 100)
            speedup_axes.plot(ps, fit.speedup(ps), color=colour, linestyle="-.", linewidth=1,
                              label=f"{variant} Amdahl f = {fit.serial_fraction:.2f}")
        efficiency_axes.plot(rows["threads"], rows["efficiency_vs_own"], color=colour, marker="o",
                             label=f"{variant} (vs its 1 thread)")
    for axes in (speedup_axes, efficiency_axes):
        if top > cores:
            axes.axvspan(cores + 0.5, top + 0.5, color="red", alpha=0.06, label="oversubscribed")
        axes.set_xlabel("threads")
        axes.grid(True, alpha=0.3)
        # Below the axes: inside, a legend this long covers the curves.
        axes.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2)
    speedup_axes.set_ylabel("speedup")
    speedup_axes.set_title("speedup (median, 95% interval)")
    efficiency_axes.set_ylabel("parallel efficiency = speedup / threads")
    efficiency_axes.axhline(1.0, color="grey", linestyle=":")
    efficiency_axes.set_title("efficiency")
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=120))


def plot_phases(phases: pd.DataFrame, n: int, path: Path, mark: str | None = None) -> None:
    """Share of each phase in a step, one stacked bar per variant at one n, with
    the median milliseconds per step written above each bar (the totals differ by
    orders of magnitude between variants, so shares are what can be compared)."""
    figure = new_figure((7.0, 4.5))
    axes = figure.add_subplot()
    names = ("prepare", "density", "accel", "integrate")
    totals = phases[list(names)].sum(axis=1).to_numpy()
    bottom = np.zeros(len(phases))
    for index, phase in enumerate(names):
        share = 100 * phases[phase].to_numpy() / np.where(totals > 0, totals, 1)
        axes.bar(phases["variant"], share, bottom=bottom, color=f"C{index}", label=phase)
        bottom += share
    for position, total in enumerate(totals):
        axes.text(position, 101, f"{1e3 * total:.3g} ms", ha="center", va="bottom", fontsize="small")
    axes.set_ylim(0, 112)
    axes.set_ylabel("share of the step time [%] (medians)")
    axes.set_title(f"where the time goes at n = {n} (prepare = binning and sorting)")
    axes.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=120))


def plot_bench(summary: pd.DataFrame, path: Path, colours: Colours | None = None, mark: str | None = None) -> None:
    """ns per particle per kernel call against n, one panel per kernel, dam break; a variant's
    colour the same in every panel, dashed at more than one thread."""
    kernels = [k for k in ("rebin", "sort", "density", "accel", "integrate") if k in set(summary.get("kernel", []))]
    figure = new_figure((4.0 * max(len(kernels), 1), 4.0))
    axes_list = figure.subplots(1, max(len(kernels), 1), squeeze=False)[0]
    rows = summary[summary["scene"] == "dam_break"] if not summary.empty else summary
    palette = _colours(colours, rows["variant"].dropna() if not rows.empty else [])
    for axes, kernel in zip(axes_list, kernels):
        for (variant, threads), group in rows[rows["kernel"] == kernel].groupby(["variant", "threads"]):
            group = group.sort_values("n")
            axes.plot(group["n"], group["ns_per_particle"], marker="o", color=palette[str(variant)],
                      linestyle="-" if threads == 1 else "--",
                      label=f"{variant}" + (f" ({threads} threads)" if threads > 1 else ""))
        axes.set_xscale("log")
        axes.set_yscale("log")
        axes.set_title(kernel)
        axes.set_xlabel("particles n")
        axes.grid(True, which="both", alpha=0.25)
    axes_list[0].set_ylabel("ns per particle per call (median)")
    # One legend for every panel (a variant's colour is the same in each), beside them, off the data.
    entries: dict[str, object] = {}
    for axes in axes_list:
        handles, labels = axes.get_legend_handles_labels()
        entries.update(zip(labels, handles))
    if entries:
        labels = sorted(entries)
        figure.legend([entries[label] for label in labels], labels, fontsize="x-small", loc="outside right upper")
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))


def plot_effects(summary: pd.DataFrame, path: Path, colours: Colours | None = None, mark: str | None = None) -> None:
    """ns per particle-step per effect set, one panel per scheme, a bar per variant with
    its median interval."""
    schemes = list(dict.fromkeys(summary["scheme"])) if not summary.empty else []
    figure = new_figure((6.5 * max(len(schemes), 1), 5.5))
    axes_list = figure.subplots(1, max(len(schemes), 1), squeeze=False)[0]
    palette = _colours(colours, summary["variant"] if not summary.empty else [])
    for axes, scheme in zip(axes_list, schemes):
        rows = summary[summary["scheme"] == scheme]
        labels = list(dict.fromkeys(rows["effect_set"]))
        variants = list(dict.fromkeys(rows["variant"]))
        width = 0.8 / max(len(variants), 1)
        for index, variant in enumerate(variants):
            group = rows[rows["variant"] == variant].set_index("effect_set").reindex(labels)
            positions = np.arange(len(labels)) + (index - (len(variants) - 1) / 2) * width
            errors = np.vstack([group["ns_per_particle_step"] - group["low"], group["high"] - group["ns_per_particle_step"]])
            axes.bar(positions, group["ns_per_particle_step"], width, yerr=errors, capsize=2,
                     color=palette[str(variant)], label=variant)
        # Upright, so that long subset names stay clear of each other.
        axes.set_xticks(np.arange(len(labels)), labels, rotation=90, fontsize="small")
        axes.set_title(f"{scheme} dam break, n = {int(rows['n'].iloc[0])}")
        axes.set_ylabel("ns per particle-step (median, 95% interval)")
        axes.grid(True, axis="y", alpha=0.25)
        axes.legend(fontsize="x-small")
    load_mark(figure, mark)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))


MARKERS = ("o", "s", "^", "v", "P", "X")
PEER_MARKERS = ("D", "*", "h", "p")


def scheme_markers(rows: pd.DataFrame) -> dict[str, str]:
    """A marker per sphbench scheme in the rows, in name order, whatever the schemes are; a
    peer code's schemes (the code's name, or the peer's scheme: pysph-wcsph) take
    PEER_MARKERS, in name order too."""
    if rows.empty or "scheme" not in rows:
        return {}
    codes = rows["code"] if "code" in rows else pd.Series(SPHBENCH, index=rows.index)
    ours = sorted(set(rows.loc[codes == SPHBENCH, "scheme"].dropna()))
    markers = {scheme: MARKERS[index % len(MARKERS)] for index, scheme in enumerate(ours)}
    theirs = sorted(set(rows.loc[codes != SPHBENCH, "scheme"].dropna()))
    markers.update({scheme: PEER_MARKERS[index % len(PEER_MARKERS)] for index, scheme in enumerate(theirs)})
    return markers


# The knob whose series is a refinement path (every case's h, coarse to fine).
REFINEMENT_KNOB = "h"


def _front_line(rows: pd.DataFrame) -> pd.DataFrame:
    """The panel's own Pareto front over time and its error: by time, each run with less error
    than every faster one (a staircase down and to the right)."""
    ordered = rows.sort_values(["time", "magnitude"])
    best = ordered["magnitude"].cummin()
    return ordered[ordered["magnitude"] <= best]


def plot_accuracy(summary: pd.DataFrame, panels: list[tuple[str, str]], path: Path) -> None:
    """Per (case, error) panel, the error's magnitude against time to solution (log-log): a
    marker per scheme (PySPH's its own), a colour per code and knob, each refinement path (h)
    joined from coarse to fine, the panel's own Pareto front as a staircase, the case's front
    over time and all its errors ringed, blow-ups drawn as crosses at the top."""
    columns = min(max(len(panels), 1), 4)
    rows_of_panels = -(-max(len(panels), 1) // columns)
    figure = new_figure((4.6 * columns, 4.2 * rows_of_panels))
    axes_list = list(figure.subplots(rows_of_panels, columns, squeeze=False).ravel())
    for unused in axes_list[len(panels):]:
        unused.set_visible(False)
    # A colour per sphbench knob; a peer's runs in black, apart from every knob's colour.
    codes = summary["code"] if "code" in summary else pd.Series(SPHBENCH, index=summary.index)
    knobs = list(dict.fromkeys(summary.loc[codes == SPHBENCH, "knob"])) if not summary.empty else []
    table = colour_table(len(knobs))
    colours = {(SPHBENCH, knob): table[index % len(table)] for index, knob in enumerate(knobs)}
    colours.update({(code, knob): "black" for code, knob in zip(codes, summary["knob"]) if code != SPHBENCH})
    markers = scheme_markers(summary)
    for axes, (case, column) in zip(axes_list, panels):
        rows = summary[summary["case"] == case].assign(magnitude=lambda frame: frame[column].abs(),
                                                       code=codes)
        ok = rows[(rows["status"] == "ok") & (rows["magnitude"] > 0)]
        for (code, scheme, knob), group in ok.groupby(["code", "scheme", "knob"], sort=False):
            if knob == REFINEMENT_KNOB:
                # A refinement path, joined from coarse to fine: what each halving of h costs.
                path_rows = group.sort_values("h", ascending=False)
                axes.plot(path_rows["time"], path_rows["magnitude"], marker=markers[scheme],
                          color=colours[(code, knob)], markersize=5, linewidth=1.2)
            else:
                axes.scatter(group["time"], group["magnitude"], marker=markers[scheme],
                             color=colours[(code, knob)], s=30)
        staircase = _front_line(ok)
        if len(staircase):
            axes.step(staircase["time"], staircase["magnitude"], where="post", color="black", linewidth=0.9,
                      alpha=0.7, zorder=1)
        front = ok[ok["pareto"]]
        if not front.empty:
            axes.scatter(front["time"], front["magnitude"], s=110, facecolors="none", edgecolors="black",
                         linewidths=0.8)
        failed = rows[rows["status"] != "ok"]
        if not failed.empty and not ok.empty:
            axes.scatter(failed["time"].fillna(ok["time"].max()), np.full(len(failed), ok["magnitude"].max() * 2),
                         marker="x", color="red", label="blew up")
        axes.set_xscale("log")
        axes.set_yscale("log")
        axes.set_title(f"{case}: {column}", fontsize="small")
        axes.set_xlabel("time to solution [s]")
        axes.grid(True, which="both", alpha=0.25)
        _plain_log_ticks(axes)
    for axes in axes_list[::columns]:
        axes.set_ylabel("error (magnitude)")
    # Two short legends for every panel (a knob's colour and a scheme's marker are the same in
    # each), beside them, off the data: the knobs by colour, the schemes by marker.
    from matplotlib.lines import Line2D

    shown = summary[summary["status"] == "ok"] if not summary.empty else summary
    by_colour = [Line2D([], [], color=colour, marker="o", linestyle="-" if knob == REFINEMENT_KNOB else "",
                        label=(f"{knob} (refinement path)" if knob == REFINEMENT_KNOB else knob)
                        if code == SPHBENCH else f"{code}: {knob}")
                 for (code, knob), colour in colours.items()
                 if not shown.empty and ((codes.loc[shown.index] == code) & (shown["knob"] == knob)).any()]
    by_marker = [Line2D([], [], color="grey", marker=marker, linestyle="", label=scheme)
                 for scheme, marker in markers.items()]
    by_marker += [Line2D([], [], color="black", linewidth=0.9, label="Pareto front (this error)"),
                  Line2D([], [], marker="o", markersize=9, markerfacecolor="none", color="black", linestyle="",
                         label="Pareto front (all errors)"),
                  Line2D([], [], marker="x", color="red", linestyle="", label="blew up")]
    if by_colour:
        figure.legend(handles=by_colour, fontsize="x-small", loc="outside right upper", title="knob (colour)",
                      title_fontsize="x-small")
        figure.legend(handles=by_marker, fontsize="x-small", loc="outside right lower",
                      title="scheme (marker)", title_fontsize="x-small")
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))


def _plain_log_ticks(axes: Axes) -> None:
    """Log axes whose labels never run into each other: where an axis spans less than two
    decades, its labels are 1, 2 and 5 times the powers of ten as plain numbers, and minor
    ticks carry no label; wider axes keep one label per decade."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis, (low, high) in ((axes.xaxis, axes.get_xlim()), (axes.yaxis, axes.get_ylim())):
        if low <= 0 or high <= 0:
            continue
        axis.set_minor_formatter(NullFormatter())
        if np.log10(high / low) < 2:
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))


def plot_convergence(summary: pd.DataFrame, convergence: pd.DataFrame, panels: list[tuple[str, str]],
                     path: Path) -> None:
    """Each (case, error) along h, a line per scheme, one point per resolution, with the
    least-squares order in the legend and its t-interval where 4 or more resolutions give one."""
    rows = summary[(summary["knob"] == "h") & (summary["status"] == "ok")]
    lines = sum(len(rows[rows["case"] == case].groupby("scheme")) for case, _ in panels)
    # Tall enough for the legend beside the axes: a line per entry.
    figure = new_figure((11.0, max(4.8, 1.2 + 0.2 * lines)))
    axes = figure.add_subplot()
    orders = ({(row["case"], row["scheme"], row["measure"]): row for _, row in convergence.iterrows()}
              if not convergence.empty else {})
    index = 0
    markers = scheme_markers(rows)
    # A colour per line, none used twice (tab20 beyond ten lines).
    table = colour_table(lines)
    for case, column in panels:
        for scheme, group in rows[rows["case"] == case].groupby("scheme", sort=False):
            group = group.assign(magnitude=group[column].abs()).sort_values("h")
            group = group[group["magnitude"] > 0]
            if group.empty:
                continue
            fit = orders.get((case, scheme, column))
            label = f"{case} {column}, {scheme}"
            if fit is not None:
                label += f": order {fit['order']:.2f}" + (f" [{fit['low']:.2f}, {fit['high']:.2f}]"
                                                          if np.isfinite(fit["low"]) else " (no interval)")
            axes.plot(group["h"], group["magnitude"], marker=markers[scheme],
                      color=table[index % len(table)], label=label)
            index += 1
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("h")
    axes.set_ylabel("error (magnitude)")
    axes.set_title("error against resolution (least squares; 95% t-intervals from 4 resolutions)",
                   fontsize="small")
    axes.grid(True, which="both", alpha=0.25)
    if index:
        axes.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        axes.text(0.5, 0.5, "no case ran along h", transform=axes.transAxes, ha="center")
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))


def plot_tank_energy(curves: list[tuple[str, np.ndarray, np.ndarray]], window_from: float, path: Path) -> None:
    """The still tank's kinetic energy against time, one line per resolution (label, t, E),
    the measurement window shaded."""
    figure = new_figure((6.5, 4.0))
    axes = figure.add_subplot()
    for index, (label, times, energy) in enumerate(curves):
        axes.plot(times[1:], energy[1:], color=f"C{index % 10}", label=label)
    if curves:
        axes.axvspan(window_from, max(float(times[-1]) for _, times, _ in curves), color="grey", alpha=0.15,
                     label="pressure measured")
    axes.set_yscale("log")
    axes.set_xlabel("t [s]")
    axes.set_ylabel("kinetic energy [J/m]")
    axes.set_title("still tank: the start-up slosh and where the pressure is measured", fontsize="small")
    axes.grid(True, which="both", alpha=0.25)
    axes.legend(fontsize="x-small")
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))


def plot_dam_break_strip(strips: list[tuple[np.ndarray, dict]], path: Path) -> None:
    """A row of dam-break frames per scheme at the experiment's times: the measured (connected)
    front as a solid line, Martin & Moyce's at that time dashed."""
    columns = max(len(frames) for frames, _ in strips)
    figure = new_figure((3.0 * columns, 2.6 * len(strips)))
    grid = figure.subplots(len(strips), columns, squeeze=False)
    for row, (frames, meta) in zip(grid, strips):
        width = meta["column_width"]
        wall, height = meta.get("wall", 0.0), meta.get("column_height", width)
        heights = meta.get("height_H", [None] * len(frames))
        measured_h = meta.get("experiment_H", [None] * len(frames))
        for axes, frame, t, front, experiment, residual, residual_experiment in zip(
                row, frames, meta["T"], meta["front_Z"], meta["experiment_Z"], heights, measured_h):
            axes.scatter(frame["x"], frame["y"], s=1, color="C0")
            axes.axvline(wall + front * width, color="black", linewidth=1, label="front Z")
            if experiment is not None:
                axes.axvline(wall + experiment * width, color="red", linestyle="--", linewidth=1,
                             label="Martin & Moyce Z")
            if residual is not None:
                axes.plot([wall, wall + 0.15], [residual * height] * 2, color="black", linewidth=1.5,
                          label="residual H")
            if residual_experiment is not None:
                axes.plot([wall, wall + 0.15], [residual_experiment * height] * 2, color="red", linestyle="--",
                          linewidth=1.5, label="Martin & Moyce H")
            axes.set_xlim(0, 1)
            axes.set_ylim(0, 1)
            axes.set_aspect("equal")
            # The values in the title and one legend for the figure: a legend in the panel
            # would cover the front it names.
            values = f"Z {front:.2f}" + (f" ({experiment:.2f})" if experiment is not None else "")
            if residual is not None:
                values += f", H {residual:.2f}" + (f" ({residual_experiment:.2f})"
                                                  if residual_experiment is not None else "")
            axes.set_title(f"{meta['scheme']} h = {meta['h']:g}, T = {t:.2f}\n{values}", fontsize="x-small")
    handles, labels = grid[0][0].get_legend_handles_labels()
    if handles:
        figure.legend(handles, [f"{label} (Martin & Moyce in brackets)" if label == "front Z" else label
                                for label in labels], fontsize="x-small", loc="outside lower center",
                      ncols=len(handles))
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=100))


def plot_drop(frame: np.ndarray, meta: dict, path: Path) -> None:
    """The elliptical drop's last frame with the exact ellipse of Monaghan's ODE over it."""
    figure = new_figure((4.0, 5.5))
    axes = figure.add_subplot()
    axes.scatter(frame["x"], frame["y"], s=1, color="C0", label="particles")
    angle = np.linspace(0, 2 * np.pi, 200)
    axes.plot(meta["minor"] * np.cos(angle), meta["major"] * np.sin(angle), color="red", linewidth=1,
              label=f"exact: {meta['minor']:.3f} x {meta['major']:.3f}")
    if "measured_minor" in meta:
        axes.plot(meta["measured_minor"] * np.cos(angle), meta["measured_major"] * np.sin(angle), color="black",
                  linewidth=1, linestyle="--",
                  label=f"second moments: {meta['measured_minor']:.3f} x {meta['measured_major']:.3f}")
    axes.set_aspect("equal")
    axes.set_title(f"elliptical drop, h = {meta['h']:g}, t = {meta['t']:.4f}", fontsize="small")
    # Below the axes: inside, it covers the drop's tip.
    axes.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.06))
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=100))


def plot_roofline(roofs: pd.DataFrame, points: pd.DataFrame, precision: str, path: Path,
                  colours: Colours | None = None) -> None:
    """Log-log GFLOP/s against arithmetic intensity (flop/byte): per measured thread count the
    bandwidth slope and the flat peak (harness/analysis/roofline.py machine_roofs: kernel, precision,
    threads, rate), the scalar ceiling dotted where measured, and each variant x scheme x
    threads point (harness/analysis/roofline.py roofline_report's points), labelled."""
    figure = new_figure((12.0, 7.5))
    axes = figure.add_subplot()
    intensities = points["intensity"].to_numpy(dtype=float) if not points.empty else np.array([])
    intensities = intensities[np.isfinite(intensities) & (intensities > 0)]
    ridges = []
    triad = roofs[roofs["kernel"] == "triad"] if not roofs.empty else roofs
    for row in triad.itertuples(index=False):
        peak = roofs[(roofs["kernel"] == "peak_fma") & (roofs["precision"] == precision)
                     & (roofs["threads"] == row.threads)]
        if not peak.empty:
            ridges.append(float(peak["rate"].iloc[0]) / row.rate)
    low = min([*intensities, *ridges, 1.0]) / 4
    high = max([*intensities, *ridges, 1.0]) * 4
    x = np.geomspace(low, high, 200)
    # The roofs in greys, so that the variants' colours stay theirs.
    roof_lines: list[Any] = []
    for index, row in enumerate(triad.sort_values("threads").itertuples(index=False)):
        colour = ("black", "dimgray", "darkgray")[min(index, 2)]
        threads = f"{row.threads} thread{'s' if row.threads > 1 else ''}"
        peak = roofs[(roofs["kernel"] == "peak_fma") & (roofs["precision"] == precision)
                     & (roofs["threads"] == row.threads)]
        bandwidth = row.rate / 1e9
        if peak.empty:
            roof_lines += axes.plot(x, x * bandwidth, color=colour, linewidth=1.5,
                                    label=f"{threads}: triad {bandwidth:.3g} GB/s")
            continue
        top = float(peak["rate"].iloc[0]) / 1e9
        roof_lines += axes.plot(x, np.minimum(top, x * bandwidth), color=colour, linewidth=1.8,
                                linestyle="-" if row.threads == 1 else "--",
                                label=f"{threads}: triad {bandwidth:.3g} GB/s, {precision} FMA peak {top:.3g} GFLOP/s")
        # The cache levels' slopes, thinner, up to the same peak.
        for kernel, level, style in (("triad_l2", "L2", (0, (3, 1, 1, 1, 1, 1))), ("triad_l3", "L3", "-.")):
            cache = roofs[(roofs["kernel"] == kernel) & (roofs["threads"] == row.threads)]
            if not cache.empty:
                rate = float(cache["rate"].iloc[0]) / 1e9
                roof_lines += axes.plot(x, np.minimum(top, x * rate), color=colour, linewidth=0.9, linestyle=style,
                                        label=f"{threads}: {level} triad {rate:.3g} GB/s")
        scalar = roofs[(roofs["kernel"] == "peak_scalar") & (roofs["precision"] == precision)
                       & (roofs["threads"] == row.threads)]
        if not scalar.empty:
            ceiling = float(scalar["rate"].iloc[0]) / 1e9
            roof_lines += axes.plot(x, np.minimum(ceiling, x * bandwidth), color=colour, linewidth=1.0,
                                    linestyle=":", label=f"{threads}: scalar mul+add ceiling {ceiling:.3g} GFLOP/s")
    markers = scheme_markers(points)
    palette = _colours(colours, points["variant"] if not points.empty else [])
    # Each point is named in a legend beside the axes, never by a label that could sit on another.
    named = []
    mixes: list[float] = []
    # Points of several studies (n sweep, thread sweep, ladder) are told apart by their size
    # and named by their study in the legend.
    sources = list(dict.fromkeys(points["source"])) if "source" in points.columns else []
    sizes = {source: 40 + 45 * index for index, source in enumerate(sources)}
    for row in points.sort_values(["variant", "scheme", "threads"]).itertuples(index=False):
        if not (np.isfinite(row.intensity) and row.achieved_gflops > 0):
            continue
        colour = palette[str(row.variant)]
        source = getattr(row, "source", "")
        named.append(axes.scatter([row.intensity], [row.achieved_gflops], s=sizes.get(source, 40),
                                  marker=markers[row.scheme], color=colour if row.threads == 1 else "none",
                                  edgecolors=colour, linewidths=1.4, zorder=3, alpha=0.85))
        # Its own compute roof, from its instruction mix: a dash above it, joined by a thin line.
        mix = getattr(row, "mix_gflops", float("nan"))
        if np.isfinite(mix) and mix > 0:
            axes.plot([row.intensity, row.intensity], [row.achieved_gflops, mix], color=colour, linewidth=0.6,
                      alpha=0.5, zorder=2)
            axes.scatter([row.intensity], [mix], s=120, marker="_", color=colour, linewidths=1.6, zorder=3)
            mixes.append(mix)
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("arithmetic intensity [flop / byte] (model)")
    axes.set_ylabel("GFLOP/s")
    axes.set_title(f"roofline ({precision}): points are the model's flops over the measured time per "
                   "particle-step, each under\nthe roof of the memory level its working set fits; filled 1 thread, "
                   "hollow more"
                   + ("\na dash: the point's own instruction-mix roof (square roots, divides)" if mixes else ""),
                   fontsize="small")
    axes.grid(True, which="both", alpha=0.25)
    if triad.empty and points.empty:
        axes.text(0.5, 0.5, "nothing to plot", transform=axes.transAxes, ha="center")
    roofs_legend = None
    if not triad.empty:
        # Lower right: past the ridge, under the peaks, where no pair loop's point falls.
        roofs_legend = axes.legend(handles=roof_lines, fontsize="x-small", loc="lower right",
                                   title="roofs", title_fontsize="x-small")
    if named:
        # Three short legends, not one entry per point: variants by colour, schemes by marker,
        # threads by fill (and the studies by size).
        from matplotlib.lines import Line2D

        shown = points[np.isfinite(points["intensity"]) & (points["achieved_gflops"] > 0)]
        by_colour = [Line2D([], [], linestyle="", marker="o", color=palette[str(variant)], label=str(variant))
                     for variant in sorted(set(shown["variant"].astype(str)))]
        by_marker = [Line2D([], [], linestyle="", marker=markers[scheme], color="black", markerfacecolor="none",
                            label=str(scheme)) for scheme in sorted(set(shown["scheme"]))]
        by_fill = [Line2D([], [], linestyle="", marker="o", color="black", label="1 thread"),
                   Line2D([], [], linestyle="", marker="o", color="black", markerfacecolor="none",
                          label="more threads")]
        by_fill += [Line2D([], [], linestyle="", marker="o", color="grey", markersize=np.sqrt(sizes[source]),
                           label=str(source)) for source in sources if len(sources) > 1]
        legends = [axes.legend(handles=by_colour, fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0),
                               title="variant", title_fontsize="x-small"),
                   axes.legend(handles=by_marker, fontsize="x-small", loc="center left", bbox_to_anchor=(1.01, 0.45),
                               title="scheme", title_fontsize="x-small"),
                   axes.legend(handles=by_fill, fontsize="x-small", loc="lower left", bbox_to_anchor=(1.01, 0.0),
                               title="threads, study", title_fontsize="x-small")]
        for legend in legends[:-1]:
            axes.add_artist(legend)
        if roofs_legend is not None:
            axes.add_artist(roofs_legend)
    write_atomically(Path(path), lambda tmp: figure.savefig(tmp, format="png", dpi=110))
