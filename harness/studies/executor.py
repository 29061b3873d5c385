"""Where a study's planned runs go: here, one after another (the harness's own serial loop),
or to a SLURM cluster through submitit, one job of a job array per point.

A point is a planned run without its repetition: every repetition of a point runs serially
inside its one job, so that they share one node, and the rows come back as each job ends.
A job that fails, runs out of time or is cancelled becomes one row per planned run with its
status (JOB_STATUSES), never a lost point; `sphbench resume` runs those again. Ctrl-C
cancels the array (scancel) and leaves the rows that came back. docs/cluster.md.

submitit's LocalExecutor is never used for timing: it starts every job at once
(submitit #1685); the local executor is the serial loop below."""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

from harness.errors import HarnessInputError
from harness.options import option
from harness.provenance import cpu_model, physical_cores
from harness.study import JOB_STATUSES

Item = TypeVar("Item")
RunOne = Callable[[Any, Any], tuple[dict[str, Any], dict[str, Any] | None]]
Label = Callable[[Any], dict[str, Any]]
Point = Callable[[Any], Hashable]

EXECUTORS = ("local", "slurm")
YES_NO = ("yes", "no")
# The row statuses of the planned runs whose job ended without their rows (harness/study.py).
JOB_FAILED, JOB_TIMEOUT, JOB_CANCELLED = JOB_STATUSES
# SLURM's job states (squeue/scontrol JobState) after which a job never runs again.
ENDED_STATES = {"COMPLETED", "FAILED", "TIMEOUT", "CANCELLED", "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED",
                "BOOT_FAIL", "DEADLINE", "REVOKED", "SPECIAL_EXIT"}
# A job that ended COMPLETED has written its result; a shared file system may show it late.
RESULT_GRACE_SECONDS = 30.0
# A job scontrol showed and no longer shows, or whose array it does not know, with no result
# for this long has ended unseen (MinJobAge passed while this process was stopped, say).
LOST_SECONDS = 60.0
GONE = "GONE"
DEFAULT_POLL_SECONDS = 5.0
SLURM_COMMANDS = ("sbatch", "scontrol", "scancel")
MIN_SLURM_MINUTES = 2


@dataclass(frozen=True, kw_only=True)
class ExecutorOptions:
    """The executor options of every study that runs a plan (harness/options.py: each field is
    its option); docs/cluster.md."""

    executor: str = option("--executor", "where the runs go: local (here, one after another) or slurm (one job "
                           "of a job array per point, through submitit; docs/cluster.md)", default="local",
                           choices=EXECUTORS)
    slurm_partition: str | None = option("--slurm-partition", "the partition the jobs go to", default=None,
                                         default_text="the cluster's default")
    slurm_time: int = option("--slurm-time", "minutes each job may run (all of its point's repetitions)",
                             default=60, parse=int)
    slurm_cpus_per_task: int | None = option("--slurm-cpus-per-task", "CPUs per job", default=None, parse=int,
                                             default_text="the most threads any run of the study asks for")
    slurm_array_parallelism: int = option("--slurm-array-parallelism", "jobs of the array running at once",
                                          default=64, parse=int)
    slurm_exclusive: str = option("--slurm-exclusive", "each job has its node to itself (yes for timing: nothing "
                                  "else shares the cores it times)", default="yes", choices=YES_NO)
    slurm_poll: float = option("--slurm-poll", "seconds between looks at the queue", default=DEFAULT_POLL_SECONDS,
                               parse=float)

    def executor_settings(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in ("executor", "slurm_partition", "slurm_time",
                                                        "slurm_cpus_per_task", "slurm_array_parallelism",
                                                        "slurm_exclusive", "slurm_poll")}


class SubmitError(HarnessInputError):
    """sbatch refused the array: nothing ran (run_plan removes a new study's empty folder)."""


class Executor(Protocol):
    """Runs planned items and yields (item, row, build) as each row comes back."""

    local: bool  # the runs share this machine (a timed study waits for it to be quiet)

    def run(self, items: Sequence[Any], run_one: RunOne, label: Label, bar: Any, folder: Path,
            point: Point | None = None) -> Iterator[tuple[Any, dict[str, Any], dict[str, Any] | None]]: ...


class LocalExecutor:
    """The harness's own serial loop: each item in plan order, here."""

    local = True

    def run(self, items: Sequence[Any], run_one: RunOne, label: Label, bar: Any, folder: Path,
            point: Point | None = None) -> Iterator[tuple[Any, dict[str, Any], dict[str, Any] | None]]:
        for item in items:
            bar.set_postfix(**label(item))
            row, build = run_one(item, bar)
            yield item, row, build


