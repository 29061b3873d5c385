"""Follow an n sweep's config through the harness and count its walk (issue 19's measure).

A tiny `run_n_sweep` runs under a profiler hook. Its config and the values of its fields (the
objects themselves, not copies: paths, tuples, strings, floats; the small ints and the empty
tuple and string Python shares are left out, as any default `()` is the same object) are the
config's data. Then:

- a **stay** is a harness function that receives some of that data as an argument; stays are
  counted once per function, their **rooms** once per module;
- a **climb** is a stay called from a module of a layer above its caller's
  (tests/test_layout.py's families: an analysis module calling a measurement one);
- a **return** is a question a stay asks of another room: a call from a stay, at one line, to a
  harness function of another module that is not a stay and answers with something (not None),
  counted once per call site. Asking the flag table section by section is one return per
  section; a helper of the stay's own module is the same room, not a return.

Usage: .venv/bin/python tools/config_walk.py [--verbose]
Prints the counts (and with --verbose every stay, climb and return)."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from types import FrameType
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.build import REPO_ROOT, ensure_built  # noqa: E402
from harness.studies.sweep import SweepConfig, run_n_sweep  # noqa: E402

def _layout():  # tests/test_layout.py: the families and what each may call
    sys.path.insert(0, str(REPO_ROOT / "tests"))
    import test_layout

    return test_layout


def _climbs(caller_module: str, callee_module: str) -> bool:
    """A call from one family into one it may not import (tests/test_layout.py's ALLOWED)."""
    layout = _layout()
    caller = layout.family_of(caller_module.partition(".")[2])
    callee = layout.family_of(callee_module.partition(".")[2])
    return callee not in layout.ALLOWED[caller]


def _harness_module(frame: FrameType) -> str | None:
    name = frame.f_globals.get("__name__", "")
    return name if name.startswith("harness") else None


def _tracked(config: SweepConfig) -> dict[int, str]:
    values = {id(config): "config"}
    for name, value in vars(config).items():
        if value is None or isinstance(value, (bool, int)) or value in ((), "", b"", frozenset()):
            continue
        values[id(value)] = name
    return values


def walk(config: SweepConfig) -> dict[str, Any]:
    tracked = _tracked(config)
    stays: dict[str, set[str]] = {}
    rooms: set[str] = set()
    climbs: set[tuple[str, str]] = set()
    pending: dict[int, tuple[str, int, str]] = {}
    returns: set[tuple[str, int, str]] = set()

    def name_of(frame: FrameType) -> str:
        return f"{frame.f_globals.get('__name__')}.{frame.f_code.co_qualname}"

    def module_of(name: str) -> str:
        return modules[name]

    modules: dict[str, str] = {}

    def profile(frame: FrameType, event: str, arg: Any) -> None:
        module = _harness_module(frame)
        # Comprehensions and lambdas are expressions of their function, not calls to another.
        if module is None or frame.f_code.co_name.startswith("<"):
            return
        if event == "call":
            code = frame.f_code
            arguments = [frame.f_locals.get(name) for name in code.co_varnames[:code.co_argcount + code.co_kwonlyargcount]]
            carried = {tracked[id(value)] for value in arguments if id(value) in tracked}
            caller = frame.f_back
            while caller is not None and caller.f_code.co_name.startswith("<"):
                caller = caller.f_back
            if carried:
                stays.setdefault(name_of(frame), set()).update(carried)
                rooms.add(module)
                caller_module = _harness_module(caller) if caller else None
                if caller_module and _climbs(caller_module, module):
                    climbs.add((name_of(caller), name_of(frame)))
            elif caller is not None and _harness_module(caller) and name_of(caller) in stays:
                pending[id(frame)] = (name_of(caller), caller.f_lineno, name_of(frame))
                modules[name_of(frame)] = module
                modules[name_of(caller)] = str(_harness_module(caller))
        elif event == "return":
            site = pending.pop(id(frame), None)
            if site is not None and arg is not None and site[2] not in stays and \
                    module_of(site[0]) != module_of(site[2]):
                returns.add(site)

    sys.setprofile(profile)
    try:
        run_n_sweep(config, progress=False)
    finally:
        sys.setprofile(None)
    returns = {site for site in returns if site[2] not in stays}
    return {"stays": stays, "rooms": sorted(rooms), "climbs": sorted(climbs), "returns": sorted(returns)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args()
    binary = ensure_built(REPO_ROOT)["float"]
    with tempfile.TemporaryDirectory(prefix="sphbench-walk-") as folder:
        config = SweepConfig(binary=binary, results_dir=Path(folder), scene_path=REPO_ROOT / "scenes/dam_break.toml",
                             hs=(0.05, 0.035), variants=("binned",),
                             repetitions=1, steps=3, warmup=0)
        result = walk(config)
    print(f"{len(result['stays'])} stays in {len(result['rooms'])} rooms, {len(result['climbs'])} climbs back up, "
          f"{len(result['returns'])} returns")
    if args.verbose:
        for name, carried in sorted(result["stays"].items()):
            print(f"stay   {name}: {', '.join(sorted(carried))}")
        for caller, callee in result["climbs"]:
            print(f"climb  {caller} -> {callee}")
        for caller, line, callee in result["returns"]:
            print(f"return {caller}:{line} asks {callee}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
