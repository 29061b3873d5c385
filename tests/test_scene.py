"""Scene files: the shipped scenes load, bad ones fail with one error naming the key,
and the driver command carries every setting."""

from __future__ import annotations

import dataclasses

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness.errors import HarnessInputError
from harness.particles import load_particles
from harness.scene import Box, Circle, SceneError, load_scene, with_params

REPO = Path(__file__).resolve().parents[1]
SCENES = sorted((REPO / "scenes").glob("*.toml"))
SHIPPED = {"dam_break", "drop", "still_tank", "blob"}

HEADER = 'name = "t"\neffects = ["gravity", "pressure", "viscosity", "walls"]\n'
BOX = '[[fluid]]\ntype = "box"\nmin = [0.0, 0.0]\nmax = [0.5, 0.5]\n'
VALID = HEADER + BOX


def with_table(table: str) -> str:
    """VALID with a [params] or [run] table inserted (TOML tables must follow the top-level keys)."""
    return HEADER + table + BOX


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_all_shipped_scenes_are_present() -> None:
    assert SHIPPED <= {path.stem for path in SCENES}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_shipped_scene_loads(path: Path, flag_table) -> None:
    scene = load_scene(path, flag_table)
    assert scene.name == path.stem
    assert scene.fluid
    assert scene.description


def test_shipped_scene_contents(flag_table) -> None:
    scenes = {path.stem: load_scene(path, flag_table) for path in SCENES}
    all_four = ("gravity", "pressure", "viscosity", "walls")
    assert scenes["dam_break"].fluid == (Box((0.0, 0.0), (0.5, 0.5)),)
    assert scenes["drop"].fluid == (Circle((0.5, 0.3), 0.25),)
    assert scenes["still_tank"].fluid[0].lo == (0.0, 0.0) and scenes["still_tank"].fluid[0].hi[0] == 1.0
    for name in ("dam_break", "drop", "still_tank"):
        assert set(scenes[name].effects) == set(all_four)
    assert set(scenes["blob"].effects) == {"pressure", "viscosity"}


def test_defaults_are_the_drivers(flag_table) -> None:
    scene = load_scene(REPO / "scenes" / "drop.toml", flag_table)
    p = scene.params
    assert (p["h"], p["dt"], p["rho0"], p["k"], p["mu"], p["g"], p["spacing_factor"]) == (
        0.05, 1e-4, 1000.0, 1000.0, 0.1, 9.8, 1.3)
    defaults = {flag.scene_key: flag.default_value for flag in flag_table if flag.scene_key}
    assert all(p[key] == defaults[f"params.{key}"] for key in p)