def executor_for(options: ExecutorOptions) -> Executor:
    """The options' executor; HarnessInputError for an option no study can run with, or for
    SLURM where its commands are missing (before the study makes its folder)."""
    if options.executor not in EXECUTORS:
        raise HarnessInputError(f"--executor must be one of {', '.join(EXECUTORS)}, got {options.executor!r}")
    if options.slurm_time < MIN_SLURM_MINUTES:
        raise HarnessInputError(f"--slurm-time must be >= {MIN_SLURM_MINUTES} (submitit warns a job 90 s before its "
                                f"limit and ends it there), got {options.slurm_time}")
    if options.slurm_array_parallelism < 1:
        raise HarnessInputError(f"--slurm-array-parallelism must be >= 1, got {options.slurm_array_parallelism}")
    if options.slurm_cpus_per_task is not None and options.slurm_cpus_per_task < 1:
        raise HarnessInputError(f"--slurm-cpus-per-task must be >= 1, got {options.slurm_cpus_per_task}")
    if not options.slurm_poll > 0:
        raise HarnessInputError(f"--slurm-poll must be > 0, got {options.slurm_poll}")
    if options.executor == "local":
        return LocalExecutor()
    missing = missing_commands()
    if missing:
        raise HarnessInputError(f"--executor slurm: {', '.join(missing)} not found: run the study on a SLURM "
                                "submit host (docs/cluster.md)")
    return SlurmExecutor(options)


def missing_commands() -> list[str]:
    """The SLURM commands the executor needs that this machine lacks."""
    return [command for command in SLURM_COMMANDS if shutil.which(command) is None]


def point_key(label: dict[str, Any]) -> tuple[tuple[str, str], ...]:
    """A planned run's point: its label without the repetition."""
    return tuple(sorted((key, str(value)) for key, value in label.items() if key != "repetition"))


def group_points(items: Sequence[Item], point: Point) -> list[list[Item]]:
    """The items grouped by point (one job each), each group in plan order, the groups in the
    order of their first item."""
    groups: dict[Hashable, list[Item]] = {}
    for item in items:
        groups.setdefault(point(item), []).append(item)
    return list(groups.values())


class JobLog:
    """What a run reports while it runs, in a job: to the job's stderr (its log file)."""

    def write(self, message: str, file: Any = None) -> None:
        print(message, file=sys.stderr, flush=True)

    def set_postfix(self, **_: Any) -> None:
        pass


def job_identity() -> dict[str, Any]:
    """The node, CPU model, physical cores and SLURM job id of the job this runs in."""
    array, task = os.environ.get("SLURM_ARRAY_JOB_ID"), os.environ.get("SLURM_ARRAY_TASK_ID")
    job = f"{array}_{task}" if array and task else os.environ.get("SLURM_JOB_ID")
    return {"node": os.environ.get("SLURMD_NODENAME") or socket.gethostname(), "cpu_model": cpu_model(),
            "node_cores": physical_cores(), "job_id": job}


@dataclass(frozen=True)
class PointJob:
    """A job's function: every planned run of one point, serially; its rows stamped with the
    job's node, CPU model, physical cores and id, and oversubscribed against those cores."""

    run_one: RunOne

    def __call__(self, items: Sequence[Any]) -> list[tuple[dict[str, Any], dict[str, Any] | None]]:
        identity = job_identity()
        results = []
        for item in items:
            row, build = self.run_one(item, JobLog())
            row = {**row, **identity}
            if row.get("threads") is not None:  # against the node's cores, not the submitting machine's
                row["oversubscribed"] = int(row["threads"]) > identity["node_cores"]
            results.append((row, build))
        return results


def job_rows(items: Sequence[Any], label: Label, status: str, job_id: str | None,
             reason: str) -> list[tuple[Any, dict[str, Any]]]:
    """The rows of a job's planned runs when the job ended without them, each with its item
    (run_plan adds the study's name)."""
    return [(item, {**label(item), "status": status, "job_id": job_id, "job_reason": reason, "steps": 0,
                    "node": None, "node_cores": None, "cpu_model": None}) for item in items]


def status_of(state: str) -> str:
    """The row status of a job that ended in SLURM state `state` without its rows."""
    if state.startswith("TIMEOUT") or state == "DEADLINE":
        return JOB_TIMEOUT
    if state.startswith("CANCELLED") or state in ("PREEMPTED", "REVOKED"):
        return JOB_CANCELLED
    return JOB_FAILED


EXCEPTION_LINE = re.compile(r"^[A-Za-z_][\w.]*(Error|Exception|Exit|Interrupt)\b")


def error_line(text: str | None) -> str:
    """The exception's own line of a job's traceback (submitit's FailedJobError wraps it in the
    trace and the logs' paths), else the text's last line."""
    lines = [line.strip() for line in (text or "").splitlines()]
    raised = [line for line in lines if EXCEPTION_LINE.match(line)]
    return raised[-1][:300] if raised else last_line(text)


