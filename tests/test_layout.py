"""The shape of the code and the docs: harness imports point one way
(analysis never imports measurement), the import graph has no cycle, every
relative link in README.md and docs/ resolves, and every "FILE section N"
citation in the code names a file that exists and has that section."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from harness.build import REPO_ROOT

# The harness's families are its packages: the foundation is harness/'s own modules (driver,
# flags, registry, scene, particles, files, study, ...), then harness/analysis/ (fit, stats,
# compare, the accuracy metrics, the roofline model, the summaries), harness/report/ (the report
# and its plots) and harness/studies/ (one module per study kind, and what they share); the entry
# points (cli, __main__, and kinds: the one list of study kinds, joining each runner to its
# summary) sit on top. A new module's folder is its family.
PACKAGES = ("analysis", "report", "studies")
ENTRY = {"cli", "kinds", "__main__", "__init__"}
# What each family may import (besides itself).
ALLOWED = {
    "foundation": {"foundation"},
    "analysis": {"foundation", "analysis"},
    "report": {"foundation", "analysis", "report"},
    "studies": {"foundation", "analysis", "studies"},
    "entry": {"foundation", "analysis", "report", "studies", "entry"},
}


def harness_imports() -> dict[str, set[str]]:
    """module -> the harness modules it imports, as dotted names below harness ("studies.sweep",
    "flags"), from the source, not by importing it."""
    graph = {}
    for path in sorted((REPO_ROOT / "harness").rglob("*.py")):
        module = ".".join(path.relative_to(REPO_ROOT / "harness").with_suffix("").parts)
        imported = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "harness":
                below = node.module.partition(".")[2]
                imported |= {below} if below else {a.name for a in node.names}
            elif isinstance(node, ast.Import):
                imported |= {a.name.partition(".")[2] for a in node.names if a.name.startswith("harness.")}
        graph[module] = imported - {module}
    return graph


def family_of(module: str) -> str:
    """The family a module's folder gives it: its package, or the foundation (harness/'s own
    modules), or the entry points."""
    head = module.partition(".")[0]
    if head in PACKAGES:
        return head
    return "entry" if module in ENTRY else "foundation"


def test_imports_point_one_way() -> None:
    graph = harness_imports()
    assert {"driver", "flags", "scene", "studies.sweep", "analysis.fit", "report.document"} <= set(graph)
    for module, imported in graph.items():
        family = family_of(module)
        upward = sorted(name for name in imported if family_of(name) not in ALLOWED[family])
        assert not upward, f"{family} module {module} imports {upward}"
    assert not any(family_of(name) == "studies" for module, imported in graph.items()
                   if family_of(module) in ("analysis", "report") for name in imported), "analysis imports studies"


def test_every_module_lives_in_a_family_folder() -> None:
    """harness/ holds the foundation and the entry points only; everything else is in a package."""
    top = {path.stem for path in (REPO_ROOT / "harness").glob("*.py")}
    assert top == {"__init__", "__main__", "cli", "kinds", "build", "driver", "errors", "files", "flags", "options",
                   "particles", "provenance", "registry", "scene", "schedule", "study", "tolerances"}, sorted(top)
    for package in PACKAGES:
        assert (REPO_ROOT / "harness" / package / "__init__.py").is_file(), package


def test_import_graph_has_no_cycle() -> None:
    graph = harness_imports()
    done: set[str] = set()

    def visit(module: str, path: tuple[str, ...]) -> None:
        assert module not in path, f"import cycle: {' -> '.join(path + (module,))}"
        if module in done:
            return
        for other in sorted(graph.get(module, ())):
            visit(other, path + (module,))
        done.add(module)

    for module in graph:
        visit(module, ())


DOCS = [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def anchors(path: Path) -> set[str]:
    """GitHub's heading anchors of a Markdown file."""
    found = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            found.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return found


@pytest.mark.parametrize("document", DOCS, ids=lambda path: str(path.relative_to(REPO_ROOT)))
def test_relative_links_resolve(document: Path) -> None:
    text = re.sub(r"```.*?```", "", document.read_text(encoding="utf-8"), flags=re.S)
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue
        file_part, _, anchor = target.partition("#")
        linked = (document.parent / file_part).resolve() if file_part else document
        assert linked.exists(), f"{document.name}: link to {target}: no such file"
        if anchor and linked.suffix == ".md":
            assert anchor in anchors(linked), f"{document.name}: link to {target}: no such heading"


