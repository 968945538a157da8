"""The optimization grounder in layers (issue 25, 1): a module imports from its own layer and
from the layers below it that its layer's docstring names, never from a layer above.

Top down: the grounder (the package's own modules: the plugin hook, ``grounder``, ``compare``),
the tools, the search, and at the bottom the formulation and the back ends, which import
nothing of each other. Imports inside functions count, and so do those for type checkers only
(``import_graph(type_checking=True)``): a type-only import of a layer above is a dependency all
the same. The grounder's options are grouped by the layer that reads them, and say (as
docs/grounders.md does) which a user sets and which are research knobs.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

from tests.test_import_cycles import _imports, _modules, import_graph

ROOT = Path(__file__).resolve().parents[4]
PACKAGE = "tamp_grounder_opt"
ORDER = ("grounder", "tools", "search", "formulation", "backends")
"""The layers, top down."""
MAY_IMPORT: dict[str, frozenset[str]] = {
    "grounder": frozenset({"tools", "search", "formulation", "backends"}),
    "tools": frozenset({"backends"}),
    "search": frozenset({"formulation", "backends"}),
    "formulation": frozenset(),
    "backends": frozenset(),
}
"""Besides its own, the layers each layer may import."""
TOP = frozenset({PACKAGE, f"{PACKAGE}.grounder", f"{PACKAGE}.compare"})
"""The modules of the top layer: the plugin hook, the Grounder classes, the documented name of
the comparison tool. Any other module lives in a layer's package."""
THROUGH_INTERFACE = frozenset({"grounder", "search"})
"""Layers that use the back ends through ``tamp_grounder_opt.backends`` (their interface)
only, never one of its modules (the tools may: they drive each solver's own API)."""
NAMES = {
    "tools": "tools",
    "search": "search",
    "formulation": "formulation",
    "backends": "back ends",
}
"""How a layer's docstring names another."""


def layer(module: str) -> str | None:
    """The layer of one of the package's modules (None: a module outside every layer)."""
    if module in TOP:
        return "grounder"
    parts = module.split(".")
    if len(parts) >= 2 and parts[1] in ORDER[1:]:
        return parts[1]
    return None


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Every import of ``graph`` between the package's modules that its layers forbid."""
    found = []
    for module, imported in sorted(graph.items()):
        if module.split(".")[0] != PACKAGE:
            continue
        mine = layer(module)
        for target in sorted(t for t in imported if t.split(".")[0] == PACKAGE):
            theirs = layer(target)
            if theirs == mine:
                continue
            allowed = MAY_IMPORT[mine] if mine is not None else frozenset()
            if theirs not in allowed:
                above = (
                    theirs in ORDER and mine in ORDER and ORDER.index(theirs) < ORDER.index(mine)
                )
                why = "a layer above" if above else "a layer it may not import"
                found.append(f"{module} ({mine}) imports {target} ({theirs}): {why}")
            elif (
                theirs == "backends"
                and mine in THROUGH_INTERFACE
                and target != f"{PACKAGE}.backends"
            ):
                found.append(
                    f"{module} ({mine}) imports {target}: the back ends only through "
                    f"{PACKAGE}.backends, their interface"
                )
    return found


def _graph() -> dict[str, set[str]]:
    return {
        m: targets
        for m, targets in import_graph(type_checking=True).items()
        if m.split(".")[0] == PACKAGE
    }


SOLVERS = ("highspy", "pyscipopt", "ortools", "gurobipy")
"""The solvers' own libraries: only the back ends (and the tools, which drive each solver's
API) import them."""


def solver_imports(module: str, tree: ast.AST) -> list[str]:
    """The solver libraries that ``module`` imports although its layer reaches the solvers
    through the back ends' interface only."""
    if layer(module) not in THROUGH_INTERFACE | {"formulation"}:
        return []
    return sorted({n for n in _imports(tree, True) if n.split(".")[0] in SOLVERS})


def test_only_the_back_ends_import_a_solver() -> None:
    """The grounder, the search and the formulation never call HiGHS, SCIP, CP-SAT or Gurobi
    themselves: a program given as arrays or as points goes through a back end too."""
    found = {
        m: solver_imports(m, ast.parse(path.read_text()))
        for m, path in _modules().items()
        if m.split(".")[0] == PACKAGE
    }
    assert {m: names for m, names in found.items() if names} == {}


def test_a_solver_imported_by_the_search_is_found() -> None:
    tree = ast.parse("def f():\n    import pyscipopt\n    from highspy import Highs\n")
    assert solver_imports(f"{PACKAGE}.search.points", tree) == [
        "highspy",
        "highspy.Highs",
        "pyscipopt",
    ]
    assert solver_imports(f"{PACKAGE}.backends.scip", tree) == []


