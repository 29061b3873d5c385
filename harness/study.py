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
import io
import json
import math
import shutil
import sys
import tomllib
from collections.abc import Callable, Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from harness.errors import HarnessInputError, WriteError, folder_error, write_error
from harness.files import check_folder, is_safe_name, portable, prepare_folder, remove_empty, write_text_atomically
from harness.provenance import git_state, machine_state, study_stamp, utc_now

# The schema of runs.csv; docs/results.md documents every column.
# Where a run went when a study ran on a cluster (harness/studies/executor.py): the job's node,
# its physical cores, its SLURM job id, and why a job that ended without its rows did (its rows' status is one of
# JOB_STATUSES; `sphbench resume` runs them again).
JOB_COLUMNS = ("node", "node_cores", "job_id", "job_reason")
JOB_STATUSES = ("job_failed", "job_timeout", "job_cancelled")

RUN_COLUMNS = (
    "study", "variant", "scene", "scheme", "effects", "h", "n", "boundary_particles", "threads",
    "oversubscribed", "steps", "warmup_steps",
    "repetition", "status", "skip_reason", "seconds", "seconds_per_step", "ns_per_particle_step",
    "phases_prepare", "phases_density", "phases_accel", "phases_integrate", "precision", "parallel",
    "dt", "mass", "kinetic_energy", "potential_energy", "max_abs_density_deviation",
    "coincident_pairs", "pair_candidates", "pair_interactions", "list_builds", "list_candidates", "skin",
    "failed_step",
    "failed_particle",
    "wall_seconds", "date", "build_compiler", "build_flags", "cpu_model", "git_commit", "load_1m", "session",
    "other_cores", *JOB_COLUMNS,
)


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

    def number(self, key: str, default: float) -> float:
        """A numeric setting of meta.json (its default where absent); StudyError, naming the
        folder and the key, where a hand edit left something else."""
        value = (self.meta.get("settings") or {}).get(key, default)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise StudyError(f"{self.folder}: meta.json's settings.{key} is not a number: {value!r}") from None
        if not math.isfinite(number):
            raise StudyError(f"{self.folder}: meta.json's settings.{key} is not finite: {value!r}")
        return number


def one_machine(study: Study) -> tuple[Study, dict[str, int]]:
    """The study's rows from one machine: where its ok rows ran on several CPU models (a
    cluster's nodes, docs/cluster.md), the model with the most of them; every number drawn
    then compares runs of one kind of machine, never averaged across kinds. Also, per CPU
    model left out, how many rows it had."""
    if "cpu_model" not in study.runs or "status" not in study.runs:
        return study, {}
    counts = study.runs.loc[study.runs["status"] == "ok", "cpu_model"].dropna().value_counts()
    if len(counts) < 2:
        return study, {}
    kept = str(counts.index[0])
    models = study.runs["cpu_model"]
    left_out = {str(model): int(count) for model, count in models[models.notna() & (models != kept)]
                .value_counts().items()}
    return Study(study.folder, study.meta, study.runs[models.isna() | (models == kept)].reset_index(drop=True)), \
        left_out


@dataclass(frozen=True)
class StudyOutput:
    """Where a study's folder goes, checked once, before anything runs (check_study_output): a
    name usable in a folder name, in a results folder that can be written. StudyWriter makes
    the folder there without checking again."""

    results_dir: Path
    name: str


# The format of a study folder, meta.json's `format_version`. A change to what a study's files
# hold adds a version and its step in MIGRATIONS, which reads a folder of the version before
# as this one: the analyses then read one format, not every format the studies once had.
FORMAT_VERSION = 2
# The code of sphbench's own rows (a peer's rows name theirs: PySPH).
OWN_CODE = "sphbench"