def test_readme_is_short_and_starts_with_the_two_commands() -> None:
    text = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    first_block = text[text.index("```"):].split("```")[1]
    assert "make sweep" in first_block and "make test" in first_block


CITATION = re.compile(r"([\w./-]+\.md) section (\d+[a-z]?)")


def test_section_citations_point_at_sections_that_exist() -> None:
    sources = [path for folder in ("harness", "variants", "tests", "tools")
               for path in (REPO_ROOT / folder).rglob("*") if path.suffix in (".py", ".c", ".h", ".cc", ".sh")]
    cited = 0
    for source in sources:
        for name, section in CITATION.findall(source.read_text(encoding="utf-8")):
            target = REPO_ROOT / name
            assert target.exists(), f"{source.relative_to(REPO_ROOT)} cites {name}, which does not exist"
            headings = [line for line in target.read_text(encoding="utf-8").splitlines() if line.startswith("## ")]
            assert any(line.startswith(f"## {section}.") for line in headings), \
                f"{source.relative_to(REPO_ROOT)} cites {name} section {section}, which it does not have"
            cited += 1
    assert cited > 0


def _name_uses(names: tuple[str, ...], text: str, keyed: tuple[str, ...]) -> list[str]:
    """Comparisons with a name (== "x", "x" !=, in ("x", ...), .startswith("x"), strcmp(.., "x"))
    and, for the names in `keyed`, dictionaries keyed by them ("x": ...)."""
    found = []
    for name in names:
        quoted = rf"""["']{re.escape(name)}["']"""
        patterns = [rf"(==|!=)\s*{quoted}", rf"{quoted}\s*(==|!=)", rf"\bin\s*[\(\[{{]\s*{quoted}",
                    rf"startswith\(\s*{quoted}", rf'strcmp\([^)]*"{re.escape(name)}"']
        if name in keyed:
            patterns.append(rf"[\{{,]\s*{quoted}\s*:")
        for pattern in patterns:
            found += [match.group(0) for match in re.finditer(pattern, text)]
    return found


def test_no_variant_or_scheme_name_is_compared_outside_the_tests(registry, flag_table) -> None:
    """Traits, not names: nothing in harness/ or variants/driver/ asks "is this naive?" or "is
    this wcsph?" (it asks the registry's or the scheme row's traits), and no harness table is
    keyed by a variant's name (a variant's numbers come from the driver)."""
    schemes = tuple(scheme.name for scheme in flag_table.schemes)
    names = registry.names + schemes
    sources = sorted((REPO_ROOT / "harness").rglob("*.py")) + sorted((REPO_ROOT / "variants/driver").glob("*.[ch]"))
    offenders = {str(path.relative_to(REPO_ROOT)): uses for path in sources
                 if (uses := _name_uses(names, path.read_text(encoding="utf-8"), registry.names))}
    assert not offenders, offenders
    # The check can fail: it finds the comparisons it is there to find.
    probe = 'if variant == "naive" or scheme != "wcsph": pass\nLAYOUTS = {"gather": 1}'
    assert sorted(_name_uses(names, probe, registry.names)) == sorted(['== "naive"', '!= "wcsph"', '{"gather":'])


