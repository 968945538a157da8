"""The IIS feedback policy with fixed obstacles and region goals, on real infeasible groundings
of the AABB MIP: a fixed obstacle is always where it is (no literal, and a proof stays one); a
region goal's pose is the grounder's choice (a conflict over it proves nothing)."""

from __future__ import annotations

import time

import pytest
from tamp_grounder_opt.grounder import AabbMipGrounder, CircleMiqcpGrounder, OptOptions
from tamp_planner_smt.planner import SmtOptions, SmtPlanner
from tamp_sim_planar.backend import PlanarBackend

from tamp_core.constraints import Constraint, Stay, StayConstraint
from tamp_core.domains import ground
from tamp_core.families.rearrange import RearrangeFamily
from tamp_core.feedback import IisPolicy
from tamp_core.grounding import Conflict, GroundingResult, GroundingStatus
from tamp_core.loop import solve
from tamp_core.model.problem import problem_from_dict, problem_to_dict
from tamp_core.pipeline import AUTO_MODELS, BUILTIN, PipelineSpec
from tamp_core.plugins import Registry, load_registry
from tamp_core.skeleton import Skeleton, apply_effects
from tests.regions import region_doc

PICK_PLACE = ["pick(target)", "place(target)"]


def _walled_in():
    """The target between two fixed walls, one where each turn of the hand puts a finger:
    it can never be grasped."""
    doc = region_doc()
    wall = doc["objects"][1]
    doc["objects"][1:] = [
        {**wall, "name": "east", "start": [0.45 + 0.0485 + 0.03, -0.15, 0.0]},
        {**wall, "name": "north", "start": [0.45, -0.15 + 0.0485 + 0.03, 0.0]},
    ]
    for w in doc["objects"][1:]:
        w["shape"] = {"type": "box", "size": [0.06, 0.06, 0.1]}
    return problem_from_dict(doc)


def _filled_region():
    """The region no larger than the wall that stands in it: the target fits the region and
    nowhere in it clear of the wall."""
    doc = region_doc()
    doc["goals"][0]["region"] = {"center": [0.46, 0.12], "size": [0.06, 0.06]}
    return problem_from_dict(doc)


def _iis(problem):
    task = ground(problem)
    grounder = AabbMipGrounder(problem, task, OptOptions(solver="highs", objective="l1"), 0)
    skeleton = Skeleton.from_actions(task, PICK_PLACE)
    check = PlanarBackend(problem, task, None, 0).check_step
    result = grounder.ground(skeleton, check, time.monotonic() + 60)
    assert result.status == GroundingStatus.INFEASIBLE, result.reason
    return task, skeleton, result


def test_a_conflict_with_fixed_obstacles_only_is_a_proof_without_their_literals():
    task, skeleton, result = _iis(_walled_in())
    assert {c.other for c in result.conflicts} <= {"east", "north"}
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert constraint.action == "pick(target)" and constraint.literals == frozenset()
    assert constraint.proof


def test_the_loop_proves_a_walled_in_target_infeasible(registry):
    plan = solve(_walled_in(), "opt-iis", registry, timeout_s=60)
    assert plan.status == "infeasible" and plan.infeasibility_proven is True


def test_a_conflict_at_a_region_goal_is_no_proof():
    task, skeleton, result = _iis(_filled_region())
    assert any(c.other == "wall" and c.step == 1 for c in result.conflicts), result.conflicts
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert constraint.action == "place(target)" and not constraint.proof


def test_the_loop_reports_a_filled_region_infeasible_but_not_proven(registry):
    plan = solve(_filled_region(), "opt-iis", registry, timeout_s=60)
    assert plan.status == "infeasible" and plan.infeasibility_proven is False


def _with_a_blocker():
    """The region scene with a second, movable box beside the target, and no goal of its
    own: a skeleton may move it to a buffer first."""
    doc = region_doc()
    target = doc["objects"][0]
    doc["objects"].append({**target, "name": "blocker", "start": [0.52, -0.15, 0.0]})
    return problem_from_dict(doc)


def test_an_earlier_conflict_naming_the_last_held_object_as_other_leaves_it_out():
    """Issue 23, 1.1: the IIS spans two steps and its earlier conflict has the object held at
    its last step as ``other``. That object is in the hand before the last step (it has no
    location in the state), so it can add no literal; before the fix ``after_grounding``
    raised "target has no location in the state before step 3"."""
    problem = _with_a_blocker()
    task = ground(problem)
    actions = ["pick(blocker)", "place-buffer(blocker)", *PICK_PLACE]
    skeleton = Skeleton.from_actions(task, actions)
    result = GroundingResult(
        GroundingStatus.INFEASIBLE,
        conflicts=(
            Conflict(1, "place-buffer(blocker)", "blocker", "target", "object-overlap"),
            Conflict(3, "place(target)", "target", "blocker", "object-overlap"),
        ),
        reason="proven infeasible",
    )
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert constraint.action == "place(target)"
    assert constraint.literals == frozenset({("at(blocker, buffer)", True)})
    assert constraint.proof is False  # a buffer's pose is the grounder's choice


