"""A study's results folder: `results/<study>-<UTC timestamp>/` holding

- `runs.csv`: one row per repetition (long format, the columns of
  RUN_COLUMNS), appended and flushed as each run ends, so an interrupted
  study leaves every finished run readable;
- `meta.json`: what the numbers depend on (machine, compiler and flags,
  library versions, git commit and dirty flag, command line, date, the
  study's settings) and whether the study completed. Paths in it are
  relative to the repository (harness/files.py, portable).
"""

from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from harness.errors import HarnessInputError
from harness.files import check_writable_dir, is_safe_name, portable, write_text_atomically
from harness.provenance import git_state, machine_state, study_stamp, utc_now

# The schema of runs.csv; docs/results.md documents every column.
RUN_COLUMNS = (
    "study", "variant", "scene", "scheme", "effects", "h", "n", "boundary_particles", "threads",
    "oversubscribed", "steps", "warmup_steps",
    "repetition", "status", "skip_reason", "seconds", "seconds_per_step", "ns_per_particle_step",
    "phases_prepare", "phases_density", "phases_accel", "phases_integrate", "precision", "parallel",
    "dt", "mass", "kinetic_energy", "potential_energy", "max_abs_density_deviation",
    "coincident_pairs", "pair_candidates", "pair_interactions", "failed_step", "failed_particle",
    "wall_seconds", "date", "build_compiler", "build_flags", "cpu_model", "git_commit", "load_1m",
)
KINDS = ("n_sweep", "thread_sweep", "bench", "effect_sweep", "accuracy", "stress", "peers")


class StudyError(HarnessInputError):
    """A results folder that cannot be read as a study; the message names it."""


@dataclass(frozen=True)
class Study:
    folder: Path
    meta: dict[str, Any]
    runs: pd.DataFrame

    @property
    def kind(self) -> str:
        return self.meta["kind"]

    @property
    def ok_runs(self) -> pd.DataFrame:
        return self.runs[self.runs["status"] == "ok"]


@dataclass(frozen=True)
class StudyOutput:
    """Where a study's folder goes, checked once, before anything runs (check_study_output): a
    name usable in a folder name, in a results folder that can be written. StudyWriter makes
    the folder there without checking again."""

    results_dir: Path
    name: str


class StudyWriter:
    """Creates the folder, writes meta.json, appends runs as they finish."""

    def __init__(self, output: StudyOutput, kind: str, settings: dict[str, Any], repo_root: Path,
                 columns: tuple[str, ...] = RUN_COLUMNS) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown study kind {kind!r}")
        start = study_stamp()  # the clock, the machine and its load, asked once
        now = start.now
        stamp = now.strftime("%Y%m%dT%H%M%SZ")
        name, results_dir = output.name, output.results_dir
        self.folder = results_dir / f"{name}-{stamp}"
        suffix = 1
        while self.folder.exists():
            suffix += 1
            self.folder = results_dir / f"{name}-{stamp}-{suffix}"
        try:
            self.folder.mkdir()
        except OSError as exc:
            raise StudyError(f"cannot write to {results_dir}: {exc.strerror or exc}") from exc
        commit, dirty = git_state(repo_root)
        self.meta: dict[str, Any] = {
            "study": name,
            "kind": kind,
            "created": now.isoformat(timespec="seconds"),
            "command_line": [portable(argument, repo_root) for argument in sys.argv],
            "git_commit": commit,
            "git_dirty": dirty,
            "machine": start.machine,
            "machine_state": {"start": start.state},
            "build": None,
            "settings": settings,
            "complete": False,
            "interrupted": False,
            "runs": 0,
        }
        self._write_meta()
        self._stream = open(self.folder / "runs.csv", "w", newline="", encoding="utf-8")
        self.columns = columns
        self._csv = csv.DictWriter(self._stream, fieldnames=columns, extrasaction="ignore")
        self._csv.writeheader()
        self._stream.flush()

    def append(self, row: dict[str, Any], build: dict[str, Any] | None = None) -> None:
        # Every row carries what it was measured with (docs/design.md section 7).
        row = {"cpu_model": self.meta["machine"].get("cpu_model"), "git_commit": self.meta["git_commit"], **row}
        self._csv.writerow({column: _cell(row.get(column)) for column in self.columns})
        self._stream.flush()
        self.meta["runs"] += 1
        if build and self.meta["build"] is None:
            self.meta["build"] = build
            self._write_meta()

    def finish(self, interrupted: bool = False, extra: dict[str, Any] | None = None,
               failure: str | None = None) -> None:
        """Close the study: complete unless interrupted, and succeeded unless its command failed
        (`failure` says why: a sweep without its fit). Study discovery never picks a study that
        did not succeed while one that did exists."""
        self._stream.close()
        self.meta["complete"] = not interrupted
        self.meta["interrupted"] = interrupted
        self.meta["succeeded"] = not interrupted and failure is None
        self.meta["failure"] = failure
        self.meta.setdefault("machine_state", {})["end"] = machine_state()
        self.meta["finished"] = utc_now().isoformat(timespec="seconds")
        if extra:
            self.meta.update(extra)
        self._write_meta()

    def _write_meta(self) -> None:
        write_text_atomically(self.folder / "meta.json", json.dumps(self.meta, indent=2) + "\n")


