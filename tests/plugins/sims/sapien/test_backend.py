"""The sapien-ompl backend on real OP problems: checks, refinement, options, feedback."""

from __future__ import annotations

import time

import numpy as np
import pytest
from tamp_sim_sapien.backend import SapienOmplBackend

from tamp_core.domains import ground
from tamp_core.errors import InputError
from tamp_core.grounding import World
from tamp_core.loop import solve
from tamp_core.model import Problem
from tamp_core.pipeline import PipelineSpec, assemble, load_pipeline
from tamp_core.plan import Plan
from tests.conftest import op_problem, target_and_blocker
from tests.plugins.sims.sapien.coal_check import check_plan


@pytest.fixture(scope="module")
def op3_plan(registry) -> tuple[Problem, Plan]:
    problem = op_problem(3, 0)
    spec, label = load_pipeline("opt-iis-sapien")
    plan = solve(problem, spec, registry, label, timeout_s=120)
    assert plan.status == "solved", plan.message
    return problem, plan


def backend(problem: Problem, **options) -> SapienOmplBackend:
    return SapienOmplBackend(problem, None, SapienOmplBackend.Options(**options), 0)


def test_every_action_carries_a_joint_trajectory(op3_plan):
    _, plan = op3_plan
    for action in plan.actions:
        trajectory = np.array(action.trajectory)
        assert trajectory.shape[1] == 6 and len(trajectory) >= 3
    # consecutive trajectories chain: each starts where the previous one ended
    for a, b in zip(plan.actions, plan.actions[1:], strict=False):
        assert np.allclose(a.trajectory[-1], b.trajectory[0])
    assert plan.stats.motion_planning_s > 0


@pytest.mark.slow
def test_trajectories_are_free_under_an_independent_coal_check(op3_plan):
    problem, plan = op3_plan
    b = backend(problem)
    hits = check_plan(b.motions.scene, plan, problem, resolution=0.005)
    assert hits == []


def test_the_coal_check_sees_a_tampered_trajectory(op3_plan):
    problem, plan = op3_plan
    tampered = plan.model_copy(deep=True)
    tampered.actions[0].trajectory[-1][1] += 0.15  # shoulder down at the first grasp
    b = backend(problem)
    hits = check_plan(b.motions.scene, Plan.model_validate(tampered.model_dump()), problem, 0.01)
    assert hits and all(h.startswith("step 0") for h in hits)


def test_check_step_names_the_blocker_of_an_obstructed_grasp():
    problem = target_and_blocker([0.05, 0.05, 0.15], [0.45, 0.045])
    grasp = _grasp(problem, "target", 0.0)
    failure = backend(problem).check_step(World.initial(problem), grasp)
    assert failure is not None and "b1" in failure.objects
    assert "blocked" in failure.reason or "collision" in failure.reason


def test_check_step_accepts_a_clear_grasp_in_a_few_ms(monkeypatch):
    """A check the backend has not made before (answers are remembered: the same step again
    is a look-up, so each step here is new, and each reaches the motion check) takes about
    3 ms of CPU on the 2-core machine; 50 ms is the bound, in CPU time (``time.process_time``,
    every thread of this process), whatever else runs."""
    from dataclasses import replace

    problem = target_and_blocker([0.05, 0.05, 0.15], [0.6, 0.2])
    b = backend(problem)
    grasp = _grasp(problem, "target", 0.0)
    assert b.check_step(World.initial(problem), grasp) is None  # the first one sets up
    x, y, _ = grasp.hand_pose
    steps = [replace(grasp, step=i, hand_pose=(x, y, (i % 2) * np.pi / 2)) for i in range(1, 6)]
    approached = []
    approach = b.motions.approach
    monkeypatch.setattr(
        b.motions, "approach", lambda step: approached.append(step) or approach(step)
    )
    started = time.process_time()
    assert [b.check_step(World.initial(problem), step) for step in steps] == [None] * 5
    assert (time.process_time() - started) / 5 < 0.05
    assert approached == steps


