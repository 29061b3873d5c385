"""Which studies the report uses: the ones results/baseline.toml pins (`sphbench baseline`),
else the newest complete, successful one of each kind from this machine; and the study kinds
as one protocol (harness/kinds.py) that the command line, the report, `fit` and `resume` read."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import pytest

from harness.build import REPO_ROOT
from harness.cli import build_parser
from harness.kinds import STUDY_KINDS
from harness.provenance import cpu_model
from harness.study import latest_study, read_baseline, report_studies

REFERENCE = REPO_ROOT / "results"


def copy_study(source: Path, results: Path, name: str, **meta_changes) -> Path:
    target = results / name
    shutil.copytree(source, target)
    meta = json.loads((target / "meta.json").read_text())
    for key, value in meta_changes.items():
        if key == "cpu_model":
            meta["machine"]["cpu_model"] = value
        else:
            meta[key] = value
    (target / "meta.json").write_text(json.dumps(meta))
    return target


@pytest.fixture
def two_sweeps(tmp_path: Path) -> tuple[Path, Path]:
    """Two n sweeps of this machine, the newer one a tiny test sweep."""
    source = sorted(REFERENCE.glob("n_sweep-*"))[-1]
    results = tmp_path / "results"
    old = copy_study(source, results, "n_sweep-20260101T000000Z", created="2026-01-01T00:00:00+00:00",
                     cpu_model=cpu_model())
    new = copy_study(source, results, "tiny-20260102T000000Z", created="2026-01-02T00:00:00+00:00",
                     cpu_model=cpu_model())
    return old, new


def test_the_baseline_pins_the_study_the_report_uses(two_sweeps, harness) -> None:
    old, new = two_sweeps
    results = old.parent
    assert report_studies(results, {"n_sweep": None}, cpu_model())["n_sweep"].folder == new
    done = harness("baseline", "set", old, "--results-dir", results)
    assert done.returncode == 0, done.stderr
    assert tomllib.loads((results / "baseline.toml").read_text()) == {"n_sweep": old.name}
    assert f"n_sweep: {old.name} (pinned)" in done.stdout
    assert report_studies(results, {"n_sweep": None}, cpu_model())["n_sweep"].folder == old
    assert report_studies(results, {"n_sweep": None}, cpu_model(), newest=("n_sweep",))["n_sweep"].folder == new
    assert report_studies(results, {"n_sweep": new}, cpu_model())["n_sweep"].folder == new  # a folder given wins
    done = harness("baseline", "unset", "n_sweep", "--results-dir", results)
    assert done.returncode == 0 and read_baseline(results) == {}


def test_show_kind_field_prints_one_value_for_scripts(two_sweeps, harness, one_error_line) -> None:
    """`baseline show KIND --field folder|commit` (make perf-check reads them): the study the
    report would use and the commit it was measured at, one line each; a kind the report has
    no section for, --field without a kind and a kind with no study are one line, exit 2."""
    old, new = two_sweeps
    results = old.parent
    folder = harness("baseline", "show", "n_sweep", "--field", "folder", "--results-dir", results)
    assert folder.returncode == 0 and folder.stdout.strip() == str(new), folder.stderr
    commit = harness("baseline", "show", "n_sweep", "--field", "commit", "--results-dir", results)
    assert commit.returncode == 0 and commit.stdout.strip() == json.loads((new / "meta.json").read_text())["git_commit"]
    shown = harness("baseline", "show", "n_sweep", "--results-dir", results)
    assert shown.stdout.strip() == f"n_sweep: {new.name} (newest from this machine)"
    for args, words in ((("show", "ab", "--field", "folder"), "no kind 'ab'"), (("show", "ladder", "bench"),
                        "at most one kind, got 2"), (("show", "--field", "commit"), "--field goes with show KIND"),
                        (("show", "ladder", "--field", "folder"), "no ladder study")):
        done = harness("baseline", *args, "--results-dir", results)
        assert done.returncode == 2 and words in one_error_line(done), done.stderr


def test_a_failed_study_is_never_a_baseline_and_never_picked(two_sweeps, harness, one_error_line) -> None:
    old, new = two_sweeps
    meta = json.loads((new / "meta.json").read_text())
    meta.update(succeeded=False, failure="no fit for gather")
    (new / "meta.json").write_text(json.dumps(meta))
    assert latest_study(old.parent, "n_sweep", cpu_model()).folder == old
    done = harness("baseline", "set", new, "--results-dir", old.parent)
    assert done.returncode == 2 and "no fit for gather" in one_error_line(done)
    assert not (old.parent / "baseline.toml").exists()


def test_this_machine_s_study_is_preferred_to_a_newer_one_from_another(two_sweeps) -> None:
    old, new = two_sweeps
    meta = json.loads((new / "meta.json").read_text())
    meta["machine"]["cpu_model"] = "Another CPU"
    (new / "meta.json").write_text(json.dumps(meta))
    assert latest_study(old.parent, "n_sweep", cpu_model()).folder == old
    assert latest_study(old.parent, "n_sweep", "Another CPU").folder == new


def test_a_baseline_naming_a_missing_study_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    (tmp_path / "baseline.toml").write_text('n_sweep = "n_sweep-gone"\n')
    done = harness("report", "--results-dir", tmp_path, "--reports-dir", tmp_path / "r")
    assert done.returncode == 2 and "n_sweep-gone" in one_error_line(done)
    (tmp_path / "baseline.toml").write_text("n_sweep = [\n")
    done = harness("report", "--results-dir", tmp_path, "--reports-dir", tmp_path / "r")
    assert done.returncode == 2 and "baseline" in one_error_line(done)


def test_the_committed_baseline_names_committed_studies() -> None:
    pinned = read_baseline(REFERENCE)
    assert {"n_sweep", "thread_sweep", "bench"} <= set(pinned)
    for kind, folder in pinned.items():
        assert json.loads((REFERENCE / folder / "meta.json").read_text())["kind"] == kind


def test_every_study_kind_is_a_command_and_every_reported_kind_a_report_option() -> None:
    """One row per kind: its subcommand parses, and the report takes a folder for it."""
    parser = build_parser()
    for kind in STUDY_KINDS:
        args = parser.parse_args([kind.command, "--no-progress"])
        assert callable(args.handler)
        if kind.report_option:
            assert getattr(parser.parse_args(["report", kind.report_option, "x"]), kind.kind) == Path("x")
    assert len({kind.kind for kind in STUDY_KINDS}) == len(STUDY_KINDS)
    assert {kind.kind for kind in STUDY_KINDS if kind.resumable} >= {"n_sweep", "thread_sweep", "ab"}


def test_fit_prints_any_kind_s_summary(harness) -> None:
    for kind in ("n_sweep", "thread_sweep", "stress"):
        folder = next(path.parent for path in sorted(REFERENCE.glob("*/meta.json"))
                      if json.loads(path.read_text())["kind"] == kind)
        done = harness("fit", folder)
        assert done.returncode == 0 and done.stdout.strip(), (kind, done.stderr)


def test_every_subcommand_s_help_works(harness) -> None:
    """--help of every subcommand (a % in a help text breaks argparse's formatting)."""
    parser = build_parser()
    commands = next(action for action in parser._actions if action.dest == "command").choices
    for command in commands:
        done = harness(command, "--help")
        assert done.returncode == 0 and done.stdout.startswith("usage:"), (command, done.stderr)


def test_a_kind_the_report_does_not_show_cannot_be_pinned(tmp_path: Path, harness, one_error_line) -> None:
    stress = next(path.parent for path in sorted(REFERENCE.glob("*/meta.json"))
                  if json.loads(path.read_text())["kind"] == "stress")
    copied = copy_study(stress, tmp_path, stress.name)
    done = harness("baseline", "set", copied, "--results-dir", tmp_path)
    assert done.returncode == 2 and "no stress section" in one_error_line(done)
    done = harness("baseline", "--results-dir", tmp_path)  # show, the default
    assert done.returncode == 0 and "n_sweep: none" in done.stdout


def test_an_interrupted_study_says_so_in_fit_and_in_the_report(two_sweeps, harness) -> None:
    old, new = two_sweeps
    meta = json.loads((new / "meta.json").read_text())
    meta.update(complete=False, interrupted=True, succeeded=False, planned=999)
    (new / "meta.json").write_text(json.dumps(meta))
    done = harness("fit", new)
    assert done.returncode == 0 and "study interrupted after" in done.stdout and "of 999 runs" in done.stdout
    assert f"sphbench resume {new}" in done.stdout
    done = harness("report", "--n-sweep", new, "--results-dir", old.parent, "--reports-dir", new.parent / "r")
    assert done.returncode == 0, done.stderr
    assert "interrupted after" in done.stdout
    section = (new.parent / "r" / "REPORT.md").read_text().split("## Time per step against n")[1]
    assert "**Study interrupted**" in section.split("\n## ")[0]


def test_a_folder_that_is_no_study_is_said_so(tmp_path: Path, harness, one_error_line) -> None:
    (tmp_path / "file").write_text("x")
    for folder in (tmp_path, tmp_path / "file"):
        done = harness("fit", folder)
        assert done.returncode == 2 and "not a study folder" in one_error_line(done)


def test_an_older_study_is_read_through_its_migration(tmp_path: Path) -> None:
    """A format-1 accuracy study (no format_version, sphbench's rows with no code) reads as
    format 2 with its rows sphbench's; a newer format is one line; a new study writes the
    current one."""
    import json as json_module

    import pandas as pd

    from harness.study import FORMAT_VERSION, OWN_CODE, StudyError, load_study

    folder = tmp_path / "accuracy-x"
    folder.mkdir()
    (folder / "meta.json").write_text(json_module.dumps({"kind": "accuracy", "settings": {}}))
    pd.DataFrame([{"variant": "verlet", "n": 100, "threads": 1, "status": "ok", "seconds_per_step": 0.1,
                   "code": None}, {"variant": "", "n": 100, "threads": 1, "status": "ok",
                                   "seconds_per_step": 0.1, "code": "pysph"}]).to_csv(folder / "runs.csv", index=False)
    study = load_study(folder)
    assert study.meta["format_version"] == FORMAT_VERSION == 2
    assert study.runs["code"].tolist() == [OWN_CODE, "pysph"]
    (folder / "meta.json").write_text(json_module.dumps({"kind": "accuracy", "format_version": 99}))
    with pytest.raises(StudyError, match="a study of format 99, written by a newer sphbench"):
        load_study(folder)
    from harness.study import RUN_COLUMNS, StudyWriter, check_study_output

    writer = StudyWriter(check_study_output("new", tmp_path), "n_sweep", {}, REPO_ROOT, RUN_COLUMNS)
    writer.finish()
    assert json_module.loads((writer.folder / "meta.json").read_text())["format_version"] == FORMAT_VERSION
