"""`sphbench animate SCENE.toml|FRAMES.npy`: a film of a run.

A scene is run first (its own run length, the setup variant, its frames in a
temporary folder); a frames file (shape (frames, n), harness/particles.py) is
drawn as it is. Particles are coloured by speed, or by pressure (a scene
only: the equation of state needs the run's c0, or k). The film is an MP4
through ffmpeg where ffmpeg is installed (`make accuracy` tries to install
it), else a GIF through Pillow; either is written to a temporary name,
checked (ffprobe counts an MP4's frames where it is installed; Pillow re-reads
a GIF's) and only then renamed into place, with a progress bar over the
frames. A film that fails the check is removed and reported (exit 1); the
output path and the frames are checked before any work (exit 2).
"""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from harness.analysis.accuracy import file_pressure
from harness.driver import Driver
from harness.errors import HarnessInputError, WriteError
from harness.flags import Scheme
from harness.files import check_output_file, write_atomically
from harness.particles import ParticleFileError, load_particles
from harness.scene import load_scene

COLOURS = ("speed", "pressure")


def film_suffix() -> str:
    """.mp4 where ffmpeg can write it (and ffprobe check it), else .gif."""
    return ".mp4" if shutil.which("ffmpeg") and shutil.which("ffprobe") else ".gif"


def animate(source: Path, out: Path | None, colour: str, driver: Driver, fps: int = 20,
            progress: bool = True, timeout: float = 3600.0) -> Path:
    """Write the film of `source` and return its path (out, with the suffix the writer gives)."""
    source = Path(source)
    if colour not in COLOURS:
        raise HarnessInputError(f"--colour must be one of {', '.join(COLOURS)}, got {colour!r}")
    if fps < 1:
        raise HarnessInputError(f"--fps must be >= 1, got {fps}")
    path = film_path(source, out)
    check_output_file(path, "--out")
    if source.suffix == ".toml":
        frames, result = _run_scene(source, driver, timeout)
    elif source.suffix == ".npy":
        if colour == "pressure":
            raise HarnessInputError(f"{source}: --colour pressure needs a scene (a frames file has no c0 or k)")
        frames, result = load_particles(source), None
        if frames.ndim != 2:
            raise ParticleFileError(f"{source}: a frames file has shape (frames, n), got {frames.shape}")
    else:
        raise HarnessInputError(f"{source}: expected a scene (.toml) or a frames file (.npy)")
    _check_frames(frames, source)
    scheme = driver.flags.scheme(str(result["scheme"])) if result is not None else None
    values = _colour_values(frames, colour, result, scheme)
    _check_finite(values, f"a {colour} of", source)
    _write_film(frames, values, colour, path, fps, progress)
    return path


def _run_scene(path: Path, driver: Driver, timeout: float) -> tuple[np.ndarray, dict[str, Any]]:
    scene = load_scene(path, driver.flags)
    with tempfile.TemporaryDirectory(prefix="sphbench-animate-") as folder:
        work = Path(folder)
        initial = driver.initial_state(scene, work, timeout)
        frames_path = work / "frames.npy"
        result = driver.run(driver.command(scene, driver.registry.setup.name, initial, frames=frames_path), timeout)
        return load_particles(frames_path), result


def film_path(source: Path, out: Path | None) -> Path:
    """Where the film goes: --out with the writer's suffix, or, where --out is a folder (`.`
    and `/` included) or not given (the working folder: never beside the scene), the source's
    name in it."""
    if out is None:
        path = Path.cwd() / source.name
    elif Path(out).is_dir():
        path = Path(out) / source.name
    else:
        path = Path(out)
    return path.with_suffix(film_suffix())


def _check_finite(values: np.ndarray, what: str, source: Path) -> None:
    """HarnessInputError naming the first frame and particle whose value is not finite."""
    bad = ~np.isfinite(values)
    if bad.any():
        frame, particle = (int(index) for index in np.argwhere(bad)[0])
        raise HarnessInputError(f"{source}: frame {frame}, particle {particle} has {what} "
                                f"{values[frame, particle]}: a film needs finite positions and colours")


def _check_frames(frames: np.ndarray, source: Path) -> None:
    """HarnessInputError unless there is something to draw: a frame, a particle, and finite
    positions (a frames file's are the driver's own, but a file may come from anywhere)."""
    if frames.shape[0] == 0 or frames.shape[1] == 0:
        raise HarnessInputError(f"{source}: {frames.shape[0]} frames of {frames.shape[1]} particles: nothing to draw")
    for field in ("x", "y"):
        _check_finite(frames[field], f"{field} =", source)


