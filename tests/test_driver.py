"""The driver's interface: the default run, --help, --list-variants, the JSON line."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from harness.build import REPO_ROOT

REQUIRED_KEYS = {
    "variant", "precision", "n", "steps", "threads", "dt", "h", "effects", "seconds",
    "ns_per_particle_step", "kinetic_energy", "potential_energy", "momentum", "centre_of_mass",
    "max_abs_density_deviation", "coincident_pairs", "status", "failed_step", "failed_particle",
    "mass", "time", "build", "warmup_steps", "phases",
}


def test_no_arguments_runs_the_reference_dam_break(sph) -> None:
    run = sph()
    assert run.returncode == 0, run.stderr
    assert len(run.stdout.splitlines()) == 1
    result = run.result
    assert REQUIRED_KEYS <= set(result)
    recommended = [row["name"] for row in json.loads(sph("--list-variants", "--json").stdout)["variants"]
                   if row["recommended"]]
    assert [result["variant"]] == recommended and result["precision"] == "float"
    assert result["steps"] == 400 * 100 and result["n"] == 13 * 13
    assert result["h"] == 0.05 and result["dt"] == 1e-4
    assert result["effects"] == ["gravity", "pressure", "viscosity", "walls"]
    assert result["status"] == "ok" and result["failed_step"] is None
    assert result["seconds"] > 0
    assert abs(result["ns_per_particle_step"] - 1e9 * result["seconds"] / (result["n"] * result["steps"])) < 1e-6
    assert abs(result["time"] - 4.0) < 1e-9


def test_double_build_reports_double(sph) -> None:
    run = sph("--steps", "3", precision="double")
    assert run.returncode == 0 and run.result["precision"] == "double"


def test_help_documents_every_flag(sph) -> None:
    """Every flag of the table has a line in --help with its forms and its default."""
    run = sph("--help")
    assert run.returncode == 0
    flags = json.loads(sph("--list-flags").stdout)["flags"]
    assert len(flags) > 20
    for flag in flags:
        line = next(line for line in run.stdout.splitlines() if re.search(rf"(^|\s){re.escape(flag['name'])}(\s|$)", line))
        if flag["short"]:
            assert line.split()[0] == flag["short"] + ",", line
        # Each scheme's own default after the core's, in the driver's order of the schemes.
        schemes = "; ".join(f"{scheme} {own['value']}" + (" unless " + " or ".join(own["unless"]) if own["unless"] else "")
                            for scheme, own in (flag["scheme_defaults"] or {}).items())
        if flag["default"] is not None:
            expected = f"({flag['default']}; {schemes})" if schemes else f"({flag['default']})"
            assert line.rstrip().endswith(expected), line
        elif schemes:
            assert line.rstrip().endswith(f"({schemes})"), line


def registry_def_names() -> list[str]:
    """Variant names as variants/registry.def lists them (what the driver is built from)."""
    text = (REPO_ROOT / "variants/registry.def").read_text()
    return [line.split("(")[1].split(")")[0] for line in text.splitlines() if line.startswith("SPH_VARIANT(")]


def test_list_variants_matches_the_registry(sph) -> None:
    run = sph("--list-variants", "--json")
    assert run.returncode == 0
    rows = json.loads(run.stdout)["variants"]
    assert [row["name"] for row in rows] == registry_def_names()
    assert all(len(row["description"]) > 10 for row in rows)
    assert sum(row["oracle"] for row in rows) == 1 and sum(row["setup"] for row in rows) == 1
    assert all(row["pair_visits"] in (1, 2) and row["cost_exponent"] in (1, 2) for row in rows)
    table = sph("--list-variants")
    assert table.returncode == 0
    assert [line.split()[0] for line in table.stdout.splitlines()[1:]] == registry_def_names()


def test_list_flags_is_the_table_the_parser_reads(sph) -> None:
    """Every flag of --list-flags is accepted with its default, long and short alike, and a
    value given to a flag lands where the JSON line reports it."""
    table = json.loads(sph("--list-flags").stdout)
    assert table["effects"] == ["gravity", "pressure", "viscosity", "walls", "density_diffusion",
                                "boundary_particles", "laminar_viscosity", "generalized_walls",
                                "pressure_evolution", "pressure_damping", "transport_velocity", "average_pressure",
                                "artificial_stress"]
    assert table["schemes"]["reference"]["effects"] == ["gravity", "pressure", "viscosity", "walls"]
    assert "walls" not in table["schemes"]["wcsph"]["all"]
    names = [flag["name"] for flag in table["flags"]] + [flag["short"] for flag in table["flags"] if flag["short"]]
    assert len(names) == len(set(names))
    for flag in table["flags"]:
        if flag["default"] is None or flag["kind"] == "switch":
            continue
        for name in filter(None, (flag["name"], flag["short"])):
            run = sph(name, flag["default"], "--steps", "1", "--box", "0.1,0.1,0.3,0.3")
            assert run.returncode == 0, (name, run.stderr)
    # Each scheme's own defaults are accepted by their flags, on a small box (the run length
    # the scheme's own, --time 1 under wcsph).
    for flag in table["flags"]:
        for scheme, own in (flag["scheme_defaults"] or {}).items():
            assert set(own["unless"]) <= {other["name"] for other in table["flags"]}, flag["name"]
            run = sph(flag["name"], own["value"], "--scheme", scheme, "--box", "0.1,0.1,0.3,0.3", "--h", "0.1")
            assert run.returncode == 0, (flag["name"], run.stderr)
    # Values away from the defaults, each read back from the JSON line (the keys are the long names).
    values = {"--h": "0.04", "--dt": "5e-05", "--rho0": "990", "--k": "900", "--mu": "0.2", "--g": "9.5",
              "--mass": "1.25", "--threads": "2", "--warmup": "3", "--variant": "binned"}
    args = [item for pair in values.items() for item in pair]
    result = sph(*args, "--frame-count", "2", "--steps-per-frame", "3", "--effects", "gravity,walls").result
    for name, text in values.items():
        key = {"--warmup": "warmup_steps"}.get(name, name[2:])
        assert str(result[key]) == text or float(result[key]) == float(text), (name, result[key])
    assert result["steps"] == 6 and result["effects"] == ["gravity", "walls"]


def test_driver_docs_list_every_flag(sph) -> None:
    """docs/driver.md's flag table names exactly the flags of the driver's table."""
    flags = json.loads(sph("--list-flags").stdout)["flags"]
    text = (REPO_ROOT / "docs/driver.md").read_text()
    section = text[text.index("## Flags"):text.index("### `--list-flags`")]
    documented = set(re.findall(r"`(--?[A-Za-z][-a-z0-9]*)", section))
    listed = {flag["name"] for flag in flags} | {flag["short"] for flag in flags if flag["short"]}
    assert documented == listed


def test_driver_docs_list_every_flag_kind(sph) -> None:
    """docs/driver.md's `--list-flags` section names exactly the value kinds the table uses."""
    flags = json.loads(sph("--list-flags").stdout)["flags"]
    text = (REPO_ROOT / "docs/driver.md").read_text()
    section = text[text.index("### `--list-flags`"):]
    sentence = section[section.index("`kind` ("):section.index("`metavar`")]
    assert set(re.findall(r"`([a-z_]+)`", sentence)) - {"kind"} == {flag["kind"] for flag in flags}


