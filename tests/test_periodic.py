"""Periodic boxes (issue 23; variants/core/periodic.h): every variant, in both builds, against
an independent minimum-image sum in numpy and against the double oracle over a run whose
particles cross the seams, with particles on the seams, and h near half the box."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.analysis.compare import max_position_error
from harness.particles import load_particles, particle_dtype
from harness.scene import UNIT_BOX

SIDE = UNIT_BOX[1] - UNIT_BOX[0]
PRECISIONS = ("float", "double")
# Relative error of a density or force against the numpy sum, from the same particles:
# measured 4.6e-7 (float) and 2.0e-15 (double) over every variant. Allowed 1e-5 and 1e-12.
AGREEMENT = {"float": 1e-5, "double": 1e-12}
# 300 steps of a flow across both seams, against the double oracle: measured 1.7e-5 (float),
# 2.0e-14 (double); allowed 1e-4 and 1e-10.
RUN_AGREEMENT = {"float": 1e-4, "double": 1e-10}


def save(path: Path, particles: np.ndarray) -> Path:
    with open(path, "wb") as stream:
        np.save(stream, particles)
    return path


def separations(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x_i - x_j and y_i - y_j by the minimum image, the definition the images must reproduce."""
    dx, dy = x[:, None] - x[None, :], y[:, None] - y[None, :]
    return dx - SIDE * np.round(dx / SIDE), dy - SIDE * np.round(dy / SIDE)


def cloud(n: int, seed: int, precision: str, rho: float) -> np.ndarray:
    """Random particles in the box, the first ones on its sides and corners."""
    rng = np.random.default_rng(seed)
    p = np.zeros(n, dtype=particle_dtype(precision))
    p["id"] = np.arange(n)
    p["x"], p["y"] = rng.random(n), rng.random(n)
    p["x"][:5] = [0.0, 1 - 1e-7, 0.5, 0.0, 1e-9]
    p["y"][:5] = [0.0, 0.5, 1 - 1e-7, 1 - 1e-3, 0.0]
    p["vx"], p["vy"] = rng.normal(size=n), rng.normal(size=n)
    p["rho"] = rho * (1 + 0.01 * rng.random(n))
    return p


def in_id_order(path: Path) -> np.ndarray:
    data = np.load(path)
    return data[np.argsort(data["id"])]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("h", [0.12, 0.49])
def test_reference_density_is_the_minimum_image_sum(sph, tmp_path: Path, variant: str, precision: str,
                                                    h: float) -> None:
    """rho_i = sum_j 4m/(pi h^8) (h^2 - r_ij^2)^3 over the minimum images, self included; at
    h = 0.49 the band is wider than half the box, so particles have images on both sides."""
    p = cloud(300, 1, precision, 1000.0)
    state = save(tmp_path / "in.npy", p)
    run = sph("--in", state, "--periodic", "x,y", "--h", h, "--mass", "1", "--init-only",
              "--effects", "pressure,viscosity", "--variant", variant, "--out", tmp_path / "out.npy",
              precision=precision)
    assert run.returncode == 0, run.stderr
    dx, dy = separations(p["x"].astype(float), p["y"].astype(float))
    r2 = dx * dx + dy * dy
    expected = (4 / (np.pi * h**8) * np.where(r2 < h * h, (h * h - r2) ** 3, 0)).sum(axis=1)
    got = in_id_order(tmp_path / "out.npy")["rho"]
    assert np.max(np.abs(got - expected) / expected) < AGREEMENT[precision]


@pytest.mark.parametrize("precision", PRECISIONS)
def test_reference_forces_are_the_minimum_image_sums(sph, tmp_path: Path, variant: str, precision: str) -> None:
    """The reference accelerations (docs/design.md section 2) from the summed densities, both over
    the minimum images: the variants that keep the density pass's sums in arrays of their own
    (gather, verlet, cluster) read the images' own sums, so these must be whole too."""
    h, k, mu, rho0 = 0.12, 1000.0, 0.1, 1000.0
    p = cloud(300, 3, precision, rho0)
    state = save(tmp_path / "in.npy", p)
    run = sph("--in", state, "--periodic", "x,y", "--h", h, "--mass", "1", "--steps", "1", "--dt", "1e-7",
              "--effects", "pressure,viscosity", "--variant", variant, "--forces-out", tmp_path / "forces.npy",
              precision=precision)
    assert run.returncode == 0, run.stderr
    x, y, vx, vy = (p[key].astype(float) for key in ("x", "y", "vx", "vy"))
    dx, dy = separations(x, y)
    r2 = dx * dx + dy * dy
    close = (r2 < h * h) & ~np.eye(len(p), dtype=bool)
    rho = 4 / (np.pi * h**2) + (4 / (np.pi * h**8) * np.where(close, (h * h - r2) ** 3, 0)).sum(axis=1)
    q = np.sqrt(r2) / h
    u = np.where(close, 1 - q, 0)
    w0 = u / (np.pi * h**4 * rho[:, None] * rho[None, :])
    # A pair closer than 1e-6 h drops its pressure term (SPH_COINCIDENT_Q): particles 0 and 4.
    apart = close & (r2 > (1e-6 * h) ** 2)
    wp = np.where(apart, w0 * 15 * k * (rho[:, None] + rho[None, :] - 2 * rho0) * u / np.where(apart, q, 1), 0)
    wv = w0 * -40 * mu
    ax = (wp * dx + wv * (vx[:, None] - vx[None, :])).sum(axis=1)
    ay = (wp * dy + wv * (vy[:, None] - vy[None, :])).sum(axis=1)
    got = in_id_order(tmp_path / "forces.npy")
    assert np.max(np.abs(got["rho"] - rho) / rho) < AGREEMENT[precision]
    assert np.max(np.hypot(got["ax"] - ax, got["ay"] - ay)) / np.max(np.hypot(ax, ay)) < 10 * AGREEMENT[precision]


