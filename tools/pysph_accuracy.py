"""PySPH 1.0b2's own applications on sphbench's accuracy problems, their frames
converted to sphbench's particle records so that harness/analysis/cases.py's metrics measure
both codes with the same code. The accuracy study runs it for each case's PySPH
series (harness/studies/accuracy.py, run_peer); by hand:

- `--case dam_break`: dam_break_2d on the square column (1 x 1 m in a 2 x 2 m tank,
  Froude-similar to sphbench's 0.5 in the unit box) to T = t sqrt(g / a) = 3;
- `--case elliptical_drop`: elliptical_drop as it is (its --nx = cells / 2, the
  cells across the drop's diameter 2), to t = 0.0076;
- `--case taylor_green` and `--case taylor_green_edac`: taylor_green as it is, with its
  wcsph or its edac scheme (--nx = cells, hdx 1, Re 100, to its t = 2), 20 frames; the
  pressures are its own particles' p (EDAC's is a variable of its own, not Tait's).

    .venv/bin/python tools/pysph_accuracy.py --case dam_break --cells 25 --out DIR

run from the repository root after `make peers` (PySPH in the venv). The scheme is
PySPH's WCSPH scheme as the example configures it (WendlandQuintic, PEC, adaptive
dt, c0 = 10 sqrt(2 g 2) of the example's 2 m column); what changes:

1. The geometry: the example builds its 1 x 2 column and 4 x 4 tank with centres
   written into create_particles; here the same calls build a 1 x 1 column (its
   particles from dx to 1, as the example's) in a 2 x 2 tank of 4 layers.
2. h and m follow --dx, as tools/pysph_dam_break.py explains (the example gives
   every particle the module's h and m for dx = 0.03).
3. Frames at 60 evenly spaced times (Solver.set_output_at_times), converted: the
   wall's face is at x = dx/2 (the fluid starts one dx from the innermost wall
   layer, at x = 0), so x and y are shifted by -dx/2 and everything is scaled into
   the unit box (lengths x 1/2, times x 1/sqrt 2, speeds x 1/sqrt 2).

The drop runs unchanged but for its frames (the start and the end are all its
metrics read). It prints one JSON line: the seconds PySPH's solve took (set-up
and compilation not counted), one thread unless OMP_NUM_THREADS says otherwise,
its steps, the fluid n, the status (`ok`; `unstable` when the last frame holds a
non-finite position, or when its adaptive dt collapsed, DtGuard, with the reason and
no metrics) and the case's metrics of harness/analysis/cases.py on the converted frames.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pysph.base.utils import get_particle_array  # noqa: E402
from pysph.examples import dam_break_2d  # noqa: E402
from pysph.examples.dam_break_2d import DamBreak2D  # noqa: E402
from pysph.solver.utils import iter_output  # noqa: E402
from pysph.tools.geometry import get_2d_block, get_2d_tank  # noqa: E402

from harness.build import REPO_ROOT  # noqa: E402
from harness.particles import particle_dtype  # noqa: E402
from harness.scene import load_scene, with_params  # noqa: E402

SIDE, TANK, G = 1.0, 2.0, 9.81  # dam_break_2d's g
SCALE = 0.5  # PySPH's metres into sphbench's unit box
FRAMES = 60
END_T = 3.0


class SquareDamBreak2D(DamBreak2D):
    """The example with a square column in a tank twice its side (change 1) and h and m
    following --dx (change 2)."""

    def create_particles(self):
        xt, yt = get_2d_tank(dx=self.dx, length=TANK, height=TANK, base_center=[TANK / 2, 0], num_layers=4)
        xf, yf = get_2d_block(dx=self.dx, length=SIDE, height=SIDE, center=[SIDE / 2, SIDE / 2])
        xf += self.dx
        yf += self.dx
        h, m = self.hdx * self.dx, dam_break_2d.ro * self.dx**2
        fluid = get_particle_array(name="fluid", x=xf, y=yf, h=h, m=m, rho=dam_break_2d.ro)
        boundary = get_particle_array(name="boundary", x=xt, y=yt, h=h, m=m, rho=dam_break_2d.ro)
        self.scheme.setup_properties([fluid, boundary])
        return [fluid, boundary]


class DtCollapse(Exception):
    """PySPH's run stopped by DtGuard: its message says when and how far dt fell."""


