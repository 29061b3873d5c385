"""The report's "Against PySPH" section from a peers study (harness/studies/peers.py,
`make peers`): per resolution and thread count, the medians of ns per
particle-step of both codes (per fluid particle, both), their ratio with a
conservative interval, and ns per interaction. Nothing here runs anything."""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

from harness.analysis.load import load_note, under_load
from harness.analysis.stats import MIN_REPETITIONS_FOR_INTERVAL, median_interval
from harness.study import Study, StudyError

# The target, reported against, never asserted.
TARGET_RATIO = 5.0
SUMMARY_COLUMNS = ("resolution", "n", "threads", "pysph_ns_per_particle_step", "sphbench_ns_per_particle_step",
                   "ratio", "ratio_low", "ratio_high", "pysph_ns_per_interaction", "sphbench_ns_per_interaction",
                   "samples")
REQUIRED_COLUMNS = ("code", "resolution", "threads", "status", "n", "ns_per_particle_step", "ns_per_interaction")
PARTICLE_COLUMNS = ("resolution", "code", "dx", "h", "n", "boundary_particles", "interactions_per_step",
                    "neighbours_per_particle", "steps", "time_reached")


def _median(rows: pd.DataFrame, column: str) -> float:
    values = pd.to_numeric(rows[column], errors="coerce").dropna() if column in rows else pd.Series(dtype=float)
    return float(values.median()) if not values.empty else math.nan