@pytest.mark.parametrize("precision", PRECISIONS)
def test_wcsph_forces_are_the_minimum_image_sums(sph, tmp_path: Path, variant: str, precision: str) -> None:
    """The wcsph pair terms (docs/design.md section 2b) over the minimum images: continuity and
    density diffusion in drho/dt, pressure, artificial and laminar viscosity in a."""
    h, c0, rho0, alpha, delta, m, nu = 0.15, 10.0, 1.0, 0.1, 0.1, 0.003, 0.05
    p = cloud(300, 2, precision, rho0)
    state = save(tmp_path / "in.npy", p)
    run = sph("--in", state, "--scheme", "wcsph", "--periodic", "x,y", "--h", h, "--c0", c0, "--rho0", rho0,
              "--alpha", alpha, "--delta", delta, "--nu", nu, "--mass", m, "--steps", "1", "--dt", "1e-5",
              "--effects", "pressure,viscosity,density_diffusion,laminar_viscosity", "--variant", variant,
              "--forces-out", tmp_path / "forces.npy", precision=precision)
    assert run.returncode == 0, run.stderr
    x, y, vx, vy, rho = (p[key].astype(float) for key in ("x", "y", "vx", "vy", "rho"))
    dx, dy = separations(x, y)
    r2 = dx * dx + dy * dy
    close = (r2 < h * h) & ~np.eye(len(p), dtype=bool)
    l = h / 2
    F = np.where(close, -5 * 7 / (4 * np.pi * l**2) / l**2 * (1 - np.sqrt(r2) / h) ** 3, 0)
    eta2 = 0.01 * l * l
    vx_ij, vy_ij = vx[:, None] - vx[None, :], vy[:, None] - vy[None, :]
    v_dot_x = vx_ij * dx + vy_ij * dy
    drho = (m * v_dot_x * F).sum(1) + (
        2 * delta * l * c0 * m / rho[None, :] * (rho[:, None] - rho[None, :]) * F * r2 / (r2 + eta2)).sum(1)
    pressure_term = c0 * c0 * rho0 / 7 * ((rho / rho0) ** 7 - 1) / rho**2
    mu = l * v_dot_x / (r2 + eta2)
    viscous = np.where(v_dot_x < 0, -2 * alpha * c0 * mu / (rho[:, None] + rho[None, :]), 0)
    scalar = pressure_term[:, None] + pressure_term[None, :] + viscous
    laminar = 4 * nu * m * F * r2 / ((rho[:, None] + rho[None, :]) * (r2 + eta2))
    ax = (-m * scalar * F * dx + laminar * vx_ij).sum(1)
    ay = (-m * scalar * F * dy + laminar * vy_ij).sum(1)
    got = in_id_order(tmp_path / "forces.npy")
    assert np.max(np.hypot(got["ax"] - ax, got["ay"] - ay)) / np.max(np.hypot(ax, ay)) < AGREEMENT[precision]
    assert np.max(np.abs(got["drho"] - drho)) / np.max(np.abs(drho)) < AGREEMENT[precision]


def drifting_lattice(tmp_path: Path) -> tuple[Path, list[str]]:
    """A 20 x 20 lattice drifting diagonally with a shear, so that over 300 steps every
    particle crosses a seam (the largest move is 0.77 of the box) and the images are rebuilt."""
    nx = 20
    centres = (np.arange(nx) + 0.5) / nx
    x, y = np.meshgrid(centres, centres)
    p = np.zeros(nx * nx, dtype=particle_dtype("float"))
    p["id"] = np.arange(nx * nx)
    p["x"], p["y"] = x.ravel(), y.ravel()
    p["vx"] = 1 + 0.3 * np.sin(2 * np.pi * p["y"])
    p["vy"] = 0.5 + 0.3 * np.cos(2 * np.pi * p["x"])
    p["rho"] = 1.0
    args = ["--scheme", "wcsph", "--periodic", "x,y", "--h", str(2.6 / nx), "--c0", "10", "--rho0", "1",
            "--effects", "pressure,viscosity,density_diffusion", "--dt", "2e-3", "--steps", "300"]
    return save(tmp_path / "lattice.npy", p), args


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_flow_across_the_seams_follows_the_oracle(sph, tmp_path: Path, variant: str, oracle: str,
                                                    precision: str) -> None:
    state, args = drifting_lattice(tmp_path)
    threads = ["--threads", "2"]
    got = sph("--in", state, *args, *threads, "--variant", variant, "--out", tmp_path / "got.npy",
              precision=precision)
    expected = sph("--in", state, *args, "--variant", oracle, "--out", tmp_path / "oracle.npy",
                   precision="double")
    assert got.returncode == 0 and expected.returncode == 0, got.stderr + expected.stderr
    start, final = load_particles(state), load_particles(tmp_path / "oracle.npy")
    assert np.max(np.abs(final["x"] - start["x"])) > 0.5, "the flow must carry particles across a seam"
    mine = load_particles(tmp_path / "got.npy")
    for particles in (mine, final):
        assert particles["x"].min() >= 0 and particles["x"].max() < SIDE, "written positions wrap"
    assert max_position_error(mine, final, periodic=("x", "y")) < RUN_AGREEMENT[precision]


