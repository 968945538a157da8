"""The motions of one grounded step: top-down approach, straight descent, transit or transfer.

Every grasp or release is reached the same way: the tool comes to a pre-pose above the step's
hand pose, at least ``approach`` metres up and high enough that the step's object, hanging from
the fingers, clears the top of every other object (stacks included) by ``clearance`` metres;
then it moves straight down (a Cartesian line solved by IK at
1 cm intervals, each solution seeded by the one above so the arm never reconfigures on the
way); after the step it goes straight back up along the same line. Between two pre-poses, OMPL
plans a joint path with whatever the hand holds attached, unless the straight joint-space
segment is already free (the common case above a table: it is what simplification returns). The trajectory of step ``t`` is
therefore: ascent after step ``t-1`` (from HOME for the first), the planned path, the descent
to step ``t``; all of it is checked in the world as it is before step ``t``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from tamp_core.grounding import GroundedStep, World, support_in
from tamp_sim_sapien.ik import seeds, top_down
from tamp_sim_sapien.planning import densify, plan_path
from tamp_sim_sapien.scene import ArmScene, Contact, yaw
from tamp_sim_sapien.sim import sapien

LINE_STEP = 0.01
"""Metres between IK solutions along a descent."""
DENSE_BOTTOM = 4
"""Waypoints at the bottom of a descent (3 cm) checked at the full joint resolution."""
MAX_JUMP = 0.25
"""Radians a joint may turn between two IK solutions 1 cm apart; more is a reconfiguration."""


@dataclass(frozen=True)
class Failure:
    """Why a step's motion is impossible, and the objects in the way (for feedback)."""

    reason: str
    objects: tuple[str, ...] = ()
    timed_out: bool = False


@dataclass(frozen=True)
class Approach:
    """A step's descent: joint configurations from the pre-pose down to the hand pose."""

    line: np.ndarray

    @property
    def pre(self) -> np.ndarray:
        return self.line[0]

    @property
    def at(self) -> np.ndarray:
        return self.line[-1]


@dataclass(frozen=True)
class Settings:
    planner: str
    time_limit_s: float
    resolution: float
    simplify: bool
    approach_m: float
    clearance_m: float
    seed: int | None = None


def coarse_to_fine(configurations: np.ndarray) -> np.ndarray:
    """The same configurations, ends first, then ever finer midpoints (bisection order): a
    blocked path is found blocked after a few checks, a free one costs the same."""
    n = len(configurations)
    if n <= 2:
        return configurations
    order, seen = [0, n - 1], {0, n - 1}
    spans = [(0, n - 1)]
    while spans:
        finer = []
        for lo, hi in spans:
            if hi - lo > 1:
                mid = (lo + hi) // 2
                if mid not in seen:
                    seen.add(mid)
                    order.append(mid)
                finer += [(lo, mid), (mid, hi)]
        spans = finer
    return configurations[order]


def _contacts(contacts: list[Contact]) -> tuple[str, tuple[str, ...]]:
    objects = tuple(dict.fromkeys(o for c in contacts for o in c.objects))
    return str(contacts[0]), objects


