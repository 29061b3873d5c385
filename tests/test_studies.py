"""The studies end to end (issue 4): sweep-n and sweep-threads into study
folders, report from them alone, fit and check, and bad harness input."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.studies.accuracy import ACCURACY_PRESETS, plan_configurations
from harness.analysis.cases import CASE_NAMES
from harness.build import REPO_ROOT
from harness.schedule import StepSchedule
from harness.study import RUN_COLUMNS, load_study
from harness.schedule import steps_for


def pair_of(registry) -> dict[str, str]:
    """The variants the small studies run, by property: the all-pairs oracle and the
    setup cell list (n sweep), a serial O(n) variant and a parallel one (thread sweep)."""
    return {"all_pairs": registry.oracle.name, "cell_list": registry.setup.name,
            "serial": next(v.name for v in registry if not v.parallel and v.cost_exponent == 1),
            "parallel": next(v.name for v in registry if v.parallel)}


def sweep(harness, binary: Path, results: Path, *extra: str,
          variants: str = "naive,binned") -> subprocess.CompletedProcess[str]:
    return harness(
        "sweep-n", "--variants", variants, "--h", "0.05,0.035", "--repetitions", "3", "--steps", "5",
        "--min-n", "0", "--name", "tiny", "--results-dir", results, "--binary", binary, "--no-progress", *extra,
    )


def only_study(results: Path) -> Path:
    folders = [path for path in results.iterdir() if path.is_dir()]
    assert len(folders) == 1, folders
    return folders[0]


@pytest.fixture(scope="module")
def studies(tmp_path_factory, binaries, harness, registry) -> dict[str, Path]:
    """A small n sweep (2 variants, 2 sizes, 3 repetitions) and a small thread sweep."""
    names = pair_of(registry)
    results = tmp_path_factory.mktemp("results")
    done = sweep(harness, binaries["float"], results, variants=f"{names['all_pairs']},{names['cell_list']}")
    assert done.returncode == 0, done.stderr
    n_folder = only_study(results)
    done = harness("sweep-threads", "--variants", f"{names['serial']},{names['parallel']}", "--h", "0.02", "--threads", "1,2,3",
                   "--repetitions", "3", "--steps", "20", "--results-dir", results, "--binary", binaries["float"],
                   "--no-progress")
    assert done.returncode == 0, done.stderr
    assert "warning: 3 repetitions" in done.stderr
    thread_folder = next(path for path in results.iterdir() if path.name.startswith("threads-"))
    return {"results": results, "n": n_folder, "threads": thread_folder, "stdout": done.stdout, **names}


def test_n_sweep_writes_runs_and_meta(studies) -> None:
    runs = pd.read_csv(studies["n"] / "runs.csv")
    assert list(runs.columns) == list(RUN_COLUMNS)
    assert len(runs) == 2 * 2 * 3 and (runs["status"] == "ok").all()
    assert (runs["steps"] == 5).all() and (runs["warmup_steps"] == 2).all()
    # Repetitions interleaved: every point once before any point twice.
    assert list(runs["repetition"]) == [0] * 4 + [1] * 4 + [2] * 4
    phases = runs[["phases_prepare", "phases_density", "phases_accel", "phases_integrate"]].sum(axis=1)
    assert phases.to_numpy() == pytest.approx(runs["seconds"].to_numpy(), rel=1e-6)
    meta = json.loads((studies["n"] / "meta.json").read_text())
    assert meta["kind"] == "n_sweep" and meta["complete"] and not meta["interrupted"]
    for key in ("cpu_model", "cores", "caches", "memory_bytes", "libraries"):
        assert key in meta["machine"]
    assert meta["build"]["compiler"] and "-O3" in meta["build"]["flags"]
    assert "git_commit" in meta and "command_line" in meta and meta["runs"] == 12
    assert set(meta["fits"]) == {studies["all_pairs"], studies["cell_list"]}


def test_thread_sweep_runs_serial_variants_once_and_marks_oversubscription(studies) -> None:
    runs = pd.read_csv(studies["threads"] / "runs.csv")
    serial_runs, parallel_runs = runs[runs["variant"] == studies["serial"]], runs[runs["variant"] == studies["parallel"]]
    assert set(serial_runs["threads"]) == {1} and set(parallel_runs["threads"]) == {1, 2, 3}
    assert len(runs) == 3 * (1 + 3)
    cores = json.loads((studies["threads"] / "meta.json").read_text())["settings"]["cores"]
    assert (runs["oversubscribed"] == (runs["threads"] > cores)).all()
    assert (runs.groupby("variant")["steps"].nunique() == 1).all()
    assert "speedup_vs_best_serial" in studies["stdout"] and "Amdahl" in studies["stdout"]


def test_report_from_results_alone(studies, tmp_path: Path, harness) -> None:
    reports = tmp_path / "reports"
    done = harness("report", "--results-dir", studies["results"], "--reports-dir", reports)
    assert done.returncode == 0, done.stderr
    for name in ("n_sweep.png", "threads.png", "phases.png"):
        assert (reports / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (reports / "REPORT.md").read_text()
    for needle in ("## Machine", "Log-log slopes", "Figure of merit", "Where the time goes", "## Threads",
                   "karp_flatt", "Amdahl", "WARNING: some points have only 3 repetitions", studies["n"].name):
        assert needle in text, needle


def test_fit_reprints_the_fits(studies, harness) -> None:
    done = harness("fit", studies["n"])
    assert done.returncode == 0
    assert f"{studies['all_pairs']}: slope" in done.stdout and f"{studies['cell_list']}: slope" in done.stdout
    done = harness("fit", studies["threads"])
    assert done.returncode == 0 and studies["parallel"] in done.stdout


def test_interrupted_study_stays_readable(studies, tmp_path: Path) -> None:
    """runs.csv is appended run by run: a study cut short still loads, minus its unwritten rows."""
    copy = tmp_path / "cut"
    copy.mkdir()
    lines = (studies["n"] / "runs.csv").read_text().splitlines(keepends=True)
    (copy / "runs.csv").write_text("".join(lines[:6]))
    meta = json.loads((studies["n"] / "meta.json").read_text())
    meta.update(complete=False, interrupted=True)
    (copy / "meta.json").write_text(json.dumps(meta))
    assert len(load_study(copy).runs) == 5


def test_sweep_with_a_target_n_list(binaries, tmp_path: Path, harness) -> None:
    done = harness("sweep-n", "--variants", "binned", "--n", "200,800", "--repetitions", "1", "--steps", "3",
                   "--min-n", "0", "--results-dir", tmp_path, "--binary", binaries["float"], "--no-progress")
    runs = pd.read_csv(only_study(tmp_path) / "runs.csv")
    assert sorted(runs["n"]) == pytest.approx([200, 800], rel=0.25)
    assert "warning: 1 repetitions" in done.stderr


def replay_schedule(study: Path) -> pd.DataFrame:
    """The first repetition's rows of an n sweep beside what harness/schedule.py decides for each
    point when fed the times those rows recorded, in the order the sweep ran them: columns
    planned_steps (NaN where skipped) and planned_reason."""
    settings = json.loads((study / "meta.json").read_text())["settings"]
    runs = pd.read_csv(study / "runs.csv")
    first = runs[runs["repetition"] == 0].copy()
    schedule = StepSchedule(
        target_seconds=settings["target_seconds"], point_budget=settings["point_budget"],
        min_steps=settings["min_steps"], max_steps=settings["max_steps"], fixed_steps=settings["steps"],
        first_point_steps=steps_for(int(first["n"].min()), settings["pair_budget"], settings["min_steps"],
                                    settings["max_steps"]))
    steps, reasons = [], []
    for row in first.itertuples(index=False):
        plan = schedule.plan(row.variant, int(row.n))
        steps.append(plan.steps if plan.steps is not None else float("nan"))
        reasons.append(plan.reason)
        if row.status == "ok":
            schedule.record(row.variant, int(row.n), float(row.seconds_per_step))
    return first.assign(planned_steps=steps, planned_reason=reasons)


def test_sweep_of_two_variants_skips_what_is_over_budget(binaries, tmp_path: Path, harness, registry) -> None:
    """A point is skipped when the variant's own smaller points predict it over the point budget,
    and so is every larger point of that variant (harness/schedule.py). The predictions rest on
    times measured on a machine that may be busy, so the test does not say which points a cell
    list runs: it replays the schedule on the times the sweep recorded, which must give exactly
    the rows the sweep wrote, quiet or loaded. (Beside six busy loops on the 2-core machine the
    cell list's n = 169 step took 180 us; one point extrapolates with slope 2, the worst case, so
    n = 4356 was predicted at 1.19 s for 10 steps and skipped under the 1 s budget.) What load
    cannot undo is asserted too: every variant's first point runs, having nothing to predict
    from, and the all-pairs variant is over the budget at n = 38809, where its 10 steps were
    predicted at 42.5 s on a quiet machine (load only raises that)."""
    names = pair_of(registry)
    harness("sweep-n", "--variants", f"{names['all_pairs']},{names['cell_list']}", "--h", "0.05,0.01,0.0033", "--repetitions", "2",
            "--point-budget", "1", "--target-seconds", "0.01", "--min-n", "0",
            "--results-dir", tmp_path, "--binary", binaries["float"], "--no-progress")
    study = only_study(tmp_path)
    runs = pd.read_csv(study / "runs.csv")
    assert len(runs) == 3 * 2 * 2
    replayed = replay_schedule(study)
    skipped = replayed["status"] == "skipped"
    assert (skipped == replayed["planned_steps"].isna()).all(), replayed[["variant", "n", "status", "planned_reason"]]
    assert (replayed.loc[skipped, "skip_reason"] == replayed.loc[skipped, "planned_reason"]).all()
    assert (replayed.loc[~skipped, "status"] == "ok").all()
    assert (replayed.loc[~skipped, "steps"] == replayed.loc[~skipped, "planned_steps"]).all()
    # Every repetition repeats the first one's decisions.
    decisions = runs.pivot(index=["variant", "n"], columns="repetition", values="steps")
    assert (decisions.nunique(axis=1, dropna=False) == 1).all(), decisions
    smallest = runs[runs["n"] == runs["n"].min()]
    assert (smallest["status"] == "ok").all()
    largest_all_pairs = runs[(runs["variant"] == names["all_pairs"]) & (runs["n"] == runs["n"].max())]
    assert len(largest_all_pairs) == 2 and (largest_all_pairs["status"] == "skipped").all()
    assert largest_all_pairs["skip_reason"].str.contains("budget").all()
    # dt shrinks with h: dt = 1e-4 * h / 0.05.
    ok = runs[runs["status"] == "ok"]
    assert ok["dt"].to_numpy() == pytest.approx((1e-4 * ok["h"] / 0.05).to_numpy())


def test_unstable_sweep_points_are_kept_but_not_fitted(binaries, tmp_path: Path, registry, harness,
                                                       unstable_scene: Path) -> None:
    oracle = registry.oracle.name
    done = harness("sweep-n", "--variants", oracle, "--scene", unstable_scene, "--h", "0.05,0.035", "--repetitions", "2",
                   "--steps", "200", "--min-n", "0", "--results-dir", tmp_path / "results",
                   "--binary", binaries["float"], "--no-progress")
    assert done.returncode == 1
    *warnings, last = done.stderr.strip().splitlines()
    assert last.startswith(f"harness: error: no fit for {oracle}")
    assert sum("unstable" in line for line in warnings) == 4
    runs = pd.read_csv(only_study(tmp_path / "results") / "runs.csv")
    assert len(runs) == 4 and (runs["status"] != "ok").all()


def test_check_prints_a_table_within_tolerance(binaries, harness) -> None:
    """Every state (the scene's start, a cloud and a mid-flight state at n >= 1000, the cloud in
    a periodic box) for each variant, each row's verdict ok."""
    done = harness("check", "scenes/drop.toml", "--variants", "naive,symmetric", "--steps", "20")
    assert done.returncode == 0, done.stderr
    header, *rows = done.stdout.splitlines()
    assert "rho_rel_error" in header and "position_error_after_20_steps" in header and header.split()[-1] == "verdict"
    cells = [row.split() for row in rows]
    assert sorted({(cell[0], cell[1]) for cell in cells}) == sorted(
        (state, variant) for state in ("start", "cloud", "mid-flight", "periodic") for variant in ("naive", "symmetric"))
    assert all(cell[-1] == "ok" for cell in cells)
    assert all(int(cell[2]) >= 1000 for cell in cells if cell[0] != "start")


