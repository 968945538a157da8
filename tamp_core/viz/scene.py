"""The data of the HTML viewer: a problem, and a plan replayed step by step, as plain JSON.

Everything the page draws is decided here, in Python, where it can be tested without a
browser: the objects' parts and colours (the top-down drawings' own choice,
:func:`tamp_core.viz.topdown.face_colour`), the goals, the hand, and each object's 3-D pose
after every step. The page's script only turns this into meshes and moves them.

Poses are the plan's own (as the storyboard draws them): step ``k`` is the world after ``k``
actions, each object at ``[x, y, z, theta]`` with ``z`` its base height above the table top
(the top of what it stands on, for a stacked object). An object the hand holds stays where it
was grasped, at the height it was grasped from, until it is released.
"""

from __future__ import annotations

from typing import Any

from tamp_core.grounding import World
from tamp_core.model import Problem
from tamp_core.model.problem import BoxShape, CirclePart, CylinderShape, Object
from tamp_core.plan import Plan, PlanAction
from tamp_core.roles import ArmMotion
from tamp_core.viz.topdown import (
    REGION,
    action_title,
    face_colour,
    hand_colour,
    height_norm,
)

FORMAT = "tamp-viewer/1"
TABLE_THICKNESS = 0.05
"""Metres drawn below the table top (the SAPIEN scene's table is as thick)."""
HAND_HEIGHT = 0.04
"""Without an arm, how far above its highest primitive's bottom the hand is drawn."""
DIGITS = 6
"""Decimals kept per coordinate (a micrometre): the file stays small, the poses exact to the
validator's tolerance (1e-6 m)."""

Json = dict[str, Any]


def scene_data(problem: Problem, plan: Plan | None = None, arm: ArmMotion | None = None) -> Json:
    """The viewer's data for ``problem`` and, if given, ``plan`` (with ``arm``'s link poses
    along its trajectories): see the module's docstring for what each part means."""
    norm = height_norm(problem)
    return {
        "format": FORMAT,
        "problem": problem.name,
        "pipeline": plan.pipeline if plan is not None else None,
        "status": plan.status if plan is not None else None,
        "table": {
            "center": _r(problem.table.center),
            "size": _r(problem.table.size),
            "thickness": TABLE_THICKNESS,
        },
        "robot": {"base": _r(problem.robot.base)},
        "objects": [_object(obj, norm) for obj in problem.objects],
        "goals": _goals(problem),
        "hand": _hand(problem, arm),
        "steps": steps(problem, plan),
        "arm": _arm(arm),
    }


def steps(problem: Problem, plan: Plan | None) -> list[Json]:
    """Step 0 (the start) and one step per action: each object's pose after it, and the
    action's name, object, kind and hand pose (``[x, y, z, theta]``, z the fingertips': the
    grasp level above where the object stands when grasped, or is set down when released)."""
    world = World.initial(problem)
    out = [_step(problem, world, {}, None, 0.0)]
    lifted: dict[str, float] = {}  # the held object: the height it was grasped from
    for action in plan.actions if plan is not None else ():
        grasp = action.kind == "grasp"
        lifted = {action.object: world.bases(problem)[action.object]} if grasp else {}
        world = world.apply(action.grounded())
        base = lifted[action.object] if grasp else world.bases(problem)[action.object]
        level = problem.hand.grasp_level(problem.by_name[action.object])
        out.append(_step(problem, world, lifted, action, base + level))
    return out


def final_poses(problem: Problem, plan: Plan | None) -> dict[str, list[float]]:
    """Every object's ``[x, y, z, theta]`` at the end of ``plan``: the viewer's last step."""
    return steps(problem, plan)[-1]["poses"]


def _step(
    problem: Problem, world: World, lifted: dict[str, float], action: PlanAction | None, z: float
) -> Json:
    bases = {**world.bases(problem), **lifted}
    poses = {name: _r((x, y, bases[name], theta)) for name, (x, y, theta) in world.poses.items()}
    if action is None:
        return {"title": "start", "poses": poses, "action": None}
    x, y, theta = action.hand_pose
    return {
        "title": action_title(action),
        "poses": poses,
        "action": {
            "step": action.step,
            "name": action.name,
            "object": action.object,
            "kind": action.kind,
            "hand": _r((x, y, z, theta)),
        },
    }


def _object(obj: Object, norm) -> Json:
    """An object's parts in its own frame, each with its colour and height."""
    s = obj.shape
    if isinstance(s, BoxShape):
        parts = [_part("box", (0.0, 0.0), s.size[:2], s.size[2], obj, norm)]
    elif isinstance(s, CylinderShape):
        parts = [_part("cylinder", (0.0, 0.0), (s.radius,), s.height, obj, norm)]
    else:
        parts = [
            _part(
                "cylinder" if isinstance(p, CirclePart) else "box",
                p.center,
                (p.radius,) if isinstance(p, CirclePart) else p.size,
                p.height,
                obj,
                norm,
            )
            for p in s.parts
        ]
    return {"name": obj.name, "movable": obj.movable, "height": obj.height, "parts": parts}


def _part(kind: str, center, extent, height: float, obj: Object, norm) -> Json:
    part: Json = {"kind": kind, "center": _r(center), "height": height}
    part["size" if kind == "box" else "radius"] = _r(extent) if kind == "box" else extent[0]
    part["colour"] = face_colour(obj, height, norm)
    return part


def _goals(problem: Problem) -> list[Json]:
    """A pose goal: each member's pose (a stack's stacked up from its bottom's pose), drawn
    as the object's outline there; a region goal: its rectangle on the table."""
    out: list[Json] = []
    for goal in problem.goals:
        if goal.region is not None:
            r = goal.region.rect
            out.append(
                {
                    "kind": "region",
                    "object": goal.bottom,
                    "rect": _r((r.cx, r.cy, r.w, r.d)),
                    "colour": REGION,
                }
            )
            continue
        assert goal.pose is not None
        z = 0.0
        for name in goal.members:
            x, y, theta = goal.pose
            out.append({"kind": "pose", "object": name, "pose": _r((x, y, z, theta))})
            z += problem.by_name[name].height
    return out


def _hand(problem: Problem, arm: ArmMotion | None) -> Json:
    """The hand's primitives in its own frame (z up from the fingertips), each from its
    ``bottom`` to ``top``: the arm's flange, or a token height without an arm."""
    prims = problem.hand.primitives
    top = arm.flange_height if arm is not None else max((p.bottom for p in prims), default=0.0)
    top += 0.0 if arm is not None else HAND_HEIGHT
    return {
        "top": round(top, DIGITS),
        "primitives": [
            {
                "name": p.name,
                "kind": "box" if p.type == "box" else "cylinder",
                "center": _r(p.center),
                **({"size": _r(p.size)} if p.size is not None else {"radius": p.radius}),
                "bottom": p.bottom,
                "colour": hand_colour(problem.hand, p),
            }
            for p in prims
        ],
    }


def _arm(arm: ArmMotion | None) -> Json | None:
    if arm is None:
        return None
    return {
        "robot": arm.robot,
        "links": list(arm.links),
        "parents": list(arm.parents),
        "tcp": arm.tcp,
        "frames": [[[list(pose) for pose in frame] for frame in action] for action in arm.frames],
    }


def _r(values) -> list[float]:
    return [round(float(v), DIGITS) for v in values]
