"""Scene files: parse, validate, and turn into a driver command line.

A scene is a TOML file. Every key is listed here; any other key is an error.

    name = "dam_break"                 # required; letters, digits, '_' and '-'
    description = "..."                # optional
    effects = ["gravity", "pressure", "viscosity", "walls"]
                                       # required; any subset, [] for none
                                       # driver --effects a,b,... (or none)

    [params]                           # optional; each key optional, driver defaults shown
    h = 0.05                           # kernel radius (> 0)               driver -s
    dt = 1e-4                          # time step (> 0)                   driver -t
    rho0 = 1000.0                      # reference density (> 0)           driver -d
    k = 1000.0                         # bulk modulus (>= 0)               driver -k
    mu = 0.1                           # viscosity (>= 0)                  driver -v
    g = 9.8                            # gravity (>= 0, pulls towards -y)  driver -g
    spacing_factor = 1.3               # fill spacing hh = h / spacing_factor (> 0)
                                       #                                   driver --spacing-factor

    [run]                              # optional
    frames = 400                       # (> 0)                             driver -F
    steps_per_frame = 100              # (> 0)                             driver -f
    steps = 2000                       # optional (> 0); overrides frames * steps_per_frame
                                       #                                   driver --steps

    [[fluid]]                          # one or more; the fluid is their union
    type = "box"                       # grid points with min <= p < max, per axis
                                       # driver --box X0,Y0,X1,Y1
    min = [0.0, 0.0]
    max = [0.5, 0.5]

    [[fluid]]
    type = "circle"                    # grid points with |p - centre| < radius
                                       # driver --circle CX,CY,R
    centre = [0.5, 0.3]
    radius = 0.25

Integers are accepted wherever a float is expected. Fill points are
`(i * hh, j * hh)` for integer i, j, so every region must hold at least one
of them. With "walls" in effects the domain is the box [0, 1]^2 and every
region must lie inside it; without walls the domain is unbounded and regions
may be anywhere. The harness passes every parameter to the driver
explicitly, so a stored command line reproduces its run on its own.

Every problem raises one SceneError naming the file and the key, e.g.
`scenes/x.toml: params.h: must be > 0, got -0.1`.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.driver import run_driver

EFFECTS = ("gravity", "pressure", "viscosity", "walls")
TOP_KEYS = ("name", "description", "effects", "params", "run", "fluid")
RUN_KEYS = ("frames", "steps_per_frame", "steps")
BOX_KEYS = ("type", "min", "max")
CIRCLE_KEYS = ("type", "centre", "radius")
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-]+")
UNIT_BOX = (0.0, 1.0)


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class Params:
    """Physical and numerical parameters; defaults are the driver's."""

    h: float = 0.05
    dt: float = 1e-4
    rho0: float = 1000.0
    k: float = 1000.0
    mu: float = 0.1
    g: float = 9.8
    spacing_factor: float = 1.3

    @property
    def spacing(self) -> float:
        """The fill grid spacing hh."""
        return self.h / self.spacing_factor


# Parameters that must be > 0; the others (k, mu, g) only >= 0.
POSITIVE_PARAMS = ("h", "dt", "rho0", "spacing_factor")
PARAM_FLAGS = (
    ("h", "-s"),
    ("dt", "-t"),
    ("rho0", "-d"),
    ("k", "-k"),
    ("mu", "-v"),
    ("g", "-g"),
    ("spacing_factor", "--spacing-factor"),
)


@dataclass(frozen=True)
class RunLength:
    """How long the driver runs: frames * steps_per_frame, or `steps` when set."""

    frames: int = 400
    steps_per_frame: int = 100
    steps: int | None = None


@dataclass(frozen=True)
class Box:
    """Grid points with lo <= p < hi on both axes (the TOML keys min and max)."""

    lo: tuple[float, float]
    hi: tuple[float, float]


@dataclass(frozen=True)
class Circle:
    """Grid points with |p - centre| < radius."""

    centre: tuple[float, float]
    radius: float


Region = Box | Circle


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    effects: tuple[str, ...]
    params: Params
    run: RunLength
    fluid: tuple[Region, ...]
    path: Path | None = field(default=None, compare=False)


