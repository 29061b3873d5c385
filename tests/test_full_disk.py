"""A full disk (issue 21, classes 1, 3 and 4): every command that runs out of room says so in one
line, exits 1, and leaves nothing half-written: no partial file, no file without its companion,
no empty study folder. The disk is conftest's FullDisk: a 64 KiB tmpfs filled to a few free pages
where the tests run as root, else RLIMIT_FSIZE."""

from __future__ import annotations

import csv
import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.build import REPO_ROOT
from harness.errors import WriteError
from harness.files import write_atomically, write_text_atomically, written_together
from harness.studies.animate import check_film

BLOB = REPO_ROOT / "scenes" / "blob.toml"  # about 90 particles: final.npy and run.json a page each
SMALL_SWEEP = ("--h", "0.1,0.08,0.065", "--variants", "naive", "--repetitions", "1", "--min-n", "0", "--warmup", "0",
               "--steps", "2", "--no-progress")


def _one_line_exit_1(done: subprocess.CompletedProcess[str], prefix: str) -> str:
    """The one error line of a command that exited 1 (warnings about the machine may come first)."""
    assert done.returncode == 1, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    errors = [line for line in lines if not line.startswith("harness: warning: ")]
    assert len(errors) == 1 and errors[0].startswith(prefix), done.stderr
    return errors[0]


def _whole_study(folder: Path) -> None:
    """A study folder as a stopped study leaves it: meta.json valid and not complete, runs.csv
    with no row cut short, and not empty."""
    assert (folder / "meta.json").is_file(), list(folder.iterdir())
    meta = json.loads((folder / "meta.json").read_text())
    with open(folder / "runs.csv", newline="") as stream:
        rows = list(csv.reader(stream))
    assert rows and all(len(row) == len(rows[0]) for row in rows), rows
    assert meta["runs"] <= len(rows) - 1


@pytest.fixture
def frames(tmp_path: Path, sph) -> Path:
    path = tmp_path / "frames.npy"
    assert sph("--steps", "20", "-f", "5", "-s", "0.05", "--frames", str(path)).returncode == 0
    return path


@pytest.mark.parametrize("tmpfs", [True, False], ids=["tmpfs", "rlimit"])
@pytest.mark.parametrize("full_one", ["--out", "--frames", "--forces-out"])
def test_a_write_error_leaves_none_of_the_drivers_outputs(tmp_path: Path, binaries, full_disk, full_one: str,
                                                          tmpfs: bool) -> None:
    """Whichever output hits the full disk, the run exits 1 with one line and leaves none of the
    three (they are renamed into place together, or not at all). Under RLIMIT_FSIZE every output
    fails, as EFBIG: the driver ignores SIGXFSZ, which would kill it and leave its temporaries."""
    disk = full_disk(0, tmpfs=tmpfs)
    outputs = {flag: (disk.folder if flag == full_one else tmp_path) / f"{flag.strip('-')}.npy"
               for flag in ("--out", "--frames", "--forces-out")}
    done = disk.run([binaries["float"], "--steps", "20", "-f", "5", "-s", "0.05",
                     *[part for flag, path in outputs.items() for part in (flag, str(path))]])
    assert done.returncode == 1 and done.stderr.count("\n") == 1, done.stderr
    assert ("No space left on device" if disk.tmpfs else "File too large") in done.stderr
    assert not [path for path in outputs.values() if path.exists()]
    assert disk.contents() == [] and not list(tmp_path.glob(".sph.tmp.*")), disk.contents()


