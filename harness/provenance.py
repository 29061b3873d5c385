"""Where and from what a measurement came: commit, host, CPU, date (DESIGN.md section 7)."""

from __future__ import annotations

import platform
import socket
import subprocess
from datetime import datetime, timezone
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
