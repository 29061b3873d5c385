"""The roofline (docs/roofline.md): a model of the flops and the DRAM bytes of
one particle-step of each variant, the machine's two roofs from the bench
study's triad and peak benchmarks (variants/bench/bench_machine.cc), and each
variant's measured point from an n sweep (and a thread sweep): its intensity
(flops / bytes), achieved GFLOP/s (flops per particle-step / ns per
particle-step), the attainable bound min(peak, intensity x bandwidth) and
the distance to it (attainable / achieved).

Flops come from the pair counts the kernels count themselves (candidates:
distances computed; interactions: pair terms evaluated), times the flops of
each term as written in variants/core/kernel.h (FLOPS_* below), plus the
per-particle work. Bytes come from LAYOUTS, a per-variant table of the passes
one step makes over the particles and what each pass streams. Nothing here
runs anything."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np
import pandas as pd

from harness.stats import median_interval
from harness.study import Study

# The bench study's kernels that measure the machine, not a variant.
MACHINE_KERNELS = ("triad", "peak_fma", "peak_scalar")

REAL_BYTES = {"float": 4, "double": 8}
WORD_BYTES = 4  # uint32 index arrays: bin of each particle, heads, cell keys, starts


def record_bytes(precision: str) -> int:
    """sizeof(sph_particle) (variants/core/state.h): 12 reals, the id and next (uint32)."""
    return 12 * REAL_BYTES[precision] + 2 * WORD_BYTES


# ---------------------------------------------------------------------------
# Flops, counted from variants/core/kernel.h as written: every + - * / and
# sqrt is one flop (a sqrt and a divide count one each); comparisons, selects,
# abs and max count none; a product of constants only is hoisted out of the
# loop and not counted; a subexpression written twice in one term counts once.

FLOPS_DISTANCE = 5  # per candidate: dx, dy, dx*dx, dy*dy, their sum

# Reference scheme, per pair term evaluated, i's share (a gather meets each
# pair from both sides); PAIR_ONCE_EXTRA: applying it to j as well.
FLOPS_REFERENCE = {
    "density": 5,            # z = h^2 - r^2; scale*z*z*z; rho_i +=
    "accel_common": 6,       # q = sqrt(r2)*inv_h; u = 1 - q; w0 = scale*u/(rho_i*rho_j)
    "pressure": 10,          # wp = w0*15k*(rho_i + rho_j - 2rho0)*u/q (6); fx, fy += wp*dx, wp*dy (4)
    "viscosity": 7,          # wv = w0*(-40mu) (1); fx, fy += wv*(v_i - v_j) (6)
    "accumulate": 2,         # sums ax, ay +=
}
PAIR_ONCE_EXTRA_REFERENCE = {"density": 1, "accumulate": 2}  # rho_j +=; a_j -= f

# wcsph, per pair term (one loop: the acceleration's, which also sums drho).
FLOPS_WCSPH = {
    "common": 13,            # fall = 1 - sqrt(r2)*inv_h (3); F = scale*fall^3 (3); v_ij (2);
                             # v.x (3); drho = m*v.x*F (2)
    "denominator": 1,        # r2 + eta2, shared by diffusion and viscosity
    "density_diffusion": 7,  # psi = (2 delta l c0 m)*F*r2/(r2 + eta2) (3); rho_i - rho_j (1);
                             # drho_i += psi*diff/rho_j (3)
    "pressure": 2,           # scalar += p_i/rho_i^2 + p_j/rho_j^2
    "viscosity": 6,          # mu = l*v.x/(r2 + eta2) (2); scalar -= (2 alpha c0)*mu/(rho_i + rho_j) (4)
    "force": 4,              # w = -m*scalar*F (2); fx, fy = w*dx, w*dy (2)
    "accumulate": 3,         # sums ax, ay, drho +=
}
PAIR_ONCE_EXTRA_WCSPH = {"density_diffusion": 2, "accumulate": 3}  # drho_j -= psi*diff/rho_i; a_j, drho_j

# Per particle and step, the shared code (variants/core/integrate.c, kernel.c).
FLOPS_PER_PARTICLE = {
    # leapfrog: vh += a*kick (2 x 2), v = vh + a*dt/2 (2 x 3), x += vh*dt (2 x 2); the
    # acceleration sums added to the record (2). The walls only compare (a reflection is rare).
    "reference": 16,
    # Tait p/rho^2 (9: rho/rho0, ^2, ^7 by 3 products, - 1, * B, rho^2, /); the sums into the
    # record (3); leapfrog of v and x (14) and of rho (rhoh += drho*kick, rho = rhoh + drho*dt/2: 5)
    "wcsph": 31,
}
# A boundary particle (wcsph) does the Tait term, the sums and the rho leapfrog only.
FLOPS_PER_BOUNDARY_PARTICLE = 17
# With the walls on, the escape test of each particle (variants/core/observe.h):
# |vx| + |vy|, times dt, and the box widened by that slack on both sides.
FLOPS_ESCAPE_TEST = 4

DEFAULT_EFFECTS = {
    "reference": ("gravity", "pressure", "viscosity", "walls"),
    "wcsph": ("gravity", "pressure", "viscosity", "density_diffusion", "boundary_particles"),
}
PAIR_EFFECTS = {"pressure", "viscosity", "density_diffusion", "boundary_particles"}


def pair_term_flops(scheme: str, effects: Iterable[str], pair_once: bool) -> dict[str, float]:
    """Flops of one pair term evaluated in each pass that evaluates them:
    {"density": ..., "accel": ...} (wcsph has no density pass)."""
    on = set(effects)
    if scheme == "wcsph":
        flops = FLOPS_WCSPH["common"] + FLOPS_WCSPH["force"] + FLOPS_WCSPH["accumulate"]
        if on & {"density_diffusion", "viscosity"}:
            flops += FLOPS_WCSPH["denominator"]
        for term in ("density_diffusion", "pressure", "viscosity"):
            if term in on:
                flops += FLOPS_WCSPH[term]
        if pair_once:
            flops += PAIR_ONCE_EXTRA_WCSPH["accumulate"]
            flops += PAIR_ONCE_EXTRA_WCSPH["density_diffusion"] if "density_diffusion" in on else 0
        return {"accel": float(flops)}
    density = FLOPS_REFERENCE["density"] + (PAIR_ONCE_EXTRA_REFERENCE["density"] if pair_once else 0)
    accel = FLOPS_REFERENCE["accumulate"] + (PAIR_ONCE_EXTRA_REFERENCE["accumulate"] if pair_once else 0)
    if on & {"pressure", "viscosity"}:
        accel += FLOPS_REFERENCE["accel_common"]
    for term in ("pressure", "viscosity"):
        if term in on:
            accel += FLOPS_REFERENCE[term]
    return {"density": float(density), "accel": float(accel)}


# ---------------------------------------------------------------------------
# Bytes: the DRAM traffic of one step if the particle arrays stream from
# memory in every pass (they are larger than the caches) while the caches
# hold the few neighbour cells a particle's pairs read. Each pass reads every
# particle's data it touches once and writes back what it dirties once; a
# pass that touches any field of an array-of-structs record moves the whole
# record (its cache lines); a write to a line the pass did not read first
# also reads it (write-allocate), counted among the reads.


@dataclass(frozen=True)
class Bytes:
    """records x sizeof(sph_particle) + reals x sizeof(real) + words x 4 + raw bytes."""

    records: float = 0
    reals: float = 0
    words: float = 0
    raw: float = 0

    def value(self, precision: str) -> float:
        return (self.records * record_bytes(precision) + self.reals * REAL_BYTES[precision]
                + self.words * WORD_BYTES + self.raw)

    def text(self) -> str:
        parts = [f"{amount:g} {unit}" for amount, unit in
                 ((self.records, "rec"), (self.reals, "real"), (self.words, "word"), (self.raw, "B")) if amount]
        return " + ".join(parts) or "0"


@dataclass(frozen=True)
class Pass:
    """One loop over every particle: what it reads (write-allocate reads included)
    and writes back per particle; `when` names the scheme or effect it runs under
    ("always"; "pairs": some pair effect on; "no_pairs"; "reference" and "wcsph_pairs": that
    scheme with a pair effect; "wcsph"; "walls");
    `every`: it runs once every this many steps (the sort)."""

    name: str
    read: Bytes
    write: Bytes = Bytes()
    when: str = "always"
    every: float = 1.0

    def runs(self, scheme: str, effects: set[str]) -> bool:
        pairs = bool(effects & PAIR_EFFECTS)
        return {"always": True, "pairs": pairs, "reference": pairs and scheme == "reference",
                "wcsph": scheme == "wcsph", "walls": "walls" in effects,
                "wcsph_pairs": pairs and scheme == "wcsph", "no_pairs": not pairs}[self.when]


# The default --sort-every (variants/core/variant.h); the studies do not record it.
SORT_EVERY = 200

_BBOX = Pass("bounding box (bins)", Bytes(records=1), when="pairs")
# insert: x, y read and `next` written in the record; bin_of written (write-allocate), head read and written
_INSERT = Pass("bin insert", Bytes(records=1, words=2), Bytes(records=1, words=2), when="pairs")
_DENSITY = Pass("density pairs", Bytes(records=1), Bytes(records=1), when="reference")
_DENSITY_START = Pass("density start", Bytes(records=1), Bytes(records=1), when="reference")
_ACCEL_START = Pass("accel start", Bytes(records=1), Bytes(records=1))
_ACCEL = Pass("accel pairs", Bytes(records=1), Bytes(records=1), when="pairs")
# one pass moves each particle, reflects it off the walls and checks it (variants/core/integrate.c)
_INTEGRATE = Pass("leapfrog + walls + stability check", Bytes(records=1), Bytes(records=1))
# the counting sort by bin: bin_of counted and read, records copied to the spare array
# (write-allocate), then the bins rebuilt (bounding box and insert again)
_SORT = Pass("counting sort + rebin", Bytes(records=4, words=4), Bytes(records=2, words=2),
             when="pairs", every=SORT_EVERY)
# the pair-once variants' seen flags: cleared (write-allocate), read and set in the pair pass
_SEEN_DENSITY = Pass("seen flags (density)", Bytes(raw=2), Bytes(raw=2), when="reference")
_SEEN_ACCEL = Pass("seen flags (accel)", Bytes(raw=2), Bytes(raw=2), when="pairs")


@dataclass(frozen=True)
class Layout:
    """What the roofline needs to know of a variant beyond its pair counts."""

    layout: str                  # "array of structs" or "structure of arrays"
    pair_visits: int             # 1: each pair applied to both particles; 2: a gather from both sides
    passes: tuple[Pass, ...]
    # "interaction": the pair terms run for pairs within h only (a branch); "candidate":
    # branch-free loops evaluate them for every candidate and select
    pair_terms_per: str = "interaction"
    lookup_flops: float = 11     # per particle and pair pass: the cell-list bin lookup
    prepare_flops: float = 4     # per particle and step: its bin, (x - x0)/w, (y - y0)/w
    note: str = ""
    assumed: bool = False        # the default row, for a variant this table does not know

    def passes_for(self, scheme: str, effects: set[str]) -> list[Pass]:
        return [p for p in self.passes if p.runs(scheme, effects)]


_CELL_LIST = (_BBOX, _INSERT, _DENSITY, _ACCEL_START, _ACCEL, _INTEGRATE)
_SORTED = _CELL_LIST + (_SORT,)
_SYMMETRIC = (_BBOX, _INSERT, _DENSITY_START, _SEEN_DENSITY, _DENSITY, _ACCEL_START, _SEEN_ACCEL, _ACCEL,
              _INTEGRATE, _SORT)

DEFAULT_LAYOUT = Layout("array of structs", 2, _CELL_LIST,
                        note="default: an array-of-structs cell list gathering from both sides, as binned",
                        assumed=True)

LAYOUTS: dict[str, Layout] = {
    "naive": Layout("array of structs", 1,
                    (_DENSITY_START, _DENSITY, _ACCEL_START, _ACCEL, _INTEGRATE),
                    lookup_flops=0, prepare_flops=0,
                    note="all pairs i < j: the j loop re-reads the array from cache (it fits the "
                         "last-level cache at every n the sweeps run it)"),
    "binned": Layout("array of structs", 2, _CELL_LIST, note="linked-list bins rebuilt every step"),
    "sorted": Layout("array of structs", 2, _SORTED, note="binned + the counting sort every 200 steps"),
    "symmetric": Layout("array of structs", 1, _SYMMETRIC,
                        note="sorted + the density start pass and the seen flags; pairs once"),
    "parallel3": Layout(
        "array of structs", 1,
        (
            _BBOX,
            # the parallel build (variants/core/bins.c): each particle's bin, a counting sort of
            # the indices by bin (order, cell starts), the lists threaded through order, the heads
            Pass("bin of each particle", Bytes(records=1, words=1), Bytes(words=1), when="pairs"),
            Pass("count", Bytes(words=2), Bytes(words=1), when="pairs"),
            Pass("place indices", Bytes(words=2), Bytes(words=1), when="pairs"),
            Pass("thread the lists", Bytes(records=1, words=3), Bytes(records=1), when="pairs"),
            Pass("bin heads", Bytes(words=3), Bytes(words=1), when="pairs"),
            _DENSITY_START, _SEEN_DENSITY, _DENSITY, _ACCEL_START, _SEEN_ACCEL, _ACCEL, _INTEGRATE,
            # the parallel sort: records gathered through order into the spare array, lists renumbered
            Pass("parallel counting sort", Bytes(records=3, words=3), Bytes(records=2, words=1), when="pairs",
                 every=SORT_EVERY),
        ),
        note="symmetric's pair loops, its bins built and sorted in parallel through index arrays"),
    "gather": Layout(
        "structure of arrays", 2,
        (
            # cell keys and the bounding box in one pass: x, y of the record; keys written
            Pass("cell keys + box", Bytes(records=1, words=1), Bytes(words=1), when="pairs"),
            # the counting sort's count: keys read, cell starts written
            Pass("count", Bytes(words=2), Bytes(words=1), when="pairs"),
            # each record to its sorted place (spare array: write-allocate) and x, y, vx, vy
            # into the arrays (write-allocate)
            Pass("scatter", Bytes(records=2, words=1, reals=4), Bytes(records=1, reals=4), when="pairs"),
            # wcsph: also rho and p/rho^2 into the arrays
            Pass("scatter rho, p/rho^2", Bytes(reals=2), Bytes(reals=2), when="wcsph_pairs"),
            # x, y read; rho written to its array (write-allocate) and the record; each particle's
            # neighbour list kept for the acceleration: its count and ~5 slots (the reference dam
            # break's ~4.4 neighbours; slot k of all particles is one column, write-allocate)
            Pass("density pairs", Bytes(records=1, reals=3, words=6), Bytes(records=1, reals=1, words=6),
                 when="reference"),
            # reference: the density's lists read back (count and ~5 slots)
            Pass("accel lists", Bytes(words=6), when="reference"),
            # x, y, vx, vy, rho read (wcsph: p/rho^2 too, below); ax, ay (drho) into the record
            Pass("accel pairs", Bytes(records=1, reals=5), Bytes(records=1), when="pairs"),
            Pass("accel p/rho^2", Bytes(reals=1), when="wcsph_pairs"),
            # with no pair effect the body force is set by the shared accel start
            Pass("accel start", Bytes(records=1), Bytes(records=1), when="no_pairs"),
            _INTEGRATE,
        ),
        lookup_flops=0,
        note="re-sorted by cell every step into x, y, vx, vy, rho (p/rho^2) arrays; neighbours listed "
             "(branch-free), then the pair terms over the list; the reference acceleration reuses "
             "the density's lists (variants/gather.c)"),
}


def layout_of(variant: str) -> Layout:
    return LAYOUTS.get(variant, DEFAULT_LAYOUT)


# ---------------------------------------------------------------------------
# One particle-step of a variant, from its pair counts.


@dataclass(frozen=True)
class StepModel:
    flops: float        # per fluid particle-step
    bytes: float        # per fluid particle-step
    candidates: float   # per fluid particle-step, as counted
    interactions: float

    @property
    def intensity(self) -> float:
        return self.flops / self.bytes if self.bytes > 0 else float("nan")


def _effects(value: Any, scheme: str) -> set[str]:
    if isinstance(value, (list, tuple, set)):
        return {str(v) for v in value}
    if isinstance(value, str) and value.strip():
        return {part.strip() for part in value.split(",") if part.strip()}
    return set(DEFAULT_EFFECTS.get(scheme, DEFAULT_EFFECTS["reference"]))


def step_model(variant: str, scheme: str, effects: Any, precision: str, n: float, steps: float,
               candidates: float, interactions: float, boundary_particles: float = 0) -> StepModel:
    """Flops and bytes per fluid particle-step of a run that counted `candidates`
    and `interactions` over `steps` timed steps of n fluid particles (and
    boundary_particles beside them, which the pair counts include)."""
    per_step = float(n) * float(steps)
    return particle_step_model(variant, scheme, effects, precision, float(candidates) / per_step,
                               float(interactions) / per_step, float(boundary_particles) / float(n))


def particle_step_model(variant: str, scheme: str, effects: Any, precision: str, candidates: float,
                        interactions: float, boundary_per_fluid: float = 0) -> StepModel:
    """The model from the counts per fluid particle-step (candidates, interactions) and the
    boundary particles per fluid particle."""
    scheme = scheme if scheme in DEFAULT_EFFECTS else "reference"
    on = _effects(effects, scheme)
    layout = layout_of(variant)
    particles = 1.0 + boundary_per_fluid  # particles in the arrays per fluid particle
    pairs = bool(on & PAIR_EFFECTS)
    terms = pair_term_flops(scheme, on, pair_once=layout.pair_visits == 1) if pairs else {}
    # The reference scheme's two pair passes meet the same candidates and interactions and
    # count both: each pass has half of the counts.
    share = 1.0 / len(terms) if terms else 0.0
    evaluated = candidates if layout.pair_terms_per == "candidate" else interactions
    flops = candidates * FLOPS_DISTANCE + sum(evaluated * share * value for value in terms.values())
    flops += FLOPS_PER_PARTICLE[scheme] + (FLOPS_ESCAPE_TEST if "walls" in on else 0)
    if scheme == "wcsph":
        flops += boundary_per_fluid * FLOPS_PER_BOUNDARY_PARTICLE
    if pairs:
        flops += particles * (layout.lookup_flops * len(terms) + layout.prepare_flops)
    traffic = particles * sum((p.read.value(precision) + p.write.value(precision)) / p.every
                              for p in layout.passes_for(scheme, on))
    return StepModel(flops, traffic, candidates, interactions)


def from_driver_record(record: dict[str, Any]) -> StepModel:
    """The model of one run from the driver's JSON line (docs/driver.md)."""
    return step_model(record["variant"], record.get("scheme", "reference"), record.get("effects"),
                      record.get("precision", "float"), record["n"], record["steps"],
                      record["pair_candidates"], record["pair_interactions"],
                      record.get("boundary_particles", 0) or 0)


