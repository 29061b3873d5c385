"""The particle format: golden files pin the byte layout for C and Python alike."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness.particles import load_particles, particle_dtype, save_particles

# The records tests/data/golden_<precision>.npy hold (written once by np.save).
GOLDEN_RECORDS = [
    (0, 0.25, 0.125, -1.5, 0.0, 1000.0),
    (1, 0.5, 0.375, 0.0, -0.5, 1001.5),
    (2, 0.75, 0.875, 2.25, 3.0, 999.25),
]
RECORD_SIZES = {"float": 4 + 5 * 4, "double": 4 + 5 * 8}


def roundtrip(tool: Path, source: Path, target: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(tool), str(source), str(target)], capture_output=True, text=True)


@pytest.mark.parametrize("precision", ["float", "double"])
def test_python_reads_golden(precision: str, data_dir: Path) -> None:
    particles = load_particles(data_dir / f"golden_{precision}.npy")
    assert particles.dtype == particle_dtype(precision)
    expected = np.array(GOLDEN_RECORDS, dtype=particle_dtype(precision))
    assert np.array_equal(particles, expected)


@pytest.mark.parametrize("precision", ["float", "double"])
def test_golden_byte_layout(precision: str, data_dir: Path) -> None:
    """The data starts at a 64-byte boundary and holds packed little-endian records."""
    raw = (data_dir / f"golden_{precision}.npy").read_bytes()
    assert raw[:8] == b"\x93NUMPY\x01\x00"
    header_length = int.from_bytes(raw[8:10], "little")
    data_offset = 10 + header_length
    assert data_offset % 64 == 0
    assert len(raw) - data_offset == 3 * RECORD_SIZES[precision]
    assert int.from_bytes(raw[data_offset : data_offset + 4], "little") == 0


@pytest.mark.parametrize("precision", ["float", "double"])
def test_c_reads_and_writes_golden_byte_for_byte(
    precision: str, roundtrip_tools: dict[str, Path], tmp_path: Path, data_dir: Path
) -> None:
    copy = tmp_path / "copy.npy"
    done = roundtrip(roundtrip_tools[precision], data_dir / f"golden_{precision}.npy", copy)
    assert done.returncode == 0, done.stderr
    assert copy.read_bytes() == (data_dir / f"golden_{precision}.npy").read_bytes()


def test_float_build_reads_double_file(roundtrip_tools: dict[str, Path], tmp_path: Path, data_dir: Path) -> None:
    copy = tmp_path / "copy.npy"
    done = roundtrip(roundtrip_tools["float"], data_dir / "golden_double.npy", copy)
    assert done.returncode == 0, done.stderr
    assert copy.read_bytes() == (data_dir / "golden_float.npy").read_bytes()


@pytest.mark.parametrize("precision", ["float", "double"])
def test_roundtrip_c_python_c(precision: str, sph, roundtrip_tools, tmp_path: Path) -> None:
    """C writes a state, Python reads and rewrites it, C reads that back: same bytes throughout."""
    written_by_c = tmp_path / "c.npy"
    run = sph("--circle", "0.5,0.5,0.2", "--init-only", "--out", written_by_c, precision=precision)
    assert run.returncode == 0, run.stderr
    particles = load_particles(written_by_c)
    assert particles.dtype == particle_dtype(precision)
    assert len(particles) == run.result["n"]
    assert np.all(particles["rho"] > 0)

    particles["vx"] = np.linspace(-1, 1, len(particles))
    written_by_python = tmp_path / "python.npy"
    save_particles(written_by_python, particles)
    written_again_by_c = tmp_path / "c-again.npy"
    done = roundtrip(roundtrip_tools[precision], written_by_python, written_again_by_c)
    assert done.returncode == 0, done.stderr
    assert written_again_by_c.read_bytes() == written_by_python.read_bytes()
    assert np.array_equal(load_particles(written_again_by_c), particles)


def test_files_are_written_in_id_order(sph, tmp_path: Path) -> None:
    """An input given out of id order comes back sorted by id."""
    state = tmp_path / "state.npy"
    assert sph("--box", "0.1,0.1,0.4,0.4", "--init-only", "--out", state).returncode == 0
    particles = load_particles(state)
    shuffled = particles[np.random.default_rng(1).permutation(len(particles))]
    shuffled_path = tmp_path / "shuffled.npy"
    with open(shuffled_path, "wb") as stream:
        np.save(stream, shuffled)
    out = tmp_path / "out.npy"
    run = sph("--in", shuffled_path, "--init-only", "--out", out)
    assert run.returncode == 0, run.stderr
    assert np.array_equal(load_particles(out)["id"], np.arange(len(particles)))
    assert np.array_equal(load_particles(out)[["x", "y"]], particles[["x", "y"]])


def test_frames_file_shape(sph, tmp_path: Path) -> None:
    frames = tmp_path / "frames.npy"
    run = sph("--box", "0.1,0.1,0.3,0.3", "--steps", "25", "-f", "10", "--frames", frames)
    assert run.returncode == 0, run.stderr
    loaded = load_particles(frames)
    assert loaded.shape == (1 + 25 // 10, run.result["n"])
    assert np.all(loaded["id"] == np.arange(run.result["n"]))
    assert not np.array_equal(loaded[0]["y"], loaded[-1]["y"])
