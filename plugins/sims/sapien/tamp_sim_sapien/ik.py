"""Inverse kinematics for top-down tool poses, within the UR5's joint limits.

SAPIEN's Pinocchio model solves closed-loop IK in ~0.1 ms but ignores joint limits and finds
the solution nearest its seed. A UR5 has up to eight solutions per pose; the ones wanted here
keep the elbow up and the shoulder on the side of the target, which a few seeds reach. A
solution is wrapped by 2π into the limits, then accepted only if its forward kinematics hits
the pose (the wrap is exact for revolute joints, the check guards the elbow's ±π).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tamp_sim_sapien.robot import ELBOW_RANGE, HOME, JOINT_RANGE
from tamp_sim_sapien.sim import sapien

POSITION_TOL = 1e-4
"""Metres: how close forward kinematics must come to the target position."""


def top_down(x: float, y: float, z: float, theta: float) -> sapien.Pose:
    """The tool pose of a top-down grasp: fingertips at (x, y, z), closing direction theta."""
    return sapien.Pose([x, y, z], [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)])


def seeds(base_yaw_to_target: float) -> list[np.ndarray]:
    """Elbow-up seeds with the shoulder turned towards the target first, then HOME."""
    home = np.array(HOME)
    toward = home.copy()
    toward[0] = base_yaw_to_target
    flipped = toward.copy()
    flipped[4] = -flipped[4]  # the other wrist configuration
    return [toward, home, flipped]


def within_limits(q: np.ndarray) -> np.ndarray | None:
    """``q`` wrapped by 2π into the joint limits, or None when some joint cannot be."""
    out = np.array(q, dtype=float)
    for i, value in enumerate(out):
        low, high = ELBOW_RANGE if i == 2 else JOINT_RANGE
        value = (value + math.pi) % (2 * math.pi) - math.pi  # nearest to 0
        if not low - 1e-9 <= value <= high + 1e-9:
            return None
        out[i] = value
    return out


class Kinematics:
    """IK and FK of the tool link, in the robot base frame."""

    def __init__(self, model, tcp_index: int, n_joints: int, base: sapien.Pose) -> None:
        self.model, self.tcp_index, self.n, self.base = model, tcp_index, n_joints, base
        self._base_inv = base.inv()

    def tool_pose(self, q: Sequence[float]) -> sapien.Pose:
        """World pose of the tool at joint configuration ``q``."""
        self.model.compute_forward_kinematics(np.asarray(q, dtype=float))
        return self.base * self.model.get_link_pose(self.tcp_index)

    def solve(self, target: sapien.Pose, near: Sequence[np.ndarray]) -> np.ndarray | None:
        """A configuration putting the tool at world pose ``target``, from the first seed that
        converges; None when none does (the pose is out of reach)."""
        local = self._base_inv * target
        for seed in near:
            q, ok, _err = self.model.compute_inverse_kinematics(
                self.tcp_index,
                local,
                initial_qpos=np.asarray(seed, dtype=float),
                max_iterations=300,
            )
            if not ok:
                continue
            q = within_limits(np.asarray(q)[: self.n])
            if q is not None and self._hits(q, target):
                return q
        return None

    def _hits(self, q: np.ndarray, target: sapien.Pose) -> bool:
        pose = self.tool_pose(q)
        return float(np.linalg.norm(pose.p - target.p)) < POSITION_TOL and _same_rotation(
            pose.q, target.q
        )


def _same_rotation(a: np.ndarray, b: np.ndarray, tol: float = 1e-3) -> bool:
    return abs(abs(float(np.dot(a, b))) - 1.0) < tol
