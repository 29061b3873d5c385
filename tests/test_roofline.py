"""The roofline (docs/roofline.md): the flop and byte model on known counts,
the bound min(peak, intensity x bandwidth) and the distance to it, the bench
ingestion of the triad and peak benchmarks, the report section and the plot
from synthetic studies, and a short run of the machine benchmarks whose
counters must agree with their own definitions (never their values: the
machine is shared)."""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.analysis.summaries import bench_report
from harness.studies.bench import BENCH_COLUMNS, ingest
from harness.build import REPO_ROOT
from harness.report.plot import plot_roofline
from harness.provenance import cpu_model
from harness.report.document import write_report
from harness.kinds import REPORT_SECTIONS
from harness.registry import MemoryModel, Pass, Registry, Traffic
from harness.analysis.roofline import (RooflineModel, StepModel, attainable, cache_capacities, distance,
                                       instruction_mix_roof, machine_roofs, measured_points, memory_level,
                                       pair_term_counts, pair_term_flops, roof_at, roofline_report)
from harness.study import Study, StudyWriter, check_study_output, load_study
from disassembly import disassemble, functions_of, loops_of

REFERENCE_ALL = ("gravity", "pressure", "viscosity", "walls")
WCSPH_ALL = ("gravity", "pressure", "viscosity", "density_diffusion", "boundary_particles")


@pytest.fixture(scope="module")
def model(drivers) -> RooflineModel:
    """The model as the report makes it: the driver's flag table and both builds' registries."""
    return RooflineModel.from_driver(drivers["float"].flags, {precision: driver.registry
                                                              for precision, driver in drivers.items()})


# --- the flop model ---------------------------------------------------------

def test_pair_term_flops_are_the_documented_counts(model: RooflineModel) -> None:
    reference, wcsph = model.schemes["reference"], model.schemes["wcsph"]
    assert reference.all == REFERENCE_ALL and wcsph.all == WCSPH_ALL
    # Reference: density 5, acceleration 6 common + 10 pressure + 7 viscosity + 2 sums;
    # applied to both particles: +1 (rho_j) and +2 (a_j).
    assert pair_term_flops(reference, REFERENCE_ALL, pair_once=False) == {"density": 5, "accel": 25}
    assert pair_term_flops(reference, REFERENCE_ALL, pair_once=True) == {"density": 6, "accel": 27}
    assert pair_term_flops(reference, ("gravity", "pressure", "walls"), pair_once=False)["accel"] == 18
    # wcsph: 13 common + 4 force + 3 sums + 1 shared r^2 + eta^2 + 7 diffusion + 2 pressure + 6 viscosity;
    # both particles: +3 sums, +2 diffusion.
    assert pair_term_flops(wcsph, WCSPH_ALL, pair_once=False) == {"accel": 36}
    assert pair_term_flops(wcsph, WCSPH_ALL, pair_once=True) == {"accel": 41}
    no_diffusion = ("gravity", "pressure", "viscosity", "boundary_particles")
    assert pair_term_flops(wcsph, no_diffusion, pair_once=False) == {"accel": 29}
    assert pair_term_flops(wcsph, ("gravity", "pressure", "boundary_particles"), pair_once=False) == {"accel": 22}


def test_the_bytes_follow_the_build_s_record_size(model: RooflineModel) -> None:
    """A record's bytes are the build's sizeof(sph_particle), as the driver reports it: a build
    with 8 more bytes per record moves 8 more per record a step streams."""
    import dataclasses

    build = model.builds["float"]
    assert model.builds["double"].record_bytes > build.record_bytes and build.real_bytes == 4
    wider = dataclasses.replace(model, builds={"float": dataclasses.replace(build, record_bytes=build.record_bytes + 8)})
    base = model.step("binned", "reference", None, "float", 1000, 10, 500_000, 80_000)
    grown = wider.step("binned", "reference", None, "float", 1000, 10, 500_000, 80_000)
    assert grown.bytes - base.bytes == pytest.approx(11 * 8) and grown.flops == base.flops


def test_a_gather_cell_list_on_known_counts(model: RooflineModel) -> None:
    """binned, reference: 50 candidates and 8 interactions per particle-step (the density and
    acceleration passes together) give 50 x 5 + 8 x (5 + 25) / 2 + 16 + 4 + 2 x 11 + 4 flops and
    11 records + 4 words of traffic."""
    record = model.builds["float"].record_bytes
    step = model.step("binned", "reference", "gravity,pressure,viscosity,walls", "float", n=1000, steps=10,
                      candidates=500_000, interactions=80_000)
    assert step.candidates == 50 and step.interactions == 8
    assert step.flops == pytest.approx(250 + 120 + 16 + 4 + 22 + 4)
    assert step.bytes == pytest.approx(11 * record + 16)
    assert step.intensity == pytest.approx(416 / (11 * record + 16))
    double = model.step("binned", "reference", None, "double", 1000, 10, 500_000, 80_000)
    assert double.flops == step.flops
    assert double.bytes == pytest.approx(11 * model.builds["double"].record_bytes + 16)


def test_pair_once_and_branch_free_variants_on_known_counts(model: RooflineModel) -> None:
    record = model.builds["float"].record_bytes
    symmetric = model.step("symmetric", "reference", None, "float", 100, 1, 2600, 400)
    # 26 x 5 + 4 x (6 + 27) / 2 + 46; 13 records, 4 words, the seen flags (8 B) and the sort every
    # --sort-every steps (the driver's default)
    assert symmetric.flops == pytest.approx(130 + 66 + 46)
    assert symmetric.bytes == pytest.approx(13 * record + 16 + 8 + (6 * record + 24) / model.sort_every)
    # gather evaluates the pair terms over its neighbour lists only: 60 x 5 + 8 x 30 / 2 + 16 + 4 + 4;
    # 10 records, 92 B of keys and arrays, the density's lists written and read back (18 words)
    gather = model.step("gather", "reference", None, "float", 100, 1, 6000, 800)
    assert gather.flops == pytest.approx(300 + 120 + 24)
    assert gather.bytes == pytest.approx(10 * record + 92 + 18 * 4)
    assert model.layout("gather").layout == "structure of arrays"