BAD_SCENES = [
    # (what to change in VALID, the key the message must name)
    ("colour = 1\n" + VALID, "colour"),
    (VALID.replace('name = "t"', ""), "name"),
    (VALID.replace('name = "t"', 'name = "a b"'), "name"),
    (VALID.replace('effects = ["gravity", "pressure", "viscosity", "walls"]', ""), "effects"),
    (VALID.replace('"gravity", ', '"gravity", "surface_tension", '), "effects"),
    (VALID.replace('"pressure", ', '"pressure", "pressure", '), "effects"),
    (with_table("[params]\nhh = 0.1\n"), "params.hh"),
    (with_table("[run]\nstep = 10\n"), "run.step"),
    (VALID + "centre = [0.1, 0.1]\n", "fluid[0].centre"),
    (VALID.replace('type = "box"', 'type = "triangle"'), "fluid[0].type"),
    (VALID.replace("max = [0.5, 0.5]", ""), "fluid[0].max"),
    (VALID.replace("max = [0.5, 0.5]", "max = [0.5]"), "fluid[0].max"),
    (VALID.replace("max = [0.5, 0.5]", 'max = [0.5, "x"]'), "fluid[0].max"),
    (VALID.replace("max = [0.5, 0.5]", "max = [0.5, 0.0]"), "fluid[0].max"),
    (VALID.replace("max = [0.5, 0.5]", "max = [-0.1, 0.5]"), "fluid[0].max"),
    ('name = "t"\neffects = []\n', "fluid"),
    ('name = "t"\neffects = []\nfluid = []\n', "fluid"),
    ('name = "t"\neffects = []\n[[fluid]]\ntype = "circle"\ncentre = [0.5, 0.5]\nradius = 0.0\n', "fluid[0].radius"),
    ('name = "t"\neffects = []\n[[fluid]]\ntype = "circle"\ncentre = [0.5, 0.5]\nradius = -1\n', "fluid[0].radius"),
    ('name = "t"\neffects = []\n[[fluid]]\ntype = "circle"\ncentre = [0.5, 0.5]\n', "fluid[0].radius"),
    # Regions that hold no fill point at hh = 0.05/1.3 = 0.0385.
    (VALID.replace("min = [0.0, 0.0]", "min = [0.01, 0.01]").replace("max = [0.5, 0.5]", "max = [0.03, 0.03]"),
     "fluid[0]"),
    ('name = "t"\neffects = []\n[[fluid]]\ntype = "circle"\ncentre = [0.019, 0.019]\nradius = 0.01\n', "fluid[0]"),
    # With walls on, the fluid must start inside the unit box.
    (VALID.replace("max = [0.5, 0.5]", "max = [1.2, 0.5]"), "fluid[0].max"),
    (VALID.replace("min = [0.0, 0.0]", "min = [-0.1, 0.0]"), "fluid[0].min"),
    ('name = "t"\neffects = ["walls"]\n[[fluid]]\ntype = "circle"\ncentre = [0.1, 0.5]\nradius = 0.2\n',
     "fluid[0].radius"),
    # The second region is named by its index.
    (VALID + '[[fluid]]\ntype = "circle"\ncentre = [0.5, 0.5]\nradius = 0\n', "fluid[1].radius"),
    # Schemes: a known name, its own effects, one kind of wall.
    ('scheme = "sph2"\n' + VALID, "scheme"),
    ('scheme = 1\n' + VALID, "scheme"),
    (VALID.replace('"walls"]', '"walls", "density_diffusion"]'), "effects"),
    ('scheme = "wcsph"\n' + VALID.replace('"walls"]', '"walls", "boundary_particles"]'), "effects"),
    ('scheme = "wcsph"\n' + VALID.replace("max = [0.5, 0.5]", "max = [1.2, 0.5]")
     .replace('"walls"]', '"boundary_particles"]'), "fluid[0].max"),
    (with_table("[params]\ncfl = -0.2\n"), "params.cfl"),
    (with_table("[run]\ntime = 0\n"), "run.time"),
    # Initial velocities: two numbers, a 2 x 2 gradient.
    (VALID + "velocity = [1.0]\n", "fluid[0].velocity"),
    (VALID + "velocity_gradient = [[1.0, 0.0]]\n", "fluid[0].velocity_gradient"),
    (VALID + 'velocity_gradient = [[1.0, 0.0], [0.0, "x"]]\n', "fluid[0].velocity_gradient"),
    # A perturbed fill: a number of spacings in [0, 0.5).
    (VALID + "perturb = 0.5\n", "fluid[0].perturb"),
    (VALID + "perturb = -0.1\n", "fluid[0].perturb"),
    (VALID + 'perturb = "a"\n', "fluid[0].perturb"),
    (VALID + "perturb = nan\n", "fluid[0].perturb"),
]


@pytest.mark.parametrize("text, key", BAD_SCENES)
def test_bad_scene_names_file_and_key(tmp_path: Path, text: str, key: str, flag_table) -> None:
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as caught:
        load_scene(path, flag_table)
    message = str(caught.value)
    assert message.startswith(f"{path}: {key}:"), message
    assert "\n" not in message


POSITIVE = ["h", "dt", "rho0", "spacing_factor"]
NON_NEGATIVE = ["k", "mu", "g"]