def test_threads_and_mass_flags_are_reported(sph) -> None:
    run = sph("--steps", "2", "--threads", "2", "--mass", "1.5")
    assert run.returncode == 0, run.stderr
    assert run.result["threads"] == 2 and run.result["mass"] == 1.5


def test_flag_equals_form(sph) -> None:
    run = sph("--steps=7", "--effects=gravity")
    assert run.returncode == 0, run.stderr
    assert run.result["steps"] == 7 and run.result["effects"] == ["gravity"]


def test_mass_normalisation_targets_rho0(sph, tmp_path: Path) -> None:
    """m = rho0 sum(rho) / sum(rho^2), with rho the densities at m = 1."""
    unit = tmp_path / "unit.npy"
    assert sph("--init-only", "--mass", "1", "--out", unit).returncode == 0
    rho = np.load(unit)["rho"].astype(float)
    run = sph("--init-only")
    assert run.returncode == 0, run.stderr
    assert run.result["steps"] == 0
    assert run.result["mass"] == pytest.approx(1000 * rho.sum() / (rho**2).sum(), rel=1e-6)
    assert run.result["pair_candidates"] == 0 and run.result["pair_interactions"] == 0


def test_warmup_steps_are_run_but_not_timed(sph) -> None:
    run = sph("--steps", "30", "--warmup", "10", "--box", "0.1,0.1,0.3,0.3")
    assert run.returncode == 0, run.stderr
    result = run.result
    assert result["steps"] == 30 and result["warmup_steps"] == 10
    assert abs(result["time"] - 40 * 1e-4) < 1e-12
    assert result["ns_per_particle_step"] == pytest.approx(1e9 * result["seconds"] / (result["n"] * 30))


def test_phases_add_up_to_the_timed_seconds(sph) -> None:
    run = sph("--steps", "50", "-s", "0.02", "--variant", "sorted")
    assert run.returncode == 0, run.stderr
    phases = run.result["phases"]
    assert set(phases) == {"prepare", "density", "accel", "integrate"}
    assert all(value >= 0 for value in phases.values())
    assert phases["density"] > 0 and phases["accel"] > 0 and phases["prepare"] > 0
    assert sum(phases.values()) == pytest.approx(run.result["seconds"], rel=1e-9)