# ---------------------------------------------------------------------------
# The roofs and the points.


def attainable(intensity: float | np.ndarray, peak: float, bandwidth: float) -> float | np.ndarray:
    """The roofline bound min(peak, intensity x bandwidth) (flops/s from flop/byte and bytes/s)."""
    return np.minimum(peak, np.asarray(intensity, dtype=float) * bandwidth)


def distance(attainable_rate: float, achieved_rate: float) -> float:
    """How far below its bound a point is: attainable / achieved (1 on the roof)."""
    return attainable_rate / achieved_rate if achieved_rate > 0 else float("inf")


def machine_roofs(study: Study | None) -> pd.DataFrame:
    """Per (kernel, precision, threads) of the bench study's triad and peak rows: the median
    rate (bytes/s for the triad, flops/s for the peaks) with its interval; empty without them."""
    columns = ["kernel", "precision", "threads", "rate", "low", "high", "samples", "n"]
    # A bench study from before the machine benchmarks has neither their rows nor their columns.
    if study is None or not {"kernel", "precision"} <= set(study.runs.columns):
        return pd.DataFrame(columns=columns)
    rows = study.ok_runs[study.ok_runs["kernel"].isin(MACHINE_KERNELS)]
    records = []
    for (kernel, precision, threads), group in rows.groupby(["kernel", "precision", "threads"], sort=True):
        column = "bytes_per_second" if kernel == "triad" else "flops_per_second"
        if column not in group:
            continue
        interval = median_interval(pd.to_numeric(group[column], errors="coerce").to_numpy(dtype=float))
        if not np.isfinite(interval.median):
            continue
        records.append(dict(kernel=kernel, precision=precision, threads=int(threads), rate=interval.median,
                            low=interval.low, high=interval.high, samples=interval.samples,
                            n=int(group["n"].iloc[0])))
    return pd.DataFrame(records, columns=columns)