def _own_rows_named(meta: dict[str, Any], runs: pd.DataFrame) -> tuple[dict[str, Any], pd.DataFrame]:
    """1 -> 2: the accuracy study's rows name their code, sphbench's or a peer's; in a version-1
    study a blank or absent code is sphbench's (its peers' rows always named theirs)."""
    if meta.get("kind") == "accuracy":
        runs = runs.copy()
        runs["code"] = runs["code"].fillna(OWN_CODE).astype(str) if "code" in runs else OWN_CODE
    return meta, runs


# MIGRATIONS[v] reads a study of format v as format v + 1.
MIGRATIONS: dict[int, Callable[[dict[str, Any], pd.DataFrame], tuple[dict[str, Any], pd.DataFrame]]] = {
    1: _own_rows_named,
}


def migrated(folder: Path, meta: dict[str, Any], runs: pd.DataFrame) -> tuple[dict[str, Any], pd.DataFrame]:
    """A study's meta and runs read as FORMAT_VERSION, one migration step at a time (a folder
    without `format_version` is version 1); StudyError for a folder of a newer format."""
    version = meta.get("format_version", 1)
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise StudyError(f"{folder}: meta.json's format_version {version!r} is not a version (1 to "
                         f"{FORMAT_VERSION})")
    if version > FORMAT_VERSION:
        raise StudyError(f"{folder}: a study of format {version}, written by a newer sphbench (this one reads up "
                         f"to {FORMAT_VERSION}): update this working tree")
    while version < FORMAT_VERSION:
        meta, runs = MIGRATIONS[version](meta, runs)
        version += 1
    return {**meta, "format_version": version}, runs