def load_scene(path: Path) -> Scene:
    """Read and validate a scene file; raises SceneError naming the file and key."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            table = tomllib.load(stream)
    except OSError as exc:
        raise SceneError(f"{path}: cannot read scene file: {exc.strerror or exc}") from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from exc
    return parse_scene(table, path)


def parse_scene(table: dict[str, Any], path: Path | None = None) -> Scene:
    """Validate an already-parsed TOML table (the file name only labels errors)."""
    where = _where(path)
    _check_keys(table, TOP_KEYS, "", where)
    scene = Scene(
        name=_name(table, where),
        description=_optional_str(table, "description", where),
        effects=_effects(table, where),
        params=_params(_subtable(table, "params", where), where),
        run=_run(_subtable(table, "run", where), where),
        fluid=_fluid(table, where),
        path=path,
    )
    validate_geometry(scene)
    return scene


def with_params(scene: Scene, **changes: float) -> Scene:
    """A copy of `scene` with some params replaced, validated like a loaded scene."""
    where = _where(scene.path)
    for key, value in changes.items():
        if key not in Params.__dataclass_fields__:
            raise SceneError(f"{where.label}: params.{key}: unknown key")
        _check_param(key, value, where)
    changed = dataclasses.replace(scene, params=dataclasses.replace(scene.params, **changes))
    validate_geometry(changed)
    return changed


def driver_command(
    scene: Scene,
    binary: Path,
    variant: str,
    steps: int | None = None,
    extra: Sequence[str] = (),
) -> list[str]:
    """The bin/sph command line that runs `scene`; `steps` overrides the scene's run length.

    Every parameter is passed explicitly, so the command alone reproduces the run
    even if the driver's defaults change.
    """
    command = [str(binary), "--variant", variant]
    for key, flag in PARAM_FLAGS:
        command += [flag, _number_text(getattr(scene.params, key))]
    command += ["--effects", ",".join(scene.effects) if scene.effects else "none"]
    command += ["-F", str(scene.run.frames), "-f", str(scene.run.steps_per_frame)]
    total = steps if steps is not None else scene.run.steps
    if total is not None:
        command += ["--steps", str(total)]
    for region in scene.fluid:
        command += _region_flags(region)
    return command + [str(item) for item in extra]


def write_initial_state(
    scene: Scene, binary: Path, path: Path, timeout: float = 600.0, variant: str = "naive"
) -> dict[str, Any]:
    """Have the driver fill the scene's regions and normalise the mass, writing `path`.

    Returns the driver's JSON line (n, mass, ...). The driver fills, so Python and
    C can never disagree on which grid points a region holds. `variant` computes
    the densities of the mass normalisation (naive's O(n^2) is slow at large n).
    """
    command = driver_command(scene, binary, variant, extra=["--init-only", "--out", str(path)])
    return run_driver(command, timeout)


def region_has_grid_point(region: Region, spacing: float) -> bool:
    """Whether any fill point (i*spacing, j*spacing) lies in `region`."""
    if isinstance(region, Box):
        return all(
            _first_index_at_or_above(lo, spacing) * spacing < hi for lo, hi in zip(region.lo, region.hi)
        )
    return _circle_has_grid_point(region, spacing)


def validate_geometry(scene: Scene) -> None:
    """Regions must hold grid points, and lie in the unit box when walls are on."""
    where = _where(scene.path)
    spacing = scene.params.spacing
    for index, region in enumerate(scene.fluid):
        key = f"fluid[{index}]"
        if not region_has_grid_point(region, spacing):
            raise SceneError(
                f"{where.label}: {key}: holds no fill grid point at spacing "
                f"h/spacing_factor = {spacing:.6g}"
            )
        if "walls" in scene.effects:
            _check_inside_unit_box(region, key, where)


def _region_flags(region: Region) -> list[str]:
    if isinstance(region, Box):
        values = (*region.lo, *region.hi)
        return ["--box", ",".join(_number_text(v) for v in values)]
    values = (*region.centre, region.radius)
    return ["--circle", ",".join(_number_text(v) for v in values)]


def _number_text(value: float) -> str:
    # repr is the shortest text that reads back to the same double.
    return repr(float(value))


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
    # The name becomes part of result folder names, so keep it file-name safe.
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise where.error("name", f"must be a non-empty string of letters, digits, '_' or '-', got {name!r}")
    return name


def _optional_str(table: dict[str, Any], key: str, where: _Where) -> str:
    value = table.get(key, "")
    if not isinstance(value, str):
        raise where.error(key, f"must be a string, got {value!r}")
    return value


def _effects(table: dict[str, Any], where: _Where) -> tuple[str, ...]:
    if "effects" not in table:
        raise where.error("effects", f"missing (a list from {', '.join(EFFECTS)}, or [])")
    effects = table["effects"]
    if not isinstance(effects, list):
        raise where.error("effects", f"must be a list of strings, got {effects!r}")
    for effect in effects:
        if effect not in EFFECTS:
            raise where.error("effects", f"unknown effect {effect!r} (known: {', '.join(EFFECTS)})")
    if len(set(effects)) != len(effects):
        raise where.error("effects", f"lists an effect twice: {effects!r}")
    return tuple(effects)


def _params(table: dict[str, Any], where: _Where) -> Params:
    _check_keys(table, tuple(Params.__dataclass_fields__), "params.", where)
    values = {}
    for key, value in table.items():
        _check_param(key, value, where)
        values[key] = float(value)
    return Params(**values)


def _check_param(key: str, value: Any, where: _Where) -> None:
    label = f"params.{key}"
    _check_real(value, label, where)
    if key in POSITIVE_PARAMS and not value > 0:
        raise where.error(label, f"must be > 0, got {value!r}")
    if value < 0:
        raise where.error(label, f"must be >= 0, got {value!r}")


def _run(table: dict[str, Any], where: _Where) -> RunLength:
    _check_keys(table, RUN_KEYS, "run.", where)
    for key, value in table.items():
        label = f"run.{key}"
        if isinstance(value, bool) or not isinstance(value, int):
            raise where.error(label, f"must be an integer, got {value!r}")
        if value <= 0:
            raise where.error(label, f"must be > 0, got {value!r}")
    return RunLength(**table)


def _fluid(table: dict[str, Any], where: _Where) -> tuple[Region, ...]:
    regions = table.get("fluid")
    if regions is None:
        raise where.error("fluid", "missing: a scene needs at least one [[fluid]] region")
    if not isinstance(regions, list) or not all(isinstance(r, dict) for r in regions):
        raise where.error("fluid", "must be an array of tables ([[fluid]])")
    if not regions:
        raise where.error("fluid", "empty: a scene needs at least one [[fluid]] region")
    return tuple(_region(region, f"fluid[{index}]", where) for index, region in enumerate(regions))


def _region(table: dict[str, Any], key: str, where: _Where) -> Region:
    kind = table.get("type")
    if kind == "box":
        _check_keys(table, BOX_KEYS, key + ".", where)
        lo = _pair(table, "min", key, where)
        hi = _pair(table, "max", key, where)
        for axis in range(2):
            if not hi[axis] > lo[axis]:
                raise where.error(f"{key}.max", f"must exceed min on every axis, got min {list(lo)} max {list(hi)}")
        return Box(lo, hi)
    if kind == "circle":
        _check_keys(table, CIRCLE_KEYS, key + ".", where)
        centre = _pair(table, "centre", key, where)
        radius = _required(table, "radius", key, where)
        _check_real(radius, f"{key}.radius", where)
        if not radius > 0:
            raise where.error(f"{key}.radius", f"must be > 0, got {radius!r}")
        return Circle(centre, float(radius))
    raise where.error(f"{key}.type", f"must be \"box\" or \"circle\", got {kind!r}")


def _required(table: dict[str, Any], name: str, key: str, where: _Where) -> Any:
    if name not in table:
        raise where.error(f"{key}.{name}", "missing")
    return table[name]


def _pair(table: dict[str, Any], name: str, key: str, where: _Where) -> tuple[float, float]:
    value = _required(table, name, key, where)
    label = f"{key}.{name}"
    if not isinstance(value, list) or len(value) != 2:
        raise where.error(label, f"must be a list of two numbers [x, y], got {value!r}")
    for item in value:
        _check_real(item, label, where)
    return (float(value[0]), float(value[1]))


def _check_real(value: Any, label: str, where: _Where) -> None:
    # bool is a subclass of int; `h = true` is a mistake, not 1.0.
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise where.error(label, f"must be a finite number, got {value!r}")


def _first_index_at_or_above(lo: float, spacing: float) -> int:
    """Smallest integer i with i*spacing >= lo, robust to rounding of lo/spacing."""
    index = math.ceil(lo / spacing)
    while (index - 1) * spacing >= lo:
        index -= 1
    while index * spacing < lo:
        index += 1
    return index


def _circle_has_grid_point(circle: Circle, spacing: float) -> bool:
    # Any open disc wider than the lattice's covering radius (spacing/sqrt 2)
    # holds a point; only small discs need a search, and that search is tiny.
    if circle.radius > spacing:
        return True
    cx, cy = circle.centre
    r = circle.radius
    for i in range(math.floor((cx - r) / spacing), math.ceil((cx + r) / spacing) + 1):
        for j in range(math.floor((cy - r) / spacing), math.ceil((cy + r) / spacing) + 1):
            if math.hypot(i * spacing - cx, j * spacing - cy) < r:
                return True
    return False


def _check_inside_unit_box(region: Region, key: str, where: _Where) -> None:
    lo_box, hi_box = UNIT_BOX
    if isinstance(region, Box):
        for name, point in (("min", region.lo), ("max", region.hi)):
            if not all(lo_box <= c <= hi_box for c in point):
                raise where.error(f"{key}.{name}", f"outside the walled box [0, 1]^2: {list(point)}")
        return
    cx, cy = region.centre
    r = region.radius
    if not (lo_box <= cx - r and cx + r <= hi_box and lo_box <= cy - r and cy + r <= hi_box):
        raise where.error(
            f"{key}.radius",
            f"circle centre {list(region.centre)} radius {r} reaches outside the walled box [0, 1]^2",
        )
