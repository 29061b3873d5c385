"""PySPH's dam_break_2d example (pysph.examples.dam_break_2d, PySPH 1.0b2) as
`make peers` runs it: its own DamBreak2D application, options and log, with
one change and one addition, each below. harness/studies/peers.py runs this file
with the interpreter that has PySPH (`python -m harness peers --python`),
one process per run:

    PYTHON tools/pysph_dam_break.py --result FILE -- [DamBreak2D's options]

e.g. `-- --dx 0.02 --openmp --max-steps 220 --disable-output -q -v debug -d DIR`
(threads from OMP_NUM_THREADS).
The timing and the step count come from PySPH's own log (DIR/dam_break_2d.log,
`-v debug` logs every iteration with a time stamp), which harness/studies/peers.py
parses; FILE gets what the log does not say (JSON): the particle counts, the
neighbours PySPH's nearest-neighbour search finds at the start, and whether
the final state is finite and in the tank.

1. h and m follow --dx. The example's create_particles gives every particle
   the module's h = 1.3 * 0.03 and m = 1000 * 0.03**2 whatever --dx says, and
   its scheme updates h from m/rho (update_h), so at --dx 0.02 h stays 0.039
   (1.95 dx, though it prints "Using h = 0.026"): 41.9 neighbours per fluid
   particle instead of 19.4, and the mass 2.25x too large.
   Here h = hdx * dx and m = rho0 * dx**2 for every particle, as at the
   default dx = 0.03, where nothing changes.
2. The neighbour count, once, after set-up and before the solver runs (not
   timed): for each (destination, source) pair of arrays that the WCSPH
   scheme's loops visit (fluid <- fluid and boundary, boundary <- fluid),
   the particles within the kernel's support, the particle itself left out.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from compyle.config import get_config
from cyarray.carray import UIntArray
from pysph.examples import dam_break_2d
from pysph.examples.dam_break_2d import DamBreak2D

# The arrays the WCSPH scheme's pair loops visit: (destination, source).
PAIR_LOOPS = (("fluid", "fluid"), ("fluid", "boundary"), ("boundary", "fluid"))


class PeersDamBreak2D(DamBreak2D):
    """DamBreak2D with h and the mass following --dx (change 1)."""

    def create_particles(self):
        arrays = super().create_particles()
        for array in arrays:
            array.h[:] = self.h
            array.m[:] = dam_break_2d.ro * self.dx**2
        return arrays


def neighbour_counts(app: DamBreak2D) -> dict[str, int]:
    """Pairs within the support per (destination, source), the particle itself left out."""
    names = [array.name for array in app.particles]
    nnps = app.nnps
    nnps.update()
    counts = {}
    neighbours = UIntArray()
    for destination, source in PAIR_LOOPS:
        d, s = names.index(destination), names.index(source)
        total = 0
        for i in range(app.particles[d].get_number_of_particles()):
            nnps.get_nearest_particles(s, d, i, neighbours)
            total += neighbours.length
        if d == s:
            total -= app.particles[d].get_number_of_particles()
        counts[f"{destination}<-{source}"] = int(total)
    return counts


def final_status(app: DamBreak2D) -> str:
    """`ok`, `non_finite` (a NaN or Inf in the fluid) or `escaped` (fluid outside the tank)."""
    fluid = next(array for array in app.particles if array.name == "fluid")
    values = np.concatenate([fluid.get(name) for name in ("x", "y", "u", "v", "rho")])
    if not np.all(np.isfinite(values)):
        return "non_finite"
    margin = 4 * app.dx + 2 * app.h
    inside = ((fluid.x > -margin) & (fluid.x < dam_break_2d.container_width + margin)
              & (fluid.y > -margin))
    return "ok" if bool(np.all(inside)) else "escaped"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--result", type=Path, required=True, help="JSON file for the counts and the status")
    parser.add_argument("pysph", nargs=argparse.REMAINDER, help="after --: DamBreak2D's options")
    args = parser.parse_args(argv)
    pysph_args = args.pysph[1:] if args.pysph[:1] == ["--"] else args.pysph
    app = PeersDamBreak2D(fname="dam_break_2d")
    app.setup(pysph_args)
    fluid, boundary = (next(a for a in app.particles if a.name == name) for name in ("fluid", "boundary"))
    counts = neighbour_counts(app)  # addition 2, before the solver runs
    app.solve()
    import pysph  # noqa: PLC0415 - the version of the package that ran

    result = dict(pysph_version=pysph.__version__, fluid=fluid.get_number_of_particles(),
                  boundary=boundary.get_number_of_particles(), dx=app.dx, h=app.h, hdx=app.hdx,
                  openmp=bool(get_config().use_openmp), neighbours=counts, status=final_status(app),
                  time=float(app.solver.t), steps=int(app.solver.count),
                  log=str(Path(app.output_dir) / "dam_break_2d.log"))
    args.result.write_text(json.dumps(result) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
