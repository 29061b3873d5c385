"""Building the C side: one `make -s` in the repository root, or in a git worktree of
another commit (`sphbench ab`)."""

from __future__ import annotations

import fcntl
import hashlib
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from harness.errors import HarnessInputError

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


@dataclass(frozen=True)
class RevisionBuild:
    """A driver built from one commit in its own git worktree."""

    binary: Path
    commit: str
    worktree: Path


def resolve_revision(repo_root: Path, revision: str) -> str:
    """The commit a revision (HEAD~1, a branch, a tag, a hash) names; HarnessInputError if none."""
    try:
        done = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{revision}^{{commit}}"], cwd=repo_root,
                              capture_output=True, text=True, check=False)
    except FileNotFoundError:
        raise BuildError("`git` not found on PATH") from None
    if done.returncode != 0 or not done.stdout.strip():
        raise HarnessInputError(f"{revision!r} names no commit of {repo_root}")
    return done.stdout.strip()


def build_revision(repo_root: Path, commit: str, worktrees: Path, precision: str,
                   make_args: tuple[str, ...] = ()) -> RevisionBuild:
    """`commit` checked out in a detached git worktree under `worktrees` (one per commit and
    set of make variables, kept for the next time) and its driver built there by `make -s`."""
    key = commit[:12] + (f"-{hashlib.sha256(' '.join(make_args).encode()).hexdigest()[:8]}" if make_args else "")
    tree = Path(worktrees).resolve() / key
    if not (tree / ".git").exists():
        tree.parent.mkdir(parents=True, exist_ok=True)
        added = subprocess.run(["git", "worktree", "add", "--detach", "--force", str(tree), commit], cwd=repo_root,
                               capture_output=True, text=True, check=False)
        if added.returncode != 0:
            raise BuildError(f"git worktree add {tree} {commit[:12]} failed: {_tail(added)}")
    target = BINARIES[precision]
    done = subprocess.run(["make", "-s", str(target), *make_args], cwd=tree, capture_output=True, text=True,
                          check=False)
    if done.returncode != 0 or not (tree / target).is_file():
        raise BuildError(f"`make -s {target} {' '.join(make_args)}` failed at {commit[:12]} in {tree}: {_tail(done)}")
    return RevisionBuild(tree / target, commit, tree)


REGISTRY = "variants/registry.def"
_REGISTRY_ROW = re.compile(r"^SPH_VARIANT\((\w+)\)", re.MULTILINE)


def variants_at(repo_root: Path, commit: str) -> tuple[str, ...] | None:
    """The variant names a commit's registry lists, read from git before anything is built (the
    built driver's --list-variants is the authority after); None where the commit has no
    registry file to read."""
    done = subprocess.run(["git", "show", f"{commit}:{REGISTRY}"], cwd=repo_root, capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        return None
    return tuple(_REGISTRY_ROW.findall(done.stdout))


def _tail(done: subprocess.CompletedProcess[str]) -> str:
    return "\n".join((done.stderr or done.stdout).strip().splitlines()[-20:])
