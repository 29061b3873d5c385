"""Where a study's runs go (harness/studies/executor.py), without a cluster: submitit's
DebugExecutor stands in for SLURM (the jobs run in this process when their results are asked
for). A point's repetitions share one job; each row names its node, CPU model and job; a job
that fails is one row per planned run with its status and reason, never a lost point; resume
runs only those again, whatever the order the rows came in; the executor options are on every
study and bad ones are one line. tests/slurm runs the same against a real SLURM."""

from __future__ import annotations

import json
import socket
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import submitit
from tqdm import tqdm

import harness.studies.executor as executor_module
from harness.studies.executor import (JOB_STATUSES, ExecutorOptions, LocalExecutor, SlurmExecutor, group_points,
                                      parse_scontrol, point_key, status_of, status_of_error)
from harness.studies.runner import match_done, run_plan
from harness.study import StudyError, StudyWriter, check_study_output, load_for_resume, load_study

SLURM = ExecutorOptions(executor="slurm", slurm_poll=0.01)
PLAN = [(variant, repetition) for repetition in range(3) for variant in ("binned", "symmetric", "verlet")]


def label(item: tuple[str, int]) -> dict[str, Any]:
    return {"variant": item[0], "repetition": item[1]}


def debug() -> SlurmExecutor:
    return SlurmExecutor(SLURM, backend=submitit.DebugExecutor)


def measured(item: tuple[str, int], _: Any) -> tuple[dict[str, Any], dict[str, Any] | None]:
    variant, repetition = item
    if variant == "verlet":
        raise RuntimeError(f"{variant}: the driver exited 1")
    return {"study": "unit", "variant": variant, "repetition": repetition, "status": "ok", "seconds": 1.0}, None


def test_a_point_is_its_label_without_the_repetition() -> None:
    groups = group_points(PLAN, lambda item: point_key(label(item)))
    assert groups == [[("binned", 0), ("binned", 1), ("binned", 2)], [("symmetric", 0), ("symmetric", 1),
                      ("symmetric", 2)], [("verlet", 0), ("verlet", 1), ("verlet", 2)]]


def test_jobs_give_rows_with_their_node_and_failed_jobs_give_rows_with_their_status(tmp_path: Path) -> None:
    with tqdm(disable=True) as bar:
        rows = [row for _, row, _ in debug().run(PLAN, measured, label, bar, tmp_path)]
    table = pd.DataFrame(rows)
    assert len(table) == len(PLAN)
    ok = table[table["status"] == "ok"]
    assert sorted(zip(ok["variant"], ok["repetition"])) == sorted((v, r) for v, r in PLAN if v != "verlet")
    assert set(ok["node"]) == {socket.gethostname()} and ok["cpu_model"].notna().all()
    # One job per point: a point's repetitions share its job id.
    assert ok.groupby("variant")["job_id"].nunique().tolist() == [1, 1] and ok["job_id"].nunique() == 2
    failed = table[table["variant"] == "verlet"]
    assert sorted(failed["repetition"]) == [0, 1, 2] and set(failed["status"]) == {"job_failed"}
    assert failed["job_reason"].str.contains("the driver exited 1").all()


def test_local_runs_in_plan_order() -> None:
    with tqdm(disable=True) as bar:
        items = [item for item, _, _ in LocalExecutor().run(PLAN[:4], lambda item, _: ({}, None), label, bar, Path("x"))]
    assert items == PLAN[:4]


def _writer(tmp_path: Path) -> StudyWriter:
    return StudyWriter(check_study_output("unit", tmp_path), "thread_sweep", {}, tmp_path)


