"""The grounding program of today gives the optima of the formulation it replaced.

The reference optima were computed by the grounder of commit 7dba882 (cost-implied bounds,
no relaxation cuts, no screening) on the final skeletons of opt-iis plans of OP-3 ... OP-7.
Every change of formulation since must reproduce them to 1e-6, proven optimal.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus
from tamp_core.skeleton import Skeleton
from tests.conftest import op_problem

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_optima.json").read_text())
CASES = [(c["size"], c["seed"], c["actions"], c["objective"]) for c in REFERENCE["instances"]]


@pytest.mark.slow
@pytest.mark.parametrize(("size", "seed", "actions", "objective"), CASES)
def test_the_optimum_is_todays(size, seed, actions, objective):
    problem = op_problem(size, seed)
    task = ground(problem)
    grounder = AabbMipGrounder(problem, task, OptOptions(solver="highs", objective="l1"), 0)
    skeleton = Skeleton.from_actions(task, actions)
    result = grounder.ground(skeleton, None, time.monotonic() + 600)
    assert result.status == GroundingStatus.GROUNDED, result.reason
    assert result.grounding.optimal
    assert result.grounding.objective == pytest.approx(objective, abs=1e-6)