def peer_summary(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (resolution, threads) that both codes ran successfully: n (PySPH's
    fluid count), the medians of both codes' ns per particle-step and per interaction, the
    ratio PySPH / sphbench of the medians and its interval from the two medians' intervals
    (PySPH low / sphbench high to PySPH high / sphbench low), and the fewest repetitions."""
    ok = runs[runs["status"] == "ok"]
    records: list[dict[str, Any]] = []
    for (resolution, threads), rows in ok.groupby(["resolution", "threads"], sort=True):
        codes = {code: group for code, group in rows.groupby("code")}
        if set(codes) != {"pysph", "sphbench"}:
            continue
        intervals = {code: median_interval(pd.to_numeric(group["ns_per_particle_step"]).to_numpy())
                     for code, group in codes.items()}
        pysph, sphbench = intervals["pysph"], intervals["sphbench"]
        records.append(dict(
            resolution=float(resolution), n=int(_median(codes["pysph"], "n")), threads=int(threads),
            pysph_ns_per_particle_step=pysph.median, sphbench_ns_per_particle_step=sphbench.median,
            ratio=pysph.median / sphbench.median, ratio_low=pysph.low / sphbench.high,
            ratio_high=pysph.high / sphbench.low,
            pysph_ns_per_interaction=_median(codes["pysph"], "ns_per_interaction"),
            sphbench_ns_per_interaction=_median(codes["sphbench"], "ns_per_interaction"),
            samples=min(pysph.samples, sphbench.samples)))
    frame = pd.DataFrame(records, columns=list(SUMMARY_COLUMNS))
    return frame.sort_values(["resolution", "threads"], ascending=[False, True], ignore_index=True)


def peer_particles(runs: pd.DataFrame) -> pd.DataFrame:
    """Per resolution and code: spacing, h, fluid and boundary counts, interactions per step
    and per fluid particle, timed steps and the simulated time reached (medians of ok runs)."""
    ok = runs[runs["status"] == "ok"]
    records = []
    for (resolution, code), rows in ok.groupby(["resolution", "code"], sort=True):
        record = {column: _median(rows, column) for column in PARTICLE_COLUMNS
                  if column not in ("resolution", "code", "neighbours_per_particle")}
        record.update(resolution=float(resolution), code=code,
                      neighbours_per_particle=record["interactions_per_step"] / record["n"])
        records.append(record)
    frame = pd.DataFrame(records, columns=list(PARTICLE_COLUMNS)).sort_values(
        ["resolution", "code"], ascending=[False, True], ignore_index=True)
    for column in ("n", "boundary_particles", "steps"):
        frame[column] = frame[column].round().astype("Int64")
    return frame


def target_verdict(summary: pd.DataFrame) -> str:
    """Where the measured ratio meets the issue's target, in words."""
    if summary.empty:
        return "No resolution has successful runs of both codes."
    met = summary[summary["ratio"] >= TARGET_RATIO]
    lowest, highest = summary["ratio"].min(), summary["ratio"].max()
    if len(met) == len(summary):
        return f"Measured: sphbench is {lowest:.2f}x to {highest:.2f}x faster per particle-step: the target is met at every point."
    if met.empty:
        return (f"Measured: sphbench is {lowest:.2f}x to {highest:.2f}x faster per particle-step: the target is "
                "not met at any point.")
    where = ", ".join(f"dx {r.resolution:g} on {r.threads} thread(s)" for r in met.itertuples())
    return (f"Measured: sphbench is {lowest:.2f}x to {highest:.2f}x faster per particle-step; the target is met at "
            f"{where} only.")


def peer_section(study: Study | None, table: Any) -> str:
    """The report section; `table` renders a frame as Markdown (report.py's)."""
    lines = ["## Against PySPH\n"]
    if study is None:
        return "\n".join(lines + ["No peers study in results/: `make peers` runs one (PySPH 1.0b2's dam_break_2d "
                                  "beside sphbench's wcsph dam break, [docs/peers.md](../docs/peers.md)).\n"])
    missing = [column for column in REQUIRED_COLUMNS if column not in study.runs.columns]
    if missing:
        raise StudyError(f"{study.folder}: runs.csv of a peers study lacks the column(s) {', '.join(missing)}")
    settings = study.meta.get("settings", {})
    precisions = study.runs.loc[study.runs["code"] == "sphbench", "precision"].dropna().unique() \
        if "precision" in study.runs else []
    summary = peer_summary(study.runs)
    fewest = int(summary["samples"].min()) if not summary.empty else 0
    lines += [
        f"Study `{study.folder.name}` (`make peers`, `sphbench peers`; "
        f"[docs/peers.md](../docs/peers.md)): PySPH {settings.get('pysph_version')}'s `dam_break_2d` example "
        f"(WCSPH, Wendland quintic, h = {settings.get('pysph_hdx', 1.3):g} dx, `--openmp`, double precision) "
        f"beside sphbench's wcsph dam break (variant `{settings.get('variant')}`, the "
        f"{', '.join(map(str, precisions)) or 'float'} build), interleaved run by run, pinned threads, "
        f"{fewest} or more repetitions per point. ns per particle-step divides by the fluid particles in both "
        "codes (the boundary particles add work to both but are not counted); PySPH's time is read from "
        "its own debug log, from the start of its iteration "
        f"{settings.get('pysph_warmup')} to the start of its last one ({settings.get('pysph_steps')} steps), "
        "so its set-up, kernel compilation (an untimed priming run), first force evaluation and warm-up are "
        "outside it; sphbench's is the driver's timed step loop after its warm-up steps. The ratio is "
        "PySPH's median over sphbench's, its interval from the two medians' intervals.\n",
        f"The issue's target: sphbench at least {TARGET_RATIO:g}x faster per particle-step than PySPH at the "
        "same n on 1 and 2 threads. " + (target_verdict(summary) if not under_load(study.runs) else
                                         "Not judged: the study ran under load (below).") + " "
        + load_note(study.runs) + "\n",
    ]
    if fewest < MIN_REPETITIONS_FOR_INTERVAL:
        lines.append(f"WARNING: {fewest} repetitions at some point: the intervals are [min, max] with low coverage.\n")
    shown = summary.rename(columns={"resolution": "PySPH dx", "pysph_ns_per_particle_step": "PySPH ns/particle-step",
                                    "sphbench_ns_per_particle_step": "sphbench ns/particle-step",
                                    "ratio": "ratio", "ratio_low": "ratio low", "ratio_high": "ratio high",
                                    "pysph_ns_per_interaction": "PySPH ns/interaction",
                                    "sphbench_ns_per_interaction": "sphbench ns/interaction"})
    lines.append(table(shown) if not shown.empty else "No point with successful runs of both codes.")
    particles = peer_particles(study.runs)
    if not particles.empty:
        lines += ["\n### Particles and pairs (medians of the successful runs)\n",
                  "Interactions are ordered pairs within the support, the particle itself left out: PySPH's "
                  "counted once per run at the start by its own neighbour search over the pair loops its "
                  "scheme runs (fluid <- fluid and boundary, boundary <- fluid); sphbench's from the driver's "
                  "pair terms over the timed steps, which also include the boundary <- boundary pairs (its "
                  "boundary densities are integrated over every neighbour). dx and h in each code's own "
                  "units (PySPH's tank is 4 m, sphbench's box 1).\n",
                  table(particles)]
    failed = study.runs[study.runs["status"] != "ok"]
    if not failed.empty:
        lines.append("\nNot ok: " + ", ".join(f"{r.code} dx {r.resolution:g} {r.threads} thread(s) rep "
                                             f"{r.repetition}: {r.status}" for r in failed.itertuples()))
    lines += [
        "\n### What differs\n",
        "- Geometry: the same column and tank, scaled (PySPH's 1 x 2 m column in a 4 x 4 m tank; sphbench's "
        "column of about 0.25 x 0.5 in the unit box at dx/4), with as many cells a side as "
        "PySPH's block has particles, so the same fluid n (PySPH stretches its block to span the column exactly, a spacing up "
        "to 1% above dx). PySPH's walls are 4 layers of boundary particles with an open top; sphbench's "
        "ceil(h/dx) = 3 layers on all four sides.",
        "- Physics: both weakly compressible (Tait, gamma 7), continuity density, Monaghan viscosity alpha 0.1, "
        "the same Wendland kernel and support (2.6 dx). PySPH adds XSPH, the Hughes-Graham correction on the "
        "boundary and h updated from the density every step (so its neighbour search takes each particle's h); "
        "sphbench adds density diffusion (delta 0.1), starts hydrostatic and keeps h fixed. PySPH's speed of "
        "sound is 10 sqrt(2 g H) = 62.6 m/s, sphbench's 10 sqrt(g H) of its scaled column.",
        "- Integration: PySPH's predictor-evaluate-corrector, sphbench's kick-drift-kick leapfrog: one force "
        "evaluation per step each; both adaptive dt (their own CFL rules), so equal steps are not equal "
        "simulated time.",
        "- Arithmetic: PySPH runs in double precision, sphbench's default build in float "
        "(`--precision double` runs its double build).",
        "- PySPH 1.0b2's example gives every particle the h and mass of its default dx = 0.03 whatever "
        "`--dx` says; the runs here set h = 1.3 dx and m = rho0 dx^2 (tools/pysph_dam_break.py), which changes "
        "nothing at dx = 0.03.",
    ]
    return "\n".join(lines) + "\n"