@pytest.mark.parametrize("key", POSITIVE)
@pytest.mark.parametrize("value", ["0", "-0.1"])
def test_non_positive_params_rejected(tmp_path: Path, key: str, value: str, flag_table) -> None:
    path = write(tmp_path, with_table(f"[params]\n{key} = {value}\n"))
    with pytest.raises(SceneError, match=rf"^{path}: params\.{key}: must be > 0"):
        load_scene(path, flag_table)


@pytest.mark.parametrize("key", NON_NEGATIVE)
def test_negative_params_rejected_zero_allowed(tmp_path: Path, key: str, flag_table) -> None:
    with pytest.raises(SceneError, match=rf"params\.{key}: must be >= 0"):
        load_scene(write(tmp_path, with_table(f"[params]\n{key} = -1.0\n")), flag_table)
    assert load_scene(write(tmp_path, with_table(f"[params]\n{key} = 0\n")), flag_table).params[key] == 0.0


@pytest.mark.parametrize("key", ["h", "k"])
@pytest.mark.parametrize("value", ["true", '"0.05"', "nan", "inf"])
def test_params_must_be_finite_numbers(tmp_path: Path, key: str, value: str, flag_table) -> None:
    with pytest.raises(SceneError, match=rf"params\.{key}: must be a finite number"):
        load_scene(write(tmp_path, with_table(f"[params]\n{key} = {value}\n")), flag_table)


@pytest.mark.parametrize("key", ["frames", "steps_per_frame", "steps"])
@pytest.mark.parametrize("value", ["0", "-5", "1.5", "true"])
def test_bad_run_lengths_rejected(tmp_path: Path, key: str, value: str, flag_table) -> None:
    with pytest.raises(SceneError, match=rf"run\.{key}: must be"):
        load_scene(write(tmp_path, with_table(f"[run]\n{key} = {value}\n")), flag_table)


def test_unreadable_file(tmp_path: Path, flag_table) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(SceneError, match=rf"^{missing}: cannot read scene file"):
        load_scene(missing, flag_table)
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(tmp_path, flag_table)


def test_bad_toml(tmp_path: Path, flag_table) -> None:
    path = write(tmp_path, 'name = "t\neffects = [\n')
    with pytest.raises(SceneError, match=rf"^{path}: not valid TOML"):
        load_scene(path, flag_table)


def test_walls_off_allows_regions_anywhere(tmp_path: Path, flag_table) -> None:
    text = 'name = "t"\neffects = ["pressure"]\n[[fluid]]\ntype = "box"\nmin = [-3.0, 5.0]\nmax = [-2.5, 5.7]\n'
    scene = load_scene(write(tmp_path, text), flag_table)
    assert scene.fluid == (Box((-3.0, 5.0), (-2.5, 5.7)),)
    assert scene.effects == ("pressure",)


def test_with_params_revalidates(flag_table) -> None:
    scene = load_scene(REPO / "scenes" / "dam_break.toml", flag_table)
    assert with_params(scene, h=0.02).params["h"] == 0.02
    with pytest.raises(SceneError, match=r"params\.h: must be > 0"):
        with_params(scene, h=-0.02)
    with pytest.raises(SceneError, match=r"params\.hh: unknown key"):
        with_params(scene, hh=0.02)
    # At h = 2 the fill spacing (1.54) is far wider than the drop (r = 0.25), so no
    # grid point falls inside it: the sweep must refuse such an h up front.
    drop = load_scene(REPO / "scenes" / "drop.toml", flag_table)
    with pytest.raises(SceneError, match=r"fluid\[0\]: holds no fill grid point"):
        with_params(drop, h=2.0)


