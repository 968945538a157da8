"""SMP1 and SMP2: what they sample, what they retry, and that they are reproducible."""

from __future__ import annotations

import math
import time

from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_grounder_sampling.sampler import SamplingGrounder, SamplingOptions
from tamp_sim_planar.backend import PlanarBackend

from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus, World
from tamp_core.model import Problem
from tamp_core.roles import StepFailure
from tamp_core.rules import check_step
from tamp_core.skeleton import Skeleton
from tests.conftest import op_problem, target_and_blocker

FAR = 1e9


def half_blocked() -> Problem:
    """A target whose θ=0 grasp is blocked by one tall box and whose θ=π/2 grasp is free."""
    return target_and_blocker([0.03, 0.03, 0.15], [0.51, 0.0])


def _ground(problem: Problem, mode: str, seed: int, names: list[str]):
    task = ground(problem)
    grounder = SamplingGrounder(problem, task, SamplingOptions(mode=mode), seed)
    backend = PlanarBackend(problem, task, None, seed)
    calls = []

    def check(world, step):
        calls.append(step.hand_pose[2])
        return backend.check_step(world, step)

    result = grounder.ground(Skeleton.from_actions(task, names), check, time.monotonic() + FAR)
    return result, calls


PICK_PLACE = ["pick(target)", "place(target)"]


def test_smp2_retries_the_other_grasp():
    """SMP2 always grounds the half-blocked pick; when θ=0 is drawn it tries π/2 next."""
    for seed in range(10):
        result, calls = _ground(half_blocked(), "smp2", seed, PICK_PLACE)
        assert result.status == GroundingStatus.GROUNDED
        assert result.grounding.steps[0].hand_pose[2] == math.pi / 2
        assert calls[0] != calls[1] if calls[0] == 0.0 else True


def test_smp1_gives_up_after_one_sample():
    """SMP1 tries one orientation per step: drawing θ=0 fails at step 0, with a reason."""
    outcomes = set()
    for seed in range(20):
        result, calls = _ground(half_blocked(), "smp1", seed, PICK_PLACE)
        if result.status == GroundingStatus.FAILED:
            assert result.failed_step == 0 and calls == [0.0]
            assert "hand-clearance" in result.reason and "b1" in result.reason
        outcomes.add(result.status)
    assert outcomes == {GroundingStatus.FAILED, GroundingStatus.GROUNDED}


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), mode=st.sampled_from(["smp1", "smp2"]))
def test_groundings_satisfy_every_rule_and_are_reproducible(seed, mode):
    """A returned grounding passes every geometry rule; the same seed gives the same one. A
    failure (this fixed skeleton does not fit every OP-3 draw) is the check's: each step before
    it kept the one candidate the check accepted, every candidate of the failed step was
    refused (both grasps under SMP2, one under SMP1), and the reason is the last refusal's."""
    problem = op_problem(3, seed % 50)
    names = ["pick(b1)", "place-buffer(b1)", "pick(b2)", "place-buffer(b2)", *PICK_PLACE]
    first, tried = _ground_recorded(problem, mode, seed, names)
    again, _ = _ground_recorded(problem, mode, seed, names)
    assert first == again
    accepted = [step for step, failure in tried if failure is None]
    if first.status == GroundingStatus.FAILED:
        k = first.failed_step
        assert k is not None and [step.step for step in accepted] == list(range(k))
        refused = [failure for step, failure in tried if step.step == k]
        assert refused and None not in refused
        if names[k].startswith("pick("):
            assert len(refused) == (2 if mode == "smp2" else 1)
        assert first.reason == f"step {k} ({names[k]}): {refused[-1].reason}"
    else:
        assert first.status == GroundingStatus.GROUNDED
        assert list(first.grounding.steps) == accepted
    world = World.initial(problem)
    for step in accepted:
        assert not check_step(
            problem, world.poses, step.object, step.kind, step.hand_pose, step.object_pose, 0
        )
        world = world.apply(step)
    if first.status == GroundingStatus.GROUNDED:
        assert world.poses["target"][:2] == problem.goal_of("target")[:2]


def _ground_recorded(problem: Problem, mode: str, seed: int, names: list[str]):
    """The grounding, and each candidate the grounder asked the planar check about with the
    check's answer (None: accepted), in order."""
    task = ground(problem)
    grounder = SamplingGrounder(problem, task, SamplingOptions(mode=mode), seed)
    backend = PlanarBackend(problem, task, None, seed)
    tried = []

    def check(world, step):
        failure = backend.check_step(world, step)
        tried.append((step, failure))
        return failure

    result = grounder.ground(Skeleton.from_actions(task, names), check, time.monotonic() + FAR)
    return result, tried


def test_endless_buffer_draws_stop_at_the_deadline(monkeypatch):
    """A billion buffer draws on a table where none can pass (every check fails) end at the
    deadline, as a timeout, instead of running for days. On a fake clock that each refused
    draw moves by 1 ms: a deadline 0.5 s away stops the draws after about 500 of them."""
    import types

    import tamp_grounder_sampling.sampler

    now = [0.0]
    clock = types.SimpleNamespace(monotonic=lambda: now[0])
    monkeypatch.setattr(tamp_grounder_sampling.sampler, "time", clock)
    problem = half_blocked()
    task = ground(problem)
    options = SamplingOptions(mode="smp2", buffer_samples=10**9)
    grounder = SamplingGrounder(problem, task, options, 0)
    skeleton = Skeleton.from_actions(task, ["pick(b1)", "place-buffer(b1)", *PICK_PLACE])
    refused = [0]

    def refuse_buffers(world, step):
        if step.location != "buffer":
            return None
        refused[0] += 1
        assert refused[0] < 10_000, "the draws went on past the deadline"
        now[0] += 1e-3
        return StepFailure(step.step, "full")

    result = grounder.ground(skeleton, refuse_buffers, 0.5)
    assert result.status == GroundingStatus.TIMEOUT
    assert 490 <= refused[0] <= 510
