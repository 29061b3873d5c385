"""Every registered variant against the double-precision oracle, beyond one
force evaluation from a fill (test_physics.py): from states mid-flight and off
the unit box, over short and long runs, in layouts that stress the bins, and
the thread-count independence of the parallel variants."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness.build import REPO_ROOT
from harness.analysis.compare import ForceErrors, force_errors, max_position_error
from harness.particles import load_particles, particle_dtype
from harness.scene import load_scene
from harness.tolerances import POSITION_TOLERANCE_50_STEPS


def save(path: Path, particles: np.ndarray) -> Path:
    with open(path, "wb") as stream:
        np.save(stream, particles)
    return path


@pytest.fixture(scope="module")
def states(tmp_path_factory, sph) -> dict[str, Path]:
    """Initial states in float, so that both builds start from the same bits."""
    folder = tmp_path_factory.mktemp("states")
    drop = folder / "drop_mid_flight.npy"
    run = sph("--circle", "0.5,0.3,0.25", "--steps", "1500", "--out", drop)
    assert run.returncode == 0, run.stderr
    rng = np.random.default_rng(7)
    cloud = np.zeros(400, dtype=particle_dtype("float"))
    cloud["id"] = np.arange(400)
    cloud["x"], cloud["y"] = rng.uniform(-3, -2.5, 400), rng.uniform(5, 5.5, 400)
    cloud["vx"], cloud["vy"] = rng.normal(0, 0.1, 400), rng.normal(0, 0.1, 400)
    single = np.zeros(1, dtype=particle_dtype("float"))
    single["x"], single["y"] = 0.5, 0.5
    return {"drop_mid_flight": drop, "random_cloud": save(folder / "cloud.npy", cloud),
            "one_particle": save(folder / "one.npy", single)}


def compare_forces(sph, tmp_path: Path, args: list[str], variant: str, oracle: str) -> ForceErrors:
    """One force evaluation of `variant` against the double oracle's, as `harness check` compares them."""
    got_path, oracle_path = tmp_path / "got.npy", tmp_path / "oracle.npy"
    got_run = sph(*args, "--variant", variant, "--steps", "1", "--forces-out", got_path)
    assert got_run.returncode == 0, got_run.stderr
    oracle_run = sph(*args, "--variant", oracle, "--steps", "1", "--forces-out", oracle_path, precision="double")
    assert oracle_run.returncode == 0, oracle_run.stderr
    assert got_run.result["n"] == oracle_run.result["n"]
    return force_errors(np.load(got_path), np.load(oracle_path))


# Measured from the same float state (all variants): drop mid-flight rho 1.1e-7,
# a 2.1e-6; random cloud rho 3.2e-7, a 1.8e-7: well inside the foundation's
# tolerances, which also cover the rounding of a double fill to float.
@pytest.mark.parametrize("state", ["drop_mid_flight", "random_cloud"])
def test_one_step_from_the_same_state(sph, tmp_path: Path, states, variant: str, state: str, oracle: str) -> None:
    args = ["--in", str(states[state])]
    if state == "random_cloud":
        args += ["--effects", "pressure,viscosity"]
    assert compare_forces(sph, tmp_path, args, variant, oracle).within_tolerance


# 50 steps of the dam break, float variant vs the double oracle. Measured max
# position error 1.7e-7 for every variant, naive included: float round-off
# (an ulp of x ~ 0.5 is 6e-8) grown over 50 steps. Allowed 1e-6
# (POSITION_TOLERANCE_50_STEPS).


@pytest.mark.parametrize("h", ["0.05", "0.02"])
def test_fifty_steps_follow_the_oracle(sph, tmp_path: Path, variant: str, oracle: str, h: str) -> None:
    got_path, oracle_path = tmp_path / "got.npy", tmp_path / "oracle.npy"
    assert sph("-s", h, "--variant", variant, "--steps", "50", "--out", got_path).returncode == 0
    oracle_run = sph("-s", h, "--variant", oracle, "--steps", "50", "--out", oracle_path, precision="double")
    assert oracle_run.returncode == 0
    assert max_position_error(load_particles(got_path), load_particles(oracle_path)) < POSITION_TOLERANCE_50_STEPS


# 2000 steps: trajectories are chaotic, so compare observables. Measured vs the
# double oracle, over all variants at h = 0.05 and 0.03: kinetic energy within
# 6.4% (naive float alone: 4.7%), centre of mass within 0.0020. Allowed 15%
# and 0.005 (a tenth of h at h = 0.05).
KINETIC_ENERGY_BAND = 0.15
CENTRE_OF_MASS_BAND = 0.005


@pytest.mark.parametrize("h", ["0.05", "0.03"])
def test_long_run_observables_agree(sph, variant: str, oracle: str, h: str) -> None:
    got = sph("-s", h, "--variant", variant, "--steps", "2000")
    oracle_run = sph("-s", h, "--variant", oracle, "--steps", "2000", precision="double")
    assert got.returncode == 0 and oracle_run.returncode == 0, got.stderr + oracle_run.stderr
    ratio = got.result["kinetic_energy"] / oracle_run.result["kinetic_energy"]
    assert abs(ratio - 1) < KINETIC_ENERGY_BAND
    offset = np.subtract(got.result["centre_of_mass"], oracle_run.result["centre_of_mass"])
    assert np.max(np.abs(offset)) < CENTRE_OF_MASS_BAND


