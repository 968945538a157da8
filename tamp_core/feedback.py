"""Constraints fed back to the task planner, and the built-in feedback policies.

Every constraint has one shape, which the SMT planner enforces at every step ``s``:
``(l_1[s] and ... and l_n[s]) -> not action[s]``. A blocked state-action pair (the baseline of
Dantam et al.) lists the whole state; an IIS conflict (the paper's Sec. V-D) lists the
location of the conflicting object only, so one conflict prunes many skeletons.

A constraint can be limited to the horizon it was learnt at (``horizon``): it then holds at
every step of skeletons of that length only. The baseline blocks a state-action pair "for all
the steps in the horizon" (paper Sec. VI-C) after a *sampling* failure, which proves nothing,
so a longer horizon tries the pair again with new samples. Without that limit, one unlucky
sample at the first step (a state that never recurs) would make the baseline give up on a
solvable problem.
"""

from __future__ import annotations

from collections.abc import Sequence

from tamp_core.constraints import Constraint, Feedback, Stay, StayConstraint
from tamp_core.domains import ActionRole, GroundedTask, Literal_, location_atom, location_in
from tamp_core.grounding import Conflict, GroundingResult, support_in
from tamp_core.roles import FeedbackPolicy, MotionResult
from tamp_core.skeleton import Skeleton, SkeletonStep


def block_state_action(
    task: GroundedTask, step: SkeletonStep, horizon: int | None = None
) -> Constraint:
    """Forbid ``step.action`` in exactly the state it was tried in."""
    literals = frozenset((atom, atom in step.state) for atom in task.atoms)
    return Constraint(literals, step.action.name, horizon, proof=False)


class BlockPolicy(FeedbackPolicy):
    """The baseline: a failure at step t blocks the state-action pair of step t at every step
    of the skeleton's horizon."""

    name = "block"

    def _block(self, skeleton: Skeleton, step: int | None) -> Sequence[Constraint]:
        if step is None:
            return []
        return [block_state_action(self.task, skeleton.steps[step], horizon=len(skeleton))]

    def after_grounding(self, skeleton: Skeleton, result: GroundingResult) -> Sequence[Feedback]:
        return self._block(skeleton, result.failed_step)

    def after_motion(self, skeleton: Skeleton, result: MotionResult) -> Sequence[Constraint]:
        return self._block(skeleton, result.failed_step)


class NonePolicy(BlockPolicy):
    """The paper's OPT: nothing is learnt from an infeasible grounding (the skeleton is only
    rejected, and the pipeline's fallback sampler tries it); a sampling or motion failure still
    blocks its state-action pair, as in the baseline."""

    name = "none"


FIXED_LOCATIONS = ("start", "goal")
"""Locations whose geometry does not depend on the grounding."""


class IisPolicy(BlockPolicy):
    """OPT-IIS (paper Sec. V-D): an IIS becomes ``(l_k1 & l_k2 ...) -> not a_t`` at every step.

    ``a_t`` is the action at the IIS's last step and ``l_k`` the location, at that step, of each
    object the IIS involves. When the IIS lies at that one step and every location in it is a
    fixed one (start, goal), the constraint is a proof: the action can never be grounded in any
    state where those literals hold. Otherwise (a buffer's pose is involved) it is the paper's
    heuristic, kept at every step as the paper does, and marked as no proof.

    When the IIS lies within stays of objects in buffers that share a moment (their table
    regions, their overlaps with objects at fixed places, and with each other), it becomes a
    :class:`StayConstraint`, a proof that holds wherever the moves of those stays sit in a
    skeleton; the per-step constraint goes with it as ``instead``, for planners that do not
    enforce stays.

    A fixed obstacle is in no state (it is always where it starts): it adds no literal and
    keeps a proof a proof. A region goal's ``goal`` is a pose the grounder chooses, as a
    buffer's: a conflict involving it proves nothing.
    """

    name = "iis"

    def after_grounding(self, skeleton: Skeleton, result: GroundingResult) -> Sequence[Feedback]:
        if not result.conflicts:
            return super().after_grounding(skeleton, result)
        last = max(c.step for c in result.conflicts)
        step = skeleton.steps[last]
        # the acting object is in the hand before its last step: its location there is the
        # action itself, whether an earlier conflict names it as the object or as the other
        involved = {c.other for c in result.conflicts if c.other}
        involved |= {c.object for c in result.conflicts}
        involved.discard(step.role.object)
        involved -= self.task.fixed
        where = {k: _location(step, k) for k in sorted(involved)}
        literals = frozenset((location_atom(k, loc), True) for k, loc in where.items())
        fixed_here = _fixed(step.role.location) and all(_fixed(loc) for loc in where.values())
        fixed_here = fixed_here and not _at_region(self.task, step, where)
        proof = fixed_here and all(c.step == last for c in result.conflicts)
        per_step = Constraint(literals, step.action.name, proof=proof)
        stays = _stays(self.task, skeleton, result.conflicts)
        if stays is None:
            return [per_step]
        return [StayConstraint(stays, instead=per_step)]