def roof_at(roofs: pd.DataFrame, kernel: str, precision: str, threads: int) -> float:
    """The rate measured at the largest thread count <= threads (the machine's all-thread
    rate above it); NaN when not measured."""
    rows = roofs[(roofs["kernel"] == kernel) & ((roofs["precision"] == precision) | (kernel == "triad"))]
    if rows.empty:
        return float("nan")
    below = rows[rows["threads"] <= threads]
    chosen = below.loc[below["threads"].idxmax()] if not below.empty else rows.loc[rows["threads"].idxmin()]
    return float(chosen["rate"])


def _column(frame: pd.DataFrame, name: str, default: Any) -> pd.Series:
    return frame[name] if name in frame.columns else pd.Series(default, index=frame.index)


def measured_points(runs: pd.DataFrame, source: str, threads: str = "all") -> pd.DataFrame:
    """Per (variant, scheme, threads) at its largest n: medians over the repetitions of ns per
    particle-step and the pair counts per particle-step. threads="max" keeps only each variant's
    highest thread count within the cores (no oversubscribed runs)."""
    needed = {"variant", "n", "steps", "ns_per_particle_step", "pair_candidates", "pair_interactions"}
    columns = ["source", "variant", "scheme", "threads", "n", "effects", "precision", "boundary_particles",
               "samples", "ns_per_particle_step", "candidates_per_particle_step", "interactions_per_particle_step"]
    if runs.empty or not needed <= set(runs.columns):
        return pd.DataFrame(columns=columns)
    ok = runs[(runs["status"] == "ok") & (pd.to_numeric(runs["steps"], errors="coerce") > 0)].copy()
    ok["scheme"] = _column(ok, "scheme", "reference").fillna("reference")
    ok["effects"] = _column(ok, "effects", "").fillna("")
    ok["precision"] = _column(ok, "precision", "float").fillna("float")
    ok["boundary_particles"] = pd.to_numeric(_column(ok, "boundary_particles", 0), errors="coerce").fillna(0)
    if "oversubscribed" in ok.columns:
        ok = ok[~ok["oversubscribed"].astype(str).str.lower().eq("true")]
    for name in ("n", "steps", "threads", "ns_per_particle_step", "pair_candidates", "pair_interactions"):
        ok[name] = pd.to_numeric(ok[name], errors="coerce")
    records = []
    for (variant, scheme, count), group in ok.groupby(["variant", "scheme", "threads"], sort=True):
        at = group[group["n"] == group["n"].max()]
        per = at["n"] * at["steps"]
        records.append(dict(
            source=source, variant=variant, scheme=scheme, threads=int(count), n=int(at["n"].iloc[0]),
            effects=str(at["effects"].iloc[0]), precision=str(at["precision"].iloc[0]),
            boundary_particles=float(at["boundary_particles"].median()), samples=len(at),
            ns_per_particle_step=float(at["ns_per_particle_step"].median()),
            candidates_per_particle_step=float((at["pair_candidates"] / per).median()),
            interactions_per_particle_step=float((at["pair_interactions"] / per).median())))
    points = pd.DataFrame(records, columns=columns)
    if threads == "max" and not points.empty:
        top = points.groupby(["variant", "scheme"])["threads"].transform("max")
        points = points[(points["threads"] == top) & (points["threads"] > 1)]
    return points.reset_index(drop=True)


