"""The peers study (harness/studies/peers.py, harness/analysis/peer_report.py, `make peers`)
without PySPH: reading PySPH's log (a recorded sample from a real run of
tools/pysph_dam_break.py, tests/data/pysph_dam_break_2d.log, with the result
file beside it), the rows of both codes, the interleaved plan, the matched
sphbench geometry, the one-line failure when the interpreter has no PySPH, and
the report section from a synthetic study. No timing is asserted."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pandas as pd
import pytest

from harness.build import REPO_ROOT
from harness.driver import Driver, RunError
from harness.errors import HarnessInputError
from harness.analysis.peer_report import TARGET_RATIO, peer_particles, peer_section, peer_summary, target_verdict
from harness.studies.peers import (COLUMNS, PeersUnavailable, PlannedRun, check_pysph, default_variant, matched_scene,
                           parse_pysph_log, plan_runs, pysph_command, pysph_fluid_shape, pysph_row, sphbench_extras,
                           timed_span)
from harness.registry import Registry
from harness.report.document import _table, write_report
from harness.kinds import REPORT_SECTIONS
from harness.scene import load_scene
from harness.study import StudyWriter, check_study_output, load_study


@pytest.fixture(scope="module")
def sample(data_dir: Path) -> tuple[str, dict]:
    """PySPH 1.0b2's log of 8 iterations at dx = 0.03 on 1 thread, and the result file."""
    return ((data_dir / "pysph_dam_break_2d.log").read_text(encoding="utf-8"),
            json.loads((data_dir / "pysph_dam_break_2d.result.json").read_text(encoding="utf-8")))


def test_the_log_gives_every_iteration_the_particles_and_the_times(sample) -> None:
    log = parse_pysph_log(sample[0])
    assert list(log.iterations["iteration"]) == list(range(8))
    assert log.particles == {"fluid": 2278, "boundary": 1660, "total": 3938}
    assert log.setup_seconds == pytest.approx(0.2231) and log.run_seconds == pytest.approx(0.09366)
    assert log.iterations["stamp"].is_monotonic_increasing
    assert log.iterations["dt"].iloc[-1] == pytest.approx(1.2e-5)


def test_the_timed_span_runs_from_the_warm_up_iteration_to_the_last(sample) -> None:
    iterations = parse_pysph_log(sample[0]).iterations
    steps, seconds = timed_span(iterations, warmup=2)
    # Iteration=2 stamped 04:00:43,493 and Iteration=7 at 04:00:43,547 in the sample.
    assert steps == 5 and seconds == pytest.approx(0.054, abs=1e-6)
    assert timed_span(iterations, warmup=0) == (7, pytest.approx(0.076, abs=1e-6))
    with pytest.raises(RunError, match="not past the 7 warm-up"):
        timed_span(iterations, warmup=7)


def test_a_log_without_iterations_is_a_run_error(sample) -> None:
    head = sample[0].split("Iteration=0")[0].rsplit("\n", 1)[0]
    with pytest.raises(RunError, match="no iteration"):
        parse_pysph_log(head)
    with pytest.raises(RunError):
        parse_pysph_log("")


def test_a_pysph_row_divides_by_the_fluid_particles(sample) -> None:
    log, result = parse_pysph_log(sample[0]), sample[1]
    row = pysph_row(log, result, PlannedRun(3, 0.03, 1, "pysph"), warmup=2, cores=2, scheme="wcsph")
    assert set(row) <= set(COLUMNS)
    assert (row["code"], row["variant"], row["resolution"], row["repetition"], row["status"]) == \
        ("pysph", "pysph", 0.03, 3, "ok")
    assert (row["n"], row["boundary_particles"], row["total_particles"], row["steps"]) == (2278, 1660, 3938, 5)
    assert row["interactions_per_step"] == 43358 + 1148 + 1148
    assert row["ns_per_particle_step"] == pytest.approx(1e9 * 0.054 / (2278 * 5), rel=1e-6)
    assert row["ns_per_total_particle_step"] == pytest.approx(1e9 * 0.054 / (3938 * 5), rel=1e-6)
    assert row["ns_per_interaction"] == pytest.approx(1e9 * 0.054 / (45654 * 5), rel=1e-6)
    assert row["precision"] == "double" and row["parallel"] is True and row["oversubscribed"] is False
    assert row["pysph_run_seconds"] == pytest.approx(0.09366)


