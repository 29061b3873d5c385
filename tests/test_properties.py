"""Property-based tests (hypothesis) of the two parsers a user feeds: the
scene parser takes any TOML-shaped table to a Scene or one SceneError, never
another exception; the driver takes any command line of its flags to exit 0
or 3 with a JSON line, or exit 1 with one `sph: error:` line, never a crash.
`make test` runs the "ci" profile (a few dozen examples each); `make fuzz`
the "fuzz" profile (HYPOTHESIS_PROFILE=fuzz, thousands)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.scene import SceneError, parse_scene, validate_geometry

settings.register_profile("ci", max_examples=40, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture])
settings.register_profile("fuzz", max_examples=2000, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# Numbers and words at the edges: zero, negatives, denormals, huge, non-finite, text.
EDGE_NUMBERS = st.sampled_from([0, -1, 1, 2, 0.5, 1.3, 2.6, 1e-9, 5e-324, 1e23, 1e300, 2**63, 2**70,
                                float("nan"), float("inf"), -0.0])
SCALARS = st.one_of(EDGE_NUMBERS, st.floats(allow_nan=True), st.integers(), st.booleans(),
                    st.text(max_size=8), st.sampled_from(["gravity", "pressure", "walls", "wcsph", "box", "circle"]))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=12)
REGION = st.fixed_dictionaries({"type": st.sampled_from(["box", "circle", "ellipse"])},
                               optional={"min": VALUES, "max": VALUES, "centre": VALUES, "radius": VALUES,
                                         "velocity": VALUES, "velocity_gradient": VALUES})
SCENE = st.fixed_dictionaries(
    {"name": st.one_of(st.just("fuzzed"), SCALARS)},
    optional={"effects": st.one_of(st.lists(st.sampled_from(["gravity", "pressure", "viscosity", "walls",
                                                             "density_diffusion", "boundary_particles", "x"]),
                                            max_size=5), VALUES),
              "scheme": st.one_of(st.sampled_from(["reference", "wcsph"]), SCALARS),
              "params": st.dictionaries(st.sampled_from(["h", "dt", "rho0", "k", "mu", "g", "c0", "cfl",
                                                          "spacing_factor", "junk"]), VALUES, max_size=4),
              "run": st.dictionaries(st.sampled_from(["frames", "steps_per_frame", "steps", "time",
                                                       "energy_limit"]), VALUES, max_size=3),
              "fluid": st.one_of(st.lists(REGION, max_size=3), VALUES)})


@given(table=SCENE)
def test_any_scene_table_is_a_scene_or_one_scene_error(flag_table, table: dict) -> None:
    try:
        scene = parse_scene(table, flag_table)
        validate_geometry(scene)
    except SceneError as error:
        assert "\n" not in str(error) and str(error).startswith("<scene>: ")


TOKENS = st.sampled_from(["0", "-1", "1", "2", "0.5", "0.05", "1e308", "1e-308", "nan", "inf", "", "abc", "1,2",
                          "0.4,0.4,0.5,0.5", "0.5,0.5,0.1", "9223372036854775808", "1e39", "none", "all", "naive",
                          "binned", "wcsph", "reference", "gravity,walls", "--", "=", "out.npy"])


@given(flags=st.lists(st.tuples(st.sampled_from([
    "--scheme", "-s", "--dt", "-d", "-k", "-v", "-g", "--c0", "--alpha", "--delta", "--cfl", "--effects", "--mass",
    "-F", "-f", "--steps", "--time", "--warmup", "--energy-limit", "--box", "--circle", "--spacing-factor", "--out",
    "--frames", "--forces-out", "--variant", "--threads", "--sort-every", "--json", "--bogus"]), TOKENS),
    max_size=4))
def test_any_command_line_is_a_result_or_one_error_line(binaries, tmp_path: Path, flags: list) -> None:
    # --init-only keeps every run short; the outputs land in the test's own folder.
    argv = [str(binaries["float"]), *[part for flag, value in flags for part in (flag, value)], "--init-only"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=tmp_path, check=False)
    assert done.returncode in (0, 1, 3), (argv, done.returncode, done.stderr)
    if done.returncode == 1:
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("sph: error: ") and done.stdout == "", (argv, done.stderr)
    else:
        result = json.loads(done.stdout.strip().splitlines()[-1])
        assert result["status"] == ("ok" if done.returncode == 0 else result["status"]), argv
