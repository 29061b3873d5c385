"""What the test files share: the built binaries and the driver's own
description of itself (flags, variant registry), runners for the driver and
the harness, and the parametrisation over the registry.

The variant list has one source, the driver's registry (`bin/sph
--list-variants --json`, read once at start-up): a test taking `variant` runs
once per registered variant, one taking `parallel_variant` or
`reordering_variant` once per variant with that property, so a new variant
joins every test by being registered."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from harness.build import REPO_ROOT, ensure_built
from harness.driver import Driver
from harness.flags import FlagTable
from harness.registry import Registry

REGISTRY = pytest.StashKey[Registry]()
FLAGS = pytest.StashKey[FlagTable]()

# A dam break at dt = 0.01, a hundred times the stable step: particles leave
# the box within a few steps.
UNSTABLE_SCENE = """
name = "unstable"
effects = ["gravity", "pressure", "viscosity", "walls"]
[params]
dt = 0.01
[run]
steps = 200
[[fluid]]
type = "box"
min = [0.0, 0.0]
max = [0.5, 0.5]
"""


def pytest_configure(config: pytest.Config) -> None:
    driver = Driver.load(ensure_built(REPO_ROOT)["float"])
    config.stash[REGISTRY] = driver.registry
    config.stash[FLAGS] = driver.flags


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """`variant` runs once per registered variant; `parallel_variant`,
    `reordering_variant`, `linear_variant` (cost exponent 1: the long runs) and
    `skin_variant` (lists kept across steps) once per variant with that property; `driver_scheme` once per scheme of the
    driver's table."""
    registry = metafunc.config.stash[REGISTRY]
    choices = {
        "driver_scheme": tuple(scheme.name for scheme in metafunc.config.stash[FLAGS].schemes),
        "variant": registry.names,
        "parallel_variant": tuple(v.name for v in registry if v.parallel),
        "reordering_variant": tuple(v.name for v in registry if v.reorders),
        "linear_variant": tuple(v.name for v in registry if v.cost_exponent == 1),
        "skin_variant": tuple(v.name for v in registry if v.skin_lists),
    }
    for argument, names in choices.items():
        if argument in metafunc.fixturenames:
            metafunc.parametrize(argument, names)


@dataclass(frozen=True)
class DriverRun:
    """One finished driver process: its exit code, parsed JSON line and stderr."""

    returncode: int
    result: dict | None
    stdout: str
    stderr: str


def run_binary(binary: Path, *args: str, timeout: float = 600) -> DriverRun:
    done = subprocess.run(
        [str(binary), *map(str, args)], capture_output=True, text=True, timeout=timeout
    )
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    result = json.loads(lines[-1]) if lines and lines[-1].startswith("{") else None
    return DriverRun(done.returncode, result, done.stdout, done.stderr)


@pytest.fixture(scope="session")
def binaries() -> dict[str, Path]:
    """{"float": bin/sph, "double": bin/sph-double}, built once per session; with
    SPHBENCH_DRIVERS=asan (make sanitize) the ASan + UBSan builds bin/sph-asan and
    bin/sph-asan-double instead."""
    if os.environ.get("SPHBENCH_DRIVERS") == "asan":
        sanitized = {"float": REPO_ROOT / "bin/sph-asan", "double": REPO_ROOT / "bin/sph-asan-double"}
        missing = [str(path) for path in sanitized.values() if not path.exists()]
        if missing:
            pytest.exit(f"SPHBENCH_DRIVERS=asan but {', '.join(missing)} is missing: run `make sanitize`", 2)
        return sanitized
    return ensure_built(REPO_ROOT)


@pytest.fixture(scope="session")
def drivers(binaries: dict[str, Path]) -> dict[str, Driver]:
    """Both builds with their flag tables and registries."""
    return {precision: Driver.load(binary) for precision, binary in binaries.items()}


@pytest.fixture(scope="session")
def flag_table(drivers: dict[str, Driver]) -> FlagTable:
    return drivers["float"].flags


