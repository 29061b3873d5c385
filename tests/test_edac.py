"""The EDAC scheme with the transport velocity (variants/schemes/edac/, docs/physics.md) on every
registered variant (`variant` and `linear_variant` are parametrised over the driver's registry
in conftest.py): against the double naive oracle after one evaluation and along trajectories,
periodic boxes and the transport velocity included, and against the physics: momentum, and the
Taylor-Green vortex it exists for.

Every tolerance was measured on this code and is stated with its margin; docs/testing.md
gathers the numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.analysis.cases import case_named
from harness.analysis.compare import force_errors, max_position_error
from harness.driver import openmp_environment
from harness.particles import load_particles, momentum, particle_dtype
from harness.scene import load_scene, with_params

REPO = Path(__file__).resolve().parents[1]
EDAC = ["--scheme", "edac"]
# Every term of its pair loop: the pressure with its equation and damping, the laminar viscosity
# and the transport velocity.
ALL_TERMS = ["--effects", "pressure,pressure_evolution,pressure_damping,laminar_viscosity,transport_velocity",
             "--nu", "0.01", "--pb", "100", "--c0", "10", "--rho0", "1"]
SIDE = 1.0


def _save(path: Path, particles: np.ndarray) -> Path:
    np.save(path, particles)
    return path


def vortex_state(tmp_path: Path, nx: int, precision: str = "float") -> Path:
    """The Taylor-Green vortex of the unit box on nx x nx cell centres, with its pressure written
    as the density edac reads it from (p = c0^2 (rho - rho0), c0 = 10) and a perturbation of
    the lattice (1% of dx) that the transport velocity then works on."""
    centres = (np.arange(nx) + 0.5) / nx
    x, y = np.meshgrid(centres, centres)
    rng = np.random.default_rng(3)
    p = np.zeros(nx * nx, dtype=particle_dtype(precision))
    p["id"] = np.arange(nx * nx)
    p["x"] = x.ravel() + 0.01 / nx * rng.standard_normal(nx * nx)
    p["y"] = y.ravel() + 0.01 / nx * rng.standard_normal(nx * nx)
    px, py = 2 * np.pi * p["x"].astype(float), 2 * np.pi * p["y"].astype(float)
    p["vx"], p["vy"] = -np.cos(px) * np.sin(py), np.sin(px) * np.cos(py)
    p["rho"] = 1 - (np.cos(2 * px) + np.cos(2 * py)) / 4 / 100
    return _save(tmp_path / f"vortex-{nx}.npy", p)


def moving_blob(tmp_path: Path) -> Path:
    """A free disc (no gravity, no walls) at rest density with a rough velocity field of zero
    total momentum."""
    rng = np.random.default_rng(1)
    r, theta = np.sqrt(rng.uniform(0, 0.04, 400)), rng.uniform(0, 2 * np.pi, 400)
    p = np.zeros(400, dtype=particle_dtype("float"))
    p["id"] = np.arange(400)
    p["x"], p["y"] = 0.5 + r * np.cos(theta), 0.5 + r * np.sin(theta)
    p["vx"] = np.sin(7 * p["y"]) + 0.3 * rng.standard_normal(400)
    p["vy"] = np.cos(5 * p["x"]) + 0.3 * rng.standard_normal(400)
    p["vx"] -= p["vx"].mean()
    p["vy"] -= p["vy"].mean()
    p["rho"] = 1.0
    return _save(tmp_path / "blob.npy", p)


# One force evaluation, float variant vs the double naive oracle, within the shared tolerances
# (harness/tolerances.py): the dam break under edac's "all" (gravity, the pressure with its
# equation and damping, the generalized walls) from its hydrostatic start, and the perturbed
# vortex in its periodic box with every pair term on, and again with the average pressure.
# Measured over every variant: rho within 1e-6, a within 9.3e-7 of max |a|, dp/dt within 9.2e-6
# of max |dp/dt| (double: 1.3e-14).
def one_evaluation_cases(tmp_path: Path) -> dict[str, list[str]]:
    vortex = [*EDAC, "--in", str(vortex_state(tmp_path, 20)), "--periodic", "x,y", "--h", str(4 / 20), *ALL_TERMS]
    return {
        "dam-break": [*EDAC],
        "vortex": vortex,
        "vortex-average-pressure": [*vortex, "--effects", f"{ALL_TERMS[1]},average_pressure"],
    }


@pytest.mark.parametrize("case", ["dam-break", "vortex", "vortex-average-pressure"])
def test_one_evaluation_matches_double_oracle(sph, tmp_path: Path, variant: str, oracle: str, case: str) -> None:
    args = one_evaluation_cases(tmp_path)[case]
    records = {}
    for name, which, precision in (("got", variant, "float"), ("oracle", oracle, "double")):
        path = tmp_path / f"{name}.npy"
        run = sph(*args, "--variant", which, "--steps", "1", "--forces-out", path, precision=precision)
        assert run.returncode == 0, run.stderr
        records[name] = np.load(path)
    assert np.max(np.abs(records["oracle"]["drho"])) > 0, "a case whose pressure moves"
    errors = force_errors(records["got"], records["oracle"])
    assert errors.within_tolerance, errors.failures


# 100 steps of the perturbed vortex with every pair term on, the transport velocity moving the
# particles, in the periodic box, on 2 threads: max position error against the double oracle,
# measured over every variant float 4.9e-7, double 2.4e-16 (with the average pressure 6.7e-7 and
# 3.4e-16, with the artificial stress 4.4e-7 and 3.5e-16). Allowed 5e-6 and 1e-13.
VORTEX_AGREEMENT = {"float": 5e-6, "double": 1e-13}


@pytest.mark.parametrize("extra", ["", ",average_pressure", ",artificial_stress"],
                         ids=["terms", "average-pressure", "artificial-stress"])
@pytest.mark.parametrize("precision", ["float", "double"])
def test_the_transported_vortex_follows_the_oracle(sph, tmp_path: Path, variant: str, oracle: str,
                                                   precision: str, extra: str) -> None:
    args = [*EDAC, "--in", vortex_state(tmp_path, 20), "--periodic", "x,y", "--h", str(4 / 20), *ALL_TERMS,
            "--effects", ALL_TERMS[1] + extra, "--dt", "1e-3", "--steps", "100"]
    got = sph(*args, "--variant", variant, "--threads", "2", "--out", tmp_path / "got.npy", precision=precision)
    expected = sph(*args, "--variant", oracle, "--out", tmp_path / "oracle.npy", precision="double")
    assert got.returncode == 0 and expected.returncode == 0, got.stderr + expected.stderr
    error = max_position_error(load_particles(tmp_path / "got.npy"), load_particles(tmp_path / "oracle.npy"),
                               periodic=("x", "y"))
    assert error < VORTEX_AGREEMENT[precision]


def test_the_transport_velocity_moves_the_particles(sph, tmp_path: Path) -> None:
    """With the transport velocity the perturbed lattice moves off the flow's own paths: the same
    run without it ends elsewhere, by far more than round-off."""
    finals = {}
    for name, effects in (("with", ALL_TERMS[1]), ("without", ALL_TERMS[1].replace(",transport_velocity", ""))):
        args = [*EDAC, "--in", vortex_state(tmp_path, 20), "--periodic", "x,y", "--h", str(4 / 20), *ALL_TERMS,
                "--effects", effects, "--dt", "1e-3", "--steps", "50", "--out", tmp_path / f"{name}.npy"]
        assert sph(*args, "--variant", "naive", precision="double").returncode == 0
        finals[name] = load_particles(tmp_path / f"{name}.npy")
    assert max_position_error(finals["with"], finals["without"], periodic=("x", "y")) > 1e-4


def test_the_average_pressure_follows_its_formula(sph, tmp_path: Path, oracle: str) -> None:
    """One evaluation of the perturbed vortex with and without the average pressure (Basa, Quinlan
    & Lastiwka 2009; docs/physics.md): the difference of the accelerations is
    pavg_i m sum_j S_ij F_ij x_ij, pavg_i the mean pressure within h of i, itself and the periodic
    images included, computed here from the positions and the double oracle's own densities."""
    nx, h = 20, 4 / 20
    state = vortex_state(tmp_path, nx, precision="double")
    records = {}
    for name, effects in (("without", ALL_TERMS[1]), ("with", f"{ALL_TERMS[1]},average_pressure")):
        path = tmp_path / f"{name}.npy"
        run = sph(*EDAC, "--in", state, "--periodic", "x,y", "--h", str(h), *ALL_TERMS, "--effects", effects,
                  "--variant", oracle, "--steps", "1", "--forces-out", path, precision="double")
        assert run.returncode == 0, run.stderr
        records[name] = np.sort(np.load(path), order="id")
    mass = run.result["mass"]
    particles = np.sort(load_particles(state), order="id")
    pressure = 10.0 ** 2 * (particles["rho"] - 1)
    x = np.stack([particles["x"], particles["y"]], axis=1)
    offset = x[:, None, :] - x[None, :, :]
    offset -= np.round(offset / SIDE) * SIDE
    r = np.hypot(offset[..., 0], offset[..., 1])
    near = r < h
    average = (near * pressure[None, :]).sum(axis=1) / near.sum(axis=1)
    l = h / 2
    gradient = np.where(near, -5 * 7 / (4 * np.pi * l ** 2) * (1 - r / h) ** 3 / l ** 2, 0)
    rho = records["without"]["rho"]
    volumes = 1 / rho[:, None] ** 2 + 1 / rho[None, :] ** 2
    lattice_error = mass * np.einsum("ij,ijk->ik", volumes * gradient, offset)
    expected = average[:, None] * lattice_error
    got = np.stack([records["with"][axis] - records["without"][axis] for axis in ("ax", "ay")], axis=1)
    assert np.max(np.abs(expected)) > 1e-3 * np.max(np.abs(records["without"]["ax"])), "a term that moves"
    assert np.max(np.abs(got - expected)) < 1e-9 * np.max(np.abs(expected))


