"""The particle record format, defined once for the whole harness (docs/design.md section 3).

A particle file is a NumPy .npy file of records `id <u4, x, y, vx, vy, rho`, the
floats being `<f4` (bin/sph) or `<f8` (bin/sph-double). A final-state file is
1-D of shape (n,); a frames file is 2-D of shape (frames, n). Records are always
in id order, ids 0..n-1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.errors import HarnessInputError
from harness.files import write_npy_atomically

FLOAT_TYPES = {"float": "<f4", "double": "<f8"}
FIELDS = ("x", "y", "vx", "vy", "rho")


class ParticleFileError(HarnessInputError):
    """A particle file that is missing, unreadable or not in our format."""


def particle_dtype(precision: str) -> np.dtype:
    """The record dtype for `precision` ("float" or "double")."""
    try:
        real = FLOAT_TYPES[precision]
    except KeyError:
        raise ValueError(f"unknown precision {precision!r}: expected 'float' or 'double'") from None
    return np.dtype([("id", "<u4")] + [(name, real) for name in FIELDS])


def precision_of(dtype: np.dtype) -> str:
    """Which precision a record dtype is; ValueError if it is not one of ours."""
    for precision in FLOAT_TYPES:
        if dtype == particle_dtype(precision):
            return precision
    raise ValueError(f"not a particle record dtype: {dtype}")


def load_particles(path: Path) -> np.ndarray:
    """Load a particle or frames file, checking dtype, shape and id order."""
    path = Path(path)
    try:
        particles = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ParticleFileError(f"{path}: cannot read particle file: {exc}") from exc
    try:
        precision_of(particles.dtype)
    except ValueError:
        raise ParticleFileError(
            f"{path}: wrong dtype {particles.dtype}; expected {particle_dtype('float')} "
            f"or {particle_dtype('double')}"
        ) from None
    if particles.ndim not in (1, 2):
        raise ParticleFileError(f"{path}: expected shape (n,) or (frames, n), got {particles.shape}")
    expected_ids = np.arange(particles.shape[-1], dtype=np.uint32)
    if not np.all(particles["id"] == expected_ids):
        raise ParticleFileError(f"{path}: records are not in id order 0..n-1")
    return particles


def save_particles(path: Path, particles: np.ndarray) -> None:
    """Save particles atomically after checking they are in our format."""
    precision_of(particles.dtype)
    write_npy_atomically(Path(path), particles)


def kinetic_energy(particles: np.ndarray, mass: float) -> np.ndarray | float:
    """Sum of m |v|^2 / 2 over the last axis: a float per state, an array per frames file."""
    vx = particles["vx"].astype(np.float64)
    vy = particles["vy"].astype(np.float64)
    return 0.5 * mass * np.sum(vx * vx + vy * vy, axis=-1)


def potential_energy(particles: np.ndarray, mass: float, g: float) -> np.ndarray | float:
    """Sum of m g y over the last axis (gravitational energy, floor y = 0)."""
    return mass * g * np.sum(particles["y"].astype(np.float64), axis=-1)


def momentum(particles: np.ndarray, mass: float) -> np.ndarray:
    """Total momentum [px, py] per state (last axis of the result is 2)."""
    vx = np.sum(particles["vx"].astype(np.float64), axis=-1)
    vy = np.sum(particles["vy"].astype(np.float64), axis=-1)
    return mass * np.stack([vx, vy], axis=-1)