@pytest.fixture(scope="session")
def registry(pytestconfig: pytest.Config) -> Registry:
    return pytestconfig.stash[REGISTRY]


@pytest.fixture(scope="session")
def oracle(registry: Registry) -> str:
    """The name of the variant whose double build every variant is checked against."""
    return registry.oracle.name


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """tests/data: golden files and reference data."""
    return Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def roundtrip_tools(binaries: dict[str, Path]) -> dict[str, Path]:
    """The C NPY round-trip helpers (read with the core reader, write with the core writer)."""
    return {
        "float": REPO_ROOT / "build/tests/npy_roundtrip",
        "double": REPO_ROOT / "build/tests/npy_roundtrip-double",
    }


@pytest.fixture(scope="session")
def sph(binaries: dict[str, Path]) -> Callable[..., DriverRun]:
    """sph(*args, precision="float"): run the driver and return a DriverRun."""

    def run(*args: str, precision: str = "float", timeout: float = 600) -> DriverRun:
        return run_binary(binaries[precision], *args, timeout=timeout)

    return run


@pytest.fixture(scope="session")
def harness() -> Callable[..., subprocess.CompletedProcess[str]]:
    """harness(*args): `python -m harness ARGS` from the repository root (or cwd). The timeout only
    stops a hang: the slowest call (the report from the committed studies) took 69 s beside
    six busy loops on the 2-core machine, so a tighter limit fails on a loaded machine."""

    def run(*args: str, timeout: float = 600, cwd: Path = REPO_ROOT) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "harness", *map(str, args)], cwd=cwd,
                              capture_output=True, text=True, timeout=timeout, check=False)

    return run


@pytest.fixture(scope="session")
def one_error_line() -> Callable[[subprocess.CompletedProcess[str]], str]:
    """The single `harness: error: ...` line a failed harness command printed."""

    def line(done: subprocess.CompletedProcess[str]) -> str:
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1, done.stderr
        assert lines[0].startswith("harness: error: "), lines[0]
        return lines[0]

    return line


@pytest.fixture
def unstable_scene(tmp_path: Path) -> Path:
    """A scene file whose run blows up within a few steps (UNSTABLE_SCENE)."""
    path = tmp_path / "unstable.toml"
    path.write_text(UNSTABLE_SCENE)
    return path


FAKE_PYSPH_TOOL = '''
import json, sys
args = dict(zip(sys.argv[2::2], sys.argv[3::2]))
if {fail!r}:
    sys.exit("pysph: something went wrong")
cells = int(args["--cells"])
if {collapse!r}:
    print(json.dumps({{"seconds": 5.0, "steps": 1234, "n": cells * cells, "status": "unstable",
                      "reason": "its adaptive dt stayed below 1/100 of its largest"}}))
    sys.exit(0)
print("PySPH's own chatter")
print(json.dumps({{"code": "pysph", "case": args["--case"], "cells": cells, "seconds": cells / 10,
                  "steps": 10 * cells, "n": cells * cells, "status": "ok",
                  "minor_error": 1 / cells, "major_error": -0.2 / cells, "area_error": 0.5 / cells,
                  "major_floor": 0.001, "minor_floor": -0.001, "area_floor": 0.0, "map_rms": 0.5 / cells,
                  "axes": json.dumps([0.5 + 1 / cells, 1.9 - 1 / cells])}}))
'''


@pytest.fixture
def fake_pysph(tmp_path: Path) -> Callable[..., Path]:
    """fake_pysph(fail=False, collapse=False): an interpreter that says it imports PySPH 1.0b2
    and answers tools/pysph_accuracy.py with a JSON line of known drop metrics (minor error
    1/cells, seconds cells/10), or fails with one line on stderr, or reports a run whose dt
    collapsed (status unstable, a reason, no metrics)."""

    def make(fail: bool = False, collapse: bool = False) -> Path:
        folder = tmp_path / f"fake-pysph-{int(fail)}{int(collapse)}"
        folder.mkdir(exist_ok=True)
        tool, python = folder / "tool.py", folder / "python"
        tool.write_text(FAKE_PYSPH_TOOL.format(fail=fail, collapse=collapse))
        python.write_text(f'#!/bin/sh\nif [ "$1" = "-c" ]; then echo 1.0b2; exit 0; fi\n'
                          f'exec {sys.executable} {tool} "$@"\n')
        python.chmod(0o755)
        return python

    return make


