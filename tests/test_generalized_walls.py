"""The generalized walls (Adami, Hu & Adams 2012; variants/core/generalized_walls.h): every
variant, both builds, against the double oracle over a dam break's first 400 steps and one
force evaluation mid-flight; the wall pressure's defining property, a wall that continues a
uniform fluid exerts no force; and the input rule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.analysis.compare import force_errors, max_position_error
from harness.particles import load_particles, particle_dtype

DAM_BREAK = ["--scheme", "wcsph", "--effects",
             "gravity,pressure,viscosity,density_diffusion,boundary_particles,generalized_walls"]
# 400 adaptive steps of the dam break, float variant (two threads where parallel) vs the double
# oracle: measured 5.9e-7 to 7.3e-7 over every variant. Allowed 5e-6.
TRAJECTORY_TOLERANCE = 5e-6


def save(path: Path, particles: np.ndarray) -> Path:
    with open(path, "wb") as stream:
        np.save(stream, particles)
    return path


@pytest.fixture(scope="module")
def mid_flight(tmp_path_factory, sph) -> Path:
    """The dam break after 300 steps with the generalized walls: fluid pressed on the floor and
    the back wall, moving."""
    path = tmp_path_factory.mktemp("walls") / "mid_flight.npy"
    run = sph(*DAM_BREAK, "--steps", "300", "--out", path, precision="double")
    assert run.returncode == 0, run.stderr
    return path


@pytest.mark.parametrize("precision", ["float", "double"])
def test_one_evaluation_mid_flight_matches_the_oracle(sph, tmp_path: Path, mid_flight: Path, variant: str,
                                                      oracle: str, precision: str) -> None:
    records = {}
    for name, which, build in (("got", variant, precision), ("oracle", oracle, "double")):
        path = tmp_path / f"{name}.npy"
        run = sph(*DAM_BREAK, "--in", mid_flight, "--variant", which, "--steps", "1", "--forces-out", path,
                  "--threads", "2", precision=build)
        assert run.returncode == 0, run.stderr
        records[name] = np.load(path)
    assert force_errors(records["got"], records["oracle"], accel_floor=9.8).within_tolerance


def test_a_dam_break_follows_the_oracle(sph, tmp_path: Path, variant: str, oracle: str) -> None:
    paths = {name: tmp_path / f"{name}.npy" for name in ("got", "oracle")}
    args = [*DAM_BREAK, "--steps", "400"]
    assert sph(*args, "--variant", variant, "--threads", "2", "--out", paths["got"]).returncode == 0
    assert sph(*args, "--variant", oracle, "--out", paths["oracle"], precision="double").returncode == 0
    error = max_position_error(load_particles(paths["got"]), load_particles(paths["oracle"]))
    assert error < TRAJECTORY_TOLERANCE


@pytest.mark.parametrize("precision", ["float", "double"])
def test_a_wall_continuing_a_uniform_fluid_exerts_no_force(sph, tmp_path: Path, precision: str) -> None:
    """The box filled with fluid at rest at a uniform 1% above rho0, no gravity: the wall
    particles continue the fluid's lattice, so with each taking the fluid's pressure (eq. 27
    with no body force) every fluid particle's neighbourhood is uniform and its acceleration
    vanishes, while the dynamic boundary particles, still at rho0, push the fluid's edge out."""
    cells = 20
    centres = (np.arange(cells) + 0.5) / cells
    x, y = np.meshgrid(centres, centres)
    p = np.zeros(cells * cells, dtype=particle_dtype(precision))
    p["id"] = np.arange(cells * cells)
    p["x"], p["y"], p["rho"] = x.ravel(), y.ravel(), 1.01
    state = save(tmp_path / "box.npy", p)
    largest = {}
    for walls in ("boundary_particles", "boundary_particles,generalized_walls"):
        forces = tmp_path / "forces.npy"
        run = sph("--in", state, "--scheme", "wcsph", "--h", str(2.6 / cells), "--rho0", "1", "--c0", "10",
                  "--effects", f"pressure,{walls}", "--steps", "1", "--dt", "1e-5", "--forces-out", forces,
                  precision=precision)
        assert run.returncode == 0, run.stderr
        record = np.load(forces)
        largest[walls] = float(np.max(np.hypot(record["ax"], record["ay"])))
    assert largest["boundary_particles"] > 1
    assert largest["boundary_particles,generalized_walls"] < 1e-3 * largest["boundary_particles"]


def test_generalized_walls_need_boundary_particles(sph) -> None:
    run = sph("--scheme", "wcsph", "--effects", "gravity,pressure,generalized_walls", "--steps", "1")
    assert run.returncode == 1
    assert run.stderr.strip() == ("sph: error: effect generalized_walls sets the boundary particles' pressure: "
                                  "it needs boundary_particles")
