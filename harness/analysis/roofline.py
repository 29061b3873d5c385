"""The roofline (docs/roofline.md): a model of the flops, the square roots
and divides among them and the bytes of one particle-step of each variant,
the machine's roofs from the bench study's triads (one per memory level: L2,
L3, DRAM), peak and vector square root and divide benchmarks
(variants/bench/bench_machine.cc), and each variant's measured point from an
n sweep, a thread sweep and the ladder, of the bench study's machine: its
intensity (flops / bytes), achieved GFLOP/s (flops per particle-step / ns per
particle-step), its compute roof from its own instruction mix, the memory
level its working set fits (the caches of the bench study's machine record),
the attainable bound min(compute roof, intensity x that level's bandwidth)
and the distance to it (attainable / achieved).

Every number of the model is the driver's: flops come from the pair counts
the kernels count themselves (candidates: distances computed; interactions:
pair terms evaluated), times each scheme's flops per pair term
(`--list-flags`, each scheme's pair.h's SPH_FLOPS_*), plus the per-particle
work; bytes from each variant's memory model (`--list-variants --json`,
its row's sph_memory_model), with the build's sizeof(sph_particle) and
sizeof(real), and the re-sort's schedule the driver's default --sort-every
(the studies do not record it). No table here is keyed by a variant or a
scheme; a variant the driver does not describe gets no point, never a
default. Nothing here runs anything."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from harness.flags import FlagTable, Scheme
from harness.registry import BuildFacts, MemoryModel, Pass, Registry, Traffic, VariantInfo
from harness.analysis.stats import median_interval
from harness.study import Study

# The bench study's kernels that measure the machine, not a variant.
MACHINE_KERNELS = ("triad", "triad_l2", "triad_l3", "peak_fma", "peak_scalar", "peak_sqrt", "peak_div", "peak_vsqrt",
                   "peak_vdiv")
# The memory levels a point's working set may fit, fastest first, each with the triad that
# measures its bandwidth and the cache level of the machine record's list ("" for DRAM, which
# holds any working set).
MEMORY_LEVELS = (("L2", "triad_l2", "2"), ("L3", "triad_l3", "3"), ("DRAM", "triad", ""))
PAIR_EFFECTS = {"pressure", "viscosity", "density_diffusion", "boundary_particles"}


class RooflineModelError(RuntimeError):
    """The driver did not describe what the model needs (an older build)."""


def traffic_bytes(traffic: Traffic, build: BuildFacts) -> float:
    """records x sizeof(sph_particle) + reals x sizeof(real) + words x 4 + raw bytes, of one build."""
    return (traffic.records * build.record_bytes + traffic.reals * build.real_bytes
            + traffic.words * build.word_bytes + traffic.raw)


def working_set_bytes(step: Pass, build: BuildFacts) -> float:
    """The bytes per particle a pass touches, each kind of data once: the larger of what it reads
    and writes of each (a pass that reads and writes the records touches them once; the reads
    already count a written array's write-allocate read)."""
    read, write = step.read, step.write
    return traffic_bytes(Traffic(max(read.records, write.records), max(read.reals, write.reals),
                                 max(read.words, write.words), max(read.raw, write.raw)), build)


def pass_runs(step: Pass, scheme: Scheme, effects: set[str]) -> bool:
    """Whether a pass runs under the scheme's traits and the effects on."""
    pairs = bool(effects & PAIR_EFFECTS)
    return {"always": True, "pairs": pairs, "no_pairs": not pairs,
            "density_pairs": pairs and scheme.sums_density, "tait": scheme.tait,
            "tait_pairs": pairs and scheme.tait}[step.when]


def pair_term_counts(scheme: Scheme, effects: set[str] | tuple[str, ...], pair_once: bool,
                     count: str = "flops") -> dict[str, float]:
    """The flops (count="flops"), or the square roots ("sqrts") or divides ("divides") among
    them, of one pair term evaluated in each pass that evaluates them, from the scheme's row:
    {"density": ..., "accel": ...} (a scheme that integrates its density has no density pass)."""
    on = set(effects)
    passes: dict[str, float] = {}
    for term in scheme.pair_flops:
        if term.pass_name == "density" and not scheme.sums_density:
            continue
        passes.setdefault(term.pass_name, 0.0)
        if term.when and not on & set(term.when):
            continue
        passes[term.pass_name] += {
            "flops": term.flops + (term.pair_once_extra if pair_once else 0),
            "sqrts": term.sqrts,
            "divides": term.divides + (term.divides_once if pair_once else 0)}[count]
    return passes


def pair_term_flops(scheme: Scheme, effects: set[str] | tuple[str, ...], pair_once: bool) -> dict[str, float]:
    """Flops of one pair term in each pass that evaluates them (pair_term_counts)."""
    return pair_term_counts(scheme, effects, pair_once, "flops")


@dataclass(frozen=True)
class StepModel:
    flops: float        # per fluid particle-step
    bytes: float        # per fluid particle-step
    candidates: float   # per fluid particle-step, as counted
    interactions: float
    sqrts: float = 0    # the square roots among the flops, per fluid particle-step
    divides: float = 0  # the divides among them
    # The distinct bytes of the step's largest pass per fluid particle (working_set_bytes), a
    # lower bound of what a step touches: the passes mostly share the records.
    working_set: float = 0

    @property
    def intensity(self) -> float:
        return self.flops / self.bytes if self.bytes > 0 else float("nan")


def _effects(value: Any, scheme: Scheme) -> set[str]:
    if isinstance(value, (list, tuple, set)):
        return {str(v) for v in value}
    if isinstance(value, str) and value.strip():
        return {part.strip() for part in value.split(",") if part.strip()}
    return set(scheme.all)


@dataclass(frozen=True)
class RooflineModel:
    """What the driver says the model needs: its schemes (flops per pair term and particle),
    its variants (memory models, pair visits) and each build's sizes, by precision."""

    schemes: Mapping[str, Scheme]
    registry: Registry
    builds: Mapping[str, BuildFacts]
    sort_every: int
    default_scheme: str  # the rows of a study from before the scheme column ran it

    @classmethod
    def from_driver(cls, flags: FlagTable, registries: Mapping[str, Registry]) -> RooflineModel:
        """From the flag table and the registry of each build ({"float": ..., "double": ...})."""
        builds = {precision: registry.build for precision, registry in registries.items()}
        missing = [precision for precision, build in builds.items() if build is None]
        if missing or not builds:
            raise RooflineModelError(f"the {', '.join(missing) or 'given'} build does not describe its records "
                                     "(an older driver): rebuild it")
        first = next(iter(registries.values()))
        return cls({scheme.name: scheme for scheme in flags.schemes}, first,
                   {precision: build for precision, build in builds.items() if build is not None},
                   int(flags.by_key("sort_every").default_value or 1), str(flags.by_key("scheme").default_value))

    def variant(self, name: str) -> VariantInfo | None:
        """The variant and its memory model, or None where the driver has none of them."""
        info = self.registry.get(name)
        return info if info is not None and info.memory is not None else None

    def layout(self, name: str) -> MemoryModel:
        info = self.variant(name)
        if info is None or info.memory is None:
            raise KeyError(f"the driver has no memory model of variant {name!r}")
        return info.memory

    def particle_step(self, variant: str, scheme: str, effects: Any, precision: str, candidates: float,
                      interactions: float, boundary_per_fluid: float = 0, list_candidates: float = 0) -> StepModel:
        """The model from the counts per fluid particle-step (candidates, interactions, and the
        candidates the list builds checked, which no pair term follows) and the boundary
        particles per fluid particle."""
        info = self.variant(variant)
        if info is None or info.memory is None:
            raise KeyError(f"the driver has no memory model of variant {variant!r}")
        row, build, memory = self.schemes[scheme], self.builds[precision], info.memory
        on = _effects(effects, row)
        particles = 1.0 + boundary_per_fluid  # particles in the arrays per fluid particle
        pairs = bool(on & PAIR_EFFECTS)
        pair_once = info.pair_visits == 1
        terms = pair_term_flops(row, on, pair_once) if pairs else {}
        # A scheme with two pair passes meets the same candidates and interactions in both and
        # counts both: each pass has half of the counts.
        share = 1.0 / len(terms) if terms else 0.0
        evaluated = candidates - list_candidates if memory.terms_per_candidate else interactions

        def per_step(count: str) -> float:
            values = pair_term_counts(row, on, pair_once, count).values() if pairs else ()
            return sum(evaluated * share * value for value in values)

        flops = candidates * build.distance_flops + per_step("flops")
        sqrts = per_step("sqrts")
        divides = per_step("divides") + particles * row.particle_divides
        flops += row.particle_flops + (build.escape_flops if "walls" in on else 0)
        flops += boundary_per_fluid * row.boundary_particle_flops
        if pairs:
            flops += particles * (memory.lookup_flops * len(terms) + memory.prepare_flops)
        running = [step for step in memory.passes if pass_runs(step, row, on)]
        traffic = particles * sum(
            (traffic_bytes(step.read, build) + traffic_bytes(step.write, build)) / (self.sort_every if step.per_sort else 1)
            for step in running)
        every_step = [step for step in running if not step.per_sort] or running
        largest = max((working_set_bytes(step, build) for step in every_step), default=0.0)
        return StepModel(flops, traffic, candidates, interactions, sqrts, divides, particles * largest)

    def step(self, variant: str, scheme: str, effects: Any, precision: str, n: float, steps: float,
             candidates: float, interactions: float, boundary_particles: float = 0,
             list_candidates: float = 0) -> StepModel:
        """Flops and bytes per fluid particle-step of a run that counted `candidates` (of them
        `list_candidates` in its list builds) and `interactions` over `steps` timed steps of n
        fluid particles (and boundary_particles beside them, which the pair counts include)."""
        per_step = float(n) * float(steps)
        return self.particle_step(variant, scheme, effects, precision, float(candidates) / per_step,
                                  float(interactions) / per_step, float(boundary_particles) / float(n),
                                  float(list_candidates) / per_step)

    def from_driver_record(self, record: dict[str, Any]) -> StepModel:
        """The model of one run from the driver's JSON line (docs/driver.md)."""
        return self.step(record["variant"], record["scheme"], record.get("effects"), record["precision"],
                         record["n"], record["steps"], record["pair_candidates"], record["pair_interactions"],
                         record.get("boundary_particles", 0) or 0, record.get("list_candidates", 0) or 0)


# ---------------------------------------------------------------------------
# The roofs and the points.


def attainable(intensity: float | np.ndarray, peak: float, bandwidth: float) -> float | np.ndarray:
    """The roofline bound min(peak, intensity x bandwidth) (flops/s from flop/byte and bytes/s)."""
    return np.minimum(peak, np.asarray(intensity, dtype=float) * bandwidth)


def instruction_mix_roof(step: StepModel, fma_peak: float, sqrt_rate: float, divide_rate: float) -> float:
    """The compute roof of the step's own instruction mix, in the rates' unit (flops/s from
    flops/s and square roots and divides per second): its flops over the least time the machine
    needs for them, max(other flops / FMA peak, sqrts / sqrt rate + divides / divide rate). One
    divider unit computes both square roots and divides, beside the FMA pipes; every other flop
    is counted at the FMA peak's rate, which only contracted FMAs reach, so the roof is an upper
    bound. NaN where a rate is not measured."""
    rates = (fma_peak, sqrt_rate, divide_rate)
    if not all(np.isfinite(rate) and rate > 0 for rate in rates):
        return float("nan")
    others = max(step.flops - step.sqrts - step.divides, 0.0)
    seconds = max(others / fma_peak, step.sqrts / sqrt_rate + step.divides / divide_rate)
    return step.flops / seconds if seconds > 0 else float("nan")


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
        column = "bytes_per_second" if kernel.startswith("triad") else "flops_per_second"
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
    rows = roofs[(roofs["kernel"] == kernel) & ((roofs["precision"] == precision) | kernel.startswith("triad"))]
    if rows.empty:
        return float("nan")
    below = rows[rows["threads"] <= threads]
    chosen = below.loc[below["threads"].idxmax()] if not below.empty else rows.loc[rows["threads"].idxmin()]
    return float(chosen["rate"])


def cache_capacities(study: Study | None) -> dict[str, tuple[float, int]]:
    """The caches of the machine record of a study (provenance.cpu_caches): per level ("2",
    "3") its size in bytes and how many logical CPUs share one (1 where the record is older
    than the field: L2s are private to a core on the x86 machines this runs on); data and
    unified caches only."""
    found: dict[str, tuple[float, int]] = {}
    caches = ((study.meta.get("machine") or {}).get("caches") or []) if study is not None else []
    for cache in caches:
        if str(cache.get("type", "")).lower() == "instruction":
            continue
        size = _bytes(str(cache.get("size", "")))
        if size > 0:
            found[str(cache.get("level", ""))] = (size, max(int(cache.get("shared_by", 1) or 1), 1))
    return found


def _bytes(text: str) -> float:
    """A sysfs cache size ("1024K", "32M") in bytes; 0 when unreadable."""
    match = re.fullmatch(r"\s*(\d+)\s*([KMG]?)i?B?\s*", text, flags=re.IGNORECASE)
    if not match:
        return 0.0
    return float(match[1]) * {"": 1, "K": 2**10, "M": 2**20, "G": 2**30}[match[2].upper()]


def memory_level(working_set: float, threads: int, caches: Mapping[str, tuple[float, int]],
                 roofs: pd.DataFrame) -> tuple[str, str]:
    """(level, triad kernel) of the fastest memory level that holds `working_set` bytes on
    `threads` threads and whose bandwidth the bench study measured: an L2 holds its size times
    the threads' share of them (each thread its own core), an L3 its size; DRAM holds any."""
    for level, kernel, cache in MEMORY_LEVELS:
        measured = not roofs.empty and (roofs["kernel"] == kernel).any()
        if not cache:
            return level, kernel
        if cache not in caches or not measured:
            continue
        size, sharing = caches[cache]
        capacity = size * max(threads / sharing, 1.0) if cache == "2" else size
        if working_set <= capacity:
            return level, kernel
    return MEMORY_LEVELS[-1][0], MEMORY_LEVELS[-1][1]


def _column(frame: pd.DataFrame, name: str, default: Any) -> pd.Series:
    return frame[name] if name in frame.columns else pd.Series(default, index=frame.index)


def measured_points(runs: pd.DataFrame, source: str, default_scheme: str, threads: str = "all") -> pd.DataFrame:
    """Per (variant, scheme, threads) at its largest n: medians over the repetitions of ns per
    particle-step and the pair counts per particle-step. threads="max" keeps only each variant's
    highest thread count within the cores (no oversubscribed runs). Rows of a study from before
    the scheme column ran `default_scheme`."""
    needed = {"variant", "n", "steps", "ns_per_particle_step", "pair_candidates", "pair_interactions"}
    columns = ["source", "variant", "scheme", "threads", "n", "effects", "precision", "boundary_particles",
               "samples", "ns_per_particle_step", "candidates_per_particle_step", "interactions_per_particle_step",
               "list_candidates_per_particle_step"]
    if runs.empty or not needed <= set(runs.columns):
        return pd.DataFrame(columns=columns)
    ok = runs[(runs["status"] == "ok") & (pd.to_numeric(runs["steps"], errors="coerce") > 0)].copy()
    ok["scheme"] = _column(ok, "scheme", default_scheme).fillna(default_scheme)
    ok["effects"] = _column(ok, "effects", "").fillna("")
    ok["precision"] = _column(ok, "precision", "float").fillna("float")
    ok["boundary_particles"] = pd.to_numeric(_column(ok, "boundary_particles", 0), errors="coerce").fillna(0)
    if "oversubscribed" in ok.columns:
        ok = ok[~ok["oversubscribed"].astype(str).str.lower().eq("true")]
    # A study from before the column: NaN, which the model reads as none and says so, unless
    # the run built no list in its timed steps (then there were none).
    ok["list_candidates"] = _column(ok, "list_candidates", float("nan"))
    for name in ("n", "steps", "threads", "ns_per_particle_step", "pair_candidates", "pair_interactions",
                 "list_candidates"):
        ok[name] = pd.to_numeric(ok[name], errors="coerce")
    no_builds = pd.to_numeric(_column(ok, "list_builds", float("nan")), errors="coerce") == 0
    ok.loc[ok["list_candidates"].isna() & no_builds, "list_candidates"] = 0.0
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
            interactions_per_particle_step=float((at["pair_interactions"] / per).median()),
            list_candidates_per_particle_step=float((at["list_candidates"] / per).median())))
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
                 "sqrts_per_particle_step", "divides_per_particle_step", "bytes_per_particle_step", "intensity",
                 "achieved_gflops", "peak_gflops", "mix_gflops", "working_set_mb", "level", "bandwidth_gbs",
                 "attainable_gflops", "bound", "distance"]


