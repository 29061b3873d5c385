"""Every figure `make report` draws, from the pinned studies, is rendered and its text read
back: no two pieces of text (titles, labels, tick labels, legend entries) overlap, and every
piece lies inside the figure. matplotlib's own text bounding boxes are the measure."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import pytest

# Boxes that overlap by at most this many pixels each way touch, not collide (antialiasing).
TOUCH_PIXELS = 1.0


def _texts(figure):
    """(label, bounding box) of each visible, non-empty piece of text the figure drew."""
    from matplotlib.text import Text

    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    # A tick's label is drawn only where the tick is in the axis' view: the others exist unseen.
    unseen = set()
    for axes in figure.axes:
        for axis in (axes.xaxis, axes.yaxis):
            drawn = {id(tick) for tick in axis._update_ticks()}
            for tick in [*axis.majorTicks, *axis.minorTicks]:
                if id(tick) not in drawn:
                    unseen.update({id(tick.label1), id(tick.label2)})
    found = []
    for text in figure.findobj(Text):
        content = text.get_text().strip()
        if (not content or not text.get_visible() or id(text) in unseen
                or (text.axes is not None and not text.axes.get_visible())):
            continue
        box = text.get_window_extent(renderer)
        if box.width > 0 and box.height > 0:
            found.append((content, box))
    return found


def _collisions(figure) -> list[tuple[str, str]]:
    texts = _texts(figure)
    hits = []
    for (first, a), (second, b) in combinations(texts, 2):
        width = min(a.x1, b.x1) - max(a.x0, b.x0)
        height = min(a.y1, b.y1) - max(a.y0, b.y0)
        if width > TOUCH_PIXELS and height > TOUCH_PIXELS:
            hits.append((first, second))
    return hits


def _outside(figure) -> list[str]:
    frame = figure.bbox
    return [content for content, box in _texts(figure)
            if box.x0 < frame.x0 - TOUCH_PIXELS or box.x1 > frame.x1 + TOUCH_PIXELS
            or box.y0 < frame.y0 - TOUCH_PIXELS or box.y1 > frame.y1 + TOUCH_PIXELS]


@pytest.fixture(scope="module")
def report_figures(tmp_path_factory) -> dict[str, object]:
    """Each figure of `sphbench report` over the pinned studies (results/baseline.toml), by
    the file it was saved as."""
    import harness.report.comparison as comparison_plots
    import harness.report.plot as plots
    from harness.cli import main

    drawn: dict[str, object] = {}
    made = plots.new_figure

    def recording(size):
        figure = made(size)
        original = figure.savefig

        def save(target, *args, **kwargs):
            # Saved to a temporary '.NAME.png.XXXX.tmp' beside the file, then renamed.
            name = Path(str(getattr(target, "name", target))).name
            drawn[name.lstrip(".").split(".tmp")[0].rsplit(".", 1)[0]] = figure
            return original(target, *args, **kwargs)

        figure.savefig = save
        return figure

    patch = pytest.MonkeyPatch()
    patch.setattr(plots, "new_figure", recording)
    patch.setattr(comparison_plots, "new_figure", recording)
    try:
        assert main(["report", "--reports-dir", str(tmp_path_factory.mktemp("report"))]) == 0
    finally:
        patch.undo()
    return drawn


def test_the_report_draws_its_figures(report_figures) -> None:
    names = set(report_figures)
    assert len(names) >= 8, names


def test_no_text_of_a_figure_overlaps_another(report_figures) -> None:
    failures = {name: _collisions(figure) for name, figure in report_figures.items()}
    failures = {name: hits[:5] for name, hits in failures.items() if hits}
    assert not failures, failures


def test_no_text_of_a_figure_leaves_it(report_figures) -> None:
    failures = {name: _outside(figure)[:5] for name, figure in report_figures.items() if _outside(figure)}
    assert not failures, failures


def test_the_check_finds_overlapping_text() -> None:
    """The measure can fail: two labels drawn on the same spot collide."""
    from harness.report.plot import new_figure

    figure = new_figure((4.0, 3.0))
    axes = figure.add_subplot()
    axes.text(0.5, 0.5, "one label here")
    axes.text(0.5, 0.5, "another label here")
    assert ("one label here", "another label here") in _collisions(figure)