def test_check_states_give_every_direction_pairs_and_walls_where_the_scheme_has_them(binaries) -> None:
    """The cloud is the fill moved within its extent and set moving, the same every time; a
    wcsph dam break gets a state with the generalized walls (its scheme has them) and a periodic
    one with the speed of sound of its first step, the reference's no wall state."""
    import tempfile

    from harness.driver import Driver
    from harness.particles import load_particles
    from harness.scene import load_scene
    from harness.studies.check import CLOUD_N, check_states

    driver = Driver.load(binaries["float"])
    with tempfile.TemporaryDirectory() as folder:
        wcsph = check_states(driver, load_scene(REPO_ROOT / "scenes/dam_break_wcsph.toml", driver.flags),
                             Path(folder), 600.0)
        assert [state.name for state in wcsph] == ["start", "cloud", "mid-flight", "periodic", "generalized walls"]
        cloud, fill = load_particles(wcsph[1].start), load_particles(Path(folder) / "fill.npy")
        assert len(cloud) >= CLOUD_N and np.hypot(cloud["vx"], cloud["vy"]).min() > 0
        moved = np.hypot(cloud["x"] - fill["x"][:len(cloud)], cloud["y"] - fill["y"][:len(cloud)])
        assert 0 < moved.max() <= 0.3 * np.sqrt(2) * wcsph[1].scene.spacing + 1e-9
        assert wcsph[3].scene.periodic == ("x", "y") and wcsph[3].scene.params["c0"] > 0
        assert "gravity" not in wcsph[3].scene.effects and "generalized_walls" in wcsph[4].scene.effects
        again = check_states(driver, load_scene(REPO_ROOT / "scenes/dam_break_wcsph.toml", driver.flags),
                             Path(folder), 600.0)
        assert np.array_equal(load_particles(again[1].start), cloud)
        reference = check_states(driver, load_scene(REPO_ROOT / "scenes/dam_break.toml", driver.flags),
                                 Path(folder), 600.0)
        assert [state.name for state in reference] == ["start", "cloud", "mid-flight", "periodic"]


