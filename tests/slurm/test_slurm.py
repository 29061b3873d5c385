"""`--executor slurm` against a real single-node SLURM (make slurm-test; conftest.py starts it):
a sweep through sbatch gives the rows a local one gives, in shape and count, each naming its
node and job, and the report draws it like a local one; a job that fails and a job that is
cancelled and a job past its time become rows with their status; the benchmarks run as one job;
Ctrl-C cancels the array and leaves a readable,
interrupted study."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cloudpickle
import pandas as pd
import pytest
from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.studies.executor import ExecutorOptions, SlurmExecutor

# The jobs unpickle this module's functions: they travel by value (tests/ is no package).
cloudpickle.register_pickle_by_value(sys.modules[__name__])

SWEEP = ("sweep-n", "--h", "0.1,0.08", "--variants", "binned,symmetric", "--repetitions", "3", "--min-n", "0",
         "--warmup", "0", "--steps", "3", "--no-progress")
FAST = ("--slurm-poll", "0.5", "--slurm-time", "5")
KEYS = ["variant", "n", "repetition"]


def harness(cluster, *args: object, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "harness", *map(str, args)], cwd=REPO_ROOT, env=cluster.env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def only_study(folder: Path) -> Path:
    studies = [path for path in folder.iterdir() if (path / "meta.json").is_file()]
    assert len(studies) == 1, studies
    return studies[0]


def test_the_node_is_idle(slurm_cluster) -> None:
    done = slurm_cluster.run("sinfo", "-h", "-N", "-o", "%N %T")
    assert done.stdout.split() == ["localhost", "idle"], done.stdout + done.stderr


def test_a_sweep_through_slurm_matches_a_local_one(slurm_cluster, binaries, tmp_path: Path) -> None:
    """Same rows (variant, n, repetition), columns and statuses; each SLURM row names the node,
    the CPU model and its job (one job per point, its repetitions inside it); the report draws
    both studies' figures alike."""
    took = {}
    for executor in ("local", "slurm"):
        begun = time.monotonic()
        done = harness(slurm_cluster, *SWEEP, "--binary", binaries["float"], "--results-dir", tmp_path / executor,
                       "--executor", executor, *FAST)
        took[executor] = time.monotonic() - begun
        assert done.returncode == 0, done.stderr[-2000:]
    local = pd.read_csv(only_study(tmp_path / "local") / "runs.csv")
    slurm_folder = only_study(tmp_path / "slurm")
    slurm = pd.read_csv(slurm_folder / "runs.csv")
    print(f"wall time of the same sweep: local {took['local']:.1f} s, through SLURM {took['slurm']:.1f} s")
    assert list(slurm.columns) == list(local.columns)
    assert len(slurm) == len(local) == 2 * 2 * 3
    assert sorted(map(tuple, slurm[KEYS].values.tolist())) == sorted(map(tuple, local[KEYS].values.tolist()))
    assert set(slurm["status"]) == set(local["status"]) == {"ok"}
    assert set(slurm["node"]) == {"localhost"} and local["node"].isna().all()
    assert slurm["cpu_model"].notna().all() and slurm["job_id"].notna().all()
    jobs = slurm.groupby(["variant", "n"])["job_id"].nunique()
    assert (jobs == 1).all() and slurm["job_id"].nunique() == 4
    meta = json.loads((slurm_folder / "meta.json").read_text())
    assert meta["complete"] and meta["settings"]["executor"] == "slurm"
    figures = {}
    for executor in ("local", "slurm"):
        reports = tmp_path / f"reports-{executor}"
        done = harness(slurm_cluster, "report", "--n-sweep", only_study(tmp_path / executor), "--results-dir",
                       tmp_path / executor, "--reports-dir", reports)
        assert done.returncode == 0, done.stderr[-2000:]
        figures[executor] = sorted(path.name for path in reports.glob("*.png"))
    assert figures["slurm"] == figures["local"] and "n_sweep.png" in figures["slurm"]


def test_the_benchmarks_run_as_one_job(slurm_cluster, tmp_path: Path) -> None:
    """`bench --executor slurm`: the binary's one process in one job; its rows as a local run's,
    meta.json's job naming the node."""
    done = harness(slurm_cluster, "bench", "--results-dir", tmp_path, "--executor", "slurm", *FAST, "--",
                   "--benchmark_filter=^density/binned/dam_break/n:1000/threads:1", "--benchmark_min_time=0.01")
    assert done.returncode == 0, done.stderr[-2000:]
    study = only_study(tmp_path)
    meta = json.loads((study / "meta.json").read_text())
    assert meta["job"]["node"] == "localhost" and meta["job"]["job_id"] and meta["complete"]
    rows = pd.read_csv(study / "runs.csv")
    assert len(rows) >= 1 and set(rows["kernel"]) == {"density"}


