"""The harness CLI end to end: `run` against the real driver, and the
particle-file checks the harness relies on (the studies: tests/test_studies.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.particles import (
    ParticleFileError,
    kinetic_energy,
    load_particles,
    momentum,
    particle_dtype,
    potential_energy,
    save_particles,
)
from harness.studies.points import flatten_result

REPO = Path(__file__).resolve().parents[1]
BLOB = REPO / "scenes" / "blob.toml"


def test_run_writes_run_json_and_final_state(binaries: dict[str, Path], drivers, tmp_path: Path, harness) -> None:
    out = tmp_path / "run"
    done = harness("run", BLOB, "--steps", "20", "--out-dir", out, "--binary", binaries["float"])
    assert done.returncode == 0, done.stderr
    assert "blob" in done.stdout and "status ok" in done.stdout
    record = json.loads((out / "run.json").read_text())
    result = record["result"]
    assert result["status"] == "ok" and result["steps"] == 20 and result["variant"] == drivers["float"].registry.recommended.name
    assert record["scene"] == "blob" and record["scene_file"].endswith("blob.toml")
    assert record["command"][0] == str(binaries["float"]) and "--circle" in record["command"]
    for key in ("date", "hostname", "cpu_model", "git_commit", "git_dirty", "wall_seconds"):
        assert key in record
    final = load_particles(out / "final.npy")
    assert final.dtype == particle_dtype("float") and len(final) == result["n"]
    # The driver's energy and momentum agree with the harness's own from the file.
    assert kinetic_energy(final, result["mass"]) == pytest.approx(result["kinetic_energy"], rel=1e-4)
    assert momentum(final, result["mass"]) == pytest.approx(result["momentum"], abs=1e-6)


def test_run_takes_the_scene_s_run_length(binaries: dict[str, Path], tmp_path: Path, harness) -> None:
    """Without --steps, `run` runs the scene's [run] steps, or its frames * steps_per_frame."""
    scene = tmp_path / "seven.toml"
    scene.write_text(BLOB.read_text().replace("[run]\n", "[run]\nsteps = 7\n"))
    for path, steps in ((scene, 7), (BLOB, 5 * 100)):
        done = harness("run", path, "--out-dir", tmp_path / path.stem, "--binary", binaries["float"])
        assert done.returncode == 0, done.stderr
        assert json.loads((tmp_path / path.stem / "run.json").read_text())["result"]["steps"] == steps


def test_run_double_build_and_default_folder(binaries: dict[str, Path], drivers, tmp_path: Path, harness) -> None:
    done = harness("run", BLOB, "--steps", "5", "--results-dir", tmp_path, "--binary", binaries["double"])
    assert done.returncode == 0, done.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith(f"blob-{drivers['double'].registry.recommended.name}-") and folder.name.endswith("Z")
    assert load_particles(folder / "final.npy").dtype == particle_dtype("double")
    assert json.loads((folder / "run.json").read_text())["result"]["precision"] == "double"


def test_run_unknown_variant_exits_2_and_writes_nothing(binaries: dict[str, Path], tmp_path: Path, harness,
                                                        one_error_line) -> None:
    out = tmp_path / "run"
    done = harness("run", BLOB, "--variant", "no_such_variant", "--out-dir", out, "--binary", binaries["float"])
    assert done.returncode == 2
    assert "no_such_variant" in one_error_line(done)
    assert not out.exists()


def test_run_bad_scene_exits_2(binaries: dict[str, Path], tmp_path: Path, harness, one_error_line) -> None:
    scene = tmp_path / "bad.toml"
    scene.write_text('name = "bad"\neffects = ["gravity", "magnetism"]\n')
    done = harness("run", scene, "--out-dir", tmp_path / "run", "--binary", binaries["float"])
    assert done.returncode == 2
    assert "effects" in one_error_line(done) and "magnetism" in done.stderr
    missing = harness("run", tmp_path / "missing.toml", "--binary", binaries["float"])
    assert missing.returncode == 2 and "cannot read scene file" in one_error_line(missing)


def test_flatten_result() -> None:
    flat = flatten_result(
        {"n": 3, "effects": ["gravity", "walls"], "momentum": [1.0, 2.0], "build": {"compiler": "gcc"}, "x": None}
    )
    assert flat == {"n": 3, "effects": "gravity,walls", "momentum_x": 1.0, "momentum_y": 2.0,
                    "build_compiler": "gcc", "x": None}


def particles(n: int, precision: str = "float") -> np.ndarray:
    state = np.zeros(n, dtype=particle_dtype(precision))
    state["id"] = np.arange(n)
    state["x"], state["y"] = np.linspace(0, 1, n), 0.5
    state["vx"], state["vy"] = 1.0, -2.0
    state["rho"] = 1000.0
    return state


@pytest.mark.parametrize("precision", ["float", "double"])
def test_particles_round_trip_and_observables(tmp_path: Path, precision: str) -> None:
    state = particles(4, precision)
    save_particles(tmp_path / "p.npy", state)
    loaded = load_particles(tmp_path / "p.npy")
    assert loaded.dtype == particle_dtype(precision) and np.array_equal(loaded, state)
    assert kinetic_energy(loaded, 2.0) == pytest.approx(0.5 * 2.0 * 4 * 5.0)
    assert potential_energy(loaded, 2.0, 9.8) == pytest.approx(2.0 * 9.8 * 4 * 0.5)
    frames = np.stack([state, state])
    save_particles(tmp_path / "f.npy", frames)
    assert kinetic_energy(load_particles(tmp_path / "f.npy"), 2.0).shape == (2,)
    assert momentum(frames, 1.0).tolist() == [[4.0, -8.0], [4.0, -8.0]]


def test_load_particles_rejects_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ParticleFileError, match="cannot read"):
        load_particles(tmp_path / "missing.npy")
    (tmp_path / "junk.npy").write_bytes(b"not an npy file")
    with pytest.raises(ParticleFileError, match="cannot read"):
        load_particles(tmp_path / "junk.npy")
    np.save(tmp_path / "plain.npy", np.zeros(3))
    with pytest.raises(ParticleFileError, match="wrong dtype"):
        load_particles(tmp_path / "plain.npy")
    shuffled = particles(3)[::-1].copy()
    np.save(tmp_path / "order.npy", shuffled)
    with pytest.raises(ParticleFileError, match="id order"):
        load_particles(tmp_path / "order.npy")
    with pytest.raises(ValueError, match="precision"):
        particle_dtype("half")


def test_unstable_run_keeps_run_json_and_exits_1(binaries: dict[str, Path], tmp_path: Path, harness,
                                                 one_error_line, unstable_scene: Path) -> None:
    done = harness("run", unstable_scene, "--out-dir", tmp_path / "run", "--binary", binaries["float"])
    assert done.returncode == 1
    assert "run unstable" in one_error_line(done)
    result = json.loads((tmp_path / "run" / "run.json").read_text())["result"]
    assert result["status"] in ("escaped", "non_finite")
    assert result["failed_step"] is not None and result["failed_particle"] is not None


def test_sphbench_command_works_from_any_folder(binaries: dict[str, Path], tmp_path: Path) -> None:
    """The set-up installs the harness editable: .venv/bin/sphbench runs from another folder."""
    command = Path(sys.executable).parent / "sphbench"
    done = subprocess.run([command, "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: sphbench") and "sweep-n" in done.stdout
    done = subprocess.run([command, "run", BLOB, "--steps", "3", "--out-dir", "here", "--binary", binaries["float"]],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "here" / "run.json").read_text())["result"]["steps"] == 3