def test_wcsph_with_boundary_particles_on_known_counts(model: RooflineModel) -> None:
    """n = 1000 fluid and 200 boundary particles: 100 candidates and 20 interactions per fluid
    particle-step; every array pass touches 1.2 particles per fluid particle."""
    step = model.step("binned", "wcsph", ",".join(WCSPH_ALL), "float", 1000, 2, 200_000, 40_000,
                      boundary_particles=200)
    assert step.flops == pytest.approx(100 * 5 + 20 * 36 + 31 + 0.2 * 17 + 1.2 * (11 + 4))
    # no density pass: 9 records + 4 words per array particle
    assert step.bytes == pytest.approx(1.2 * (9 * model.builds["float"].record_bytes + 16))


def test_no_pair_effect_is_the_integrator_alone(model: RooflineModel) -> None:
    step = model.step("binned", "reference", "gravity,walls", "float", 1000, 1, 0, 0)
    assert step.flops == 16 + 4  # the leapfrog, the sums and the escape test of the walls
    assert step.bytes == pytest.approx(4 * model.builds["float"].record_bytes)  # accel start; leapfrog, walls, check


def test_the_driver_json_line_gives_the_same_model(model: RooflineModel) -> None:
    record = {"variant": "sorted", "scheme": "reference", "effects": list(REFERENCE_ALL), "precision": "float",
              "n": 4356, "steps": 200, "boundary_particles": 0, "pair_candidates": 4356 * 200 * 52,
              "pair_interactions": 4356 * 200 * 8}
    assert model.from_driver_record(record) == model.step("sorted", "reference", ",".join(REFERENCE_ALL), "float",
                                                          4356, 200, 4356 * 200 * 52, 4356 * 200 * 8)


def test_every_registered_variant_has_its_own_memory_model(registry) -> None:
    """No variant is modelled by another's: the driver exports each row's model."""
    for info in registry:
        assert info.memory is not None and info.memory.passes, info.name
        assert info.memory.layout in ("array of structs", "structure of arrays"), info.name
        assert all(step.when in ("always", "pairs", "no_pairs", "density_pairs", "tait", "tait_pairs")
                   for step in info.memory.passes), info.name


def _with_dummy(model: RooflineModel) -> RooflineModel:
    """The model with a test-only variant whose row is its own: one pass of 3 records read and
    written every step, pairs met once."""
    import dataclasses

    dummy = dataclasses.replace(model.registry["binned"], name="dummy", pair_visits=1, memory=MemoryModel(
        "structure of arrays", False, 0.0, 0.0, "a test-only variant",
        (Pass("everything", Traffic(records=3), Traffic(records=3), "always", False),)))
    return dataclasses.replace(model, registry=Registry((*model.registry.variants, dummy), model.registry.build))


def test_a_dummy_variant_appears_in_the_roofline_with_its_own_layout(model: RooflineModel, bench_study: Study,
                                                                     tmp_path: Path) -> None:
    runs = synthetic_n_sweep(tmp_path).runs
    runs = pd.concat([runs, runs[runs["variant"] == "binned"].assign(variant="dummy")], ignore_index=True)
    study = Study(tmp_path / "n_sweep-dummy", {"kind": "n_sweep", "machine": {"cpu_model": cpu_model()}}, runs)
    points = roofline_report(bench_study, study, None, _with_dummy(model)).points.set_index("variant")
    dummy = points.loc["dummy"]
    assert dummy["layout"] == "structure of arrays"
    assert dummy["bytes_per_particle_step"] == pytest.approx(6 * model.builds["float"].record_bytes)
    # pair-once: its pair terms carry the extra flops of applying each pair to both particles
    assert dummy["flops_per_particle_step"] == pytest.approx(50 * 5 + 8 * (6 + 27) / 2 + 16 + 4)
    # without its row the driver does not describe it: no point, and a note names it
    plain = roofline_report(bench_study, study, None, model)
    assert "dummy" not in set(plain.points["variant"])
    assert any("dummy" in note and "never modelled by another" in note for note in plain.notes)


def test_the_docs_byte_table_is_the_model(model: RooflineModel, registry) -> None:
    """docs/roofline.md's bytes per array particle and step (float, every effect on) are the
    driver's models'."""
    text = (REPO_ROOT / "docs" / "roofline.md").read_text()
    for info in registry:
        line = next(line for line in text.splitlines() if line.startswith(f"| `{info.name}` |"))
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        for scheme, cell in zip(("reference", "wcsph", "edac"), cells[1:4]):
            step = model.step(info.name, scheme, None, "float", 1, 1, 0, 0)
            assert float(cell) == pytest.approx(step.bytes), (info.name, scheme)


# --- the bound --------------------------------------------------------------

def test_attainable_is_the_lower_of_the_two_roofs() -> None:
    assert attainable(0.5, peak=100e9, bandwidth=10e9) == pytest.approx(5e9)
    assert attainable(20.0, peak=100e9, bandwidth=10e9) == pytest.approx(100e9)
    assert attainable(10.0, peak=100e9, bandwidth=10e9) == pytest.approx(100e9)  # the ridge
    assert np.allclose(attainable(np.array([0.1, 1, 100]), 50e9, 10e9), [1e9, 10e9, 50e9])


def test_distance_is_attainable_over_achieved() -> None:
    assert distance(5.0, 2.5) == pytest.approx(2.0)
    assert distance(5.0, 5.0) == 1.0
    assert distance(5.0, 0.0) == float("inf")


# --- bench ingestion --------------------------------------------------------

def _iteration(name: str, repetition: int, real_time: float, unit: str = "ms", **counters) -> dict:
    return {"name": name, "run_name": name, "run_type": "iteration", "repetitions": 2,
            "repetition_index": repetition, "threads": 1, "iterations": 3, "real_time": real_time,
            "cpu_time": real_time, "time_unit": unit, **counters}


