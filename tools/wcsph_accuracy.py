"""The accuracy measurements of the WCSPH closing note (issue 9), both schemes:
surge-front error against Martin & Moyce at three resolutions, still-tank
pressure against hydrostatics (walls and boundary particles), and the
elliptical drop's semi-major axis against Monaghan's ODE. Run from the
repository root after `make`:

    .venv/bin/python tools/wcsph_accuracy.py [--quick]

It prints one table per case; the systematic study of error against time
to solution is issue 10's (not built yet)."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.accuracy import (ellipse_semi_axes, front_error, hydrostatic_error,  # noqa: E402
                              semi_major_axis, surge_front)
from harness.driver import Driver  # noqa: E402
from harness.scene import load_scene, with_params  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BINARY = REPO / "bin/sph"
COLUMN, GRAVITY, T_END = 0.5, 9.8, 0.6776


def run(arguments: list[str], frames: Path) -> dict:
    done = subprocess.run([str(BINARY), *arguments, "--frames", str(frames)], capture_output=True, text=True)
    if done.returncode not in (0, 3):
        raise RuntimeError(done.stderr)
    return json.loads(done.stdout)


def dam_break(scheme: str, h: float, work: Path) -> dict:
    experiment = pd.read_csv(REPO / "tests/data/martin_moyce_1952_surge_front.csv", comment="#")
    rows = experiment.loc[experiment["Z"] <= 2, ["T", "Z"]].to_numpy()
    frames_path = work / f"dam-{scheme}-{h}.npy"
    common = ["--variant", "symmetric", "-s", repr(h), "--time", repr(T_END), "-F", "60"]
    if scheme == "wcsph":
        result = run(["--scheme", "wcsph", "--cfl", "0.2", *common], frames_path)
    else:
        result = run([*common, "--dt", repr(1e-4 * h / 0.05)], frames_path)
    frames = np.load(frames_path)
    times = np.linspace(0.0, result["time"], len(frames))
    error = front_error(times, surge_front(frames, COLUMN), rows, GRAVITY, COLUMN)
    return {"case": "dam_break", "scheme": scheme, "h": h, "n": result["n"], "status": result["status"],
            "steps": result["steps"], "front_rms": error.rms, "front_bias": error.bias}


def still_tank(effects: str, h: float, work: Path) -> dict:
    frames_path = work / f"tank-{effects}-{h}.npy"
    result = run(["--scheme", "wcsph", "--box", "0,0,1,0.3", "-s", repr(h), "--cfl", "0.2", "--time", "3",
                  "-F", "30", "--variant", "symmetric", "--effects",
                  f"gravity,pressure,viscosity,density_diffusion,{effects}"], frames_path)
    frames = np.load(frames_path)
    spacing = h / 2.6
    top = float(frames[0]["y"].max()) + spacing / 2
    error = hydrostatic_error(frames[-1], 1000.0, GRAVITY, result["c0"], top, 2 * h)
    kinetic = 0.5 * result["mass"] * (frames["vx"].astype(float) ** 2 + frames["vy"].astype(float) ** 2).sum(axis=1)
    return {"case": "still_tank", "walls": effects, "h": h, "n": result["n"], "status": result["status"],
            "pressure_rms": error.rms, "pressure_max": error.max, "pressure_bias": error.bias,
            "kinetic_peak": kinetic.max(), "kinetic_final": kinetic[-1]}


def elliptical_drop(h: float, work: Path) -> dict:
    driver = Driver.load(BINARY)
    scene = with_params(load_scene(REPO / "scenes/elliptical_drop.toml", driver.flags), h=h)
    initial = work / f"drop-{h}.npy"
    driver.write_initial_state(scene, initial)
    final = work / f"drop-final-{h}.npy"
    command = driver.command(scene, "symmetric", initial, out=final)
    result = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    _, exact = ellipse_semi_axes(result["time"])
    measured = semi_major_axis(np.load(final), scene.spacing, exact)
    return {"case": "elliptical_drop", "h": h, "n": result["n"], "status": result["status"],
            "semi_major": measured, "exact": exact, "relative_error": (measured - exact) / exact}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the two coarser resolutions only")
    quick = parser.parse_args().quick
    pd.set_option("display.width", 200)
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        wcsph_h = [0.052, 0.026] + ([] if quick else [0.013])
        reference_h = [0.02, 0.01] + ([] if quick else [0.005])
        rows = [dam_break("wcsph", h, work) for h in wcsph_h] + [dam_break("reference", h, work) for h in reference_h]
        print(pd.DataFrame(rows).to_string(index=False), flush=True)
        rows = [still_tank(walls, h, work) for walls in ("boundary_particles", "walls") for h in (0.05, 0.03)]
        print(pd.DataFrame(rows).to_string(index=False), flush=True)
        rows = [elliptical_drop(h, work) for h in [0.13, 0.065] + ([] if quick else [0.0325])]
        print(pd.DataFrame(rows).to_string(index=False), flush=True)


if __name__ == "__main__":
    main()
