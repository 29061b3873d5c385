"""`sphbench resume`: a sweep killed part-way and resumed ends with the rows an uninterrupted
one has, the new rows marked with their session, and meta.json listing both sessions; what
cannot be resumed honestly (a complete study, another plan, another build) is refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from harness.build import REPO_ROOT

IDENTITY = ["variant", "n", "repetition", "steps", "status"]


def sweep_args(results: Path, binary: Path, variants: list[str], *extra: str) -> list[str]:
    return ["sweep-n", "--h", "0.05,0.035", "--variants", ",".join(variants), "--repetitions", "5", "--min-n", "0",
            "--warmup", "0", "--results-dir", str(results), "--name", "resumable", "--binary", str(binary),
            "--no-progress", *extra]


def killed_after(args: list[str], results: Path, rows: int) -> Path:
    """Start the harness, SIGKILL its process group (its own and its driver's) once runs.csv
    holds `rows` rows; the study folder it leaves."""
    process = subprocess.Popen([sys.executable, "-m", "harness", *args], cwd=REPO_ROOT, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline:
            found = list(results.glob("*/runs.csv"))
            if found and len(found[0].read_text().splitlines()) - 1 >= rows:
                break
            assert process.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.005)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    (folder,) = results.iterdir()
    return folder


def test_a_killed_sweep_resumed_has_the_rows_of_an_uninterrupted_one(tmp_path: Path, binaries, registry,
                                                                   harness) -> None:
    variants = list(registry.linear()[:2])
    whole = tmp_path / "whole"
    done = harness(*sweep_args(whole, binaries["float"], variants, "--steps", "30"))
    assert done.returncode == 0, done.stderr
    (reference,) = whole.iterdir()

    parts = tmp_path / "parts"
    folder = killed_after(sweep_args(parts, binaries["float"], variants, "--steps", "30"), parts, 5)
    meta = json.loads((folder / "meta.json").read_text())
    kept = len(pd.read_csv(folder / "runs.csv"))
    assert not meta["complete"] and len(meta["sessions"]) == 1 and meta["planned"] == 20
    assert kept - 1 <= meta["runs"] <= kept  # written after every row: a kill leaves it at most one behind

    done = harness("resume", folder, "--no-progress")
    assert done.returncode == 0, done.stderr
    assert "ns per particle-step" in done.stdout and "machine:" in done.stdout
    runs, expected = pd.read_csv(folder / "runs.csv"), pd.read_csv(reference / "runs.csv")
    assert runs[IDENTITY].to_dict("records") == expected[IDENTITY].to_dict("records")
    assert list(runs["session"]) == [1] * kept + [2] * (len(runs) - kept)
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["complete"] and meta["succeeded"] and meta["runs"] == len(runs)
    assert [session["command_line"][1] for session in meta["sessions"]] == ["sweep-n", "resume"]

    again = harness("resume", folder)
    assert again.returncode == 2 and "complete" in again.stderr


def test_a_resumed_schedule_plans_the_steps_it_planned_before(tmp_path: Path, binaries, registry, harness) -> None:
    """Steps come from the first repetition's timings: the resumed sweep learns them from the
    rows it has, so every repetition of a point runs the same steps (a fresh schedule would
    give the second size the first size's steps)."""
    variants = list(registry.linear()[:2])
    results = tmp_path / "results"
    args = sweep_args(results, binaries["float"], variants, "--target-seconds", "0.01", "--max-steps", "2000")
    folder = killed_after(args, results, 2 * len(variants) + 1)
    done = harness("resume", folder, "--no-progress")
    assert done.returncode == 0, done.stderr
    runs = pd.read_csv(folder / "runs.csv")
    assert (runs["session"] == 2).any() and len(runs) == 2 * len(variants) * 5
    steps = runs.groupby(["variant", "n"])["steps"].nunique()
    assert (steps == 1).all(), runs[["variant", "n", "repetition", "steps", "session"]]
    assert runs.groupby("variant")["steps"].nunique().max() == 2  # the schedule did choose per size


@pytest.fixture
def interrupted(tmp_path: Path, binaries, registry) -> Path:
    results = tmp_path / "results"
    return killed_after(sweep_args(results, binaries["float"], list(registry.linear()[:2]), "--steps", "30"),
                        results, 3)


def test_resume_refuses_rows_its_settings_did_not_plan(interrupted: Path, harness, one_error_line) -> None:
    meta = json.loads((interrupted / "meta.json").read_text())
    meta["settings"]["hs"] = [0.05, 0.025]
    (interrupted / "meta.json").write_text(json.dumps(meta))
    done = harness("resume", interrupted)
    assert done.returncode == 2 and "not a study these settings made" in one_error_line(done)


def test_resume_refuses_another_build(interrupted: Path, harness, one_error_line) -> None:
    runs = pd.read_csv(interrupted / "runs.csv")
    runs["build_flags"] = "-O0 (another build)"
    runs.to_csv(interrupted / "runs.csv", index=False)
    before = len(runs)
    done = harness("resume", interrupted, "--no-progress")
    assert done.returncode == 2 and "not as the study's runs were" in done.stderr.strip().splitlines()[-1]
    assert len(pd.read_csv(interrupted / "runs.csv")) == before


def test_resume_drops_a_cut_row_and_marks_a_study_from_before_sessions(interrupted: Path, harness) -> None:
    runs = pd.read_csv(interrupted / "runs.csv").drop(columns=["session"])
    runs.to_csv(interrupted / "runs.csv", index=False)
    with open(interrupted / "runs.csv", "a") as stream:
        stream.write("resumable,half a row")
    meta = json.loads((interrupted / "meta.json").read_text())
    del meta["sessions"]
    (interrupted / "meta.json").write_text(json.dumps(meta))
    done = harness("resume", interrupted, "--no-progress")
    assert done.returncode == 0, done.stderr
    resumed = pd.read_csv(interrupted / "runs.csv")
    assert list(resumed["session"][:len(runs)]) == [1] * len(runs) and (resumed["session"][len(runs):] == 2).all()
    assert len(json.loads((interrupted / "meta.json").read_text())["sessions"]) == 2
    assert "half a row" not in (interrupted / "runs.csv").read_text()


def test_resume_refuses_a_kind_that_cannot_be_resumed(tmp_path: Path, harness, one_error_line) -> None:
    folder = tmp_path / "stress-x"
    folder.mkdir()
    (folder / "meta.json").write_text(json.dumps({"kind": "stress", "complete": False, "settings": {}}))
    (folder / "runs.csv").write_text("case,variant,scheme,outcome,matches\n")
    done = harness("resume", folder)
    assert done.returncode == 2 and "cannot be resumed" in one_error_line(done)


def test_a_killed_effect_sweep_resumed_reuses_its_pilots(tmp_path: Path, binaries, registry, harness) -> None:
    """The speed of sound and n of each (scheme, variant) come from its pilot: a resumed effect
    sweep takes them from meta.json, and ends with the uninterrupted sweep's rows."""
    args = ["sweep-effects", "--spacing", "0.01", "--variants", registry.linear()[0], "--repetitions", "3",
            "--steps", "40", "--warmup", "0", "--binary", str(binaries["float"]), "--no-progress"]
    whole = tmp_path / "whole"
    done = harness(*args, "--results-dir", whole)
    assert done.returncode == 0, done.stderr
    (reference,) = whole.iterdir()
    parts = tmp_path / "parts"
    folder = killed_after([*args, "--results-dir", str(parts)], parts, 4)
    pilots = json.loads((folder / "meta.json").read_text())["settings"]["pilots"]
    done = harness("resume", folder, "--no-progress")
    assert done.returncode == 0, done.stderr
    identity = ["scheme", "variant", "effect_set", "repetition", "steps", "n", "status"]
    runs, expected = pd.read_csv(folder / "runs.csv"), pd.read_csv(reference / "runs.csv")
    assert runs[identity].to_dict("records") == expected[identity].to_dict("records")
    assert json.loads((folder / "meta.json").read_text())["settings"]["pilots"] == pilots
    assert (runs["session"] == 2).any()


def _default_sigint() -> None:
    """The child's Ctrl-C is Python's default, whatever the test runner's own disposition."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_held_down_still_closes_the_study(tmp_path: Path, binaries, registry) -> None:
    """Ctrl-C held down sends several: the first closes the study (its rows, meta.json marked
    interrupted, the summary, the resume line, exit 1) and the rest are ignored, instead of
    killing the harness by SIGINT half-way through that."""
    results = tmp_path / "results"
    args = sweep_args(results, binaries["float"], list(registry.linear()[:2]), "--steps", "30")
    process = subprocess.Popen([sys.executable, "-m", "harness", *args], cwd=REPO_ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        found = list(results.glob("*/runs.csv"))
        if found and len(found[0].read_text().splitlines()) - 1 >= 2:
            break
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        time.sleep(0.005)
    for _ in range(20):
        if process.poll() is not None:
            break
        process.send_signal(signal.SIGINT)
        time.sleep(0.05)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 1, (process.returncode, stderr)
    assert "Traceback" not in stderr and "finishes it" in stderr, stderr
    (folder,) = results.iterdir()
    assert json.loads((folder / "meta.json").read_text())["interrupted"] is True