def synthetic_bench_json(path: Path, vector_rates: bool = False, cache_rates: bool = False) -> Path:
    """Triad and peak rows as bin/sph-bench writes them (a peak's name carries its min_time),
    their aggregates, and one kernel row; with vector_rates also float vector square roots at
    2e9/s and divides at 4e9/s on one thread (twice that on two); with cache_rates the L2 triad
    at 100e9 B/s and the L3 one at 40e9 B/s per thread."""
    benchmarks = []
    for threads in (1, 2) if cache_rates else ():
        for kernel, rate in (("triad_l2", 100e9), ("triad_l3", 40e9)):
            benchmarks.append(_iteration(f"{kernel}/double/threads:{threads}/min_time:0.050/real_time", 0, 0.5,
                                         bytes_per_second=rate * threads, n=20000.0, bytes_per_call=640000.0))
    for threads in (1, 2) if vector_rates else ():
        for kernel, rate in (("peak_vsqrt", 2e9), ("peak_vdiv", 4e9)):
            benchmarks.append(_iteration(f"{kernel}/float/threads:{threads}/min_time:0.050/real_time", 0, 5.0,
                                         flops=rate * threads, flops_per_call=1e7, n=96.0))
    for threads, bandwidth, peak in ((1, 10e9, 100e9), (2, 18e9, 190e9)):
        for repetition, scale in enumerate((1.0, 1.1)):
            benchmarks.append(_iteration(f"triad/double/threads:{threads}/real_time", repetition, 50.0,
                                         bytes_per_second=bandwidth * scale, stream_bytes_per_second=0.75 * bandwidth * scale,
                                         n=16777216.0, bytes_per_call=536870912.0))
            benchmarks.append(_iteration(f"peak_fma/float/threads:{threads}/min_time:0.050/real_time", repetition,
                                         8.0, flops=peak * scale, flops_per_call=768e6, n=384.0))
        benchmarks.append({"name": f"triad/double/threads:{threads}/real_time_median", "run_type": "aggregate",
                           "aggregate_name": "median", "real_time": 50.0, "time_unit": "ms",
                           "bytes_per_second": 1.0})
    benchmarks.append(_iteration("peak_scalar/float/threads:1/min_time:0.050/real_time", 0, 9.0, flops=4e9,
                                 flops_per_call=32e6, n=16.0))
    benchmarks.append(_iteration("density/binned/dam_break/n:1000/threads:1/real_time", 0, 100.0, unit="us",
                                 n=1024.0, candidates_per_call=26000.0, interactions_per_call=4000.0,
                                 items_per_second=1024 / 1e-4))
    document = {"context": {"library_version": "v1.7.1", "sph_compiler": "gcc", "sph_flags": "-O3"},
                "benchmarks": benchmarks}
    path.write_text(json.dumps(document))
    return path


def synthetic_bench_study(tmp_path: Path, name: str, **rates: bool) -> Study:
    """A bench study of synthetic_bench_json's rows (with `rates` passed on), in its own folder."""
    (tmp_path / name).mkdir(exist_ok=True)
    writer = StudyWriter(check_study_output("bench", tmp_path / name), "bench", {"flags": []}, REPO_ROOT,
                         columns=BENCH_COLUMNS)
    ingest(synthetic_bench_json(tmp_path / f"bench-{name}.json", **rates), writer)
    return load_study(writer.folder)


@pytest.fixture
def bench_study(tmp_path: Path) -> Study:
    return synthetic_bench_study(tmp_path, "results")


@pytest.fixture
def bench_study_with_cache_rates(tmp_path: Path) -> Study:
    """The bench study with the cache triads, on a machine of 1 MiB private L2s and a 32 MiB L3."""
    study = synthetic_bench_study(tmp_path, "cache", cache_rates=True)
    machine = dict(study.meta["machine"], caches=[
        {"level": "1", "type": "Data", "size": "48K", "shared_by": 1},
        {"level": "2", "type": "Unified", "size": "1024K", "shared_by": 1},
        {"level": "3", "type": "Unified", "size": "32768K", "shared_by": 2}])
    return Study(study.folder, dict(study.meta, machine=machine), study.runs)


@pytest.fixture
def bench_study_with_vector_rates(tmp_path: Path) -> Study:
    return synthetic_bench_study(tmp_path, "vector", vector_rates=True)


def test_bench_ingests_triad_and_peak_rows(bench_study: Study) -> None:
    runs = bench_study.runs
    triad = runs[runs["kernel"] == "triad"]
    assert len(triad) == 4 and set(triad["threads"]) == {1, 2} and set(triad["precision"]) == {"double"}
    assert triad["bytes_per_second"].max() == pytest.approx(18e9 * 1.1)
    assert (triad["n"] == 16777216).all() and triad["variant"].isna().all()
    peak = runs[runs["kernel"] == "peak_fma"]
    assert len(peak) == 4 and set(peak["precision"]) == {"float"}
    assert sorted(peak["flops_per_second"]) == pytest.approx([100e9, 110e9, 190e9, 209e9])
    assert peak["seconds_per_step"].iloc[0] == pytest.approx(8e-3)
    assert (runs["kernel"] == "peak_scalar").sum() == 1
    assert len(runs) == 4 + 4 + 1 + 1  # the aggregates are not rows
    kernel = runs[runs["kernel"] == "density"].iloc[0]
    assert kernel["variant"] == "binned" and kernel["ns_per_candidate"] == pytest.approx(1e5 / 26000)
    # the kernel tables leave the machine rows out
    summary = bench_report(bench_study).summary
    assert set(summary["kernel"]) == {"density"}


