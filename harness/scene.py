"""Scene files: parse and validate them against the driver's flag table.

A scene is a TOML file; docs/scenes.md gives the format and the shipped
scenes. Its keys are the harness's own (`name`, `description`, `fluid`) and
those the driver's flag table gives a scene key (harness/flags.py): the
top-level ones such as `effects`, every `params.KEY` and every `run.KEY`,
each validated by its flag's value kind and defaulting to its flag's
default. A parameter added to the driver's table is a scene key with no
change here.

Integers are accepted wherever a float is expected. Fill points are
`(i * hh, j * hh)` for integer i, j, so every region must hold at least one
of them. With "walls" or "boundary_particles" in effects the domain is the
box [0, 1]^2 and every region must lie inside it; without them the domain
is unbounded.

`scheme` (a top-level key, "reference" by default) picks the physics; the
effects must be the scheme's own (the flag table lists them), walls and
boundary_particles exclude each other, and a parameter whose default
depends on the scheme (`spacing_factor`) gets the scheme's.

A region may give its fluid a linear initial velocity, `velocity = [vx, vy]`
and `velocity_gradient = [[dvx/dx, dvx/dy], [dvy/dx, dvy/dy]]`:
v(p) = velocity + velocity_gradient . p at each particle's position p
(Monaghan's elliptical drop is v = (-100 x, 100 y)). The driver fills at
rest, so such a scene runs from an initial state that the harness writes
(harness/driver.py, Driver.initial_state).

Every problem raises one SceneError naming the file and the key, e.g.
`scenes/x.toml: params.h: must be > 0, got -0.1`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from harness.errors import HarnessInputError
from harness.files import is_safe_name
from harness.flags import COUNT_KINDS, REAL_KINDS, Flag, FlagTable, SceneKeys, Scheme, scene_name

OWN_TOP_KEYS = ("name", "description", "params", "run", "fluid")
PERIODIC_AXES = ("x", "y")
VELOCITY_KEYS = ("velocity", "velocity_gradient", "taylor_green")
START_KEYS = (*VELOCITY_KEYS, "perturb")
BOX_KEYS = ("type", "min", "max", *START_KEYS)
CIRCLE_KEYS = ("type", "centre", "radius", *START_KEYS)
# A perturbation below half a spacing keeps every particle nearest its own grid point, which
# is how the start's velocity and pressure find its region (Scene.initial_velocity).
PERTURB_LIMIT = 0.5
WALL_EFFECTS = ("walls", "boundary_particles")
# Sets the boundary particles' pressure (Adami et al. 2012): it needs them.
GENERALIZED_WALLS = ("generalized_walls", "boundary_particles")
# The effect that is the body force (the scheme rows name it; --list-flags).
BODY_FORCE = "gravity"
NO_VELOCITY = (0.0, 0.0)
NO_GRADIENT = ((0.0, 0.0), (0.0, 0.0))
UNIT_BOX = (0.0, 1.0)
# The driver's limits on a fill (variants/core/init.c) and on a particle's values
# (SPH_VALUE_LIMIT, core/npy.h), and its counts' type (long long).
FARTHEST_FILL_INDEX = 1e15
FILL_TOLERANCE = 1e-6  # SPH_FILL_TOLERANCE (core/params.h), of the spacing or the region's size
VALUE_LIMIT = 1e30
MOST_PARTICLES = 2**32 - 1
LARGEST_COUNT = 2**63 - 1


class SceneError(HarnessInputError):
    """A scene file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class Box:
    """Grid points with lo <= p < hi on both axes (the TOML keys min and max)."""

    lo: tuple[float, float]
    hi: tuple[float, float]
    velocity: tuple[float, float] = NO_VELOCITY
    velocity_gradient: tuple[tuple[float, float], tuple[float, float]] = NO_GRADIENT
    taylor_green: float = 0.0  # the amplitude U of a Taylor-Green vortex added (Scene.initial_velocity)
    perturb: float = 0.0  # a random shift of the fill, in spacings (Scene.perturbed_positions)

    def holds(self, x: np.ndarray, y: np.ndarray, spacing: float) -> np.ndarray:
        """The fill's own test (variants/core/init.c), its tolerance included."""
        eps = FILL_TOLERANCE * min(spacing, self.hi[0] - self.lo[0], self.hi[1] - self.lo[1])
        return (x >= self.lo[0] - eps) & (x < self.hi[0] - eps) & (y >= self.lo[1] - eps) & (y < self.hi[1] - eps)

    @property
    def corners(self) -> tuple[float, float, float, float]:
        return (*self.lo, *self.hi)