def test_resume_runs_again_only_what_a_failed_job_left_out(tmp_path: Path) -> None:
    """A study whose jobs partly failed completes with job_failed rows; load_for_resume drops
    them (runs.csv rewritten whole), and the resumed plan runs those runs alone."""
    writer = _writer(tmp_path)
    rows, interrupted = run_plan(writer, PLAN, measured, label, False, executor=debug())
    writer.finish(interrupted)
    assert not interrupted and len(rows) == len(PLAN)
    assert {row["study"] for row in rows} == {"unit"}  # the failed jobs' rows too
    study = load_for_resume(writer.folder)
    assert not study.meta["complete"] and set(study.runs["status"]) == {"ok"} and len(study.runs) == 6
    reran: list[tuple[str, int]] = []

    def succeeds(item: tuple[str, int], _: Any) -> tuple[dict[str, Any], None]:
        reran.append(item)
        return {"variant": item[0], "repetition": item[1], "status": "ok"}, None

    done = study.runs.to_dict("records")
    had = match_done(PLAN, done, label, writer.folder)
    assert sorted(PLAN[index] for index in had) == sorted(item for item in PLAN if item[0] != "verlet")
    reopened = StudyWriter.reopen(study, tmp_path)
    rows, _ = run_plan(reopened, PLAN, succeeds, label, False, done)
    assert sorted(reran) == [("verlet", 0), ("verlet", 1), ("verlet", 2)] and len(rows) == len(PLAN)


def test_rows_in_any_order_match_their_plan_and_a_stranger_is_refused(tmp_path: Path) -> None:
    shuffled = [label(item) for item in reversed(PLAN[:5])]
    assert sorted(match_done(PLAN, shuffled, label, tmp_path)) == [0, 1, 2, 3, 4]
    with pytest.raises(StudyError, match="not a study these settings made"):
        match_done(PLAN, [{"variant": "naive", "repetition": 0}], label, tmp_path)
    # A run the plan holds once, twice.
    with pytest.raises(StudyError, match="not a study these settings made"):
        match_done(PLAN, [label(PLAN[0]), label(PLAN[0])], label, tmp_path)


def test_a_thread_sweep_through_the_debug_executor_matches_a_local_one(tmp_path: Path, binaries,
                                                                        monkeypatch) -> None:
    """The real study code on submitit's stand-in: the same rows, in shape and count."""
    from harness.studies.threads import ThreadSweepConfig, run_thread_sweep

    monkeypatch.setattr(executor_module, "missing_commands", lambda: [])
    monkeypatch.setattr(executor_module, "SlurmExecutor",
                        lambda options: SlurmExecutor(options, backend=submitit.DebugExecutor))
    tables = {}
    for executor in ("local", "slurm"):
        config = ThreadSweepConfig(binary=binaries["float"], results_dir=tmp_path / executor, h=0.08,
                                   variants=("parallel3", "gather"), thread_counts=(1, 2), repetitions=2,
                                   steps=3, warmup=0, executor=executor)
        folder, table, interrupted = run_thread_sweep(config, progress=False)
        assert not interrupted
        tables[executor] = load_study(folder).runs
        meta = json.loads((folder / "meta.json").read_text())
        assert meta["complete"] and meta["settings"]["executor"] == executor
    local, slurm = tables["local"], tables["slurm"]
    keys = ["variant", "threads", "repetition"]
    assert list(slurm.columns) == list(local.columns) and len(slurm) == len(local) == 2 * 2 * 2
    assert sorted(map(tuple, slurm[keys].values.tolist())) == sorted(map(tuple, local[keys].values.tolist()))
    assert set(slurm["status"]) == {"ok"} and slurm["node"].notna().all() and local["node"].isna().all()
    # Oversubscribed against the node's own cores, which each row records.
    cores = slurm["node_cores"].astype(int)
    assert (slurm["oversubscribed"].astype(str).str.lower().eq("true") == (slurm["threads"] > cores)).all()


@pytest.mark.parametrize("state, status", [("TIMEOUT", "job_timeout"), ("CANCELLED by 0", "job_cancelled"),
                                           ("FAILED", "job_failed"), ("NODE_FAIL", "job_failed"),
                                           ("OUT_OF_MEMORY", "job_failed"), ("PREEMPTED", "job_cancelled")])
def test_a_job_state_is_a_row_status(state: str, status: str) -> None:
    assert status_of(state) == status and status in JOB_STATUSES


