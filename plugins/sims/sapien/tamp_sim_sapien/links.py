"""The arm's link poses along a plan's trajectories, for the HTML viewer (``tamp show --html``).

A plan file records joint values only (``actions[k].trajectory``). Link poses follow from them
and the robot model, which lives here: the arm with the problem's hand is loaded into a CPU
physics scene without a renderer (no Vulkan device needed), and each configuration's link
poses are read back after ``set_qpos``, which is SAPIEN's own forward kinematics.

Between two recorded waypoints the arm moves in a straight line in joint space (that is what
the planner checked), which is not a straight line of link poses: so each trajectory is first
interpolated at :data:`VIEW_RESOLUTION_RAD`, and the viewer steps through those frames without
interpolating between them.
"""

from __future__ import annotations

import numpy as np

from tamp_core.errors import InputError
from tamp_core.model import Problem
from tamp_core.plan import Plan
from tamp_core.roles import ArmMotion, LinkPose
from tamp_sim_sapien.planning import densify
from tamp_sim_sapien.robot import TCP_LINK, Arm, robot_files
from tamp_sim_sapien.scene import load_robot, place_robot
from tamp_sim_sapien.sim import cpu_scene

VIEW_RESOLUTION_RAD = 0.05
"""Joint-space distance between two frames the viewer shows: fine enough that no link jumps
visibly (the UR5's reach is ~0.85 m: 0.05 rad moves its tool at most ~4 cm), coarse enough
that a Chess plan's arm stays well under a megabyte of JSON."""
DIGITS = 5
"""Decimals kept per number: 10 micrometres, and a quaternion to 1e-5."""


def arm_motion(
    problem: Problem, plan: Plan, arm: Arm, flange_height: float, table_height: float
) -> ArmMotion | None:
    """The link poses of ``arm`` (carrying the problem's hand) along every action's
    trajectory, z measured from the table top; None when the plan has no trajectory."""
    if not plan.actions or any(not a.trajectory for a in plan.actions):
        return None
    n = len(arm.chain.joints)
    for i, a in enumerate(plan.actions):
        for q in a.trajectory or ():
            if len(q) != n:
                raise InputError(
                    "plan",
                    f"actions[{i}].trajectory",
                    f"a waypoint has {len(q)} joint values, robot {arm.name!r} has {n} "
                    "(a plan of another robot? name its pipeline with --pipeline)",
                )
    scene = cpu_scene()
    files = robot_files(arm, problem.hand, flange_height)
    robot = load_robot(scene, files.urdf, files.srdf)
    place_robot(robot, arm, problem)
    links = robot.get_links()
    index = {link.name: i for i, link in enumerate(links)}
    parents = tuple(index[p.name] if (p := link.get_parent()) else None for link in links)

    def poses(q: np.ndarray) -> tuple[LinkPose, ...]:
        robot.set_qpos(q)
        return tuple(_pose(link.entity_pose, table_height) for link in links)

    frames = tuple(
        tuple(poses(q) for q in densify(np.array(a.trajectory, float), VIEW_RESOLUTION_RAD))
        for a in plan.actions
    )
    return ArmMotion(
        robot=arm.name,
        links=tuple(link.name for link in links),
        parents=parents,
        tcp=index[TCP_LINK],
        flange_height=flange_height,
        frames=frames,
    )


def _pose(pose, table_height: float) -> LinkPose:
    x, y, z = (float(v) for v in pose.p)
    qw, qx, qy, qz = (float(v) for v in pose.q)
    values = (x, y, z - table_height, qw, qx, qy, qz)
    return tuple(round(v, DIGITS) for v in values)  # type: ignore[return-value]