@dataclass(frozen=True)
class Circle:
    """Grid points with |p - centre| < radius."""

    centre: tuple[float, float]
    radius: float
    velocity: tuple[float, float] = NO_VELOCITY
    velocity_gradient: tuple[tuple[float, float], tuple[float, float]] = NO_GRADIENT
    taylor_green: float = 0.0
    perturb: float = 0.0

    def holds(self, x: np.ndarray, y: np.ndarray, spacing: float) -> np.ndarray:
        """The fill's own test (variants/core/init.c), its tolerance included."""
        radius = self.radius - FILL_TOLERANCE * min(spacing, self.radius)
        return (x - self.centre[0]) ** 2 + (y - self.centre[1]) ** 2 < radius**2

    @property
    def corners(self) -> tuple[float, float, float]:
        return (*self.centre, self.radius)


Region = Box | Circle
REGION_KINDS = {"box": Box, "circle": Circle}


@dataclass(frozen=True)
class Scene:
    """A validated scene. params and run hold every key of their section that the
    driver's table knows, with its default where the file is silent (run.steps:
    None unless set)."""

    name: str
    description: str
    effects: tuple[str, ...]
    params: Mapping[str, float]
    run: Mapping[str, int | None]
    fluid: tuple[Region, ...]
    scheme: str  # a scheme of the driver's table (the file's, or the --scheme default)
    periodic: tuple[str, ...] = ()  # the box's periodic axes, "x" and "y" (--periodic)
    path: Path | None = field(default=None, compare=False)
    flags: FlagTable | None = field(default=None, compare=False, repr=False)  # what validated it

    @property
    def spacing(self) -> float:
        """The fill grid spacing hh = h / spacing_factor."""
        return self.params["h"] / self.params["spacing_factor"]

    @property
    def has_velocity(self) -> bool:
        """Whether a region starts its fluid moving (then the harness writes the initial state)."""
        return any(region.velocity != NO_VELOCITY or region.velocity_gradient != NO_GRADIENT
                   or region.taylor_green != 0 for region in self.fluid)

    def regions_holding(self, x: np.ndarray, y: np.ndarray) -> Iterator[tuple[Region, np.ndarray]]:
        """Each fluid region with the mask of the points it holds first, as the driver's fill
        decided it: asked with the fill's own test on each point's grid position in double,
        not on the position the particle file rounded (a point on a box's lower edge rounds
        to just below it in float), nor on one a perturbation moved by under half a spacing."""
        free = np.ones(x.shape, dtype=bool)
        (ox, oy), spacing = fill_origin(self), self.spacing
        grid_x = ox + np.round((x - ox) / spacing) * spacing
        grid_y = oy + np.round((y - oy) / spacing) * spacing
        for region in self.fluid:
            mine = free & region.holds(grid_x, grid_y, spacing)
            yield region, mine
            free &= ~mine

    def initial_velocity(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """v(p) = velocity + velocity_gradient . p of the first region holding each point
        (regions_holding). A region's taylor_green = U adds the Taylor-Green vortex of the unit
        box, as PySPH's examples/taylor_green.py starts it: u = -U cos 2 pi x sin 2 pi y,
        v = U sin 2 pi x cos 2 pi y (harness/analysis/taylor_green.py, exact)."""
        vx, vy = np.zeros_like(x), np.zeros_like(y)
        for region, mine in self.regions_holding(x, y):
            (gxx, gxy), (gyx, gyy) = region.velocity_gradient
            vx[mine] = region.velocity[0] + gxx * x[mine] + gxy * y[mine]
            vy[mine] = region.velocity[1] + gyx * x[mine] + gyy * y[mine]
            if region.taylor_green:
                u = region.taylor_green
                px, py = 2 * np.pi * x[mine], 2 * np.pi * y[mine]
                vx[mine] += -u * np.cos(px) * np.sin(py)
                vy[mine] += u * np.sin(px) * np.cos(py)
        return vx, vy

    @property
    def has_perturbation(self) -> bool:
        """Whether a region's fill is shifted off its lattice (then the harness writes the
        initial state)."""
        return any(region.perturb != 0 for region in self.fluid)

    def perturbed_positions(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fill's points shifted as PySPH's examples/taylor_green.py --perturb shifts its
        lattice: by perturb spacings times a uniform draw in [0, 1) along each axis (seeded, so
        every run of a scene starts alike), in the first region holding each point, and
        wrapped into the box along its periodic axes. Below half a spacing, so each particle
        stays nearest its own grid point."""
        rng = np.random.default_rng(1)
        draw_x, draw_y = rng.random(x.shape), rng.random(y.shape)
        factor = np.zeros_like(x)
        for region, mine in self.regions_holding(x, y):
            factor[mine] = region.perturb * self.spacing
        moved_x, moved_y = x + factor * draw_x, y + factor * draw_y
        low, high = UNIT_BOX
        if "x" in self.periodic:
            moved_x = low + np.mod(moved_x - low, high - low)
        if "y" in self.periodic:
            moved_y = low + np.mod(moved_y - low, high - low)
        return moved_x, moved_y

    @property
    def has_pressure(self) -> bool:
        """Whether a region sets its fluid's initial pressure (a Taylor-Green vortex's)."""
        return any(region.taylor_green != 0 for region in self.fluid)

    def initial_pressure(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """p(p) of the first region holding each point, as initial_velocity finds it: a
        region's taylor_green = U sets the vortex's p = -rho0 U^2 (cos 4 pi x + cos 4 pi y)/4, as
        PySPH's examples/taylor_green.py starts it; 0 elsewhere."""
        p = np.zeros_like(x)
        for region, mine in self.regions_holding(x, y):
            if region.taylor_green:
                u = region.taylor_green
                p[mine] = -self.params["rho0"] * u * u * (np.cos(4 * np.pi * x[mine]) + np.cos(4 * np.pi * y[mine])) / 4
        return p

    def value_for(self, flag: Flag) -> Any:
        """What this scene gives the flag with a scene key: a number, the effects, or its regions."""
        assert flag.scene_key is not None
        section, key = flag.scene_key.rpartition(".")[0], scene_name(flag)
        if section == "params":
            return self.params[key]
        if section == "run":
            return self.run[key]
        if section == "fluid":
            return [region.corners for region in self.fluid if isinstance(region, REGION_KINDS[key])]
        return getattr(self, key)


def load_scene(path: Path, flags: FlagTable) -> Scene:
    """Read and validate a scene file; raises SceneError naming the file and key."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            table = tomllib.load(stream)
    except OSError as exc:
        raise SceneError(f"{path}: cannot read scene file: {exc.strerror or exc}") from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from exc
    except RecursionError:
        raise SceneError(f"{path}: not a scene: its arrays or tables nest too deeply to read") from None
    return parse_scene(table, flags, path)


def parse_scene(table: dict[str, Any], flags: FlagTable, path: Path | None = None) -> Scene:
    """Validate an already-parsed TOML table (the file name only labels errors)."""
    where = _where(path)
    keys = flags.scene_keys  # the one question asked of the flag table
    _check_keys(table, OWN_TOP_KEYS + tuple(keys.sections.get("", {})), "", where)
    scheme = _scheme(table, keys, where)
    scene = Scene(
        name=_name(table, where),
        description=_optional_str(table, "description", where),
        effects=_effects(table, keys.schemes[scheme], where),
        params=_section(_subtable(table, "params", where), keys.sections.get("params", {}), "params", scheme, where),
        run=_section(_subtable(table, "run", where), keys.sections.get("run", {}), "run", scheme, where),
        fluid=_fluid(table, tuple(keys.sections.get("fluid", {})), where),
        scheme=scheme,
        periodic=_periodic(table, where),
        path=path,
        flags=flags,
    )
    validate_geometry(scene)
    return scene


def with_params(scene: Scene, **changes: float) -> Scene:
    """A copy of `scene` with some params replaced, validated like a loaded scene."""
    where = _where(scene.path)
    assert scene.flags is not None, "a scene made by load_scene or parse_scene"
    by_key = scene.flags.scene_keys.sections.get("params", {})
    checked = {}
    for key, value in changes.items():
        if key not in by_key:
            raise SceneError(f"{where.label}: params.{key}: unknown key")
        checked[key] = _checked_value(by_key[key], value, f"params.{key}", where)
    params = MappingProxyType({**scene.params, **checked})
    changed = dataclasses.replace(scene, params=params)
    validate_geometry(changed)
    return changed


def with_effects(scene: Scene, effects: Sequence[str]) -> Scene:
    """A copy of `scene` simulating `effects` instead, validated like a loaded scene."""
    assert scene.flags is not None, "a scene made by load_scene or parse_scene"
    where = _where(scene.path)
    checked = _effects({"effects": list(effects)}, scene.flags.scene_keys.schemes[scene.scheme], where)
    changed = dataclasses.replace(scene, effects=checked)
    validate_geometry(changed)
    return changed


def scene_at_h(scene: Scene, h: float) -> Scene:
    """The scene at kernel radius h, its time step scaled with it, dt = dt_scene * h / h_scene:
    at a fixed geometry the pair accelerations grow like 1/h, so dt ~ h keeps a dt^2 / h,
    a step's displacement in units of h, the same at every resolution (the benchmarks use
    the same rule, sph_params_at_h in variants/core/params.h)."""
    return with_params(scene, h=h, dt=scene.params["dt"] * h / scene.params["h"])


# A fill point within this many spacings (or sizes of the region, where smaller) of a region's
# edge counts as on it (SPH_FILL_TOLERANCE, variants/core/params.h), so that rounding never adds
# or drops a line.
FILL_TOLERANCE = 1e-6


def fill_origin(scene: Scene) -> tuple[float, float]:
    """Where the scheme's fill grid starts (variants/core/init.c): the origin for the
    lattice, the first cell centre from the regions' low corner for cells."""
    assert scene.flags is not None, "a scene made by load_scene or parse_scene"
    if scene.flags.scene_keys.schemes[scene.scheme].fill != "cells":
        return (0.0, 0.0)
    lows = [region.lo if isinstance(region, Box) else (region.centre[0] - region.radius,
                                                        region.centre[1] - region.radius)
            for region in scene.fluid]
    return (min(low[0] for low in lows) + scene.spacing / 2, min(low[1] for low in lows) + scene.spacing / 2)