def test_a_blown_up_pysph_run_keeps_its_status(sample) -> None:
    result = {**sample[1], "status": "non_finite"}
    row = pysph_row(parse_pysph_log(sample[0]), result, PlannedRun(0, 0.03, 2, "pysph"), warmup=2, cores=1,
                    scheme="wcsph")
    assert row["status"] == "non_finite" and row["oversubscribed"] is True


@pytest.mark.parametrize("pair_visits, ordered", [(1, 2 * 33217), (2, 33217)])
def test_sphbench_interactions_are_ordered_pairs(pair_visits: int, ordered: int) -> None:
    row = {"n": 2278, "boundary_particles": 1644, "steps": 10, "seconds": 0.02, "pair_interactions": 33217 * 10,
           "time": 0.001}
    extras = sphbench_extras(row, 0.03, 0.0075, pair_visits)
    assert extras["interactions_per_step"] == ordered
    assert extras["ns_per_interaction"] == pytest.approx(1e9 * 0.02 / (10 * ordered))
    assert extras["ns_per_total_particle_step"] == pytest.approx(1e9 * 0.02 / (10 * (2278 + 1644)))
    assert (extras["code"], extras["resolution"], extras["dx"], extras["total_particles"]) == \
        ("sphbench", 0.03, 0.0075, 3922)


def test_the_plan_interleaves_the_codes_repetition_by_repetition() -> None:
    plan = plan_runs((0.03, 0.02), (1, 2), 3)
    assert len(plan) == 3 * 2 * 2 * 2
    assert [run.code for run in plan] == ["pysph", "sphbench"] * 12
    assert [run.repetition for run in plan] == sorted(run.repetition for run in plan)
    for repetition in range(3):
        block = [(run.dx, run.threads, run.code) for run in plan if run.repetition == repetition]
        assert block == [(dx, threads, code) for dx in (0.03, 0.02) for threads in (1, 2)
                         for code in ("pysph", "sphbench")]
    # every PySPH run is followed by sphbench at the same point
    for pysph, sphbench in zip(plan[::2], plan[1::2]):
        assert (pysph.repetition, pysph.dx, pysph.threads) == (sphbench.repetition, sphbench.dx, sphbench.threads)


def test_the_pysph_command_times_steps_after_the_warm_up(tmp_path: Path) -> None:
    command = pysph_command(Path("/py"), 0.02, 1.3, 200, 20, tmp_path / "out", tmp_path / "r.json")
    assert command[:2] == ["/py", str(REPO_ROOT / "tools" / "pysph_dam_break.py")]
    options = command[command.index("--") + 1:]
    assert options[options.index("--max-steps") + 1] == "221"  # the last iteration's stamp ends the span
    assert options[options.index("--dx") + 1] == "0.02" and options[options.index("--hdx") + 1] == "1.3"
    assert "--openmp" in options and "--disable-output" in options
    assert options[options.index("-v") + 1] == "debug"


@pytest.mark.parametrize("dx", [0.03, 0.02, 0.015])
def test_sphbench_runs_pysphs_fluid_count_and_neighbours(binaries: dict[str, Path], dx: float) -> None:
    driver = Driver.load(binaries["float"])
    scene = matched_scene(load_scene(REPO_ROOT / "scenes" / "dam_break_wcsph.toml", driver.flags), dx)
    columns, rows = pysph_fluid_shape(dx)
    assert driver.particle_count(scene) == columns * rows
    assert scene.spacing == pytest.approx(dx / 4)
    assert scene.params["h"] / scene.spacing == pytest.approx(2.6)  # PySPH's support 2h = 2 * 1.3 dx


def test_pysph_fluid_shape_is_its_block() -> None:
    assert pysph_fluid_shape(0.03) == (34, 67)  # 2278, as the sample's log counts
    assert pysph_fluid_shape(0.02) == (51, 101)
    assert pysph_fluid_shape(0.01) == (101, 201)