def test_submitit_s_own_end_of_a_job_is_its_status() -> None:
    assert status_of_error("UncompletedJobError: Job not requeued because: timed-out and not checkpointable.") \
        == "job_timeout"
    assert status_of_error("Job not requeued because: preempted ...") == "job_cancelled"
    assert status_of_error("RuntimeError: the driver exited 1") == "job_failed"


def test_scontrol_lines_give_each_task_its_state() -> None:
    text = ("JobId=41 ArrayJobId=40 ArrayTaskId=1 ArrayTaskThrottle=64 JobName=sphbench JobState=COMPLETED "
            "Reason=None\n"
            "JobId=40 ArrayJobId=40 ArrayTaskId=2-5 ArrayTaskThrottle=64 JobName=sphbench JobState=PENDING\n"
            "JobId=42 ArrayJobId=40 ArrayTaskId=0 JobName=sphbench JobState=TIMEOUT Reason=TimeLimit\n"
            "JobId=77 JobName=plain JobState=RUNNING\n")
    assert parse_scontrol(text) == {"40_1": "COMPLETED", "40_0": "TIMEOUT", "77": "RUNNING"}


STUDIES = ("sweep-n", "sweep-threads", "sweep-effects", "sweep-ladder", "sweep-skin", "accuracy", "stress", "peers",
           "ab", "bench")


@pytest.mark.parametrize("command", STUDIES)
def test_every_study_takes_the_executor_options(harness, command: str) -> None:
    done = harness(command, "--help")
    assert done.returncode == 0
    for flag in ("--executor", "--slurm-partition", "--slurm-time", "--slurm-cpus-per-task",
                 "--slurm-array-parallelism", "--slurm-exclusive"):
        assert flag in done.stdout, (command, flag)


def test_slurm_without_its_commands_is_one_line_before_any_folder(binaries, one_error_line, tmp_path: Path) -> None:
    """A PATH without sbatch, scontrol and scancel (an empty folder; the driver given by its
    path): one line, exit 2, no study folder."""
    import os
    import subprocess
    import sys

    from harness.build import REPO_ROOT

    empty = tmp_path / "bin"
    empty.mkdir()
    results = tmp_path / "results"
    done = subprocess.run([sys.executable, "-m", "harness", "sweep-threads", "--results-dir", str(results),
                           "--no-progress", "--binary", str(binaries["float"]), "--executor", "slurm"],
                          cwd=REPO_ROOT, env={**os.environ, "PATH": str(empty)}, capture_output=True, text=True,
                          timeout=600, check=False)
    line = one_error_line(done)
    assert done.returncode == 2 and "sbatch, scontrol, scancel not found: run the study on a SLURM submit host" in line
    assert not results.exists()


@pytest.mark.parametrize("args, words", [
    (("--slurm-time", "1"), "--slurm-time must be >= 2"),
    (("--slurm-array-parallelism", "0"), "--slurm-array-parallelism must be >= 1"),
    (("--slurm-cpus-per-task", "0"), "--slurm-cpus-per-task must be >= 1"),
    (("--slurm-poll", "0"), "--slurm-poll must be > 0"),
])
def test_bad_executor_options_are_one_line(harness, one_error_line, tmp_path: Path, args, words) -> None:
    done = harness("sweep-threads", "--results-dir", tmp_path, "--no-progress", "--executor", "slurm", *args)
    assert done.returncode == 2 and words in one_error_line(done)
    assert not any(tmp_path.iterdir())


def test_a_study_from_several_cpu_models_is_reported_from_one(tmp_path: Path) -> None:
    """The report draws the rows of the CPU model with the most ok rows and names the others
    (harness/study.py one_machine); rows of one model pass whole."""
    from harness.study import Study, one_machine

    runs = pd.DataFrame({"status": ["ok"] * 5 + ["job_failed"], "variant": list("aabbcc"),
                         "cpu_model": ["EPYC", "EPYC", "EPYC", "Xeon", "Xeon", None]})
    kept, left_out = one_machine(Study(tmp_path, {"kind": "n_sweep"}, runs))
    assert list(kept.runs["cpu_model"].fillna("-")) == ["EPYC", "EPYC", "EPYC", "-"] and left_out == {"Xeon": 2}
    same = Study(tmp_path, {"kind": "n_sweep"}, runs.assign(cpu_model="EPYC"))
    kept, left_out = one_machine(same)
    assert kept is same and left_out == {}