def region_has_grid_point(region: Region, spacing: float, origin: tuple[float, float] = (0.0, 0.0)) -> bool:
    """Whether any fill point (origin + i*spacing, origin + j*spacing) lies in `region`,
    as the driver's fill decides (within FILL_TOLERANCE spacings of an edge is on it)."""
    size = min(region.hi[0] - region.lo[0], region.hi[1] - region.lo[1]) if isinstance(region, Box) else region.radius
    eps = FILL_TOLERANCE * min(spacing, size)
    if isinstance(region, Box):
        return all(
            start + _first_index_at_or_above(lo - eps - start, spacing) * spacing < hi - eps
            for lo, hi, start in zip(region.lo, region.hi, origin)
        )
    return _circle_has_grid_point(region, spacing, origin, eps)


def validate_geometry(scene: Scene) -> None:
    """Regions must hold grid points, and lie in the unit box when walls are on; the fill must
    be one the driver can make (a normal spacing, regions within FARTHEST_FILL_INDEX spacings of
    the origin and within SPH_VALUE_LIMIT, fewer grid points than 32-bit ids), so that a scene
    that validates runs (variants/core/init.c, core/npy.h)."""
    where = _where(scene.path)
    spacing = scene.spacing
    if not spacing >= sys.float_info.min:
        raise where.error("params.h", f"gives a fill spacing h/spacing_factor = {spacing:g}, below the "
                                      f"smallest normal number; no grid can be laid at it")
    for index, region in enumerate(scene.fluid):
        _check_fill_reach(region, spacing, f"fluid[{index}]", where)
        _check_velocity_reach(region, f"fluid[{index}]", where)
    origin = fill_origin(scene)
    for index, region in enumerate(scene.fluid):
        key = f"fluid[{index}]"
        if not region_has_grid_point(region, spacing, origin):
            raise SceneError(
                f"{where.label}: {key}: holds no fill grid point at spacing "
                f"h/spacing_factor = {spacing:.6g}"
            )
        if any(effect in scene.effects for effect in WALL_EFFECTS) or scene.periodic:
            _check_inside_unit_box(region, key, where)


