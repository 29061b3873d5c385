"""The pair loops the registry calls vector code stay vector code: no timing, the object code.

For every variant whose row says `vector_pairs`, each scheme and each subset of the scheme's
term effects (the effects that change a pair term, from the driver's scheme table) is one
compiled case, SPH_PAIR_TERM_FUNCTIONS's `<variant>_accel_terms__<scheme>[__<effect>...]`
(variants/core/effects.h). In the optimised object of each precision, each case must be a
function of its own, and, where its pair terms compute a square root (the scheme's flop model
says which), the innermost loop holding its packed square root must do its floating-point
arithmetic packed. A case compiled inside one function with all the others once had its loop
invariants reloaded from the stack at every candidate, and gather's wcsph step took twice as
long on an AVX2 machine with nothing in the project noticing (issue 37, docs/testing.md).
"""

from __future__ import annotations

import itertools
import platform
import re
import subprocess
from pathlib import Path

import pytest

from disassembly import disassemble, functions_of, loops_of
from harness.build import REPO_ROOT
from harness.driver import Driver
from harness.flags import Scheme

PACKED_SQRT = re.compile(r"^v?sqrtp[sd]\b")
PACKED_ARITHMETIC = re.compile(r"^v?(f[n]?m(add|sub)\w*|mul|add|sub|div|sqrt|max|min)p[sd]\b")
SCALAR_ARITHMETIC = re.compile(r"^v?(f[n]?m(add|sub)\w*|mul|add|sub|div|sqrt|max|min)s[sd]\b")
PRECISIONS = ("float", "double")


def case_symbol(variant: str, scheme: str, effects: tuple[str, ...]) -> str:
    return f"{variant}_accel_terms__{scheme}" + "".join(f"__{effect}" for effect in effects)


def term_subsets(scheme: Scheme) -> list[tuple[str, ...]]:
    """Every subset of the scheme's term effects: one compiled case each."""
    switches = sorted({effect for term in scheme.pair_flops for effect in term.when})
    return [on for size in range(len(switches) + 1) for on in itertools.combinations(switches, size)]


def accel_square_roots(scheme: Scheme, on: tuple[str, ...]) -> float:
    """Square roots per pair of the acceleration's terms with these effects on (the flop model)."""
    return sum(term.sqrts for term in scheme.pair_flops
               if term.pass_name == "accel" and (not term.when or set(term.when) & set(on)))


def _cases(functions: dict[str, list[tuple[int, str]]], variant: str) -> dict[tuple[str, frozenset[str]], str]:
    """{(scheme, effects): symbol} of the variant's case functions (a clone's .isra/.constprop
    suffix dropped)."""
    found = {}
    for symbol in functions:
        if ".cold" in symbol:  # a function's rarely run part, split off: not the case itself
            continue
        parts = symbol.split(".")[0].split("__")
        if parts[0] == f"{variant}_accel_terms" and len(parts) >= 2:
            found[(parts[1], frozenset(parts[2:]))] = symbol
    return found


def vector_code_failures(obj: Path, variant: str, schemes: dict[str, Scheme]) -> list[str]:
    """One line per case of `variant` in the object `obj` that is not its own function or whose
    pair loop is not vector code."""
    functions = functions_of(disassemble(obj))
    cases = _cases(functions, variant)
    failures = []
    for name, scheme in schemes.items():
        for on in term_subsets(scheme):
            label = f"{obj.relative_to(REPO_ROOT) if obj.is_relative_to(REPO_ROOT) else obj}: {variant} {name} " \
                    f"{'+'.join(on) or '(no term effect)'}"
            symbol = cases.get((name, frozenset(on)))
            if symbol is None:
                failures.append(f"{label}: no function {case_symbol(variant, name, on)}: the case is not compiled "
                                "on its own, so its pair loop shares one function, and its registers, with every "
                                "other case")
                continue
            if accel_square_roots(scheme, on) == 0:
                continue  # no pair term on: the driver runs no pair loop for it
            holding = [loop for loop in loops_of(functions[symbol]) if any(PACKED_SQRT.match(t) for t in loop)]
            if not holding:
                failures.append(f"{label}: no loop of {symbol} holds a packed square root: its pair loop is "
                                "scalar code")
                continue
            inner = min(holding, key=len)
            packed = sum(bool(PACKED_ARITHMETIC.match(t)) for t in inner)
            scalar = sum(bool(SCALAR_ARITHMETIC.match(t)) for t in inner)
            if packed <= scalar:
                failures.append(f"{label}: the loop of its packed square root does {packed} packed and {scalar} "
                                f"scalar floating-point operations in {symbol}: mostly scalar code")
    return failures


