"""Where and from what a measurement came: commit, host, CPU, date (docs/design.md section 7)."""

from __future__ import annotations

import os
import platform
import resource
import socket
import subprocess
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any


def provenance(repo_root: Path) -> dict[str, Any]:
    """Metadata stored with every run and every result row."""
    commit, dirty = git_state(repo_root)
    return {
        "date": utc_now().isoformat(timespec="seconds"),
        "hostname": socket.gethostname(),
        "cpu_model": cpu_model(),
        "git_commit": commit,
        "git_dirty": dirty,
    }


def utc_now() -> datetime:
    return datetime.now(timezone.utc)


def git_state(repo_root: Path) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the repository, or (None, None) where git cannot tell."""
    commit = _git(repo_root, "rev-parse", "HEAD")
    if commit is None:
        return None, None
    # Untracked files (results being written, say) do not change what was built.
    status = _git(repo_root, "status", "--porcelain", "--untracked-files=no")
    return commit, (bool(status) if status is not None else None)


# What a study's times depend on: the C sources (the variants, their core, the driver whose
# options hold the defaults the runs take, the benchmarks' kernels) and the build's flags.
TIMED_SOURCES = ("variants", "Makefile")


def sources_changed_since(repo_root: Path, commit: str) -> list[str] | None:
    """The timed sources (TIMED_SOURCES) that differ between `commit` and the working tree,
    new files not yet committed included, sorted; None where git cannot tell (no repository,
    a commit this clone lacks)."""
    changed = _git(repo_root, "diff", "--name-only", commit, "--", *TIMED_SOURCES)
    new = _git(repo_root, "ls-files", "--others", "--exclude-standard", "--", *TIMED_SOURCES)
    if changed is None or new is None:
        return None
    return sorted({line for line in (changed + "\n" + new).splitlines() if line})


def in_repository(repo_root: Path) -> bool:
    """Whether git sees a repository with a commit at repo_root."""
    return _git(repo_root, "rev-parse", "HEAD") is not None


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU model name from /proc/cpuinfo, or what platform knows elsewhere."""
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _git(repo_root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args], cwd=repo_root, capture_output=True, text=True, timeout=30, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


LIBRARIES = ("numpy", "pandas", "scipy", "matplotlib", "tqdm")


def machine_info() -> dict[str, Any]:
    """What the timings depend on: CPU, cores, caches, memory, governor, software."""
    return {
        "hostname": socket.gethostname(),
        "cpu_model": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "cores": physical_cores(),
        "caches": cpu_caches(),
        "memory_bytes": memory_bytes(),
        "governor": _read_text(Path("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor")),
        "kernel": platform.release(),
        "python": platform.python_version(),
        "libraries": {name: _version(name) for name in LIBRARIES},
    }


def load_average() -> float | None:
    """The 1-minute load average (runnable and running threads, exponentially averaged), or None
    where the system does not say."""
    try:
        return float(os.getloadavg()[0])
    except OSError:
        return None


def machine_state() -> dict[str, Any]:
    """How busy the machine is now, as pyperf's `system show` and Google Benchmark's load_avg
    report it: the 1-, 5- and 15-minute load averages, the runnable threads right now (of
    /proc/loadavg, this reader included), the CPU frequency governor and SMT where readable."""
    try:
        loads: list[float | None] = [float(value) for value in os.getloadavg()]
    except OSError:
        loads = [None, None, None]
    text = _read_text(Path("/proc/loadavg"))
    running = None
    if text and len(text.split()) > 3 and "/" in text.split()[3]:
        running = int(text.split()[3].split("/")[0])
    return {"load_1m": loads[0], "load_5m": loads[1], "load_15m": loads[2], "runnable": running,
            "governor": _read_text(Path("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor")),
            "smt": _read_text(Path("/sys/devices/system/cpu/smt/active"))}