@dataclass(frozen=True)
class _Where:
    """The label (file name) that every error message starts with."""

    label: str

    def error(self, key: str, problem: str) -> SceneError:
        return SceneError(f"{self.label}: {key}: {problem}")


def _where(path: Path | None) -> _Where:
    return _Where(str(path) if path is not None else "<scene>")


def _check_keys(table: dict[str, Any], allowed: Sequence[str], prefix: str, where: _Where) -> None:
    for key in table:
        if key not in allowed:
            raise where.error(prefix + key, f"unknown key (allowed: {', '.join(allowed)})")


def _subtable(table: dict[str, Any], key: str, where: _Where) -> dict[str, Any]:
    value = table.get(key, {})
    if not isinstance(value, dict):
        raise where.error(key, "must be a table ([" + key + "])")
    return value


def _name(table: dict[str, Any], where: _Where) -> str:
    if "name" not in table:
        raise where.error("name", "missing")
    name = table["name"]
    if not is_safe_name(name):
        raise where.error("name", f"must be a non-empty string of letters, digits, '_' or '-', got {name!r}")
    return name


def _optional_str(table: dict[str, Any], key: str, where: _Where) -> str:
    value = table.get(key, "")
    if not isinstance(value, str):
        raise where.error(key, f"must be a string, got {value!r}")
    return value