def roofline_report(bench_study: Study | None, n_study: Study | None, thread_study: Study | None,
                    model: RooflineModel | None, ladder_study: Study | None = None) -> RooflineReport | None:
    """The roofs of the bench study and the points of the n sweep (every variant x scheme x
    thread count it ran, at its largest n), of the thread sweep (its parallel variants at
    their highest thread count within the cores) and of the ladder (every variant x scheme x
    thread count at its one n); None when there is neither a roof nor a point. The compute roof
    of a point is its own instruction mix's (instruction_mix_roof, from the vector square root
    and divide rates), or the FMA peak where the bench study has no such rates.
    Without a model of the driver's (no build) there are no points, and a note says so; a
    variant or scheme the driver does not describe gets no point, and a note names it."""
    roofs = machine_roofs(bench_study)
    caches = cache_capacities(bench_study)
    frames = []
    default_scheme = model.default_scheme if model is not None else ""
    bench_cpu = _cpu(bench_study) if bench_study is not None and not roofs.empty else None
    other_machine = []
    for study, source, threads in ((n_study, "n sweep", "all"), (thread_study, "thread sweep", "max"),
                                   (ladder_study, "ladder", "all")):
        if study is None:
            continue
        # A distance is a point's time against its own machine's roofs, never another's.
        if bench_cpu and _cpu(study) and _cpu(study) != bench_cpu:
            other_machine.append(f"`{study.folder.name}` ({_cpu(study)})")
            continue
        frames.append(measured_points(study.runs, source, default_scheme, threads=threads))
    frames = [frame for frame in frames if not frame.empty]
    measured = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if roofs.empty and measured.empty:
        return None
    records = []
    unmodelled: set[str] = set()
    without_mix = False
    uncounted: set[str] = set()
    for row in (measured.itertuples(index=False) if model is not None else ()):
        if model.variant(row.variant) is None or row.scheme not in model.schemes or row.precision not in model.builds:
            unmodelled.add(f"{row.variant} ({row.scheme}, {row.precision})")
            continue
        listed = row.list_candidates_per_particle_step
        if not np.isfinite(listed) and model.layout(row.variant).terms_per_candidate:
            uncounted.add(row.variant)
        step = model.particle_step(row.variant, row.scheme, row.effects, row.precision,
                                   row.candidates_per_particle_step, row.interactions_per_particle_step,
                                   row.boundary_particles / row.n, listed if np.isfinite(listed) else 0.0)
        achieved = step.flops / row.ns_per_particle_step  # flops per ns = GFLOP/s
        peak = roof_at(roofs, "peak_fma", row.precision, row.threads) / 1e9
        mix = instruction_mix_roof(step, peak, roof_at(roofs, "peak_vsqrt", row.precision, row.threads) / 1e9,
                                   roof_at(roofs, "peak_vdiv", row.precision, row.threads) / 1e9)
        without_mix |= not np.isfinite(mix) and np.isfinite(peak)
        compute = mix if np.isfinite(mix) else peak
        working_set = step.working_set * row.n
        level, triad = memory_level(working_set, row.threads, caches, roofs)
        bandwidth = roof_at(roofs, triad, row.precision, row.threads) / 1e9
        bound = float(attainable(step.intensity, compute, bandwidth))
        kind = "compute (mix)" if np.isfinite(mix) else "compute"
        records.append(dict(
            source=row.source, variant=row.variant, layout=model.layout(row.variant).layout, scheme=row.scheme,
            threads=row.threads, n=row.n, flops_per_particle_step=step.flops, sqrts_per_particle_step=step.sqrts,
            divides_per_particle_step=step.divides, bytes_per_particle_step=step.bytes,
            intensity=step.intensity, achieved_gflops=achieved, peak_gflops=peak, mix_gflops=mix,
            working_set_mb=working_set / 1e6, level=level, bandwidth_gbs=bandwidth, attainable_gflops=bound,
            bound=("" if not np.isfinite(bound) else "memory" if step.intensity * bandwidth < compute else kind),
            distance=distance(bound, achieved) if np.isfinite(bound) else float("nan")))
    points = pd.DataFrame(records, columns=POINT_COLUMNS)
    precisions = sorted(set(measured["precision"])) if not measured.empty else ["float"]
    notes = []
    if model is None and not measured.empty:
        notes.append("no model of the driver (it could not be built): the points are left out")
    if unmodelled:
        notes.append(f"the driver describes no memory model of {', '.join(sorted(unmodelled))} (a variant or "
                     "build this driver does not have): those points are left out, never modelled by another's")
    if other_machine:
        notes.append(f"the points of {', '.join(other_machine)} are left out: the roofs were measured on "
                     f"{bench_cpu}, a different machine (a distance needs the roofs of the machine that ran the "
                     "point); rerun `make bench` there, or that study here")
    if len(precisions) > 1:
        notes.append(f"points of several precisions ({', '.join(precisions)}): each uses its own peak")
    if uncounted:
        notes.append(f"the points of {', '.join(sorted(uncounted))} come from a study older than the "
                     "`list_candidates` column: their list builds' distance checks are counted as pair terms, "
                     "so their flops and achieved rate are too high and their mix roof (those terms are "
                     "divide-heavy) too low; rerun that study")
    if not roofs.empty and (roofs["kernel"] == "triad").any() and not roofs["kernel"].isin(["triad_l2", "triad_l3"]).any():
        notes.append("the bench study has no cache triads (`triad_l2`, `triad_l3`: it is older than them), so "
                     "every point is judged against the DRAM bandwidth, even one whose working set fits a cache; "
                     "rerun `make bench`")
    if without_mix:
        notes.append("the bench study has no vector square root and divide rates (`peak_vsqrt`, `peak_vdiv`: "
                     "it is older than them), so the compute roof is the FMA peak alone, not the kernel's "
                     "instruction mix; rerun `make bench`")
    notes += _warnings(roofs, points)
    return RooflineReport(roofs, points, precisions[0], notes)


def _cpu(study: Study) -> str | None:
    return (study.meta.get("machine") or {}).get("cpu_model")


def _warnings(roofs: pd.DataFrame, points: pd.DataFrame) -> list[str]:
    """What makes a roof or a distance suspect: a roof lower at more threads (a busy machine),
    points above their roof."""
    notes = []
    for (kernel, precision), rows in roofs.groupby(["kernel", "precision"]) if not roofs.empty else []:
        ordered = rows.sort_values("threads")
        if len(ordered) > 1 and ordered["rate"].iloc[-1] < ordered["rate"].iloc[0]:
            notes.append(f"{kernel} ({precision}) measured lower on {int(ordered['threads'].iloc[-1])} threads "
                         f"than on 1: the machine was busy (or the threads share a core); its roofs are low")
    above = points[points["distance"] < 1] if not points.empty else points
    if not above.empty:
        names = ", ".join(f"{r.variant} {r.scheme} {r.threads}t" for r in above.itertuples(index=False))
        notes.append(f"above the bound (distance < 1): {names}; the byte model counts every pass's bytes as "
                     "traffic of the level the working set fits, and a pass that finds its data in a faster one "
                     "(the records a pass before it left in L2) makes less, or the roof was measured low")
    return notes