# --- stays: an IIS within one buffer stay becomes a StayConstraint ------------------------


def _parked_skeleton():
    """``blocker`` parked, ``target`` carried home (a pose goal) while it waits, then
    ``blocker`` parked again."""
    doc = problem_to_dict(_with_a_blocker())
    doc["goals"] = [{"object": "target", "pose": [0.3, 0.1, 0.0]}]
    task = ground(problem_from_dict(doc))
    names = ["pick(blocker)", "place-buffer(blocker)", *PICK_PLACE, "pick-buffer(blocker)"]
    return task, Skeleton.from_actions(task, [*names, "place-buffer(blocker)"])


def _infeasible(*conflicts: Conflict) -> GroundingResult:
    return GroundingResult(GroundingStatus.INFEASIBLE, conflicts=conflicts, reason="proven")


TABLE = Conflict(1, "place-buffer(blocker)", "blocker", None, "table-region")


def test_an_iis_within_one_stay_becomes_a_stay_with_where_the_others_stood():
    """The buffer against the target at its start (where it stood at the placement) and at
    its goal (placed during the stay): both footprints are literals of one stay."""
    task, skeleton = _parked_skeleton()
    result = _infeasible(
        TABLE,
        Conflict(1, "place-buffer(blocker)", "blocker", "target", "object-overlap"),
        Conflict(3, "place(target)", "target", "blocker", "object-overlap"),
    )
    (stay,) = IisPolicy(task).after_grounding(skeleton, result)
    assert isinstance(stay, StayConstraint)
    seen = frozenset({("at(target, start)", True), ("at(target, goal)", True)})
    assert stay.stays == (Stay("at(blocker, buffer)", seen),)
    assert stay.proof
    assert stay.instead.action == "place(target)" and not stay.instead.proof


@pytest.mark.parametrize(
    "extra",
    [
        # a hand primitive: the hand's turn at that step is a choice of its own
        Conflict(2, "pick(target)", "target", "blocker", "hand-clearance"),
        # after the stay ended (the blocker is picked again at step 4)
        Conflict(5, "place-buffer(blocker)", "blocker", "target", "object-overlap"),
        # a second buffer placement: two stays
        Conflict(5, "place-buffer(blocker)", "blocker", None, "table-region"),
    ],
    ids=["hand-clearance", "after-the-stay", "two-placements"],
)
def test_an_iis_beyond_one_stay_keeps_the_per_step_shape(extra):
    task, skeleton = _parked_skeleton()
    result = _infeasible(
        TABLE, Conflict(3, "place(target)", "target", "blocker", "object-overlap"), extra
    )
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert isinstance(constraint, Constraint)


def test_a_stay_against_a_region_goal_keeps_the_per_step_shape():
    """A region goal's pose is the grounder's choice, not a fixed footprint."""
    problem = _with_a_blocker()
    task = ground(problem)
    assert "target" in task.region_goals
    names = ["pick(blocker)", "place-buffer(blocker)", *PICK_PLACE]
    skeleton = Skeleton.from_actions(task, names)
    result = _infeasible(TABLE, Conflict(3, "place(target)", "target", "blocker", "object-overlap"))
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert isinstance(constraint, Constraint)


def _two_parked(names: list[str]):
    problem = RearrangeFamily().generate(3, 3, "circle", density=0.4)
    task = ground(problem)
    return task, Skeleton.from_actions(task, names)


TOGETHER = [
    *("pick(o0)", "place-buffer(o0)", "pick(o1)", "place-buffer(o1)"),
    *("pick-buffer(o1)", "place(o1)", "pick(o2)", "place(o2)", "pick-buffer(o0)", "place(o0)"),
]


def test_an_iis_over_two_stays_that_share_a_moment_becomes_one_constraint_of_both():
    """o0 against o2's start (at its placement) and goal (placed while it waits), o1 kept
    off o0's buffer (placed while o0 waits): one constraint of both stays."""
    task, skeleton = _two_parked(TOGETHER)
    result = _infeasible(
        Conflict(1, "place-buffer(o0)", "o0", None, "table-region"),
        Conflict(1, "place-buffer(o0)", "o0", "o2", "object-overlap"),
        Conflict(3, "place-buffer(o1)", "o1", None, "table-region"),
        Conflict(3, "place-buffer(o1)", "o1", "o0", "object-overlap"),
        Conflict(7, "place(o2)", "o2", "o0", "object-overlap"),
    )
    (stay,) = IisPolicy(task).after_grounding(skeleton, result)
    assert isinstance(stay, StayConstraint) and stay.proof
    o2_both = frozenset({("at(o2, start)", True), ("at(o2, goal)", True)})
    assert stay.stays == (
        Stay("at(o0, buffer)", o2_both),
        Stay("at(o1, buffer)", frozenset()),
    )