def test_lists_survive_the_images_between_builds(sph, skin_variant: str) -> None:
    """A lattice at rest fills the periodic box: the images never need choosing again, and a
    variant with skin lists builds them once, though it sorts the images among the particles
    (they go back to the same places each evaluation)."""
    run = sph("--periodic", "x,y", "--scheme", "wcsph", "--c0", "10", "--effects", "pressure", "--box", "0,0,1,1",
              "--steps", "50", "--variant", skin_variant)
    assert run.returncode == 0, run.stderr
    assert run.result["list_builds"] == 1


def test_a_particle_on_the_far_side_wraps_to_the_near_one(sph, tmp_path: Path) -> None:
    """x = 1 exactly is the seam: it is written as 0, and it meets the particles at x = 0.98 and
    x = 0.02 alike, while those two, 0.04 apart across the seam, stay beyond h = 0.03."""
    p = np.zeros(3, dtype=particle_dtype("double"))
    p["id"] = np.arange(3)
    p["x"], p["y"] = [1.0, 0.98, 0.02], [0.5, 0.5, 0.5]
    p["rho"] = 1000
    h = 0.03
    run = sph("--in", save(tmp_path / "seam.npy", p), "--periodic", "x", "--h", h, "--mass", "1",
              "--init-only", "--effects", "pressure", "--out", tmp_path / "out.npy", precision="double")
    assert run.returncode == 0, run.stderr
    out = in_id_order(tmp_path / "out.npy")
    assert out["x"][0] == 0.0
    self_term, pair = 4 / (np.pi * h**2), 4 / (np.pi * h**8) * (h * h - 0.02**2) ** 3
    assert out["rho"][0] == pytest.approx(self_term + 2 * pair, rel=1e-12)
    assert out["rho"][1] == pytest.approx(self_term + pair, rel=1e-12)


@pytest.mark.parametrize("args, message", [
    (["--h", "0.45", "--skin", "1.3"], "h (1 + skin) = 0.45 (1 + 1.3) is not below the periodic side 1"),
    (["--periodic", "y", "--scheme", "wcsph", "--c0", "10", "--effects", "gravity,pressure"],
     "--periodic y with effect gravity"),
    (["--box", "0,0,1.5,0.5"], "fluid region 1 reaches past the periodic x sides [0, 1]")])
def test_a_periodic_box_refuses_what_it_cannot_simulate(sph, args: list[str], message: str) -> None:
    run = sph("--periodic", "x", "--effects", "pressure", *args, "--steps", "1")
    assert run.returncode == 1
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], run.stderr


@pytest.mark.parametrize("h", ["0.5", "0.7"])
def test_h_at_half_the_box_is_refused(sph, h: str) -> None:
    run = sph("--periodic", "y", "--h", h, "--steps", "1")
    assert run.returncode == 1
    assert run.stderr.strip().splitlines() == [
        f"sph: error: h = {h} is not below half the periodic side (1 / 2): a particle would meet a "
        "neighbour and its image, or its own image"]


@pytest.mark.parametrize("args, effect", [(["--effects", "walls,pressure"], "walls"),
                                          (["--scheme", "wcsph", "--c0", "10", "--effects",
                                            "pressure,boundary_particles"], "boundary_particles")])
def test_a_periodic_box_takes_no_walls(sph, args: list[str], effect: str) -> None:
    run = sph("--periodic", "x", *args, "--steps", "1")
    assert run.returncode == 1
    assert f"--periodic x with effect {effect}" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("scheme", ["reference", "wcsph", "edac"])
def test_all_effects_in_a_periodic_box_leave_out_the_walls(sph, scheme: str) -> None:
    run = sph("--scheme", scheme, "--c0", "10", "--periodic", "x", "--steps", "1")
    assert run.returncode == 0, run.stderr
    assert run.result["periodic"] == ["x"]
    assert not {"walls", "boundary_particles", "generalized_walls"} & set(run.result["effects"])


def test_an_unknown_axis_is_refused(sph) -> None:
    run = sph("--periodic", "z", "--steps", "1")
    assert run.returncode == 1
    assert run.stderr.strip() == "sph: error: --periodic expects x, y, x,y or none, got 'z'"
