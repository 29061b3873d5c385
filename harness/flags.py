"""The driver's flag table, as `bin/sph --list-flags` prints it.

The table lives once, in variants/driver/options.c. Each flag has a long
name, an optional short form, a value kind, a default (as the flag would
take it) and, for the flags a scene file sets, a scene key (`params.h`,
`run.frames`, `effects`, `fluid.box`, ...). The harness builds every command
line from this table and validates scene files against it, so a new flag or
scene parameter is written in the C table alone.

A flag's key is its long name without the dashes, `-` read as `_`
(`--sort-every` is `sort_every`); `FlagTable.arguments(sort_every=10)` is
`["--sort-every", "10"]`.

The table also names the physics schemes, each with the effects it defines,
its "all" and its traits; a flag whose default depends on the scheme carries
it in `scheme_defaults`, each with the flags that, given, keep the plain
default instead (`--spacing-factor` is 1.3, or 2.6 under wcsph; `--cfl` has
none, or 0.2 under wcsph unless `--dt` is given).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Any

REAL_KINDS = ("positive_real", "non_negative_real", "factor_or_off")
COUNT_KINDS = ("count", "non_negative_count")


class FlagTableError(RuntimeError):
    """The driver's --list-flags output is not a table this harness can read."""


@dataclass(frozen=True)
class Flag:
    name: str
    short: str | None
    kind: str
    metavar: str | None
    default: str | None
    scene_key: str | None
    help: str
    # scheme -> {"value": text, "unless": [flag names that, given, keep the plain default]}
    scheme_defaults: dict[str, dict[str, Any]] | None = None

    @property
    def key(self) -> str:
        return self.name.lstrip("-").replace("-", "_")

    @property
    def default_value(self) -> float | int | str | None:
        """The default read as the flag's kind (a number for the numeric kinds)."""
        return self.read(self.default)

    def default_for(self, scheme: str, given: Iterable[str] = ()) -> float | int | str | None:
        """The default under `scheme`, where the table gives the scheme its own and none of the
        flags (long names) its `unless` names is among `given`."""
        own = (self.scheme_defaults or {}).get(scheme)
        if own is None or set(own["unless"]) & set(given):
            return self.read(self.default)
        return self.read(own["value"])

    def read(self, text: str | None) -> float | int | str | None:
        """A value's text as this flag's kind would take it (reals and counts as numbers)."""
        if text is None:
            return None
        if self.kind in REAL_KINDS:
            return float(text)
        if self.kind in COUNT_KINDS:
            return int(text)
        return text

    def text(self, value: Any) -> str:
        """A value as this flag's argument; reals as the shortest text that reads back exactly."""
        if self.kind in REAL_KINDS:
            return repr(float(value))
        if self.kind in COUNT_KINDS:
            return str(int(value))
        if self.kind in ("effects", "axes"):
            return ",".join(value) if value else "none"
        if self.kind in ("box", "circle"):
            return ",".join(repr(float(item)) for item in value)
        return str(value)


@dataclass(frozen=True)
class FlopTerm:
    """One term of a scheme's pair flops (its variants/schemes/<name>/pair.h, SPH_FLOPS_*): the pass it
    runs in ("density" or "accel"), i's share, what applying it to j as well adds, the
    effects any of which switch it on (empty: always), and the square roots and divides among
    its flops (divides_once: what applying it to j as well adds)."""

    name: str
    pass_name: str
    flops: float
    pair_once_extra: float
    when: tuple[str, ...]
    sqrts: float = 0
    divides: float = 0
    divides_once: float = 0


@dataclass(frozen=True)
class Scheme:
    """A physics scheme, its row (variants/schemes/<name>/<name>.c): the effects it defines, what "all"
    means in it, how it fills its regions ("lattice": points (i dx, j dx); "cells": cell
    centres from the regions' low corner; variants/core/params.h) and its traits. The harness
    asks these, never the scheme's name."""

    name: str
    effects: tuple[str, ...]
    all: tuple[str, ...]
    fill: str = "lattice"
    description: str = ""
    sums_density: bool = True   # a density pass by summation (else drho/dt, integrated)
    tait: bool = False          # Tait's equation of state: p = B ((rho/rho0)^7 - 1)
    adaptive_dt: bool = False   # takes --cfl
    sound_speed: str = "sqrt(k)"
    knobs: tuple[str, ...] = ()  # the parameters only it reads (c0, alpha, delta)
    pair_flops: tuple[FlopTerm, ...] = ()
    particle_flops: float = 0       # per fluid particle and step
    boundary_particle_flops: float = 0
    particle_divides: float = 0     # per particle (fluid or boundary) and step
    # Its pressure is a field of its own, which a state read from a file starts from its
    # densities: p = c0^2 (rho - rho0) (the harness writes a scene's initial pressure so).
    pressure_from_density: bool = False