def test_an_output_under_proc_is_refused_before_the_run(binaries) -> None:
    """access() lets root write anywhere, /proc included: the driver's check makes a temporary."""
    done = subprocess.run([str(binaries["float"]), "--steps", "2", "--out", "/proc/sph_probe.npy"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 1 and done.stdout == "" and "/proc/sph_probe.npy" in done.stderr
    assert not Path("/proc/sph_probe.npy").exists()


@pytest.mark.parametrize("free_pages", [0, 1, 2, 3])
def test_run_on_a_full_disk_leaves_its_whole_run_or_nothing(binaries, full_disk, free_pages: int) -> None:
    disk = full_disk(free_pages)
    out = disk.folder / "run"
    done = disk.harness("run", BLOB, "--steps", "2", "--binary", binaries["float"], "--out-dir", out)
    if done.returncode == 0:
        assert sorted(path.name for path in out.iterdir()) == ["final.npy", "run.json"]
        json.loads((out / "run.json").read_text())
        return
    message = _one_line_exit_1(done, "harness: error: ")
    assert "No space left on device" in message or "File too large" in message or "cannot write" in message
    assert disk.contents() == [], disk.contents()


def test_a_full_disk_stops_run_between_its_two_files(binaries, full_disk) -> None:
    """The page final.npy takes is the last: run.json cannot follow, so final.npy goes too."""
    disk = full_disk(1)
    done = disk.harness("run", BLOB, "--steps", "2", "--binary", binaries["float"], "--out-dir", disk.folder / "run")
    _one_line_exit_1(done, "harness: error: ")
    assert disk.contents() == []


@pytest.mark.parametrize("free_pages", [0, 1, 2, 3, 4])
def test_a_sweep_on_a_full_disk_is_one_line_and_leaves_a_whole_study_or_none(binaries, full_disk,
                                                                             free_pages: int) -> None:
    disk = full_disk(free_pages)
    done = disk.harness("sweep-n", *SMALL_SWEEP, "--binary", binaries["float"], "--results-dir", disk.folder)
    folders = [path for path in disk.folder.iterdir() if path.is_dir()]
    if free_pages == 0:
        _one_line_exit_1(done, "harness: error: cannot write")
        assert folders == [], "a study that could not start leaves no folder"
    if done.returncode != 0:
        _one_line_exit_1(done, "harness: error: ")
    assert len(folders) <= 1
    for folder in folders:
        _whole_study(folder)
    assert not [name for name in disk.contents() if ".tmp" in name], disk.contents()


def test_a_report_on_a_full_disk_writes_none_of_its_files(tmp_path: Path, binaries, harness, full_disk) -> None:
    """REPORT.md and its plots are staged and moved together: a full disk leaves none of them."""
    done = harness("sweep-n", *SMALL_SWEEP, "--binary", binaries["float"], "--results-dir", tmp_path / "results")
    study = next((tmp_path / "results").iterdir())
    for free_pages in (0, 6):
        disk = full_disk(free_pages)
        done = disk.harness("report", "--results-dir", tmp_path / "results", "--n-sweep", study,
                            "--reports-dir", disk.folder)
        _one_line_exit_1(done, "harness: error: cannot write")
        assert disk.contents() == [], disk.contents()


def test_a_film_on_a_full_disk_is_removed_and_reported(frames: Path, binaries, full_disk) -> None:
    """MP4 (ffmpeg) and GIF (Pillow) alike: the film that did not fit is checked, removed, and
    the command exits 1 (before, an MP4 without its index was reported as written)."""
    films = [".gif"] + ([".mp4"] if shutil.which("ffmpeg") and shutil.which("ffprobe") else [])
    for suffix in films:
        for free_pages in (0, 2):
            disk = full_disk(free_pages)
            path = disk.folder / f"film{suffix}"
            argv = [*_animate(frames, path, binaries["float"])]
            done = disk.run(argv if suffix == ".mp4" else ["env", "PATH=/nonexistent", *argv])
            _one_line_exit_1(done, "harness: error: cannot write")
            assert disk.contents() == [], disk.contents()


def _animate(frames: Path, out: Path, binary: Path) -> list[str]:
    return [sys.executable, "-m", "harness", "animate", str(frames), "--out", str(out), "--binary", str(binary),
            "--no-progress"]


def test_a_film_that_does_not_play_fails_its_check(tmp_path: Path, frames: Path, binaries) -> None:
    """check_film on a film cut short: an MP4 without its index, a GIF with a frame missing."""
    gif = tmp_path / "film.gif"
    done = subprocess.run(["env", "PATH=/nonexistent", *_animate(frames, gif, binaries["float"])],
                          capture_output=True, text=True, cwd=REPO_ROOT, check=False)
    assert done.returncode == 0, done.stderr
    check_film(gif, 5)
    with pytest.raises(WriteError, match="holds 5 of its 6 frames"):
        check_film(gif, 6)
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(b"\0\0\0\x20ftypisom" + bytes(np.arange(200, dtype=np.uint8)))
    if shutil.which("ffprobe"):
        with pytest.raises(WriteError, match="does not play"):
            check_film(cut, 5)


def test_the_write_helper_replaces_only_regular_files(tmp_path: Path) -> None:
    """write_atomically's rename would put a file where a FIFO or a symbolic link stood."""
    fifo, link = tmp_path / "fifo", tmp_path / "link"
    os.mkfifo(fifo)
    link.symlink_to(tmp_path / "elsewhere")
    for path in (fifo, link, tmp_path):
        with pytest.raises(WriteError, match="not a regular file"):
            write_text_atomically(path, "text")
    assert fifo.exists() and link.is_symlink() and sorted(p.name for p in tmp_path.iterdir()) == ["fifo", "link"]


def test_an_oserror_while_writing_is_a_write_error_and_leaves_nothing(tmp_path: Path) -> None:
    def fail(tmp: Path) -> None:
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(WriteError, match=r"cannot write .*out.txt: No space left on device") as caught:
        write_atomically(tmp_path / "out.txt", fail)
    assert caught.value.errno == errno.ENOSPC and list(tmp_path.iterdir()) == []


def test_files_written_together_appear_together_or_not_at_all(tmp_path: Path) -> None:
    (tmp_path / "REPORT.md").write_text("old")
    with pytest.raises(OSError):
        with written_together(tmp_path) as stage:
            write_text_atomically(stage / "plot.png", "new plot")
            raise OSError(28, "No space left on device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["REPORT.md"] and (tmp_path / "REPORT.md").read_text() == "old"
    with written_together(tmp_path) as stage:
        write_text_atomically(stage / "plot.png", "new plot")
        write_text_atomically(stage / "REPORT.md", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["REPORT.md", "plot.png"]
    assert (tmp_path / "REPORT.md").read_text() == "new"


# ---- what the review found (a second pair of hands, on a fresh clone) ----

VELOCITY_SCENE = """
name = "moving"
effects = ["pressure"]
[run]
steps = 2
[[fluid]]
type = "box"
min = [0.0, 0.0]
max = [0.5, 0.5]
velocity = [0.1, 0.0]
"""


@pytest.mark.parametrize("free_pages", [0, 1, 2, 3, 4])
def test_a_run_with_initial_velocities_leaves_no_initial_state(tmp_path: Path, binaries, full_disk,
                                                                free_pages: int) -> None:
    """initial.npy is written twice (the driver's fill, then the velocities): a full disk at
    either leaves nothing, and a file cut short is never read back as one."""
    scene = tmp_path / "moving.toml"
    scene.write_text(VELOCITY_SCENE)
    disk = full_disk(free_pages)
    done = disk.harness("run", scene, "--steps", "2", "--binary", binaries["float"], "--out-dir", disk.folder / "r")
    if done.returncode == 0:
        assert sorted(path.name for path in (disk.folder / "r").iterdir()) == ["final.npy", "initial.npy", "run.json"]
        return
    message = _one_line_exit_1(done, "harness: error: ")
    assert "truncated" not in message, message
    assert disk.contents() == [], disk.contents()


@pytest.mark.parametrize("tmpfs", [True, False], ids=["tmpfs", "rlimit"])
def test_an_npy_cut_short_by_a_full_disk_is_an_error(full_disk, tmpfs: bool) -> None:
    """numpy's own writer loses the error of a short final write; the harness's raises it. In a
    process of its own, where the disk's RLIMIT_FSIZE applies."""
    disk = full_disk(1, tmpfs=tmpfs)
    write = ("import numpy as np, sys\nfrom harness.errors import WriteError\n"
             "from harness.files import write_npy_atomically\ntry:\n"
             f"    write_npy_atomically({str(disk.folder / 'a.npy')!r}, np.zeros(1100, dtype=np.float32))\n"
             "except WriteError as exc:\n    print(exc)\n    sys.exit(1)\n")
    done = disk.run([sys.executable, "-c", write])
    assert done.returncode == 1, (done.stdout, done.stderr)
    assert ("No space left on device" if disk.tmpfs else "File too large") in done.stdout
    assert disk.contents() == []


def test_a_disk_without_inodes_is_a_write_error_not_bad_input(binaries, full_disk) -> None:
    """ENOSPC from a folder the harness makes (no inode left) is a full disk: exit 1, and the
    folders made on the way are gone."""
    disk = full_disk(inodes=2)
    if not disk.tmpfs:
        pytest.skip("a filesystem with no inode left is a tmpfs with nr_inodes, and mounting one needs "
                    "root (CAP_SYS_ADMIN); run the suite as root, as CI does")
    for args in (("run", BLOB, "--steps", "2", "--out-dir", disk.folder / "a" / "b"),
                 ("run", BLOB, "--steps", "2", "--results-dir", disk.folder),
                 ("sweep-n", *SMALL_SWEEP, "--results-dir", disk.folder / "new")):
        done = disk.harness(*args, "--binary", binaries["float"])
        _one_line_exit_1(done, "harness: error: cannot write")
        assert disk.contents() == [], (args, disk.contents())


def test_a_failed_command_leaves_no_folder_it_made(tmp_path: Path, binaries, harness, full_disk) -> None:
    """--out-dir F/a/b, --results-dir F (its runs/) and --reports-dir F/rep at 0 free pages."""
    disk = full_disk(0)
    for args in (("run", BLOB, "--steps", "2", "--out-dir", disk.folder / "a" / "b", "--binary", binaries["float"]),
                 ("run", BLOB, "--steps", "2", "--results-dir", disk.folder, "--binary", binaries["float"])):
        _one_line_exit_1(disk.harness(*args), "harness: error: ")
        assert disk.contents() == [], (args, disk.contents())
    done = harness("sweep-n", *SMALL_SWEEP, "--binary", binaries["float"], "--results-dir", tmp_path / "results")
    study = next((tmp_path / "results").iterdir())
    done = disk.harness("report", "--results-dir", tmp_path / "results", "--n-sweep", study,
                        "--reports-dir", disk.folder / "rep")
    message = _one_line_exit_1(done, "harness: error: cannot write")
    assert ".staging." not in message and disk.contents() == []


def test_a_report_and_its_readme_summary_are_written_together(tmp_path: Path, harness, full_disk) -> None:
    """--readme on a full disk: the report's files stay as they were, the README too."""
    disk = full_disk(4, fill=False)
    if not disk.tmpfs:
        pytest.skip("a full disk under the README alone is a tmpfs, and mounting one needs root "
                    "(CAP_SYS_ADMIN; RLIMIT_FSIZE would stop the report's own plots first); run the suite "
                    "as root, as CI does")
    readme = disk.folder / "README.md"
    shutil.copy(REPO_ROOT / "README.md", readme)
    disk.fill()
    reports = tmp_path / "reports"
    reports.mkdir()
    (reports / "REPORT.md").write_text("the old report\n")
    accuracy = sorted((REPO_ROOT / "results").glob("accuracy-*"))[-1]
    done = harness("report", "--results-dir", tmp_path / "none", "--accuracy", accuracy, "--reports-dir", reports,
                   "--readme", readme)
    _one_line_exit_1(done, "harness: error: cannot write")
    assert sorted(path.name for path in reports.iterdir()) == ["REPORT.md"]
    assert (reports / "REPORT.md").read_text() == "the old report\n"
    assert readme.read_text() == (REPO_ROOT / "README.md").read_text()


def test_a_failed_commit_puts_back_the_files_it_replaced(tmp_path: Path, binaries) -> None:
    """The third output cannot be renamed into place (a file bind-mounted there: EBUSY): the two
    already renamed give way to the files they replaced."""
    if os.geteuid() != 0:
        pytest.skip("a rename that fails mid-commit needs a bind mount on the third output (EBUSY), "
                    "and mounting needs root (CAP_SYS_ADMIN); run the suite as root, as CI does")
    (tmp_path / "A.npy").write_text("old A")
    (tmp_path / "C.npy").write_text("old C")
    (tmp_path / "src").write_text("mounted")
    busy = tmp_path / "B.npy"
    busy.write_text("old B")
    if subprocess.run(["mount", "--bind", str(tmp_path / "src"), str(busy)], capture_output=True).returncode != 0:
        pytest.skip("root, but this machine refuses a bind mount (a container without CAP_SYS_ADMIN)")
    try:
        done = subprocess.run([str(binaries["float"]), "--steps", "10", "-s", "0.05", "--frames", str(tmp_path / "A.npy"),
                               "--forces-out", str(tmp_path / "C.npy"), "--out", str(busy)],
                              capture_output=True, text=True, check=False)
    finally:
        subprocess.run(["umount", str(busy)], capture_output=True, check=False)
    assert done.returncode == 1 and "B.npy" in done.stderr, done.stderr
    assert (tmp_path / "A.npy").read_text() == "old A" and (tmp_path / "C.npy").read_text() == "old C"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["A.npy", "B.npy", "C.npy", "src"]
