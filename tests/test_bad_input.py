"""Bad input: one clear line on stderr, a non-zero exit, and no output file left behind."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from driver_errors import assert_one_line_error



def run_with_out(sph, tmp_path: Path, *args: str):
    """Runs with --out into an empty folder and checks that nothing was written there."""
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    run = sph(*args, "--steps", "2", "--out", out_dir / "final.npy", "--frames", out_dir / "f.npy")
    assert list(out_dir.iterdir()) == []
    return run


def write_bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def test_missing_input(sph, tmp_path: Path) -> None:
    run = run_with_out(sph, tmp_path, "--in", tmp_path / "nope.npy")
    assert_one_line_error(run, "nope.npy", "No such file")


def test_corrupt_input(sph, tmp_path: Path) -> None:
    path = write_bytes(tmp_path / "corrupt.npy", b"this is not numpy at all" * 10)
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "corrupt.npy", "not an NPY")


def test_corrupt_header(sph, tmp_path: Path, data_dir: Path) -> None:
    raw = bytearray((data_dir / "golden_float.npy").read_bytes())
    raw[8:10] = (60000).to_bytes(2, "little")
    path = write_bytes(tmp_path / "header.npy", bytes(raw))
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "header.npy")


@pytest.mark.parametrize("cut", [1, 24, 100])
def test_truncated_input(sph, tmp_path: Path, cut: int, data_dir: Path) -> None:
    raw = (data_dir / "golden_float.npy").read_bytes()
    path = write_bytes(tmp_path / "short.npy", raw[: len(raw) - cut])
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "short.npy", "truncated")


def test_trailing_bytes(sph, tmp_path: Path, data_dir: Path) -> None:
    raw = (data_dir / "golden_float.npy").read_bytes()
    path = write_bytes(tmp_path / "long.npy", raw + b"\0" * 7)
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "long.npy", "after its last")


@pytest.mark.parametrize(
    "array",
    [
        np.zeros(5, dtype=np.float64),
        np.zeros(5, dtype=[("id", "<u4"), ("x", "<f4"), ("y", "<f4")]),
        np.zeros(5, dtype=[("id", "<u4"), ("x", ">f4"), ("y", ">f4"), ("vx", ">f4"), ("vy", ">f4"), ("rho", ">f4")]),
    ],
    ids=["plain-floats", "missing-fields", "big-endian"],
)
def test_wrong_dtype(sph, tmp_path: Path, array: np.ndarray) -> None:
    path = tmp_path / "wrong.npy"
    with open(path, "wb") as stream:
        np.save(stream, array)
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "wrong.npy", "dtype")


def test_frames_file_is_not_an_initial_state(sph, tmp_path: Path) -> None:
    frames = tmp_path / "frames.npy"
    assert sph("--box", "0.1,0.1,0.3,0.3", "--steps", "2", "-f", "1", "--frames", frames).returncode == 0
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", frames), "2-D")


def test_bad_ids(sph, tmp_path: Path, data_dir: Path) -> None:
    particles = np.load(data_dir / "golden_float.npy")
    particles["id"] = [0, 0, 2]
    path = tmp_path / "ids.npy"
    with open(path, "wb") as stream:
        np.save(stream, particles)
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "permutation")


def test_non_finite_input(sph, tmp_path: Path, data_dir: Path) -> None:
    particles = np.load(data_dir / "golden_float.npy")
    particles["vx"][1] = np.nan
    path = tmp_path / "nan.npy"
    with open(path, "wb") as stream:
        np.save(stream, particles)
    assert_one_line_error(run_with_out(sph, tmp_path, "--in", path), "non-finite")


def test_input_outside_the_walls(sph, tmp_path: Path) -> None:
    assert_one_line_error(run_with_out(sph, tmp_path, "--box", "0.5,0.5,1.5,0.9"), "outside the box")


def test_unknown_variant(sph, tmp_path: Path) -> None:
    assert_one_line_error(run_with_out(sph, tmp_path, "--variant", "quantum"), "quantum", "--list-variants")


def test_unknown_flag(sph, tmp_path: Path) -> None:
    assert_one_line_error(run_with_out(sph, tmp_path, "--warp-speed", "9"), "--warp-speed")


def test_unknown_effect(sph, tmp_path: Path) -> None:
    assert_one_line_error(run_with_out(sph, tmp_path, "--effects", "gravity,magnetism"), "magnetism")


@pytest.mark.parametrize(
    "flag, value",
    [("-s", "0"), ("-s", "-0.05"), ("-t", "0"), ("-t", "-1e-4"), ("--steps", "0"), ("--steps", "-3"),
     ("-F", "0"), ("-f", "-1"), ("--threads", "0"), ("-s", "abc"), ("-d", "0"), ("-k", "-1"),
     ("--warmup", "-2"), ("--sort-every", "0"), ("--mass", "0"), ("-g", "-1"), ("--h", "0"),
     ("--frame-count", "0"), ("-v", "-0.1"), ("--skin", "-0.1"), ("--skin", "2.5"), ("--skin", "nan")],
)
def test_bad_numbers(sph, tmp_path: Path, flag: str, value: str) -> None:
    out = tmp_path / "final.npy"
    run = sph(flag, value, "--out", out)
    assert_one_line_error(run, flag)
    assert not out.exists()


@pytest.mark.parametrize("region", [["--box", "0.4,0.1,0.2,0.3"], ["--circle", "0.5,0.5,0"], ["--box", "0.1,0.1,0.11,0.11"]])
def test_empty_region(sph, tmp_path: Path, region: list[str]) -> None:
    assert_one_line_error(run_with_out(sph, tmp_path, *region), "empty" if region[1] != "0.1,0.1,0.11,0.11" else "no grid point")


def test_flag_without_value(sph) -> None:
    assert_one_line_error(sph("--steps"), "--steps", "needs a value")


def test_switch_with_a_value(sph) -> None:
    assert_one_line_error(sph("--init-only=yes"), "--init-only", "takes no value")


def test_json_without_list_variants(sph) -> None:
    assert_one_line_error(sph("--json"), "--json", "--list-variants")


@pytest.mark.parametrize("flag", ["--out", "--frames", "--forces-out"])
def test_output_in_missing_folder(sph, tmp_path: Path, flag: str) -> None:
    target = tmp_path / "no" / "such" / "folder" / "x.npy"
    run = sph("--box", "0.1,0.1,0.3,0.3", "--steps", "2", flag, target)
    assert_one_line_error(run, "x.npy")
    assert not (tmp_path / "no").exists()


def test_unreadable_scene(tmp_path: Path, binaries, harness) -> None:
    for scene in (tmp_path / "missing.toml", tmp_path / "broken.toml"):
        if scene.name == "broken.toml":
            scene.write_text("name = [unclosed\n")
        done = harness("run", scene, "--out-dir", tmp_path / "o")
        assert done.returncode != 0
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and scene.name in lines[0], done.stderr
        assert not (tmp_path / "o").exists()


def test_unstable_run_stops_with_step_and_particle(sph, tmp_path: Path) -> None:
    """A wildly stiff fluid (k = 1e9) blows up; the run names step and particle, writes nothing."""
    out = tmp_path / "final.npy"
    run = sph("--box", "0,0,0.5,0.5", "-k", "1e9", "--steps", "500", "--out", out, "--frames", tmp_path / "f.npy")
    assert run.returncode == 3, run.stderr
    assert run.result["status"] in ("non_finite", "escaped")
    assert isinstance(run.result["failed_step"], int) and 1 <= run.result["failed_step"] <= 500
    assert isinstance(run.result["failed_particle"], int) and 0 <= run.result["failed_particle"] < run.result["n"]
    assert f"step {run.result['failed_step']}" in run.stderr
    assert f"particle {run.result['failed_particle']}" in run.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_unstable_run_without_walls_reports_non_finite(sph) -> None:
    # 15k overflows float: the first pressure term is infinite.
    run = sph("--circle", "0,0,0.3", "--effects", "pressure", "-k", "1e38", "--steps", "50")
    assert run.returncode == 3, run.stderr
    assert run.result["status"] == "non_finite"
    assert all(value is None or np.isfinite(value) for value in run.result["momentum"])


def test_run_length_overflow(sph) -> None:
    assert_one_line_error(sph("-F", "9223372036854775807", "-f", "2"), "too many")


def test_region_too_large_for_the_spacing(sph) -> None:
    assert_one_line_error(sph("--box", "0,0,1e300,1e300", "--effects", "pressure"), "32-bit ids")