def test_machine_roofs_are_medians_per_thread_count(bench_study: Study) -> None:
    roofs = machine_roofs(bench_study)
    triad = roofs[roofs["kernel"] == "triad"].set_index("threads")["rate"]
    assert triad[1] == pytest.approx(10.5e9) and triad[2] == pytest.approx(18.9e9)
    assert roof_at(roofs, "peak_fma", "float", 1) == pytest.approx(105e9)
    assert roof_at(roofs, "peak_fma", "float", 4) == pytest.approx(199.5e9)  # above 2: the all-thread roof
    assert roof_at(roofs, "triad", "float", 1) == pytest.approx(10.5e9)  # bandwidth is any precision's
    assert np.isnan(roof_at(roofs, "peak_fma", "double", 1))
    assert machine_roofs(None).empty
    # a bench study from before the machine benchmarks: no rows, no columns of theirs
    old = bench_study.runs[~bench_study.runs["kernel"].isin(["triad", "peak_fma", "peak_scalar"])]
    old = old.drop(columns=["precision", "bytes_per_second", "stream_bytes_per_second", "flops_per_second"])
    assert machine_roofs(Study(bench_study.folder, bench_study.meta, old)).empty


# --- the points, the report section and the plot ----------------------------

def synthetic_n_sweep(folder: Path, cpu: str | None = None) -> Study:
    """binned (100 ns per particle-step, 50 candidates and 8 interactions) and symmetric (90 ns,
    26 and 4) at n = 1000, 4000, 16000, 3 repetitions, one thread, reference scheme; measured on
    this machine (its CPU model, as the bench fixture records it) unless cpu names another."""
    rows = []
    for variant, ns, candidates, interactions in (("binned", 100.0, 50, 8), ("symmetric", 90.0, 26, 4)):
        for n in (1000, 4000, 16000):
            for repetition in range(3):
                seconds = 10 * n * ns * 1e-9
                rows.append(dict(study="n_sweep", variant=variant, scene="dam_break", scheme="reference",
                                 effects="gravity,pressure,viscosity,walls", h=0.01, n=n, boundary_particles=0,
                                 threads=1, oversubscribed=False, steps=10, repetition=repetition, status="ok",
                                 seconds=seconds, seconds_per_step=seconds / 10, ns_per_particle_step=ns,
                                 phases_prepare=seconds / 4, phases_density=seconds / 4, phases_accel=seconds / 4,
                                 phases_integrate=seconds / 4, precision="float", parallel=False,
                                 pair_candidates=candidates * n * 10, pair_interactions=interactions * n * 10))
    meta = {"kind": "n_sweep", "settings": {"min_n": 0}, "machine": {"cpu_model": cpu or cpu_model()}}
    return Study(folder / "n_sweep-20260101T000000Z", meta, pd.DataFrame(rows))


def test_points_at_the_largest_n_with_the_bound(bench_study: Study, tmp_path: Path, model: RooflineModel) -> None:
    result = roofline_report(bench_study, synthetic_n_sweep(tmp_path), None, model)
    points = result.points.set_index("variant")
    assert set(points["n"]) == {16000} and set(points["threads"]) == {1}
    binned = points.loc["binned"]
    assert binned["flops_per_particle_step"] == pytest.approx(416)
    assert binned["achieved_gflops"] == pytest.approx(4.16)
    bytes_ = 11 * model.builds["float"].record_bytes + 16
    assert binned["attainable_gflops"] == pytest.approx(416 / bytes_ * 10.5)
    assert binned["bound"] == "memory"
    assert binned["distance"] == pytest.approx(416 / bytes_ * 10.5 / 4.16)
    symmetric = points.loc["symmetric"]
    assert symmetric["achieved_gflops"] == pytest.approx(242 / 90)
    assert result.has_roofs and result.precision == "float"


def test_cache_capacities_come_from_the_machine_record(bench_study_with_cache_rates: Study) -> None:
    caches = cache_capacities(bench_study_with_cache_rates)
    assert caches["2"] == (2**20, 1) and caches["3"] == (32 * 2**20, 2) and caches["1"] == (48 * 2**10, 1)
    # an older record, without shared_by: one CPU each
    old = Study(Path("old"), {"machine": {"caches": [{"level": "2", "type": "Unified", "size": "512K"},
                                                      {"level": "1", "type": "Instruction", "size": "32K"}]}},
                pd.DataFrame())
    assert cache_capacities(old) == {"2": (512 * 2**10, 1)}
    assert cache_capacities(None) == {}


def test_a_working_set_meets_the_roof_of_the_level_it_fits(bench_study_with_cache_rates: Study,
                                                            bench_study: Study) -> None:
    roofs = machine_roofs(bench_study_with_cache_rates)
    caches = cache_capacities(bench_study_with_cache_rates)
    assert memory_level(0.5 * 2**20, 1, caches, roofs) == ("L2", "triad_l2")
    assert memory_level(1.5 * 2**20, 1, caches, roofs) == ("L3", "triad_l3")
    assert memory_level(1.5 * 2**20, 2, caches, roofs) == ("L2", "triad_l2")  # two threads, two L2s
    assert memory_level(33 * 2**20, 2, caches, roofs) == ("DRAM", "triad")
    assert roof_at(roofs, "triad_l2", "float", 2) == pytest.approx(200e9)
    # without cache triads (an older bench study) every working set meets DRAM's roof
    assert memory_level(0.5 * 2**20, 1, caches, machine_roofs(bench_study)) == ("DRAM", "triad")
    # without the machine's caches likewise
    assert memory_level(0.5 * 2**20, 1, {}, roofs) == ("DRAM", "triad")


def test_points_take_the_bandwidth_of_their_level(bench_study_with_cache_rates: Study, bench_study: Study,
                                                  tmp_path: Path, model: RooflineModel) -> None:
    result = roofline_report(bench_study_with_cache_rates, synthetic_n_sweep(tmp_path), None, model)
    binned = result.points.set_index("variant").loc["binned"]
    step = model.step("binned", "reference", "gravity,pressure,viscosity,walls", "float", 16000, 10,
                      50 * 16000 * 10, 8 * 16000 * 10)
    # the bytes the largest pass touches (each kind once): a lower bound of the step's working set
    assert 0 < step.working_set < step.bytes
    assert step.working_set >= model.builds["float"].record_bytes  # every pair pass reads the records
    assert binned["working_set_mb"] == pytest.approx(step.working_set * 16000 / 1e6)
    level = "L2" if step.working_set * 16000 <= 2**20 else "L3"
    assert binned["level"] == level
    assert binned["bandwidth_gbs"] == pytest.approx({"L2": 100.0, "L3": 40.0}[level])
    assert binned["attainable_gflops"] == pytest.approx(416 / step.bytes * binned["bandwidth_gbs"])
    assert not any("no cache triads" in note for note in result.notes)
    older = roofline_report(bench_study, synthetic_n_sweep(tmp_path), None, model)
    assert set(older.points["level"]) == {"DRAM"}
    assert any("no cache triads" in note for note in older.notes)