class DtGuard:
    """A post-step callback that stops a run whose adaptive dt has collapsed: below 1/factor
    of the largest it has had, `steps` steps in a row. One step before an output may be cut
    short to land on its time; a blow-up's dt stays down. PySPH's dam_break_2d at 72 cells
    across does so after t = 0.89 s (T = 2.8): its dt, 8.5e-5 s through the flow, is
    2.6e-9 s when the guard stops it at t = 0.9008 s (without it, 10 minutes brought the
    run no nearer its next frame, 0.016 s on)."""

    def __init__(self, factor: float = 100.0, steps: int = 1000) -> None:
        self.factor, self.steps = factor, steps
        self.largest, self.low = 0.0, 0

    def __call__(self, solver) -> None:
        self.largest = max(self.largest, float(solver.dt))
        self.low = self.low + 1 if solver.dt < self.largest / self.factor else 0
        if self.low >= self.steps:
            raise DtCollapse(f"its adaptive dt stayed below 1/{self.factor:g} of its largest ({self.largest:.3g} s) "
                             f"for {self.steps} steps, at {float(solver.dt):.3g} s by t = {float(solver.t):.4g} s "
                             f"(step {solver.count})")


def solve(app) -> tuple[float, dict | None]:
    """(seconds of app.solve(), None), or, where DtGuard stopped it, the row of an unstable run."""
    app.solver.add_post_step_callback(DtGuard())
    started = time.monotonic()
    try:
        app.solve()
    except DtCollapse as exc:
        fluid = next(array for array in app.particles if array.name == "fluid")
        return time.monotonic() - started, {"status": "unstable", "reason": str(exc), "steps": int(app.solver.count),
                                            "n": int(fluid.get_number_of_particles())}
    return time.monotonic() - started, None


