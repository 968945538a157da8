"""The skeletons ``check_grounder`` runs a grounder on: feasible ones, each with a certificate,
and infeasible ones, each proven.

Small scenes on the OP table with the OP hand, built so that what is feasible is feasible with
room to spare (so conservative models, such as circles covering boxes, agree), and what is
infeasible is so at fixed poses only: a grasp blocked in both hand orientations, a goal taken
by an object that stays. The infeasible skeletons have no buffer placement, so every grounding
of them is one of finitely many hand turns, and tamp-core's own tests try them all; the feasible
ones carry the hand poses of a grounding the validator accepts.

- ``clear``: a target and its free goal;
- ``blocked``: a 30 mm target between two 40 mm blocks that stop the fingers in either turn
  (shorter than the palm's lowest point, so only the fingers meet them): picking the target
  first is infeasible, moving ``b1`` away first is feasible;
- ``goal-taken``: an object stands on the target's goal: placing the target there first is
  infeasible, moving the object to a buffer first is feasible;
- ``blocked-circle``: ``blocked`` with cylinders and the circle hand of ``op --shape circle``;
- ``tower``: stacking (domain ``tower``): ``t2`` onto ``t1`` at the goal, and the same with
  ``t2`` blocked as in ``blocked``;
- ``tower-seed3``: ``tamp generate tower --seed 3`` and the 14-action skeleton of its generator's
  certificate (three buffers, an unstack, two stacks): a real family instance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Any

from tamp_core.domains import GroundedTask, ground
from tamp_core.grounding import GroundedStep, Grounding, World
from tamp_core.model import Pose, Problem
from tamp_core.model.problem import problem_from_dict
from tamp_core.skeleton import Skeleton

Data = dict[str, Any]
"""A problem's part as plain data, as its YAML holds it."""

QUARTER = math.pi / 2


@dataclass(frozen=True)
class Case:
    """A problem and a skeleton of it, and whether a grounding exists."""

    name: str
    problem: Problem
    actions: tuple[str, ...]
    feasible: bool
    why: str
    """What the case exercises, or why no grounding exists."""
    certificate: tuple[Pose, ...] | None = None
    """For a feasible case, the hand pose of each step of a grounding the validator accepts."""
    tags: frozenset[str] = field(default_factory=frozenset)
    """``box``, ``circle``, ``stacking``, ``buffer``, ``long``: to pick cases by what they need."""

    @property
    def task(self) -> GroundedTask:
        return _task(self.problem)

    @cached_property
    def skeleton(self) -> Skeleton:
        return Skeleton.from_actions(self.task, list(self.actions))

    def grounding(self, hand_poses: tuple[Pose, ...] | None = None) -> Grounding:
        """The grounding with these hand poses (default: the certificate): each object pose is
        where the hand puts the object, as the contract asks."""
        hands = hand_poses if hand_poses is not None else self.certificate
        assert hands is not None and len(hands) == len(self.actions)
        world, steps = World.initial(self.problem), []
        for sk, hand in zip(self.skeleton.steps, hands, strict=True):
            obj, kind = sk.role.object, sk.role.kind
            pose = world.poses[obj] if kind == "grasp" else world.released_pose(obj, hand)
            step = GroundedStep(sk.step, sk.action.name, obj, kind, sk.role.location, hand, pose)
            world = world.apply(step)
            steps.append(step)
        return Grounding(tuple(steps))

    def __str__(self) -> str:
        return f"{self.name} [{', '.join(self.actions)}]"


_TASKS: dict[int, tuple[Problem, GroundedTask]] = {}


def _task(problem: Problem) -> GroundedTask:
    """The grounded task of a corpus problem, grounded once (problems are not hashable)."""
    if id(problem) not in _TASKS:
        _TASKS[id(problem)] = (problem, ground(problem))
    return _TASKS[id(problem)][1]


def corpus(exclude: frozenset[str] | set[str] = frozenset()) -> list[Case]:
    """Every case, except those with a tag in ``exclude`` (e.g. ``{"stacking", "long"}``)."""
    return [c for c in _cases() if not c.tags & set(exclude)]


@cache
def _cases() -> tuple[Case, ...]:
    return (*_op_cases("box"), *_op_cases("circle"), *_tower_cases())


def _scene(
    objects: list[Data], goals: list[Data], name: str, circle: bool = False, domain: str = "op"
) -> Problem:
    from tamp_core.families.op import HAND, HAND_CIRCLES, ROBOT, TABLE

    return problem_from_dict(
        {
            "name": name,
            "domain": domain,
            "table": TABLE,
            "robot": ROBOT,
            "hand": HAND_CIRCLES if circle else HAND,
            "objects": objects,
            "goals": goals,
        },
        f"<check_grounder case {name}>",
    )