@dataclass(frozen=True)
class RooflineReport:
    roofs: pd.DataFrame          # machine_roofs
    points: pd.DataFrame         # one row per variant x scheme x threads, the table of the report
    precision: str               # of the points (the peak used)
    notes: list[str] = field(default_factory=list)

    @property
    def has_roofs(self) -> bool:
        return bool((self.roofs["kernel"] == "triad").any() and (self.roofs["kernel"] == "peak_fma").any())


POINT_COLUMNS = ["source", "variant", "layout", "scheme", "threads", "n", "flops_per_particle_step",
                 "bytes_per_particle_step", "intensity", "achieved_gflops", "peak_gflops", "bandwidth_gbs",
                 "attainable_gflops", "bound", "distance", "assumed_layout"]


def roofline_report(bench_study: Study | None, n_study: Study | None,
                    thread_study: Study | None = None) -> RooflineReport | None:
    """The roofs of the bench study and the points of the n sweep (every variant x scheme x
    thread count it ran, at its largest n) and of the thread sweep (its parallel variants at
    their highest thread count within the cores); None when there is neither a roof nor a point."""
    roofs = machine_roofs(bench_study)
    frames = []
    if n_study is not None:
        frames.append(measured_points(n_study.runs, "n sweep"))
    if thread_study is not None:
        frames.append(measured_points(thread_study.runs, "thread sweep", threads="max"))
    frames = [frame for frame in frames if not frame.empty]
    measured = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if roofs.empty and measured.empty:
        return None
    records = []
    for row in measured.itertuples(index=False):
        model = particle_step_model(row.variant, row.scheme, row.effects, row.precision,
                                    row.candidates_per_particle_step, row.interactions_per_particle_step,
                                    row.boundary_particles / row.n)
        achieved = model.flops / row.ns_per_particle_step  # flops per ns = GFLOP/s
        peak = roof_at(roofs, "peak_fma", row.precision, row.threads) / 1e9
        bandwidth = roof_at(roofs, "triad", row.precision, row.threads) / 1e9
        bound = float(attainable(model.intensity, peak, bandwidth))
        layout = layout_of(row.variant)
        records.append(dict(
            source=row.source, variant=row.variant, layout=layout.layout, scheme=row.scheme, threads=row.threads,
            n=row.n, flops_per_particle_step=model.flops, bytes_per_particle_step=model.bytes,
            intensity=model.intensity, achieved_gflops=achieved, peak_gflops=peak, bandwidth_gbs=bandwidth,
            attainable_gflops=bound,
            bound=("" if not np.isfinite(bound) else "memory" if model.intensity * bandwidth < peak else "compute"),
            distance=distance(bound, achieved) if np.isfinite(bound) else float("nan"),
            assumed_layout=layout.assumed))
    points = pd.DataFrame(records, columns=POINT_COLUMNS)
    precisions = sorted(set(measured["precision"])) if not measured.empty else ["float"]
    notes = []
    if len(precisions) > 1:
        notes.append(f"points of several precisions ({', '.join(precisions)}): each uses its own peak")
    notes += _warnings(roofs, points, bench_study, [s for s in (n_study, thread_study) if s is not None])
    return RooflineReport(roofs, points, precisions[0], notes)