def parse_command(command: list[str], flag_table) -> dict[str, list[str]]:
    """flag key -> every value given for it (region flags repeat); switches get []."""
    by_name = {flag.name: flag for flag in flag_table}
    flags: dict[str, list[str]] = {}
    items = iter(command[1:])
    for name in items:
        flag = by_name[name]
        values = flags.setdefault(flag.key, [])
        if flag.kind != "switch":
            values.append(next(items))
    return flags


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_driver_command_round_trip(path: Path, drivers, flag_table) -> None:
    """Every flag with a scene key carries the scene's value (a scene with initial
    velocities fills its regions only with --init-only: its runs start from that state)."""
    scene = load_scene(path, flag_table)
    command = drivers["float"].command(scene, "naive", init_only=scene.has_velocity)
    assert command[0] == str(drivers["float"].binary)
    flags = parse_command(command, flag_table)
    for key, value in scene.params.items():
        flag = next(flag for flag in flag_table if flag.scene_key == f"params.{key}")
        if value is None:  # no default (c0, cfl): left to the driver
            assert flag.key not in flags, key
            continue
        assert [float(v) for v in flags[flag.key]] == [value], key
    assert flags["scheme"] == [scene.scheme]
    assert flags["variant"] == ["naive"]
    assert flags["effects"] == [",".join(scene.effects) if scene.effects else "none"]
    assert flags["frame_count"] == [str(scene.run["frames"])]
    assert flags["steps_per_frame"] == [str(scene.run["steps_per_frame"])]
    assert ("steps" in flags) == (scene.run["steps"] is not None)
    boxes = [tuple(map(float, v.split(","))) for v in flags.get("box", [])]
    circles = [tuple(map(float, v.split(","))) for v in flags.get("circle", [])]
    assert boxes == [(*r.lo, *r.hi) for r in scene.fluid if isinstance(r, Box)]
    assert circles == [(*r.centre, r.radius) for r in scene.fluid if isinstance(r, Circle)]


def test_driver_command_steps_options_and_no_effects(tmp_path: Path, drivers, flag_table) -> None:
    text = 'name = "t"\neffects = []\n[run]\nsteps = 7\n[[fluid]]\ntype = "circle"\ncentre = [0, 0]\nradius = 0.3\n'
    scene = load_scene(write(tmp_path, text), flag_table)
    driver = drivers["float"]
    flags = parse_command(driver.command(scene, "naive"), flag_table)
    assert flags["effects"] == ["none"] and flags["steps"] == ["7"]
    assert parse_command(driver.command(scene, "naive", steps=None), flag_table)["steps"] == ["7"]
    command = driver.command(scene, "binned", steps=3, threads=2, init_only=True)
    flags = parse_command(command, flag_table)
    assert flags["steps"] == ["3"] and flags["variant"] == ["binned"] and flags["threads"] == ["2"]
    assert flags["init_only"] == []
    with_state = parse_command(driver.command(scene, "naive", initial_state=tmp_path / "s.npy"), flag_table)
    assert with_state["in"] == [str(tmp_path / "s.npy")] and "circle" not in with_state and "box" not in with_state
    with pytest.raises(KeyError, match="no_such_flag"):
        driver.command(scene, "naive", no_such_flag=1)


def test_numbers_round_trip_exactly(tmp_path: Path, drivers, flag_table) -> None:
    text = with_table("[params]\nh = 0.0123456789012345678\ndt = 3.3e-5\n")
    scene = load_scene(write(tmp_path, text), flag_table)
    flags = parse_command(drivers["float"].command(scene, "naive"), flag_table)
    assert float(flags["h"][0]) == scene.params["h"] and float(flags["dt"][0]) == 3.3e-5


