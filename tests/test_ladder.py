"""The ladder study (harness/studies/ladder.py, harness/analysis/ladder.py): a tiny run end to
end through the command and the report's section; the arithmetic of real interactions on a
made-up row; bad input as one line."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from harness.analysis.ladder import ladder_summary
from harness.build import REPO_ROOT


def test_a_tiny_ladder_end_to_end(tmp_path: Path, harness, registry) -> None:
    """Every O(n) variant on both schemes, the parallel ones on 1 and 2 threads; a real
    interaction costs the same count whatever the variant (each finds the same neighbours of
    the same state), and the report draws the section and its plot. The development runs on the
    variant --develop-variant names."""
    linear = [info for info in registry if info.cost_exponent == 1]
    done = harness("sweep-ladder", "--spacing", "0.02", "--repetitions", "1", "--steps", "4", "--develop-time",
                   "0.02", "--develop-variant", linear[-1].name, "--base-variant", linear[0].name,
                   "--results-dir", tmp_path, "--no-progress")
    assert done.returncode == 0, done.stderr
    # With a base variant: its column, and a paired verdict of every other variant against it.
    assert f"vs {linear[0].name}" in done.stdout
    assert done.stdout.count("paired by repetition") == len(linear) - 1
    folder = next(tmp_path.glob("ladder-*"))
    meta = json.loads((folder / "meta.json").read_text())
    for developed in meta["settings"]["developed"].values():
        command = developed["command"]
        assert command[command.index("--variant") + 1] == linear[-1].name, command
    assert meta["settings"]["pair_visits"] == {info.name: info.pair_visits for info in linear}
    runs = pd.read_csv(folder / "runs.csv")
    per_scheme = sum(2 if info.parallel else 1 for info in linear)
    assert len(runs) == 2 * per_scheme and (runs["status"] == "ok").all()
    summary = ladder_summary(runs, meta["settings"])
    for _, rows in summary.groupby("scheme"):
        assert rows["real_per_particle_step"].nunique() == 1, rows
        assert (rows["checked_per_real"] >= 1).all()
    report = tmp_path / "report"
    made = harness("report", "--ladder", folder, "--reports-dir", report)
    assert made.returncode == 0, made.stderr
    assert "## The optimisation ladder" in (report / "REPORT.md").read_text()
    assert (report / "ladder.png").stat().st_size > 0
    _timed_again_from_its_states(tmp_path, folder, runs, harness)


def _timed_again_from_its_states(tmp_path: Path, first: Path, first_runs: pd.DataFrame, harness) -> None:
    """--developed-from: a second ladder times the first's states, copied byte for byte, with
    their development's record, and counts the same pairs; another spacing is refused in one
    line, before any folder exists."""
    again_dir = tmp_path / "again"
    done = harness("sweep-ladder", "--spacing", "0.02", "--repetitions", "1", "--steps", "4", "--develop-time",
                   "0.02", "--variants", "verlet", "--threads", "1", "--developed-from", first, "--results-dir",
                   again_dir, "--no-progress")
    assert done.returncode == 0, done.stderr
    again = next(again_dir.glob("ladder-*"))
    for state in first.glob("*-developed.npy"):
        assert (again / state.name).read_bytes() == state.read_bytes()
    meta = json.loads((again / "meta.json").read_text())
    assert meta["settings"]["developed"] == json.loads((first / "meta.json").read_text())["settings"]["developed"]
    assert Path(meta["settings"]["developed_from"]).name == first.name
    runs = pd.read_csv(again / "runs.csv")
    columns = ["scheme", "pair_candidates", "pair_interactions", "list_builds"]
    mine = runs[columns].sort_values("scheme").reset_index(drop=True)
    theirs = first_runs[(first_runs["variant"] == "verlet") & (first_runs["threads"] == 1)][columns]
    assert mine.equals(theirs.sort_values("scheme").reset_index(drop=True))
    other = tmp_path / "other"
    refused = harness("sweep-ladder", "--spacing", "0.03", "--developed-from", first, "--results-dir", other,
                      "--no-progress")
    assert refused.returncode == 2 and "its spacing is 0.02" in refused.stderr, refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and not other.exists()


def test_states_of_another_flow_are_refused(tmp_path: Path, harness) -> None:
    """--developed-from compares the source's development with this study's scenes as they read
    now, and reads the states: a scene edited since (its viscosity), a truncated state and a
    development variant beside the reused states are each one line, exit 2, no study folder."""
    import shutil

    scenes = []
    for name in ("dam_break.toml", "dam_break_wcsph.toml"):
        shutil.copy(REPO_ROOT / "scenes" / name, tmp_path / name)
        scenes.append(str(tmp_path / name))
    common = ["--spacing", "0.02", "--repetitions", "5", "--steps", "4", "--develop-time", "0.02", "--variants",
              "verlet", "--threads", "1", "--scenes", ",".join(scenes), "--no-progress"]
    done = harness("sweep-ladder", *common, "--results-dir", tmp_path / "first")
    assert done.returncode == 0, done.stderr
    first = next((tmp_path / "first").glob("ladder-*"))
    scene = tmp_path / "dam_break.toml"
    text = scene.read_text()
    scene.write_text(text.replace("mu = 0.1", "mu = 0.5"))
    assert scene.read_text() != text
    edited = harness("sweep-ladder", *common, "--developed-from", first, "--results-dir", tmp_path / "edited")
    assert edited.returncode == 2 and "developed with --mu 0.1" in edited.stderr, edited.stderr
    scene.write_text(text)
    truncated = tmp_path / "truncated"
    shutil.copytree(first, truncated)
    state = truncated / "dam_break-developed.npy"
    state.write_bytes(state.read_bytes()[:1000])
    broken = harness("sweep-ladder", *common, "--developed-from", truncated, "--results-dir", tmp_path / "broken")
    assert broken.returncode == 2 and "cannot read particle file" in broken.stderr, broken.stderr
    both = harness("sweep-ladder", *common, "--developed-from", first, "--develop-variant", "verlet",
                   "--results-dir", tmp_path / "both")
    assert both.returncode == 2 and "developed already" in both.stderr, both.stderr
    for result, folder in ((edited, "edited"), (broken, "broken"), (both, "both")):
        assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / folder).exists(), result.stderr
    _knobs_the_development_did_not_record(tmp_path, first, common, harness)


def _knobs_the_development_did_not_record(tmp_path: Path, first: Path, common: list[str], harness) -> None:
    """A knob its development did not record (a flag added since, as --nu and --pb were) reads as
    the driver's default for it: the same flow at the default, another flow elsewhere."""
    import shutil

    def recorded_without(folder: Path, flags: tuple[str, ...], extra: list[str]) -> None:
        meta = json.loads((folder / "meta.json").read_text())
        command = meta["settings"]["developed"]["dam_break_wcsph"]["command"]
        for flag in flags:
            at = command.index(flag)
            del command[at:at + 2]
        command += extra
        (folder / "meta.json").write_text(json.dumps(meta))

    older = tmp_path / "older"
    shutil.copytree(first, older)
    recorded_without(older, ("--nu", "--pb"), [])
    done = harness("sweep-ladder", *common, "--repetitions", "1", "--developed-from", older, "--results-dir",
                   tmp_path / "from-older")
    assert done.returncode == 0, done.stderr
    viscous = tmp_path / "viscous"
    shutil.copytree(first, viscous)
    recorded_without(viscous, ("--nu",), ["--nu", "0.5"])
    refused = harness("sweep-ladder", *common, "--developed-from", viscous, "--results-dir", tmp_path / "no")
    assert refused.returncode == 2 and "developed with --nu 0.5, this study's scene gives 0.0" in refused.stderr, \
        refused.stderr


