"""Every accuracy figure in README.md and reports/REPORT.md comes from the committed
study it names: the README's summary block and the report's "What accuracy costs"
section are regenerated here from that study's runs.csv and must match word for word
(`make report` rewrites both; a hand edit, or a study changed without the report
regenerated, fails here)."""

from __future__ import annotations

import re

import pytest

from harness.analysis.summaries import accuracy_report
from harness.build import REPO_ROOT
from harness.report.document import (FOLD_ROWS, _anchor, _reached, _table, accuracy_section, provenance_line,
                                     readme_accuracy, readme_summary, readme_with_summary)
from harness.study import load_study

README = REPO_ROOT / "README.md"
REPORT = REPO_ROOT / "reports" / "REPORT.md"


def named_study(text: str) -> str:
    found = re.findall(r"results/(accuracy-\d{8}T\d{6}Z(?:-\d+)?)", text)
    assert found, "the block names no accuracy study"
    assert len(set(found)) == 1, f"the block names several studies: {sorted(set(found))}"
    return found[0]


def test_readme_accuracy_figures_are_the_committed_studys() -> None:
    block = readme_summary(README.read_text(encoding="utf-8"))
    study = load_study(REPO_ROOT / "results" / named_study(block))
    assert block == readme_accuracy(study, accuracy_report(study))
    assert "reports/accuracy.png" in block and len(block.splitlines()) <= 8


def test_report_accuracy_section_is_the_committed_studys() -> None:
    text = REPORT.read_text(encoding="utf-8")
    start = text.index("## What accuracy costs")
    following = text.find("\n## ", start + 1)
    section = text[start:following + 1 if following >= 0 else len(text)]
    name = re.search(r"Study `(accuracy-[^`]+)`", section)
    assert name, "the section names no study"
    study = load_study(REPO_ROOT / "results" / name.group(1))
    # The line under the heading says which commit measured it and what changed since: it moves
    # with the sources (a later change under variants/), not with the study's figures.
    heading, _, body = section.partition("\n")
    line, _, rest = body.lstrip("\n").partition("\n")
    assert line.startswith(provenance_line(study).split(";")[0])
    assert f"{heading}\n{rest}".rstrip("\n") == accuracy_section(study, accuracy_report(study)).rstrip("\n")


def test_a_changed_figure_is_caught() -> None:
    """The check can fail: one digit changed in the block is a different block."""
    block = readme_summary(README.read_text(encoding="utf-8"))
    digit = re.search(r"\d", block)
    assert digit
    changed = block[:digit.start()] + str((int(digit.group()) + 1) % 10) + block[digit.end():]
    study = load_study(REPO_ROOT / "results" / named_study(block))
    assert changed != readme_accuracy(study, accuracy_report(study))
    # And the block is rewritten in place, the rest of the README kept.
    readme = README.read_text(encoding="utf-8")
    rewritten = readme_with_summary(readme, changed)
    assert readme_summary(rewritten) == changed and rewritten.replace(changed, block) == readme


def test_a_readme_without_the_block_is_one_clear_error() -> None:
    from harness.errors import HarnessInputError

    with pytest.raises(HarnessInputError, match="no accuracy summary block"):
        readme_with_summary("# a README\n", "- figures\n")


def test_report_with_a_readme_without_the_block_writes_nothing(tmp_path, harness, one_error_line) -> None:
    """`report --readme FILE` checks FILE before anything is written: one line, exit 2, no
    report, the file untouched."""
    readme = tmp_path / "README.md"
    readme.write_text("# no block here\n")
    reports = tmp_path / "reports"
    done = harness("report", "--results-dir", REPO_ROOT / "results", "--reports-dir", reports, "--readme", readme)
    assert done.returncode == 2 and "no accuracy summary block" in one_error_line(done)
    assert not reports.exists() or not any(reports.iterdir())
    assert readme.read_text() == "# no block here\n"


def test_the_committed_report_opens_with_its_summary() -> None:
    """REPORT.md's first section is the summary table: the four questions in a reader's order,
    each linked to a heading the report has, and the accuracy answer the committed study's."""
    text = REPORT.read_text(encoding="utf-8")
    sections = text.split("\n## ")
    assert sections[1].startswith("Summary")
    rows = [line for line in sections[1].splitlines() if line.startswith("| ") and "?" in line.split(" | ")[0]]
    assert [row.split(" | ")[0] for row in rows] == ["| What is fastest?", "| How does it scale?",
                                                     "| What bounds it?", "| What does accuracy cost?"]
    anchors = {_anchor(section.splitlines()[0]) for section in sections[1:]}
    for row in rows:
        link = re.search(r"\]\((#[^)]+)\)", row)
        assert link and link.group(1) in anchors, row
    study = load_study(REPO_ROOT / "results" / named_study(rows[-1]))
    assert _reached(accuracy_report(study))[0] in rows[-1]


def test_tables_escape_a_pipe_and_fold_when_long() -> None:
    """A '|' in a cell (a variant's description) is escaped, not a new column; a table longer
    than FOLD_ROWS folds under <details>."""
    import pandas as pd

    table = _table(pd.DataFrame({"variant": ["mine"], "description": ["cells | sorted"]}))
    assert table.splitlines()[2] == "| mine | cells \\| sorted |"
    long = _table(pd.DataFrame({"n": range(FOLD_ROWS + 1)}))
    assert long.startswith("<details><summary>the table: 13 rows</summary>") and long.endswith("</details>")
    assert "<details>" not in _table(pd.DataFrame({"n": range(FOLD_ROWS)}))