def grid_count(scene) -> int:
    """Fill points of the union of the scene's regions, in double precision like bin/sph-double:
    lattice points (i hh, j hh), or under a cells fill the cell centres from the union's low
    corner; a point within 1e-6 hh (or of the region's size) of an edge counts as on it."""
    hh = scene.spacing
    bounds = [(region.lo, region.hi) if isinstance(region, Box) else
              ((region.centre[0] - region.radius, region.centre[1] - region.radius),
               (region.centre[0] + region.radius, region.centre[1] + region.radius)) for region in scene.fluid]
    cells = scene.flags.scheme(scene.scheme).fill == "cells"
    ox = min(lo[0] for lo, _ in bounds) + hh / 2 if cells else 0.0
    oy = min(lo[1] for lo, _ in bounds) + hh / 2 if cells else 0.0
    points = set()
    for region, ((x0, y0), (x1, y1)) in zip(scene.fluid, bounds):
        eps = 1e-6 * min(hh, x1 - x0, y1 - y0) if isinstance(region, Box) else 1e-6 * min(hh, region.radius)
        for i in range(math.floor((x0 - ox) / hh) - 1, math.ceil((x1 - ox) / hh) + 2):
            for j in range(math.floor((y0 - oy) / hh) - 1, math.ceil((y1 - oy) / hh) + 2):
                x, y = ox + i * hh, oy + j * hh
                if isinstance(region, Box):
                    inside = x0 - eps <= x < x1 - eps and y0 - eps <= y < y1 - eps
                else:
                    inside = math.hypot(x - region.centre[0], y - region.centre[1]) < region.radius - eps
                if inside:
                    points.add((i, j))
    return len(points)


@pytest.mark.parametrize("scheme", ["reference", "wcsph"])
def test_a_column_holds_its_lines_whatever_the_rounding(binaries, tmp_path: Path, scheme: str) -> None:
    """Issue 18: at dx = L / N the square column of side L holds exactly N lines a side (at
    h = 0.052 = 2.6 * 0.5/25 the half-open box used to take a 26th by rounding), and its
    particles, each standing for its dx cell, span L; at any other dx round(L/dx) cells under
    wcsph, the lattice's ceil(L/dx) lines under the reference."""
    side = 0.5
    factor = 2.6 if scheme == "wcsph" else 1.3
    spacings = [side / lines for lines in range(5, 131)] + [side / (lines + 0.3) for lines in range(5, 60, 7)]
    for dx in spacings:
        out = tmp_path / "init.npy"
        subprocess.run([str(binaries["double"]), "--scheme", scheme, "-s", repr(dx * factor),
                        "--spacing-factor", repr(factor), "--box", f"0,0,{side!r},{side!r}", "--effects",
                        "none", "--init-only", "--out", str(out)], check=True, capture_output=True, timeout=60)
        particles = np.load(out)
        xs, ys = np.unique(particles["x"]), np.unique(particles["y"])
        exact = side / dx
        lines = round(exact) if scheme == "wcsph" else math.ceil(exact - 1e-6)
        assert len(xs) == len(ys) == lines and len(particles) == lines**2, (scheme, dx, len(xs))
        if abs(exact - round(exact)) < 1e-9:
            assert xs.max() - xs.min() + dx == pytest.approx(side, rel=1e-12), (scheme, dx)
            assert ys.max() - ys.min() + dx == pytest.approx(side, rel=1e-12), (scheme, dx)
        if scheme == "wcsph":
            assert xs.min() == pytest.approx(dx / 2, rel=1e-12) and ys.min() == pytest.approx(dx / 2, rel=1e-12)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_initial_state_from_driver(tmp_path: Path, path: Path, drivers, flag_table) -> None:
    scene = load_scene(path, flag_table)
    out = tmp_path / "init.npy"
    result = drivers["double"].write_initial_state(scene, out)
    particles = load_particles(out)
    assert len(particles) == result["n"] == grid_count(scene)
    vx, vy = scene.initial_velocity(particles["x"], particles["y"])
    assert np.array_equal(particles["vx"], vx) and np.array_equal(particles["vy"], vy)
    assert scene.has_velocity == bool(np.any(vx != 0) or np.any(vy != 0))
    assert result["mass"] > 0
    if "walls" in scene.effects or "boundary_particles" in scene.effects:
        assert np.all((particles["x"] >= 0) & (particles["x"] <= 1))
        assert np.all((particles["y"] >= 0) & (particles["y"] <= 1))