def _scheme(table: dict[str, Any], keys: SceneKeys, where: _Where) -> str:
    scheme = table.get("scheme", keys.default_scheme)
    names = list(keys.schemes)
    if scheme not in names:
        raise where.error("scheme", f"must be one of {', '.join(names)}, got {scheme!r}")
    return str(scheme)


def _effects(table: dict[str, Any], row: Scheme, where: _Where) -> tuple[str, ...]:
    known, scheme = row.effects, row.name
    if "effects" not in table:
        raise where.error("effects", f"missing (a list from {', '.join(known)}, or [])")
    effects = table["effects"]
    if not isinstance(effects, list):
        raise where.error("effects", f"must be a list of strings, got {effects!r}")
    for effect in effects:
        if effect not in known:
            raise where.error("effects", f"unknown effect {effect!r} in the {scheme} scheme (known: {', '.join(known)})")
    if len(set(effects)) != len(effects):
        raise where.error("effects", f"lists an effect twice: {effects!r}")
    if all(effect in effects for effect in WALL_EFFECTS):
        raise where.error("effects", "walls and boundary_particles are two kinds of wall; choose one")
    if GENERALIZED_WALLS[0] in effects and GENERALIZED_WALLS[1] not in effects:
        raise where.error("effects", "generalized_walls sets the boundary particles' pressure: it needs "
                                     "boundary_particles")
    return tuple(effects)


