"""The NPY reader against numpy, over the fuzz corpus (tests/fuzz/npy/: the
seeds of tools/make_npy_corpus.py and what `make fuzz` found): every input
replays through the fuzz target's round-trip invariant without an abort
(build/tests/npy_fuzz_replay, each build), and the reader accepts exactly
what numpy reads as a 1-D array of our records that a state may hold (n >= 1,
ids 0..n-1, finite values within SPH_VALUE_LIMIT and, in float, the float
range). The deliberate exceptions, forms numpy reads but never writes, are
the files named `exception-*` (duplicate keys, hex or underscored integers):
numpy must read them and the reader must refuse them. An input libFuzzer
found (named by its hash) must never be accepted where numpy would not read a
state from it."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness.build import REPO_ROOT
from harness.particles import particle_dtype

CORPUS = REPO_ROOT / "tests" / "fuzz" / "npy"
VALUE_LIMIT = 1e30
# The seeds of tools/make_npy_corpus.py, whose verdicts must match numpy's both ways.
SEED_PREFIXES = ("numpy-", "spelled-", "bad-", "semantic-")
REPLAY = {"float": REPO_ROOT / "build/tests/npy_fuzz_replay", "double": REPO_ROOT / "build/tests/npy_fuzz_replay-double"}


def numpy_reads_a_state(path: Path, precision: str) -> bool:
    """Whether numpy reads the file, and what it reads is a state the driver may start from."""
    try:
        array = np.load(path, allow_pickle=False)
    except Exception:  # numpy's own verdict: any failure to read is a rejection
        return False
    if array.dtype not in (particle_dtype("float"), particle_dtype("double")) or array.ndim != 1 or len(array) == 0:
        return False
    if not np.array_equal(np.sort(array["id"]), np.arange(len(array))):
        return False
    values = np.stack([array[name].astype(np.float64) for name in ("x", "y", "vx", "vy", "rho")])
    if not np.isfinite(values).all() or np.abs(values).max() > VALUE_LIMIT:
        return False
    return precision == "double" or bool(np.isfinite(values.astype(np.float32)).all())


def verdicts(binaries, precision: str) -> dict[str, bool]:
    files = sorted(CORPUS.iterdir())
    done = subprocess.run([str(REPLAY[precision]), *map(str, files)], capture_output=True, text=True, timeout=300,
                          check=False)
    assert done.returncode == 0, f"the round-trip invariant failed: {done.stderr}"
    lines = [line.split(" ", 1) for line in done.stdout.splitlines()]
    return {Path(path).name: verdict == "accept" for verdict, path in lines}


def test_the_corpus_holds_the_seeds() -> None:
    names = {path.name for path in CORPUS.iterdir()}
    assert len(names) >= 40
    assert {"numpy-float-v1.npy", "numpy-double-v3.npy", "bad-negative-shape.npy", "bad-version-2.1.npy"} <= names


@pytest.mark.parametrize("precision", ["float", "double"])
def test_the_reader_agrees_with_numpy(binaries, precision: str) -> None:
    got = verdicts(binaries, precision)
    disagreements = []
    for name, accepted in got.items():
        numpy_says = numpy_reads_a_state(CORPUS / name, precision)
        if name.startswith("exception-"):
            assert np.load(CORPUS / name, allow_pickle=False).ndim == 1, name
            assert not accepted, f"{name}: a deliberate exception is refused"
        elif name.startswith(SEED_PREFIXES) and accepted != numpy_says:
            disagreements.append(f"{name}: reader {'accepts' if accepted else 'refuses'}, numpy "
                                 f"{'reads a state' if numpy_says else 'does not'}")
        elif accepted and not numpy_says:
            # What libFuzzer found: never accept what numpy would not read as a state (refusing an
            # exotic form numpy reads, such as a string escape, is a deliberate exception).
            disagreements.append(f"{name}: reader accepts what numpy does not read as a state")
    assert not disagreements, disagreements
    assert sum(got.values()) >= 10, "the corpus exercises acceptance too"


def test_malformed_seeds_are_what_numpy_rejects() -> None:
    for path in sorted(CORPUS.glob("bad-*")):
        with pytest.raises(Exception):
            np.load(path, allow_pickle=False)


def test_error_lines_are_printable(sph) -> None:
    """A header's control characters never reach the terminal (the reader prints them as '?')."""
    run = sph("--in", CORPUS / "bad-control-characters.npy", "--init-only")
    assert run.returncode == 1
    assert all(32 <= ord(char) < 127 for char in run.stderr.strip()), run.stderr
