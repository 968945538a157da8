"""The execution check: replay a plan's joint trajectories in SAPIEN physics.

Collision checks say the motions are free; physics says whether the plan *does* what it claims.
The arm follows each trajectory with stiff joint drives (gravity compensated, as a real
controller would); a grasp welds the object to the hand with a stiff 6-D drive at the pose it
has when the hand closes, a release removes the weld. Objects are dynamic bodies with gravity
and friction, so anything the arm or a carried object bumps moves. At the end every object's
pose is compared with where the grounding says it must be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tamp_core.grounding import World
from tamp_core.model import Pose, Problem
from tamp_core.plan import Plan
from tamp_sim_sapien.robot import HAND_LINK, Arm
from tamp_sim_sapien.scene import ArmScene
from tamp_sim_sapien.sim import sapien

PLACED_TOL_M = 0.005
"""A moved object must end within this distance of its grounded pose."""
UNTOUCHED_TOL_M = 0.002
"""An object the plan never moves must stay within this distance of its start."""
YAW_TOL = 0.05
"""Radians, for objects with a box part (modulo a half turn, under which a box is the same)."""
JOINT_SPEED = 1.0
"""rad/s of the fastest joint while following a trajectory."""
SETTLE_S = 0.3
"""Seconds the scene is left alone before the first and after every grasp or release."""
ARM_DRIVE = (1e6, 2000.0)
"""(stiffness, damping) in acceleration mode: about 1000 rad/s bandwidth, critically damped.
At a tenth of that (1e5, 630) the arm lagged up to ~2 mm where a trajectory turns, enough to
push a block the plan places flush against the palm (Panda, OP-3 seed 8: 5.6 mm); here the
worst final error over the Panda's OP-3 seeds 0-9 is 0.3 mm, over Tower seeds 0-9 0.2 mm."""
WELD_DRIVE = (1e4, 200.0)


@dataclass(frozen=True)
class ObjectError:
    name: str
    moved: bool
    """Whether the plan moves it (else it must stay where it started)."""
    expected: Pose
    final: tuple[float, float, float]
    position_m: float
    yaw_rad: float | None
    ok: bool

    def __str__(self) -> str:
        yaw = "" if self.yaw_rad is None else f", yaw {self.yaw_rad:.3f} rad"
        role = "placed" if self.moved else "untouched"
        verdict = "ok" if self.ok else "FAIL"
        return f"{self.name} ({role}): {self.position_m * 1000:.2f} mm{yaw} {verdict}"


@dataclass(frozen=True)
class Execution:
    ok: bool
    objects: tuple[ObjectError, ...]
    simulated_s: float


def expected_poses(
    problem: Problem, plan: Plan
) -> tuple[dict[str, Pose], dict[str, float], set[str]]:
    """Where every object must end (pose and base height), and which objects the plan moves."""
    world = World.after(problem, (a.grounded() for a in plan.actions))
    return world.poses, world.bases(problem), {a.object for a in plan.actions}


class Replay:
    """One physics replay of a plan in a fresh scene."""

    def __init__(
        self, problem: Problem, arm: Arm, flange_height: float, table_height: float
    ) -> None:
        self.scene = ArmScene(problem, arm, flange_height, table_height, physics=True)
        self.problem = problem
        self.robot = self.scene.robot
        self.hand = next(link for link in self.robot.get_links() if link.name == HAND_LINK)
        for joint in self.robot.get_active_joints():
            joint.set_drive_properties(*ARM_DRIVE, mode="acceleration")
        home = np.array(arm.home)
        self.robot.set_qpos(home)
        self._drive(home, np.zeros_like(home))
        self.weld: sapien.physx.PhysxDriveComponent | None = None
        self.steps = 0

    def _drive(self, q: np.ndarray, v: np.ndarray) -> None:
        for joint, target, speed in zip(self.robot.get_active_joints(), q, v, strict=True):
            joint.set_drive_target(float(target))
            joint.set_drive_velocity_target(float(speed))

    def _step(self, n: int = 1) -> None:
        for _ in range(n):
            self.scene.scene.step()
        self.steps += n

    def settle(self) -> None:
        self._step(int(SETTLE_S / self.scene.scene.timestep))

    def follow(self, trajectory: np.ndarray) -> None:
        """Drive the arm through the waypoints at ``JOINT_SPEED``, linearly between them."""
        dt = self.scene.scene.timestep
        for a, b in zip(trajectory[:-1], trajectory[1:], strict=True):
            duration = max(float(np.max(np.abs(b - a))) / JOINT_SPEED, dt)
            n = max(int(math.ceil(duration / dt)), 1)
            velocity = (b - a) / (n * dt)
            for i in range(1, n + 1):
                self._drive(a + (b - a) * (i / n), velocity)
                self._step()
        self._drive(trajectory[-1], np.zeros(len(trajectory[-1])))

    def grasp(self, name: str) -> None:
        """Weld ``name`` to the hand where it is now."""
        body = self.scene.bodies[name]
        relative = self.hand.entity_pose.inv() * body.pose
        self.weld = self.scene.scene.create_drive(self.hand, relative, body, sapien.Pose())
        for axis in ("x", "y", "z"):
            getattr(self.weld, f"set_drive_property_{axis}")(*WELD_DRIVE, mode="acceleration")
        self.weld.set_drive_property_slerp(*WELD_DRIVE, mode="acceleration")
        self.weld.set_drive_target(sapien.Pose())

    def release(self) -> None:
        if self.weld is not None:
            self.weld.entity.remove_component(self.weld)
            self.weld = None

    def final(self, name: str) -> tuple[float, float, float]:
        """(x, y, z) of an object's frame (the centre of its footprint at its bottom)."""
        p = self.scene.bodies[name].pose.p
        return float(p[0]), float(p[1]), float(p[2])

    def yaw(self, name: str) -> float:
        w, x, y, z = self.scene.bodies[name].pose.q
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def replay(
    problem: Problem, plan: Plan, arm: Arm, flange_height: float, table_height: float
) -> Execution:
    """Run ``plan``'s trajectories in physics and measure every object's final pose error."""
    missing = [a.step for a in plan.actions if not a.trajectory]
    if missing:
        raise ValueError(f"actions {missing} have no joint trajectory to execute")
    sim = Replay(problem, arm, flange_height, table_height)
    sim.settle()
    for action in plan.actions:
        sim.follow(np.array(action.trajectory, dtype=float))
        sim.settle()
        if action.kind == "grasp":
            sim.grasp(action.object)
        else:
            sim.release()
        sim.settle()
    expected, bases, moved = expected_poses(problem, plan)
    errors = tuple(
        _error(sim, problem, name, expected[name], name in moved, table_height + bases[name])
        for name in expected
    )
    return Execution(all(e.ok for e in errors), errors, sim.steps * sim.scene.scene.timestep)


def _error(
    sim: Replay, problem: Problem, name: str, expected: Pose, moved: bool, z: float
) -> ObjectError:
    """How far ``name`` ended from ``expected`` with its bottom at height ``z``."""
    final = sim.final(name)
    position = math.dist(final, (expected[0], expected[1], z))
    yaw_error = None
    if problem.by_name[name].has_box:
        d = (sim.yaw(name) - expected[2]) % math.pi
        yaw_error = min(d, math.pi - d)
    tol = PLACED_TOL_M if moved else UNTOUCHED_TOL_M
    ok = position <= tol and (yaw_error is None or yaw_error <= YAW_TOL)
    return ObjectError(name, moved, expected, final, position, yaw_error, ok)