class StepMotions:
    """Plans and checks the motions of grounded steps in one :class:`ArmScene`."""

    def __init__(self, scene: ArmScene, settings: Settings) -> None:
        self.scene, self.settings = scene, settings
        self.home = np.array(scene.arm.home)
        self.bounds = list(scene.arm.chain.limits)
        self.bases: dict[str, float] = {}

    # -- the world -------------------------------------------------------------------------

    def enter(self, world: World, step: GroundedStep | None = None) -> None:
        """Put the scene in ``world``: objects at their poses and heights, the held one on the
        tool. The objects the last step lifted from or set down on, and those ``step`` will,
        are resting: the hand and a carried object touch them as they touch the table."""
        self.bases = world.bases(self.scene.problem)
        self.scene.hold(None)
        self.scene.place(world.poses, self.bases)
        if world.held is not None:
            name, _ = world.held
            self.scene.hold(name, self._held_offset(world, name))
        steps = [*world.history[-1:], *([step] if step is not None else [])]
        self.scene.resting = frozenset(
            below for s in steps if (below := support_in(s.location)) is not None
        )

    def _held_offset(self, world: World, name: str) -> sapien.Pose:
        """The held object's pose in the tool frame, from the step that grasped it."""
        grasp = next((s for s in reversed(world.history) if s.object == name), None)
        obj_pose = world.poses[name]
        if grasp is not None and grasp.kind == "grasp":
            hx, hy, htheta = grasp.hand_pose
        else:
            assert world.held is not None
            hx, hy, htheta = obj_pose[0], obj_pose[1], world.held[1]
        level = self.scene.problem.hand.grasp_level(self.scene.problem.by_name[name])
        dx, dy = obj_pose[0] - hx, obj_pose[1] - hy
        c, s = math.cos(-htheta), math.sin(-htheta)
        local = [c * dx - s * dy, s * dx + c * dy, -level]
        return sapien.Pose(local, yaw(obj_pose[2] - htheta))

    # -- one step --------------------------------------------------------------------------

    def approach(self, step: GroundedStep, near: np.ndarray | None = None) -> Approach | Failure:
        """The descent to ``step``'s hand pose, checked for collisions in the current world."""
        x, y, theta = step.hand_pose
        problem = self.scene.problem
        level = problem.hand.grasp_level(problem.by_name[step.object])
        bottom = self._base_at(step)
        z = self.scene.table_height + bottom + level
        tallest = max(
            (self.bases[o.name] + o.height for o in problem.objects if o.name != step.object),
            default=0.0,
        )
        high = max(self.settings.approach_m, tallest + self.settings.clearance_m - bottom)
        base = problem.robot.base
        tries = seeds(self.scene.arm, math.atan2(y - base[1], x - base[0]) - base[2])
        if near is not None:
            tries.insert(0, near)
        first: Failure | None = None
        # high above everything first (transits then go straight); near the edge of the
        # workspace that may be out of reach, and a lower pre-pose leaves the rest to OMPL
        for rise in dict.fromkeys((high, self.settings.approach_m)):
            for seed in tries:
                result = self._line(x, y, z, rise, theta, seed, step)
                if isinstance(result, Approach):
                    return result
                first = first or result
        assert first is not None
        return first

    def _base_at(self, step: GroundedStep) -> float:
        """The height above the table of the step's object's bottom at the step: where it
        stands (grasp), or the top of what it is set down on (release)."""
        if step.kind == "grasp":
            return self.bases[step.object]
        below = support_in(step.location)
        if below is None:
            return 0.0
        return self.bases[below] + self.scene.problem.by_name[below].height

    def _line(
        self,
        x: float,
        y: float,
        z: float,
        rise: float,
        theta: float,
        seed: np.ndarray,
        step: GroundedStep,
    ) -> Approach | Failure:
        """IK down the vertical line from ``z + rise`` to ``z``, one solution per centimetre."""
        n = max(int(math.ceil(rise / LINE_STEP)), 1)
        kin = self.scene.kinematics
        line = []
        q = seed
        for i in range(n + 1):
            height = z + rise * (1 - i / n)
            q_next = kin.solve(top_down(x, y, height, theta), [q])
            if q_next is None or (line and np.max(np.abs(q_next - line[-1])) > MAX_JUMP):
                where = "pre-" + step.kind if i == 0 else step.kind
                return Failure(
                    f"no IK solution for the {where} of {step.object} at "
                    f"({x:.3f}, {y:.3f}, {height:.3f}) m, theta {theta:.2f}"
                )
            line.append(q_next)
            q = q_next
        path = np.array(line)
        blocked = self.check_line(path, f"descent to the {step.kind} of {step.object} blocked")
        return blocked or Approach(path)

    def check_line(self, line: np.ndarray, what: str) -> Failure | None:
        """A collision along a descent ``line`` (pre-pose first), if any.

        Along a top-down line the tool only translates vertically, and the hand and a held
        object are vertical prisms among vertical prisms standing on the table: whatever they
        touch at one height they touch lower down too, so the IK waypoints (every
        ``LINE_STEP``) sample the upper part of the line as well as the joint resolution would,
        for a third of the checks. The last ``DENSE_BOTTOM`` waypoints, where the hand is
        among the objects and the table, are checked at the full resolution. The bottom goes
        first, upwards: that is where a descent is blocked, so a blocked one costs a check or
        two."""
        split = max(len(line) - DENSE_BOTTOM, 0)
        bottom = densify(line[max(split - 1, 0) :], self.settings.resolution)
        upper = line[: max(split - 1, 0)]
        return self._first(np.vstack([bottom[::-1], upper[::-1]]), what)

    def check(self, path: np.ndarray, what: str) -> Failure | None:
        """A collision along ``path`` (interpolated at the resolution), if any."""
        return self._first(coarse_to_fine(densify(path, self.settings.resolution)), what)

    def sweep(self, a: np.ndarray, b: np.ndarray, what: str) -> Failure | None:
        """A collision along the straight segment from ``a`` to ``b``, if any: configurations
        at most the resolution apart, and further only where a contact-free check proves the
        gap free (:mod:`tamp_sim_sapien.sweep`)."""
        delta = b - a
        length = float(np.linalg.norm(delta))
        reach = self.scene.reach()
        speed = float(reach @ np.abs(delta)) if reach is not None else math.inf
        step = self.settings.resolution / length if length > 0 else 1.0
        t = 0.0
        while True:
            blocked = self._first((a + t * delta)[None, :], what)
            if blocked is not None or t >= 1.0:
                return blocked
            proven = self.scene.clearance / speed if speed > 0 else 1.0
            t = min(1.0, t + max(step, proven))

    def _first(self, configurations: np.ndarray, what: str) -> Failure | None:
        for q in configurations:
            contacts = self.scene.collisions(q)
            if contacts:
                first, objects = _contacts(contacts)
                return Failure(f"{what}: {first}", objects)
        return None

    def connect(self, start: np.ndarray, goal: np.ndarray, deadline: float) -> np.ndarray | Failure:
        """A planned joint path between two pre-poses in the current world, both already
        checked there (the top of the last ascent, or home, and the top of the next descent)."""
        if self.sweep(start, goal, "direct") is None:
            return np.array([start, goal])  # nothing in the way: no search needed
        left = deadline - time.monotonic()
        limit = min(self.settings.time_limit_s, left)
        if limit <= 0:
            return Failure("the deadline passed before planning", timed_out=True)
        s = self.settings
        result = plan_path(
            start,
            goal,
            self.bounds,
            self.scene.free,
            limit,
            s.planner,
            s.resolution,
            s.simplify,
            s.seed,
        )
        if result.path is None:
            timed_out = limit < s.time_limit_s
            return Failure(f"no path within {limit:.1f} s ({s.planner})", timed_out=timed_out)
        return result.path