def test_a_perturbed_fill_moves_each_particle_within_its_share(tmp_path: Path, drivers, flag_table) -> None:
    """perturb = f shifts each of the region's particles by f spacings times a uniform draw in
    [0, 1) per axis, the same at every call, and gives it the field at its new place; a second
    region without it stays on its lattice."""
    text = VALID.replace('"walls"]', "]") + "perturb = 0.3\ntaylor_green = 1.0\n" + (
        '[[fluid]]\ntype = "box"\nmin = [0.5, 0.0]\nmax = [1.0, 0.5]\n')
    scene = load_scene(write(tmp_path, text), flag_table)
    assert scene.has_perturbation
    lattice = drivers["double"].write_initial_state(dataclasses.replace(
        scene, fluid=tuple(dataclasses.replace(region, perturb=0.0) for region in scene.fluid)), tmp_path / "a.npy")
    moved = drivers["double"].write_initial_state(scene, tmp_path / "b.npy")
    assert lattice["n"] == moved["n"]
    before, after = load_particles(tmp_path / "a.npy"), load_particles(tmp_path / "b.npy")
    first = scene.fluid[0].holds(before["x"], before["y"], scene.spacing)
    shift_x = after["x"] - before["x"]
    shift_y = after["y"] - before["y"]
    limit = 0.3 * scene.spacing
    assert np.all((shift_x[first] >= 0) & (shift_x[first] < limit)) and np.all((shift_y[first] >= 0) & (shift_y[first] < limit))
    assert np.std(shift_x[first]) > limit / 10, "a random shift, not a constant one"
    assert np.all(shift_x[~first] == 0) and np.all(shift_y[~first] == 0)
    vx, vy = scene.initial_velocity(after["x"], after["y"])
    assert np.array_equal(after["vx"], vx) and np.array_equal(after["vy"], vy)
    again = drivers["double"].write_initial_state(scene, tmp_path / "c.npy")
    assert again["n"] == moved["n"] and np.array_equal(load_particles(tmp_path / "c.npy"), after)


def test_scene_with_velocities_needs_an_initial_state(tmp_path: Path, drivers, flag_table) -> None:
    """The driver fills at rest: a run of a scene with velocities from its regions alone is refused."""
    scene = load_scene(REPO / "scenes" / "elliptical_drop.toml", flag_table)
    with pytest.raises(HarnessInputError, match="initial velocities"):
        drivers["float"].command(scene, "naive")
    start = drivers["float"].initial_state(scene, tmp_path)
    assert start is not None and start.exists()
    particles = load_particles(start)
    assert np.allclose(particles["vx"], -100 * particles["x"]) and np.allclose(particles["vy"], 100 * particles["y"])
    assert drivers["float"].initial_state(load_scene(REPO / "scenes" / "dam_break.toml", flag_table), tmp_path) is None


def test_wcsph_scene_takes_the_scheme_s_defaults(flag_table) -> None:
    scene = load_scene(REPO / "scenes" / "dam_break_wcsph.toml", flag_table)
    assert scene.scheme == "wcsph" and scene.params["spacing_factor"] == 2.6
    assert load_scene(REPO / "scenes" / "dam_break.toml", flag_table).scheme == "reference"


def test_a_scheme_s_defaults_yield_to_the_keys_that_override_them(flag_table) -> None:
    """As in the driver: wcsph's cfl 0.2 unless the scene sets dt, its run time 1 unless it sets
    run.steps; the reference scheme has neither default."""
    from harness.scene import parse_scene

    def scene(scheme: str, params: dict, run: dict):
        return parse_scene({"name": "s", "scheme": scheme, "effects": ["gravity"], "params": params, "run": run,
                            "fluid": [{"type": "box", "min": [0.1, 0.1], "max": [0.3, 0.3]}]}, flag_table)

    default = scene("wcsph", {}, {})
    assert default.params["cfl"] == 0.2 and default.run["time"] == 1.0
    fixed = scene("wcsph", {"dt": 1e-4}, {"steps": 5})
    assert fixed.params["cfl"] is None and fixed.run["time"] is None and fixed.run["steps"] == 5
    reference = scene("reference", {}, {})
    assert reference.params["cfl"] is None and reference.run["time"] is None
