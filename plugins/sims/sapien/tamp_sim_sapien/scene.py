"""The SAPIEN scene of a problem: table, objects as boxes and cylinders, the arm with its hand.

Obstacles are static bodies because PhysX reports no contacts between static or kinematic
bodies and an articulation's links; a carried object is a dynamic twin without gravity whose
pose follows the tool. A collision check sets the joint positions, steps the physics once (which
runs collision detection) and reads the contacts: 10-20 k checks per second on one core.

Frames: the world is the problem's frame; z = 0 is the robot base's mounting plane and the
table top is ``table_height`` above it. An object's frame sits at the centre of the bottom of
its footprint, so an object pose ``(x, y, theta)`` with base height ``b`` (0 on the table, the
top of its support when stacked) is the world pose ``(x, y, table_height + b)`` turned by theta.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from tamp_core.model import Pose, Problem
from tamp_core.model.problem import (
    BoxPart,
    BoxShape,
    CirclePart,
    CylinderShape,
    Object,
    stack_bases,
)
from tamp_sim_sapien.ik import Kinematics
from tamp_sim_sapien.robot import HAND_LINK, TCP_LINK, Arm, robot_files
from tamp_sim_sapien.sim import cpu_scene, sapien

TABLE = "table"
TABLE_THICKNESS = 0.05
TOUCH = 1e-3
"""Metres of penetration allowed against the table, and between a carried object (or the
hand) and the object it is lifted from or set down on: fingertips at table level and an object
resting on it touch the table by construction (PhysX reports such contacts at ~0), and so does
a block on its support."""
EPSILON = 1e-4
"""Penetration below which a contact is numerical noise, not a collision."""
PHYSICS_INSET = 5e-4
"""Metres by which physics shrinks every object's sides. Grounders may place objects flush
(Assumption 1 allows touching); sub-millimetre tracking errors would then make flush boxes
interpenetrate, and PhysX would push them apart violently, which says nothing about the plan."""
_ZERO = np.zeros(3)
_CYLINDER_UP = sapien.Pose(q=[math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])
"""PhysX cylinders lie along x; this turns one upright."""


def object_entity(name: str) -> str:
    return f"object:{name}"


def held_entity(name: str) -> str:
    return f"held:{name}"


def entity_object(entity: str) -> str | None:
    """The problem object an entity name stands for, if any."""
    for prefix in ("object:", "held:"):
        if entity.startswith(prefix):
            return entity.removeprefix(prefix)
    return None


@dataclass(frozen=True)
class Contact:
    a: str
    b: str
    separation: float

    @property
    def objects(self) -> tuple[str, ...]:
        """Problem objects in this contact (the table and the arm are not objects)."""
        return tuple(o for o in (entity_object(self.a), entity_object(self.b)) if o)

    def __str__(self) -> str:
        return f"{self.a} touches {self.b} ({-self.separation * 1000:.1f} mm deep)"


def object_parts(obj: Object) -> list[tuple[str, tuple[float, float], tuple[float, ...], float]]:
    """(kind, centre, extent, height) of each part in the object's frame: a box's extent is its
    width and depth, a cylinder's its radius."""
    s = obj.shape
    if isinstance(s, BoxShape):
        return [("box", (0.0, 0.0), (s.size[0], s.size[1]), s.size[2])]
    if isinstance(s, CylinderShape):
        return [("cylinder", (0.0, 0.0), (s.radius,), s.height)]
    out: list[tuple[str, tuple[float, float], tuple[float, ...], float]] = []
    for p in s.parts:
        if isinstance(p, BoxPart):
            out.append(("box", p.center, p.size, p.height))
        else:
            assert isinstance(p, CirclePart)
            out.append(("cylinder", p.center, (p.radius,), p.height))
    return out


def yaw(theta: float) -> list[float]:
    """The quaternion (w, x, y, z) of a turn by ``theta`` about the vertical."""
    return [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]


CHECK_SOLVER_ITERATIONS = (1, 0)
"""(position, velocity) solver iterations of the arm in a collision-check scene: a check needs
the contacts of one step, not its dynamics, and the default (10, 1) makes the step ~1.6x slower."""
CHECK_CONTACT_OFFSET = 0.002
"""Metres within which PhysX generates contacts in a collision-check scene: only penetrations
matter there, and fewer near-contacts make a check ~1.5x faster than the default 1 cm."""