def test_a_study_without_scheme_or_effects_columns_is_the_default_scheme(tmp_path: Path) -> None:
    old = synthetic_n_sweep(tmp_path).runs.drop(columns=["scheme", "effects", "boundary_particles", "precision"])
    points = measured_points(old, "n sweep", "reference")
    assert set(points["scheme"]) == {"reference"} and set(points["precision"]) == {"float"}
    assert measured_points(old.drop(columns=["pair_candidates"]), "n sweep", "reference").empty


def test_thread_sweep_points_are_the_highest_thread_count_within_the_cores(tmp_path: Path) -> None:
    runs = synthetic_n_sweep(tmp_path).runs
    runs = pd.concat([runs.assign(threads=t, oversubscribed=t > 2, variant="parallel3", parallel=True)
                      for t in (1, 2, 3)], ignore_index=True)
    points = measured_points(runs, "thread sweep", "reference", threads="max")
    assert points["threads"].tolist() == [2]


def test_nothing_to_show_gives_no_section() -> None:
    assert roofline_report(None, None, None, None) is None


def test_report_has_the_roofline_section_and_plot(bench_study: Study, tmp_path: Path, model: RooflineModel) -> None:
    reports = tmp_path / "reports"
    reports.mkdir()
    written = write_report({"n_sweep": synthetic_n_sweep(tmp_path), "bench": bench_study}, reports, REPORT_SECTIONS, roofline_model=model)
    assert reports / "roofline.png" in written
    assert (reports / "roofline.png").read_bytes()[:4] == b"\x89PNG"
    text = (reports / "REPORT.md").read_text()
    section = text[text.index("## Roofline"):]
    assert "![roofline](roofline.png)" in section and bench_study.folder.name in section
    assert "| variant | scheme | threads | n | flops/particle-step | bytes/particle-step" in section
    binned = next(line for line in section.splitlines() if line.startswith("| binned |"))
    cells = [cell.strip() for cell in binned.strip("|").split("|")]
    assert cells[:4] == ["binned", "reference", "1", "16000"]
    bytes_ = 11 * model.builds["float"].record_bytes + 16
    assert float(cells[4]) == pytest.approx(416) and float(cells[5]) == pytest.approx(bytes_)
    assert cells[9] == "DRAM" and float(cells[10]) == pytest.approx(10.5)  # no cache triads: DRAM's roof
    assert float(cells[11]) == pytest.approx(416 / bytes_ * 10.5, rel=1e-3) and cells[12] == "memory"
    roofs = section[section.index("### Roofs"):section.index("### Points")]
    one = next(line for line in roofs.splitlines() if line.startswith("| 1 |"))
    assert [cell.strip() for cell in one.strip("|").split("|")][3] == "10.5"  # the DRAM triad at one thread


def test_report_says_what_is_missing(bench_study: Study, tmp_path: Path, model: RooflineModel) -> None:
    no_bench = tmp_path / "no_bench"
    no_bench.mkdir()
    write_report({"n_sweep": synthetic_n_sweep(tmp_path)}, no_bench, REPORT_SECTIONS, roofline_model=model)
    text = (no_bench / "REPORT.md").read_text()
    assert "## Roofline" in text and "No roofs" in text and "make bench" in text
    assert (no_bench / "roofline.png").exists()
    only_bench = tmp_path / "only_bench"
    only_bench.mkdir()
    write_report({"bench": bench_study}, only_bench, REPORT_SECTIONS)
    text = (only_bench / "REPORT.md").read_text()
    assert "No points" in text and "### Roofs" in text
    no_model = tmp_path / "no_model"
    no_model.mkdir()
    write_report({"n_sweep": synthetic_n_sweep(tmp_path), "bench": bench_study}, no_model, REPORT_SECTIONS)
    assert "no model of the driver" in (no_model / "REPORT.md").read_text()


def test_points_of_another_machine_are_left_out(bench_study: Study, tmp_path: Path, model: RooflineModel) -> None:
    # The other machine is derived from this one, so it differs on every machine the suite runs on.
    this_cpu = bench_study.meta["machine"]["cpu_model"]
    result = roofline_report(bench_study, synthetic_n_sweep(tmp_path, cpu=f"{this_cpu} (another machine)"), None,
                             model)
    assert result.points.empty and not result.roofs.empty
    assert any("different machine" in note and "left out" in note for note in result.notes)
    same = roofline_report(bench_study, synthetic_n_sweep(tmp_path, cpu=this_cpu), None, model)
    assert not any("different machine" in note for note in same.notes) and len(same.points) == 2
    # the same study as the ladder: its points too, named by their source
    ladder = roofline_report(bench_study, None, None, model, ladder_study=synthetic_n_sweep(tmp_path, cpu=this_cpu))
    assert set(ladder.points["source"]) == {"ladder"} and len(ladder.points) == 2


# --- the instruction-mix roof -------------------------------------------------