def _section(table: dict[str, Any], by_key: Mapping[str, Flag], section: str, scheme: str,
             where: _Where) -> Mapping[str, Any]:
    """A [params] or [run] table: each key checked by its flag's kind, the scheme's defaults filled in
    (a scheme default the given keys override, as --dt overrides wcsph's --cfl, left out)."""
    _check_keys(table, tuple(by_key), section + ".", where)
    given = [by_key[key].name for key in table]
    values = {key: flag.default_for(scheme, given) for key, flag in by_key.items()}
    for key, value in table.items():
        values[key] = _checked_value(by_key[key], value, f"{section}.{key}", where)
    return MappingProxyType(values)


def _checked_value(flag: Flag, value: Any, label: str, where: _Where) -> float | int:
    if flag.kind in COUNT_KINDS:
        if isinstance(value, bool) or not isinstance(value, int):
            raise where.error(label, f"must be an integer, got {value!r}")
        if flag.kind == "count" and value <= 0:
            raise where.error(label, f"must be > 0, got {value!r}")
        if value < 0:
            raise where.error(label, f"must be >= 0, got {value!r}")
        if value > LARGEST_COUNT:
            raise where.error(label, f"must be at most {LARGEST_COUNT} (the driver's 64-bit counts), got {value}")
        return value
    if flag.kind not in REAL_KINDS:
        raise where.error(label, f"the driver's flag {flag.name} takes {flag.kind}, which no scene key can give")
    _check_real(value, label, where)
    if flag.kind == "positive_real" and not value > 0:
        raise where.error(label, f"must be > 0, got {value!r}")
    if flag.kind == "non_negative_real" and value < 0:
        raise where.error(label, f"must be >= 0, got {value!r}")
    if flag.kind == "factor_or_off" and not (value == 0 or value > 1):
        raise where.error(label, f"must be above 1 (or 0: off), got {value!r}")
    if value != 0 and abs(value) < sys.float_info.min:
        raise where.error(label, f"must be 0 or a normal number (at least {sys.float_info.min:g}), got {value!r}")
    return float(value)


def _fluid(table: dict[str, Any], kinds: tuple[str, ...], where: _Where) -> tuple[Region, ...]:
    regions = table.get("fluid")
    if regions is None:
        raise where.error("fluid", "missing: a scene needs at least one [[fluid]] region")
    if not isinstance(regions, list) or not all(isinstance(r, dict) for r in regions):
        raise where.error("fluid", "must be an array of tables ([[fluid]])")
    if not regions:
        raise where.error("fluid", "empty: a scene needs at least one [[fluid]] region")
    return tuple(_region(region, f"fluid[{index}]", kinds, where) for index, region in enumerate(regions))


def _region(table: dict[str, Any], key: str, kinds: tuple[str, ...], where: _Where) -> Region:
    kind = table.get("type")
    if kind not in kinds:
        allowed = " or ".join(f'"{name}"' for name in kinds)
        raise where.error(f"{key}.type", f"must be {allowed}, got {kind!r}")
    if kind == "box":
        _check_keys(table, BOX_KEYS, key + ".", where)
        lo = _pair(table, "min", key, where)
        hi = _pair(table, "max", key, where)
        for axis in range(2):
            if not hi[axis] > lo[axis]:
                raise where.error(f"{key}.max", f"must exceed min on every axis, got min {list(lo)} max {list(hi)}")
        return Box(lo, hi, *_start(table, key, where))
    _check_keys(table, CIRCLE_KEYS, key + ".", where)
    centre = _pair(table, "centre", key, where)
    radius = _required(table, "radius", key, where)
    _check_real(radius, f"{key}.radius", where)
    if not radius > 0:
        raise where.error(f"{key}.radius", f"must be > 0, got {radius!r}")
    return Circle(centre, float(radius), *_start(table, key, where))


