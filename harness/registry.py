"""The driver's variant registry, as `bin/sph --list-variants --json` prints
it: each variant's name, description and properties (variants/core/variant.h).
The harness chooses variants by these properties, never by name."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from harness.errors import HarnessInputError


class RegistryError(RuntimeError):
    """The driver's --list-variants output is not a registry this harness can read."""


@dataclass(frozen=True)
class VariantInfo:
    name: str
    description: str
    parallel: bool
    pair_visits: int
    reorders: bool       # the particle array's order changes during a run
    sorted_cells: bool   # its workspace is the sorted cell list, re-sorted every --sort-every steps
    cost_exponent: int
    oracle: bool
    recommended: bool    # bin/sph's default
    setup: bool


@dataclass(frozen=True)
class Registry:
    variants: tuple[VariantInfo, ...]

    @classmethod
    def from_json(cls, document: Any) -> Registry:
        try:
            variants = tuple(VariantInfo(**{field: entry[field] for field in VariantInfo.__dataclass_fields__})
                             for entry in document["variants"])
        except (KeyError, TypeError) as exc:
            raise RegistryError(f"not a variant registry: {exc}") from None
        if not variants:
            raise RegistryError("the driver registers no variant")
        return cls(variants)

    def __iter__(self) -> Iterator[VariantInfo]:
        return iter(self.variants)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(variant.name for variant in self.variants)

    def __getitem__(self, name: str) -> VariantInfo:
        for variant in self.variants:
            if variant.name == name:
                return variant
        raise KeyError(name)

    @property
    def oracle(self) -> VariantInfo:
        """The variant whose double build every variant is checked against."""
        return next((variant for variant in self.variants if variant.oracle), self.variants[0])

    @property
    def recommended(self) -> VariantInfo:
        """The variant bin/sph runs when none is named."""
        return next((variant for variant in self.variants if variant.recommended), self.oracle)

    @property
    def setup(self) -> VariantInfo:
        """The variant that makes initial states (fill and mass normalisation)."""
        return next((variant for variant in self.variants if variant.setup), self.oracle)

    def linear(self) -> tuple[str, ...]:
        """The variants whose work grows as n (cell lists), in registry order."""
        return tuple(variant.name for variant in self.variants if variant.cost_exponent == 1)

    def check(self, names: Iterable[str]) -> None:
        """HarnessInputError unless every name is registered."""
        unknown = [name for name in names if name not in self.names]
        if unknown:
            raise HarnessInputError(
                f"unknown variant {', '.join(map(repr, unknown))} (the driver knows: {', '.join(self.names)})")
