"""PySPH on the accuracy study's problems (harness/analysis/cases.py PeerSeries): its runs are
planned at its sphbench series' resolutions, a failed run is a row, the study runs
without PySPH when it is not installed (and fails in one line when told to need it),
and the report's comparison of the codes picks the cheaper one per error level.
tools/pysph_accuracy.py itself is run where PySPH is installed (`make peers`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.studies.accuracy import (ACCURACY_PRESETS, PYSPH_TOOL, AccuracyConfig, PeerRun, plan_configurations,
                                    plan_peer_runs, pysph_version, run_peer)
from harness.analysis.summaries import code_comparison
from harness.build import REPO_ROOT
from harness.analysis.cases import CASE_NAMES, CASES, case_named
from harness.studies.peers import DEFAULT_PYTHON, PeersUnavailable, check_pysph


@pytest.mark.parametrize("preset", sorted(ACCURACY_PRESETS))
def test_peers_run_at_their_series_resolutions(drivers, preset: str) -> None:
    """Every peer run has the h of a run of its sphbench series (the same spacing), one per
    resolution up to the peer's most_cells, and only cases with peers plan any."""
    configurations = plan_configurations(drivers["float"], preset, CASE_NAMES)
    runs = plan_peer_runs(drivers["float"], preset, CASE_NAMES)
    assert {run.case for run in runs} == {case.name for case in CASES if case.peers} == {"dam_break",
                                                                                       "elliptical_drop", "taylor_green"}
    for case in (case for case in CASES if case.peers):
        for peer in case.peers:
            mine = [run for run in runs if run.case == case.name and run.peer == peer]
            series = case.series[peer.series]
            cells = [c for c in series.cells[preset] if peer.most_cells is None or c <= peer.most_cells]
            sphbench = sorted(c.scene.params["h"] for c in configurations
                              if c.case == case.name and c.knob == "h" and c.scene.name == series.scene
                              and c.label == series.label
                              and round(series.h(c.scene, 1) / c.scene.params["h"]) in cells)
            assert sorted(run.h for run in mine) == pytest.approx(sphbench, rel=1e-12)
            assert len(mine) == len(cells) >= 2


def _config(tmp_path: Path, python: Path, pysph: str = "auto", cases: tuple[str, ...] = CASE_NAMES) -> AccuracyConfig:
    return AccuracyConfig(binaries={}, results_dir=tmp_path, pysph=pysph, python=python, cases=cases)


def test_without_pysph_the_study_says_so_and_runs_sphbench_alone(tmp_path: Path, capsys) -> None:
    missing = tmp_path / "no-such-python"
    assert pysph_version(_config(tmp_path, missing)) is None
    note = capsys.readouterr().err.strip().splitlines()
    assert len(note) == 1 and "PySPH is not available" in note[0] and "sphbench alone" in note[0]
    with pytest.raises(PeersUnavailable, match="PySPH is not available"):
        pysph_version(_config(tmp_path, missing, "yes"))
    assert pysph_version(_config(tmp_path, missing, "no")) is None
    # A case without peers asks for no PySPH at all.
    assert pysph_version(_config(tmp_path, missing, "yes", ("energy",))) is None


def test_needing_pysph_without_it_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    done = harness("accuracy", "--results-dir", tmp_path, "--cases", "elliptical_drop", "--no-progress",
                   "--pysph", "yes", "--python", tmp_path / "no-such-python")
    assert done.returncode == 2 and "PySPH is not available" in one_error_line(done)
    assert not any(tmp_path.iterdir()), "nothing half-written"


def _drop_run(cells: int = 26) -> PeerRun:
    case = case_named("elliptical_drop")
    return PeerRun(case.name, case.peers[0], "elliptical_drop", cells, 5.2 / cells)


def test_a_peer_run_is_a_row_with_the_cases_metrics(tmp_path: Path, fake_pysph) -> None:
    row = run_peer(_drop_run(), _config(tmp_path, fake_pysph()))
    assert row["status"] == "ok" and row["code"] == row["scheme"] == "pysph" and row["knob"] == "h"
    assert row["scene"] == "elliptical_drop" and row["variant"] == "elliptical_drop"
    assert row["value"] == f"{5.2 / 26:g}" and row["n"] == 26 * 26 and row["steps"] == 260
    assert row["minor_error"] == pytest.approx(1 / 26) and row["time_to_solution"] == pytest.approx(2.6)
    assert row["ns_per_particle_step"] == pytest.approx(1e9 * 2.6 / (260 * 676))
    assert json.loads(row["axes"]) == pytest.approx([0.5 + 1 / 26, 1.9 - 1 / 26])


def test_a_failed_peer_run_is_a_row_with_its_reason(tmp_path: Path, fake_pysph, capsys) -> None:
    row = run_peer(_drop_run(), _config(tmp_path, fake_pysph(fail=True)))
    assert row["status"] == "failed" and row["skip_reason"] == "pysph: something went wrong"
    assert "minor_error" not in row
    assert "warning: elliptical_drop pysph cells=26: pysph: something went wrong" in capsys.readouterr().out


def test_a_peer_run_whose_dt_collapsed_is_an_unstable_row(tmp_path: Path, fake_pysph, capsys) -> None:
    row = run_peer(_drop_run(), _config(tmp_path, fake_pysph(collapse=True)))
    assert row["status"] == "unstable" and "adaptive dt" in row["skip_reason"] and row["steps"] == 1234
    assert "minor_error" not in row and "unstable: its adaptive dt" in capsys.readouterr().out


