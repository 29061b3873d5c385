"""`sphbench bench`: run the Google Benchmark kernel benchmarks
(bin/sph-bench) and ingest their JSON into a study folder
`results/bench-<UTC time>/`: `bench.json` as the library wrote it, `runs.csv`
with one row per benchmark repetition in the sweeps' long format, and
`meta.json` with the same metadata plus the library's context (version,
build type, its own BigO fits, labelled as such)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from harness.build import REPO_ROOT
from harness.errors import HarnessInputError
from harness.files import portable
from harness.options import option
from harness.analysis.roofline import MACHINE_KERNELS
from harness.study import StudyWriter, check_study_output
from harness.studies.executor import Executor, ExecutorOptions, LocalExecutor, SubmitError, executor_for

BENCH_COLUMNS = (
    "study", "kernel", "variant", "scene", "n", "threads", "repetition", "status", "iterations",
    "seconds_per_step", "ns_per_particle", "ns_per_candidate", "ns_per_interaction",
    "candidates_per_call", "interactions_per_call", "pair_candidates_per_second",
    "pair_interactions_per_second", "items_per_second", "precision", "bytes_per_second",
    "stream_bytes_per_second", "flops_per_second", "run_name", "cpu_model", "git_commit",
)
NAME = re.compile(r"^(?P<kernel>[^/]+)/(?P<variant>[^/]+)/(?P<scene>[^/]+)/n:(?P<target>\d+)/threads:(?P<threads>\d+)")
# The roofline's machine benchmarks (variants/bench/bench_machine.cc): the triad's
# bandwidth and the peak flop rates, KERNEL/PRECISION/threads:T[/min_time:...]/real_time.
MACHINE_NAME = re.compile(rf"^(?P<kernel>{'|'.join(MACHINE_KERNELS)})/(?P<precision>float|double)/threads:(?P<threads>\d+)/")


class BenchError(RuntimeError):
    """The benchmark binary failed or wrote no usable JSON."""


@dataclass(frozen=True, kw_only=True)
class BenchConfig(ExecutorOptions):
    binary: Path = option("--binary", "benchmark binary (`make bin/sph-bench` builds it)",
                          default=REPO_ROOT / "bin" / "sph-bench", parse=Path, default_text="bin/sph-bench")
    results_dir: Path = option("--results-dir", "parent of the study folder", default=REPO_ROOT / "results",
                               parse=Path, default_text="results/")
    flags: tuple[str, ...] = ()  # for the benchmark binary: the command's arguments after --
    repo_root: Path = REPO_ROOT


def run_bench_study(config: BenchConfig) -> Path:
    return run_bench(config.binary, config.results_dir, list(config.flags), config.repo_root, executor_for(config))


@dataclass(frozen=True)
class BenchRun:
    """The benchmark binary's one process, where the executor puts it (a cluster job's log
    takes its console table)."""

    command: tuple[str, ...]
    cwd: Path

    def __call__(self, _: Any, log: Any) -> tuple[dict[str, Any], None]:
        done = subprocess.run(list(self.command), stdout=sys.stderr, check=False, cwd=self.cwd)
        return {"status": "ok", "returncode": done.returncode}, None


def run_bench(binary: Path, results_dir: Path, flags: list[str], repo_root: Path = REPO_ROOT,
              executor: Executor | None = None) -> Path:
    """Run the benchmarks (their console table is the progress) and ingest the JSON; on a
    cluster (`executor`), as one job, whose node, CPU model and id meta.json's `job` records."""
    if not Path(binary).is_file():
        raise HarnessInputError(f"{binary} not found: build it with `make bin/sph-bench` (needs libbenchmark-dev)")
    executor = executor or LocalExecutor()
    writer = StudyWriter(check_study_output("bench", results_dir), "bench", {"flags": flags}, repo_root,
                         columns=BENCH_COLUMNS)
    out = Path(writer.folder / "bench.json").resolve()
    # Run from the repository by a relative name where it is inside it, so that the
    # library's context (its "executable") names no machine's absolute path.
    command = [str(portable(Path(binary).resolve(), repo_root)), *flags, f"--benchmark_out={out}",
               "--benchmark_out_format=json"]
    if not command[0].startswith("/"):
        command[0] = "./" + command[0]
    try:
        with tqdm(disable=True) as bar:
            ((_, row, _),) = executor.run([0], BenchRun(tuple(command), Path(repo_root)), lambda _: {}, bar,
                                          writer.folder)
    except KeyboardInterrupt:
        writer.finish(interrupted=True)
        raise
    except SubmitError:
        writer.discard()
        raise
    if not executor.local:
        writer.meta["job"] = {key: row.get(key) for key in ("node", "cpu_model", "job_id", "status", "job_reason")}
    if row.get("status") != "ok" or row.get("returncode") != 0 or not out.exists():
        writer.finish(interrupted=True)
        why = row.get("job_reason") or f"exit {row.get('returncode')}"
        raise BenchError(f"{binary} failed ({why}); partial output in {writer.folder}")
    ingest(out, writer)
    return writer.folder


