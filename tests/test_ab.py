"""`sphbench ab` (`make compare`): where the answer is known. The same commit built at -O0,
a build slowed on purpose by a compile flag, must be found slower than the Makefile's build,
significantly and with an interval that excludes 1, whichever side it is on; and with it on
the head side the command fails, as CI needs."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from harness.build import REPO_ROOT

SLOW = "CFLAGS_COMMON='-std=c11 -D_DEFAULT_SOURCE -O0 -fopenmp'"


@pytest.fixture
def worktrees(tmp_path: Path):
    """A folder for the test's worktrees, removed from git's list afterwards."""
    folder = tmp_path / "worktrees"
    yield folder
    for tree in folder.glob("*"):
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=REPO_ROOT, capture_output=True,
                       check=False)
    subprocess.run(["git", "worktree", "prune"], cwd=REPO_ROOT, capture_output=True, check=False)


def ab(harness, results: Path, worktrees: Path, variant: str, *sides: str):
    return harness("ab", *sides, "--variants", variant, "--h", "0.0125", "--repetitions", "7", "--warmup", "1",
                   "--target-seconds", "0.1", "--worktrees", worktrees, "--results-dir", results, "--no-progress")


def test_a_build_slowed_on_purpose_is_found_slower(tmp_path: Path, worktrees: Path, registry, harness) -> None:
    variant = registry.linear()[0]
    done = ab(harness, tmp_path / "slow-base", worktrees, variant, "--base", "HEAD", "--base-make", SLOW)
    assert done.returncode == 0, done.stderr
    (folder,) = (tmp_path / "slow-base").iterdir()
    runs = pd.read_csv(folder / "runs.csv")
    # Interleaved process by process, the first side alternating with the repetition.
    assert list(runs["side"][:4]) == ["base", "head", "head", "base"]
    assert runs.groupby("side")["build_flags"].first().str.contains("-O0").to_dict() == {"base": True, "head": False}
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["kind"] == "ab" and meta["settings"]["sides"]["base"]["make_variables"] == [SLOW.replace("'", "")]
    assert len(meta["settings"]["base"]) == 40  # the revision resolved to its commit
    (point,) = [line for line in (folder / "AB.md").read_text().splitlines() if line.startswith(f"| {variant}")]
    cells = [cell.strip() for cell in point.split("|")]
    ratio, (low, high), verdict = float(cells[5]), map(float, cells[6].strip("[]").split(",")), cells[8]
    assert verdict == "faster" and ratio < 1 and low <= high < 1, point
    assert (folder / "ab.png").stat().st_size > 0 and "faster" in done.stdout

    slowed = ab(harness, tmp_path / "slow-head", worktrees, variant, "--base", "HEAD", "--head", "HEAD",
                "--head-make", SLOW)
    assert slowed.returncode == 1, slowed.stderr
    last = slowed.stderr.strip().splitlines()[-1]
    assert "significantly slower at head" in last and f": {variant} n=" in last, last
    _from_developed_states(tmp_path, worktrees, harness)


def _from_developed_states(tmp_path: Path, worktrees: Path, harness) -> None:
    """--developed-from: both builds time a ladder's developed states (each scheme's dam break,
    copied into the study), every O(n) variant asked for, at the states' n; the -O0 base
    (built already) is slower on both schemes."""
    ladder = harness("sweep-ladder", "--spacing", "0.02", "--repetitions", "1", "--steps", "2", "--develop-time",
                     "0.02", "--variants", "verlet", "--threads", "1", "--results-dir", tmp_path / "ladder",
                     "--no-progress")
    assert ladder.returncode == 0, ladder.stderr
    (source,) = (tmp_path / "ladder").iterdir()
    done = harness("ab", "--base", "HEAD", "--base-make", SLOW, "--developed-from", source, "--variants", "verlet",
                   "--repetitions", "7", "--target-seconds", "0.02", "--warmup", "1", "--worktrees", worktrees,
                   "--results-dir", tmp_path / "developed", "--no-progress")
    assert done.returncode == 0, done.stderr
    (folder,) = (tmp_path / "developed").iterdir()
    for state in source.glob("*-developed.npy"):
        assert (folder / state.name).read_bytes() == state.read_bytes()
    runs = pd.read_csv(folder / "runs.csv")
    made = json.loads((source / "meta.json").read_text())["settings"]["developed"]
    assert sorted(runs.groupby("scene")["n"].unique().map(lambda n: int(n[0])).items()) == \
        sorted((scene, entry["n"]) for scene, entry in made.items())
    assert len(runs) == 2 * 2 * 7 and (runs["status"] == "ok").all()
    # Each (scheme, variant) times the steps its one pilot chose, on both sides and every pair.
    pilots = json.loads((folder / "meta.json").read_text())["settings"]["pilot_steps"]
    assert sorted(pilots) == sorted(f"{scene}/verlet" for scene in made)
    assert all(set(rows["steps"]) == {pilots[f"{scene}/verlet"]} for scene, rows in runs.groupby("scene"))
    points = [line for line in (folder / "AB.md").read_text().splitlines() if line.startswith("| verlet")]
    assert len(points) == 2 and all(line.split("|")[8].strip() == "faster" for line in points), points


@pytest.mark.parametrize("args, words", [
    (("--base", "no-such-revision-anywhere"), "names no commit"),
    (("--base", "HEAD", "--head-make", SLOW), "--head-make needs --head"),
    (("--base", "HEAD", "--base-make", "not a variable"), "NAME=VALUE"),
    (("--base", "HEAD", "--worktrees", "/proc/version/worktrees"), "--worktrees"),
    (("--base", "HEAD", "--developed-from", "/nonexistent/ladder"), "no such folder"),
])
def test_ab_bad_input_is_one_line(tmp_path: Path, worktrees: Path, harness, one_error_line, args, words) -> None:
    if "--worktrees" not in args:
        args = (*args, "--worktrees", worktrees)
    done = harness("ab", *args, "--results-dir", tmp_path)
    assert done.returncode == 2 and words in one_error_line(done)
    assert not any(tmp_path.glob("ab-*"))


def test_ab_refuses_a_variant_the_base_lacks_before_it_builds(tmp_path: Path, worktrees: Path, harness,
                                                               one_error_line) -> None:
    """A variant the base commit's registry lacks (one added since) is refused from the registry
    git holds, naming the base and its commit, before a worktree is made or a build begins."""
    base = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    done = harness("ab", "--base", "HEAD", "--variants", "binned,mybinned", "--worktrees", worktrees,
                   "--results-dir", tmp_path)
    line = one_error_line(done)
    assert done.returncode == 2
    assert f"the base commit {base[:12]} has no variant 'mybinned'" in line and "binned, sorted" in line
    assert not worktrees.exists() or not any(worktrees.iterdir())
    assert not any(tmp_path.glob("ab-*"))