def test_an_unstable_variant_is_a_row_naming_it() -> None:
    """A variant's run that blew up is its row, verdict unstable, with the step, particle and
    status, so that the table is still printed; the oracle's own failure is one line."""
    from harness.driver import RunError
    from harness.studies.check import CheckState, _unstable

    state = CheckState("cloud", None, Path("cloud.npy"))  # type: ignore[arg-type]
    error = RunError("run unstable", 3, {"n": 1156, "status": "energy_growth", "failed_step": 1168,
                                         "failed_particle": 77}, "")
    row = _unstable("mybinned", state, error, 50)
    assert row["verdict"] == "unstable" and row["variant"] == "mybinned" and row["state"] == "cloud"
    assert row["failures"] == "run unstable: status 'energy_growth' at step 1168, particle 77"


@pytest.mark.parametrize("scene", sorted((REPO_ROOT / "scenes").glob("*.toml")), ids=lambda path: path.stem)
def test_check_passes_on_every_shipped_scene(binaries, harness, scene: Path) -> None:
    """Every variant within the tolerances on every shipped scene, the still tank included:
    there the net acceleration is nearly 0 and the error is relative to |g| (issue 21, class 11)."""
    done = harness("check", scene, "--steps", "2")
    assert done.returncode == 0, (done.stdout, done.stderr)


