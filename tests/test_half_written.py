"""Nothing half-written, bad input in one line (issue 21): a study folder claimed atomically, a
--binary that is no executable, a meta.json that is not UTF-8 or was edited by hand; animate's
output path and frames; the driver's boundary lattice and run length; scenes that validate run;
stress's time-out and builds; Ctrl-C during the imports. The full disk is tests/test_full_disk.py."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness import study as study_module
from harness.build import REPO_ROOT
from harness.provenance import StudyStamp
from harness.study import RUN_COLUMNS, StudyWriter, check_study_output

FIXED = datetime(2026, 1, 1, tzinfo=timezone.utc)


def test_studies_started_together_claim_distinct_folders(tmp_path: Path, monkeypatch) -> None:
    """Eight writers of one name at one instant each get their own folder, none an error
    (checking that a folder exists and then making it raced: issue 21, class 6)."""
    monkeypatch.setattr(study_module, "study_stamp", lambda: StudyStamp(FIXED, {"cpu_model": "x"}, {}))
    output = check_study_output("same", tmp_path)
    (tmp_path / "same-20260101T000000Z").mkdir()  # one already taken
    folders, errors = [], []
    barrier = threading.Barrier(8)

    def start() -> None:
        barrier.wait()
        try:
            folders.append(StudyWriter(output, "n_sweep", {}, REPO_ROOT, RUN_COLUMNS).folder)
        except Exception as exc:  # noqa: BLE001 - the test reports whatever escapes
            errors.append(exc)

    threads = [threading.Thread(target=start) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors and len(set(folders)) == 8
    assert {folder.name for folder in folders} == {f"same-20260101T000000Z-{suffix}" for suffix in range(2, 10)}


@pytest.mark.parametrize("command", ["run", "sweep-n", "animate"])
def test_a_binary_that_is_no_executable_is_one_line(tmp_path: Path, harness, one_error_line, command) -> None:
    plain = tmp_path / "plain"
    plain.write_text("not a program\n")
    results = tmp_path / "results"
    arguments = {"run": ["scenes/drop.toml", "--results-dir", results], "sweep-n": ["--h", "0.05", "--results-dir",
                                                                                    results],
                 "animate": ["scenes/drop.toml", "--out", results / "film.gif"]}[command]
    for binary in (tmp_path, plain):
        done = harness(command, *arguments, "--binary", binary)
        assert done.returncode == 2 and "not an executable file" in one_error_line(done), done.stderr
    assert not results.exists() or not any(results.iterdir())


def _copy(tmp_path: Path, name: str) -> Path:
    source = sorted((REPO_ROOT / "results").glob("n_sweep-*"))[-1]
    target = tmp_path / name
    shutil.copytree(source, target)
    return target


def test_a_meta_json_that_is_not_utf8_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    folder = _copy(tmp_path, "n_sweep-x")
    (folder / "meta.json").write_bytes(b"\xff\xfe\x00")
    for command in (("fit", folder), ("report", "--results-dir", tmp_path, "--reports-dir", tmp_path / "r")):
        done = harness(*command)
        assert done.returncode == 2 and "meta.json is not valid JSON" in one_error_line(done)


@pytest.mark.parametrize("change, words", [
    (lambda meta: meta["settings"].update(min_n="abc"), "settings.min_n is not a number"),
    (lambda meta: meta["settings"].update(min_n=float("nan")), "settings.min_n is not finite"),
    (lambda meta: meta.update(settings=[1, 2]), "settings is not a table"),
    (lambda meta: meta.update(kind="thread_sweep"), "does not fit its runs.csv"),
])
def test_a_hand_edited_meta_json_is_one_line(tmp_path: Path, harness, one_error_line, change, words) -> None:
    folder = _copy(tmp_path, "n_sweep-x")
    meta = json.loads((folder / "meta.json").read_text())
    change(meta)
    (folder / "meta.json").write_text(json.dumps(meta))
    option = "--thread-sweep" if meta.get("kind") == "thread_sweep" else "--n-sweep"
    for command in (("fit", folder), ("report", option, folder, "--results-dir", tmp_path / "none",
                                      "--reports-dir", tmp_path / "r")):
        done = harness(*command)
        assert done.returncode == 2 and words in one_error_line(done), done.stderr


# ---- animate's output path and frames (class 2) ----

@pytest.fixture
def frames(tmp_path: Path, sph) -> Path:
    path = tmp_path / "frames.npy"
    assert sph("--steps", "20", "-f", "5", "-s", "0.05", "--frames", str(path)).returncode == 0
    return path


def test_animate_refuses_an_output_it_cannot_write_before_any_work(tmp_path: Path, frames: Path, binaries, harness,
                                                                   one_error_line) -> None:
    """A missing folder, a path under a file, /proc, a FIFO and a symbolic link at --out: one
    line, exit 2, and the FIFO and the link are left as they were (the driver refuses them too)."""
    # GIF names: an .mp4 without ffmpeg becomes a GIF beside it, and the check is of the path written.
    fifo, link, target = tmp_path / "fifo.gif", tmp_path / "link.gif", tmp_path / "target.gif"
    os.mkfifo(fifo)
    target.write_bytes(b"kept")
    link.symlink_to(target)
    for out, words in ((tmp_path / "missing" / "f.gif", "does not exist"), (frames / "f.gif", "is not a folder"),
                       (Path("/proc/f.gif"), "cannot write in /proc"), (fifo, "FIFO"), (link, "symbolic link")):
        done = harness("animate", frames, "--out", out, "--binary", binaries["float"], "--no-progress")
        assert done.returncode == 2 and words in one_error_line(done), (out, done.stderr)
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and link.is_symlink() and target.read_bytes() == b"kept"


def test_animate_into_a_folder_names_the_film_after_its_source(tmp_path: Path, frames: Path, binaries,
                                                              harness) -> None:
    """--out FOLDER (an existing one, with or without its slash) puts the film in it, never beside it."""
    folder = tmp_path / "films"
    folder.mkdir()
    for out in (str(folder), f"{folder}/"):
        done = harness("animate", frames, "--out", out, "--binary", binaries["float"], "--no-progress")
        assert done.returncode == 0, done.stderr
        assert [path.stem for path in folder.iterdir()] == ["frames"]
    assert not list(tmp_path.glob("films.*"))


def test_animate_refuses_frames_it_cannot_draw(tmp_path: Path, frames: Path, binaries, harness,
                                               one_error_line) -> None:
    from harness.particles import load_particles

    loaded = load_particles(frames)
    empty, nan = tmp_path / "empty.npy", tmp_path / "nan.npy"
    np.save(empty, loaded[:, :0])
    with_nan = loaded.copy()
    with_nan["y"][2, 5] = np.nan
    np.save(nan, with_nan)
    still = loaded.copy()
    still["vx"][1, 3] = np.inf
    fast = tmp_path / "fast.npy"
    np.save(fast, still)
    for source, words in ((empty, "nothing to draw"), (nan, "frame 2, particle 5 has y = nan"),
                          (fast, "frame 1, particle 3 has a speed of inf")):
        done = harness("animate", source, "--out", tmp_path / "film.mp4", "--binary", binaries["float"],
                       "--no-progress")
        assert done.returncode == 2 and words in one_error_line(done), done.stderr
    assert not list(tmp_path.glob("film*")) and not list(tmp_path.glob(".film*"))


# ---- the driver: the boundary lattice and the run length (classes 8 and 9) ----

def _layers(flag_table, h: float) -> tuple[int, int, int]:
    """wcsph's boundary layers at h: K layers round M cells a side, and 4 K M + 4 K^2 particles
    (core/wcsph.h), at the scheme's default fill spacing h/S."""
    factor = float(flag_table.by_key("spacing_factor").default_for("wcsph"))
    layers, cells = math.ceil(factor), math.ceil(factor / h - 0.5 - 1e-6)
    return layers, cells, 4 * layers * cells + 4 * layers**2