PAGE = 4096
FULL_DISK_BYTES = 64 * 1024


@dataclass(frozen=True)
class FullDisk:
    """A folder where writes run out of room: on a 64 KiB tmpfs filled to `free_pages` free
    pages (`tmpfs` True), or, where no tmpfs can be mounted (mount needs root) or the test asks
    for it, an ordinary folder whose commands run under RLIMIT_FSIZE = free_pages pages: every
    write past it fails with EFBIG ("File too large"; the harness's Python and the driver both
    ignore SIGXFSZ), anywhere, not only in the folder."""

    folder: Path
    tmpfs: bool
    free_pages: int

    def run(self, argv: list[str], cwd: Path = REPO_ROOT, timeout: float = 600) -> subprocess.CompletedProcess[str]:
        limit = None if self.tmpfs else self._limit
        return subprocess.run([str(part) for part in argv], cwd=cwd, capture_output=True, text=True,
                              timeout=timeout, check=False, preexec_fn=limit)

    def _limit(self) -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (self.free_pages * PAGE, self.free_pages * PAGE))

    def harness(self, *args: object, timeout: float = 600) -> subprocess.CompletedProcess[str]:
        return self.run([sys.executable, "-m", "harness", *map(str, args)], timeout=timeout)

    def fill(self) -> None:
        """Take the rest of the room (a tmpfs only): after files the test put there first."""
        assert self.tmpfs
        _fill(self.folder / "filler-rest", 0)

    def contents(self) -> list[str]:
        """What is in the folder besides the filler, every name (hidden ones too), recursively."""
        return sorted(str(path.relative_to(self.folder)) for path in self.folder.rglob("*")
                      if not path.name.startswith("filler"))


def _fill(path: Path, free_pages: int) -> None:
    """A file taking all the room of its filesystem but `free_pages` pages."""
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        while os.write(descriptor, b"\0" * PAGE) == PAGE:
            pass
    except OSError:
        pass
    finally:
        os.close(descriptor)
    size = path.stat().st_size // PAGE * PAGE
    os.truncate(path, max(0, size - free_pages * PAGE))


@pytest.fixture
def full_disk(tmp_path: Path) -> Iterator[Callable[..., FullDisk]]:
    """full_disk(free_pages=0, size=64 KiB, inodes=None, fill=True, tmpfs=True): a FullDisk under
    tmp_path (tmpfs=False: the RLIMIT_FSIZE one even as root)
    (with `inodes` the tmpfs holds at most that many: 2 leaves room for no new file, whatever
    its size). The tmpfs is mounted by this fixture and unmounted by it, exactly the mounts it
    made."""
    mounted: list[Path] = []

    def make(free_pages: int = 0, size: int = FULL_DISK_BYTES, inodes: int | None = None,
             fill: bool = True, tmpfs: bool = True) -> FullDisk:
        folder = tmp_path / f"full-{len(mounted)}-{free_pages}"
        folder.mkdir()
        options = f"size={size}" + (f",nr_inodes={inodes}" if inodes else "")
        mount = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                               capture_output=True, text=True, check=False) if tmpfs and os.geteuid() == 0 else None
        if mount is None or mount.returncode != 0:
            return FullDisk(folder, False, free_pages)
        mounted.append(folder)
        if fill and not inodes:
            _fill(folder / "filler", free_pages)
        return FullDisk(folder, True, free_pages)

    yield make
    for folder in mounted:
        subprocess.run(["umount", str(folder)], capture_output=True, check=False)