def test_a_failing_check_names_the_field_and_the_tolerance() -> None:
    """At rest the oracle's net acceleration is nearly 0: relative to it, float's cancellation
    looks like a wrong force; relative to |g| it does not. A failure names field and limit."""
    from harness.analysis.compare import ForceErrors, force_errors
    from harness.tolerances import ACCEL_TOLERANCE
    records = np.zeros(3, dtype=[("id", "<i4"), ("rho", "<f8"), ("ax", "<f8"), ("ay", "<f8"), ("drho", "<f8")])
    records["id"], records["rho"], records["ay"] = [0, 1, 2], 1000.0, [0.01, -0.01, 0.02]
    moved = records.copy()
    moved["ay"] += 1e-4
    assert force_errors(moved, records).accel == pytest.approx(1e-4 / 0.02)
    assert force_errors(moved, records, accel_floor=9.8).accel == pytest.approx(1e-4 / 9.8)
    assert ForceErrors(0.0, 2 * ACCEL_TOLERANCE).failures == [f"accel_rel_error {2 * ACCEL_TOLERANCE:.3g} > "
                                                             f"{ACCEL_TOLERANCE:g}"]
    assert ForceErrors(0.0, 0.0).within_tolerance


@pytest.mark.parametrize(
    "extra, needle",
    [
        (("--variants", "naive,no_such_variant"), "no_such_variant"),
        (("--h", ""), "h list is empty"),
        (("--h", "0.05,-0.01"), "params.h"),
        (("--repetitions", "0"), "--repetitions"),
        (("--preset", "enormous"), "--preset"),
        (("--n", "0"), "n must be"),
    ],
)
def test_sweep_bad_input_exits_2(binaries, tmp_path: Path, extra: tuple[str, ...], needle: str, harness,
                                 one_error_line) -> None:
    done = sweep(harness, binaries["float"], tmp_path / "results", *extra)
    assert done.returncode == 2
    assert needle in one_error_line(done)
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").iterdir())


def test_thread_sweep_bad_input_exits_2(binaries, tmp_path: Path, harness, one_error_line) -> None:
    for extra, needle in ((("--threads", ""), "thread list is empty"), (("--threads", "2,4"), "must include 1"),
                          (("--variants", "warp"), "warp")):
        done = harness("sweep-threads", *extra, "--results-dir", tmp_path, "--binary", binaries["float"], "--no-progress")
        assert done.returncode == 2 and needle in one_error_line(done), done.stderr


def test_sweep_unwritable_output_exits_2(binaries, tmp_path: Path, one_error_line, harness) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = sweep(harness, binaries["float"], blocker / "results")
    assert done.returncode == 2
    assert "cannot write to" in one_error_line(done)


@pytest.mark.parametrize("damage", ["missing-meta", "bad-json", "no-kind", "bad-csv", "missing-column"])
def test_report_on_a_corrupt_results_folder_exits_2(studies, tmp_path: Path, damage: str, harness,
                                                    one_error_line) -> None:
    folder = tmp_path / "results" / "n_sweep-broken"
    folder.mkdir(parents=True)
    (folder / "runs.csv").write_text((studies["n"] / "runs.csv").read_text())
    (folder / "meta.json").write_text((studies["n"] / "meta.json").read_text())
    if damage == "missing-meta":
        (folder / "meta.json").unlink()
    elif damage == "bad-json":
        (folder / "meta.json").write_text("{not json")
    elif damage == "no-kind":
        (folder / "meta.json").write_text("{}")
    elif damage == "bad-csv":
        (folder / "runs.csv").write_bytes(b"\xff\xfe\x00garbage\n\"unclosed")
    else:
        (folder / "runs.csv").write_text("variant,n\nnaive,100\n")
    done = harness("report", "--n-sweep", folder, "--reports-dir", tmp_path / "reports")
    assert done.returncode == 2, done.stderr
    assert "n_sweep-broken" in one_error_line(done)


def test_report_with_no_studies_exits_2(tmp_path: Path, harness, one_error_line) -> None:
    done = harness("report", "--results-dir", tmp_path, "--reports-dir", tmp_path / "reports")
    assert done.returncode == 2 and "no study to report" in one_error_line(done)


def test_steps_for_clamps_the_pair_budget() -> None:
    assert steps_for(100, 2e8, 10, 2000) == 2000
    assert steps_for(1000, 2e8, 10, 2000) == 200
    assert steps_for(100000, 2e8, 10, 2000) == 10


def test_report_from_the_committed_reference_results(tmp_path: Path, harness, registry) -> None:
    """`make report` on a fresh clone: the reference studies in results/ rebuild the report."""
    done = harness("report", "--results-dir", REPO_ROOT / "results", "--reports-dir", tmp_path)
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "REPORT.md").read_text()
    assert "## Threads" in text and "Log-log slopes" in text
    assert set(registry.names) <= {
        line.split("|")[1].strip() for line in text.splitlines() if line.startswith("| ") and line.count("|") > 3}