class StudyWriter:
    """Creates the folder, writes meta.json, appends runs as they finish."""

    def __init__(self, output: StudyOutput, kind: str, settings: dict[str, Any], repo_root: Path,
                 columns: tuple[str, ...] = RUN_COLUMNS) -> None:
        start = study_stamp()  # the clock, the machine and its load, asked once
        now = start.now
        stamp = now.strftime("%Y%m%dT%H%M%SZ")
        name, results_dir = output.name, output.results_dir
        self.made: list[Path] = []  # the folders above the study's that it made (removed if it cannot start)
        self.folder = _claim_folder(results_dir, f"{name}-{stamp}", self.made)
        commit, dirty = git_state(repo_root)
        command_line = [portable(argument, repo_root) for argument in sys.argv]
        self.meta: dict[str, Any] = {
            "format_version": FORMAT_VERSION,
            "study": name,
            "kind": kind,
            "created": now.isoformat(timespec="seconds"),
            "command_line": command_line,
            "git_commit": commit,
            "git_dirty": dirty,
            "machine": start.machine,
            "machine_state": {"start": start.state},
            "build": None,
            "settings": settings,
            "complete": False,
            "interrupted": False,
            "runs": 0,
            "sessions": [{**_session(start.now, commit, dirty, start.state), "command_line": command_line}],
        }
        self.commit = commit
        self.columns = columns
        try:
            self._write_meta()
            self._stream = open(self.folder / "runs.csv", "w", newline="", encoding="utf-8")
            self._csv = csv.DictWriter(self._stream, fieldnames=columns, extrasaction="ignore")
            self._csv.writeheader()
            self._stream.flush()
        except OSError as exc:
            # A study that could not start leaves no folder (it holds nothing of use).
            shutil.rmtree(self.folder, ignore_errors=True)
            remove_empty(self.made)
            raise exc if isinstance(exc, WriteError) else write_error(self.folder / "runs.csv", exc) from exc
        self.builds: set[tuple[str, str]] | None = None  # a resumed study's builds, each new row checked against them

    @classmethod
    def reopen(cls, study: Study, repo_root: Path) -> StudyWriter:
        """The writer of an interrupted study, for `sphbench resume`: its rows are kept, the new
        ones are appended to the same runs.csv with the next session number, and meta.json lists
        each session (its start, command line, commit and machine state). Another machine
        than the study's is refused (its numbers would not compare); so is a row from another
        build than the study's (append raises StudyError). `study` comes from load_for_resume."""
        if study.meta.get("complete"):
            raise StudyError(f"{study.folder}: the study is complete; nothing to resume")
        writer = cls.__new__(cls)
        writer.folder = study.folder
        runs = study.folder / "runs.csv"
        header = _header_of(runs)
        start = study_stamp()
        # A cluster study's runs ran on its nodes, each row naming its own; where it is submitted
        # from does not matter.
        on_cluster = (study.meta.get("settings") or {}).get("executor") == "slurm"
        if not on_cluster and start.machine.get("cpu_model") != study.meta.get("machine", {}).get("cpu_model"):
            raise StudyError(f"{study.folder}: ran on {study.meta.get('machine', {}).get('cpu_model')}, this machine is "
                             f"{start.machine.get('cpu_model')}: resume it where it ran, or run it again here")
        # Every check passed: now the rows of cluster jobs that ended without their runs go.
        _drop_job_rows(runs)
        commit, dirty = git_state(repo_root)
        if commit != study.meta.get("git_commit"):
            print(f"harness: warning: {study.folder.name} ran at commit {study.meta.get('git_commit')}, this is "
                  f"{commit}: the new rows carry it, and meta.json's sessions say so", file=sys.stderr)
        meta = dict(study.meta)
        sessions = list(meta.get("sessions") or [{"started": meta.get("created"), "command_line":
                                                   meta.get("command_line"), "git_commit": meta.get("git_commit"),
                                                   "git_dirty": meta.get("git_dirty"),
                                                   "machine_state": meta.get("machine_state", {}).get("start")}])
        sessions.append({**_session(start.now, commit, dirty, start.state),
                         "command_line": [portable(argument, repo_root) for argument in sys.argv]})
        meta.update(sessions=sessions, complete=False, interrupted=False, runs=len(study.runs))
        meta.pop("succeeded", None)
        meta.pop("failure", None)
        writer.meta = meta
        writer.commit = commit
        writer.columns = header if "session" in header else (*header, "session")
        if "session" not in header:
            _add_session_column(runs, header)
        writer._write_meta()
        writer._stream = open(runs, "a", newline="", encoding="utf-8")
        writer._csv = csv.DictWriter(writer._stream, fieldnames=writer.columns, extrasaction="ignore")
        writer.builds = {(str(compiler), str(flags)) for compiler, flags
                         in study.runs.reindex(columns=["build_compiler", "build_flags"]).dropna().itertuples(index=False)}
        return writer

    def discard(self) -> None:
        """Remove a new study that holds no run (what ran nothing is no study), and the
        folders above it that it made."""
        self._stream.close()
        shutil.rmtree(self.folder, ignore_errors=True)
        remove_empty(getattr(self, "made", []))

    def note_plan(self, planned: int) -> None:
        """How many runs the study plans (a resumed one: all of them, those it had included)."""
        self.meta["planned"] = planned
        self._write_meta()

    def note_state(self, moment: str, state: dict[str, Any]) -> None:
        """The machine's state at a moment of the study (this session's, once resumed)."""
        states = self.meta.setdefault("machine_state", {})
        states[moment] = state
        if self.meta.get("sessions"):
            self.meta["sessions"][-1]["machine_state_" + moment] = state
        self._write_meta()

    @property
    def session(self) -> int:
        return len(self.meta.get("sessions", [])) or 1

    def append(self, row: dict[str, Any], build: dict[str, Any] | None = None) -> None:
        # Every row carries what it was measured with (docs/design.md section 7).
        row = {"cpu_model": self.meta["machine"].get("cpu_model"), "git_commit": self.commit,
               "session": self.session, **row}
        if self.builds and row.get("build_compiler") is not None and \
                (str(row.get("build_compiler")), str(row.get("build_flags"))) not in self.builds:
            raise StudyError(f"{self.folder}: this driver is built with {row.get('build_compiler')} "
                             f"{row.get('build_flags')!r}, not as the study's runs were; resume it with their build")
        try:
            self._csv.writerow({column: _cell(row.get(column)) for column in self.columns})
            self._stream.flush()
        except OSError as exc:
            # The study stays incomplete and resumable: resume drops a row cut short.
            raise write_error(self.folder / "runs.csv", exc) from exc
        self.meta["runs"] += 1
        if build and self.meta["build"] is None:
            self.meta["build"] = build
        self._write_meta()  # after every row, so a kill leaves meta.json's count right

    def finish(self, interrupted: bool = False, extra: dict[str, Any] | None = None,
               failure: str | None = None) -> None:
        """Close the study: complete unless interrupted, and succeeded unless its command failed
        (`failure` says why: a sweep without its fit). Study discovery never picks a study that
        did not succeed while one that did exists."""
        self._stream.close()
        self.meta["complete"] = not interrupted
        self.meta["interrupted"] = interrupted
        self.meta["succeeded"] = not interrupted and failure is None
        self.meta["failure"] = "interrupted" if interrupted else failure
        self.meta.setdefault("machine_state", {})["end"] = machine_state()
        self.meta["finished"] = utc_now().isoformat(timespec="seconds")
        if extra:
            self.meta.update(extra)
        self._write_meta()

    def _write_meta(self) -> None:
        write_text_atomically(self.folder / "meta.json", json.dumps(self.meta, indent=2) + "\n")