def test_the_matched_scene_needs_boundary_particles(binaries: dict[str, Path]) -> None:
    driver = Driver.load(binaries["float"])
    with pytest.raises(HarnessInputError, match="boundary_particles"):
        matched_scene(load_scene(REPO_ROOT / "scenes" / "dam_break.toml", driver.flags), 0.03)


def _registry(*names: str, recommended: str | None = None) -> Registry:
    return Registry.from_json({"variants": [dict(name=name, description="", parallel=True, pair_visits=1,
                                                 reorders=True, sorted_cells=True, skin_lists=False, cost_exponent=1,
                                                 oracle=index == 0, recommended=name == recommended, setup=False)
                                            for index, name in enumerate(names)]})


def test_the_default_variant_is_the_recommended_one() -> None:
    """A trait of the registry's rows, whatever the names: the recommended row, else the oracle."""
    assert default_variant(_registry("first", "second", "third", recommended="second")) == "second"
    assert default_variant(_registry("first", "second")) == "first"


@pytest.fixture
def python_without_pysph(tmp_path: Path) -> Path:
    """An interpreter that cannot import PySPH: this one without its site-packages."""
    path = tmp_path / "python"
    path.write_text(f"#!/bin/sh\nexec {sys.executable} -S -I \"$@\"\n")
    path.chmod(0o755)
    return path


def test_an_interpreter_without_pysph_is_one_line(python_without_pysph: Path, tmp_path: Path) -> None:
    with pytest.raises(PeersUnavailable, match="PySPH cannot be imported.*No module named 'pysph'") as caught:
        check_pysph(python_without_pysph)
    assert "\n" not in str(caught.value) and "requirements-peers.txt" in str(caught.value)
    with pytest.raises(PeersUnavailable, match="no Python interpreter"):
        check_pysph(tmp_path / "missing" / "python")


def test_make_peers_without_pysph_says_why_in_one_line(python_without_pysph: Path, tmp_path: Path, harness,
                                                       one_error_line) -> None:
    done = harness("peers", "--python", python_without_pysph, "--results-dir", tmp_path, "--dx", "0.03")
    assert done.returncode == 2
    assert "No module named 'pysph'" in one_error_line(done)
    assert not list(tmp_path.glob("peers-*"))


@pytest.mark.parametrize("args, words", [
    (("--dx", "0.03,0.03"), "repeats"),
    (("--dx", "-0.02"), "--dx must be a number > 0"),
    (("--threads", "0"), "--threads"),
    (("--pysph-steps", "0"), "--pysph-steps must be >= 1"),
    (("--variant", "nonesuch"), "unknown variant"),
    (("--scene", "scenes/dam_break.toml"), "boundary_particles"),
])
def test_peers_bad_input_is_one_line(tmp_path: Path, harness, one_error_line, args, words) -> None:
    done = harness("peers", "--results-dir", tmp_path, "--python", tmp_path / "no-python", *args)
    assert done.returncode == 2 and words in one_error_line(done)


def _synthetic_study(results: Path, ratio: float = 6.0, repetitions: int = 5) -> Path:
    """A peers study whose PySPH rows are `ratio` times slower than sphbench's."""
    writer = StudyWriter(check_study_output("peers", results), "peers",
                         {"pysph_version": "1.0b2", "variant": "gather", "pysph_hdx": 1.3,
                          "pysph_warmup": 20, "pysph_steps": 200, "precision": "float"},
                         REPO_ROOT, COLUMNS)
    for run in plan_runs((0.03, 0.02), (1, 2), repetitions):
        n = {0.03: 2278, 0.02: 5151}[run.dx]
        sphbench = 1000.0 / run.threads + run.repetition
        ns = sphbench * ratio if run.code == "pysph" else sphbench
        writer.append(dict(code=run.code, variant="pysph" if run.code == "pysph" else "gather", resolution=run.dx,
                           dx=run.dx if run.code == "pysph" else run.dx / 4, n=n, threads=run.threads,
                           boundary_particles=1660 if run.code == "pysph" else 1644, steps=200,
                           repetition=run.repetition, status="ok", seconds_per_step=ns * n * 1e-9,
                           ns_per_particle_step=ns, interactions_per_step=20 * n, ns_per_interaction=ns / 20,
                           h=0.039, time_reached=0.03))
    writer.finish()
    return writer.folder


