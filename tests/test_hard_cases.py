"""Regression tests of the driver failures found by trying it adversarially
(issue 11, each case as the issue gives it): values beyond the float range,
--init-only's missing stability check, observables that overflow, thread
counts libgomp cannot run, outputs found bad only after the run or replacing
what is not a regular file, two outputs on one file, and energy blow-ups that
passed as "ok". Each asserts its outcome: a clean error (exit 1, one line,
nothing written) or a clean stop (exit 3 with the status, the step and the
particle)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from driver_errors import assert_one_line_error

FIELDS = ("x", "y", "vx", "vy", "rho")


def two_particles(path: Path, dtype: str = "<f8", **columns: list[float]) -> Path:
    particles = np.zeros(2, [("id", "<u4")] + [(name, dtype) for name in FIELDS])
    particles["id"] = [0, 1]
    particles["x"], particles["y"], particles["rho"] = [0.4, 0.5], 0.5, 1000.0
    for name, values in columns.items():
        particles[name] = values
    np.save(path, particles)
    return path


def assert_unstable(run, status: str, step: int | None = None) -> None:
    assert run.returncode == 3, (run.returncode, run.stderr)
    assert run.result["status"] == status, run.result
    assert run.stderr.strip().splitlines()[-1].startswith("sph: unstable: "), run.stderr
    if step is not None:
        assert run.result["failed_step"] == step


# 1. A <f8 x = 1e39 became inf in float after the finiteness check, and the
#    cell lists then widened their bins forever (exit 124 under timeout 10);
#    the double build did the same with finite x = +-1e308.
def test_beyond_float_range_is_bad_input(sph, tmp_path: Path, variant: str) -> None:
    path = two_particles(tmp_path / "x.npy", x=[1e39, 0.5])
    run = sph("--in", path, "--variant", variant, "--effects", "pressure,viscosity", "--steps", "2", timeout=20)
    assert_one_line_error(run, "particle 0", "x = 1e+39", "beyond the range of float")


def test_huge_finite_coordinates_are_bad_input_in_double(sph, tmp_path: Path, variant: str) -> None:
    path = two_particles(tmp_path / "x.npy", x=[1e308, -1e308])
    run = sph("--in", path, "--variant", variant, "--effects", "pressure,viscosity", "--steps", "2",
              precision="double", timeout=20)
    assert_one_line_error(run, "x = 1e+308", "beyond the limit")


def test_naive_init_only_no_longer_writes_inf(sph, tmp_path: Path) -> None:
    out = tmp_path / "o.npy"
    run = sph("--in", two_particles(tmp_path / "x.npy", x=[1e39, 0.5]), "--init-only", "--out", out)
    assert_one_line_error(run, "beyond the range of float")
    assert not out.exists()


def test_values_at_the_limit_still_run(sph, tmp_path: Path) -> None:
    """Just inside +-1e30 the particles are accepted: far apart, walls off, they fly."""
    path = two_particles(tmp_path / "x.npy", x=[-1e30, 1e30], dtype="<f8")
    run = sph("--in", path, "--variant", "binned", "--effects", "pressure,viscosity", "--steps", "2", timeout=20)
    assert run.returncode == 0 and run.result["status"] == "ok", run.stderr


# 2. --init-only printed status ok with "mass": null and wrote NaN densities.
@pytest.mark.parametrize("args", [["--box", "0.5,0.5,0.50005,0.50005", "-s", "1e-5"], ["-s", "1e30"],
                                  ["-d", "1e300"], ["--mass", "1e30"]],
                         ids=["tiny-h", "huge-h", "huge-rho0", "huge-mass"])
def test_init_only_checks_its_state(sph, tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "o.npy"
    run = sph(*args, "--init-only", "--out", out)
    assert_unstable(run, "non_finite", step=0)
    assert not out.exists()


@pytest.mark.parametrize("args", [["-s", "1e30"], ["-d", "1e300"]], ids=["huge-h", "huge-rho0"])
def test_a_run_checks_its_mass_before_the_first_step(sph, tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "o.npy"
    run = sph(*args, "--steps", "3", "--out", out)
    assert_unstable(run, "non_finite", step=0)
    assert "mass" in run.stderr and not out.exists()


# 3. Finite but huge speeds gave "kinetic_energy": null with exit 0 (double).
def test_huge_speeds_are_bad_input(sph, tmp_path: Path) -> None:
    path = two_particles(tmp_path / "v.npy", vx=[1e200, -1e200])
    assert_one_line_error(sph("--in", path, "--effects", "gravity", "--steps", "2", precision="double"),
                          "vx = 1e+200", "beyond the limit")


def test_an_overflowing_observable_is_not_ok(sph, tmp_path: Path) -> None:
    """Speeds inside the limit with a mass that makes m v^2 overflow: non_finite, not null."""
    path = two_particles(tmp_path / "v.npy", vx=[1e30, -1e30])
    run = sph("--in", path, "--effects", "none", "--mass", "1e300", "--steps", "2", precision="double")
    assert_unstable(run, "non_finite")
    assert "energy" in run.stderr


# 4. --threads 100000 segfaulted inside libgomp; 2147483647 died with its
#    out-of-memory line.
@pytest.mark.parametrize("threads", ["1025", "100000", "2147483647", "9223372036854775807"])
def test_thread_counts_past_the_limit_are_bad_input(sph, threads: str) -> None:
    assert_one_line_error(sph("--threads", threads, "--variant", "parallel3", "--steps", "2"),
                          "--threads", "1024")


def test_the_largest_thread_count_runs(sph) -> None:
    run = sph("--threads", "1024", "--variant", "parallel3", "--steps", "2", "-s", "0.1")
    assert run.returncode == 0 and run.result["threads"] == 1024, run.stderr


# 5. A bad --out was found only after the run, with --frames already written.
def bad_outputs(folder: Path) -> dict[str, Path | str]:
    (folder / "a-folder").mkdir()
    os.mkfifo(folder / "a-fifo")
    (folder / "target.npy").write_bytes(b"keep")
    (folder / "a-link").symlink_to(folder / "target.npy")
    return {"a-folder": folder / "a-folder", "trailing-slash": str(folder / "x") + "/",
            "name-too-long": folder / ("a" * 256), "a-fifo": folder / "a-fifo", "a-link": folder / "a-link"}


@pytest.mark.parametrize("case, words", [
    ("a-folder", "a folder"), ("trailing-slash", "needs a file name"), ("name-too-long", "256 characters"),
    ("a-fifo", "FIFO"), ("a-link", "symbolic link")])
def test_bad_out_is_found_before_the_run(sph, tmp_path: Path, case: str, words: str) -> None:
    out = bad_outputs(tmp_path)[case]
    frames = tmp_path / "f.npy"
    before = sorted(path.name for path in tmp_path.iterdir())
    run = sph("--steps", "4", "-f", "2", "--out", out, "--frames", frames)
    assert_one_line_error(run, words)
    assert sorted(path.name for path in tmp_path.iterdir()) == before, "nothing written, nothing replaced"
    assert (tmp_path / "target.npy").read_bytes() == b"keep" and (tmp_path / "a-fifo").is_fifo()


def test_empty_out_is_bad_input(sph) -> None:
    assert_one_line_error(sph("--steps", "4", "--out", ""), "needs a file name")


def test_a_name_of_255_characters_is_written(sph, tmp_path: Path) -> None:
    """The temporary file has a short name of its own, so the longest legal name works."""
    out = tmp_path / ("a" * 255)
    run = sph("--steps", "2", "-s", "0.1", "--out", out)
    assert run.returncode == 0, run.stderr
    assert out.is_file() and [path.name for path in tmp_path.iterdir()] == [out.name]


# 7. Two outputs on one path: exit 0 and one silently overwritten.
@pytest.mark.parametrize("first, second", [("--out", "--frames"), ("--out", "--forces-out"),
                                           ("--frames", "--forces-out")])
def test_two_outputs_on_one_file_are_bad_input(sph, tmp_path: Path, first: str, second: str) -> None:
    (tmp_path / "sub").mkdir()
    same, spelled_otherwise = tmp_path / "a.npy", tmp_path / "sub" / ".." / "." / "a.npy"
    run = sph("--steps", "4", "-f", "2", first, same, second, spelled_otherwise)
    assert_one_line_error(run, first, second, "its own file")
    assert not same.exists()


# Lesser: --frames and --forces-out with --init-only were silently not written.
@pytest.mark.parametrize("output", ["--frames", "--forces-out"])
def test_init_only_refuses_outputs_it_cannot_write(sph, tmp_path: Path, output: str) -> None:
    assert_one_line_error(sph("--init-only", output, tmp_path / "f.npy"), "--init-only", output)
    assert not any(tmp_path.iterdir())


# 10. Energy blow-ups passed as "ok": the reference dam break at h/dx = 1.6
#     (energy 34x by T = 3; now stopped at step 2112), and at h = 0.01 with a
#     dt just below the escape limit. At dt = 2.7e-4 whether it blows up
#     depends on round-off (measured: symmetric's kinetic energy reaches 8e5,
#     stopped at step 1104; parallel3's and binned's stay near 65); at 3e-4
#     every variant did (stopped at steps 1040-1264), and once escaped.
DAM_BREAK_T3 = "0.6776"


def test_energy_growth_stops_the_reference_at_h_over_dx_1_6(sph, tmp_path: Path) -> None:
    out = tmp_path / "o.npy"
    run = sph("--variant", "symmetric", "--spacing-factor", "1.6", "--time", DAM_BREAK_T3, "--out", out)
    assert_unstable(run, "energy_growth")
    assert run.result["failed_step"] % 16 == 0 and "--energy-limit" in run.stderr and not out.exists()
    unguarded = sph("--variant", "symmetric", "--spacing-factor", "1.6", "--time", DAM_BREAK_T3,
                    "--energy-limit", "0")
    assert unguarded.returncode == 0
    energy = unguarded.result["kinetic_energy"] + unguarded.result["potential_energy"]
    start = sph("--spacing-factor", "1.6", "--init-only").result["potential_energy"]
    assert energy > 10 * start, "what the guard stopped is a blow-up"


def test_a_dt_past_the_acoustic_limit_warns_and_stops(sph) -> None:
    run = sph("--variant", "parallel3", "--threads", "2", "-s", "0.01", "-t", "3e-4", "--time", DAM_BREAK_T3)
    assert "warning: dt = 0.0003 is beyond the acoustic limit" in run.stderr
    assert_unstable(run, "energy_growth")


def test_shipped_defaults_raise_no_warning(sph) -> None:
    run = sph("--variant", "symmetric", "--steps", "50")
    assert run.returncode == 0 and run.stderr == ""
    wcsph = sph("--scheme", "wcsph", "--variant", "symmetric", "--steps", "50", "-t", "1e-4")
    assert wcsph.returncode == 0 and wcsph.stderr == ""


def test_a_fast_initial_particle_warns(sph, tmp_path: Path) -> None:
    path = two_particles(tmp_path / "v.npy", dtype="<f4", vx=[1e3, 0])
    run = sph("--in", path, "--effects", "none", "--steps", "1", "-t", "1e-4")
    assert run.returncode == 0 and "particle 0 moves" in run.stderr


@pytest.mark.parametrize("limit", ["1", "0.5", "-1"])
def test_energy_limit_must_be_above_1_or_0(sph, limit: str) -> None:
    run = sph("--energy-limit", limit, "--steps", "2")
    assert run.returncode == 1 and "--energy-limit" in run.stderr


# 8. Scene validation: a traceback (OverflowError) for h = 5e-324 or walls-off
#    regions near 1e307, and a practically endless loop for a walls-off box at
#    1e23 or spacing_factor = 1e300. Now exit 2 with one line naming the file
#    and key, before any driver runs.
BOX_AT = 'name = "hard"\neffects = ["pressure"]\n{params}[[fluid]]\ntype = "box"\nmin = [{lo}, {lo}]\nmax = [{hi}, {hi}]\n'


@pytest.mark.parametrize("params, lo, hi, words", [
    ("[params]\nh = 5e-324\n", 0.1, 0.4, "params.h: must be 0 or a normal number"),
    ("[params]\ndt = 1e-310\n", 0.1, 0.4, "params.dt: must be 0 or a normal number"),
    ("", 1e307, 1.5e307, "fluid[0]: reaches 1.5e+307 from the origin"),
    ("", 1e23, 1.0000001e23, "fluid[0]: lies 2.6e+24 fill spacings"),
    ("[params]\nspacing_factor = 1e300\n", 0.1, 0.4, "fluid[0]: lies 8e+300 fill spacings"),
    ("[params]\nh = 1e-9\n", 0.0, 1.0, "fluid[0]: spans about"),
    ("[run]\nsteps = 1180591620717411303424\n", 0.1, 0.4, "run.steps: must be at most"),
], ids=["denormal-h", "denormal-dt", "near-1e307", "box-at-1e23", "spacing-factor-1e300", "too-many-points",
        "steps-2^70"])
def test_scenes_the_driver_cannot_run_are_one_line(tmp_path: Path, harness, one_error_line, params: str,
                                                   lo: float, hi: float, words: str) -> None:
    scene = tmp_path / "hard.toml"
    scene.write_text(BOX_AT.format(params=params, lo=lo, hi=hi))
    done = harness("run", scene, "--steps", "2", "--out-dir", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    line = one_error_line(done)
    assert str(scene) in line and words in line, line
    assert not (tmp_path / "out").exists()


def test_deeply_nested_effects_are_one_line(tmp_path: Path, harness, one_error_line) -> None:
    """9. A RecursionError before."""
    scene = tmp_path / "nested.toml"
    scene.write_text('name = "nested"\neffects = ' + "[" * 5000 + "]" * 5000 + "\n")
    done = harness("run", scene, "--steps", "2", "--out-dir", tmp_path / "out")
    assert done.returncode == 2 and "nest too deeply" in one_error_line(done)


# 9. Harness tracebacks for --timeout 2147483648 ("timeout is too large") and
#    --timeout 99999999999999999999.
TIMEOUT_COMMANDS = {
    "run": ["scenes/blob.toml", "--out-dir"], "check": ["scenes/blob.toml"], "sweep-n": ["--results-dir"],
    "sweep-threads": ["--results-dir"], "sweep-effects": ["--results-dir"], "accuracy": ["--results-dir"],
    "sweep-skin": ["--results-dir"], "sweep-ladder": ["--results-dir"],
}


@pytest.mark.parametrize("command", TIMEOUT_COMMANDS)
@pytest.mark.parametrize("timeout", ["2147483648", "99999999999999999999"])
def test_huge_timeouts_are_one_line(tmp_path: Path, harness, one_error_line, command: str, timeout: str) -> None:
    args = TIMEOUT_COMMANDS[command]
    output = [tmp_path / "out"] if args[-1].startswith("--") else []
    done = harness(command, *args, *output, "--timeout", timeout)
    assert done.returncode == 2 and "--timeout must be a number of seconds" in one_error_line(done)
    assert not (tmp_path / "out").exists()