def test_the_layers_are_a_strict_order() -> None:
    """Each layer may import only layers below it: the order has no cycle."""
    for i, name in enumerate(ORDER):
        assert MAY_IMPORT[name] <= set(ORDER[i + 1 :]), name


def test_every_module_of_the_grounder_is_in_a_layer() -> None:
    graph = _graph()
    assert f"{PACKAGE}.grounder" in graph, "the package was not scanned"
    assert [m for m in graph if layer(m) is None] == []
    assert {layer(m) for m in graph} == set(ORDER)


def test_no_module_imports_a_layer_above_it() -> None:
    found = violations(_graph())
    assert found == [], "\n".join(found)


@pytest.mark.parametrize(
    "module, target",
    [
        # the imports that the layers removed
        (f"{PACKAGE}.backends.cpsat", f"{PACKAGE}.search.packing"),
        (f"{PACKAGE}.backends.cpsat", f"{PACKAGE}.formulation.model"),
        (f"{PACKAGE}.search.confined", f"{PACKAGE}.grounder"),
        (f"{PACKAGE}.search.confined", f"{PACKAGE}.backends.solve"),
        # and others no layer may make
        (f"{PACKAGE}.formulation.model", f"{PACKAGE}.backends"),
        (f"{PACKAGE}.tools.export", f"{PACKAGE}.search.relax"),
        (f"{PACKAGE}.backends", f"{PACKAGE}.tools.export"),
        (f"{PACKAGE}.stray", f"{PACKAGE}.backends"),
    ],
)
def test_an_import_against_the_layers_is_found(module: str, target: str) -> None:
    assert len(violations({module: {target}})) == 1


def test_the_grounder_may_import_every_layer() -> None:
    graph = {f"{PACKAGE}.grounder": {f"{PACKAGE}.{name}" for name in ORDER[1:]}}
    assert violations(graph) == []


@pytest.mark.parametrize("name", ORDER[1:])
def test_each_layer_says_what_it_may_import(name: str) -> None:
    """Its package's docstring has a paragraph ``May import: ...`` naming each layer it may
    import, or saying it imports none."""
    doc = importlib.import_module(f"{PACKAGE}.{name}").__doc__ or ""
    paragraph = next((p for p in doc.split("\n\n") if p.startswith("May import:")), None)
    assert paragraph is not None, f"{name}: no 'May import:' paragraph"
    text = " ".join(paragraph.split())
    for other in MAY_IMPORT[name]:
        assert NAMES[other] in text, f"{name}: {text!r} does not name {other}"
    if not MAY_IMPORT[name]:
        assert text.startswith("May import: nothing of the other layers"), text


def test_the_documented_comparison_command_is_the_tool() -> None:
    """``python -m tamp_grounder_opt.compare`` (docs/grounders.md) runs the tool's ``main``."""
    shim = importlib.import_module(f"{PACKAGE}.compare")
    tool = importlib.import_module(f"{PACKAGE}.tools.compare")
    assert shim.main is tool.main
    tree = ast.parse(Path(shim.__file__).read_text())
    assert any(isinstance(n, ast.If) and "__main__" in ast.unparse(n.test) for n in tree.body)


def _options() -> dict:
    from tamp_grounder_opt.grounder import OptOptions

    return OptOptions.model_fields


def test_the_options_are_grouped_by_layer_and_say_who_sets_them() -> None:
    """Each option names its layer and who sets it (a user, or research) in its schema and at
    the start of its description, and each layer's options are declared together."""
    layers = []
    for name, info in _options().items():
        extra = info.json_schema_extra or {}
        assert extra.get("layer") in ORDER[1:], name
        assert extra.get("set_by") in ("user", "research"), name
        assert info.description.startswith(f"[{extra['set_by']}, {extra['layer']}] "), name
        layers.append(extra["layer"])
    groups = [a for i, a in enumerate(layers) if i == 0 or layers[i - 1] != a]
    assert len(groups) == len(set(groups)), f"the options' layers are interleaved: {layers}"


def test_the_docs_say_which_options_a_user_sets() -> None:
    """docs/grounders.md's "Which options to set": the user's options, then the research
    knobs, each option once."""
    text = (ROOT / "docs" / "grounders.md").read_text()
    paragraph = next(p for p in text.split("\n\n") if p.startswith("**Which options to set.**"))
    users, research = paragraph.split("research knobs", 1)
    by = {n: info.json_schema_extra["set_by"] for n, info in _options().items()}
    assert _named(users) == {n for n, who in by.items() if who == "user"}
    assert _named(research) == {n for n, who in by.items() if who == "research"}


def _named(text: str) -> set[str]:
    """The names in backticks of ``text`` (`solver: cpsat` names none)."""
    return set(re.findall(r"`([a-z_]+)`", text))
