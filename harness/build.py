"""Building the C side: one `make -s` in the repository root."""

from __future__ import annotations

import fcntl
import subprocess
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
BINARIES = {"float": Path("bin/sph"), "double": Path("bin/sph-double")}


class BuildError(RuntimeError):
    """make failed, or did not produce the driver binaries."""


def ensure_built(repo_root: Path = REPO_ROOT) -> dict[str, Path]:
    """Run `make -s` (a no-op when up to date) and return {"float": bin/sph, "double": bin/sph-double}."""
    repo_root = Path(repo_root).resolve()
    lock_path = repo_root / "build" / ".make.lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    # pytest-xdist workers and parallel harness commands all call this; two
    # makes in one tree would race on the same objects, so they take turns.
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            done = subprocess.run(["make", "-s"], cwd=repo_root, capture_output=True, text=True, check=False)
        except FileNotFoundError:
            raise BuildError("`make` not found on PATH") from None
    if done.returncode != 0:
        tail = "\n".join((done.stderr or done.stdout).strip().splitlines()[-20:])
        raise BuildError(f"`make -s` failed in {repo_root} (exit {done.returncode}):\n{tail}")
    binaries = {precision: repo_root / relative for precision, relative in BINARIES.items()}
    missing = [str(path) for path in binaries.values() if not path.is_file()]
    if missing:
        raise BuildError(f"`make -s` succeeded but did not produce {', '.join(missing)}")
    return binaries
