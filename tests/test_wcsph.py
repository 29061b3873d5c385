"""The WCSPH scheme (docs/design.md section 2b) on every registered variant
(`variant`, `linear_variant` and `parallel_variant` are parametrised over the
driver's registry in conftest.py), against the double naive oracle and
against the physics: hydrostatics, momentum, the dam break's stability and
Monaghan's elliptical drop.

Every tolerance was measured on this code and is stated with its margin;
docs/testing.md gathers the numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.analysis.accuracy import cloud_axes, ellipse_semi_axes, hydrostatic_error
from harness.analysis.compare import force_errors, max_position_error
from harness.particles import load_particles, momentum, particle_dtype
from harness.scene import load_scene, with_params

REPO = Path(__file__).resolve().parents[1]
WCSPH = ["--scheme", "wcsph"]
FREE_EFFECTS = ["--effects", "pressure,viscosity,density_diffusion", "--c0", "20"]
# T = t sqrt(g/a) = 3 for the dam break's column of width a = 0.5.
DAM_BREAK_T3 = "0.6776"


@pytest.fixture(scope="module")
def drop_state(drivers, flag_table, tmp_path_factory) -> Path:
    """The elliptical drop at h = 0.15 (n = 561): a state in motion, written by the harness."""
    scene = with_params(load_scene(REPO / "scenes/elliptical_drop.toml", flag_table), h=0.15)
    path = tmp_path_factory.mktemp("drop") / "drop.npy"
    drivers["double"].write_initial_state(scene, path)
    return path


@pytest.fixture(scope="module")
def moving_blob(sph, tmp_path_factory) -> Path:
    """A free disc (no gravity, no walls) with a rough velocity field of zero total momentum."""
    path = tmp_path_factory.mktemp("blob") / "blob.npy"
    made = sph(*WCSPH, "--circle", "-0.3,1.6,0.2", *FREE_EFFECTS, "--init-only", "--out", path,
               precision="double")
    assert made.returncode == 0, made.stderr
    particles = load_particles(path)
    rng = np.random.default_rng(1)
    particles["vx"] = np.sin(7 * particles["y"]) + 0.3 * rng.standard_normal(len(particles))
    particles["vy"] = np.cos(5 * particles["x"]) + 0.3 * rng.standard_normal(len(particles))
    particles["vx"] -= particles["vx"].mean()
    particles["vy"] -= particles["vy"].mean()
    np.save(path, particles)
    return path


# One force evaluation, float variant vs the double naive oracle. Measured: a
# within 1.4e-5 of max |a| (the hydrostatic start), drho within 4.3e-4 of max
# |drho| (harness/tolerances.py says why drho loses more), rho exact up to
# float rounding (3e-8); every double variant within 6e-16.
def one_evaluation_cases(drop_state: Path) -> dict[str, list[str]]:
    return {
        "dam-break-h0.05": [*WCSPH],
        "dam-break-h0.03-walls": [*WCSPH, "-s", "0.03", "--effects",
                                  "gravity,pressure,viscosity,density_diffusion,walls"],
        "elliptical-drop": [*WCSPH, "--in", str(drop_state), "-s", "0.15", "--rho0", "1", "--c0", "1400",
                            "--effects", "pressure,viscosity,density_diffusion"],
    }


@pytest.mark.parametrize("case", ["dam-break-h0.05", "dam-break-h0.03-walls", "elliptical-drop"])
def test_one_evaluation_matches_double_oracle(sph, tmp_path: Path, drop_state: Path, variant: str,
                                              oracle: str, case: str) -> None:
    args = one_evaluation_cases(drop_state)[case]
    records = {}
    for name, which, precision in (("got", variant, "float"), ("oracle", oracle, "double")):
        path = tmp_path / f"{name}.npy"
        run = sph(*args, "--variant", which, "--steps", "1", "--forces-out", path, precision=precision)
        assert run.returncode == 0, run.stderr
        records[name] = np.load(path)
    assert np.max(np.abs(records["oracle"]["drho"])) > 0, "a case whose density moves"
    assert force_errors(records["got"], records["oracle"]).within_tolerance


# 200 adaptive steps of the dam break with boundary particles, float variant
# vs the double oracle: measured max position error 4.4e-7 (float round-off,
# the adaptive dt of each build included). Allowed 2e-6.
TRAJECTORY_TOLERANCE_200_STEPS = 2e-6


def test_short_trajectory_follows_the_oracle(sph, tmp_path: Path, variant: str, oracle: str) -> None:
    paths = {name: tmp_path / f"{name}.npy" for name in ("got", "oracle")}
    args = [*WCSPH, "--cfl", "0.2", "--steps", "200"]
    assert sph(*args, "--variant", variant, "--out", paths["got"]).returncode == 0
    assert sph(*args, "--variant", oracle, "--out", paths["oracle"], precision="double").returncode == 0
    error = max_position_error(load_particles(paths["got"]), load_particles(paths["oracle"]))
    assert error < TRAJECTORY_TOLERANCE_200_STEPS


# A free disc with a rough velocity field, 500 adaptive steps: measured max
# |P(t) - P(0)| / sum m|v|: float 4.6e-8, double 1.1e-16 (every variant).
MOMENTUM_TOLERANCE = {"float": 1e-6, "double": 1e-13}


@pytest.mark.parametrize("precision", ["float", "double"])
def test_free_blob_conserves_momentum(sph, tmp_path: Path, moving_blob: Path, variant: str,
                                      precision: str) -> None:
    frames_path = tmp_path / "frames.npy"
    run = sph(*WCSPH, "--in", moving_blob, *FREE_EFFECTS, "--cfl", "0.2", "--variant", variant,
              "--steps", "500", "-f", "50", "--frames", frames_path, precision=precision)
    assert run.returncode == 0, run.stderr
    frames = load_particles(frames_path)
    mass = run.result["mass"]
    drift = momentum(frames, mass) - momentum(frames[:1], mass)
    scale = np.max(mass * np.hypot(frames["vx"], frames["vy"]).sum(axis=1))
    start_energy = 0.5 * mass * float(np.sum(frames[0]["vx"] ** 2 + frames[0]["vy"] ** 2))
    assert run.result["kinetic_energy"] > 0.1 * start_energy, "the blob still moves"
    assert np.max(np.abs(drift)) / scale < MOMENTUM_TOLERANCE[precision]


# The dam break with boundary particles to T = 3, where the reference scheme
# blows up above h/dx = 1.3. Measured kinetic + gravitational energy at T = 3
# over its start: 0.81 at h/dx = 2.6, 0.82 at 4.0 (viscosity and the impact
# take energy out; the reference scheme at h = 0.05 ends at 30x at 1.6, 179x
# at 2.6, 490x at 4.0); every particle stays in the box.
@pytest.mark.parametrize("spacing_factor", ["2.6", "4.0"])
def test_dam_break_is_stable_to_t3(sph, linear_variant: str, spacing_factor: str) -> None:
    args = [*WCSPH, "--cfl", "0.2", "--spacing-factor", spacing_factor, "--variant", linear_variant]
    start = sph(*args, "--init-only")
    run = sph(*args, "--time", DAM_BREAK_T3, "--threads", "2")
    assert run.returncode == 0 and run.result["status"] == "ok", run.stderr
    assert run.result["time"] == float(DAM_BREAK_T3)
    assert run.result["boundary_particles"] > 0
    energy = run.result["kinetic_energy"] + run.result["potential_energy"]
    assert energy < start.result["potential_energy"]
    assert run.result["centre_of_mass"][0] > 0.45 and run.result["centre_of_mass"][1] < 0.2, "it collapsed"


# The still tank with boundary particles, h = 0.05, to t = 3 (parallel3 on 2
# threads): measured pressure error below 2h of the surface,
# (p - rho0 g (H - y)) / (rho0 g H): RMS 0.032, max 0.12; kinetic energy
# peaks at 0.017 (3.8e-5 of the potential energy) near t = 1.7 and is down to
# 0.0017 (0.10 of the peak) at t = 3 (the cell fill of issue 18; 0.033 and
# 0.13 of the peak with the lattice before). Allowed: RMS 0.05, peak 1e-4 of the
# potential energy, and the last frame below a quarter of the peak (a margin
# of 2: a slow slosh dying away, not a tank at rest).
HYDROSTATIC_RMS_BOUND = 0.05


def test_still_tank_settles_hydrostatic(sph, tmp_path: Path, parallel_variant: str) -> None:
    frames_path = tmp_path / "tank.npy"
    run = sph(*WCSPH, "--box", "0,0,1,0.3", "--cfl", "0.2", "--time", "3", "-F", "30", "--frames",
              frames_path, "--variant", parallel_variant, "--threads", "2")
    assert run.returncode == 0 and run.result["status"] == "ok", run.stderr
    frames = load_particles(frames_path)
    h, spacing = run.result["h"], run.result["h"] / 2.6
    top = float(frames[0]["y"].max()) + spacing / 2
    error = hydrostatic_error(frames[-1], run.result["rho0"], run.result["g"], run.result["c0"], top, 2 * h)
    assert error.rms < HYDROSTATIC_RMS_BOUND
    kinetic = 0.5 * run.result["mass"] * (frames["vx"].astype(float) ** 2 + frames["vy"].astype(float) ** 2).sum(axis=1)
    potential = run.result["potential_energy"]
    assert kinetic.max() < 1e-4 * potential
    assert kinetic[-1] < 0.25 * kinetic.max()


# Monaghan's elliptical drop at h = 0.065 (dx = 0.025, n = 5024) to t = 0.0076:
# the cloud's second moments give a semi-major axis 0.33% over the ODE's
# 1.9445, 0.20-0.24% at h = 0.2 to 0.087 (the accuracy study). Allowed 1%.
ELLIPSE_TOLERANCE = 0.01


def test_elliptical_drop_follows_the_ode(drivers, flag_table, tmp_path: Path, linear_variant: str) -> None:
    driver = drivers["float"]
    scene = load_scene(REPO / "scenes/elliptical_drop.toml", flag_table)
    start, final = tmp_path / "start.npy", tmp_path / "final.npy"
    driver.write_initial_state(scene, start)
    result = driver.run(driver.command(scene, linear_variant, start, out=final), timeout=300)
    assert result["status"] == "ok" and result["time"] == pytest.approx(0.0076)
    _, exact = ellipse_semi_axes(result["time"])
    _, measured = cloud_axes(load_particles(final))
    assert abs(measured - exact) / exact < ELLIPSE_TOLERANCE


@pytest.mark.parametrize("scheme", ["reference", "wcsph", "edac"])
@pytest.mark.parametrize("effects", ["gravity,walls", "gravity", "none"])
def test_left_out_effects_run_no_pair_work(sph, variant: str, scheme: str, effects: str) -> None:
    """With no pair effect on, no neighbour loop runs (and no binning or density, see
    core/variant.c): the pair counters stay at zero, and gravity still acts."""
    run = sph("--scheme", scheme, "--effects", effects, "--variant", variant, "--steps", "20")
    assert run.returncode == 0, run.stderr
    assert run.result["pair_candidates"] == 0 and run.result["pair_interactions"] == 0
    if "gravity" in effects:
        assert run.result["momentum"][1] < 0, "it still falls"


def pairs_within(particles: np.ndarray, h: float) -> int:
    """Pairs i < j closer than h, counted in double."""
    x, y = particles["x"].astype(np.float64), particles["y"].astype(np.float64)
    distance2 = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2
    return int(np.count_nonzero(np.triu(distance2 < h * h, k=1)))


LOOP_EFFECTS = {"reference": "gravity,pressure,viscosity,walls", "wcsph": "gravity,pressure,viscosity,walls",
                "edac": "gravity,pressure,pressure_evolution,walls"}


@pytest.mark.parametrize("scheme", ["reference", "wcsph", "edac"])
def test_each_scheme_loops_over_its_pairs_as_often_as_it_reads_them(sph, tmp_path: Path, registry, flag_table,
                                                                    variant: str, scheme: str) -> None:
    """One step meets each pair within h once per pair loop and visit: a scheme that sums its
    density runs two loops (density, then acceleration: reference, edac), wcsph one (its
    density is integrated, its rate computed in the acceleration's loop)."""
    start = tmp_path / "start.npy"
    args = ["--scheme", scheme, "--effects", LOOP_EFFECTS[scheme]]
    assert sph(*args, "--init-only", "--out", start).returncode == 0
    run = sph(*args, "--in", start, "--variant", variant, "--steps", "1")
    assert run.returncode == 0, run.stderr
    loops = 2 if flag_table.scheme(scheme).sums_density else 1
    expected = loops * registry[variant].pair_visits * pairs_within(load_particles(start), run.result["h"])
    assert run.result["pair_interactions"] == expected


def test_dt_collapse_stops_the_run(sph, tmp_path: Path) -> None:
    """A dt that collapses stops the run with a reason instead of crawling. Two
    particles 10.002 apart close at 2 m/s: the first step (no pair, a = 0) is the
    sound limit 0.2 l/c0 = 5 with c0 = 1e-3, which brings them 0.002 apart; there
    |mu| ~ 10 makes the second step's limit 0.2 l/(c0 + |mu|), 1e-4 of the first."""
    pair = np.zeros(2, particle_dtype("float"))
    pair["id"], pair["x"], pair["y"], pair["vx"], pair["rho"] = [0, 1], [-5.001, 5.001], 0.5, [1, -1], 1000
    path = tmp_path / "pair.npy"
    np.save(path, pair)
    run = sph(*WCSPH, "--in", path, "--c0", "0.001", "--cfl", "0.2", "--effects", "pressure,viscosity",
              "--steps", "5", "--variant", "binned")
    assert run.returncode == 3, run.stderr
    assert run.result["status"] == "dt_collapse" and run.result["failed_step"] == 2
    assert "time step collapsed at step 2" in run.stderr


@pytest.mark.parametrize("scheme", ["reference", "wcsph", "edac"])
def test_time_lands_on_frames_and_end(sph, tmp_path: Path, scheme: str) -> None:
    """--time T: steps of the fixed dt, each one before a frame time (T/FRAMES apart)
    shortened to land on it, no sliver left where the dt divides the interval."""
    frames_path = tmp_path / "frames.npy"
    # edac's dam break is unstable at so long a fixed dt (it has no artificial viscosity): its
    # body force and walls only, no pair loop.
    effects = ["--effects", "gravity,walls"] if scheme == "edac" else []
    # Frame times 0.0035, 0.007, 0.0105 with dt = 1e-3: 3 full steps and a half one each.
    run = sph("--scheme", scheme, *effects, "--dt", "1e-3", "--time", "0.0105", "-F", "3", "--frames", frames_path)
    assert run.returncode == 0, run.stderr
    assert run.result["steps"] == 12 and run.result["dt"] == 1e-3 and run.result["dt_min"] == 1e-3
    assert load_particles(frames_path).shape == (4, run.result["n"])
    # 0.01 / 1e-3 in floating point is not exactly 10 steps: it must still be 10.
    run = sph("--scheme", scheme, *effects, "--dt", "1e-3", "--time", "0.01")
    assert run.returncode == 0 and run.result["steps"] == 10


def test_adaptive_dt_is_reported(sph) -> None:
    run = sph(*WCSPH, "--cfl", "0.2", "--time", "0.02", "-F", "2", "--variant", "binned")
    assert run.returncode == 0, run.stderr
    assert run.result["dt"] == run.result["dt_median"] and run.result["cfl"] == 0.2
    assert 0 < run.result["dt_min"] < run.result["dt_max"]
    assert run.result["steps"] >= 0.02 / run.result["dt_max"]


def test_boundary_layers_and_a_restart(sph, tmp_path: Path) -> None:
    """ceil(h/dx) layers of the fill lattice around the box (h = 0.05, dx = h/2.6: 3 layers,
    the lattice's columns and rows -3..-1 and 52..54 around 0..51, so 58^2 - 52^2 = 660
    points), never written to files; a state a run wrote, its fluid pressed a little past
    the box, restarts."""
    out = tmp_path / "out.npy"
    run = sph(*WCSPH, "--cfl", "0.2", "--time", "0.3", "--variant", "binned", "--out", out)
    assert run.returncode == 0, run.stderr
    first_high = int(np.ceil(1 / (0.05 / 2.6)))  # the first lattice column at or past x = 1
    assert first_high == 52
    assert run.result["boundary_particles"] == (first_high + 6) ** 2 - first_high**2 == 660
    assert len(load_particles(out)) == run.result["n"]
    restart = sph(*WCSPH, "--cfl", "0.2", "--steps", "10", "--in", out, "--variant", "binned")
    assert restart.returncode == 0, restart.stderr


@pytest.mark.parametrize("args, words", [
    (["--scheme", "sph2"], "unknown scheme 'sph2'"),
    (["--effects", "gravity,density_diffusion"], "effect 'density_diffusion' is not defined by the reference"),
    ([*WCSPH, "--effects", "walls,boundary_particles"], "walls and boundary_particles"),
    ([*WCSPH, "--alpha", "-1"], "--alpha must not be negative"),
    ([*WCSPH, "--delta", "-0.1"], "--delta must not be negative"),
    ([*WCSPH, "--c0", "-5"], "--c0 must be positive"),
    ([*WCSPH, "--c0", "0"], "--c0 must be positive"),
    ([*WCSPH, "--cfl", "0"], "--cfl must be positive"),
    ([*WCSPH, "--cfl", "1.5"], "--cfl must be in (0, 1]"),
    (["--cfl", "0.2"], "--cfl is a knob of a scheme with an adaptive dt (add --scheme wcsph)"),
    ([*WCSPH, "--time", "1", "--steps", "5"], "--time and --steps"),
    ([*WCSPH, "--effects", "pressure"], "needs --c0"),
    ([*WCSPH, "--time", "1", "--warmup", "2"], "with --time leave out --warmup"),
    ([*WCSPH, "--spacing-factor", "0.9"], "boundary particles need a fill spacing below h"),
    ([*WCSPH, "--box", "0,0,1.01,0.3"], "inside their first layer"),
])
def test_bad_scheme_input_is_one_line(sph, args: list[str], words: str) -> None:
    run = sph(*args)
    assert run.returncode == 1
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sph: error: ") and words in lines[0], run.stderr


def test_wcsph_defaults_to_an_adaptive_step_and_one_simulated_second(sph) -> None:
    """The scheme row's defaults: --cfl 0.2 unless --dt is given, --time 1 unless --steps is."""
    default = sph("--scheme", "wcsph", "--box", "0.1,0.1,0.3,0.3", "--h", "0.1").result
    assert default["cfl"] == 0.2 and default["time"] == pytest.approx(1.0) and default["dt_min"] < default["dt_max"]
    fixed = sph("--scheme", "wcsph", "--dt", "1e-4", "--steps", "3", "--box", "0.1,0.1,0.3,0.3").result
    assert fixed["cfl"] is None and fixed["steps"] == 3 and fixed["dt"] == 1e-4
    reference = sph("--steps", "3", "--box", "0.1,0.1,0.3,0.3").result
    assert reference["cfl"] is None and reference["dt"] == 1e-4