def test_one_particle(sph, tmp_path: Path, states, variant: str) -> None:
    """Alone, a particle has its own density and falls freely."""
    path = tmp_path / "forces.npy"
    run = sph("--in", states["one_particle"], "--variant", variant, "--steps", "3", "--forces-out", path)
    assert run.returncode == 0, run.stderr
    assert run.result["n"] == 1
    forces = np.load(path)
    mass, h = run.result["mass"], run.result["h"]
    assert forces["rho"][0] == pytest.approx(4 * mass / (np.pi * h * h), rel=1e-6)
    assert forces["ax"][0] == 0 and forces["ay"][0] == pytest.approx(-9.8)


# (fill flags, physics flags, status after 20 steps) of layouts that stress
# the bins. The fill is made once in float and read by both builds, so that
# both see the same bits (at x = 1000 a float ulp is 6e-5, 1e-3 h: rounding a
# double fill would swamp the comparison).
HARD_LAYOUTS = {
    # 400 particles within one h x h square: one bin holds them all. The
    # reference scheme at h/dx = 20 (stable only near 1.3) gains energy: by
    # step 16 kinetic + gravitational energy is 96 from a start of 18
    # (measured), past the guard's 2 x 18 + the Mach-0.1 allowance of 22.
    "all-in-one-bin": (["--box", "0.4,0.4,0.45,0.45", "--spacing-factor", "20"], [], "energy_growth"),
    # Far from the unit box, walls off.
    "far-outside-the-box": (["--circle", "1000,-1000,0.2"], ["--effects", "pressure,viscosity"], "ok"),
    # h larger than the box: every particle sees every other.
    "h-larger-than-the-box": (["--box", "0,0,1,1", "--spacing-factor", "20"], ["-s", "2"], "ok"),
    # One row of particles: a degenerate bounding box.
    "one-row": (["--box", "0,0.5,1,0.51"], [], "ok"),
}


@pytest.mark.parametrize("layout", HARD_LAYOUTS)
def test_hard_layouts(sph, tmp_path: Path, variant: str, layout: str, oracle: str) -> None:
    fill, physics, status = HARD_LAYOUTS[layout]
    start = tmp_path / "start.npy"
    made = sph(*fill, *physics, "--init-only", "--out", start)
    assert made.returncode == 0, made.stderr
    args = ["--in", str(start), *physics]
    assert compare_forces(sph, tmp_path, args, variant, oracle).within_tolerance
    final = tmp_path / "final.npy"
    run = sph(*args, "--variant", variant, "--steps", "20", "--out", final)
    assert run.result["status"] == status, run.stderr
    if status != "ok":
        assert run.returncode == 3 and run.result["failed_step"] == 16 and not final.exists()
        return
    assert run.returncode == 0, run.stderr
    particles = load_particles(final)
    assert len(particles) == made.result["n"] == run.result["n"]
    assert all(np.all(np.isfinite(particles[field])) for field in ("x", "y", "vx", "vy", "rho"))


@pytest.mark.parametrize(
    "args",
    [["-s", "0.02"], ["--circle", "0.5,0.3,0.25", "-s", "0.03"], ["-s", "0.3", "--box", "0,0,1,1"]],
    ids=["dam-break", "drop", "fewer-columns-than-threads"],
)
def test_parallel_variants_are_independent_of_thread_count(sph, tmp_path: Path, args: list[str],
                                                          parallel_variant: str) -> None:
    """A parallel variant gives the same bits on every thread count (for parallel3:
    within a pass each particle is written by one column in a fixed order, see
    variants/parallel3.c)."""
    finals = []
    for threads in (1, 2, 3, 8):
        final = tmp_path / f"threads-{threads}.npy"
        run = sph(*args, "--variant", parallel_variant, "--threads", str(threads), "--steps", "300", "--out", final)
        assert run.returncode == 0, run.stderr
        assert run.result["threads"] == threads
        finals.append(final.read_bytes())
    assert all(final == finals[0] for final in finals[1:])


def test_sorting_changes_memory_order_only(sph, tmp_path: Path) -> None:
    """From a shuffled state, sorted (re-sorting every step) and binned (never
    sorting) give the same bits: the counting sort is stable, so every bin's
    list keeps its order and every sum is taken in the same order; only the
    memory order changes (that the sort makes bins contiguous is
    tests/c/test_bins.c's check)."""
    start = tmp_path / "start.npy"
    assert sph("-s", "0.03", "--init-only", "--out", start).returncode == 0
    particles = load_particles(start)
    save(start, particles[np.random.default_rng(3).permutation(len(particles))])
    finals = {}
    for variant in ("binned", "sorted"):
        finals[variant] = tmp_path / f"{variant}.npy"
        run = sph("--in", start, "-s", "0.03", "--variant", variant, "--sort-every", "1", "--steps", "50",
                  "--out", finals[variant])
        assert run.returncode == 0, run.stderr
    binned, sorted_ = load_particles(finals["binned"]), load_particles(finals["sorted"])
    assert np.array_equal(binned["id"], sorted_["id"])
    assert finals["binned"].read_bytes() == finals["sorted"].read_bytes()


