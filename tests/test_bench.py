"""Smoke run of the Google Benchmark kernel benchmarks (bin/sph-bench): it
builds, lists a benchmark of every kernel of every variant, one small case
runs and its JSON parses with the counters the report relies on, and the
harness ingests it into a study and reports it."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from harness.build import REPO_ROOT

SMOKE_FILTER = "--benchmark_filter=^density/binned/dam_break/n:1000/threads:1"


@pytest.fixture(scope="session")
def bench_binary(binaries) -> Path:
    done = subprocess.run(["make", "-s", "bin/sph-bench"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return REPO_ROOT / "bin" / "sph-bench"


def test_every_variant_has_its_kernels(bench_binary: Path, registry) -> None:
    listing = subprocess.run([str(bench_binary), "--benchmark_list_tests=true"], capture_output=True, text=True)
    assert listing.returncode == 0, listing.stderr
    names = set(listing.stdout.split())
    for info in registry:
        for kernel in ("density", "accel", "integrate"):
            for scene in ("dam_break", "random_cloud"):
                assert any(name.startswith(f"{kernel}/{info.name}/{scene}/n:1000/") for name in names), (kernel, info)
        sorts = any(name.startswith(f"sort/{info.name}/") for name in names)
        assert sorts == info.sorted_cells, info.name
        two_threads = any(name.startswith(f"density/{info.name}/") and "threads:2" in name for name in names)
        assert two_threads == info.parallel, info.name
        large = any(name.startswith(f"density/{info.name}/") and "n:100000/" in name for name in names)
        assert large == (info.cost_exponent == 1), info.name
    assert any(name.startswith("rebin/binned/") for name in names)


def test_smoke_run_writes_json_with_counters(bench_binary: Path) -> None:
    done = subprocess.run([str(bench_binary), SMOKE_FILTER, "--benchmark_min_time=0.01", "--benchmark_format=json"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    document = json.loads(done.stdout)
    assert document["context"]["num_cpus"] >= 1
    (entry,) = document["benchmarks"]
    assert entry["name"].startswith("density/binned/dam_break/n:1000/threads:1")
    n = entry["n"]
    assert n == 1024  # the dam-break fill nearest 1000
    seconds = entry["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[entry["time_unit"]]
    assert entry["items_per_second"] == pytest.approx(n / seconds, rel=0.05)
    assert entry["candidates_per_call"] > entry["interactions_per_call"] > n
    assert entry["pair_candidates"] == pytest.approx(entry["candidates_per_call"] / seconds, rel=0.05)


def test_harness_ingests_and_reports_the_benchmarks(bench_binary: Path, tmp_path: Path, harness) -> None:
    done = harness("bench", "--binary", bench_binary, "--results-dir", tmp_path / "results", "--",
                   "--benchmark_filter=^(density|accel)/(binned|symmetric)/dam_break/n:(1000|10000)/",
                   "--benchmark_min_time=0.01", "--benchmark_repetitions=2")
    assert done.returncode == 0, done.stderr
    (folder,) = (tmp_path / "results").iterdir()
    runs = pd.read_csv(folder / "runs.csv")
    assert len(runs) == 2 * 2 * 2 * 2
    assert set(runs["kernel"]) == {"density", "accel"} and (runs["status"] == "ok").all()
    assert (runs["ns_per_candidate"] > 0).all() and (runs["ns_per_interaction"] > runs["ns_per_candidate"]).all()
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["kind"] == "bench" and meta["library_version"] and meta["google_benchmark_context"]
    assert (folder / "bench.json").exists()
    reports = tmp_path / "reports"
    done = harness("report", "--results-dir", tmp_path / "results", "--reports-dir", reports)
    assert done.returncode == 0, done.stderr
    text = (reports / "REPORT.md").read_text()
    assert "Kernel microbenchmarks" in text and "ns/candidate" in text
    assert (reports / "bench.png").read_bytes()[:4] == b"\x89PNG"


def test_bench_without_binary_is_a_clear_error(tmp_path: Path, harness) -> None:
    done = harness("bench", "--binary", tmp_path / "nope", "--results-dir", tmp_path / "results")
    assert done.returncode == 2 and "nope" in done.stderr and len(done.stderr.strip().splitlines()) == 1