def copy_study(source: Path, target: Path, keep=lambda runs: runs, complete: bool = True) -> Path:
    target.mkdir(parents=True)
    runs = pd.read_csv(source / "runs.csv")
    keep(runs).to_csv(target / "runs.csv", index=False)
    meta = json.loads((source / "meta.json").read_text())
    meta["complete"] = complete
    (target / "meta.json").write_text(json.dumps(meta))
    return target


def test_report_refuses_a_study_of_the_wrong_kind(studies, tmp_path: Path, harness, one_error_line) -> None:
    done = harness("report", "--results-dir", tmp_path, "--bench", studies["n"], "--reports-dir", tmp_path / "r")
    assert done.returncode == 2 and "not a bench one" in one_error_line(done)
    done = harness("report", "--results-dir", tmp_path, "--thread-sweep", studies["n"], "--reports-dir", tmp_path / "r")
    assert done.returncode == 2 and "not a thread_sweep one" in one_error_line(done)


def test_fit_on_a_bench_study(tmp_path: Path, harness) -> None:
    bench = next((REPO_ROOT / "results").glob("bench-*"))
    done = harness("fit", bench)
    assert done.returncode == 0, done.stderr
    assert "density" in done.stdout and "slope" in done.stdout


def test_report_on_a_study_without_successful_runs_writes_nothing(studies, tmp_path: Path, harness,
                                                                 one_error_line) -> None:
    broken = copy_study(studies["n"], tmp_path / "results" / "n_sweep-none",
                        keep=lambda runs: runs.assign(status="escaped"))
    done = harness("report", "--n-sweep", broken, "--reports-dir", tmp_path / "reports")
    assert done.returncode == 2 and "no successful runs" in one_error_line(done)
    assert not (tmp_path / "reports").exists() or not any((tmp_path / "reports").iterdir())


def test_thread_report_without_a_one_thread_run(studies, tmp_path: Path, harness, one_error_line) -> None:
    broken = copy_study(studies["threads"], tmp_path / "results" / "threads-no1",
                        keep=lambda runs: runs[runs["threads"] != 1])
    for command in (("report", "--thread-sweep", broken, "--reports-dir", tmp_path / "reports"), ("fit", broken)):
        done = harness(*command)
        assert done.returncode == 2 and "1-thread" in one_error_line(done)


def test_report_prefers_completed_studies(studies, tmp_path: Path, harness) -> None:
    results = tmp_path / "results"
    good = copy_study(studies["n"], results / "n_sweep-a-good")
    later = copy_study(studies["n"], results / "n_sweep-b-cut", keep=lambda runs: runs.head(2), complete=False)
    meta = json.loads((later / "meta.json").read_text())
    meta["created"] = "9999-01-01T00:00:00+00:00"
    (later / "meta.json").write_text(json.dumps(meta))
    done = harness("report", "--results-dir", results, "--reports-dir", tmp_path / "reports")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "reports" / "REPORT.md").read_text()
    assert good.name in text and later.name not in text


def test_a_sweep_whose_fit_failed_is_marked_and_never_picked(studies, binaries, tmp_path: Path, harness) -> None:
    """A complete sweep whose command failed (no fit: one repetition of two points) says so in its
    meta.json, and the report keeps the good study rather than this newer one."""
    from harness.study import latest_study

    results = tmp_path / "results"
    good = copy_study(studies["n"], results / "n_sweep-a-good")
    done = harness("sweep-n", "--variants", "binned", "--h", "0.05,0.035", "--repetitions", "1", "--steps", "2",
                   "--results-dir", results, "--binary", binaries["float"], "--no-progress")
    assert done.returncode == 1 and "no fit for binned" in done.stderr
    failed = next(folder for folder in results.iterdir() if folder != good)
    meta = json.loads((failed / "meta.json").read_text())
    assert meta["complete"] and meta["succeeded"] is False and meta["failure"] == "no fit for binned"
    assert latest_study(results, "n_sweep").folder == good
    # The machine check: the state at the start and the end, and each row's load as it began.
    assert {"start", "end"} <= set(meta["machine_state"]) and "load_1m" in meta["machine_state"]["start"]
    assert pd.read_csv(failed / "runs.csv")["load_1m"].notna().all()


@pytest.mark.parametrize(
    "command, needle",
    [
        (("check", "scenes/blob.toml", "--steps", "0"), "--steps"),
        (("check", "scenes/blob.toml", "--timeout", "0"), "--timeout"),
        (("sweep-threads", "--warmup", "-1"), "--warmup"),
        (("sweep-threads", "--target-seconds", "-1"), "--target-seconds"),
        (("sweep-n", "--min-n", "nan"), "--min-n"),
        (("sweep-n", "--timeout", "-5"), "--timeout"),
        (("run", "scenes/blob.toml", "--timeout", "0"), "--timeout"),
    ],
)
def test_bad_harness_numbers_exit_2(binaries, tmp_path: Path, command: tuple[str, ...], needle: str, harness,
                                    one_error_line) -> None:
    extra = ("--binary", str(binaries["float"])) if command[0] in ("sweep-n", "sweep-threads", "run") else ()
    if command[0] in ("sweep-n", "sweep-threads"):
        extra += ("--results-dir", str(tmp_path / "results"), "--no-progress")
    done = harness(*command, *extra)
    assert done.returncode == 2, done.stderr
    assert needle in one_error_line(done)