def check_study_output(name: str, results_dir: Path) -> StudyOutput:
    """A study name usable in a folder name, and a results folder that can be written: the
    study's output, for its StudyWriter."""
    if not is_safe_name(name):
        raise HarnessInputError(f"--name must be letters, digits, '_' or '-', got {name!r}")
    try:
        check_writable_dir(Path(results_dir))
    except OSError as exc:
        raise HarnessInputError(f"cannot write to {results_dir}: {exc.strerror or exc}") from exc
    return StudyOutput(Path(results_dir), name)


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return value


def load_study(folder: Path) -> Study:
    """Read a results folder; StudyError (one line, naming the folder) if it is not a study."""
    folder = Path(folder)
    if not folder.is_dir():
        raise StudyError(f"{folder}: no such results folder")
    try:
        meta = json.loads((folder / "meta.json").read_text(encoding="utf-8"))
    except OSError as exc:
        raise StudyError(f"{folder}: cannot read meta.json: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise StudyError(f"{folder}: meta.json is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("kind") not in KINDS:
        raise StudyError(f"{folder}: meta.json has no study kind (expected one of {', '.join(KINDS)})")
    try:
        runs = pd.read_csv(folder / "runs.csv")
    except OSError as exc:
        raise StudyError(f"{folder}: cannot read runs.csv: {exc.strerror or exc}") from exc
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise StudyError(f"{folder}: runs.csv is not a readable CSV: {str(exc).splitlines()[0]}") from exc
    missing = [column for column in ("variant", "n", "threads", "status", "seconds_per_step") if column not in runs.columns]
    if missing:
        raise StudyError(f"{folder}: runs.csv lacks the column(s) {', '.join(missing)}")
    for column in ("n", "threads", "seconds_per_step"):
        runs[column] = pd.to_numeric(runs[column], errors="coerce")
    return Study(folder, meta, runs)


def latest_study(results_dir: Path, kind: str) -> Study | None:
    """The most recently created study of `kind` under results_dir that completed and succeeded
    (a failed or incomplete one only when none did; a study from before `succeeded` was
    recorded succeeded if it completed), or None."""
    candidates = []
    for meta_path in Path(results_dir).glob("*/meta.json"):
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            raise StudyError(f"{meta_path.parent}: meta.json is not valid JSON") from None
        if isinstance(meta, dict) and meta.get("kind") == kind:
            # Succeeded studies first: a failed or interrupted one never hides a good one.
            succeeded = bool(meta.get("complete")) and meta.get("succeeded", True) is not False
            candidates.append((succeeded, str(meta.get("created", "")), meta_path.parent.name, meta_path.parent))
    if not candidates:
        return None
    return load_study(max(candidates)[3])


def require_kind(study: Study | None, kind: str) -> Study | None:
    """StudyError unless `study` (when given) is of `kind`."""
    if study is not None and study.kind != kind:
        raise StudyError(f"{study.folder}: is a {study.kind} study, not a {kind} one")
    return study


def find_studies(results_dir: Path, n_folder: Path | None, thread_folder: Path | None,
                 bench_folder: Path | None, effect_folder: Path | None = None,
                 accuracy_folder: Path | None = None) -> tuple[Study | None, ...]:
    """The studies a report is made of: the folders given, else the newest of each kind
    (n sweep, thread sweep, bench, effect sweep, accuracy)."""
    found = []
    for folder, kind in ((n_folder, "n_sweep"), (thread_folder, "thread_sweep"), (bench_folder, "bench"),
                         (effect_folder, "effect_sweep"), (accuracy_folder, "accuracy")):
        found.append(require_kind(load_study(folder) if folder else latest_study(results_dir, kind), kind))
    return tuple(found)