def _shape(circle: bool, width: float, height: float) -> Data:
    if circle:
        return {"type": "cylinder", "radius": width / 2, "height": height}
    return {"type": "box", "size": [width, width, height]}


def _object(name: str, circle: bool, width: float, height: float, xy: tuple[float, float]) -> Data:
    return {"name": name, "shape": _shape(circle, width, height), "start": [*xy, 0.0]}


FINGER = 0.0485
"""How far the OP hand's fingers are from its centre: a block there stops one grasp turn."""


def _blockers(circle: bool, x: float, y: float) -> list[Data]:
    """Two 20 mm wide, 40 mm tall blocks at the fingers of both turns of a grasp at (x, y)."""
    return [
        _object("b1", circle, 0.02, 0.04, (x + FINGER, y)),
        _object("b2", circle, 0.02, 0.04, (x, y + FINGER)),
    ]


def _op_cases(shape: str) -> list[Case]:
    circle = shape == "circle"
    suffix = "-circle" if circle else ""
    tags = frozenset({shape})
    target = _object("target", circle, 0.03, 0.03, (0.45, 0.0))
    goal = [{"object": "target", "pose": [0.3, 0.2, 0.0]}]
    direct = ("pick(target)", "place(target)")
    blocked = _scene([target, *_blockers(circle, 0.45, 0.0)], goal, f"blocked{suffix}", circle)
    cases = [
        Case(
            f"blocked{suffix}",
            blocked,
            direct,
            False,
            "b1 stops a finger with the hand at 0, b2 at a quarter turn: the target cannot be "
            "grasped where it stands",
        ),
        Case(
            f"blocked{suffix}",
            blocked,
            ("pick(b1)", "place-buffer(b1)", *direct),
            True,
            "with b1 in a buffer the target is grasped at turn 0",
            (
                (0.45 + FINGER, 0.0, QUARTER),
                (0.25, -0.2, QUARTER),
                (0.45, 0.0, 0.0),
                (0.3, 0.2, 0.0),
            ),
            tags | {"buffer"},
        ),
    ]
    if circle:
        return cases
    far = _object("b1", circle, 0.04, 0.08, (0.6, -0.15))
    clear = _scene([target, far], goal, "clear")
    taken = _scene([target, _object("b3", circle, 0.04, 0.05, (0.3, 0.2))], goal, "goal-taken")
    return [
        Case(
            "clear", clear, direct, True, "nothing in the way", ((0.45, 0, 0), (0.3, 0.2, 0)), tags
        ),
        *cases,
        Case("goal-taken", taken, direct, False, "b3 stands on the target's goal and stays"),
        Case(
            "goal-taken",
            taken,
            ("pick(b3)", "place-buffer(b3)", *direct),
            True,
            "b3 moves to a buffer, then the target to its goal",
            ((0.3, 0.2, 0.0), (0.6, -0.2, 0.0), (0.45, 0.0, 0.0), (0.3, 0.2, 0.0)),
            tags | {"buffer"},
        ),
    ]


def _tower_cases() -> list[Case]:
    t1 = _object("t1", False, 0.04, 0.03, (0.35, -0.15))
    t2 = _object("t2", False, 0.04, 0.03, (0.55, -0.15))
    goal = [{"stack": ["t1", "t2"], "pose": [0.45, 0.15, 0.0]}]
    actions = ("pick(t1)", "place(t1)", "pick(t2)", "stack(t2, t1)")
    free = _scene([t1, t2], goal, "tower", domain="tower")
    blocked = _scene(
        [t1, t2, *_blockers(False, 0.55, -0.15)], goal, "tower-blocked", domain="tower"
    )
    hands = ((0.35, -0.15, 0.0), (0.45, 0.15, 0.0), (0.55, -0.15, 0.0), (0.45, 0.15, 0.0))
    tags = frozenset({"box", "stacking"})
    return [
        Case("tower", free, actions, True, "t1 to the goal, t2 stacked on it", hands, tags),
        Case(
            "tower-blocked",
            blocked,
            actions,
            False,
            "t2 cannot be grasped where it stands",
            None,
            tags,
        ),
        _tower_seed3(),
    ]


def _tower_seed3() -> Case:
    from tamp_core.families.tower import TowerFamily, certificate

    problem = TowerFamily().generate(None, 3)
    steps = certificate(problem, 3)
    assert steps is not None, "the tower generator certifies every instance it returns"
    return Case(
        "tower-seed3",
        problem,
        tuple(s.action for s in steps),
        True,
        "tamp generate tower --seed 3 with its generator's certificate",
        tuple(s.hand_pose for s in steps),
        frozenset({"box", "stacking", "buffer", "long"}),
    )