def check_film(path: Path, frames: int, name: Path | None = None) -> None:
    """WriteError unless `path` is a film that plays with `frames` frames: ffprobe's count of an
    MP4's video frames (which needs the index a full disk cuts off), Pillow's re-read of a GIF.
    The message names `name` (the film's final path), or `path`."""
    shown = name or path
    if path.suffix == ".gif":
        from PIL import Image  # matplotlib's own dependency, which wrote the GIF

        try:
            with Image.open(path) as image:
                count = getattr(image, "n_frames", 1)
        except (OSError, ValueError) as exc:
            raise WriteError(f"cannot write {shown}: the GIF written does not read back ({exc})") from exc
    else:
        probe = subprocess.run(["ffprobe", "-v", "error", "-count_packets", "-select_streams", "v:0",
                                "-show_entries", "stream=nb_read_packets", "-of", "json", str(path)],
                               capture_output=True, text=True, check=False)
        streams = json.loads(probe.stdout or "{}").get("streams") if probe.returncode == 0 else None
        if not streams:
            reason = probe.stderr.strip().splitlines()[-1].replace(f"{path}: ", "") if probe.stderr.strip() \
                else "no video stream"
            raise WriteError(f"cannot write {shown}: the film written does not play (ffprobe: {reason})")
        count = int(streams[0].get("nb_read_packets", 0))
    if count != frames:
        raise WriteError(f"cannot write {shown}: the film written holds {count} of its {frames} frames")


@contextmanager
def _writer_messages() -> Iterator[list[str]]:
    """What matplotlib's movie writer logs (ffmpeg's stderr when it fails), kept for the one
    error line instead of printed."""
    messages: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    logger = logging.getLogger("matplotlib.animation")
    handler, propagate = Keep(), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def _last_reason(messages: list[str]) -> str:
    """The line of ffmpeg's stderr that says why: the one naming an error, else the last."""
    lines = [line.strip() for message in messages for line in message.splitlines()
             if line.strip() and not line.startswith("MovieWriter")]
    for line in lines:
        if "No space left" in line or "error" in line.lower():
            return line
    return lines[-1] if lines else ""


def _colour_values(frames: np.ndarray, colour: str, result: dict[str, Any] | None,
                   scheme: Scheme | None) -> np.ndarray:
    """Speed, or the pressure of the run's scheme: Tait's where its row says so, the pressure
    its files hold where its pressure is a field of its own (file_pressure), else the
    reference's k (rho - rho0) (Bindel's equation of state)."""
    if colour == "speed":
        return np.hypot(frames["vx"].astype(np.float64), frames["vy"].astype(np.float64))
    assert result is not None and scheme is not None
    rho = frames["rho"].astype(np.float64)
    if scheme.tait or scheme.pressure_from_density:
        return file_pressure(rho, result["rho0"], result["c0"], scheme.tait)
    return result["k"] * (rho - result["rho0"])


def _write_film(frames: np.ndarray, values: np.ndarray, colour: str, path: Path, fps: int, progress: bool) -> None:
    # matplotlib when a film is drawn, not at every command's start-up (harness/report/plot.py).
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.0, 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    x, y = frames["x"].astype(np.float64), frames["y"].astype(np.float64)
    low, high = np.nanpercentile(values, [1, 99])
    scatter = axes.scatter(x[0], y[0], c=values[0], s=4, cmap="viridis", vmin=low, vmax=max(high, low + 1e-12))
    figure.colorbar(scatter, ax=axes, label=colour)
    margin = 0.02 * max(np.ptp(x), np.ptp(y), 1e-9)
    axes.set_xlim(x.min() - margin, x.max() + margin)
    axes.set_ylim(y.min() - margin, y.max() + margin)
    axes.set_aspect("equal")
    title = axes.set_title("frame 0")

    def draw(index: int) -> tuple[Any, ...]:
        scatter.set_offsets(np.column_stack([x[index], y[index]]))
        scatter.set_array(values[index])
        title.set_text(f"frame {index} of {len(frames) - 1}")
        return scatter, title

    film = FuncAnimation(figure, draw, frames=len(frames), blit=False)
    writer = FFMpegWriter(fps=fps) if path.suffix == ".mp4" else PillowWriter(fps=fps)
    with tqdm(total=len(frames), desc=f"animate {path.name}", unit="frame", file=sys.stderr,
              disable=not progress) as bar:
        def save(tmp: Path) -> None:
            # The writers pick the container from the name: write to one with the right suffix.
            named = tmp.with_name(tmp.name + path.suffix)
            try:
                try:
                    with _writer_messages() as messages:
                        film.save(str(named), writer=writer, progress_callback=lambda done, total: bar.update(1))
                except subprocess.CalledProcessError as exc:
                    reason = _last_reason(messages)
                    raise WriteError(f"cannot write {path}: ffmpeg failed (exit {exc.returncode})"
                                     + (f": {reason}" if reason else "")) from exc
                check_film(named, len(frames), path)
                named.replace(tmp)
            finally:
                named.unlink(missing_ok=True)

        write_atomically(path, save)
