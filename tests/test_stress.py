"""The stress suite's short form (harness/studies/stress.py, issue 11): every hard case
on every registered variant, both schemes and both builds, with the outcome
the case states (ok, a clean stop with its status, or a clean error), and,
where its physics is well defined, the final positions within
AGREEMENT_IN_H of naive's. `make stress` runs the long form; `make sanitize`
runs this file under ASan + UBSan drivers."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from harness.errors import HarnessInputError
from harness.studies.stress import (AGREEMENT_IN_H, CASE_NAMES, CASES, EXPECTED, PRECISIONS, check_expectations,
                                     outcome_table, run_case)

BY_NAME = {case.name: case for case in CASES}


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("case", CASE_NAMES)
def test_stress_case(binaries, registry, flag_table, tmp_path: Path, case: str, driver_scheme: str, precision: str,
                     variant: str) -> None:
    row = run_case(BY_NAME[case], binaries, variant, driver_scheme, precision, tmp_path, oracle=registry.oracle.name,
                   flags=flag_table)
    assert not row["outcome"].startswith("crash"), row
    assert row["outcome"] == row["expected"], row
    if row["outcome"] != "ok":
        # A clean stop names its step and particle; a clean error is one line.
        assert row["returncode"] == (1 if row["outcome"] == "error" else 3), row
        assert row["message"].startswith("sph: error: " if row["outcome"] == "error" else "sph: unstable: "), row
        assert row["outcome"] == "error" or row["failed_step"] is not None
    deviation = row["naive_deviation_in_h"]
    assert deviation is None or deviation <= AGREEMENT_IN_H[precision], row


def test_every_scheme_states_every_case(flag_table) -> None:
    schemes = [scheme.name for scheme in flag_table.schemes]
    check_expectations(schemes)
    assert set(EXPECTED) == set(schemes)
    for scheme in schemes:
        assert set(EXPECTED[scheme]) == set(CASE_NAMES), scheme
        assert all(expect.outcome in ("ok", "error", "non_finite", "escaped", "dt_collapse", "energy_growth")
                   for expect in EXPECTED[scheme].values()), scheme


def test_a_scheme_without_its_block_is_refused_in_one_line(monkeypatch) -> None:
    import harness.studies.stress as stress
    with pytest.raises(HarnessInputError, match="no expected outcomes for scheme 'isph'"):
        check_expectations(["reference", "isph"])
    partial = {**EXPECTED, "isph": {name: stress.Expect("ok") for name in CASE_NAMES[1:]}}
    monkeypatch.setattr(stress, "EXPECTED", partial)
    with pytest.raises(HarnessInputError, match=f"no outcome for {CASE_NAMES[0]}"):
        check_expectations(["isph"])


def test_outcome_table_marks_what_was_not_expected() -> None:
    rows = pd.DataFrame([
        {"case": "a", "scheme": "reference", "expected": "ok", "variant": "naive", "outcome": "ok", "matches": True,
         "naive_deviation_in_h": None},
        {"case": "a", "scheme": "reference", "expected": "ok", "variant": "binned", "outcome": "escaped",
         "matches": False, "naive_deviation_in_h": None},
        {"case": "a", "scheme": "wcsph", "expected": "ok", "variant": "binned", "outcome": "ok", "matches": True,
         "naive_deviation_in_h": 2e-6},
    ])
    table = outcome_table(rows).set_index(["case", "scheme"])
    assert table.loc[("a", "reference"), "binned"] == "escaped !"
    assert table.loc[("a", "reference"), "naive"] == "ok"
    assert table.loc[("a", "wcsph"), "binned"] == "ok (2e-06 h)"


def test_stress_study_end_to_end(tmp_path: Path, harness, flag_table) -> None:
    done = harness("stress", "--cases", "single,empty", "--variants", "naive,binned", "--precisions", "float",
                   "--results-dir", tmp_path, "--no-progress")
    assert done.returncode == 0, done.stderr
    (folder,) = tmp_path.iterdir()
    runs = pd.read_csv(folder / "runs.csv")
    # 2 cases x 2 variants x every scheme the driver lists
    assert len(runs) == 2 * 2 * len(flag_table.schemes) and runs["matches"].all()
    assert set(runs["outcome"]) == {"ok", "error"}
    assert "single" in done.stdout and "0 not as expected" in done.stdout


@pytest.mark.parametrize("args, words", [
    (("--cases", "nope"), "unknown or no cases"),
    (("--variants", "nope"), "unknown variant"),
    (("--precisions", "half"), "--precisions"),
])
def test_stress_bad_input_is_one_line(tmp_path: Path, harness, one_error_line, args, words) -> None:
    done = harness("stress", "--results-dir", tmp_path, "--no-progress", *args)
    assert done.returncode == 2 and words in one_error_line(done)
    assert not any(tmp_path.iterdir())


def test_the_large_n_rows_run_only_the_linear_variants(monkeypatch, registry, flag_table, tmp_path: Path) -> None:
    """n = 3e6 is for the variants whose work grows as n: the registry's trait, not a name."""
    from tqdm import tqdm

    import harness.studies.stress as stress

    commands: list[list[str]] = []

    def record(command, timeout):
        commands.append(list(command))
        return stress.Outcome("ok", 0, {"steps": stress.LARGE_N_STEPS}, "", 0.0, 0.0)

    monkeypatch.setattr(stress, "outcome_of", record)
    config = stress.StressConfig(binaries={"float": Path("sph")}, results_dir=tmp_path)
    with tqdm(disable=True) as bar:
        rows = stress._large_n_rows(config, flag_table, registry.names, registry.linear(), bar)
    run = {command[command.index("--variant") + 1] for command in commands}
    assert run == set(registry.linear()) and len(rows) == len(commands) == len(flag_table.schemes) * len(run)
    assert registry.oracle.name not in run, "the O(n^2) oracle never runs at n = 3e6"