@pytest.fixture(scope="module")
def objects() -> dict[str, Path]:
    """The optimised objects of every precision, built here whatever drivers the session runs
    (make sanitize's included)."""
    if platform.machine() != "x86_64":
        pytest.skip(f"the checks read x86-64 packed instructions (vsqrtps, vmulpd, ...); this machine is "
                    f"{platform.machine()}")
    return {precision: REPO_ROOT / "build" / precision for precision in PRECISIONS}


def _built(obj: Path) -> Path:
    made = subprocess.run(["make", "-s", str(obj.relative_to(REPO_ROOT))], cwd=REPO_ROOT, capture_output=True,
                          text=True)
    assert made.returncode == 0, made.stderr
    return obj


def test_the_registry_names_vector_variants(drivers: dict[str, Driver]) -> None:
    """The trait is the driver's, in both builds, and the variant bin/sph runs by default has it
    (a variant that lost it would drop out of the check below unnoticed)."""
    registry = drivers["float"].registry
    assert registry.recommended.name in registry.vectorised()
    assert registry.vectorised() == drivers["double"].registry.vectorised()


@pytest.mark.parametrize("precision", PRECISIONS)
def test_every_case_of_a_vector_variant_is_vector_code(drivers: dict[str, Driver], objects: dict[str, Path],
                                                       precision: str) -> None:
    driver = drivers[precision]
    schemes = {scheme.name: scheme for scheme in driver.flags.schemes}
    failures = []
    for variant in driver.registry.vectorised():
        failures += vector_code_failures(_built(objects[precision] / f"{variant}.o"), variant, schemes)
    assert not failures, "\n".join(failures)


def test_the_check_fails_on_one_function_for_every_case(drivers: dict[str, Driver], objects: dict[str, Path],
                                                        tmp_path: Path) -> None:
    """A variant whose cases are compiled into one function (the dispatch's switch inlined, as
    before SPH_PAIR_TERM_FUNCTIONS) fails the check, one line per case; so does one whose
    square roots are scalar, and one whose loop around its packed square root is mostly
    scalar arithmetic (written in assembly, so no compiler decides it)."""
    driver = drivers["float"]
    schemes = {scheme.name: scheme for scheme in driver.flags.schemes}
    source = tmp_path / "inlined.c"
    source.write_text(
        "#include <math.h>\n"
        "void inlined_accel(int scheme, float *x, const float *y, int n) {\n"
        "    for (int i = 0; i < n; ++i) x[i] = scheme ? sqrtf(y[i]) : sqrtf(y[i]) * 2;\n"
        "}\n"
        "__attribute__((noinline)) void scalar_accel_terms__wcsph(float *x, const float *y, int n) {\n"
        "    for (int i = 1; i < n; ++i) x[i] = sqrtf(x[i - 1] + y[i]);\n"
        "}\n", encoding="utf-8")
    obj = tmp_path / "inlined.o"
    subprocess.run(["gcc", "-O3", "-march=native", "-fno-math-errno", "-c", str(source), "-o", str(obj)], check=True)
    cases = sum(len(term_subsets(scheme)) for scheme in schemes.values())
    assert len(vector_code_failures(obj, "inlined", schemes)) == cases
    scalar = vector_code_failures(obj, "scalar", schemes)
    assert any("wcsph (no term effect): no loop of scalar_accel_terms__wcsph holds a packed square root" in line
               for line in scalar), scalar
    mixed = tmp_path / "mixed.s"
    mixed.write_text("\t.text\n\t.globl mixed_accel_terms__wcsph\n\t.type mixed_accel_terms__wcsph, @function\n"
                     "mixed_accel_terms__wcsph:\n.Lloop:\n\tvsqrtps %xmm0, %xmm0\n\tvmulss %xmm1, %xmm1, %xmm1\n"
                     "\tvaddss %xmm1, %xmm2, %xmm2\n\tdec %edi\n\tjnz .Lloop\n\tret\n", encoding="utf-8")
    subprocess.run(["gcc", "-c", str(mixed), "-o", str(tmp_path / "mixed.o")], check=True)
    found = vector_code_failures(tmp_path / "mixed.o", "mixed", schemes)
    assert any("wcsph (no term effect): the loop of its packed square root does 1 packed and 2 scalar" in line
               for line in found), found