def status_of_error(text: str) -> str:
    """The row status of a job that ended with an error: submitit ends a job that SLURM warns
    of its time limit (USR2, 90 s before it) or of a preemption with its own error."""
    if "not requeued because: timed-out" in text:
        return JOB_TIMEOUT
    if "preempted" in text and "not requeued" in text:
        return JOB_CANCELLED
    return JOB_FAILED


def last_line(text: str | None) -> str:
    lines = [line.strip() for line in (text or "").splitlines() if line.strip()]
    return lines[-1][:300] if lines else ""


class SlurmExecutor:
    """One job per point, in one job array submitted through submitit; rows come back as each
    job ends. The queue is read with scontrol (it needs no accounting database, which a
    single-node SLURM lacks and sacct would need)."""

    local = False

    def __init__(self, options: ExecutorOptions, backend: Callable[[Path], Any] | None = None) -> None:
        self.options = options
        self._seen: set[str] = set()             # jobs scontrol has shown by their own id
        self._missing: dict[str, float] = {}     # since when a seen job is no longer shown
        self._completed: dict[str, float] = {}   # since when a job is COMPLETED without its result
        # submitit's executor class for a folder (tests: DebugExecutor); None: SlurmExecutor
        self.backend = backend

    def _submitit(self, folder: Path, cpus: int) -> Any:
        if self.backend is not None:
            return self.backend(folder)
        try:
            import submitit
        except ImportError as exc:
            raise HarnessInputError(f"--executor slurm needs submitit ({exc}); `make venv` installs it") from exc
        executor = submitit.SlurmExecutor(folder=str(folder), max_num_timeout=0)
        parameters: dict[str, Any] = dict(time=self.options.slurm_time, cpus_per_task=cpus, ntasks_per_node=1,
                                          array_parallelism=self.options.slurm_array_parallelism,
                                          job_name="sphbench")
        if self.options.slurm_partition:
            parameters["partition"] = self.options.slurm_partition
        if self.options.slurm_exclusive == "yes":
            parameters["exclusive"] = True
        executor.update_parameters(**parameters)
        return executor

    def run(self, items: Sequence[Any], run_one: RunOne, label: Label, bar: Any, folder: Path,
            point: Point | None = None) -> Iterator[tuple[Any, dict[str, Any], dict[str, Any] | None]]:
        """`folder`: the study's; submitit's files go into its slurm/."""
        groups = group_points(items, point or (lambda item: point_key(label(item))))
        if not groups:
            return
        cpus = self.options.slurm_cpus_per_task or self._most_threads(items, label)
        executor = self._submitit(Path(folder) / "slurm", cpus)
        jobs: list[Any] = []
        pending: dict[int, Any] = {}
        try:
            # Ctrl-C while sbatch submits waits until the array's ids are known, so that the
            # finally below can cancel what was queued.
            with held_interrupt() as interrupted:
                try:
                    jobs = executor.map_array(PointJob(run_one), groups)
                except Exception as exc:  # sbatch refused the array (or died of the Ctrl-C)
                    if interrupted:
                        print("harness: interrupted while submitting: jobs named sphbench may be queued "
                              "(squeue -n sphbench; scancel them)", file=sys.stderr)
                        raise KeyboardInterrupt from exc
                    raise SubmitError(f"--executor slurm: the job array was not submitted: "
                                      f"{error_line(str(exc))}") from exc
            pending = dict(enumerate(jobs))
            if interrupted:
                raise KeyboardInterrupt
            array = str(jobs[0].job_id).split("_")[0]
            finished = 0
            bar.set_postfix(jobs=f"0/{len(jobs)}", array=array)
            while pending:
                ended = self._ended(pending)
                for index in ended:
                    job = pending.pop(index)
                    for item, row, build in self._collect(job, groups[index], ended[index], label):
                        yield item, row, build
                    finished += 1
                    bar.set_postfix(jobs=f"{finished}/{len(jobs)}", running=len(pending), array=array)
                if pending and not ended:
                    time.sleep(self.options.slurm_poll)
        finally:
            if pending and self.backend is None:
                cancel(sorted({str(job.job_id).split("_")[0] for job in pending.values()}))

    def _most_threads(self, items: Sequence[Any], label: Label) -> int:
        """The most threads a run asks for: its label's (the thread sweep's), else the study's
        one --threads."""
        study = getattr(self.options, "threads", None)
        return max([int(label(item).get("threads") or 1) for item in items]
                   + ([study] if isinstance(study, int) else []))

    def _ended(self, pending: dict[int, Any]) -> dict[int, str]:
        """The pending jobs that have ended, each with its state: its result written, a SLURM
        state after which it never runs again, or GONE, a job that left the queue's view
        without a result (scontrol forgets ended jobs after MinJobAge) for LOST_SECONDS."""
        if self.backend is not None:  # submitit's DebugExecutor runs a job when its result is asked
            return {index: "COMPLETED" for index in pending}
        states, known = queue_states(sorted({str(job.job_id).split("_")[0] for job in pending.values()}))
        now = time.monotonic()
        ended = {}
        for index, job in pending.items():
            job_id = str(job.job_id)
            if Path(job.paths.result_pickle).exists():
                ended[index] = "COMPLETED"
                continue
            state = states.get(job_id)
            if state is not None:
                self._seen.add(job_id)
                self._missing.pop(job_id, None)
            elif job_id in self._seen or job_id.split("_")[0] not in known:
                since = self._missing.setdefault(job_id, now)
                if now - since >= LOST_SECONDS:
                    ended[index] = GONE
                continue
            if state is None or state.split()[0] not in ENDED_STATES:
                continue
            if state.startswith("COMPLETED"):
                # Its result is on its way (a shared file system lags): wait for it a while.
                since = self._completed.setdefault(job_id, now)
                if now - since < RESULT_GRACE_SECONDS:
                    continue
            ended[index] = state
        return ended

    def _collect(self, job: Any, items: Sequence[Any], state: str,
                 label: Label) -> Iterator[tuple[Any, dict[str, Any], dict[str, Any] | None]]:
        job_id = str(job.job_id)
        has_result = self.backend is not None or Path(job.paths.result_pickle).exists()
        if state.startswith("COMPLETED") and has_result:
            try:
                # The job's own error (a driver that failed): its line; the job's log has the rest.
                error = job.exception()
                results = job.result() if error is None else None
            except Exception as exc:  # a result file cut short, or one submitit cannot read
                error, results = exc, None
            if results is None:
                text = str(error)
                reason = error_line(text) or type(error).__name__
                for item, row in job_rows(items, label, status_of_error(text), job_id, reason):
                    yield item, row, None
                return
            for item, (row, build) in zip(items, results):
                yield item, {**row, "job_id": row.get("job_id") or job_id}, build
            return
        if state == GONE:
            reason = f"left the queue's view without a result for {LOST_SECONDS:g} s"
        elif state.startswith("COMPLETED"):
            reason = f"SLURM state COMPLETED, but no result file after {RESULT_GRACE_SECONDS:g} s"
        else:
            reason = f"SLURM state {state}"
        stderr = last_line(_read(Path(job.paths.stderr)))
        if stderr:
            reason += f": {stderr}"
        status = JOB_FAILED if state == GONE or state.startswith("COMPLETED") else status_of(state)
        for item, row in job_rows(items, label, status, job_id, reason):
            yield item, row, None


