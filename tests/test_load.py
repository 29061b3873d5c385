"""The machine check (harness/analysis/load.py, harness/provenance.py): each row's load
average as its run started, the machine's state in meta.json, and a study run under load
marked so in the report, its PySPH target not judged."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from harness.analysis.load import BUSY_MARGIN, load_check, load_note
from harness.build import REPO_ROOT
from harness import provenance
from harness.provenance import busy_processes, describe_busy, machine_state


def test_the_threshold_is_the_study_s_threads_plus_the_margin() -> None:
    runs = pd.DataFrame({"threads": [1, 2, 2], "load_1m": [0.4, 2.4, 2.6]})
    check = load_check(runs)
    assert check is not None and check.threshold == 2 + BUSY_MARGIN and check.busy == 1 and check.highest == 2.6
    assert "Measured under load" in load_note(runs) and "1 of 3 runs" in load_note(runs)
    assert "quiet" in load_note(runs.assign(load_1m=[0.1, 1.0, 2.0]))
    assert load_check(runs.drop(columns=["load_1m"])) is None and "recorded no load average" in load_note(runs.drop(columns=["load_1m"]))


def test_the_machine_state_reads_the_load() -> None:
    state = machine_state()
    assert set(state) >= {"load_1m", "load_5m", "load_15m", "runnable", "governor", "smt"}
    assert state["load_1m"] is None or state["load_1m"] >= 0


def _loaded_copy(source: Path, target: Path, load: float) -> Path:
    shutil.copytree(source, target)
    runs = pd.read_csv(target / "runs.csv")
    runs["load_1m"] = load
    runs.to_csv(target / "runs.csv", index=False)
    return target


def test_a_study_run_under_load_is_marked_in_the_report(tmp_path: Path, harness) -> None:
    n_sweep = next(iter(sorted((REPO_ROOT / "results").glob("n_sweep-*"))))
    peers = next(iter(sorted((REPO_ROOT / "results").glob("peers-*"))))
    busy_n = _loaded_copy(n_sweep, tmp_path / "results" / n_sweep.name, 4.0)
    busy_peers = _loaded_copy(peers, tmp_path / "results" / peers.name, 6.0)
    reports = tmp_path / "reports"
    done = harness("report", "--n-sweep", busy_n, "--peers", busy_peers, "--results-dir", tmp_path / "none",
                   "--reports-dir", reports)
    assert done.returncode == 0, done.stderr
    text = (reports / "REPORT.md").read_text()
    n_section = text[text.index("## Time per step against n"):]
    assert "**Measured under load**" in n_section.split("\n## ")[0]
    peer_part = text[text.index("## Against PySPH"):]
    assert "Not judged: the study ran under load" in peer_part and "the target is met" not in peer_part
    quiet = _loaded_copy(n_sweep, tmp_path / "quiet" / n_sweep.name, 0.2)
    done = harness("report", "--n-sweep", quiet, "--results-dir", tmp_path / "none", "--reports-dir", tmp_path / "r2")
    assert done.returncode == 0, done.stderr
    assert "The machine was quiet" in (tmp_path / "r2" / "REPORT.md").read_text()
    assert json.loads((quiet / "meta.json").read_text())["kind"] == "n_sweep"


def test_each_section_names_its_machine_and_two_machines_are_said(tmp_path: Path, harness) -> None:
    """A report from studies of two machines says so under the Machine table, and a section from
    the other machine is marked, never set beside the rest silently."""
    n_sweep = sorted((REPO_ROOT / "results").glob("n_sweep-*"))[-1]
    threads = _loaded_copy(sorted((REPO_ROOT / "results").glob("threads-*"))[-1], tmp_path / "t", 0.1)
    meta = json.loads((threads / "meta.json").read_text())
    meta["machine"]["cpu_model"] = "Another CPU"
    (threads / "meta.json").write_text(json.dumps(meta))
    done = harness("report", "--n-sweep", n_sweep, "--thread-sweep", threads, "--results-dir", tmp_path / "none",
                   "--reports-dir", tmp_path / "r")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "r" / "REPORT.md").read_text()
    assert "**2 machines**" in text and "Another CPU" in text
    thread_part = text[text.index("## Threads"):]
    assert "**Another machine**: measured on Another CPU" in thread_part.split("\n## ")[0]
    n_part = text[text.index("## Time per step against n"):]
    assert "Measured on " in n_part.split("\n## ")[0]


def test_a_busy_process_is_named() -> None:
    """A busy loop this test starts is found among the busy processes, by its pid; it is then
    ended, by that pid."""
    loop = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        busy = busy_processes(interval=0.5)
        (found,) = [item for item in busy if item["pid"] == loop.pid]
        assert found["cores"] > 0.1 and found["name"].startswith("python")
        assert f"pid {loop.pid}" in describe_busy(busy)
    finally:
        loop.kill()
        loop.wait()
    assert describe_busy([]) == "no single process"


def test_wait_for_quiet_waits_until_the_load_falls_or_the_limit(monkeypatch) -> None:
    loads = iter([3.0, 2.0, 0.5])
    monkeypatch.setattr(provenance, "load_average", lambda: next(loads))
    monkeypatch.setattr(provenance, "busy_processes", lambda: [])
    said: list[str] = []
    waited, quiet = provenance.wait_for_quiet(60, 1.0, poll=0.01, say=said.append)
    assert quiet and waited < 60 and len(said) == 1 and "3.00" in said[0]
    monkeypatch.setattr(provenance, "load_average", lambda: 3.0)
    waited, quiet = provenance.wait_for_quiet(0.05, 1.0, poll=0.01)
    assert not quiet and waited >= 0.05


def test_a_study_records_the_machine_before_its_runs(tmp_path: Path, binaries, registry, harness) -> None:
    done = harness("sweep-n", "--h", "0.05", "--variants", registry.linear()[0], "--repetitions", "1", "--steps", "5",
                   "--results-dir", tmp_path, "--binary", binaries["float"], "--no-progress", "--wait-quiet", "1")
    (folder,) = tmp_path.iterdir()
    state = json.loads((folder / "meta.json").read_text())["machine_state"]
    assert set(state) == {"start", "before_runs", "end"}, done.stderr
    assert 0 <= state["before_runs"]["waited_seconds"] <= 2 and isinstance(state["before_runs"]["busy_processes"], list)


def test_other_work_beside_a_run_marks_it_whatever_the_load_average() -> None:
    runs = pd.DataFrame({"threads": [1, 1, 1], "load_1m": [0.2, 0.3, 0.2], "other_cores": [0.02, 0.9, 0.01]})
    check = load_check(runs)
    assert check.busy == 1 and check.highest_other == 0.9 and "Measured under load" in load_note(runs)
    quiet = runs.assign(other_cores=[0.02, 0.03, 0.01])
    assert load_check(quiet).busy == 0 and "at most 0.03 cores" in load_note(quiet)
    assert load_check(runs.drop(columns=["load_1m"])).busy == 1  # either measure alone will do
    # over a run of 20 ms the CPU counters' 10 ms ticks cannot tell 0.9 cores from none; over 0.5 s
    # they can, and a load average above the threshold marks any run
    short = runs.assign(wall_seconds=[0.5, 0.02, 0.5])
    assert load_check(short).busy == 0 and load_check(short.assign(wall_seconds=0.5)).busy == 1
    assert load_check(short.assign(load_1m=[0.2, 3.0, 0.2])).busy == 1
    assert load_check(short).too_short == 1 and "1 runs under 60 ms" in load_note(short)
    assert load_check(short).highest_other == 0.0  # the long runs' 0.02 and 0.01 are within 0.06 of ticks


def test_a_busy_loop_beside_a_sweep_shows_in_its_rows(tmp_path: Path, binaries, registry, harness) -> None:
    """A busy loop this test starts (and ends, by its pid) keeps a core busy beside every run:
    each row says so in other_cores, the load average notwithstanding."""
    loop = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        # 4000 steps of n = 676: about 0.9 s a run here, long enough for the CPU
        # counters' ticks (the check allows 0.03 / wall cores for them) on a machine twice as fast.
        done = harness("sweep-n", "--h", "0.025", "--variants", registry.linear()[0], "--repetitions", "3",
                       "--steps", "4000", "--results-dir", tmp_path, "--binary", binaries["float"],
                       "--no-progress")
    finally:
        loop.kill()
        loop.wait()
    (folder,) = tmp_path.iterdir()
    runs = pd.read_csv(folder / "runs.csv")
    assert (runs["other_cores"] > 0.5).all(), (runs["other_cores"], done.stderr)
    assert "Measured under load" in done.stdout


def test_a_study_run_under_load_marks_its_figures(tmp_path: Path, monkeypatch) -> None:
    """Each figure of a timing study measured under load says so in red under its axes; a quiet
    study's figures carry no mark."""
    import harness.report.plot as plots
    from harness.analysis.summaries import n_sweep_report
    from harness.report.document import _draw_n_sweep
    from harness.study import load_study

    made = plots.new_figure
    figures = []
    monkeypatch.setattr(plots, "new_figure", lambda size: figures.append(made(size)) or figures[-1])
    n_sweep = next(iter(sorted((REPO_ROOT / "results").glob("n_sweep-*"))))
    for load, marked in ((4.0, True), (0.2, False)):
        figures.clear()
        study = load_study(_loaded_copy(n_sweep, tmp_path / f"load-{load}" / n_sweep.name, load))
        out = tmp_path / f"out-{load}"
        out.mkdir()
        colours = plots.variant_colours(study.runs["variant"].dropna())
        assert len(_draw_n_sweep(study, n_sweep_report(study), out, colours)) == len(figures) >= 2
        marks = [figure._supxlabel.get_text() if figure._supxlabel is not None else "" for figure in figures]
        assert all(("measured under load" in mark) == marked for mark in marks), marks