def _summary(rows: list[tuple[str, str, str, float, float, float, float]]) -> pd.DataFrame:
    """Configurations of the dam break: (code, knob, value, h, seconds, front, height)."""
    return pd.DataFrame([dict(case="dam_break", code=code, scheme="pysph" if code == "pysph" else "wcsph",
                              scene="dam_break_wcsph", knob=knob, value=value, h=h, n=100, status="ok", time=seconds,
                              front_rms=front, height_rms=height)
                         for code, knob, value, h, seconds, front, height in rows])


def test_the_cheaper_code_per_error_level() -> None:
    summary = _summary([
        ("sphbench", "h", "0.05", 0.05, 1.0, 0.12, 0.09),
        ("sphbench", "h", "0.025", 0.025, 8.0, 0.14, 0.07),
        ("sphbench", "alpha", "0.05", 0.05, 1.2, 0.09, 0.05),
        ("pysph", "h", "0.05", 0.05, 4.0, 0.09, 0.045),
        ("pysph", "h", "0.025", 0.025, 30.0, 0.11, 0.04),
    ])
    # The reference scheme's own scene at PySPH's h is another spacing: not paired.
    summary = pd.concat([summary, _summary([("sphbench", "h", "0.05", 0.05, 0.2, 0.2, 0.2)]).assign(
        scheme="reference", scene="dam_break")], ignore_index=True)
    versus, equal = code_comparison(summary)
    table = pd.DataFrame(versus).set_index(["error", "error_at_most"])
    # front <= 0.15: sphbench in 1 s against PySPH's 4 s.
    assert table.loc[("front_rms", 0.15), "cheaper"] == "sphbench" and table.loc[("front_rms", 0.15), "ratio"] == 4
    # Both picks are their series' coarsest runs: the ratio is a bound.
    assert table.loc[("front_rms", 0.15), "at_coarsest"] == "sphbench, pysph"
    # front <= 0.1: sphbench's alpha 0.05 (1.2 s), PySPH at h 0.05 (4 s).
    row = table.loc[("front_rms", 0.1)]
    assert row["sphbench_configuration"] == "wcsph alpha=0.05" and row["ratio"] == pytest.approx(4 / 1.2)
    assert row["at_coarsest"] == "pysph", "a knob variation is no coarsest run"
    # front <= 0.06: neither code reaches it.
    assert table.loc[("front_rms", 0.06), "cheaper"] == "neither" and np.isnan(table.loc[("front_rms", 0.06), "ratio"])
    # height <= 0.06: both; sphbench's alpha run again, and every error of each code's pick beside it.
    assert table.loc[("height_rms", 0.06), "pysph_front_rms"] == pytest.approx(0.09)
    # The runs along h at PySPH's scene and h: both codes at each, the variation and the
    # reference scheme left out.
    assert sorted(zip(equal["h"], equal["code"])) == [(0.025, "pysph"), (0.025, "sphbench"), (0.05, "pysph"),
                                                      (0.05, "sphbench")]


def test_one_code_alone_compares_nothing() -> None:
    versus, equal = code_comparison(_summary([("sphbench", "h", "0.05", 0.05, 1.0, 0.12, 0.09)]))
    assert versus == [] and equal.empty


def _pysph_installed() -> bool:
    try:
        check_pysph(DEFAULT_PYTHON)
    except PeersUnavailable:
        return False
    return True


@pytest.mark.skipif(not _pysph_installed(), reason="PySPH is optional: `make peers` installs it")
def test_the_dt_guard_stops_a_collapse_not_a_short_step() -> None:
    """tools/pysph_accuracy.py's DtGuard: one step cut short to land on an output, however
    short, passes; dt held below 1/100 of its largest for `steps` steps stops the run."""
    sys.path.insert(0, str(REPO_ROOT / "tools"))
    try:
        from pysph_accuracy import DtCollapse, DtGuard
    finally:
        sys.path.remove(str(REPO_ROOT / "tools"))

    class Solver:
        dt, t, count = 1e-4, 0.0, 0

    guard, solver = DtGuard(factor=100, steps=5), Solver()
    for dt in (1e-4, 1e-9, 1e-4, *[5e-7] * 4, 1e-4):
        solver.dt = dt
        guard(solver)
    solver.dt = 5e-7
    for _ in range(4):
        guard(solver)
    with pytest.raises(DtCollapse, match=r"below 1/100 of its largest \(0.0001 s\) for 5 steps"):
        guard(solver)


@pytest.mark.skipif(not _pysph_installed(), reason="PySPH is optional: `make peers` installs it")
def test_pysphs_drop_measured_with_the_same_metrics(tmp_path: Path, binaries) -> None:
    """PySPH's own elliptical_drop at 26 cells across: its start is the circle (floors within
    the fill's resolution), its major axis within 2% of Monaghan's ODE and its minor within 5%
    (measured: -1.3% and +3.3%)."""
    done = subprocess.run([str(DEFAULT_PYTHON), str(PYSPH_TOOL), "--case", "elliptical_drop", "--cells", "26",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=600,
                          cwd=REPO_ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"}, check=False)
    assert done.returncode == 0, done.stderr
    measured = json.loads(done.stdout.strip().splitlines()[-1])
    assert measured["status"] == "ok" and measured["steps"] > 0 and measured["seconds"] > 0
    assert abs(measured["major_floor"]) < 0.02 and abs(measured["minor_floor"]) < 0.02
    assert abs(measured["major_error"]) < 0.02 and abs(measured["minor_error"]) < 0.05
    assert set(case_named("elliptical_drop").columns) <= set(measured)