class FakeJob:
    """A submitted job as SlurmExecutor reads it: its id and where submitit keeps its files."""

    def __init__(self, folder: Path, job_id: str) -> None:
        self.job_id = job_id
        self.paths = type("Paths", (), {"result_pickle": folder / f"{job_id}_result.pkl",
                                        "stderr": folder / f"{job_id}.err"})()


def _collected(executor: SlurmExecutor, jobs: list[FakeJob], rounds: int) -> list[dict[str, Any]]:
    pending = dict(enumerate(jobs))
    rows = []
    for _ in range(rounds):
        for index, state in executor._ended(pending).items():
            job = pending.pop(index)
            rows += [row for _, row, _ in executor._collect(job, [("naive", 0)], state, label)]
    return rows


def test_a_job_that_leaves_the_queue_without_a_result_is_a_failed_row(tmp_path: Path, monkeypatch) -> None:
    """Seen running, then no longer shown (or its array forgotten), no result: job_failed after
    LOST_SECONDS, never a wait for ever; COMPLETED without a result file: job_failed after the
    grace."""
    monkeypatch.setattr(executor_module, "LOST_SECONDS", 0.0)
    monkeypatch.setattr(executor_module, "RESULT_GRACE_SECONDS", 0.0)
    shown = iter([({"7_0": "RUNNING", "7_1": "COMPLETED"}, {"7"}), ({}, set())])
    monkeypatch.setattr(executor_module, "queue_states", lambda arrays: next(shown))
    executor = SlurmExecutor(SLURM)
    rows = _collected(executor, [FakeJob(tmp_path, "7_0"), FakeJob(tmp_path, "7_1")], rounds=2)
    reasons = {row["job_id"]: row["job_reason"] for row in rows}
    assert {row["status"] for row in rows} == {"job_failed"} and set(reasons) == {"7_0", "7_1"}
    assert "left the queue's view" in reasons["7_0"] and "no result file" in reasons["7_1"]
    assert all(row["cpu_model"] is None and row["node"] is None for row in rows)


def test_a_refused_submission_leaves_no_study_folder(tmp_path: Path) -> None:
    class Refusing:
        def __init__(self, folder: Path) -> None:
            pass

        def map_array(self, *_: Any) -> list[Any]:
            raise RuntimeError("sbatch: error: invalid partition specified: nope")

    writer = _writer(tmp_path)
    with pytest.raises(executor_module.SubmitError, match="invalid partition specified"):
        run_plan(writer, PLAN, measured, label, False, executor=SlurmExecutor(SLURM, backend=Refusing))
    assert not writer.folder.exists()


def test_a_refused_resume_keeps_the_failed_jobs_rows(tmp_path: Path, harness) -> None:
    """A study `resume` cannot finish (a ladder) with job_failed rows: refused in one line, and
    its runs.csv as it was (the rows are dropped only once every check has passed)."""
    writer = StudyWriter(check_study_output("ladder", tmp_path), "ladder", {"executor": "slurm"}, tmp_path)
    writer.append({"study": "ladder", "variant": "binned", "repetition": 0, "status": "ok"})
    writer.append({"study": "ladder", "variant": "gather", "repetition": 0, "status": "job_failed",
                   "job_reason": "SLURM state FAILED"})
    writer.finish()
    before = (writer.folder / "runs.csv").read_text()
    done = harness("resume", writer.folder)
    assert done.returncode == 2 and "cannot be resumed" in done.stderr
    assert (writer.folder / "runs.csv").read_text() == before


def test_ctrl_c_while_submitting_is_held_until_the_ids_are_known() -> None:
    """SIGINT inside held_interrupt does not interrupt the block; the block learns it came."""
    import os
    import signal

    with executor_module.held_interrupt() as came:
        os.kill(os.getpid(), signal.SIGINT)
        assert came == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