@contextmanager
def held_interrupt() -> Iterator[list[bool]]:
    """SIGINT held for the block (in the main thread): the list it yields says whether one came."""
    came: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield came
        return
    previous = signal.signal(signal.SIGINT, lambda *_: came.append(True))
    try:
        yield came
    finally:
        signal.signal(signal.SIGINT, previous)


def _read(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None


STATE = re.compile(r"\bJobId=(\d+)\b.*?\bArrayJobId=(\d+) ArrayTaskId=(\S+)\b.*?\bJobState=(\S+)")
PLAIN = re.compile(r"\bJobId=(\d+)\b.*?\bJobState=(\S+)")


def parse_scontrol(text: str) -> dict[str, str]:
    """`scontrol show job -o` lines as {job id: state}; array tasks as "<array>_<task>" (a
    pending range of tasks is not yet any task's state, and is left out)."""
    states: dict[str, str] = {}
    for line in text.splitlines():
        array = STATE.search(line)
        if array:
            job, array_id, task, state = array.groups()
            if task.isdigit():
                states[f"{array_id}_{task}"] = state
            continue
        plain = PLAIN.search(line)
        if plain:
            states[plain.group(1)] = plain.group(2)
    return states


def queue_states(arrays: Sequence[str]) -> tuple[dict[str, str], set[str]]:
    """Every task's state of the job arrays, from scontrol (finished jobs stay listed for
    SLURM's MinJobAge, 300 s by default; polls come far more often), and the arrays scontrol
    knows (an array it has forgotten, or a failed call, is not among them)."""
    states: dict[str, str] = {}
    known: set[str] = set()
    for array in arrays:
        done = subprocess.run(["scontrol", "show", "job", "-o", array], capture_output=True, text=True, check=False)
        if done.returncode == 0:
            states.update(parse_scontrol(done.stdout))
            known.add(array)
    return states, known


def cancel(arrays: Sequence[str]) -> None:
    """Cancel the job arrays (scancel), saying so."""
    if not arrays:
        return
    print(f"harness: cancelling SLURM job array(s) {', '.join(arrays)}", file=sys.stderr)
    subprocess.run(["scancel", *arrays], check=False)
