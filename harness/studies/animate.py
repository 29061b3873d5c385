"""`sphbench animate SCENE.toml|FRAMES.npy`: a film of a run.

A scene is run first (its own run length, the setup variant, its frames in a
temporary folder); a frames file (shape (frames, n), harness/particles.py) is
drawn as it is. Particles are coloured by speed, or by pressure (a scene
only: the equation of state needs the run's c0, or k). The film is an MP4
through ffmpeg where ffmpeg is installed (`make accuracy` tries to install
it), else a GIF through Pillow; either is written to a temporary name and
renamed into place, with a progress bar over the frames.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from tqdm import tqdm

from harness.analysis.accuracy import tait_pressure
from harness.driver import Driver
from harness.errors import HarnessInputError
from harness.files import write_atomically
from harness.particles import ParticleFileError, load_particles
from harness.scene import load_scene

COLOURS = ("speed", "pressure")


def film_suffix() -> str:
    """.mp4 where ffmpeg can write it, else .gif."""
    return ".mp4" if shutil.which("ffmpeg") else ".gif"


def animate(source: Path, out: Path | None, colour: str, driver: Driver, fps: int = 20,
            progress: bool = True, timeout: float = 3600.0) -> Path:
    """Write the film of `source` and return its path (out, with the suffix the writer gives)."""
    source = Path(source)
    if colour not in COLOURS:
        raise HarnessInputError(f"--colour must be one of {', '.join(COLOURS)}, got {colour!r}")
    if fps < 1:
        raise HarnessInputError(f"--fps must be >= 1, got {fps}")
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
    # Into the working folder unless --out says where: never beside the scene.
    path = Path(out) if out is not None else Path.cwd() / source.name
    path = path.with_suffix(film_suffix())
    tait = result is not None and driver.flags.scheme(str(result["scheme"])).tait
    values = _colour_values(frames, colour, result, tait)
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


def _colour_values(frames: np.ndarray, colour: str, result: dict[str, Any] | None, tait: bool) -> np.ndarray:
    """Speed, or the pressure of the run's scheme: Tait's where its row says so, else the
    reference's k (rho - rho0) (Bindel's equation of state)."""
    if colour == "speed":
        return np.hypot(frames["vx"].astype(np.float64), frames["vy"].astype(np.float64))
    assert result is not None
    rho = frames["rho"].astype(np.float64)
    if tait:
        return tait_pressure(rho, result["rho0"], result["c0"])
    return result["k"] * (rho - result["rho0"])


def _write_film(frames: np.ndarray, values: np.ndarray, colour: str, path: Path, fps: int, progress: bool) -> None:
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
                film.save(str(named), writer=writer, progress_callback=lambda done, total: bar.update(1))
                named.replace(tmp)
            finally:
                named.unlink(missing_ok=True)

        write_atomically(path, save)