def test_sqrt_and_divide_counts_are_the_documented_ones(model: RooflineModel) -> None:
    """Reference: sqrt(r2) and u/(rho_i rho_j) in the common part, u/q in the pressure; wcsph:
    sqrt(r2), two divides in the diffusion (a third applied to j), two in the viscosity, and the
    Tait term's /rho^2 per particle."""
    reference, wcsph = model.schemes["reference"], model.schemes["wcsph"]
    assert pair_term_counts(reference, REFERENCE_ALL, False, "sqrts") == {"density": 0, "accel": 1}
    assert pair_term_counts(reference, REFERENCE_ALL, True, "divides") == {"density": 0, "accel": 2}
    assert pair_term_counts(reference, ("gravity", "viscosity"), False, "divides") == {"density": 0, "accel": 1}
    assert pair_term_counts(wcsph, WCSPH_ALL, False, "sqrts") == {"accel": 1}
    assert pair_term_counts(wcsph, WCSPH_ALL, False, "divides") == {"accel": 4}
    assert pair_term_counts(wcsph, WCSPH_ALL, True, "divides") == {"accel": 5}
    assert pair_term_counts(wcsph, ("gravity", "pressure"), False, "divides") == {"accel": 0}
    assert reference.particle_divides == 0 and wcsph.particle_divides == 1


def test_the_step_counts_its_square_roots_and_divides(model: RooflineModel) -> None:
    # gather, reference: 8 interactions per particle-step over two passes, 4 in the acceleration's
    gather = model.step("gather", "reference", None, "float", 100, 1, 6000, 800)
    assert gather.sqrts == pytest.approx(4) and gather.divides == pytest.approx(8)
    # verlet evaluates its terms on every listed candidate, in vector lanes: 30 candidates,
    # 20 fluid and 5 boundary particles' Tait divides per 20 fluid particles
    verlet = model.step("verlet", "wcsph", ",".join(WCSPH_ALL), "float", 20, 1, 600, 200, boundary_particles=5)
    assert verlet.sqrts == pytest.approx(30) and verlet.divides == pytest.approx(30 * 4 + 1.25)


def test_a_list_build_s_checks_evaluate_no_pair_term(model: RooflineModel, sph, registry) -> None:
    """verlet's terms run over the candidates its lists hold, not over the distances its builds
    computed (`list_candidates` in the JSON line); a variant without skinned lists reports none."""
    whole = model.step("verlet", "wcsph", ",".join(WCSPH_ALL), "float", 20, 1, 600, 200)
    listed = model.step("verlet", "wcsph", ",".join(WCSPH_ALL), "float", 20, 1, 600, 200, list_candidates=400)
    assert listed.sqrts == pytest.approx(10) and whole.sqrts == pytest.approx(30)
    assert whole.flops - listed.flops == pytest.approx(20 * 36)  # 20 fewer terms per particle-step
    # a study from before the column: counted as none, and said, unless no list was built
    runs = synthetic_n_sweep(Path("/nonexistent")).runs.assign(variant="verlet", list_builds=1)
    assert np.isnan(measured_points(runs, "ladder", "reference")["list_candidates_per_particle_step"]).all()
    assert (measured_points(runs.assign(list_builds=0), "ladder", "reference")
            ["list_candidates_per_particle_step"] == 0).all()
    for info in registry:
        if info.cost_exponent != 1:
            continue
        run = sph("--variant", info.name, "--steps", "4", *(["--skin", "0"] if info.skin_lists else []))
        assert run.returncode == 0, run.stderr
        record = run.result
        if info.skin_lists:
            assert 0 < record["list_candidates"] < record["pair_candidates"], info.name
        else:
            assert record["list_candidates"] == 0, info.name


def test_the_instruction_mix_roof() -> None:
    step = StepModel(flops=100, bytes=1000, candidates=0, interactions=0, sqrts=2, divides=8)
    # the divider: 2 / 2 + 8 / 4 = 3 ns against 90 / 100 = 0.9 ns of FMA pipes: 100 flops in 3 ns
    assert instruction_mix_roof(step, fma_peak=100, sqrt_rate=2, divide_rate=4) == pytest.approx(100 / 3)
    # without square roots and divides the roof is the FMA peak
    plain = StepModel(flops=100, bytes=1000, candidates=0, interactions=0)
    assert instruction_mix_roof(plain, 100, 2, 4) == pytest.approx(100)
    # the FMA pipes bind when the divider has little to do
    assert instruction_mix_roof(StepModel(100, 1000, 0, 0, 0, 1), 10, 2, 4) == pytest.approx(100 / (99 / 10))
    assert np.isnan(instruction_mix_roof(step, 100, float("nan"), 4))


def test_points_take_their_compute_roof_from_their_mix(bench_study_with_vector_rates: Study, tmp_path: Path,
                                                       model: RooflineModel) -> None:
    result = roofline_report(bench_study_with_vector_rates, synthetic_n_sweep(tmp_path), None, model)
    binned = result.points.set_index("variant").loc["binned"]
    # 416 flops, of them 4 square roots and 8 divides (8 interactions, half in the acceleration pass)
    assert binned["sqrts_per_particle_step"] == pytest.approx(4) and binned["divides_per_particle_step"] == 8
    assert binned["mix_gflops"] == pytest.approx(416 / (4 / 2 + 8 / 4))
    assert binned["attainable_gflops"] == pytest.approx(min(416 / 4, binned["intensity"] * 10.5))
    assert not any("no vector square root" in note for note in result.notes)
    # a bench study without the vector rates: the FMA peak alone, and a note says so
    old = roofline_report(bench_study_with_vector_rates.__class__(
        bench_study_with_vector_rates.folder, bench_study_with_vector_rates.meta,
        bench_study_with_vector_rates.runs[~bench_study_with_vector_rates.runs["kernel"].isin(
            ["peak_vsqrt", "peak_vdiv"])]), synthetic_n_sweep(tmp_path), None, model)
    assert old.points["mix_gflops"].isna().all()
    assert any("no vector square root" in note for note in old.notes)
    # a point the divider bounds: binned at 1000 times the interactions is "compute (mix)"
    dense = synthetic_n_sweep(tmp_path)
    dense = Study(dense.folder, dense.meta, dense.runs.assign(pair_interactions=dense.runs["pair_interactions"] * 1000))
    bound = roofline_report(bench_study_with_vector_rates, dense, None, model).points.set_index("variant")
    assert bound.loc["binned", "bound"] == "compute (mix)"


