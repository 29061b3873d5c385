"""One timed driver process of a study: the command, the pinned OpenMP
environment, and the row of runs.csv it becomes."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from harness.driver import Driver, RunError, openmp_environment
from harness.provenance import run_fields, run_stamp
from harness.scene import Scene


@dataclass(frozen=True)
class Point:
    """One driver process to run."""

    study: str
    scene: Scene
    variant: str
    h: float
    n: int
    threads: int
    steps: int
    warmup: int
    repetition: int
    initial_state: Path | None = None        # --in, in place of the scene's fill
    options: tuple[tuple[str, Any], ...] = ()  # more flags by key (skin=0.3, mass=...)


def run_point(point: Point, driver: Driver, cores: int, timeout: float,
              bar: tqdm | None = None) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Run the point in a fresh process; return its row and the build record.

    An unstable run is kept as a row (its status says so, it is never fitted)
    with a warning; any other driver failure raises RunError.
    """
    command = driver.command(point.scene, point.variant, point.initial_state, steps=point.steps,
                             threads=point.threads, warmup=point.warmup, **dict(point.options))
    start = run_stamp()  # the date, and how busy the machine was as the run started
    started = time.monotonic()
    try:
        result = driver.run(command, timeout, env=openmp_environment(point.threads))
    except RunError as exc:
        if not exc.unstable:
            raise RunError(f"{point.study} point h={point.h:g} variant={point.variant} threads={point.threads}: {exc}",
                           exc.returncode, exc.result, exc.stderr) from exc
        message = f"warning: h={point.h:g} n={point.n} {point.variant} rep {point.repetition}: {exc}"
        (bar.write if bar else print)(message, file=sys.stderr)
        result = exc.result
    row = flatten_result(result)
    steps = row.get("steps") or 0
    row.update(
        study=point.study,
        scene=point.scene.name,
        h=point.h,
        repetition=point.repetition,
        oversubscribed=point.threads > cores,
        seconds_per_step=row["seconds"] / steps if steps else float("nan"),
        wall_seconds=time.monotonic() - started,
        **run_fields(start),
    )
    return row, result.get("build")


def skipped_row(point: Point, reason: str, cores: int) -> dict[str, Any]:
    return dict(study=point.study, variant=point.variant, scene=point.scene.name, h=point.h, n=point.n,
                threads=point.threads, oversubscribed=point.threads > cores, steps=0,
                repetition=point.repetition, status="skipped", skip_reason=reason,
                date=run_stamp().date)


def flatten_result(result: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """The driver's JSON line as flat CSV columns.

    Nested tables become prefix_key; [x, y] pairs become key_x, key_y; lists of
    names (effects) become one comma-joined string.
    """
    flat: dict[str, Any] = {}
    for key, value in result.items():
        name = prefix + key
        if isinstance(value, dict):
            flat.update(flatten_result(value, prefix=name + "_"))
        elif isinstance(value, list) and all(isinstance(item, str) for item in value):
            flat[name] = ",".join(value)
        elif isinstance(value, list) and len(value) == 2:
            flat[name + "_x"], flat[name + "_y"] = value
        elif isinstance(value, list):
            flat[name] = json.dumps(value)
        else:
            flat[name] = value
    return flat
