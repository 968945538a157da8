"""A grounding already found, handed to the solver of a wider program as its start.

A proof solves the program within the bounds of the incumbent's cost (:mod:`.confined`), and the
incumbent is a solution of that program too. Without it, HiGHS finds that solution again only
at the end of its search: on OP-7's last program (seed 8107) the optimum, already known from
the program before, turns up after 259 of 265 nodes; with it as a start, 49 nodes prove it.

The two programs share their position and orientation variables (the same names), but not
their disjunctions: wider bounds keep more pairs of boxes in the program, so the binaries that
choose a separating half-plane are derived here from the incumbent's positions instead.
"""

from __future__ import annotations

import pyomo.environ as pyo
from pyomo.core.expr.visitor import identify_variables

from tamp_grounder_opt.formulation.model import GroundingModel

HOLDS = 1e-7
"""How far a half-plane may miss at the incumbent's values and still be chosen: the solver's
feasibility tolerance, within which the incumbent's own solve left it."""


def carry_over(found: GroundingModel, gm: GroundingModel) -> None:
    """Give ``gm``'s variables the values of the grounding held by ``found`` (a model of the
    same skeleton, solved), so that a solver started from them starts from that grounding."""
    for var in gm.model.component_objects(pyo.Var, descend_into=False):
        source = found.model.component(var.local_name)
        if isinstance(source, pyo.Var):
            for index, data in var.items():
                if index in source and source[index].value is not None:
                    data.set_value(source[index].value, skip_validation=True)
    for group, block in gm.groups.items():
        theirs = found.groups.get(group)
        parity = block.component("k")  # a goal's parity: the same group in both programs
        if parity is not None and theirs is not None:
            parity.set_value(theirs.k.value, skip_validation=True)
        if block.component("cons") is not None:
            _choose_sides(block)


def _choose_sides(block: pyo.Block) -> None:
    """Each disjunction's binaries: 1 for every half-plane the positions satisfy (at least
    one, when the positions keep the pair apart), 0 for the others."""
    chosen = {
        id(v): v for v in block.component_data_objects(pyo.Var, descend_into=False) if v.is_binary()
    }
    for v in chosen.values():
        v.set_value(1, skip_validation=True)
    for con in block.cons.values():
        side = [v for v in identify_variables(con.body) if id(v) in chosen]
        if len(side) == 1 and not _holds(con):  # a half-plane (the sum has them all)
            side[0].set_value(0, skip_validation=True)


def _holds(con: pyo.ConstraintData) -> bool:
    return min(con.lslack(), con.uslack()) >= -HOLDS
