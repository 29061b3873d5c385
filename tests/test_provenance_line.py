"""The line under each report section that says which commit measured its study and whether
the timed sources (variants/ and the Makefile) changed since, in a git repository the test
makes: unchanged, changed (named, with the command that measures it again), a file that times
nothing, uncommitted changes git cannot show, new files, a commit the clone lacks, no git."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pandas as pd

from harness.report.document import NAMED_CHANGES, provenance_line
from harness.study import Study


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True,
                          capture_output=True, text=True).stdout.strip()


def _study(commit: str | None, dirty: bool = False) -> Study:
    meta = {"kind": "ladder", "git_commit": commit, "git_dirty": dirty,
            "command_line": ["harness/__main__.py", "sweep-ladder", "--preset", "full", "--no-progress"]}
    return Study(Path("ladder-20260101T000000Z"), meta, pd.DataFrame())


def test_the_line_says_what_changed_since_the_study(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    (repo / "variants" / "core").mkdir(parents=True)
    (repo / "variants" / "driver").mkdir()
    for name in ("variants/gather.c", "variants/core/kernel.h", "variants/driver/options.c", "README.md"):
        (repo / name).write_text("one\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-qm", "first")
    commit = _git(repo, "rev-parse", "HEAD")
    assert provenance_line(_study(commit), repo) == f"Measured at `{commit[:7]}`; the report's sources are the same."
    assert "which git cannot show" in provenance_line(_study(commit, dirty=True), repo)
    (repo / "README.md").write_text("two\n")
    assert "the same" in provenance_line(_study(commit), repo)  # times nothing
    (repo / "variants/driver/options.c").write_text("two\n")  # holds the runs' defaults
    assert "`variants/driver/options.c` changed since" in provenance_line(_study(commit), repo)
    (repo / "variants/driver/options.c").write_text("one\n")
    (repo / "variants/gather.c").write_text("two\n")
    (repo / "variants/core/kernel.h").write_text("two\n")
    _git(repo, "commit", "-qam", "second")
    line = provenance_line(_study(commit, dirty=True), repo)
    assert line == (f"Measured at `{commit[:7]}` with uncommitted changes; **`variants/core/kernel.h`, "
                    "`variants/gather.c` changed since**, so its numbers may be stale: `sphbench sweep-ladder "
                    "--preset full` measures it again.")
    for index in range(NAMED_CHANGES + 2):  # new files, not yet committed, count too
        (repo / f"variants/v{index}.c").write_text("new\n")
    assert f"and {2 + 2} more changed since" in provenance_line(_study(commit), repo)
    assert "this clone lacks that commit" in provenance_line(_study("0" * 40), repo)
    assert "outside git" in provenance_line(_study(commit), tmp_path)
    assert provenance_line(_study(None), repo) == "Measured at an unrecorded commit."
