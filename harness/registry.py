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
class Traffic:
    """What one pass moves per particle: whole records, reals, 32-bit words, raw bytes."""

    records: float = 0
    reals: float = 0
    words: float = 0
    raw: float = 0

    @classmethod
    def from_json(cls, entry: Any) -> Traffic:
        return cls(float(entry["records"]), float(entry["reals"]), float(entry["words"]), float(entry["raw"]))

    def text(self) -> str:
        parts = [f"{amount:g} {unit}" for amount, unit in
                 ((self.records, "rec"), (self.reals, "real"), (self.words, "word"), (self.raw, "B")) if amount]
        return " + ".join(parts) or "0"


@dataclass(frozen=True)
class Pass:
    """One loop over every particle of a variant's step: what it reads (write-allocate reads
    included) and writes back per particle; `when` it runs ("always", "pairs", "no_pairs",
    "density_pairs": a pair effect in a scheme that sums its density, "tait", "tait_pairs");
    `per_sort`: once every --sort-every steps."""

    name: str
    read: Traffic
    write: Traffic
    when: str
    per_sort: bool

    @classmethod
    def from_json(cls, entry: Any) -> Pass:
        return cls(str(entry["name"]), Traffic.from_json(entry["read"]), Traffic.from_json(entry["write"]),
                   str(entry["when"]), bool(entry["per_sort"]))


@dataclass(frozen=True)
class MemoryModel:
    """A variant's roofline model, its row's (variants/core/variant.h, sph_memory_model)."""

    layout: str
    terms_per_candidate: bool
    lookup_flops: float
    prepare_flops: float
    note: str
    passes: tuple[Pass, ...]

    @classmethod
    def from_json(cls, entry: Any) -> MemoryModel:
        return cls(str(entry["layout"]), bool(entry["terms_per_candidate"]), float(entry["lookup_flops"]),
                   float(entry["prepare_flops"]), str(entry["note"]),
                   tuple(Pass.from_json(item) for item in entry["passes"]))


@dataclass(frozen=True)
class BuildFacts:
    """What one build says of itself for the roofline: sizeof(sph_particle), sizeof(real), an
    index word, and the flops of a candidate's distance and of the walls' escape test."""

    record_bytes: int
    real_bytes: int
    word_bytes: int
    distance_flops: float
    escape_flops: float

    @classmethod
    def from_json(cls, document: Any) -> BuildFacts:
        return cls(int(document["record_bytes"]), int(document["real_bytes"]), int(document["word_bytes"]),
                   float(document["flops"]["distance"]), float(document["flops"]["escape_test"]))


@dataclass(frozen=True)
class VariantInfo:
    name: str
    description: str
    parallel: bool
    pair_visits: int
    reorders: bool       # the particle array's order changes during a run
    sorted_cells: bool   # its workspace is the sorted cell list, re-sorted every --sort-every steps
    skin_lists: bool     # keeps neighbour lists of radius h (1 + --skin) across steps
    cost_exponent: int
    oracle: bool
    recommended: bool    # bin/sph's default
    setup: bool
    # Its acceleration's pair loops are vector code in every compiled case (tests/test_vector_code.py
    # reads their object code); a driver from before the trait says nothing: False.
    vector_pairs: bool = False
    memory: MemoryModel | None = None  # its roofline model (every registered variant has one)


_PLAIN_FIELDS = tuple(name for name in VariantInfo.__dataclass_fields__ if name != "memory")
# The traits added after the registry's JSON first shipped: an older driver's listing lacks them.
_LATER_FIELDS = ("vector_pairs",)


def _variant(entry: Any) -> VariantInfo:
    memory = entry.get("memory")
    return VariantInfo(**{field: entry[field] for field in _PLAIN_FIELDS
                          if field not in _LATER_FIELDS or field in entry},
                       memory=MemoryModel.from_json(memory) if memory else None)


@dataclass(frozen=True)
class Registry:
    variants: tuple[VariantInfo, ...]
    build: BuildFacts | None = None

    @classmethod
    def from_json(cls, document: Any) -> Registry:
        try:
            variants = tuple(_variant(entry) for entry in document["variants"])
            build = BuildFacts.from_json(document) if "record_bytes" in document else None
        except (KeyError, TypeError, ValueError) as exc:
            raise RegistryError(f"not a variant registry: {exc}") from None
        if not variants:
            raise RegistryError("the driver registers no variant")
        return cls(variants, build)

    def __iter__(self) -> Iterator[VariantInfo]:
        return iter(self.variants)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(variant.name for variant in self.variants)

    def get(self, name: str) -> VariantInfo | None:
        return next((variant for variant in self.variants if variant.name == name), None)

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

    def vectorised(self) -> tuple[str, ...]:
        """The variants whose acceleration's pair loops are vector code, in registry order."""
        return tuple(variant.name for variant in self.variants if variant.vector_pairs)

    def linear(self) -> tuple[str, ...]:
        """The variants whose work grows as n (cell lists), in registry order."""
        return tuple(variant.name for variant in self.variants if variant.cost_exponent == 1)

    def skinned(self) -> tuple[str, ...]:
        """The variants that keep neighbour lists with a skin across steps, in registry order."""
        return tuple(variant.name for variant in self.variants if variant.skin_lists)

    def check(self, names: Iterable[str]) -> None:
        """HarnessInputError unless every name is registered."""
        unknown = [name for name in names if name not in self.names]
        if unknown:
            raise HarnessInputError(
                f"unknown variant {', '.join(map(repr, unknown))} (the driver knows: {', '.join(self.names)})")
