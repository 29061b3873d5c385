"""Report plots, drawn with matplotlib's Agg canvas (no display, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from harness.files import write_atomically
from harness.fit import SlopeFit


def plot_n_sweep(
    frame: pd.DataFrame,
    fits: dict[str, SlopeFit],
    path: Path,
    title: str = "time per step vs particle count",
) -> None:
    """Log-log time per step vs n: every repetition, the median, the fit, O(n) and O(n^2) guides.

    `frame` needs columns variant, n, seconds_per_step (only rows to show);
    `fits` maps a variant to its fit and may miss variants that could not be fitted.
    """
    figure = Figure(figsize=(9.0, 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    palette = [f"C{index}" for index in range(10)]
    for index, (variant, rows) in enumerate(frame.groupby("variant", sort=True)):
        colour = palette[index % len(palette)]
        fit = fits.get(variant)
        label = f"{variant}: slope {fit.slope:.2f} [{fit.ci_low:.2f}, {fit.ci_high:.2f}]" if fit else f"{variant}: not fitted"
        # One legend entry per variant: the points are every repetition, the
        # solid line their median, the dashed line the fit over its range.
        axes.scatter(rows["n"], rows["seconds_per_step"], s=14, alpha=0.45, color=colour, label=label)
        median = rows.groupby("n")["seconds_per_step"].median()
        axes.plot(median.index, median.to_numpy(), color=colour, linewidth=1.5)
        if fit is not None:
            ns = np.geomspace(fit.n_min, fit.n_max, 50)
            axes.plot(ns, fit.predict(ns), color=colour, linestyle="--", linewidth=1.2)
    _guides(axes, frame)
    _unfitted_band(axes, frame, fits)
    axes.set_xscale("log")
    axes.set_yscale("log")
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