def _pair_geometry(particles: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-image offsets x_i - x_j in the unit box, the within-h mask (self included) and
    F_ij of the Wendland C2 kernel, grad_i W_ij = F_ij x_ij (schemes/edac/pair.h)."""
    x = np.stack([particles["x"], particles["y"]], axis=1).astype(float)
    offset = x[:, None, :] - x[None, :, :]
    offset -= np.round(offset / SIDE) * SIDE
    r = np.hypot(offset[..., 0], offset[..., 1])
    near = r < h
    l = h / 2
    gradient = np.where(near, -5 * 7 / (4 * np.pi * l ** 2) * (1 - r / h) ** 3 / l ** 2, 0)
    return offset, near, gradient


def test_the_artificial_stress_follows_its_formula(sph, tmp_path: Path, oracle: str) -> None:
    """Adami, Hu & Adams's artificial stress (docs/physics.md): two double steps of the perturbed
    vortex with and without it. The first is the same in both (the lead v~ - v is 0 at the
    start); at the second the accelerations differ by
    m sum_j S_ij F_ij (A_i + A_j) x_ij / 2, A x = rho v (d . x), d the first step's
    background-pressure acceleration times dt, and so the final velocities by 1.5 dt times that
    (v = vh + a dt/2 after the kick vh += a dt). Computed here from the first step's state."""
    nx, h, dt = 20, 4 / 20, 1e-3
    state = vortex_state(tmp_path, nx, precision="double")
    common = [*EDAC, "--periodic", "x,y", "--h", str(h), *ALL_TERMS, "--variant", oracle, "--dt", str(dt)]
    stress = f"{ALL_TERMS[1]},artificial_stress"
    first = sph(*common, "--in", state, "--effects", stress, "--steps", "1", "--out", tmp_path / "one.npy",
                "--forces-out", tmp_path / "forces.npy", precision="double")
    assert first.returncode == 0, first.stderr
    finals = {}
    for name, effects in (("without", ALL_TERMS[1]), ("with", stress)):
        run = sph(*common, "--in", state, "--effects", effects, "--steps", "2", "--out", tmp_path / f"{name}.npy",
                  precision="double")
        assert run.returncode == 0, run.stderr
        finals[name] = np.sort(load_particles(tmp_path / f"{name}.npy"), order="id")
    mass, pb = first.result["mass"], first.result["pb"]
    start = np.sort(load_particles(state), order="id")
    offset, near, gradient = _pair_geometry(start, h)
    rho = np.sort(np.load(tmp_path / "forces.npy"), order="id")["rho"]
    volumes = 1 / rho[:, None] ** 2 + 1 / rho[None, :] ** 2
    lead = -pb * mass * np.einsum("ij,ijk->ik", volumes * gradient, offset) * dt
    one = np.sort(load_particles(tmp_path / "one.npy"), order="id")
    offset, near, gradient = _pair_geometry(one, h)
    rho = mass * np.where(near, 7 / (4 * np.pi * (h / 2) ** 2) * (1 - np.hypot(offset[..., 0], offset[..., 1]) / h)
                          ** 4 * (1 + 4 * np.hypot(offset[..., 0], offset[..., 1]) / h), 0).sum(axis=1)
    volumes = 1 / rho[:, None] ** 2 + 1 / rho[None, :] ** 2
    v = np.stack([one["vx"], one["vy"]], axis=1).astype(float)
    along = rho[:, None] * np.einsum("ik,ijk->ij", lead, offset)
    along_j = rho[None, :] * np.einsum("jk,ijk->ij", lead, offset)
    weight = 0.5 * mass * volumes * gradient
    expected = (np.einsum("ij,ij,ik->ik", weight, along, v) + np.einsum("ij,ij,jk->ik", weight, along_j, v))
    got = np.stack([finals["with"][axis] - finals["without"][axis] for axis in ("vx", "vy")], axis=1) / (1.5 * dt)
    assert np.max(np.abs(expected)) > 0
    assert np.max(np.abs(got - expected)) < 1e-6 * np.max(np.abs(expected))


# A free disc with a rough velocity field, 300 adaptive steps with every pair term on: every
# term is antisymmetric in the pair and the transport velocity moves positions only. Measured
# max |P(t) - P(0)| / sum m|v| over every variant: float 2.8e-8, double 6.4e-17. Allowed 1e-6
# and 1e-13.
MOMENTUM_TOLERANCE = {"float": 1e-6, "double": 1e-13}


@pytest.mark.parametrize("precision", ["float", "double"])
def test_a_free_blob_conserves_momentum(sph, tmp_path: Path, variant: str, precision: str) -> None:
    frames_path = tmp_path / "frames.npy"
    run = sph(*EDAC, "--in", moving_blob(tmp_path), *ALL_TERMS, "--pb", "10", "--h", "0.05", "--variant", variant,
              "--steps", "300", "-f", "50", "--frames", frames_path, precision=precision)
    assert run.returncode == 0, run.stderr
    frames = load_particles(frames_path)
    mass = run.result["mass"]
    drift = momentum(frames, mass) - momentum(frames[:1], mass)
    scale = np.max(mass * np.hypot(frames["vx"], frames["vy"]).sum(axis=1))
    assert np.max(np.abs(drift)) / scale < MOMENTUM_TOLERANCE[precision]


# The shipped vortex (scenes/taylor_green_edac.toml, its fill perturbed 0.05 dx) at nx = 50 on
# the accuracy study's refinement path (pb there the scene's 100), to t = 2, measured as the
# study does with verlet: tg_linf 0.0186, tg_l1 0.0117 (double 0.0191, 0.0119; wcsph's tg_linf
# at nx = 50 0.78, results/accuracy-vortex-20261225T030939Z). Allowed 0.03 and 0.03, the issue's
# target for l1: a vortex kept, at its amplitude.
VORTEX_LINF_BOUND, VORTEX_L1_BOUND = 0.03, 0.03


def test_the_vortex_keeps_its_amplitude(drivers, flag_table, tmp_path: Path) -> None:
    driver = drivers["float"]
    case = case_named("taylor_green")
    series = next(series for series in case.series if series.scene == "taylor_green_edac")
    scene = series.at(load_scene(REPO / "scenes/taylor_green_edac.toml", flag_table), 50)
    initial = driver.initial_state(scene, tmp_path)
    frames_path = tmp_path / "frames.npy"
    command = driver.command(scene, "verlet", initial, time=case.end(scene), frame_count=case.frames,
                             frames=frames_path)
    result = driver.run(command, 600, env=openmp_environment(1))
    errors = case.metrics(scene, {**result, "tait": flag_table.scheme(scene.scheme).tait},
                          load_particles(frames_path))
    assert errors["tg_linf"] < VORTEX_LINF_BOUND and errors["tg_l1"] < VORTEX_L1_BOUND, errors


@pytest.mark.parametrize("args, message", [
    (["--effects", "pressure,viscosity"], "sph: error: effect 'viscosity' is not defined by the edac scheme"),
    (["--effects", "pressure,transport_velocity", "--c0", "10"],
     "sph: error: the edac transport_velocity needs a background pressure --pb > 0"),
    (["--effects", "pressure,average_pressure"],
     "sph: error: effect average_pressure scales the transport velocity's background-pressure sum: "
     "it needs transport_velocity"),
    (["--effects", "pressure,artificial_stress"],
     "sph: error: effect artificial_stress is the transport velocity's lead v~ - v: it needs transport_velocity"),
])
def test_edac_refuses_what_it_cannot_run(sph, args: list[str], message: str) -> None:
    run = sph(*EDAC, *args, "--steps", "1")
    assert run.returncode == 1
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), run.stderr