def _stays(
    task: GroundedTask, skeleton: Skeleton, conflicts: Sequence[Conflict]
) -> tuple[Stay, ...] | None:
    """The stays an IIS lies in: when each of its conflicts is a buffer placement's table
    region, an overlap of a buffer with an object at a fixed place while it stays (there at
    the placement, or placed there during the stay), or an overlap of two buffers; and the
    stays share a moment. Else None.

    Then each buffer's pose (one choice for its whole stay, its turn free through the hand's
    turns) is held by the same constraints in every skeleton where the stays share a moment
    and each sees all its footprints occupied at some time of it: there the grounding keeps
    each buffer in the table and off each footprint, and any two of the buffers apart (the
    later placement of two overlapping stays is kept off the other). A proof.
    """
    seen: dict[tuple[str, int], set[Literal_]] = {}
    for c in conflicts:
        step = skeleton.steps[c.step]
        acting = _buffer_stay(skeleton, c.object, c.step, placing=True)
        if c.rule == "table-region" and acting is not None:
            seen.setdefault(acting, set())
            continue
        if c.rule != "object-overlap" or c.other is None:
            return None
        if acting is None and step.role != ActionRole(c.object, "release", step.role.location):
            return None  # an overlap is the released object's, against one resting
        other = _buffer_stay(skeleton, c.other, c.step, placing=False)
        if acting is None and other is None:
            return None  # two fixed footprints: no buffer's choice
        if acting is not None and other is not None:
            seen.setdefault(acting, set())
            seen.setdefault(other, set())
            continue  # two buffers kept apart
        # one buffer against a footprint: the one resting, or the one released at the step
        stay, obj = (acting, c.other) if acting is not None else (other, c.object)
        assert stay is not None
        lits = seen.setdefault(stay, set())
        if obj in task.fixed:
            continue  # a fixed obstacle is in no state
        where = _location(step, obj) if acting is not None else step.role.location
        if not _fixed(where) or (where == "goal" and obj in task.region_goals):
            return None
        lits.add((location_atom(obj, where), True))
    if not seen or not _share_a_moment(skeleton, seen):
        return None
    found = (Stay(location_atom(o, "buffer"), frozenset(lits)) for (o, _), lits in seen.items())
    return tuple(sorted(found, key=lambda s: (s.during, sorted(s.seen))))


def _buffer_stay(skeleton: Skeleton, obj: str, step: int, placing: bool) -> tuple[str, int] | None:
    """The stay of ``obj`` in a buffer at ``step`` as ``(obj, step it was placed at)``: the
    acting object (``placing``) when the step puts it in a buffer, another one when it is in
    a buffer before the step; None when it is not in a buffer there."""
    steps = skeleton.steps
    if placing:
        return (obj, step) if steps[step].role == ActionRole(obj, "release", "buffer") else None
    if location_atom(obj, "buffer") not in steps[step].state:
        return None
    placed = step - 1
    while placed >= 0 and steps[placed].role != ActionRole(obj, "release", "buffer"):
        placed -= 1
    return None if placed < 0 else (obj, placed)


def _share_a_moment(skeleton: Skeleton, stays: dict[tuple[str, int], set[Literal_]]) -> bool:
    """Whether one state before a step lies in every stay (each from the state after its
    placement until the object leaves its buffer)."""
    steps = skeleton.steps
    first, last = 0, len(steps)
    for obj, placed in stays:
        during = location_atom(obj, "buffer")
        end = placed + 1
        while end < len(steps) and during in steps[end].state:
            end += 1
        first, last = max(first, placed + 1), min(last, end)
    return first < last


def _fixed(location: str) -> bool:
    """Start, goal, and ``on U``: stacks are only built at the goal and only taken apart where
    they stood, so an object on another is at a fixed place (and height) too."""
    return location in FIXED_LOCATIONS or support_in(location) is not None


def _at_region(task: GroundedTask, step: SkeletonStep, where: dict[str, str]) -> bool:
    """Whether the acting object or an involved one is at (or released at) a region goal."""
    at = {step.role.object: step.role.location, **where}
    return any(loc == "goal" and k in task.region_goals for k, loc in at.items())


def _location(step: SkeletonStep, obj: str) -> str:
    """Where ``obj`` is in the state before ``step``."""
    for atom in step.state:
        location = location_in(atom, obj)
        if location is not None:
            return location
    raise ValueError(f"{obj} has no location in the state before step {step.step}")
