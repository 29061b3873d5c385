"""The driver's bad-input contract, shared by the test files that check it
(test_bad_input.py, test_hard_cases.py): exit 1, one line `sph: error: ...`
on stderr, nothing on stdout."""

from __future__ import annotations


def assert_one_line_error(run, *words: str) -> None:
    assert run.returncode == 1, (run.returncode, run.stderr)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith("sph: error: ")
    for word in words:
        assert word in lines[0], lines[0]
    assert run.stdout == ""