def fails_on_symmetric(item: tuple[str, int], _: Any) -> tuple[dict[str, Any], None]:
    variant, repetition = item
    if variant == "symmetric":
        raise RuntimeError(f"the driver failed on {variant}")
    return {"variant": variant, "repetition": repetition, "status": "ok"}, None


def cancels_itself(item: tuple[str, int], _: Any) -> tuple[dict[str, Any], None]:
    variant, repetition = item
    if variant == "symmetric":
        subprocess.run(["scancel", os.environ["SLURM_JOB_ID"]], check=False)
        time.sleep(120)
    return {"variant": variant, "repetition": repetition, "status": "ok"}, None


def outlasts_its_time(item: tuple[str, int], _: Any) -> tuple[dict[str, Any], None]:
    if item[0] == "symmetric":
        time.sleep(600)
    return {"variant": item[0], "repetition": item[1], "status": "ok"}, None


def label(item: tuple[str, int]) -> dict[str, Any]:
    return {"variant": item[0], "repetition": item[1]}


def run_on(folder: Path, run_one, minutes: int = 5) -> list[dict[str, Any]]:
    plan = [(variant, repetition) for repetition in range(2) for variant in ("binned", "symmetric")]
    executor = SlurmExecutor(ExecutorOptions(executor="slurm", slurm_poll=0.5, slurm_time=minutes))
    with tqdm(disable=True) as bar:
        return [row for _, row, _ in executor.run(plan, run_one, label, bar, folder)]


def test_a_failed_job_is_a_row_with_its_reason(slurm_cluster, tmp_path: Path) -> None:
    rows = pd.DataFrame(run_on(tmp_path, fails_on_symmetric))
    assert len(rows) == 4
    failed = rows[rows["variant"] == "symmetric"]
    assert set(failed["status"]) == {"job_failed"} and failed["job_reason"].str.contains("driver failed").all()
    assert set(rows[rows["variant"] == "binned"]["status"]) == {"ok"}
    assert rows["job_id"].notna().all()


def test_a_cancelled_job_is_a_row(slurm_cluster, tmp_path: Path) -> None:
    rows = pd.DataFrame(run_on(tmp_path, cancels_itself))
    assert len(rows) == 4
    cancelled = rows[rows["variant"] == "symmetric"]
    assert set(cancelled["status"]) == {"job_cancelled"}, rows.to_dict("records")
    assert cancelled["job_reason"].str.contains("CANCELLED").all()
    assert set(rows[rows["variant"] == "binned"]["status"]) == {"ok"}


def test_a_job_past_its_time_is_a_row(slurm_cluster, tmp_path: Path) -> None:
    """--slurm-time 2 and a job that sleeps: SLURM warns it 90 s before its limit (submitit's
    USR2), and submitit ends it then."""
    rows = pd.DataFrame(run_on(tmp_path, outlasts_its_time, minutes=2))
    late = rows[rows["variant"] == "symmetric"]
    assert len(rows) == 4 and set(late["status"]) == {"job_timeout"}, rows.to_dict("records")
    assert late["job_reason"].str.contains("timed-out").all()


def test_ctrl_c_cancels_the_array_and_leaves_a_readable_study(slurm_cluster, binaries, tmp_path: Path) -> None:
    """SIGINT while the jobs run: the harness cancels its array (the queue empties), exits as an
    interrupted study does, and the study folder reads as interrupted. It starts on an empty
    queue: an earlier test's job may still be completing there (the one past its time is ended
    by its USR2), and a job already queued would send the SIGINT before the harness has begun."""
    deadline = time.monotonic() + 120
    while slurm_cluster.queue():
        assert time.monotonic() < deadline, slurm_cluster.queue()
        time.sleep(0.5)
    process = subprocess.Popen([sys.executable, "-m", "harness", "sweep-n", "--h", "0.05,0.04", "--variants",
                                "naive", "--repetitions", "2", "--min-n", "0", "--warmup", "0", "--steps", "2000",
                                "--no-progress", "--binary", str(binaries["float"]), "--results-dir",
                                str(tmp_path), "--executor", "slurm", *FAST],
                               cwd=REPO_ROOT, env=slurm_cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    deadline = time.monotonic() + 120
    while not slurm_cluster.queue():
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode != 0 and "cancelling SLURM job array" in stderr, stderr[-2000:]
    deadline = time.monotonic() + 60
    while slurm_cluster.queue():
        assert time.monotonic() < deadline, slurm_cluster.queue()
        time.sleep(0.5)
    study = only_study(tmp_path)
    meta = json.loads((study / "meta.json").read_text())
    assert meta["interrupted"] and not meta["complete"]
    pd.read_csv(study / "runs.csv")
