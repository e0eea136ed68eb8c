"""The layout's rules, read from the source with ``ast`` (nothing is imported to check them).

Packages by layer, imports only downward: each package imports only the packages
:data:`MAY_IMPORT` names (each package's ``__init__`` docstring says the same, and this test
holds the two to each other); no two modules import each other, directly or round a loop; each
third-party library with one job stays in the package that does it; no module is over 400 lines;
random streams are derived only in ``anc_cli/seeding.py``.

An edge is an import statement naming an ``anc_cli`` module (``from anc_cli.sim import game``
names ``anc_cli.sim.game``), wherever it stands: at the top, in a function, or under
``TYPE_CHECKING``. Python's implicit import of a module's parent package is not an edge.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "anc_cli"
LEAVES = ("config", "atomic", "numerics", "_numerics", "seeding", "builds")  # (_numerics: the
# compiled twin of numerics' products, built by setup.py)
MAY_IMPORT = {
    "leaves": set(),
    "sim": {"leaves"},
    "brain": {"leaves", "sim"},
    "evolve": {"leaves", "sim", "brain"},
    "store": {"leaves", "sim", "brain", "evolve"},
    "view": {"leaves", "sim"},
    "stages": {"leaves", "sim", "brain", "evolve", "store", "view"},
    "report": {"leaves", "brain", "store", "stages"},
    "envs": {"leaves", "sim", "store", "view", "stages"},
    "learn": {"leaves", "sim", "brain", "evolve", "store", "stages"},
    "web": {"leaves", "sim", "brain", "evolve", "store", "view", "stages", "learn"},
    "api": {"leaves", "sim", "brain", "evolve", "store", "stages", "report"},  # (a facade)
    "cli": {"leaves", "sim", "brain", "evolve", "store", "view", "stages", "report", "envs",
            "learn", "web"},
}
# the package's root registers the Gymnasium env (anc_cli.envs' __init__ imports no module of
# anc), so that gym.make("anc/CoconutDance-v0") works once anc_cli is imported
ROOT_MAY_IMPORT = {"anc_cli.envs"}
ONLY_IN = {"pymunk": "sim", "typer": "cli", "rich": "cli", "click": "cli", "h5py": "store",
           "matplotlib": "report", "PIL": "view", "distributed": "evolve", "dask": "evolve",
           "gymnasium": "envs", "cma": "evolve", "starlette": "web", "uvicorn": "web",
           "websockets": "web"}
MAX_LINES = 400


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def layer(module: str) -> str:
    """The layer of ``anc_cli.<package>...``: the leaves, a package, or (the package's own
    ``__init__`` and ``__main__``) the version and the entry point."""
    parts = module.split(".")
    if len(parts) == 1:
        return "leaves"
    if parts[1] == "__main__":
        return "cli"
    return "leaves" if parts[1] in LEAVES else parts[1]


def imports(path: Path) -> list[tuple[str, int]]:
    """Every module an import statement in ``path`` names, with its line."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.append((sub if sub in MODULES else node.module, node.lineno))
    return found


def anc_edges() -> dict[str, set[str]]:
    return {name: {target for target, _ in imports(path) if target.split(".")[0] == "anc_cli"}
            for name, path in MODULES.items()}


def test_the_layout_has_every_layer():
    assert {layer(m) for m in MODULES} == set(MAY_IMPORT)


def test_imports_only_go_down():
    upward = [f"{MODULES[name].relative_to(PACKAGE.parent)}:{line}: {layer(name)} imports "
              f"{target} ({layer(target)})"
              for name, path in MODULES.items() for target, line in imports(path)
              if target.split(".")[0] == "anc_cli"
              and layer(target) not in MAY_IMPORT[layer(name)] | {layer(name)}
              and not (name == "anc_cli" and target in ROOT_MAY_IMPORT)]
    assert upward == []


def test_leaves_import_no_other_module_of_anc():
    for name, targets in anc_edges().items():
        if layer(name) == "leaves" and name != "anc_cli":
            twin = ".".join([*name.split(".")[:-1], "_" + name.split(".")[-1]])
            assert targets <= {"anc_cli", twin}, name  # the version, its compiled twin at most


def test_no_import_cycle():
    edges, state, cycles = anc_edges(), {}, []

    def visit(node: str, path: list[str]) -> None:
        state[node] = "open"
        for target in sorted(edges.get(node, ())):
            if state.get(target) == "open":
                cycles.append(path[path.index(target):] + [target])
            elif target not in state:
                visit(target, path + [target])
        state[node] = "done"

    for module in sorted(edges):
        if module not in state:
            visit(module, [module])
    assert cycles == []


@pytest.mark.parametrize("library, package", sorted(ONLY_IN.items()))
def test_each_library_stays_in_its_package(library, package):
    outside = [f"{MODULES[name].relative_to(PACKAGE.parent)}:{line}"
               for name, path in MODULES.items() for target, line in imports(path)
               if target.split(".")[0] == library and layer(name) != package]
    assert outside == []


def test_no_module_is_over_the_limit():
    long = {name: n for name, path in MODULES.items()
            if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_each_package_says_what_it_holds_and_may_import():
    for package in (p for p in MAY_IMPORT if p != "leaves"):
        source = PACKAGE / package / "__init__.py"  # (a package, or a module: the facade)
        source = source if source.exists() else PACKAGE / f"{package}.py"
        doc = ast.get_docstring(ast.parse(source.read_text()))
        assert doc and "May import:" in doc, package
        said = doc.split("May import:", 1)[1].split("\n\n")[0]
        named = set(re.findall(r"anc_cli\.(\w+)", said)) - set(LEAVES)
        expected = MAY_IMPORT[package] - {"leaves"}
        if package == "cli":
            assert "any package" in said
        else:
            assert named == expected, (package, named)
            assert ("the leaves" in said) == ("leaves" in MAY_IMPORT[package])


def test_random_streams_are_derived_only_in_seeding():
    makers = {"default_rng", "SeedSequence", "RandomState", "seed"}
    found = []
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in makers \
                    and name != "anc_cli.seeding" and "random" in ast.unparse(node.value):
                found.append(f"{name}:{node.lineno}: {ast.unparse(node)}")
    assert found == []


def test_reading_artefacts_and_reporting_need_no_physics():
    """The report and the artefact readers import no pymunk: a report is read, not simulated."""
    code = ("import sys, anc_cli.store, anc_cli.report.findings, anc_cli.view.scene; "
            "print('pymunk' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=PACKAGE.parent)
    assert out.stdout.strip() == "False"
