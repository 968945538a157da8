"""An independent collision check of planned trajectories with coal, on the same geometry.

It reads the generated URDF itself (the UR5's STL collision meshes and the hand's boxes), builds
coal shapes for the table and every object, and tests every link against every obstacle at
configurations far denser than the planner's. Only the forward kinematics (link poses) come
from SAPIEN's Pinocchio model; the collision detection shares no code with PhysX.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import coal
import numpy as np
from tamp_sim_sapien.planning import densify
from tamp_sim_sapien.scene import EPSILON, TABLE_THICKNESS, TOUCH, ArmScene, object_parts
from tamp_sim_sapien.sim import sapien

from tamp_core.grounding import World, support_in
from tamp_core.model import Problem
from tamp_core.plan import Plan


def _transform(pose: sapien.Pose) -> coal.Transform3s:
    return coal.Transform3s(pose.to_transformation_matrix()[:3, :3], pose.p.astype(float))


def _origin(el: ET.Element | None) -> sapien.Pose:
    if el is None:
        return sapien.Pose()
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    pose = sapien.Pose(xyz)
    pose.set_rpy(rpy)
    return pose


def _geometry(geom: ET.Element) -> coal.CollisionGeometry:
    mesh, box, cyl = geom.find("mesh"), geom.find("box"), geom.find("cylinder")
    if mesh is not None:
        geometry = coal.MeshLoader().load(mesh.get("filename"))
    elif box is not None:
        geometry = coal.Box(*[float(v) for v in box.get("size").split()])
    else:
        assert cyl is not None
        geometry = coal.Cylinder(float(cyl.get("radius")), float(cyl.get("length")))
    geometry.computeLocalAABB()
    return geometry


@dataclass
class Shape:
    name: str
    geometry: coal.CollisionGeometry
    local: sapien.Pose


class CoalChecker:
    """Robot links against table and objects, with the tolerances the backend documents."""

    def __init__(self, scene: ArmScene) -> None:
        self.scene = scene
        self.links = {name: i for i, name in enumerate(scene.link_names)}
        self.robot = self._robot_shapes()

    def _robot_shapes(self) -> list[Shape]:
        root = ET.parse(self.scene.files.urdf).getroot()
        shapes = []
        for link in root.findall("link"):
            for col in link.findall("collision"):
                shapes.append(
                    Shape(
                        link.get("name"),
                        _geometry(col.find("geometry")),
                        _origin(col.find("origin")),
                    )
                )
        return shapes

    def _object_shapes(self, name: str) -> list[Shape]:
        out = []
        for kind, (cx, cy), extent, height in object_parts(self.scene.problem.by_name[name]):
            local = sapien.Pose([cx, cy, height / 2])
            geom = (
                coal.Box(extent[0], extent[1], height)
                if kind == "box"
                else coal.Cylinder(extent[0], height)
            )
            geom.computeLocalAABB()
            out.append(Shape(name, geom, local))
        return out

    def obstacles(self, world: World) -> list[tuple[Shape, sapien.Pose | None]]:
        """(shape, world pose of its frame) for the table and each object; the held object's
        pose is None (it follows the tool)."""
        t = self.scene.problem.table
        slab = coal.Box(t.size[0], t.size[1], TABLE_THICKNESS)
        slab.computeLocalAABB()
        table = Shape("table", slab, sapien.Pose())
        z = self.scene.table_height - TABLE_THICKNESS / 2
        out = [(table, sapien.Pose([t.center[0], t.center[1], z]))]
        held = world.held[0] if world.held else None
        bases = world.bases(self.scene.problem)
        for name, pose in world.poses.items():
            frame = None if name == held else self.scene.object_pose(pose, bases[name])
            out += [(s, frame) for s in self._object_shapes(name)]
        return out

    def collisions(
        self,
        q: np.ndarray,
        world: World,
        obstacles,
        offset: sapien.Pose | None,
        resting: frozenset[str] = frozenset(),
    ) -> list[str]:
        """Every penetration at ``q``: of a link or the carried object into the table or a
        standing object, and of the carried object into a link other than the hand. The hand
        and the carried object may touch the ``resting`` objects (what the step lifts from or
        sets down on) as they may touch the table."""
        kin = self.scene.kinematics
        names = list(self.links)
        poses = dict(zip(names, kin.link_poses(q, [self.links[n] for n in names]), strict=True))
        links = [(link, poses[link.name] * link.local) for link in self.robot]
        carried = [(o, poses["tcp"] * offset * o.local) for o, frame in obstacles if frame is None]
        standing = [(o, frame * o.local) for o, frame in obstacles if frame is not None]
        found = []
        held = world.held[0] if world.held else None
        for mover, mover_pose in [*links, *carried]:
            lands = mover.name in ("hand", held)  # the hand, or a part of the carried object
            for obstacle, pose in standing:
                if obstacle.name == "table" and mover.name == self.scene.arm.base_link:
                    continue
                touch = obstacle.name == "table" or (lands and obstacle.name in resting)
                found += self._hit(mover, mover_pose, obstacle, pose, TOUCH if touch else EPSILON)
        for held, pose in carried:
            for link, link_pose in links:
                if link.name != "hand":
                    found += self._hit(link, link_pose, held, pose, EPSILON)
        return found

    @staticmethod
    def _hit(a: Shape, pa: sapien.Pose, b: Shape, pb: sapien.Pose, allowed: float) -> list[str]:
        if _far(a, pa, b, pb):
            return []
        depth = _depth(a, _transform(pa), b, _transform(pb))
        return [f"{a.name} into {b.name} by {depth * 1000:.2f} mm"] if depth > allowed else []


def _far(a: Shape, pa: sapien.Pose, b: Shape, pb: sapien.Pose) -> bool:
    """Bounding spheres apart: no need to ask coal."""
    ca = pa * sapien.Pose(a.geometry.aabb_center)
    cb = pb * sapien.Pose(b.geometry.aabb_center)
    return float(np.linalg.norm(ca.p - cb.p)) > a.geometry.aabb_radius + b.geometry.aabb_radius


def _depth(a: Shape, ta: coal.Transform3s, b: Shape, tb: coal.Transform3s) -> float:
    """Penetration depth (0 when apart)."""
    request = coal.CollisionRequest()
    request.enable_contact = True
    request.num_max_contacts = 1
    result = coal.CollisionResult()
    coal.collide(a.geometry, ta, b.geometry, tb, request, result)
    if not result.isCollision():
        return 0.0
    return float(max(abs(c.penetration_depth) for c in result.getContacts()))


def check_plan(scene: ArmScene, plan: Plan, problem: Problem, resolution: float) -> list[str]:
    """Every collision along every trajectory of ``plan``, each in the world it runs in."""
    from tamp_sim_sapien.backend import SapienOmplBackend  # noqa: F401 (the backend under test)
    from tamp_sim_sapien.motions import Settings, StepMotions

    checker = CoalChecker(scene)
    motions = StepMotions(scene, Settings("RRTConnect", 1.0, resolution, False, 0.1, 0.03))
    world = World.initial(problem)
    found = []
    for action in plan.actions:
        offset = motions._held_offset(world, world.held[0]) if world.held else None
        obstacles = checker.obstacles(world)
        steps = [*world.history[-1:], action.grounded()]
        resting = frozenset(b for s in steps if (b := support_in(s.location)) is not None)
        for q in densify(np.array(action.trajectory), resolution):
            for hit in checker.collisions(q, world, obstacles, offset, resting):
                found.append(f"step {action.step}: {hit}")
        world = world.apply(action.grounded())
    return found