@dataclass(frozen=True)
class SceneKeys:
    """What a scene file may set, asked of the flag table once: each section's flags by their key
    in it ("" the top level, "params", "run", "fluid"), the schemes by name, and the default
    scheme."""

    sections: Mapping[str, Mapping[str, Flag]]
    schemes: Mapping[str, Scheme]
    default_scheme: str


@dataclass(frozen=True)
class FlagTable:
    flags: tuple[Flag, ...]
    effects: tuple[str, ...]
    schemes: tuple[Scheme, ...] = ()

    @classmethod
    def from_json(cls, document: Any) -> FlagTable:
        try:
            flags = tuple(Flag(**{field: entry.get(field) for field in Flag.__dataclass_fields__})
                          for entry in document["flags"])
            effects = tuple(str(name) for name in document["effects"])
            schemes = tuple(_scheme(str(name), entry) for name, entry in document["schemes"].items())
        except (KeyError, TypeError, AttributeError) as exc:
            raise FlagTableError(f"not a flag table: {exc}") from None
        return cls(flags, effects, schemes)

    @cached_property
    def scene_keys(self) -> SceneKeys:
        """Every scene key by section, and the schemes: the one question scene parsing asks."""
        sections: dict[str, dict[str, Flag]] = {}
        for flag in self.flags:
            if flag.scene_key is not None:
                sections.setdefault(_section(flag.scene_key), {})[scene_name(flag)] = flag
        return SceneKeys({name: MappingProxyType(keys) for name, keys in sections.items()},
                         MappingProxyType({scheme.name: scheme for scheme in self.schemes}),
                         str(self.by_key("scheme").default_value))

    def scheme(self, name: str) -> Scheme:
        for scheme in self.schemes:
            if scheme.name == name:
                return scheme
        raise KeyError(f"the driver has no scheme {name!r}")

    def __iter__(self) -> Iterator[Flag]:
        return iter(self.flags)

    def by_key(self, key: str) -> Flag:
        for flag in self.flags:
            if flag.key == key:
                return flag
        raise KeyError(f"the driver has no flag for {key!r}")

    def scene_flags(self, section: str) -> tuple[Flag, ...]:
        """The flags a scene sets in `section` (`params`, `run`, `fluid`; "" for top-level keys)."""
        return tuple(flag for flag in self.flags
                     if flag.scene_key is not None and _section(flag.scene_key) == section)

    def arguments(self, **values: Any) -> list[str]:
        """Command-line arguments for flags by key; a switch appears when its value is true,
        a value of None is left out."""
        arguments: list[str] = []
        for key, value in values.items():
            flag = self.by_key(key)
            if flag.kind == "switch":
                arguments += [flag.name] if value else []
            elif value is not None:
                arguments += [flag.name, flag.text(value)]
        return arguments


def _scheme(name: str, entry: Any) -> Scheme:
    flops = tuple(FlopTerm(str(term["name"]), str(term["pass"]), float(term["flops"]),
                           float(term["pair_once_extra"]), tuple(term["when"]), float(term["sqrts"]),
                           float(term["divides"]), float(term["divides_once"])) for term in entry["pair_flops"])
    return Scheme(name, tuple(entry["effects"]), tuple(entry["all"]), str(entry["fill"]), str(entry["description"]),
                  bool(entry["sums_density"]), bool(entry["tait"]), bool(entry["adaptive_dt"]),
                  str(entry["sound_speed"]), tuple(entry["knobs"]), flops, float(entry["particle_flops"]),
                  float(entry["boundary_particle_flops"]), float(entry["particle_divides"]),
                  bool(entry.get("pressure_from_density", False)))  # a driver from before edac lacks it


def scene_name(flag: Flag) -> str:
    """The key inside its scene section: `h` for `params.h`, `effects` for `effects`."""
    assert flag.scene_key is not None
    return flag.scene_key.rpartition(".")[2]


def _section(scene_key: str) -> str:
    return scene_key.rpartition(".")[0]