def _claim_folder(results_dir: Path, name: str, made: list[Path]) -> Path:
    """A new folder results_dir/name (-2, -3, ... where taken), claimed by mkdir itself, so that
    two studies started together never share one (checking first and then making it races);
    results_dir and its parents made where missing, and listed in `made`, outermost first."""
    made.extend(prepare_folder(Path(results_dir)))
    suffix = 1
    while True:
        folder = results_dir / (name if suffix == 1 else f"{name}-{suffix}")
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            suffix += 1
        except OSError as exc:
            remove_empty(made)
            raise folder_error(results_dir, exc) from exc


def _session(now: Any, commit: str | None, dirty: bool | None, state: dict[str, Any]) -> dict[str, Any]:
    """One run of a study's command (a resume is another), for meta.json's sessions."""
    return {"started": now.isoformat(timespec="seconds"), "git_commit": commit, "git_dirty": dirty,
            "machine_state": state}


def _header_of(runs: Path) -> tuple[str, ...]:
    with open(runs, newline="", encoding="utf-8") as stream:
        return tuple(next(csv.reader(stream), []))


def _drop_cut_row(runs: Path) -> None:
    """Truncate runs.csv after its last complete line (saying so): a row a kill cut short
    never finished."""
    data = runs.read_bytes()
    if data and not data.endswith(b"\n"):
        end = data.rfind(b"\n") + 1
        with open(runs, "r+b") as stream:
            stream.truncate(end)
        print(f"harness: warning: {runs}: its last row was cut short by the kill ({len(data) - end} bytes, no line "
              "end); dropped, its run is run again", file=sys.stderr)


def _add_session_column(runs: Path, header: tuple[str, ...]) -> None:
    """A study from before sessions were recorded: every row so far is session 1."""
    with open(runs, newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))[1:]
    lines = [[*header, "session"], *([*row, "1"] for row in rows)]
    text = io.StringIO()
    csv.writer(text).writerows(lines)
    write_text_atomically(runs, text.getvalue())


def check_study_output(name: str, results_dir: Path) -> StudyOutput:
    """A study name usable in a folder name, and a results folder that can be written: the
    study's output, for its StudyWriter."""
    if not is_safe_name(name):
        raise HarnessInputError(f"--name must be letters, digits, '_' or '-', got {name!r}")
    check_folder(Path(results_dir))
    return StudyOutput(Path(results_dir), name)


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return value


# The columns every timed study's runs.csv has, which its analyses read.
TIMED_COLUMNS = ("variant", "n", "threads", "status", "seconds_per_step")