def _cpu_ticks(proc: Path) -> dict[int, tuple[str, int]]:
    """pid -> (command name, user + system clock ticks so far), from /proc/PID/stat."""
    ticks = {}
    for stat in proc.glob("[0-9]*/stat"):
        text = _read_text(stat)
        if not text or ")" not in text:
            continue
        name = text[text.index("(") + 1:text.rindex(")")]
        fields = text[text.rindex(")") + 2:].split()
        try:
            ticks[int(stat.parent.name)] = (name, int(fields[11]) + int(fields[12]))
        except (IndexError, ValueError):
            continue
    return ticks


def busy_processes(interval: float = 0.25, share: float = 0.1, proc: Path = Path("/proc")) -> list[dict[str, Any]]:
    """The processes other than this one that used at least `share` of a core over `interval`
    seconds, busiest first: what else is running (pyperf's `system show` lists them too)."""
    first = _cpu_ticks(proc)
    time.sleep(interval)
    second = _cpu_ticks(proc)
    try:
        hertz = os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError):
        return []
    busy = []
    for pid, (name, ticks) in second.items():
        if pid == os.getpid() or pid not in first:
            continue
        used = (ticks - first[pid][1]) / hertz / interval
        if used >= share:
            busy.append({"pid": pid, "name": name, "cores": round(used, 2)})
    return sorted(busy, key=lambda item: -item["cores"])


def describe_busy(busy: list[dict[str, Any]]) -> str:
    return ", ".join(f"{item['name']} (pid {item['pid']}, {item['cores']:.0%} of a core)" for item in busy[:5]) \
        or "no single process"


def wait_for_quiet(limit: float, quiet_load: float, poll: float = 5.0,
                   say: Any = None) -> tuple[float, bool]:
    """Wait up to `limit` seconds for the 1-minute load average to fall to `quiet_load`; returns
    (seconds waited, quiet). `say` gets one line when the wait begins."""
    started = time.monotonic()
    told = False
    while True:
        load = load_average()
        if load is None or load <= quiet_load:
            return time.monotonic() - started, True
        waited = time.monotonic() - started
        if waited >= limit:
            return waited, False
        if not told and say is not None:
            say(f"harness: waiting up to {limit:g} s for a quiet machine: the 1-minute load average is {load:.2f}; "
                f"busy: {describe_busy(busy_processes())}")
            told = True
        time.sleep(min(poll, max(limit - waited, 0.01)))


def settle(wait: float, quiet_load: float, cores: int, say: Any = None) -> tuple[dict[str, Any], str | None]:
    """The machine as a study's timed runs start: after waiting up to `wait` seconds for a
    1-minute load average of at most `quiet_load`, its state (machine_state, what else is busy,
    the seconds waited), and a warning where it is still busy (None where it is quiet)."""
    waited, _ = wait_for_quiet(wait, quiet_load, say=say) if wait > 0 else (0.0, True)
    state = {**machine_state(), "busy_processes": busy_processes(), "waited_seconds": round(waited, 1)}
    load = state["load_1m"]
    if load is None or load <= quiet_load:
        return state, None
    return state, (f"the 1-minute load average is {load:.2f} on {cores} cores as the runs start (busy: "
                   f"{describe_busy(state['busy_processes'])}): these timings will be noisy (each row records its "
                   "load_1m and the cores other work kept busy beside it; the report marks a study run under load"
                   + ("; --wait-quiet SECONDS waits for a quiet machine)" if wait <= 0 else f"; waited {waited:.0f} s)"))


@dataclass(frozen=True)
class RunStamp:
    """When a run started, how busy the machine was then, and the CPU counters that tell,
    once it ends, what else ran beside it (other_cores)."""

    date: str
    load_1m: float | None
    busy_seconds: float | None  # every CPU's non-idle time so far, steal included (/proc/stat)
    own_seconds: float          # this process's and its finished children's CPU time so far
    started: float              # time.monotonic()