def test_the_model_s_divides_per_square_root_are_the_vector_loop_s(model: RooflineModel) -> None:
    """verlet's object code evaluates its pair terms in vector lanes, one compiled acceleration
    loop per subset of the effects that change a term (its functions *_accel_terms__*): their
    packed divides per packed square root are the model's over those subsets (each loop compiled
    the same number of times). Its density passes are left out: GCC vectorises a density loop
    in more places than an acceleration loop."""
    import itertools

    if platform.machine() != "x86_64":
        pytest.skip(f"the check reads x86-64 packed instructions (vsqrtps, vdivps); this machine is "
                    f"{platform.machine()}")
    # The optimised float object, whatever drivers the session runs (make sanitize's included);
    # objdump comes with binutils, as the compiler does.
    obj = REPO_ROOT / "build" / "float" / "verlet.o"
    made = subprocess.run(["make", "-s", str(obj.relative_to(REPO_ROOT))], cwd=REPO_ROOT, capture_output=True,
                          text=True)
    assert made.returncode == 0, made.stderr
    text = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(obj)], capture_output=True, text=True,
                          check=True).stdout
    accel = "".join(re.findall(r"^[0-9a-f]+ <[^>]*_accel_terms__[^>]*>:\n(?:.+\n)*", text, flags=re.MULTILINE))
    packed_sqrt = len(re.findall(r"\bv?sqrtp[sd]\b", accel))
    packed_div = len(re.findall(r"\bv?divp[sd]\b", accel))
    sqrts = divides = 0.0
    for scheme in model.schemes.values():
        switches = sorted({effect for term in scheme.pair_flops for effect in term.when})
        for size in range(len(switches) + 1):
            for on in itertools.combinations(switches, size):
                sqrts += pair_term_counts(scheme, on, False, "sqrts")["accel"]
                divides += pair_term_counts(scheme, on, False, "divides")["accel"]
    assert packed_sqrt > 0 and sqrts > 0
    assert packed_div * sqrts == pytest.approx(packed_sqrt * divides), (packed_sqrt, packed_div, sqrts, divides)


def test_the_plot_is_written_with_and_without_points(bench_study: Study, tmp_path: Path, model: RooflineModel) -> None:
    result = roofline_report(bench_study, synthetic_n_sweep(tmp_path), None, model)
    path = tmp_path / "roofline.png"
    plot_roofline(result.roofs, result.points, "float", path)
    assert path.read_bytes()[:4] == b"\x89PNG"
    empty = tmp_path / "empty.png"
    plot_roofline(result.roofs, result.points.iloc[0:0], "float", empty)
    assert empty.read_bytes()[:4] == b"\x89PNG"


# --- the machine benchmarks in bin/sph-bench ---------------------------------