def load_study(folder: Path, required: tuple[str, ...] = TIMED_COLUMNS) -> Study:
    """Read a results folder; StudyError (one line, naming the folder) if it is not a study, or
    its runs.csv lacks a `required` column (a study kind's own: harness/kinds.py)."""
    folder = Path(folder)
    if not folder.exists():
        raise StudyError(f"{folder}: no such results folder")
    if not folder.is_dir() or not (folder / "meta.json").exists():
        raise StudyError(f"{folder}: not a study folder (a study folder holds meta.json and runs.csv)")
    try:
        meta = json.loads((folder / "meta.json").read_text(encoding="utf-8"))
    except OSError as exc:
        raise StudyError(f"{folder}: cannot read meta.json: {exc.strerror or exc}") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise StudyError(f"{folder}: meta.json is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict) or not isinstance(meta.get("kind"), str) or not meta.get("kind"):
        raise StudyError(f"{folder}: meta.json has no study kind")
    if not isinstance(meta.get("settings", {}), dict):
        raise StudyError(f"{folder}: meta.json's settings is not a table")
    try:
        runs = pd.read_csv(folder / "runs.csv")
    except OSError as exc:
        raise StudyError(f"{folder}: cannot read runs.csv: {exc.strerror or exc}") from exc
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise StudyError(f"{folder}: runs.csv is not a readable CSV: {str(exc).splitlines()[0]}") from exc
    missing = [column for column in required if column not in runs.columns]
    if missing:
        raise StudyError(f"{folder}: runs.csv lacks the column(s) {', '.join(missing)}")
    for column in ("n", "threads", "seconds_per_step"):
        if column in runs.columns:
            runs[column] = pd.to_numeric(runs[column], errors="coerce")
    meta, runs = migrated(folder, meta, runs)
    return Study(folder, meta, runs)


def load_for_resume(folder: Path, required: tuple[str, ...] = ()) -> Study:
    """The interrupted study in `folder`, after dropping a last row that a kill cut short
    (it never finished; a row is one write, so this is rare). The rows of cluster jobs that
    ended without their runs (JOB_STATUSES) are left out of the study returned, not yet of
    runs.csv (StudyWriter.reopen drops them there once every check has passed): those runs
    are missing, and run again. A study that is complete but for such rows is resumable."""
    runs = Path(folder) / "runs.csv"
    if runs.is_file():
        _drop_cut_row(runs)
    study = load_study(folder, required)
    if "status" not in study.runs:
        return study
    failed = study.runs["status"].isin(JOB_STATUSES)
    if not failed.any():
        return study
    return Study(study.folder, {**study.meta, "complete": False}, study.runs[~failed].reset_index(drop=True))


def _drop_job_rows(runs: Path) -> int:
    """Rewrite runs.csv (atomically) without the rows of jobs that ended without their runs;
    how many there were."""
    with open(runs, newline="", encoding="utf-8") as stream:
        lines = list(csv.reader(stream))
    if not lines or "status" not in lines[0]:
        return 0
    status = lines[0].index("status")
    kept = [lines[0], *(line for line in lines[1:] if not (len(line) > status and line[status] in JOB_STATUSES))]
    dropped = len(lines) - len(kept)
    if dropped:
        text = io.StringIO()
        csv.writer(text).writerows(kept)
        write_text_atomically(runs, text.getvalue())
        print(f"harness: {runs}: {dropped} run(s) whose cluster job ended without them are run again",
              file=sys.stderr)
    return dropped


def study_status(meta: dict[str, Any], runs: int | None = None) -> str | None:
    """What went wrong with a study, in a phrase, or None where it completed and succeeded:
    interrupted, incomplete (stopped by an error or a kill, or still running) or failed.
    `runs`: the rows its runs.csv holds (meta's count trails a kill by at most a row)."""
    if succeeded(meta):
        return None
    done = runs if runs is not None else meta.get("runs")
    of = f"{done} of {meta['planned']} runs" if meta.get("planned") else f"{done} runs"
    if meta.get("interrupted"):
        return f"interrupted after {of}"
    if not meta.get("complete"):
        return f"incomplete: stopped after {of} (an error, a kill, or still running)"
    return f"failed: {meta.get('failure') or 'its command did not succeed'}"


def succeeded(meta: dict[str, Any]) -> bool:
    """Complete, and its command did not fail (a study from before `succeeded` was recorded
    counts as succeeded if it completed)."""
    return bool(meta.get("complete")) and meta.get("succeeded", True) is not False


def latest_study(results_dir: Path, kind: str, cpu_model: str | None = None) -> Study | None:
    """The most recently created study of `kind` under results_dir that completed and succeeded
    (a failed or incomplete one only when none did), from the machine `cpu_model` names where
    one is (else from another: the report says so), or None."""
    candidates = []
    for meta_path in Path(results_dir).glob("*/meta.json"):
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError, UnicodeDecodeError):
            raise StudyError(f"{meta_path.parent}: meta.json is not valid JSON") from None
        if isinstance(meta, dict) and meta.get("kind") == kind:
            # Succeeded studies first: a failed or interrupted one never hides a good one.
            here = cpu_model is None or (meta.get("machine") or {}).get("cpu_model") == cpu_model
            candidates.append((succeeded(meta), here, str(meta.get("created", "")), meta_path.parent.name,
                               meta_path.parent))
    if not candidates:
        return None
    return load_study(max(candidates)[4])


