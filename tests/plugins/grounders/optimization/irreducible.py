"""The check that an IIS of a grounding's groups is irreducible, by a solver itself."""

from __future__ import annotations

from collections.abc import Collection

from tamp_grounder_opt.backends.solve import make_solver, run
from tamp_grounder_opt.formulation.model import GroundingModel, Group


def assert_irreducible(gm: GroundingModel, iis: Collection[Group], name: str = "scip") -> None:
    """Solver ``name`` finds the groups ``iis`` of ``gm`` infeasible together, and feasible with
    any one of them left out (the objective off: feasibility only)."""
    solver = make_solver(name)
    gm.model.objective.deactivate()

    def feasible(active: set[Group]) -> bool:
        for group, block in gm.groups.items():
            block.activate() if group in active else block.deactivate()
        return run(solver, name, gm.model, 60).status != "infeasible"

    assert not feasible(set(iis))
    for group in iis:
        assert feasible(set(iis) - {group}), group
