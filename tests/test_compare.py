"""`sphbench compare` (harness/analysis/comparison.py, harness/report/comparison.py): the
exact Mann-Whitney null distribution, the Hodges-Lehmann interval's rank and coverage, the
verdicts on studies with known shifts, the header naming both machines, the outputs and the
exit status."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import mannwhitneyu, wilcoxon

from harness.analysis.comparison import (_interval_rank, _paired_rank, compare_runs, compare_sides, compare_studies,
                                         compare_variants,
                                         hodges_lehmann_ratio, paired_ratio, signed_rank_null_counts, signed_rank_p,
                                         smallest_p, u_null_counts, verdict)
from harness.build import REPO_ROOT
from harness.study import RUN_COLUMNS, Study, StudyWriter, check_study_output


def test_the_u_null_distribution_is_exact() -> None:
    for m, n in ((1, 1), (3, 4), (5, 5), (7, 3)):
        counts = u_null_counts(m, n)
        assert len(counts) == m * n + 1 and sum(counts) == math.comb(m + n, m)
        assert counts == counts[::-1]  # symmetric about mn/2
    # scipy's exact two-sided p of the most extreme arrangement is 2 / C(10, 5)
    assert mannwhitneyu([1, 2, 3, 4, 5], [6, 7, 8, 9, 10], method="exact").pvalue == pytest.approx(2 * 1 / 252)


def test_the_interval_rank_is_the_tables_and_too_few_runs_give_none() -> None:
    # Hollander & Wolfe's table: m = n = 5 at 95%, C = 3, coverage 1 - 2 * 4/252.
    assert _interval_rank(5, 5, 0.95) == (3, pytest.approx(1 - 2 * 4 / 252))
    assert _interval_rank(3, 3, 0.95) is None  # even the full range covers only 90%
    k, coverage = _interval_rank(8, 8, 0.95)
    assert coverage >= 0.95 and coverage - 0.95 < 0.02 and k == 14


def test_a_known_shift_is_inside_its_interval() -> None:
    rng = np.random.default_rng(7)
    a = rng.lognormal(0.0, 0.05, 7)
    shift = hodges_lehmann_ratio(a, a * 1.3)
    assert shift.ratio == pytest.approx(1.3) and shift.low <= 1.3 <= shift.high
    same = hodges_lehmann_ratio(a, rng.lognormal(0.0, 0.05, 7))
    assert same.low <= 1.0 <= same.high


def test_the_signed_rank_null_distribution_and_the_paired_interval_rank() -> None:
    for n in (1, 5, 7, 10):
        counts = signed_rank_null_counts(n)
        assert len(counts) == n * (n + 1) // 2 + 1 and sum(counts) == 2 ** n and counts == counts[::-1]
    # n = 7: P(T+ <= 2) = 3/128 <= 0.025 < P(T+ <= 3) = 5/128, so k = 3 (Hollander & Wolfe's table).
    assert _paired_rank(7, 0.95) == (3, pytest.approx(1 - 2 * 3 / 128))
    assert _paired_rank(5, 0.95) is None  # 5 pairs: even the full range covers only 1 - 2/32
    rng = np.random.default_rng(3)
    a, b = rng.lognormal(0, 0.1, 9), rng.lognormal(0, 0.1, 9)
    assert signed_rank_p(a, b) == pytest.approx(wilcoxon(np.log(b) - np.log(a)).pvalue)
    exact = paired_ratio(np.ones(7), np.full(7, 0.5))
    assert exact.ratio == pytest.approx(0.5) and exact.low == pytest.approx(0.5) == exact.high


def test_pairing_sees_through_a_drifting_machine() -> None:
    """B is 10% faster than A in every pair, while the machine's speed drifts 3x between
    repetitions: unpaired, the drift swamps the change; paired, it is found."""
    drift = np.array([1.0, 2.9, 1.4, 2.2, 1.1, 3.0, 1.8])
    rows = [dict(variant="v", n=1000, threads=1, repetition=r, status="ok", ns_per_particle_step=100 * d * factor,
                 side=side) for side, factor in (("base", 1.0), ("head", 0.9)) for r, d in enumerate(drift)]
    runs = pd.DataFrame(rows)
    base, head = runs[runs["side"] == "base"], runs[runs["side"] == "head"]
    unpaired = compare_runs(base, head).iloc[0]
    paired = compare_runs(base, head, paired=True).iloc[0]
    assert unpaired["verdict"] == "no change" and unpaired["high"] > 1
    assert paired["verdict"] == "faster" and paired["hl_ratio"] == pytest.approx(0.9) and paired["high"] < 1
    study = Study(Path("ab-x"), {"kind": "ab", "settings": {"threshold": 0.05, "sides": {"base": {"commit": "a"},
                                                                                        "head": {"commit": "b"}}}},
                  runs)
    comparison = compare_sides(study)
    assert comparison.paired and comparison.points.iloc[0]["verdict"] == "faster"
    assert comparison.a["commit"] == "a" and comparison.b["study"] == "ab-x head"


def test_the_verdict_needs_significance_and_the_threshold() -> None:
    assert verdict(1.3, 0.008, 0.05)[0] == "slower"
    assert verdict(0.7, 0.008, 0.05)[0] == "faster"
    assert verdict(1.03, 0.008, 0.05)[0] == "no change"
    assert verdict(1.3, 0.2, 0.05) == ("no change", "not significant (p = 0.2 >= 0.05)")


def _study(folder: Path, name: str, medians: dict[str, float], cpu: str, reps: int = 5, seed: int = 0) -> Study:
    rng = np.random.default_rng(seed)
    rows = []
    for variant, median in medians.items():
        for n in (1000, 4000):
            for repetition in range(reps):
                rows.append(dict(study=name, variant=variant, scene="dam_break", scheme="reference", effects="", h=0.01,
                                 n=n, threads=1, precision="float", repetition=repetition, status="ok",
                                 ns_per_particle_step=median * float(rng.lognormal(0.0, 0.01))))
    writer = StudyWriter(check_study_output(name, folder), "n_sweep", {}, REPO_ROOT, RUN_COLUMNS)
    for row in rows:
        writer.append(row)
    writer.meta["machine"] = {"cpu_model": cpu}
    writer.finish()
    study = Study(writer.folder, {**writer.meta}, pd.DataFrame(rows))
    return study


def test_studies_with_known_shifts_get_their_verdicts(tmp_path: Path) -> None:
    a = _study(tmp_path, "a", {"fast": 100.0, "same": 200.0, "slow": 300.0}, "cpu X", seed=1)
    b = _study(tmp_path, "b", {"fast": 70.0, "same": 200.0, "slow": 390.0}, "cpu X", seed=2)
    points = compare_studies(a, b, 0.05).points.set_index(["variant", "n"])
    assert set(points.loc["fast", "verdict"]) == {"faster"} and set(points.loc["slow", "verdict"]) == {"slower"}
    assert set(points.loc["same", "verdict"]) == {"no change"}
    slow = points.loc[("slow", 1000)]
    assert slow["ratio"] == pytest.approx(1.3, rel=0.03) and slow["low"] < 1.3 < slow["high"]


def test_the_smallest_p_is_each_points_own_and_never_contradicts_a_verdict(tmp_path: Path) -> None:
    """5 runs against 3 can reach p = 2/56 (all of B above all of A), so a clear slowdown there
    is significant and no note says that no verdict can be; 3 against 3 cannot."""
    assert smallest_p(5, 3, paired=False) == pytest.approx(2 / 56) == smallest_p(3, 5, paired=False)
    assert smallest_p(3, 3, paired=False) == pytest.approx(0.1) and smallest_p(5, 5, paired=True) == 2 / 32
    assert smallest_p(0, 4, paired=False) == 1.0
    low, high = np.arange(5.0), np.arange(3.0) + 10
    assert mannwhitneyu(high, low, alternative="two-sided").pvalue == pytest.approx(smallest_p(5, 3, paired=False))
    five = _study(tmp_path, "five", {"v": 100.0}, "cpu X", reps=5, seed=1)
    three = _study(tmp_path, "three", {"v": 130.0}, "cpu X", reps=3, seed=2)
    uneven = compare_studies(five, three, 0.05)
    assert set(uneven.points["verdict"]) == {"slower"} and (uneven.points["p_value"] < 0.05).all()
    assert not any("no verdict can be significant" in note for note in uneven.notes)
    even = compare_studies(_study(tmp_path, "three-a", {"v": 100.0}, "cpu X", reps=3, seed=3), three, 0.05)
    assert set(even.points["verdict"]) == {"no change"}
    assert any("2 of 2 points" in note and "no verdict can be significant" in note for note in even.notes)


def test_compare_prints_names_both_machines_writes_and_exits_1_on_a_slowdown(tmp_path: Path, harness) -> None:
    a = _study(tmp_path, "a", {"v": 100.0}, "cpu X", seed=1)
    b = _study(tmp_path, "b", {"v": 150.0}, "cpu Y", seed=2)
    reports = tmp_path / "reports"
    done = harness("compare", a.folder, b.folder, "--reports-dir", reports, "--threshold", "10%")
    assert done.returncode == 1, done.stderr
    assert "cpu X" in done.stdout and "cpu Y" in done.stdout and "two machines" in done.stdout
    assert "slower" in done.stdout and "significantly slower beyond 10%" in done.stderr
    assert (reports / "compare.png").read_bytes()[:4] == b"\x89PNG"
    assert "| v n=1000 |" in (reports / "COMPARE.md").read_text()
    same = harness("compare", a.folder, a.folder, "--reports-dir", reports)
    assert same.returncode == 0, same.stderr


@pytest.mark.parametrize("args, words", [
    (("--threshold", "150%"), "must be in [0%, 100%)"),
    (("--threshold", "lots"), "not a fraction"),
])
def test_compare_bad_input_is_one_line(tmp_path: Path, harness, one_error_line, args, words) -> None:
    a = _study(tmp_path, "a", {"v": 100.0}, "cpu X")
    done = harness("compare", a.folder, a.folder, "--reports-dir", tmp_path / "r", *args)
    assert done.returncode == 2 and words in one_error_line(done)


def test_compare_without_a_shared_point_is_one_line(tmp_path: Path, harness, one_error_line) -> None:
    a = _study(tmp_path, "a", {"v": 100.0}, "cpu X")
    b = _study(tmp_path, "b", {"w": 100.0}, "cpu X")
    done = harness("compare", a.folder, b.folder, "--reports-dir", tmp_path / "r")
    assert done.returncode == 2 and "share no point" in one_error_line(done)
    assert not (tmp_path / "r").exists()


def test_a_comparison_measured_under_load_says_its_verdicts_are_not_findings(tmp_path: Path) -> None:
    a = _study(tmp_path, "a", {"v": 100.0}, "cpu X", seed=1)
    b = _study(tmp_path, "b", {"v": 130.0}, "cpu X", seed=2)
    assert not any("under load" in note for note in compare_studies(a, b).notes)
    loaded = Study(b.folder, b.meta, b.runs.assign(load_1m=4.0))
    (note,) = [note for note in compare_studies(a, loaded).notes if "under load" in note]
    assert "of B" in note and "not findings" in note


def test_two_variants_of_one_study_pair_by_repetition(tmp_path: Path) -> None:
    """mine is 10% slower than binned in every repetition while the machine drifts 3x between
    repetitions, both at n 1000 and 4000: paired by point and repetition, the slowdown is found
    at each n with the signed-rank test; the third variant stays out."""
    drift = [1.0, 2.9, 1.4, 2.2, 1.1, 3.0, 1.8]
    rows = [dict(variant=variant, scene="dam_break", scheme="reference", effects="", n=n, threads=1,
                 precision="float", repetition=r, status="ok", ns_per_particle_step=100 * d * factor)
            for r, d in enumerate(drift) for n in (1000, 4000)
            for variant, factor in (("binned", 1.0), ("mine", 1.1), ("verlet", 0.3))]
    study = Study(tmp_path / "n_sweep-x", {"kind": "n_sweep", "machine": {"cpu_model": "cpu X"}}, pd.DataFrame(rows))
    comparison = compare_variants(study, "binned", "mine")
    points = comparison.points.set_index("n")
    assert comparison.paired and sorted(points.index) == [1000, 4000]
    assert set(points["verdict"]) == {"slower"} and points["hl_ratio"].tolist() == pytest.approx([1.1, 1.1])
    assert set(points["variant"]) == {"mine / binned"} and (points["samples_a"] == 7).all()
    assert comparison.a["study"] == "n_sweep-x binned" and comparison.b["study"] == "n_sweep-x mine"
    unpaired = compare_runs(study.runs[study.runs["variant"] == "binned"].drop(columns=["variant"]),
                            study.runs[study.runs["variant"] == "mine"].drop(columns=["variant"]))
    assert set(unpaired["verdict"]) == {"no change"}


def test_compare_variants_writes_a_verdict_and_refuses_bad_input(tmp_path: Path, harness, one_error_line) -> None:
    study = _study(tmp_path, "s", {"binned": 100.0, "mine": 150.0}, "cpu X", reps=7, seed=1)
    reports = tmp_path / "reports"
    done = harness("compare", study.folder, "--variants", "binned,mine", "--reports-dir", reports)
    assert done.returncode == 1, done.stderr
    assert "paired by repetition" in done.stdout and "slower" in done.stdout
    text = (reports / "COMPARE.md").read_text()
    assert "| mine / binned n=1000 | 7 |" in text and "ran every variant of a point in turn" in text
    for args, words in ((("--variants", "binned,nosuch"), "has no runs of variant 'nosuch' (it ran: binned, mine)"),
                        (("--variants", "binned"), "takes two variants"),
                        (("--variants", "binned,binned"), "names 'binned' twice"),
                        ((study.folder, "--variants", "binned,mine"), "give one study folder, not two"),
                        ((), "needs two study folders")):
        bad = harness("compare", study.folder, *args, "--reports-dir", tmp_path / "bad")
        assert bad.returncode == 2 and words in one_error_line(bad), bad.stderr
    assert not (tmp_path / "bad").exists()