def test_the_readme_is_short_and_its_numbers_generated() -> None:
    """README.md is at most 120 lines of at most 200 characters: the two commands first, the rest
    a map; its figures are the generated accuracy block (tests/test_readme_figures.py) and plots,
    not a typed log."""
    lines = (REPO_ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 120, len(lines)
    long = [number for number, line in enumerate(lines, 1) if len(line) > 200]
    assert not long, f"README.md lines over 200 characters: {long}"
    assert any("make sweep" in line for line in lines[:25]) and any("make test" in line for line in lines[:25])


def test_a_sweep_s_config_walks_a_short_way(binaries, tmp_path: Path) -> None:
    """tools/config_walk.py follows an n sweep's config through the harness: at most 30 functions
    hold its data (stays), none is called from a layer below its caller's (climbs), and the
    stays ask other modules at most 15 questions (returns) (issue 19's measure)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("config_walk", REPO_ROOT / "tools" / "config_walk.py")
    assert spec is not None and spec.loader is not None
    walk_module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(walk_module)
    from harness.studies.sweep import SweepConfig

    config = SweepConfig(binary=binaries["float"], results_dir=tmp_path, hs=(0.05, 0.035), variants=("binned",),
                         repetitions=1, steps=3, warmup=0)
    result = walk_module.walk(config)
    assert "harness.studies.sweep.run_n_sweep" in result["stays"] and "harness.scene.load_scene" not in result["stays"]
    assert len(result["stays"]) <= 30 and not result["climbs"] and len(result["returns"]) <= 15, result


def test_the_cli_starts_without_matplotlib_or_scipy() -> None:
    """Every command, and every test that runs one (hundreds of processes in make test), pays for
    what harness.cli imports: matplotlib and scipy (more than two seconds of a command's three
    here) load in the functions that draw or test, not at start-up."""
    probe = ("import sys, harness.cli; "
             "print(' '.join(sorted({m.split('.')[0] for m in sys.modules} & {'matplotlib', 'scipy'})))")
    done = subprocess.run([sys.executable, "-c", probe], cwd=REPO_ROOT, capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "", done.stdout


def scheme_rows() -> list[tuple[str, str]]:
    """(NAME, name) of each row of SPH_SCHEMES in variants/schemes/schemes.h."""
    text = (REPO_ROOT / "variants/schemes/schemes.h").read_text(encoding="utf-8")
    body = re.search(r"#define SPH_SCHEMES\(X, \.\.\.\)((?:[^\n]*\\\n)*[^\n]*)", text).group(1)
    return re.findall(r"X\((\w+), (\w+), __VA_ARGS__\)", body)


def scheme_fields(upper: str, name: str) -> set[str]:
    """The record and pair fields a scheme's fields.h declares."""
    text = (REPO_ROOT / f"variants/schemes/{name}/fields.h").read_text(encoding="utf-8")
    record = re.search(rf"#define SPH_{upper}_RECORD\b((?:[^\n]*\\\n)*[^\n]*)", text).group(1)
    pair = re.search(rf"#define SPH_{upper}_PAIR_FIELDS\(X, \.\.\.\)([^\n]*)", text).group(1)
    return set(re.findall(r"real \*?(\w+);", record)) | set(re.findall(r"X\((\w+),", pair))


def test_every_scheme_is_a_folder_and_a_row(flag_table) -> None:
    """docs/adding-a-scheme.md's list holds: every row of SPH_SCHEMES has its folder with its
    fields.h, pair.h and <name>.c, its fields.h included by schemes.h, its pair.h by pairs.h,
    and the driver lists exactly those schemes."""
    rows = scheme_rows()
    assert [name for _, name in rows] == [scheme.name for scheme in flag_table.schemes]
    schemes_h = (REPO_ROOT / "variants/schemes/schemes.h").read_text(encoding="utf-8")
    pairs_h = (REPO_ROOT / "variants/schemes/pairs.h").read_text(encoding="utf-8")
    for upper, name in rows:
        folder = REPO_ROOT / "variants/schemes" / name
        assert {path.name for path in folder.iterdir()} >= {"fields.h", "pair.h", f"{name}.c"}, name
        assert f'#include "{name}/fields.h"' in schemes_h, name
        assert f'#include "{name}/pair.h"' in pairs_h, name
        assert f"const sph_scheme_row sph_scheme_{name} =" in (folder / f"{name}.c").read_text(encoding="utf-8")
        assert upper == name.upper()


def test_no_variant_names_a_scheme_or_its_fields() -> None:
    """A variant's file asks the generated helpers (core/kernel.h, core/pair_cache.h): it names no
    scheme's bit, index or trait and no field of a scheme's own."""
    rows = scheme_rows()
    words = {word for upper, name in rows for word in
             (f"SPH_TERMS_{upper}", f"SPH_SCHEME_{upper}", f"SPH_{upper}_", *scheme_fields(upper, name))}
    words |= {"tait"}
    assert "pressure_term" in words  # the parse finds wcsph's field
    sources = sorted((REPO_ROOT / "variants").glob("*.[ch]"))
    offenders = {path.name: sorted(word for word in words if re.search(rf"\b{re.escape(word)}", text))
                 for path in sources if (text := path.read_text(encoding="utf-8"))}
    assert not {name: found for name, found in offenders.items() if found}
