"""The reference physics, checked on every registered variant (the `variant`
argument is parametrised over the driver's registry in conftest.py).

Every tolerance below was measured on this code and is stated with its margin;
docs/testing.md gathers the numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.analysis.compare import force_errors
from harness.particles import kinetic_energy, load_particles, momentum, potential_energy

# One force evaluation, float build vs the double naive oracle, from the same
# fill. Measured (dam break h = 0.05, 0.02; drop h = 0.05, 0.02): max relative
# rho error 1.6e-6, max |a_float - a_double| / max |a_double| 1.2e-5. The
# acceleration loses more digits than rho because the pressure term multiplies
# rho_i + rho_j - 2 rho0, a difference of numbers about 30 times larger than it.
# Allowed (harness/tolerances.py): rho 1e-5, a 1e-4.

ONE_STEP_CASES = {
    "dam-break-h0.05": ["-s", "0.05"],
    "dam-break-h0.02": ["-s", "0.02"],
    "drop-h0.05": ["--circle", "0.5,0.3,0.25"],
    "drop-h0.02": ["--circle", "0.5,0.3,0.25", "-s", "0.02"],
}


def forces(sph, tmp_path: Path, name: str, args: list[str], variant: str, precision: str) -> np.ndarray:
    path = tmp_path / f"{name}-{variant}-{precision}.npy"
    run = sph(*args, "--variant", variant, "--steps", "1", "--forces-out", path, precision=precision)
    assert run.returncode == 0, run.stderr
    return np.load(path)


@pytest.mark.parametrize("case", ONE_STEP_CASES)
def test_one_step_matches_double_oracle(sph, tmp_path: Path, registry, variant: str, case: str) -> None:
    args = ONE_STEP_CASES[case]
    got = forces(sph, tmp_path, case, args, variant, "float")
    oracle = forces(sph, tmp_path, case, args, registry.oracle.name, "double")
    assert np.array_equal(got["id"], oracle["id"])
    assert force_errors(got, oracle).within_tolerance


# blob (pressure + viscosity, no gravity, no walls), 500 steps. Measured
# max |P| / sum m|v|: float 5.7e-8 (about one float epsilon), double 1.7e-16.
MOMENTUM_TOLERANCE = {"float": 1e-6, "double": 1e-13}


@pytest.mark.parametrize("precision", ["float", "double"])
def test_blob_conserves_momentum(sph, tmp_path: Path, variant: str, precision: str) -> None:
    frames_path = tmp_path / "blob.npy"
    run = sph("--circle", "-0.3,1.6,0.2", "--effects", "pressure,viscosity", "--variant", variant,
              "--steps", "500", "-f", "50", "--frames", frames_path, precision=precision)
    assert run.returncode == 0, run.stderr
    frames = load_particles(frames_path)
    mass = run.result["mass"]
    speed_sum = mass * np.sum(np.hypot(frames["vx"].astype(float), frames["vy"].astype(float)), axis=1)
    assert speed_sum[-1] > 1.0, "the blob should move: otherwise there is nothing to conserve"
    drift = np.max(np.abs(momentum(frames, mass)), axis=1)
    assert np.all(drift <= MOMENTUM_TOLERANCE[precision] * np.maximum(speed_sum, speed_sum[-1]))


# Dam break, 2000 steps: kinetic + gravitational energy may rise at first, as
# the fill's pressure (elastic energy the sum leaves out) turns into motion:
# measured peak +2.7% of the start at h = 0.05 and +1.7% at h = 0.03. A blow-up
# multiplies it; the bound allows +5%.
ENERGY_MARGIN = 0.05


@pytest.mark.parametrize("h", ["0.05", "0.03"])
def test_dam_break_stays_bounded(sph, tmp_path: Path, variant: str, h: str) -> None:
    frames_path = tmp_path / "dam.npy"
    run = sph("-s", h, "--variant", variant, "--steps", "2000", "-f", "10", "--frames", frames_path)
    assert run.returncode == 0 and run.result["status"] == "ok", run.stderr
    frames = load_particles(frames_path)
    for field in ("x", "y", "vx", "vy", "rho"):
        assert np.all(np.isfinite(frames[field]))
    # Inside the box, up to what a corner bounce leaves for the next step's
    # walls: at most (|vx| + |vy|) dt (see variants/core/observe.c).
    slack = (np.abs(frames["vx"]) + np.abs(frames["vy"])).astype(float) * 1e-4
    for axis in ("x", "y"):
        assert np.all(frames[axis] >= -slack) and np.all(frames[axis] <= 1 + slack)
    mass = run.result["mass"]
    energy = kinetic_energy(frames, mass) + potential_energy(frames, mass, 9.8)
    assert np.max(energy) <= energy[0] * (1 + ENERGY_MARGIN)
    assert energy[-1] < energy[0], "walls and viscosity take energy out over 2000 steps"
    assert np.max(frames["x"][-1]) > 0.6, "the column has collapsed across the floor"


def test_still_tank_without_gravity_does_not_fall(sph, tmp_path: Path, variant: str) -> None:
    """Without gravity nothing pulls the layer down; with it, the layer settles."""
    centres = {}
    for label, effects in (("off", "pressure,viscosity,walls"), ("on", "all")):
        frames_path = tmp_path / f"tank-{label}.npy"
        run = sph("--box", "0,0,1,0.3", "--effects", effects, "--variant", variant,
                  "--steps", "1000", "-f", "50", "--frames", frames_path)
        assert run.returncode == 0, run.stderr
        centres[label] = load_particles(frames_path)["y"].astype(float).mean(axis=1)
    # Measured: gravity off, the centre of mass never goes below its start (it
    # rises up to 0.016 as the floor row, short of neighbours, is drawn up);
    # gravity on, it drops by 0.006 within 1000 steps.
    assert np.min(centres["off"] - centres["off"][0]) >= -1e-6
    assert np.min(centres["on"] - centres["on"][0]) < -3e-3


def test_viscosity_changes_the_result(sph, tmp_path: Path, variant: str) -> None:
    finals = {}
    for label, effects in (("with", "all"), ("without", "gravity,pressure,walls")):
        finals[label] = tmp_path / f"{label}.npy"
        run = sph("--variant", variant, "--steps", "200", "--effects", effects, "--out", finals[label])
        assert run.returncode == 0, run.stderr
        expected = ["gravity", "pressure", "viscosity", "walls"] if effects == "all" else effects.split(",")
        assert run.result["effects"] == expected
    with_viscosity, without = load_particles(finals["with"]), load_particles(finals["without"])
    # Measured 1.2e-4 after 200 steps; float round-off alone moves positions by ~1e-7.
    difference = np.max(np.hypot(with_viscosity["x"] - without["x"], with_viscosity["y"] - without["y"]))
    assert difference > 1e-5


def test_gravity_off_means_no_potential_energy(sph, variant: str) -> None:
    run = sph("--variant", variant, "--effects", "pressure,viscosity,walls", "--steps", "10")
    assert run.returncode == 0, run.stderr
    assert run.result["potential_energy"] == 0
    assert run.result["effects"] == ["pressure", "viscosity", "walls"]


def test_no_pair_effects_means_free_fall(sph, tmp_path: Path, variant: str) -> None:
    """With gravity alone every particle falls freely: y(t) = y0 - g t^2 / 2 (leapfrog is exact here)."""
    start, final = tmp_path / "start.npy", tmp_path / "final.npy"
    assert sph("--box", "0.2,0.5,0.4,0.7", "--init-only", "--out", start).returncode == 0
    run = sph("--in", start, "--variant", variant, "--effects", "gravity", "--steps", "100", "--out", final)
    assert run.returncode == 0, run.stderr
    t = run.result["time"]
    fallen = load_particles(start)["y"] - load_particles(final)["y"]
    assert np.allclose(fallen, 9.8 * t * t / 2, rtol=1e-3)
    assert run.result["coincident_pairs"] == 0


def test_coincident_particles_stay_finite(sph, tmp_path: Path, variant: str) -> None:
    """Two particles on the same spot: the pressure term between them is dropped and counted."""
    state = tmp_path / "start.npy"
    assert sph("--box", "0.3,0.3,0.5,0.5", "--init-only", "--out", state).returncode == 0
    particles = load_particles(state)
    particles["x"][1], particles["y"][1] = particles["x"][0], particles["y"][0]
    with open(state, "wb") as stream:
        np.save(stream, particles)
    final = tmp_path / "final.npy"
    run = sph("--in", state, "--variant", variant, "--steps", "5", "--out", final)
    assert run.returncode == 0 and run.result["status"] == "ok", run.stderr
    assert run.result["coincident_pairs"] >= 1
    result = load_particles(final)
    assert all(np.all(np.isfinite(result[field])) for field in ("x", "y", "vx", "vy", "rho"))


def martin_moyce_rows(data_dir: Path) -> np.ndarray:
    """(T, Z) rows of Martin & Moyce (1952) that apply in the unit box (Z <= 2)."""
    table = pd.read_csv(data_dir / "martin_moyce_1952_surge_front.csv", comment="#")
    return table.loc[table["Z"] <= 2, ["T", "Z"]].to_numpy()


# Surge front of the dam break at h = 0.02 (n = 1089) against the experiment,
# Z = x_front / a, T = t sqrt(g / a), a = 0.5. Measured RMS error 0.057 (0.119
# at h = 0.05, 0.067 at h = 0.03, 0.080 at h = 0.01). Allowed: 0.057 plus the
# data's own uncertainty, ~0.05 in T times the front speed dZ/dT ~ 1.3: 0.12.
SURGE_FRONT_RMS_BOUND = 0.12


def test_surge_front_matches_martin_moyce(sph, tmp_path: Path, data_dir: Path, variant: str) -> None:
    rows = martin_moyce_rows(data_dir)
    a, g, dt, every = 0.5, 9.8, 1e-4, 20
    steps = int(np.ceil(rows[-1, 0] / np.sqrt(g / a) / dt / every)) * every + every
    frames_path = tmp_path / "dam.npy"
    run = sph("-s", "0.02", "--variant", variant, "--steps", str(steps), "-f", str(every), "--frames", frames_path)
    assert run.returncode == 0, run.stderr
    frames = load_particles(frames_path)
    T = np.arange(len(frames)) * every * dt * np.sqrt(g / a)
    Z = frames["x"].max(axis=1) / a
    error = np.interp(rows[:, 0], T, Z) - rows[:, 1]
    assert np.sqrt(np.mean(error**2)) < SURGE_FRONT_RMS_BOUND