@contextmanager
def contact_offset(offset: float | None) -> Iterator[None]:
    """Shapes created inside get this contact offset (PhysX fixes it at shape creation)."""
    config = sapien.physx.get_shape_config()
    default = config.contact_offset
    if offset is not None:
        config.contact_offset = offset
        sapien.physx.set_shape_config(config)
    try:
        yield
    finally:
        config.contact_offset = default
        sapien.physx.set_shape_config(config)


class ArmScene:
    """A problem's scene with the arm; objects move with :meth:`place` and :meth:`hold`."""

    def __init__(
        self,
        problem: Problem,
        arm: Arm,
        flange_height: float,
        table_height: float = 0.0,
        physics: bool = False,
        visuals: bool = False,
    ) -> None:
        self.problem, self.arm, self.table_height = problem, arm, table_height
        self.physics = physics
        self.scene = cpu_scene()
        self.files = robot_files(arm, problem.hand, flange_height, visuals)
        self.resting: frozenset[str] = frozenset()
        """Objects the carried object and the hand may touch as they touch the table (by
        ``TOUCH``): what the carried object is lifted from or set down on."""
        start = problem.start_poses
        bases = stack_bases(problem, problem.start_supports)
        with contact_offset(None if physics else CHECK_CONTACT_OFFSET):
            self._table()
            self.robot = self._robot()
            self.bodies = {
                o.name: self._object(o, physics, self.object_pose(start[o.name], bases[o.name]))
                for o in problem.objects
            }
            self._twins: dict[str, sapien.Entity] = {}
            self._twin_bodies: dict[str, sapien.physx.PhysxRigidDynamicComponent] = {}
            if not physics:
                for o in problem.objects:
                    self._twin(o.name)
        self.held: str | None = None
        self._held_offset = sapien.Pose()
        if not physics:
            self.robot.set_solver_position_iterations(CHECK_SOLVER_ITERATIONS[0])
            self.robot.set_solver_velocity_iterations(CHECK_SOLVER_ITERATIONS[1])

    # -- building -------------------------------------------------------------------------

    def _table(self) -> None:
        t = self.problem.table
        builder = self.scene.create_actor_builder()
        half = (t.size[0] / 2, t.size[1] / 2, TABLE_THICKNESS / 2)
        builder.add_box_collision(half_size=half)
        builder.set_initial_pose(
            sapien.Pose([t.center[0], t.center[1], self.table_height - TABLE_THICKNESS / 2])
        )
        builder.build_static(TABLE)

    def _robot(self) -> sapien.physx.PhysxArticulation:
        robot = load_robot(self.scene, self.files.urdf, self.files.srdf)
        self.base_pose = place_robot(robot, self.arm, self.problem)
        for link in robot.get_links():
            link.disable_gravity = True  # checks need no gravity; physics compensates it
        names = tuple(j.name for j in robot.get_active_joints())
        if names != self.arm.chain.joints:
            raise RuntimeError(f"{self.arm.name}: SAPIEN moves joints {names}, not the chain's")
        links = [link.name for link in robot.get_links()]
        self.link_names = links
        self.kinematics = Kinematics(
            robot.create_pinocchio_model(), links.index(TCP_LINK), self.arm, self.base_pose
        )
        return robot

    def _object(
        self, obj: Object, dynamic: bool, pose: sapien.Pose, name: str | None = None
    ) -> sapien.Entity:
        builder = self.scene.create_actor_builder()
        inset = PHYSICS_INSET if self.physics else 0.0
        for kind, (cx, cy), extent, height in object_parts(obj):
            local = sapien.Pose([cx, cy, height / 2])
            if kind == "box":
                half = (extent[0] / 2 - inset, extent[1] / 2 - inset, height / 2)
                builder.add_box_collision(local, half_size=half)
            else:
                builder.add_cylinder_collision(
                    local * _CYLINDER_UP, radius=extent[0] - inset, half_length=height / 2
                )
        builder.set_initial_pose(pose)
        entity_name = name or object_entity(obj.name)
        return builder.build(entity_name) if dynamic else builder.build_static(entity_name)

    # -- moving things ----------------------------------------------------------------------

    def object_pose(self, pose: Pose, base: float = 0.0) -> sapien.Pose:
        """The world pose of an object at planar ``pose`` standing ``base`` above the table."""
        return sapien.Pose([pose[0], pose[1], self.table_height + base], yaw(pose[2]))

    def place(self, poses: Mapping[str, Pose], bases: Mapping[str, float]) -> None:
        """Put the objects at ``poses``, ``bases`` above the table (the held one stays held)."""
        for name, pose in poses.items():
            if name != self.held:
                self.bodies[name].set_pose(self.object_pose(pose, bases[name]))

    def hold(self, name: str | None, offset: sapien.Pose | None = None) -> None:
        """Attach ``name`` to the tool at ``offset`` (its pose in the tool frame), or release."""
        if self.held is not None:
            self._twin(self.held).set_pose(self._parking(self.held))
        self.held = name
        if name is not None:
            assert offset is not None
            self._held_offset = offset
            self.bodies[name].set_pose(self._parking(name) * sapien.Pose([0.0, 0.0, 50.0]))

    def _twin(self, name: str) -> sapien.Entity:
        """The dynamic, gravity-free copy of an object that follows the tool while held."""
        if name not in self._twins:
            obj = self.problem.by_name[name]
            twin = self._object(obj, True, self._parking(name), held_entity(name))
            body = twin.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            body.disable_gravity = True
            self._twins[name] = twin
            self._twin_bodies[name] = body
            twin.set_pose(self._parking(name))
        return self._twins[name]

    def _parking(self, name: str) -> sapien.Pose:
        """Where an object's twin waits, far below the table and apart from the others."""
        return sapien.Pose([2.0 * list(self.problem.by_name).index(name), 0.0, -100.0])

    def set_qpos(self, q) -> None:
        """Move the arm (and the held object with the tool)."""
        q = np.asarray(q, dtype=float)
        self.robot.set_qpos(q)
        self.robot.set_qvel(np.zeros_like(q))
        if self.held is not None:
            twin = self._twin(self.held)
            twin.set_pose(self.kinematics.tool_pose(q) * self._held_offset)
            body = self._twin_bodies[self.held]
            body.set_linear_velocity(_ZERO)
            body.set_angular_velocity(_ZERO)

    # -- checking ---------------------------------------------------------------------------

    def collisions(self, q) -> list[Contact]:
        """Every contact deeper than allowed with the arm at ``q``; empty when ``q`` is free."""
        self.set_qpos(q)
        self.scene.physx_system.step()
        found = []
        for c in self.scene.get_contacts():
            a, b = c.bodies[0].entity.name, c.bodies[1].entity.name
            if self._ignored(a, b):
                continue
            depth = min(p.separation for p in c.points) if c.points else 0.0
            allowed = TOUCH if TABLE in (a, b) or self._resting(a, b) else EPSILON
            if depth < -allowed:
                found.append(Contact(a, b, float(depth)))
        return found

    def free(self, q) -> bool:
        return not self.collisions(q)

    def _ignored(self, a: str, b: str) -> bool:
        pair = {a, b}
        if self.held is not None and held_entity(self.held) in pair and HAND_LINK in pair:
            return True  # the fingers hold it
        return pair == {self.arm.base_link, TABLE}

    def _resting(self, a: str, b: str) -> bool:
        """A contact of the carried object or the hand with what it is lifted from or set
        down on."""
        for mover, other in ((a, b), (b, a)):
            if (mover == HAND_LINK or mover.startswith("held:")) and other.startswith("object:"):
                return other.removeprefix("object:") in self.resting
        return False


def load_robot(scene: sapien.Scene, urdf, srdf) -> sapien.physx.PhysxArticulation:
    loader = scene.create_urdf_loader()
    loader.fix_root_link = True
    return loader.load(str(urdf), srdf_file=str(srdf))


def place_robot(robot: sapien.physx.PhysxArticulation, arm: Arm, problem: Problem) -> sapien.Pose:
    """Put the arm's base link at the problem's robot base; returns the root link's pose (the
    frame of the kinematic model)."""
    bx, by, btheta = problem.robot.base
    base = sapien.Pose([bx, by, 0.0], yaw(btheta))
    robot.set_root_pose(base)
    link = next(link for link in robot.get_links() if link.name == arm.base_link)
    root = base * link.entity_pose.inv() * base
    robot.set_root_pose(root)
    return root
