"""Lazy groups carried between the programs of one skeleton (grounder.solve_lazily): the groups a
solution violated start on in the skeleton's next programs, and the optimum is the full
model's."""

from __future__ import annotations

import time

import pytest
from tamp_grounder_opt.grounder import CircleMiqcpGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.families.op import OpFamily
from tamp_core.grounding import GroundingStatus
from tamp_core.plan import solved_plan
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate

FAR = 1e9
SKELETON = [
    "pick(b1)",
    "place-buffer(b1)",
    "pick(b2)",
    "place-buffer(b2)",
    "pick(target)",
    "place(target)",
]
"""The final skeleton of opt-iis on OP-3 seed 0 with cylinders."""


def _ground(problem, lazy: bool):
    options = OptOptions(solver="scip", objective="squared", lazy=lazy, points=False)
    g = CircleMiqcpGrounder(problem, ground(problem), options, 0)
    skeleton = Skeleton.from_actions(g.task, SKELETON)
    return g, g.ground(skeleton, None, time.monotonic() + FAR)


@pytest.mark.parametrize("seed", [0, 1])
def test_carried_lazy_groups_give_the_full_models_optimum(seed):
    problem = OpFamily().generate(3, seed, "circle")
    _, full = _ground(problem, lazy=False)
    g, lazy = _ground(problem, lazy=True)
    assert full.status == lazy.status == GroundingStatus.GROUNDED
    assert full.grounding.optimal and lazy.grounding.optimal
    assert lazy.grounding.objective == pytest.approx(full.grounding.objective, abs=1e-6)
    assert validate(problem, solved_plan(problem.name, "test", lazy.grounding.steps)) == []
    # what was carried are lazy groups that some solution of this skeleton violated
    assert g.needed
    again = g.builder.build(Skeleton.from_actions(g.task, SKELETON))
    assert g.needed <= set(again.lazy)