def test_unknown_planner_is_an_input_error_naming_the_option(registry):
    problem = op_problem(3, 0)
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt"},
            "grounder": {"name": "opt"},
            "motion": {"name": "sapien-ompl", "options": {"planner": "RRTFast"}},
        }
    )
    with pytest.raises(InputError) as err:
        assemble(spec, registry, problem, ground(problem), "my.yaml")
    assert "motion.options" in str(err.value) and "RRTConnect" in str(err.value)


def test_refine_honours_a_deadline_that_has_passed(op3_plan):
    problem, plan = op3_plan
    from tamp_core.grounding import Grounding

    grounding = Grounding(tuple(a.grounded() for a in plan.actions))
    result = backend(problem).refine(None, grounding, time.monotonic() - 1)
    assert not result.ok and result.timed_out and result.failed_step == 0


def test_refine_reports_no_ik_for_an_object_beyond_reach():
    problem = far_target()
    b = backend(problem)
    from tamp_core.grounding import Grounding

    grasp = _grasp(problem, "target", 0.0)
    result = b.refine(None, Grounding((grasp,)), time.monotonic() + 30)
    assert not result.ok and result.failed_step == 0
    assert "no IK solution" in result.reason and "target" in result.reason


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_an_unreachable_object_ends_infeasible_through_motion_feedback(registry, robot):
    """The baseline's loop: each motion failure blocks its state-action pair, until no
    skeleton is left; the result says the pruning came from failures that prove nothing."""
    problem = far_target()
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt", "options": {"max_horizon": 4}},
            "grounder": {"name": "sampling", "options": {"mode": "smp1"}},
            "feedback": "block",
            "motion": {"name": "sapien-ompl", "options": {"robot": robot}},
        }
    )
    said: list[str] = []
    plan = solve(problem, spec, registry, "far", timeout_s=120, progress=said.append)
    assert plan.status == "infeasible", plan.message
    assert plan.infeasibility_proven is False
    assert "motion" in plan.message
    # the sampler asks the backend's check_step, which finds no IK: the backend's reason
    assert any("step 0 (pick(target)): no IK solution" in s for s in said), said
    assert plan.stats.constraints_added >= 1


def test_a_refine_failure_blocks_its_state_action_pair(registry):
    """What the loop does with a failed refine under feedback 'block'."""
    from tamp_core.feedback import BlockPolicy
    from tamp_core.grounding import Grounding
    from tamp_core.skeleton import Skeleton

    problem = far_target()
    task = ground(problem)
    skeleton = Skeleton.from_actions(task, ["pick(target)", "place(target)"])
    result = backend(problem).refine(
        skeleton, Grounding((_grasp(problem, "target", 0.0),)), time.monotonic() + 30
    )
    constraints = BlockPolicy(task).after_motion(skeleton, result)
    assert len(constraints) == 1
    (blocked,) = constraints
    assert blocked.action == "pick(target)" and not blocked.proof
    assert blocked.literals == frozenset((a, a in skeleton.steps[0].state) for a in task.atoms)


def far_target() -> Problem:
    """A target 1.6 m from the arm's base (UR5 and Panda: reach 0.85 m) on a long table."""
    data = op_problem(3, 0).model_dump(mode="json")
    data["table"] = {"center": [1.0, 0.0], "size": [1.8, 0.6]}
    data["objects"] = [
        {
            "name": "target",
            "shape": {"type": "box", "size": [0.03, 0.03, 0.03]},
            "start": [1.6, 0.0, 0.0],
        },
    ]
    data["goals"] = [{"object": "target", "pose": [1.7, 0.1, 0.0]}]
    return Problem.model_validate(data)


def _grasp(problem: Problem, name: str, theta: float):
    from tamp_core.grounding import GroundedStep

    x, y, t = problem.by_name[name].start
    return GroundedStep(0, f"pick({name})", name, "grasp", "start", (x, y, theta), (x, y, t))
