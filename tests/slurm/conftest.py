"""A real single-node SLURM for the tests of `--executor slurm` (make slurm-test, docs/cluster.md).

The session fixture writes a slurm.conf for this machine alone (localhost, its CPUs as
`slurmd -C` reads them, one partition, proctrack/linuxproc, no cgroups, no accounting
database), starts munged, slurmctld and slurmd as its own processes (no systemd) on ports
and a socket of their own, waits until sinfo shows the node idle, and at the end stops
exactly the processes it started, by PID. Where the machine cannot run SLURM (not
`make slurm-test`, not root, the commands missing) every test here skips with the reason in
one line, and the rest of the suite runs."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "scontrol", "sinfo", "squeue", "scancel", "srun")
NODE = "localhost"
PARTITION = "sphbench"
IDLE_WITHIN_SECONDS = 90.0


@dataclass(frozen=True)
class Cluster:
    """The running cluster: its folder (configuration, state, logs), slurm.conf, and the
    environment its clients need (SLURM_CONF)."""

    folder: Path
    conf: Path
    env: dict[str, str]

    def run(self, *command: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
        return subprocess.run(list(command), env=self.env, capture_output=True, text=True, timeout=timeout,
                              check=False)

    def queue(self) -> list[str]:
        """The jobs SLURM still holds as pending or running, one line each."""
        return [line for line in self.run("squeue", "-h", "-o", "%i %T").stdout.splitlines() if line.strip()]


def why_not() -> str | None:
    """Why this machine cannot run the SLURM tests, in one line, or None."""
    if os.environ.get("SPHBENCH_SLURM") != "1":
        return "the SLURM tests run under `make slurm-test` (it installs SLURM and sets SPHBENCH_SLURM=1)"
    if os.geteuid() != 0:
        return "the SLURM tests start slurmd, which runs jobs as their users: they need root"
    missing = [tool for tool in (*DAEMONS, *CLIENTS) if shutil.which(tool) is None]
    if missing:
        return f"SLURM is not installed ({', '.join(missing)} missing; Debian: apt-get install slurm-wlm munge)"
    return None


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def node_line() -> str:
    """This machine's hardware as slurmd reads it (`slurmd -C`), under the node name NODE."""
    done = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, timeout=60, check=False)
    line = next((line for line in done.stdout.splitlines() if line.startswith("NodeName=")), "")
    fields = dict(part.split("=", 1) for part in line.split() if "=" in part)
    cpus = fields.get("CPUs") or str(os.cpu_count() or 1)
    memory = max(256, int(int(fields.get("RealMemory", "1024")) * 0.8))
    shape = " ".join(f"{key}={fields[key]}" for key in ("Boards", "SocketsPerBoard", "CoresPerSocket",
                                                       "ThreadsPerCore") if key in fields)
    return f"NodeName={NODE} NodeAddr=127.0.0.1 CPUs={cpus} {shape} RealMemory={memory} State=UNKNOWN"


def slurm_conf(folder: Path) -> str:
    return "\n".join([
        "ClusterName=sphbench",
        f"SlurmctldHost={NODE}(127.0.0.1)",
        "SlurmUser=root",
        "SlurmdUser=root",
        "AuthType=auth/munge",
        "CredType=cred/munge",
        f"AuthInfo=socket={folder / 'munge.socket'}",
        f"SlurmctldPort={_free_port()}",
        f"SlurmdPort={_free_port()}",
        f"StateSaveLocation={folder / 'ctld'}",
        f"SlurmdSpoolDir={folder / 'slurmd'}",
        f"SlurmctldPidFile={folder / 'slurmctld.pid'}",
        f"SlurmdPidFile={folder / 'slurmd.pid'}",
        f"SlurmctldLogFile={folder / 'slurmctld.log'}",
        f"SlurmdLogFile={folder / 'slurmd.log'}",
        "ProctrackType=proctrack/linuxproc",
        "TaskPlugin=task/none",
        "JobAcctGatherType=jobacct_gather/none",
        "AccountingStorageType=accounting_storage/none",
        "SchedulerType=sched/backfill",
        "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core",
        "MpiDefault=none",
        "ReturnToService=2",
        "SlurmdTimeout=60",
        "MinJobAge=300",
        "KillWait=5",
        node_line(),
        f"PartitionName={PARTITION} Nodes={NODE} Default=YES MaxTime=INFINITE State=UP",
        "",
    ])


def _start(command: list[str], log: Path, env: dict[str, str]) -> subprocess.Popen[bytes]:
    with open(log, "ab") as stream:
        return subprocess.Popen(command, stdout=stream, stderr=subprocess.STDOUT, env=env, start_new_session=True)


def _stop(processes: list[subprocess.Popen[bytes]]) -> None:
    """Stop exactly the daemons this fixture started, newest first, by PID."""
    for process in reversed(processes):
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=20)


def _node_state(env: dict[str, str]) -> str:
    done = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], env=env, capture_output=True, text=True, timeout=30,
                          check=False)
    return done.stdout.strip()


@pytest.fixture(scope="session")
def slurm_cluster() -> Iterator[Cluster]:
    reason = why_not()
    if reason:
        pytest.skip(reason)
    # A short path: a munge socket's path must fit a sockaddr_un (108 bytes).
    folder = Path(tempfile.mkdtemp(prefix="sphbench-slurm-", dir="/tmp"))
    for part in ("ctld", "slurmd", "munge"):
        (folder / part).mkdir()
    key = folder / "munge" / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o400)
    conf = folder / "slurm.conf"
    conf.write_text(slurm_conf(folder), encoding="utf-8")
    env = {**os.environ, "SLURM_CONF": str(conf)}
    processes: list[subprocess.Popen[bytes]] = []
    try:
        processes.append(_start(["munged", "--foreground", "--force", f"--key-file={key}",
                                 f"--socket={folder / 'munge.socket'}", f"--pid-file={folder / 'munge' / 'pid'}",
                                 f"--seed-file={folder / 'munge' / 'seed'}", f"--log-file={folder / 'munge.log'}"],
                                folder / "munged.out", env))
        deadline = time.monotonic() + 30
        while not (folder / "munge.socket").exists():
            if processes[0].poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"munged did not start: {(folder / 'munged.out').read_text(errors='replace')[-400:]}")
            time.sleep(0.2)
        processes.append(_start(["slurmctld", "-D", "-c", "-f", str(conf)], folder / "slurmctld.out", env))
        processes.append(_start(["slurmd", "-D", "-N", NODE, "-f", str(conf)], folder / "slurmd.out", env))
        deadline = time.monotonic() + IDLE_WITHIN_SECONDS
        while _node_state(env) != "idle":
            dead = [process.args[0] for process in processes if process.poll() is not None]
            if dead or time.monotonic() > deadline:
                logs = " | ".join((folder / f"{name}.log").read_text(errors="replace")[-300:]
                                  for name in ("slurmctld", "slurmd") if (folder / f"{name}.log").exists())
                pytest.fail(f"the node is not idle after {IDLE_WITHIN_SECONDS:g} s (state {_node_state(env)!r}, "
                            f"exited: {dead}): {logs}")
            time.sleep(0.5)
        with pytest.MonkeyPatch.context() as patch:
            # submitit's sbatch and the harness's scontrol read the cluster's slurm.conf.
            patch.setenv("SLURM_CONF", str(conf))
            yield Cluster(folder, conf, env)
    finally:
        _stop(processes)
        shutil.rmtree(folder, ignore_errors=True)