def test_the_summary_pairs_the_codes_at_each_point(tmp_path: Path) -> None:
    study = load_study(_synthetic_study(tmp_path, ratio=6.0))
    summary = peer_summary(study.runs)
    assert list(zip(summary["resolution"], summary["threads"])) == [(0.03, 1), (0.03, 2), (0.02, 1), (0.02, 2)]
    assert summary["ratio"].to_numpy() == pytest.approx([6.0] * 4)
    assert (summary["ratio_low"] <= summary["ratio"]).all() and (summary["ratio"] <= summary["ratio_high"]).all()
    assert list(summary["n"]) == [2278, 2278, 5151, 5151] and (summary["samples"] == 5).all()
    assert summary["sphbench_ns_per_interaction"].to_numpy() == pytest.approx(
        summary["sphbench_ns_per_particle_step"].to_numpy() / 20)
    particles = peer_particles(study.runs)
    assert particles["neighbours_per_particle"].to_numpy() == pytest.approx([20.0] * 4)


def test_a_point_missing_one_code_is_left_out(tmp_path: Path) -> None:
    runs = load_study(_synthetic_study(tmp_path)).runs
    runs.loc[(runs["code"] == "sphbench") & (runs["resolution"] == 0.02), "status"] = "escaped"
    summary = peer_summary(runs)
    assert set(summary["resolution"]) == {0.03}


@pytest.mark.parametrize("ratio, words", [(6.0, "met at every point"), (2.0, "not met at any point")])
def test_the_verdict_reports_the_measured_ratio(tmp_path: Path, ratio: float, words: str) -> None:
    summary = peer_summary(load_study(_synthetic_study(tmp_path, ratio=ratio)).runs)
    verdict = target_verdict(summary)
    assert words in verdict and f"{ratio:.2f}x" in verdict
    assert TARGET_RATIO == 5.0


def test_the_report_has_the_section_against_pysph(tmp_path: Path) -> None:
    folder = _synthetic_study(tmp_path / "results", ratio=6.0, repetitions=3)
    written = write_report({"peers": load_study(folder)}, tmp_path / "reports", REPORT_SECTIONS)
    text = (tmp_path / "reports" / "REPORT.md").read_text()
    assert tmp_path / "reports" / "REPORT.md" in written
    section = text[text.index("## Against PySPH"):]
    assert folder.name in section and "PySPH dx" in section and "sphbench ns/particle-step" in section
    # medians of 3 repetitions: sphbench 1000 + 1, PySPH 6 times that
    assert "| 0.03 | 2278 | 1 | 6006 | 1001 | 6 |" in section
    assert section.index("| 0.03 | 2278 | 1 |") < section.index("| 0.02 | 5151 | 1 |")  # coarsest first
    assert "WARNING: 3 repetitions" in section and "What differs" in section


def test_the_report_without_a_peers_study_says_how_to_make_one(tmp_path: Path) -> None:
    text = peer_section(None, _table)
    assert text.startswith("## Against PySPH") and "`make peers`" in text


def test_report_command_finds_the_newest_peers_study(tmp_path: Path, harness) -> None:
    results = tmp_path / "results"
    _synthetic_study(results, ratio=2.0)
    newest = _synthetic_study(results, ratio=7.0)
    done = harness("report", "--results-dir", results, "--reports-dir", tmp_path / "reports")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "reports" / "REPORT.md").read_text()
    assert newest.name in text and "7.00x" in text


def test_a_peers_study_without_its_columns_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    folder = _synthetic_study(tmp_path / "results")
    runs = pd.read_csv(folder / "runs.csv").drop(columns=["code"])
    runs.to_csv(folder / "runs.csv", index=False)
    done = harness("report", "--peers", folder, "--results-dir", tmp_path / "none", "--reports-dir", tmp_path / "r")
    assert done.returncode == 2 and "lacks the column(s) code" in one_error_line(done)


def test_nan_never_reaches_a_ratio(tmp_path: Path) -> None:
    runs = load_study(_synthetic_study(tmp_path)).runs
    assert not any(math.isnan(value) for value in peer_summary(runs)["ratio"])