def library_version(context: dict[str, Any]) -> tuple[str | None, str]:
    """The library version from the JSON context (newer releases write it), else Debian's package version."""
    if context.get("library_version"):
        return str(context["library_version"]), "benchmark JSON context"
    try:
        done = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "libbenchmark-dev"],
                              capture_output=True, text=True, check=False, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None, "unknown"
    return (done.stdout.strip() or None), "dpkg-query libbenchmark-dev (the JSON context of this release has none)"


def ingest(json_path: Path, writer: StudyWriter) -> None:
    """Rows of runs.csv from the library's JSON; its context and BigO go to meta.json."""
    try:
        document = json.loads(Path(json_path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise BenchError(f"{json_path}: not readable benchmark JSON: {exc}") from exc
    context = document.get("context", {})
    version, source = library_version(context)
    big_o: dict[str, Any] = {}
    for entry in document.get("benchmarks", []):
        row = bench_row(entry)
        if row is not None:
            writer.append(row)
        elif entry.get("aggregate_name") in ("BigO", "RMS"):
            family = entry["name"].rsplit("_", 1)[0]
            big_o.setdefault(family, {})[entry["aggregate_name"]] = {
                key: entry.get(key) for key in ("big_o", "real_coefficient", "rms")}
    writer.finish(extra={
        "build": build_of(context),
        "library_version": version,
        "library_version_source": source,
        "google_benchmark_context": context,
        "google_benchmark_big_o": big_o,
        "google_benchmark_big_o_note": "the library's own BigO fits (no intercept); shown beside the harness's fits",
    })


def build_of(context: dict[str, Any]) -> dict[str, Any] | None:
    """The build as bin/sph-bench records it in its context: the library's compiler and
    flags (the timed code, as in the driver's JSON line) and the benchmark file's own."""
    if "sph_compiler" not in context:
        return None
    return {"compiler": context.get("sph_compiler"), "flags": context.get("sph_flags"),
            "bench_compiler": context.get("sph_bench_compiler"), "bench_flags": context.get("sph_bench_flags")}


def bench_row(entry: dict[str, Any]) -> dict[str, Any] | None:
    """One iteration run as a row; None for the library's aggregates."""
    if entry.get("run_type") != "iteration":
        return None
    machine = MACHINE_NAME.match(entry.get("run_name", entry.get("name", "")))
    if machine:
        return machine_row(entry, machine)
    match = NAME.match(entry.get("run_name", entry.get("name", "")))
    if not match:
        return None
    seconds = _seconds(entry["real_time"], entry.get("time_unit", "ns"))
    n = int(round(entry.get("n", float(match["target"]))))
    candidates = float(entry.get("candidates_per_call", 0.0))
    interactions = float(entry.get("interactions_per_call", 0.0))
    return {
        "study": "bench", "kernel": match["kernel"], "variant": match["variant"], "scene": match["scene"],
        "n": n, "threads": int(match["threads"]), "repetition": int(entry.get("repetition_index", 0)),
        "status": "ok" if not entry.get("error_occurred") else "error",
        "iterations": entry.get("iterations"), "seconds_per_step": seconds,
        "ns_per_particle": 1e9 * seconds / n,
        "ns_per_candidate": 1e9 * seconds / candidates if candidates > 0 else None,
        "ns_per_interaction": 1e9 * seconds / interactions if interactions > 0 else None,
        "candidates_per_call": candidates, "interactions_per_call": interactions,
        "pair_candidates_per_second": entry.get("pair_candidates"),
        "pair_interactions_per_second": entry.get("pair_interactions"),
        "items_per_second": entry.get("items_per_second"), "run_name": entry.get("run_name"),
    }


def machine_row(entry: dict[str, Any], match: re.Match[str]) -> dict[str, Any]:
    """A triad or peak benchmark repetition: no variant, scene or pairs; its rates
    (bytes_per_second counts the triad's write-allocate read, docs/roofline.md)."""
    return {
        "study": "bench", "kernel": match["kernel"], "precision": match["precision"],
        "n": int(round(entry.get("n", 0))), "threads": int(match["threads"]),
        "repetition": int(entry.get("repetition_index", 0)),
        "status": "ok" if not entry.get("error_occurred") else "error",
        "iterations": entry.get("iterations"),
        "seconds_per_step": _seconds(entry["real_time"], entry.get("time_unit", "ns")),
        "bytes_per_second": entry.get("bytes_per_second"),
        "stream_bytes_per_second": entry.get("stream_bytes_per_second"),
        "flops_per_second": entry.get("flops"), "run_name": entry.get("run_name"),
    }


def _seconds(value: float, unit: str) -> float:
    return float(value) * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]