def _start(table: dict[str, Any], key: str, where: _Where) -> tuple[Any, ...]:
    """A region's velocity, velocity_gradient, taylor_green amplitude and perturb."""
    perturb = table.get("perturb", 0.0)
    _check_real(perturb, f"{key}.perturb", where)
    if not 0 <= perturb < PERTURB_LIMIT:
        raise where.error(f"{key}.perturb", f"must be in [0, {PERTURB_LIMIT:g}) spacings, got {perturb!r}")
    return (*_velocity(table, key, where), float(perturb))


def _velocity(table: dict[str, Any], key: str, where: _Where) -> tuple[Any, ...]:
    """A region's velocity, velocity_gradient and taylor_green amplitude."""
    velocity = _pair(table, "velocity", key, where) if "velocity" in table else NO_VELOCITY
    vortex = table.get("taylor_green", 0.0)
    _check_real(vortex, f"{key}.taylor_green", where)
    if not abs(vortex) <= VALUE_LIMIT:
        raise where.error(f"{key}.taylor_green", f"must be within +-{VALUE_LIMIT:g}, got {vortex!r}")
    if "velocity_gradient" not in table:
        return velocity, NO_GRADIENT, float(vortex)
    rows = table["velocity_gradient"]
    label = f"{key}.velocity_gradient"
    if not isinstance(rows, list) or len(rows) != 2:
        raise where.error(label, f"must be [[dvx/dx, dvx/dy], [dvy/dx, dvy/dy]], got {rows!r}")
    return velocity, (_two_numbers(rows[0], label, where), _two_numbers(rows[1], label, where)), float(vortex)


def _periodic(table: dict[str, Any], where: _Where) -> tuple[str, ...]:
    """The periodic axes: a list of "x" and "y" ([] or absent: none). A periodic box holds its
    regions inside [0, 1]^2 and takes no walls (variants/core/periodic.h)."""
    axes = table.get("periodic", [])
    if not isinstance(axes, list) or not all(axis in PERIODIC_AXES for axis in axes) or len(set(axes)) != len(axes):
        raise where.error("periodic", f'must be a list of distinct axes from "x", "y", got {axes!r}')
    if axes and any(effect in WALL_EFFECTS for effect in table.get("effects", [])):
        raise where.error("periodic", "a periodic box takes neither walls nor boundary_particles: the walls "
                                      "line all four sides of the box")
    return tuple(axis for axis in PERIODIC_AXES if axis in axes)


def _required(table: dict[str, Any], name: str, key: str, where: _Where) -> Any:
    if name not in table:
        raise where.error(f"{key}.{name}", "missing")
    return table[name]


def _pair(table: dict[str, Any], name: str, key: str, where: _Where) -> tuple[float, float]:
    return _two_numbers(_required(table, name, key, where), f"{key}.{name}", where)


def _two_numbers(value: Any, label: str, where: _Where) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise where.error(label, f"must be a list of two numbers [x, y], got {value!r}")
    for item in value:
        _check_real(item, label, where)
    return (float(value[0]), float(value[1]))


def _check_real(value: Any, label: str, where: _Where) -> None:
    # bool is a subclass of int; `h = true` is a mistake, not 1.0.
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise where.error(label, f"must be a finite number, got {value!r}")


def _check_fill_reach(region: Region, spacing: float, key: str, where: _Where) -> None:
    if isinstance(region, Box):
        farthest = max(abs(value) for value in (*region.lo, *region.hi))
    else:
        farthest = max(abs(value) for value in region.centre) + region.radius
    if farthest > VALUE_LIMIT:
        raise where.error(key, f"reaches {farthest:g} from the origin, beyond the +-{VALUE_LIMIT:g} of a particle's "
                               f"coordinates")
    if farthest / spacing >= FARTHEST_FILL_INDEX:
        raise where.error(key, f"lies {farthest / spacing:.3g} fill spacings (h/spacing_factor = {spacing:g}) from "
                               f"the origin, beyond the driver's {FARTHEST_FILL_INDEX:g}: its grid indices would "
                               f"not be exact")
    width, height = ((region.hi[0] - region.lo[0], region.hi[1] - region.lo[1]) if isinstance(region, Box)
                     else (2 * region.radius, 2 * region.radius))
    points = (width / spacing + 3) * (height / spacing + 3)
    if points > MOST_PARTICLES:
        raise where.error(key, f"spans about {points:.3g} fill grid points at spacing {spacing:g}, more than "
                               f"32-bit ids can number")