def require_kind(study: Study | None, kind: str) -> Study | None:
    """StudyError unless `study` (when given) is of `kind`."""
    if study is not None and study.kind != kind:
        raise StudyError(f"{study.folder}: is a {study.kind} study, not a {kind} one")
    return study


BASELINE = "baseline.toml"
BASELINE_HEADER = """# The studies `make report` uses, one per kind, by folder name under this results folder.
# Written by `sphbench baseline set FOLDER...`; a kind not named here is the newest complete,
# successful study of that kind from the machine the report runs on.
"""


def read_baseline(results_dir: Path) -> dict[str, str]:
    """kind -> study folder name, from results_dir/baseline.toml ({} where there is none)."""
    path = Path(results_dir) / BASELINE
    if not path.is_file():
        return {}
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise StudyError(f"{path}: not a readable baseline: {exc}") from exc
    bad = [key for key, value in table.items() if not isinstance(value, str) or not is_safe_name(value)]
    if bad:
        raise StudyError(f"{path}: {bad[0]} must name a study folder (letters, digits, '_', '-')")
    return dict(table)


def write_baseline(results_dir: Path, baseline: dict[str, str]) -> Path:
    path = Path(results_dir) / BASELINE
    lines = [f'{kind} = "{folder}"' for kind, folder in sorted(baseline.items())]
    write_text_atomically(path, BASELINE_HEADER + "\n".join(lines) + ("\n" if lines else ""))
    return path


def report_studies(results_dir: Path, given: dict[str, Path | None], cpu_model: str | None = None,
                   newest: Collection[str] = ()) -> dict[str, Study]:
    """The study of each kind in `given` that a report uses: the folder given, else (unless the
    kind is among `newest`) the one results_dir/baseline.toml pins, else the newest complete,
    successful one from the machine `cpu_model` names. Kinds with none are left out."""
    pinned = {kind: folder for kind, folder in read_baseline(results_dir).items() if kind not in newest}
    found: dict[str, Study] = {}
    for kind, folder in given.items():
        if folder is not None:
            study = require_kind(load_study(folder), kind)
        elif kind in pinned:
            study = require_kind(load_study(Path(results_dir) / pinned[kind]), kind)
        else:
            study = latest_study(results_dir, kind, cpu_model)
        if study is not None:
            found[kind] = study
    return found