def run_stamp() -> RunStamp:
    return RunStamp(utc_now().isoformat(timespec="seconds"), load_average(), _busy_seconds(), _own_seconds(),
                    time.monotonic())


def run_fields(start: RunStamp) -> dict[str, Any]:
    """A run's row fields of its stamp, called as the run has ended: when it began, the load
    average then, and the cores other work kept busy beside it since (other_cores)."""
    return {"date": start.date, "load_1m": start.load_1m, "other_cores": other_cores(start)}


def _busy_seconds(stat: Path = Path("/proc/stat")) -> float | None:
    """Non-idle CPU time of all CPUs since boot (user, nice, system, irq, softirq and steal:
    time the hypervisor gave another guest is time this run did not get)."""
    text = _read_text(stat)
    if not text or not text.startswith("cpu "):
        return None
    try:
        fields = [int(value) for value in text.splitlines()[0].split()[1:]]
        hertz = os.sysconf("SC_CLK_TCK")
    except (ValueError, OSError):
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = (fields + [0] * 8)[:8]
    return (user + nice + system + irq + softirq + steal) / hertz


def _own_seconds() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def other_cores(start: RunStamp) -> float | None:
    """The cores something other than this process and the children it waited for kept busy,
    on average, since `start` (a run's driver is such a child once it has ended): what shared
    the machine while the run ran, where the lagging load average cannot tell."""
    busy = _busy_seconds()
    elapsed = time.monotonic() - start.started
    if busy is None or start.busy_seconds is None or elapsed <= 0:
        return None
    return max(0.0, (busy - start.busy_seconds) - (_own_seconds() - start.own_seconds)) / elapsed


@dataclass(frozen=True)
class StudyStamp:
    """When a study started, on what machine, and how busy it was."""

    now: datetime
    machine: dict[str, Any]
    state: dict[str, Any]


def study_stamp() -> StudyStamp:
    return StudyStamp(utc_now(), machine_info(), machine_state())


def physical_cores(cpuinfo: Path = Path("/proc/cpuinfo")) -> int:
    """Distinct (physical id, core id) pairs; the logical CPU count where unknown."""
    cores, physical, core = set(), None, None
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = (part.strip() for part in line.partition(":"))
            if key == "physical id":
                physical = value
            elif key == "core id":
                core = value
            elif not key and core is not None:
                cores.add((physical, core))
                physical = core = None
        if core is not None:
            cores.add((physical, core))
    except OSError:
        pass
    return len(cores) or (os.cpu_count() or 1)


def cpu_caches(cpu: Path = Path("/sys/devices/system/cpu/cpu0/cache")) -> list[dict[str, Any]]:
    """The cache levels of CPU 0 as the kernel lists them (level, type, size), and how many
    logical CPUs share each (shared_by, from its shared_cpu_list; the roofline's capacity of a
    level on several threads)."""
    caches = []
    for index in sorted(cpu.glob("index*")):
        entry: dict[str, Any] = {name: _read_text(index / name) for name in ("level", "type", "size")}
        if any(entry.values()):
            sharing = _cpu_count(_read_text(index / "shared_cpu_list") or "")
            if sharing:
                entry["shared_by"] = sharing
            caches.append(entry)
    return caches


def _cpu_count(cpu_list: str) -> int:
    """How many CPUs a kernel CPU list ("0-1,4") names; 0 when unreadable."""
    count = 0
    for part in cpu_list.strip().split(","):
        low, _, high = part.partition("-")
        try:
            count += int(high or low) - int(low) + 1
        except ValueError:
            return 0
    return count


def memory_bytes(meminfo: Path = Path("/proc/meminfo")) -> int | None:
    text = _read_text(meminfo) or ""
    for line in text.splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) * 1024
    return None


def _read_text(path: Path) -> str | None:
    try:
        return path.read_text(errors="replace").strip()
    except OSError:
        return None


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None