def test_the_boundary_layers_cost_their_own_size_not_the_lattices(sph, flag_table) -> None:
    """The issue's case: a speck of fluid at h = 1e-5. Only the layers are made (4 K M + 4 K^2
    of them, K layers round M cells a side: 3,120,036), in 0.2 s and 173 MB here, where walking
    the whole lattice, twice, took 118 s. The timeout stops the walk, never a run that is only
    slow: it is 300 times what the layers take."""
    h = 1e-5
    run = sph("--scheme", "wcsph", "--variant", "gather", "--init-only", "-s", str(h), "--box",
              "0.5,0.5,0.50005,0.50005", timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.result["boundary_particles"] == _layers(flag_table, h)[2] == 3_120_036
    assert run.result["n"] == 169  # the fluid is a speck: the walls are the work


def test_boundary_layers_past_the_limit_are_refused_with_their_count(tmp_path: Path, sph, flag_table) -> None:
    out = tmp_path / "o.npy"
    run = sph("--scheme", "wcsph", "--init-only", "-s", "1e-6", "--box", "0.5,0.5,0.500005,0.500005", "--out",
              str(out), timeout=60)
    assert run.returncode == 1 and run.stdout == ""
    assert f"would number {_layers(flag_table, 1e-6)[2]}" in run.stderr and "16777216" in run.stderr
    assert not out.exists()


@pytest.mark.parametrize("args, words", [
    (("--time", "1e300"), "more than --max-steps 1000000000"),
    (("--time", "1", "-t", "1e-300"), "more than --max-steps"),
    (("--scheme", "wcsph", "--cfl", "1e-300", "--time", "0.1"), "under its floor"),
    (("--steps", "11", "--max-steps", "10"), "11 steps (warm-up included) is more than --max-steps 10"),
    (("--steps", "6", "--warmup", "5", "--max-steps", "10"), "11 steps"),
])
def test_a_run_longer_than_max_steps_is_refused(tmp_path: Path, sph, args, words) -> None:
    """Each ran without end before (`--time inf` alone was refused); the timeout only stops a hang."""
    out, frames = tmp_path / "o.npy", tmp_path / "f.npy"
    run = sph(*args, "-s", "0.05", "--out", str(out), "--frames", str(frames), timeout=60)
    assert run.returncode == 1 and run.stdout == "" and run.stderr.count("\n") == 1, run.stderr
    assert words in run.stderr and not out.exists() and not frames.exists()


def test_a_run_of_exactly_max_steps_runs(sph) -> None:
    run = sph("--steps", "6", "--warmup", "4", "--max-steps", "10", "-s", "0.05")
    assert run.returncode == 0 and run.result["steps"] == 6


# ---- scenes that validate run (class 10) ----

SCENE_WITH = """
name = "edge"
effects = ["pressure"]
[run]
steps = 2
{run}
[[fluid]]
type = "circle"
centre = [0.5, 0.5]
radius = 0.1
{fluid}
"""


def _in_float(text: str) -> float:
    with np.errstate(over="ignore"):
        return float(np.float32(float(text)))


@pytest.mark.parametrize("velocity", ["1e29", "9.9999e29", "1e30", "1.0001e30", "3e38", "1e39", "1e300"])
def test_a_scene_validates_exactly_when_the_driver_takes_its_initial_state(tmp_path: Path, drivers, velocity) -> None:
    """docs/scenes.md's promise, at the edge of SPH_VALUE_LIMIT: the loader refuses the scene
    (SceneError), or the driver runs it (exit 0 or 3), never exit 1 with an initial.npy left
    (1e30 itself rounds above the limit in float; 1e39 overflows float)."""
    from harness.driver import RunError
    from harness.scene import SceneError, load_scene, validate_geometry

    path = tmp_path / "edge.toml"
    path.write_text(SCENE_WITH.format(run="", fluid=f"velocity = [{velocity}, 0.0]"))
    driver = drivers["float"]
    try:
        scene = load_scene(path, driver.flags)
        validate_geometry(scene)
    except SceneError as error:
        assert "beyond the +-1e+30" in str(error)
        assert _in_float(velocity) > 1e30
        return
    assert _in_float(velocity) <= 1e30
    initial = driver.initial_state(scene, tmp_path, 60)
    try:
        result = driver.run(driver.command(scene, "binned", initial), 60)
    except RunError as exc:
        assert exc.unstable, str(exc)
        return
    assert result["status"] == "ok"


@pytest.mark.parametrize("limit, ok", [("0.5", False), ("1", False), ("1.0", False), ("0", True), ("1.5", True)])
def test_energy_limit_in_a_scene_is_checked_as_the_driver_checks_it(tmp_path: Path, flag_table, limit, ok) -> None:
    from harness.scene import SceneError, load_scene

    path = tmp_path / "edge.toml"
    path.write_text(SCENE_WITH.format(run=f"energy_limit = {limit}", fluid=""))
    if ok:
        assert load_scene(path, flag_table).run["energy_limit"] == float(limit)
    else:
        with pytest.raises(SceneError, match=r"run.energy_limit: must be above 1 \(or 0: off\)"):
            load_scene(path, flag_table)


def test_run_refuses_a_scene_beyond_the_limit_and_leaves_nothing(tmp_path: Path, harness, one_error_line,
                                                                 binaries) -> None:
    path = tmp_path / "edge.toml"
    path.write_text(SCENE_WITH.format(run="", fluid="velocity = [1e30, 0.0]"))
    out = tmp_path / "run"
    done = harness("run", path, "--out-dir", out, "--binary", binaries["float"])
    assert done.returncode == 2 and "fluid[0].velocity" in one_error_line(done), done.stderr
    assert "RuntimeWarning" not in done.stderr and not out.exists()


# ---- the lesser items (class 13) ----

def test_a_stress_case_past_its_timeout_is_a_row_and_exit_1(tmp_path: Path, harness, binaries) -> None:
    """A time-out is a failed run (exit 1), not bad input (2): the case's row says `timeout`."""
    done = harness("stress", "--cases", "single", "--variants", "naive", "--precisions", "float", "--timeout", "1e-4",
                   "--results-dir", tmp_path, "--no-progress")
    assert done.returncode == 1 and "stress outcomes not as expected" in done.stderr, done.stderr
    folder = next(tmp_path.iterdir())
    runs = pd.read_csv(folder / "runs.csv")
    assert set(runs["outcome"]) == {"timeout"} and not runs["matches"].any()
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["build"] is not None and set(meta["builds"]) == {"float"}, "the builds are asked, not taken from runs"


def test_a_stress_study_records_both_builds(tmp_path: Path, harness) -> None:
    done = harness("stress", "--cases", "single", "--variants", "naive", "--results-dir", tmp_path, "--no-progress")
    assert done.returncode == 0, done.stderr
    meta = json.loads(next(tmp_path.iterdir()).joinpath("meta.json").read_text())
    assert meta["build"]["compiler"] and set(meta["builds"]) == {"float", "double"}
    assert "SPH_DOUBLE" in meta["builds"]["double"]["flags"] and "SPH_DOUBLE" not in meta["builds"]["float"]["flags"]


def _wait_until_sigint_is_blocked(pid: int) -> None:
    """Until the process blocks SIGINT (harness/__main__.py, before its imports) or has ended:
    its SigBlk mask in /proc. A signal before then lands in Python's own start-up (the site
    module), which is Python's to handle, and on a loaded machine that window has no fixed end."""
    bit = 1 << (signal.SIGINT - 1)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            return
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        # An ended child, not yet reaped, still has a status (State: Z), with nothing blocked.
        if int(fields.get("SigBlk", "0").strip(), 16) & bit or fields.get("State", "").strip().startswith("Z"):
            return
        time.sleep(0.002)


@pytest.mark.parametrize("delay", [0.0, 0.1, 0.4, 1.0])
def test_ctrl_c_while_the_harness_imports_is_one_line(delay: float) -> None:
    """SIGINT while pandas and the CLI load (SIGINT blocked meanwhile), while the parser is built
    or once the command runs gives the harness's own line, not Python's traceback nor an aborted
    extension module. `delay` counts from the moment the harness has blocked SIGINT."""
    process = subprocess.Popen([sys.executable, "-m", "harness", "fit", "results"], cwd=REPO_ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_until_sigint_is_blocked(process.pid)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr and "Fatal" not in stderr, stderr
    assert process.returncode in (1, 2, -signal.SIGINT), (process.returncode, stderr)


def test_initial_velocities_reach_the_particles_on_a_boxs_lower_edge(tmp_path: Path, drivers) -> None:
    """x = 0.7 rounds to 0.69999999 in float: the region is asked of the fill's grid point in
    double, as the driver's fill asked it, so that column moves too (it stood still before)."""
    from harness.scene import load_scene

    path = tmp_path / "column.toml"
    path.write_text(SCENE_WITH.format(run="", fluid="").replace(
        'type = "circle"\ncentre = [0.5, 0.5]\nradius = 0.1',
        'type = "box"\nmin = [0.7, 0.0]\nmax = [1.0, 0.5]\nvelocity = [1.0, 2.0]').replace(
        "[run]", "[params]\nh = 0.13\n[run]"))
    driver = drivers["float"]
    initial = np.load(driver.initial_state(load_scene(path, driver.flags), tmp_path, 60))
    assert (initial["x"].astype(np.float64) < 0.7).any(), "the column on the edge, rounded below it"
    assert (initial["vx"] == 1.0).all() and (initial["vy"] == 2.0).all()