def test_forces_out_survives_re_sorting(sph, tmp_path: Path, reordering_variant: str) -> None:
    """--forces-out is the first force evaluation, by id, however often the variant re-sorts after it."""
    short, long = tmp_path / "short.npy", tmp_path / "long.npy"
    for path, steps in ((short, "1"), (long, "300")):
        run = sph("-s", "0.02", "--variant", reordering_variant, "--sort-every", "1", "--steps", steps,
                  "--forces-out", path)
        assert run.returncode == 0, run.stderr
    assert short.read_bytes() == long.read_bytes()


@pytest.mark.parametrize("program", ["test_bins", "test_bins-double", "test_traits", "test_traits-double",
                                     "test_lists", "test_lists-double"])
def test_c_structure_programs(binaries, program: str) -> None:
    """The C structure tests of the bins (tests/c/test_bins.c), of each variant's traits
    against what it does (tests/c/test_traits.c) and of the neighbour lists kept across steps
    (tests/c/test_lists.c: no pair within h missed, at any speed a stable run allows)."""
    done = subprocess.run([str(REPO_ROOT / "build/tests" / program)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout
    assert done.stdout.strip().splitlines()[-1].endswith(" 0 failed")


@pytest.mark.parametrize("scene", sorted(path.name for path in (REPO_ROOT / "scenes").glob("*.toml")))
def test_every_variant_runs_every_shipped_scene(drivers, tmp_path: Path, variant: str, scene: str) -> None:
    driver = drivers["float"]
    loaded = load_scene(REPO_ROOT / "scenes" / scene, driver.flags)
    initial = driver.initial_state(loaded, tmp_path)
    result = driver.run(driver.command(loaded, variant, initial, steps=100), timeout=120)
    assert result["status"] == "ok" and result["variant"] == variant and result["steps"] == 100
    assert result["effects"] == list(loaded.effects) and result["scheme"] == loaded.scheme


def test_pair_counts_follow_each_variant_s_scheme(sph, registry) -> None:
    """The oracle counts n(n-1)/2 candidates per pass; a variant evaluates its
    pair_visits times the pairs the oracle evaluates once; a cell list computes
    far fewer candidates than all pairs."""
    counts = {}
    for info in registry:
        run = sph("-s", "0.03", "--variant", info.name, "--steps", "4", "--warmup", "1")
        assert run.returncode == 0, run.stderr
        counts[info.name] = (run.result["pair_candidates"], run.result["pair_interactions"], run.result["n"])
    reference = registry.oracle
    candidates, interactions, n = counts[reference.name]
    assert reference.pair_visits == 1 and candidates == 4 * 2 * n * (n - 1) // 2
    for info in registry:
        other_candidates, other_interactions, _ = counts[info.name]
        assert other_interactions == info.pair_visits * interactions, info.name
        if info.cost_exponent == 1:
            assert other_candidates < candidates / 3, info.name


def test_a_blob_leaving_the_last_grid_keeps_its_pairs(sph, tmp_path: Path, variant: str, oracle: str) -> None:
    """A blob that jumps past the bounding box of the step before (gather picks
    a step's cells from the previous sort's box and clamps what lies outside
    into the edge cells): its pairs must all still be found. Two blobs, the
    upper one moving up at 40 m/s, dt 1e-3 (two cell widths a step); after 3
    steps every velocity agrees with the oracle's to within 1e-4 of the
    velocity change the pressure forces make (a missed pair would be of order
    one)."""
    fill = tmp_path / "fill.npy"
    made = sph("--box", "0.2,0.2,0.4,0.4", "--box", "0.2,0.6,0.4,0.8", "-s", "0.02", "--init-only", "--out", fill)
    assert made.returncode == 0, made.stderr
    particles = load_particles(fill)
    upper = particles["y"] > 0.5
    particles["vy"][upper] = 40.0
    start = save(tmp_path / "start.npy", particles)
    args = ["--in", str(start), "--effects", "pressure,viscosity", "-s", "0.02", "--dt", "1e-3", "--steps", "3"]
    got_path, oracle_path = tmp_path / "got.npy", tmp_path / "oracle.npy"
    assert sph(*args, "--variant", variant, "--out", got_path).returncode == 0
    assert sph(*args, "--variant", oracle, "--out", oracle_path, precision="double").returncode == 0
    got, expected = load_particles(got_path), load_particles(oracle_path)
    change = np.hypot(expected["vx"] - particles["vx"], expected["vy"] - particles["vy"]).max()
    assert change > 0.1, "the pressure forces should move the blobs"
    error = max(np.abs(got["vx"] - expected["vx"]).max(), np.abs(got["vy"] - expected["vy"]).max())
    assert error < 1e-4 * change, (error, change)
