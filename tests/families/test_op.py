"""OP-X instances: deterministic, well formed, and needing exactly 2X actions."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.families.op import OpFamily
from tamp_core.model import Problem
from tamp_core.plan import Plan, PlanAction, solved_plan
from tamp_core.rules import check_step, hand_clearance
from tamp_core.validate import validate

QUARTERS = (0.0, math.pi / 2)
sizes = st.integers(3, 15)
seeds = st.integers(0, 10_000)


def _blockers_of(problem: Problem, name: str, poses) -> set[str]:
    """Objects that block *every* top-down grasp of ``name`` where everything stands."""
    x, y, _ = poses[name]
    per_theta = [
        {v.objects[1] for v in hand_clearance(problem, poses, name, (x, y, th), 0)}
        for th in QUARTERS
    ]
    return per_theta[0] & per_theta[1]


@settings(max_examples=30, deadline=None)
@given(size=sizes, seed=seeds, shape=st.sampled_from(["box", "circle"]))
def test_generation_is_deterministic_per_seed(size, seed, shape):
    a, b = OpFamily().generate(size, seed, shape), OpFamily().generate(size, seed, shape)
    assert a == b
    assert a.name.startswith(f"op-{size}-seed{seed}") and len(a.objects) == size
    assert all(o.is_box_model == (shape == "box") for o in a.objects)


@settings(max_examples=30, deadline=None)
@given(size=sizes, seed=seeds, shape=st.sampled_from(["box", "circle"]))
def test_every_blocker_must_move(size, seed, shape):
    """Each blocker obstructs both grasps of the target or of a blocker that must move.

    Alone, each blocker stops some object that has to be picked from its start: the target
    (it has a goal) or, transitively, a blocker. So every blocker needs a pick and a buffer
    placement: at least 2(X-1) + 2 = 2X actions.
    """
    problem = OpFamily().generate(size, seed, shape)
    start = {o.name: o.start for o in problem.objects}
    must_move = {"target"}
    frontier = ["target"]
    while frontier:
        anchor = frontier.pop()
        for other in problem.objects:
            if other.name in must_move:
                continue
            alone = {anchor: start[anchor], other.name: start[other.name]}
            pair = Problem.model_validate(
                {
                    **problem.model_dump(mode="json"),
                    "objects": [
                        o.model_dump(mode="json") for o in problem.objects if o.name in alone
                    ],
                    "goals": [{"object": anchor, "pose": list(start[anchor])}],
                }
            )
            if other.name in _blockers_of(pair, anchor, alone):
                must_move.add(other.name)
                frontier.append(other.name)
    assert must_move == {o.name for o in problem.objects}


def _free_spot(problem: Problem, poses, name: str, keep_clear: list):
    """A grid point where ``name`` can be released (all rules hold), at least 13 cm from
    every point in ``keep_clear`` (starts still to be grasped, the goal): beyond the reach of
    the hand's palm there, so the buffer cannot obstruct a later grasp or release."""
    (x0, y0, x1, y1) = problem.table.region.bounds()
    for gx, gy in itertools.product(range(12), range(12)):
        x = x0 + 0.03 + gx * (x1 - x0 - 0.06) / 11
        y = y0 + 0.03 + gy * (y1 - y0 - 0.06) / 11
        if any(math.dist((x, y), p[:2]) < 0.13 for p in keep_clear):
            continue
        pose = (x, y, poses[name][2])
        if not check_step(problem, poses, name, "release", (x, y, 0.0), pose, 0):
            return (x, y, 0.0), pose
    raise AssertionError(f"no free spot for {name}")


def explicit_plan(problem: Problem) -> Plan:
    """A 2X-action plan built greedily: clear graspable blockers to free spots, then the target."""
    poses = {o.name: o.start for o in problem.objects}
    left = [o.name for o in problem.objects if o.name != "target"]
    actions: list[PlanAction] = []

    def add(name: str, kind: str, location: str, hand, pose) -> None:
        schema = {
            "grasp": {"start": "pick"},
            "release": {"buffer": "place-buffer", "goal": "place"},
        }
        actions.append(
            PlanAction(
                step=len(actions),
                name=f"{schema[kind][location]}({name})",
                object=name,
                kind=kind,
                location=location,
                hand_pose=hand,
                object_pose=pose,
            )
        )

    def grasp_theta(name: str):
        x, y, _ = poses[name]
        for th in QUARTERS:
            if not hand_clearance(problem, poses, name, (x, y, th), 0):
                return th
        return None

    while left:
        name = next(n for n in left if grasp_theta(n) is not None)
        th = grasp_theta(name)
        x, y, ot = poses[name]
        add(name, "grasp", "start", (x, y, th), poses[name])
        keep = [poses[n] for n in left if n != name] + [poses["target"], problem.goal_of("target")]
        hand, pose = _free_spot(problem, {**poses, name: (9.0, 9.0, ot)}, name, keep)
        # rigid grasp: releasing with a different hand angle turns the object too
        pose = (pose[0], pose[1], ot + hand[2] - th)
        add(name, "release", "buffer", hand, pose)
        poses[name] = pose
        left.remove(name)
    th = grasp_theta("target")
    x, y, ot = poses["target"]
    add("target", "grasp", "start", (x, y, th), poses["target"])
    goal = problem.goal_of("target")
    add("target", "release", "goal", (goal[0], goal[1], th), (goal[0], goal[1], ot))
    return solved_plan(problem.name, "explicit", [a.grounded() for a in actions])


@pytest.mark.parametrize("shape", ["box", "circle"])
@pytest.mark.parametrize("size", [3, 5, 7, 9, 12, 15])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_2x_plan_exists_and_validates(size, seed, shape):
    """The upper bound: an explicit 2X plan, checked by the independent validator."""
    problem = OpFamily().generate(size, seed, shape)
    plan = explicit_plan(problem)
    assert len(plan.actions) == 2 * size
    assert validate(problem, plan) == []


def test_sizes_outside_the_family_are_refused():
    with pytest.raises(ValueError, match="3..15"):
        OpFamily().generate(2, 0)
