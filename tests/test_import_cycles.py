"""No import cycles among the project's modules (issue 25): ``tamp_core`` and every shipped
plugin package, counting imports inside functions too (a lazy import hides a cycle from
Python, not from a reader). Imports under ``if TYPE_CHECKING:`` do not count: they never run."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tamp_core.graphs import cyclic_components

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = [ROOT / "tamp_core", *sorted(p for p in ROOT.glob("plugins/*/*/tamp_*") if p.is_dir())]


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in package.rglob("*.py"):
            parts = path.relative_to(package.parent).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _owner(name: str, modules: dict[str, Path]) -> str | None:
    """The project module that ``import name`` loads last (a package's submodule, or it)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imports(tree: ast.AST, type_checking: bool = False) -> list[str]:
    """Every absolute module an import statement names, skipping ``TYPE_CHECKING`` blocks
    unless ``type_checking``; ``from a import b`` names ``a`` and ``a.b`` (b may be a
    submodule)."""
    found: list[str] = []

    def visit(node: ast.AST) -> None:
        if (
            not type_checking
            and isinstance(node, ast.If)
            and "TYPE_CHECKING" in ast.unparse(node.test)
        ):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append(node.module)
            found.extend(f"{node.module}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph(type_checking: bool = False) -> dict[str, set[str]]:
    """Each project module's project imports; with ``type_checking``, those made for type
    checkers only too (no cycle, but a dependency all the same: the layers of a package count
    them, ``tests/plugins/grounders/optimization/test_layers.py``)."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        for imported in _imports(ast.parse(path.read_text(), str(path)), type_checking):
            target = _owner(imported, modules)
            if target is not None and target != name:
                graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles: strongly connected components of more than one module, sorted."""
    return sorted(sorted(c) for c in cyclic_components(graph))


def test_the_project_has_no_import_cycle():
    found = cycles(import_graph())
    assert found == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_every_package_is_scanned():
    names = {p.name for p in PACKAGES}
    assert {"tamp_core", "tamp_planner_smt", "tamp_grounder_opt", "tamp_sim_planar"} <= names


@pytest.mark.parametrize(
    "graph, expected",
    [
        ({"a": {"b"}, "b": {"a"}}, [["a", "b"]]),
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": set()}, []),
    ],
)
def test_the_cycle_finder_finds_cycles(graph, expected):
    assert cycles(graph) == expected


def test_a_lazy_import_counts_and_a_type_checking_one_does_not():
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    import tamp_core.loop\n"
        "def f():\n    from tamp_core.model import problem\n"
    )
    names = _imports(tree)
    assert "tamp_core.model.problem" in names and "tamp_core.loop" not in names
    assert "tamp_core.loop" in _imports(tree, type_checking=True)
