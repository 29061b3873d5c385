"""Shared fixtures: the built binaries and a runner for the driver."""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from harness.build import REPO_ROOT, ensure_built

TESTS_DIR = Path(__file__).resolve().parent
DATA_DIR = TESTS_DIR / "data"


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
    """{"float": bin/sph, "double": bin/sph-double}, built once per session."""
    return ensure_built(REPO_ROOT)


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
def variant_names(binaries: dict[str, Path]) -> list[str]:
    """The registered variants, as the driver lists them."""
    listing = run_binary(binaries["float"], "--list-variants")
    return [line.split("\t")[0] for line in listing.stdout.splitlines() if line]


def registered_variants() -> list[str]:
    """Variant names from variants/registry.def, the registry's one source."""
    text = (REPO_ROOT / "variants/registry.def").read_text()
    return [line.split("(")[1].split(")")[0] for line in text.splitlines() if line.startswith("SPH_VARIANT(")]


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Every test taking a `variant` argument runs once per registered variant."""
    if "variant" in metafunc.fixturenames:
        metafunc.parametrize("variant", registered_variants())