def test_real_interactions_count_each_particle_s_neighbours_once_per_force_evaluation() -> None:
    """A pair-once variant counts a pair once for both particles, a scheme with a density pass
    counts it in both passes: 4000 counted pairs of a pair-once variant in a two-pass scheme over
    100 particles and 10 steps are 4000 * 2 / 1 / 2 / 1000 = 4 neighbours a particle-step."""
    runs = pd.DataFrame([dict(scheme="reference", variant="symmetric", threads=1, n=100, steps=10, list_builds=10,
                              pair_candidates=12000, pair_interactions=4000, ns_per_particle_step=value,
                              status="ok") for value in (20.0, 22.0, 24.0)])
    row = ladder_summary(runs, {"pair_visits": {"symmetric": 1}, "pair_passes": {"reference": 2}}).iloc[0]
    assert row["real_per_particle_step"] == pytest.approx(4.0)
    assert row["ns_per_real_interaction"] == pytest.approx(22.0 / 4.0)
    assert row["checked_per_real"] == pytest.approx(3.0) and row["builds_per_step"] == pytest.approx(1.0)


def test_a_base_variant_divides_each_row_at_its_scheme_and_thread_count() -> None:
    """mine against binned: on one thread at binned's own 1-thread time, on two threads at
    binned's 2-thread time; a serial base is taken at one thread; binned itself is 1."""
    medians = {("binned", 1): 100.0, ("binned", 2): 60.0, ("mine", 1): 150.0, ("mine", 2): 66.0,
               ("symmetric", 1): 50.0}
    runs = pd.DataFrame([dict(scheme="wcsph", variant=variant, threads=threads, n=100, steps=10, list_builds=0,
                              pair_candidates=10, pair_interactions=5, ns_per_particle_step=median, status="ok")
                         for (variant, threads), median in medians.items()])
    settings = {"pair_visits": {"binned": 2, "mine": 2, "symmetric": 1}, "pair_passes": {"wcsph": 1}}
    assert "vs_base" not in ladder_summary(runs, settings)
    summary = ladder_summary(runs, {**settings, "base_variant": "binned"}).set_index(["variant", "threads"])
    assert summary["vs_base"].to_dict() == pytest.approx({("binned", 1): 1.0, ("binned", 2): 1.0, ("mine", 1): 1.5,
                                                          ("mine", 2): 1.1, ("symmetric", 1): 0.5})
    serial = ladder_summary(runs, {**settings, "base_variant": "symmetric"}).set_index(["variant", "threads"])
    assert serial.loc[("mine", 2), "vs_base"] == pytest.approx(66.0 / 50.0)


@pytest.mark.parametrize("args, words", [
    (["--threads", "2"], "including 1"),
    (["--develop-time", "-1"], "--develop-time must be > 0"),
    (["--develop-variant", "nobody"], "--develop-variant: no variant 'nobody'"),
    (["--variants", "nobody"], "unknown variant 'nobody'"),
    (["--variants", "binned,verlet", "--base-variant", "gather"], "--base-variant 'gather' is not among"),
])
def test_bad_ladder_options_are_one_line(tmp_path: Path, harness, one_error_line, args: list[str], words: str) -> None:
    done = harness("sweep-ladder", "--spacing", "0.02", *args, "--results-dir", tmp_path / "out", "--no-progress")
    assert done.returncode == 2, done.stderr
    assert words in one_error_line(done)
    assert not (tmp_path / "out").exists()