def _cpu(study: Study) -> str | None:
    return (study.meta.get("machine") or {}).get("cpu_model")


def _warnings(roofs: pd.DataFrame, points: pd.DataFrame, bench_study: Study | None,
              point_studies: list[Study]) -> list[str]:
    """What makes a roof or a distance suspect: roofs and points from different machines, a
    roof lower at more threads (a busy machine), points above their roof."""
    notes = []
    if bench_study is not None and not roofs.empty:
        bench_cpu = _cpu(bench_study)
        for study in point_studies:
            if _cpu(study) and bench_cpu and _cpu(study) != bench_cpu:
                notes.append(f"the roofs were measured on {bench_cpu}, the points of `{study.folder.name}` on "
                             f"{_cpu(study)}: a different machine, so their distances mean little; rerun "
                             "`make bench` and `make sweep` on one machine")
    for (kernel, precision), rows in roofs.groupby(["kernel", "precision"]) if not roofs.empty else []:
        ordered = rows.sort_values("threads")
        if len(ordered) > 1 and ordered["rate"].iloc[-1] < ordered["rate"].iloc[0]:
            notes.append(f"{kernel} ({precision}) measured lower on {int(ordered['threads'].iloc[-1])} threads "
                         f"than on 1: the machine was busy (or the threads share a core); its roofs are low")
    above = points[points["distance"] < 1] if not points.empty else points
    if not above.empty:
        names = ", ".join(f"{r.variant} {r.scheme} {r.threads}t" for r in above.itertuples(index=False))
        notes.append(f"above the bound (distance < 1): {names}; the byte model counts DRAM traffic, which a "
                     "state that fits the caches does not make, or the roof was measured low")
    return notes