@pytest.fixture(scope="module")
def bench_binary(binaries) -> Path:
    done = subprocess.run(["make", "-s", "bin/sph-bench"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return REPO_ROOT / "bin" / "sph-bench"


def sysconf_cache(name: str) -> int:
    """A cache size the C library reports (0 where it does not)."""
    try:
        return max(int(os.sysconf(name)), 0)
    except (ValueError, OSError):
        return 0


def _run(binary: Path, pattern: str) -> list[dict]:
    done = subprocess.run([str(binary), f"--benchmark_filter={pattern}", "--benchmark_min_time=0.01",
                           "--benchmark_format=json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)["benchmarks"]


def test_the_machine_benchmarks_are_listed_at_one_and_all_threads(bench_binary: Path) -> None:
    listing = subprocess.run([str(bench_binary), "--benchmark_list_tests=true", "--benchmark_filter=^(triad|peak)"],
                             capture_output=True, text=True)
    names = listing.stdout.split()
    for family in ("triad/double", "triad_l2/double", "triad_l3/double", "peak_fma/float", "peak_fma/double", "peak_scalar/float", "peak_sqrt/float",
                   "peak_sqrt/double", "peak_div/float", "peak_div/double", "peak_vsqrt/float", "peak_vsqrt/double",
                   "peak_vdiv/float", "peak_vdiv/double"):
        assert any(name.startswith(f"{family}/threads:1/") for name in names), family
    threads = {int(name.split("threads:")[1].split("/")[0]) for name in names}
    assert threads == {1, len(os.sched_getaffinity(0))}  # 1 and all the CPUs this process may use


def test_the_counters_agree_with_their_definitions(bench_binary: Path) -> None:
    (peak,) = _run(bench_binary, "^peak_scalar/float/threads:1/")
    seconds = peak["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[peak["time_unit"]]
    assert peak["flops_per_call"] == 2 * 16 * 1_000_000  # 16 chains, a multiply and an add each
    assert peak["flops"] == pytest.approx(peak["flops_per_call"] / seconds, rel=0.05)
    (triad,) = _run(bench_binary, "^triad/double/threads:1/")
    seconds = triad["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[triad["time_unit"]]
    assert triad["n"] >= 2**24 and triad["bytes_per_call"] == 4 * 8 * triad["n"]
    assert triad["bytes_per_second"] == pytest.approx(triad["bytes_per_call"] / seconds, rel=0.05)
    assert triad["stream_bytes_per_second"] == pytest.approx(0.75 * triad["bytes_per_second"])
    assert "error_occurred" not in triad
    l2 = sysconf_cache("SC_LEVEL2_CACHE_SIZE")
    for kernel, level in (("triad_l2", 2), ("triad_l3", 3)):
        (cache,) = _run(bench_binary, f"^{kernel}/double/threads:1/")
        assert "error_occurred" not in cache, cache
        assert cache["bytes_per_call"] == 4 * 8 * cache["n"] and cache["working_set_bytes"] == 3 * 8 * cache["n"]
        assert cache["stream_bytes_per_second"] == pytest.approx(0.75 * cache["bytes_per_second"])
        if level == 2 and l2:
            assert cache["working_set_bytes"] <= l2 / 2  # half of one L2 on one thread
        if level == 3 and l2:
            assert cache["working_set_bytes"] >= 2 * l2  # beyond what the L2 holds
    for kernel in ("peak_sqrt", "peak_div"):
        (slow,) = _run(bench_binary, f"^{kernel}/double/threads:1/")
        seconds = slow["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[slow["time_unit"]]
        assert slow["flops_per_call"] == 16 * 100_000  # 16 chains, one operation each per round
        assert slow["flops"] == pytest.approx(slow["flops_per_call"] / seconds, rel=0.05)
        assert "error_occurred" not in slow
    (fma,) = _run(bench_binary, "^peak_fma/double/threads:1/")
    for kernel in ("peak_vsqrt", "peak_vdiv"):
        (slow,) = _run(bench_binary, f"^{kernel}/double/threads:1/")
        seconds = slow["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[slow["time_unit"]]
        # as many lanes as the FMA peak's, one operation each per round
        assert slow["n"] == fma["n"] and slow["flops_per_call"] == fma["n"] * 25_000
        assert slow["flops"] == pytest.approx(slow["flops_per_call"] / seconds, rel=0.05)
        assert "error_occurred" not in slow


# --- the peak's chains stay in registers on every target --------------------

VECTOR_BYTES = {"xmm": 16, "ymm": 32, "zmm": 64}


def functions_named(functions: dict[str, list[tuple[int, str]]], part: str) -> list[str]:
    return [name for name in functions if part in name]


@pytest.fixture(scope="module")
def bench_functions(bench_binary: Path) -> dict[str, list[tuple[int, str]]]:
    """bin/sph-bench disassembled once for the module's instruction checks (x86-64 only)."""
    if platform.machine() != "x86_64":
        pytest.skip(f"the checks read x86-64 instructions; this machine is {platform.machine()}")
    return functions_of(disassemble(bench_binary))


def _cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> set[str]:
    """The first CPU's feature flags."""
    for line in cpuinfo.read_text().splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            return set(value.split())
    return set()


def _hottest_loop(body: list[tuple[int, str]], counted: str = r"vfmadd") -> list[str]:
    """The instructions of the backward jump's loop with the most of `counted` (a regular
    expression; FMAs by default) in it."""
    return max(loops_of(body), key=lambda loop: sum(bool(re.match(counted, t)) for t in loop), default=[])


@pytest.mark.parametrize("precision, size", [("float", 4), ("double", 8)])
def test_the_peak_chains_are_registers_and_its_counter(bench_binary: Path, bench_functions, precision: str,
                                                        size: int) -> None:
    """fma_chains keeps one vector register per chain, with no load or store in its round loop, on
    whatever vector width -march=native gives (zmm with AVX-512, ymm with AVX2), and the peak's `n`
    counter is those registers' lanes. 24 chains of 64 bytes spilled on an AVX2 machine once: 70
    of the loop's 96 FMAs went through the stack and the float peak measured 55% of what 12
    chains in registers give."""
    if platform.machine() != "x86_64":
        pytest.skip(f"the check reads x86-64 instructions (vfmadd on xmm/ymm/zmm); this machine is "
                    f"{platform.machine()}")
    if "fma" not in _cpu_flags():
        pytest.skip("this CPU has no FMA instructions (x86 before Haswell and Piledriver), so -march=native "
                    "builds no vector FMA loop for peak_fma, and there is none to check")
    functions = bench_functions
    (name,) = [name for name in functions if f"fma_chains<{precision}>(" in name]
    loop = _hottest_loop(functions[name])
    fmas = [text for text in loop if text.startswith("vfmadd")]
    assert fmas, loop
    assert not [text for text in loop if "(%" in text], loop  # every operand a register
    chains = {text.split(",")[-1] for text in fmas}  # AT&T: the destination is the last operand
    widths = {VECTOR_BYTES[register.lstrip("%")[:3]] for register in chains}
    assert len(widths) == 1 and len(fmas) % len(chains) == 0, fmas
    assert len(chains) >= 8  # the FMA latency (4 cycles) x 2 FMA ports of current x86 cores
    (peak,) = _run(bench_binary, f"^peak_fma/{precision}/threads:1/")
    assert peak["n"] == len(chains) * widths.pop() // size


@pytest.mark.parametrize("vector", [False, True])
@pytest.mark.parametrize("precision", ["float", "double"])
def test_the_sqrt_and_divide_chains_are_the_instructions_they_time(bench_functions, precision: str,
                                                                   vector: bool) -> None:
    """peak_sqrt and peak_div time the hardware's scalar square root and divide: 16 of them per
    round in registers, no call (without -fno-math-errno, sqrt checks its argument and may call
    libm's). peak_vsqrt and peak_vdiv time the vector unit's: packed instructions only (vsqrtps,
    vdivpd, ...), no scalar one and no call, whatever the width."""
    scalar_suffix, packed_suffix = ("ss", "ps") if precision == "float" else ("sd", "pd")
    prefix = "vector_root_or_divide_chains" if vector else "::root_or_divide_chains"
    for divide, instruction in ((False, "sqrt"), (True, "div")):
        (name,) = functions_named(bench_functions, f"{prefix}<{precision}, {str(divide).lower()}>(")
        body = [text for _, text in bench_functions[name]]
        scalar = [text for text in body if re.match(rf"v?{instruction}{scalar_suffix}\b", text)]
        assert not [text for text in body if text.startswith("call")], body
        if not vector:
            assert len(scalar) >= 16, body
            continue
        # Every vector of chains is its own operation in the round loop: at least 8 (12 ymm with
        # AVX2, 24 zmm with AVX-512). Lanes that started equal once let GCC merge half of them.
        # The loop with the most of them: an AVX-512 build's first loop fills the lanes (Zen 4).
        loop = _hottest_loop(bench_functions[name], rf"v?{instruction}{packed_suffix}\b")
        packed = [text for text in loop if re.match(rf"v?{instruction}{packed_suffix}\b", text)]
        assert len(packed) >= 8 and not scalar, loop