def pysph_frames(output_files: list[str], shift: float = 0.0, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
    """(times, frames as particle records ordered by gid, the mass), each length shifted by
    `shift` then multiplied by `scale`, times and speeds by sqrt(scale) (Froude similarity)."""
    times, frames, mass = [], [], 0.0
    for solver_data, fluid in iter_output(output_files, "fluid"):
        order = np.argsort(fluid.get("gid"))
        record = np.zeros(order.size, particle_dtype("double"))
        record["id"] = np.arange(order.size, dtype=np.uint32)
        record["x"] = (fluid.get("x")[order] - shift) * scale
        record["y"] = (fluid.get("y")[order] - shift) * scale
        record["vx"] = fluid.get("u")[order] * np.sqrt(scale)
        record["vy"] = fluid.get("v")[order] * np.sqrt(scale)
        record["rho"] = fluid.get("rho")[order]
        mass = float(fluid.get("m")[0]) * scale**2
        times.append(float(solver_data["t"]) * np.sqrt(scale))
        frames.append(record)
    return np.asarray(times), np.stack(frames), mass


def run_dam_break(cells: int, out: Path) -> dict:
    from harness.analysis.cases import dam_break_metrics

    dx = SIDE / cells
    end = float(END_T * np.sqrt(SIDE / G))
    app = SquareDamBreak2D(fname="dam_break_2d")
    app.setup(["--dx", repr(dx), "--openmp", "--tf", repr(end), "--pfreq", "100000000", "-q", "-d", str(out)])
    app.solver.set_output_at_times(np.linspace(0.0, end, FRAMES + 1)[1:])
    seconds, stopped = solve(app)
    if stopped:
        return {"seconds": seconds, **stopped}
    times, frames, mass = pysph_frames(app.output_files, shift=dx / 2, scale=SCALE)
    if not np.allclose(times, np.linspace(0.0, times[-1], len(times)), rtol=0, atol=1e-9):
        raise SystemExit(f"PySPH's frames are not evenly spaced: {times}")
    # The sphbench scene at the same spacing in the unit box: the metrics read its spacing only.
    scene = load_scene(REPO_ROOT / "scenes/dam_break_wcsph.toml", flags())
    scene = with_params(scene, h=float(scene.params["spacing_factor"]) * dx * SCALE)
    metrics = dam_break_metrics(scene, {"time": float(times[-1]), "g": G, "mass": mass}, frames)
    return {"seconds": seconds, "steps": int(app.solver.count), "n": int(frames.shape[1]),
            "status": _status(frames), **metrics}


def run_drop(cells: int, out: Path) -> dict:
    from pysph.examples.elliptical_drop import EllipticalDrop

    from harness.analysis.cases import drop_metrics

    app = EllipticalDrop(fname="elliptical_drop")
    app.setup(["--nx", str(cells // 2), "--openmp", "--pfreq", "100000000", "-q", "-d", str(out)])
    seconds, stopped = solve(app)
    if stopped:
        return {"seconds": seconds, **stopped}
    times, frames, _ = pysph_frames(app.output_files)
    scene = load_scene(REPO_ROOT / "scenes/elliptical_drop.toml", flags())
    metrics = drop_metrics(scene, {"time": float(times[-1])}, frames[[0, -1]])
    return {"seconds": seconds, "steps": int(app.solver.count), "n": int(frames.shape[1]), "last_t": float(times[-1]),
            "status": _status(frames), **metrics}


TAYLOR_GREEN_FRAMES = 20


def run_taylor_green(cells: int, out: Path, scheme: str) -> dict:
    from pysph.examples import taylor_green as example

    from harness.analysis.cases import vortex_measures

    app = example.TaylorGreen(fname="taylor_green")
    app.setup(["--nx", str(cells), "--scheme", scheme, "--openmp", "--pfreq", "100000000", "-q", "-d", str(out)])
    end = float(app.tf)
    app.solver.set_output_at_times(np.linspace(0.0, end, TAYLOR_GREEN_FRAMES + 1)[1:])
    seconds, stopped = solve(app)
    if stopped:
        return {"seconds": seconds, **stopped}
    times, frames, _ = pysph_frames(app.output_files)
    pressures = np.stack([fluid.get("p")[np.argsort(fluid.get("gid"))]
                          for _, fluid in iter_output(app.output_files, "fluid")])
    # The example's h is hdx L / nx, and its QuinticSpline reaches 3 h.
    support = 3.0 * app.hdx * example.L / cells
    measures = vortex_measures(times, frames, pressures, float(example.U), float(app.options.re), support,
                               float(example.L))
    return {"seconds": seconds, "steps": int(app.solver.count), "n": int(frames.shape[1]), "last_t": float(times[-1]),
            "status": _status(frames), **measures}


def _status(frames: np.ndarray) -> str:
    return "ok" if np.isfinite(frames[-1]["x"]).all() and np.isfinite(frames[-1]["y"]).all() else "unstable"


def flags():
    import subprocess

    from harness.flags import FlagTable

    listing = subprocess.run([str(REPO_ROOT / "bin/sph"), "--list-flags"], capture_output=True, text=True, check=True)
    return FlagTable.from_json(json.loads(listing.stdout))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=("dam_break", "elliptical_drop", "taylor_green", "taylor_green_edac"),
                        required=True)
    parser.add_argument("--cells", type=int, required=True,
                        help="spacings across the column (dam break: dx = 1 m / cells) or the drop's diameter")
    parser.add_argument("--out", type=Path, required=True, help="PySPH's output folder")
    args = parser.parse_args(argv)
    if args.case == "elliptical_drop" and args.cells % 2:
        parser.error(f"--cells {args.cells}: the drop's cells must be even (its --nx is cells / 2)")
    if args.case.startswith("taylor_green"):
        measured = run_taylor_green(args.cells, args.out, "edac" if args.case.endswith("edac") else "wcsph")
    else:
        measured = (run_dam_break if args.case == "dam_break" else run_drop)(args.cells, args.out)
    print(json.dumps({"code": "pysph", "case": args.case, "cells": args.cells, **measured}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
