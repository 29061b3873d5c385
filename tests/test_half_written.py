"""Nothing half-written, bad input in one line (issue 21): a study folder claimed atomically, a
--binary that is no executable, a meta.json that is not UTF-8 or was edited by hand."""

from __future__ import annotations

import json
import shutil
import threading
from datetime import datetime, timezone
from pathlib import Path

import pytest

from harness import study as study_module
from harness.build import REPO_ROOT
from harness.provenance import StudyStamp
from harness.study import RUN_COLUMNS, StudyWriter, check_study_output

FIXED = datetime(2026, 1, 1, tzinfo=timezone.utc)


def test_studies_started_together_claim_distinct_folders(tmp_path: Path, monkeypatch) -> None:
    """Eight writers of one name at one instant each get their own folder, none an error
    (checking that a folder exists and then making it raced: issue 21, class 6)."""
    monkeypatch.setattr(study_module, "study_stamp", lambda: StudyStamp(FIXED, {"cpu_model": "x"}, {}))
    output = check_study_output("same", tmp_path)
    (tmp_path / "same-20260101T000000Z").mkdir()  # one already taken
    folders, errors = [], []
    barrier = threading.Barrier(8)

    def start() -> None:
        barrier.wait()
        try:
            folders.append(StudyWriter(output, "n_sweep", {}, REPO_ROOT, RUN_COLUMNS).folder)
        except Exception as exc:  # noqa: BLE001 - the test reports whatever escapes
            errors.append(exc)

    threads = [threading.Thread(target=start) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors and len(set(folders)) == 8
    assert {folder.name for folder in folders} == {f"same-20260101T000000Z-{suffix}" for suffix in range(2, 10)}


@pytest.mark.parametrize("command", ["run", "sweep-n", "animate"])
def test_a_binary_that_is_no_executable_is_one_line(tmp_path: Path, harness, one_error_line, command) -> None:
    plain = tmp_path / "plain"
    plain.write_text("not a program\n")
    results = tmp_path / "results"
    arguments = {"run": ["scenes/drop.toml", "--results-dir", results], "sweep-n": ["--h", "0.05", "--results-dir",
                                                                                    results],
                 "animate": ["scenes/drop.toml", "--out", results / "film.gif"]}[command]
    for binary in (tmp_path, plain):
        done = harness(command, *arguments, "--binary", binary)
        assert done.returncode == 2 and "not an executable file" in one_error_line(done), done.stderr
    assert not results.exists() or not any(results.iterdir())


def _copy(tmp_path: Path, name: str) -> Path:
    source = sorted((REPO_ROOT / "results").glob("n_sweep-*"))[-1]
    target = tmp_path / name
    shutil.copytree(source, target)
    return target


def test_a_meta_json_that_is_not_utf8_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    folder = _copy(tmp_path, "n_sweep-x")
    (folder / "meta.json").write_bytes(b"\xff\xfe\x00")
    for command in (("fit", folder), ("report", "--results-dir", tmp_path, "--reports-dir", tmp_path / "r")):
        done = harness(*command)
        assert done.returncode == 2 and "meta.json is not valid JSON" in one_error_line(done)


@pytest.mark.parametrize("change, words", [
    (lambda meta: meta["settings"].update(min_n="abc"), "settings.min_n is not a number"),
    (lambda meta: meta["settings"].update(min_n=float("nan")), "settings.min_n is not finite"),
    (lambda meta: meta.update(settings=[1, 2]), "settings is not a table"),
    (lambda meta: meta.update(kind="thread_sweep"), "does not fit its runs.csv"),
])
def test_a_hand_edited_meta_json_is_one_line(tmp_path: Path, harness, one_error_line, change, words) -> None:
    folder = _copy(tmp_path, "n_sweep-x")
    meta = json.loads((folder / "meta.json").read_text())
    change(meta)
    (folder / "meta.json").write_text(json.dumps(meta))
    option = "--thread-sweep" if meta.get("kind") == "thread_sweep" else "--n-sweep"
    for command in (("fit", folder), ("report", option, folder, "--results-dir", tmp_path / "none",
                                      "--reports-dir", tmp_path / "r")):
        done = harness(*command)
        assert done.returncode == 2 and words in one_error_line(done), done.stderr