def test_effect_sweep_times_every_subset_and_reports_it(tmp_path: Path, binaries, harness, registry) -> None:
    """sweep-effects: both schemes, every effect subset, the same steps per (scheme, variant);
    the subsets without a pair effect run no pair loop; the report gets its section."""
    from harness.driver import Driver
    from harness.studies.effects import effect_sets

    results, reports = tmp_path / "results", tmp_path / "reports"
    results.mkdir()
    variant = registry.setup.name
    done = harness("sweep-effects", "--variants", variant, "--spacing", "0.02", "--repetitions", "2",
                   "--steps", "3", "--results-dir", results, "--binary", binaries["float"], "--no-progress")
    assert done.returncode == 0, done.stderr
    folder = only_study(results)
    runs = pd.read_csv(folder / "runs.csv")
    assert (runs["status"] == "ok").all() and (runs["steps"] == 3).all()
    assert set(runs["scheme"]) == {"reference", "wcsph"}
    flags = Driver.load(binaries["float"]).flags
    for scheme in (scheme for scheme in flags.schemes if scheme.name in set(runs["scheme"])):
        sets = effect_sets(scheme)
        rows = runs[runs["scheme"] == scheme.name]
        assert set(rows["effect_set"]) == set(sets) and len(rows) == 2 * len(sets)
        for label, effects in sets.items():
            recorded = rows.loc[rows["effect_set"] == label, "effects"].fillna("")
            assert recorded.map(lambda text: set(filter(None, text.split(",")))).eq(set(effects)).all(), label
    pairless = runs["effect_set"].isin(["gravity+walls", "none"])
    assert (runs.loc[pairless, "pair_candidates"] == 0).all() and (runs.loc[~pairless, "pair_candidates"] > 0).all()
    assert json.loads((folder / "meta.json").read_text())["kind"] == "effect_sweep"
    done = harness("report", "--results-dir", results, "--reports-dir", reports)
    assert done.returncode == 0, done.stderr
    assert (reports / "effects.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (reports / "REPORT.md").read_text()
    assert "## What each effect costs" in text and "### wcsph" in text and "### reference" in text


@pytest.mark.parametrize("args, words", [
    (("--scenes", ""), "the scene list is empty"),
    (("--spacing", "-1"), "--spacing must be > 0"),
    (("--scenes", "scenes/no_such.toml"), "no_such.toml"),
])
def test_effect_sweep_bad_input_is_one_line(tmp_path: Path, harness, one_error_line, args, words) -> None:
    done = harness("sweep-effects", "--results-dir", tmp_path, "--no-progress", *args)
    assert done.returncode == 2
    assert words in one_error_line(done)
    assert not any(tmp_path.iterdir()), "nothing half-written"


def test_accuracy_study_end_to_end(tmp_path: Path, harness, fake_pysph) -> None:
    """A small accuracy study: a row per configuration with its errors and time to solution,
    and PySPH's rows (a stand-in interpreter, tests/conftest.py) at the drop's resolutions."""
    results = tmp_path / "results"
    results.mkdir()
    done = harness("accuracy", "--cases", "elliptical_drop,energy", "--repetitions", "1", "--results-dir", results,
                   "--no-progress", "--pysph", "yes", "--python", fake_pysph(), timeout=300)
    assert done.returncode == 0, done.stderr
    folder = only_study(results)
    runs = pd.read_csv(folder / "runs.csv")
    assert set(runs["case"]) == {"elliptical_drop", "energy"} and (runs["status"] == "ok").all()
    peer = runs[runs["code"] == "pysph"].sort_values("h")
    # The wcsph series the peer is compared with (the edac series runs at its own h/dx).
    sphbench = runs[(runs["code"] == "sphbench") & (runs["scheme"] == "wcsph")]
    assert set(runs.loc[runs["code"] == "sphbench", "scheme"]) == {"wcsph", "edac"}
    assert set(peer["case"]) == {"elliptical_drop"} and len(peer) == 4 and (peer["scheme"] == "pysph").all()
    assert sorted(peer["h"]) == sorted(sphbench.loc[(sphbench["case"] == "elliptical_drop")
                                                    & (sphbench["knob"] == "h"), "h"])
    # The stand-in's minor error is 1/cells and its time cells/10: h = 2.6 * 2 / cells.
    assert peer["minor_error"].to_numpy() == pytest.approx(peer["h"].to_numpy() / 5.2)
    assert peer["time_to_solution"].to_numpy() == pytest.approx(0.52 / peer["h"].to_numpy())
    drop = sphbench[sphbench["case"] == "elliptical_drop"].sort_values("h")
    more_neighbours = drop[drop["knob"] == "spacing_factor"]
    drop = drop[drop["knob"] == "h"]
    assert len(drop) == 4 and len(more_neighbours) == 1
    # At h/dx 2.6 the stretched drop's minor axis is ~11% wide; at h/dx 4 (same h) within ~2%.
    same_h = drop.loc[drop["h"] == more_neighbours["h"].iloc[0], "minor_error"]
    assert abs(more_neighbours["minor_error"].iloc[0]) < 0.5 * abs(same_h.iloc[0])
    assert drop["major_error"].abs().max() < 0.01, "the major axis within 1% of the ODE at every h"
    # The floors: the second moments of the initial circle give radius 1 within the fill's resolution.
    assert drop["major_floor"].abs().max() < 0.02 and (drop["map_rms"] > 0).all()
    assert (drop["time_to_solution"] > 0).all() and drop["time_to_solution"].iloc[0] > drop["time_to_solution"].iloc[-1]
    assert runs.loc[runs["case"] == "energy", "energy_drift_per_time"].abs().max() < 0.05
    assert json.loads((folder / "meta.json").read_text())["kind"] == "accuracy"
    # Every run, sphbench's and the peer's, records how busy the machine was, and the study's
    # end says so (the load average may be 0.00 on an idle machine, never missing).
    assert runs["load_1m"].notna().all() and (runs["load_1m"] >= 0).all()
    assert runs["other_cores"].notna().all() and (runs["other_cores"] >= 0).all()
    assert "recorded no load average" not in done.stdout
    assert "The machine was quiet" in done.stdout or "Measured under load" in done.stdout
    reports = tmp_path / "reports"
    done = harness("report", "--results-dir", results, "--reports-dir", reports)
    assert done.returncode == 0, done.stderr
    assert json.loads((folder / "frames" / "elliptical_drop.json").read_text())["major"] == pytest.approx(1.9445, abs=1e-3)
    base = drop[drop["knob"] == "h"].sort_values("h").iloc[2]
    assert np.load(folder / "frames" / "elliptical_drop.npy").shape == (1, base["n"])
    for name in ("accuracy.png", "convergence.png", "elliptical_drop.png"):
        assert (reports / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (reports / "REPORT.md").read_text()
    for needle in ("## What accuracy costs", "### elliptical_drop", "Observed order in h", "Pareto front over time",
                   "The cheapest configuration", "Each configuration ran once", "#### Against pysph",
                   "At the same spacing", "Which code is cheaper"):
        assert needle in text, needle


def test_an_unstable_configuration_is_a_row(tmp_path: Path, binaries, flag_table) -> None:
    """A configuration that blows up is a row with its status, not a crash of the study."""
    from harness.studies.accuracy import AccuracyConfig, Configuration, run_configuration
    from harness.driver import Driver
    from harness.scene import load_scene, with_params

    scene = with_params(load_scene(REPO_ROOT / "scenes/dam_break.toml", flag_table), dt=5e-3)
    config = AccuracyConfig(binaries=binaries, results_dir=tmp_path)
    row, _ = run_configuration(Configuration("dam_break", scene, "dt", "5e-3"), Driver.load(binaries["float"]), 0, config)
    assert row["status"] in ("escaped", "non_finite") and row["failed_step"] > 0
    assert "front_rms" not in row


def test_a_labelled_series_names_its_rows(tmp_path: Path, binaries, drivers) -> None:
    """The generalized walls' tank series runs with their effect and its rows carry the
    series' label in the scheme column, its errors measured."""
    from harness.studies.accuracy import AccuracyConfig, run_configuration

    coarsest = max((c for c in plan_configurations(drivers["float"], "quick", ("still_tank",))
                    if c.knob == "h" and c.label == "wcsph-generalized"), key=lambda c: c.scene.params["h"])
    config = AccuracyConfig(binaries=binaries, results_dir=tmp_path)
    row, _ = run_configuration(coarsest, drivers["float"], 0, config)
    assert row["status"] == "ok" and row["scheme"] == "wcsph-generalized"
    assert "generalized_walls" in row["effects"] and np.isfinite(row["pressure_rms"])
    # Both references measured, each with its floor. The fill's rows at the exact column's heights
    # (core/wcsph.h) carry the weight above them to float round-off; rho0 g (H - y) misses the
    # column's compression (under 1% of rho0 g H: its floor).
    assert all(np.isfinite(row[column]) for column in ("weight_rms", "weight_corner_rms", "weight_max"))
    assert all(0 <= row[f"{name}_rms_floor"] < 1e-4 for name in ("weight", "weight_corner"))
    assert all(0 <= row[f"{name}_rms_floor"] < 1e-2 for name in ("pressure", "corner"))


@pytest.mark.parametrize("preset", sorted(ACCURACY_PRESETS))
def test_accuracy_presets_plan_every_case_and_knob(drivers, preset: str) -> None:
    """Each preset (full included, which no test runs) plans at least 4 resolutions per case and
    scheme (an order's interval needs 4), the generalized walls' series under their label, every knob, and one picture of each kind; every
    resolution's fill holds whole cells across the column (a dense list of them is
    tests/test_scene.py's)."""
    configurations = plan_configurations(drivers["float"], preset, CASE_NAMES)
    resolutions: dict[tuple[str, str], int] = {}
    for configuration in configurations:
        if configuration.knob == "h":
            key = (configuration.case, configuration.label or configuration.scene.scheme)
            resolutions[key] = resolutions.get(key, 0) + 1
            # wcsph's generalized walls are their own series; edac's walled cases have them in their scenes.
            walled = key[1] == "wcsph-generalized" or (key[1] == "edac" and key[0] in ("dam_break", "still_tank"))
            assert ("generalized_walls" in configuration.scene.effects) == walled
            region = configuration.scene.fluid[0]
            width = region.hi[0] - region.lo[0] if hasattr(region, "hi") else 2 * region.radius
            cells = width / configuration.scene.spacing
            assert cells == pytest.approx(round(cells), abs=1e-9), (configuration.case, configuration.value)
    assert resolutions.keys() == {("dam_break", "reference"), ("dam_break", "wcsph"), ("still_tank", "wcsph"),
                                  ("dam_break", "wcsph-generalized"), ("still_tank", "wcsph-generalized"),
                                  ("elliptical_drop", "wcsph"), ("taylor_green", "wcsph"), ("taylor_green", "edac"),
                                  ("dam_break", "edac"), ("still_tank", "edac"), ("elliptical_drop", "edac")}
    assert min(resolutions.values()) >= 4
    assert {c.knob for c in configurations} == {"h", "spacing_factor", "dt", "cfl", "alpha", "delta", "walls",
                                                "precision", "variant", "sort_every", "pb", "effects"}
    assert sorted(c.picture for c in configurations if c.picture) == ["dam_break-reference", "dam_break-wcsph",
                                                                      "elliptical_drop"]


@pytest.mark.parametrize("args, words", [
    (("--cases", "tsunami"), "unknown or no cases"),
    (("--cases", ""), "unknown or no cases"),
    (("--repetitions", "0"), "--repetitions must be >= 1"),
    (("--name", "a b"), "--name"),
])
def test_accuracy_bad_input_is_one_line(tmp_path: Path, harness, one_error_line, args, words) -> None:
    done = harness("accuracy", "--results-dir", tmp_path, "--no-progress", *args)
    assert done.returncode == 2
    assert words in one_error_line(done)
    assert not any(tmp_path.iterdir()), "nothing half-written"


def test_accuracy_into_an_unwritable_folder_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    """A results folder under a regular file can be neither made nor written (even by root)."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    done = harness("accuracy", "--results-dir", blocker / "results", "--cases", "energy", "--no-progress")
    assert done.returncode == 2 and "cannot write" in one_error_line(done)
    assert blocker.read_text() == ""


def test_animate_a_frames_file_and_a_scene(tmp_path: Path, sph, harness) -> None:
    """A film of a frames file, and of a scene run first and coloured by pressure: an MP4 where
    ffmpeg is installed, else a GIF, written whole."""
    import shutil

    suffix, magic = (".mp4", b"ftyp") if shutil.which("ffmpeg") else (".gif", b"GIF89a")
    frames = tmp_path / "frames.npy"
    assert sph("--steps", "10", "-f", "5", "--frames", frames).returncode == 0
    done = harness("animate", frames, "--out", tmp_path / "film", "--no-progress")
    assert done.returncode == 0, done.stderr
    film = (tmp_path / "film").with_suffix(suffix)
    assert magic in film.read_bytes()[:12] and not list(tmp_path.glob(".film*"))
    scene = tmp_path / "short.toml"
    scene.write_text('name = "short"\nscheme = "wcsph"\neffects = ["gravity", "pressure", "boundary_particles"]\n'
                     '[params]\ncfl = 0.2\n[run]\ntime = 0.02\nframes = 3\n'
                     '[[fluid]]\ntype = "box"\nmin = [0.0, 0.0]\nmax = [0.3, 0.3]\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = harness("animate", scene, "--colour", "pressure", "--no-progress", cwd=elsewhere)
    assert done.returncode == 0, done.stderr
    assert magic in (elsewhere / scene.name).with_suffix(suffix).read_bytes()[:12]
    assert not scene.with_suffix(suffix).exists()  # into the working folder, never beside the scene


@pytest.mark.parametrize("make_source, args, words", [
    (lambda tmp: tmp / "x.csv", (), "expected a scene (.toml) or a frames file (.npy)"),
    (lambda tmp: tmp / "x.npy", ("--colour", "pressure"), "--colour pressure needs a scene"),
    (lambda tmp: tmp / "x.npy", ("--fps", "0"), "--fps must be >= 1"),
])
def test_animate_bad_input_is_one_line(tmp_path: Path, sph, harness, one_error_line, make_source, args, words) -> None:
    source = make_source(tmp_path)
    if source.suffix == ".npy":
        assert sph("--steps", "4", "-f", "2", "--frames", source).returncode == 0
    done = harness("animate", source, "--no-progress", *args)
    assert done.returncode == 2 and words in one_error_line(done)
    assert not list(tmp_path.glob("*.gif")) and not list(tmp_path.glob("*.mp4"))


def test_the_ranking_marks_the_fastest_variant_at_every_n() -> None:
    """The report's first question: every variant's ns per particle-step at every n, the fastest named."""
    from harness.analysis.summaries import ranking

    summary = pd.DataFrame({"variant": ["a", "b", "a", "b", "c"], "n": [100, 100, 400, 400, 400],
                            "ns_per_particle_step": [5.0, 3.0, 4.0, 6.0, 2.0]})
    table = ranking(summary)
    assert table["n"].tolist() == [100, 400] and table["fastest"].tolist() == ["b", "c"]
    assert np.isnan(table.loc[table["n"] == 100, "c"].iloc[0])  # c did not run at n = 100
    text = (REPO_ROOT / "reports" / "REPORT.md").read_text()
    assert "### Ranking: ns per particle-step of every variant at every n" in text