def test_an_iis_over_two_stays_with_no_moment_in_common_keeps_the_per_step_shape():
    """o0 is home before o1 is parked: no state has both in buffers, so no grounding need
    keep their buffers apart, and two separate stays are no proof of the IIS."""
    names = [
        *("pick(o0)", "place-buffer(o0)", "pick(o2)", "place(o2)", "pick-buffer(o0)"),
        *("place(o0)", "pick(o1)", "place-buffer(o1)", "pick-buffer(o1)", "place(o1)"),
    ]
    task, skeleton = _two_parked(names)
    result = _infeasible(
        Conflict(1, "place-buffer(o0)", "o0", None, "table-region"),
        Conflict(3, "place(o2)", "o2", "o0", "object-overlap"),
        Conflict(7, "place-buffer(o1)", "o1", None, "table-region"),
        Conflict(7, "place-buffer(o1)", "o1", "o2", "object-overlap"),
    )
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert isinstance(constraint, Constraint)


def _learn_a_stay(problem, task, grounder, check):
    """Run the loop's three roles by hand until the IIS policy returns a stay."""
    planner = SmtPlanner(problem, task, SmtOptions(), 0)
    policy = IisPolicy(task)
    for _ in range(30):
        skeleton = planner.next_skeleton(time.monotonic() + 60)
        assert skeleton is not None
        result = grounder.ground(skeleton, check, time.monotonic() + 60)
        assert result.status == GroundingStatus.INFEASIBLE, result.reason
        learnt = policy.after_grounding(skeleton, result)
        stays = [c for c in learnt if isinstance(c, StayConstraint)]
        if stays:
            return stays[0], skeleton
        planner.add_constraints(learnt)
        planner.reject(skeleton)
    raise AssertionError("no stay learnt in 30 skeletons")


def _breaking(task, stay: StayConstraint, length: int, limit: int) -> list[list[str]]:
    """Plans of ``length`` steps that break ``stay``, each carrying the stay's literals in
    another order or at other steps than the skeleton it was learnt from."""
    from tests.plugins.planners.smt.test_stays import broken, plans_of_length

    found = []
    for names in sorted(plans_of_length(task, [], [], length)):
        states = [frozenset(task.init)]
        for name in names:
            states.append(frozenset(apply_effects(states[-1], task.action(name))))
        if broken([stay], states):
            found.append(list(names))
        if len(found) == limit:
            break
    return found


def test_every_skeleton_a_learnt_stay_forbids_is_infeasible():
    """Soundness on the real circle MIQCP (SCIP), D = 0.6: the stay learnt from one
    skeleton's IIS forbids other skeletons too, and the grounder proves each of them
    infeasible."""
    problem = RearrangeFamily().generate(4, 4, "circle", density=0.6)
    task = ground(problem)
    grounder = CircleMiqcpGrounder(problem, task, OptOptions(**AUTO_MODELS["circle-miqcp"]), 0)
    check = PlanarBackend(problem, task, None, 0).check_step
    stay, learnt_from = _learn_a_stay(problem, task, grounder, check)
    others = [
        names
        for names in _breaking(task, stay, len(learnt_from), limit=13)
        if tuple(names) != learnt_from.names
    ]
    assert len(others) >= 6
    for names in others:
        result = grounder.ground(Skeleton.from_actions(task, names), check, time.monotonic() + 60)
        assert result.status == GroundingStatus.INFEASIBLE, (names, result.reason)


def test_a_planner_that_does_not_declare_stays_gets_the_per_step_constraint():
    """The loop hands ``instead`` to a planner without ``stays``: here the SMT planner with
    the flag taken away, which still solves a problem whose skeletons park."""

    class NoStays(SmtPlanner):
        name = "smt-no-stays"
        stays = False
        given: list = []

        def add_constraints(self, constraints):
            NoStays.given.extend(constraints)
            super().add_constraints(constraints)

    class Spy(IisPolicy):
        name = "iis-spy"
        stays: list = []

        def after_grounding(self, skeleton, result):
            out = super().after_grounding(skeleton, result)
            Spy.stays += [c for c in out if isinstance(c, StayConstraint)]
            return out

    mine = Registry()
    for entry in load_registry().components:
        mine.add(entry.cls, entry.distribution, entry.version, entry.entry_point)
    mine.add(NoStays, "test-no-stays", "0")
    mine.add(Spy, "test-no-stays", "0")
    spec = {**BUILTIN["opt-iis"], "task_planner": {"name": "smt-no-stays"}, "feedback": "iis-spy"}
    problem = RearrangeFamily().generate(5, 3, "circle", density=0.5)
    plan = solve(problem, PipelineSpec.model_validate(spec), mine, timeout_s=120)
    assert plan.status == "solved"
    assert Spy.stays, "no stay was learnt: the test no longer covers the conversion"
    assert not any(isinstance(c, StayConstraint) for c in NoStays.given)
    assert {s.instead for s in Spy.stays} <= set(NoStays.given)
