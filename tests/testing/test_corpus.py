"""The corpus check_grounder relies on is true: every feasible case's certificate is a valid
plan, and every grounding of every infeasible case (they have no buffers, so finitely many:
one hand turn per step) is invalid."""

from __future__ import annotations

import itertools
import math

import pytest

from tamp_core.grounding import GroundedStep, World, support_in
from tamp_core.plan import solved_plan
from tamp_core.testing.cases import Case, corpus
from tamp_core.validate import validate

CASES = corpus()


def _valid(case: Case, hands) -> bool:
    plan = solved_plan("", "", case.grounding(hands).steps)
    return validate(case.problem, plan, case.task) == []


def _every_grounding(case: Case):
    """Each hand turn per step, the hand where the skeleton puts it (no buffers)."""
    for turns in itertools.product((0.0, math.pi / 2), repeat=len(case.actions)):
        world, hands = World.initial(case.problem), []
        for sk, theta in zip(case.skeleton.steps, turns, strict=True):
            obj, kind, location = sk.role.object, sk.role.kind, sk.role.location
            if kind == "grasp":
                x, y, _ = world.poses[obj]
            elif location == "goal":
                x, y, _ = case.problem.goal_of(obj)
            else:
                assert support_in(location) is not None, "infeasible cases have no buffers"
                x, y, _ = world.poses[support_in(location)]
            hand = (x, y, theta)
            pose = world.poses[obj] if kind == "grasp" else world.released_pose(obj, hand)
            world = world.apply(
                GroundedStep(sk.step, sk.action.name, obj, kind, location, hand, pose)
            )
            hands.append(hand)
        yield tuple(hands)


@pytest.mark.parametrize("case", [c for c in CASES if c.feasible], ids=str)
def test_a_feasible_case_has_a_valid_certificate(case):
    assert _valid(case, case.certificate)


@pytest.mark.parametrize("case", [c for c in CASES if not c.feasible], ids=str)
def test_an_infeasible_case_has_no_valid_grounding(case):
    assert "buffer" not in case.tags
    groundings = list(_every_grounding(case))
    assert len(groundings) == 2 ** len(case.actions)
    assert not any(_valid(case, hands) for hands in groundings)


def test_cases_can_be_left_out_by_tag():
    assert all("stacking" not in c.tags for c in corpus(exclude={"stacking"}))
    assert len(corpus(exclude={"stacking"})) < len(CASES)