def _check_velocity_reach(region: Region, key: str, where: _Where) -> None:
    """The initial velocity v + G p, largest at a corner of the region's bounding box (it is
    linear), must stay within SPH_VALUE_LIMIT once rounded to float, as the particle file
    holds it (1e30 itself rounds above it), or the driver refuses the file."""
    if region.velocity == NO_VELOCITY and region.velocity_gradient == NO_GRADIENT:
        return
    if isinstance(region, Box):
        xs, ys = (region.lo[0], region.hi[0]), (region.lo[1], region.hi[1])
    else:
        xs = (region.centre[0] - region.radius, region.centre[0] + region.radius)
        ys = (region.centre[1] - region.radius, region.centre[1] + region.radius)
    for axis, (base, (along_x, along_y)) in enumerate(zip(region.velocity, region.velocity_gradient)):
        fastest = max(abs(base + along_x * x + along_y * y) for x in xs for y in ys)
        with np.errstate(over="ignore"):
            stored = abs(float(np.float32(fastest)))
        if not stored <= VALUE_LIMIT:
            label = "velocity" if region.velocity_gradient == NO_GRADIENT else "velocity and velocity_gradient"
            raise where.error(f"{key}.{label}", f"gives the region a v{'xy'[axis]} of {fastest:g}, beyond the "
                                                f"+-{VALUE_LIMIT:g} a particle file may hold (in float)")


def _first_index_at_or_above(lo: float, spacing: float) -> int:
    """Smallest integer i with i*spacing >= lo, robust to rounding of lo/spacing."""
    index = math.ceil(lo / spacing)
    while (index - 1) * spacing >= lo:
        index -= 1
    while index * spacing < lo:
        index += 1
    return index


def _circle_has_grid_point(circle: Circle, spacing: float, origin: tuple[float, float], eps: float) -> bool:
    # Any open disc wider than the lattice's covering radius (spacing/sqrt 2)
    # holds a point; only small discs need a search, and that search is tiny.
    if circle.radius - eps > spacing:
        return True
    (cx, cy), (ox, oy) = circle.centre, origin
    r = circle.radius - eps
    if r <= 0:
        return False
    for i in range(math.floor((cx - r - ox) / spacing), math.ceil((cx + r - ox) / spacing) + 1):
        for j in range(math.floor((cy - r - oy) / spacing), math.ceil((cy + r - oy) / spacing) + 1):
            if (ox + i * spacing - cx) ** 2 + (oy + j * spacing - cy) ** 2 < r * r:
                return True
    return False


def _check_inside_unit_box(region: Region, key: str, where: _Where) -> None:
    lo_box, hi_box = UNIT_BOX
    if isinstance(region, Box):
        for name, point in (("min", region.lo), ("max", region.hi)):
            if not all(lo_box <= c <= hi_box for c in point):
                raise where.error(f"{key}.{name}", f"outside the box [0, 1]^2 of the walls or the periodic "
                                                   f"sides: {list(point)}")
        return
    cx, cy = region.centre
    r = region.radius
    if not (lo_box <= cx - r and cx + r <= hi_box and lo_box <= cy - r and cy + r <= hi_box):
        raise where.error(
            f"{key}.radius",
            f"circle centre {list(region.centre)} radius {r} reaches outside the box [0, 1]^2 of the walls or "
            f"the periodic sides",
        )
