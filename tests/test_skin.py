"""The skin study (harness/studies/skin.py, harness/analysis/skin.py): a tiny run end to end
through the command, its counts and the report's section; the choice of skin on made-up
summaries; and bad input as one line."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from harness.analysis.skin import skin_choice, skin_summary
from harness.study import StudyError


def test_a_tiny_skin_study_end_to_end(tmp_path: Path, harness, registry) -> None:
    """Both schemes from a developed state, two skins: skin 0 rebuilds every timed step of a
    moving flow, a skin of h far less often; neither checks fewer pairs than it finds; every
    repetition counts the same lists; the developed states stay in the folder and the report
    has the section and its plot."""
    done = harness("sweep-skin", "--spacing", "0.02", "--repetitions", "2", "--skins", "0,1", "--develop-time",
                   "0.05", "--steps", "12", "--results-dir", tmp_path, "--no-progress")
    assert done.returncode == 0, done.stderr
    folder = next(tmp_path.glob("skin-*"))
    assert {"dam_break-developed.npy", "dam_break_wcsph-developed.npy"} <= {path.name for path in folder.iterdir()}
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["complete"] and set(meta["settings"]["developed"]) == {"dam_break", "dam_break_wcsph"}
    runs = pd.read_csv(folder / "runs.csv")
    assert len(runs) == 2 * 2 * 2 * len(registry.skinned()) and (runs["status"] == "ok").all()
    summary = skin_summary(runs)
    for _, rows in summary.groupby(["scheme", "variant"]):
        still, wide = rows.set_index("skin").loc[0.0], rows.set_index("skin").loc[1.0]
        assert still["list_builds"] == still["steps"] == 12
        assert wide["list_builds"] < still["list_builds"]
        assert wide["checked_per_real"] >= 1 and still["checked_per_real"] >= 1
    # the list builds' own checks are some of the candidates (none without a build in the timed
    # steps), fewer per step with the wider skin
    assert ((runs["list_candidates"] > 0) == (runs["list_builds"] > 0)).all()
    assert (runs["list_candidates"] < runs["pair_candidates"]).all()
    per_step = (runs["list_candidates"] / runs["steps"]).groupby([runs["scheme"], runs["variant"], runs["skin"]]).max()
    for (scheme, variant), rows in per_step.groupby(level=[0, 1]):
        assert rows.xs(1.0, level=2).iloc[0] < rows.xs(0.0, level=2).iloc[0], (scheme, variant)
    report = tmp_path / "report"
    made = harness("report", "--skin", folder, "--reports-dir", report)
    assert made.returncode == 0, made.stderr
    text = (report / "REPORT.md").read_text()
    assert "## Verlet skin" in text and "**Skin chosen:" in text and (report / "skin.png").stat().st_size > 0


def _summary(times: dict[tuple[str, float], float]) -> pd.DataFrame:
    return pd.DataFrame([dict(scheme=scheme, variant="verlet", skin=skin, median=median)
                         for (scheme, skin), median in times.items()])


def test_the_skin_chosen_has_the_least_worst_slowdown() -> None:
    """0.2 is neither scheme's fastest, but the worst it costs (1.05x) is less than 0.1's
    (1.5x on wcsph) or 0.5's (1.6x on the reference)."""
    summary = _summary({("reference", 0.1): 10, ("reference", 0.2): 10.5, ("reference", 0.5): 16,
                        ("wcsph", 0.1): 30, ("wcsph", 0.2): 21, ("wcsph", 0.5): 20})
    choice, worst = skin_choice(summary)
    assert choice == 0.2 and worst == pytest.approx(1.05)


def test_a_skin_one_scheme_lacks_is_never_chosen() -> None:
    summary = _summary({("reference", 0.1): 10, ("reference", 0.3): 20, ("wcsph", 0.3): 20})
    assert skin_choice(summary)[0] == 0.3


def test_counts_that_differ_between_repetitions_are_refused() -> None:
    rows = pd.DataFrame([dict(scheme="reference", variant="verlet", skin=0.3, n=100, steps=10, list_builds=builds,
                              pair_candidates=100, pair_interactions=50, ns_per_particle_step=1.0,
                              phases_prepare=0.1, seconds=1.0, status="ok") for builds in (2, 3)])
    with pytest.raises(StudyError, match="list_builds differs between repetitions"):
        skin_summary(rows)


@pytest.mark.parametrize("args, words", [
    (["--skins", "3"], "is more than 2"),
    (["--skins", "-0.1"], "--skins -0.1"),
    (["--skins", ""], "the skin list is empty"),
    (["--develop-time", "0"], "--develop-time must be > 0"),
    (["--variants", "gather"], "gather keeps no lists with a skin"),
])
def test_bad_skin_options_are_one_line(tmp_path: Path, harness, one_error_line, args: list[str], words: str) -> None:
    done = harness("sweep-skin", "--spacing", "0.02", *args, "--results-dir", tmp_path / "out", "--no-progress")
    assert done.returncode == 2, done.stderr
    assert words in one_error_line(done)
    assert not (tmp_path / "out").exists()
