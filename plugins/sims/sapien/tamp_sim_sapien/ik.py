"""Inverse kinematics for top-down tool poses, within the arm's joint limits.

SAPIEN's Pinocchio model solves closed-loop IK in ~0.1 ms but ignores joint limits and finds
the solution nearest its seed. An arm has several solutions per pose (a UR5 up to eight, a
Panda a family of them); the ones wanted here keep the elbow up and the shoulder on the side of
the target, which a few seeds reach. A revolute joint's solution is moved by whole turns to the
value within its limits nearest the seed (a turn is the same pose), then accepted only if its
forward kinematics hits the pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tamp_sim_sapien.robot import Arm
from tamp_sim_sapien.sim import sapien

POSITION_TOL = 1e-4
"""Metres: how close forward kinematics must come to the target position."""
CLIK_STEP = 0.5
"""The fraction of the error each CLIK iteration corrects: from a seed 1 cm away (a line's
next waypoint) 0.5 converges 4x faster than SAPIEN's default 0.1, and from home as surely
(all of 36 top-down poses over the OP table, UR5)."""


def top_down(x: float, y: float, z: float, theta: float) -> sapien.Pose:
    """The tool pose of a top-down grasp: fingertips at (x, y, z), closing direction theta."""
    return sapien.Pose([x, y, z], [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)])


def seeds(arm: Arm, base_yaw_to_target: float) -> list[np.ndarray]:
    """Home with the first joint (the base's vertical axis) turned towards the target, home,
    then the description's other seeds, turned likewise."""
    low, high = arm.chain.limits[0]
    turn = min(max(base_yaw_to_target, low), high)

    def toward(q: Sequence[float]) -> np.ndarray:
        out = np.array(q, dtype=float)
        out[0] = turn
        return out

    return [toward(arm.home), np.array(arm.home), *(toward(s) for s in arm.ik_seeds)]


class Kinematics:
    """IK and FK of the tool link, in the world frame (the arm's root at ``base``).

    The model may have ``extra`` joints after the arm's (a collision-check scene's carry
    chain, below the tool): they stay at 0 here and IK never moves them."""

    def __init__(self, model, tcp_index: int, arm: Arm, base: sapien.Pose, extra: int = 0) -> None:
        self.model, self.tcp_index, self.base = model, tcp_index, base
        self.n = len(arm.chain.joints)
        self.low = np.array([lo for lo, _ in arm.chain.limits])
        self.high = np.array([hi for _, hi in arm.chain.limits])
        self.revolute = np.array(arm.chain.revolute)
        self._pad = np.zeros(extra)
        self._mask = np.array([1] * self.n + [0] * extra, dtype=np.int32)
        self._base_inv = base.inv()

    def _full(self, q: Sequence[float]) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return np.concatenate([q[: self.n], self._pad]) if len(self._pad) else q[: self.n]

    def tool_pose(self, q: Sequence[float]) -> sapien.Pose:
        """World pose of the tool at joint configuration ``q``."""
        self.model.compute_forward_kinematics(self._full(q))
        return self.base * self.model.get_link_pose(self.tcp_index)

    def link_poses(self, q: Sequence[float], indices: Sequence[int]) -> list[sapien.Pose]:
        """World poses of the links ``indices`` at ``q``."""
        self.model.compute_forward_kinematics(self._full(q))
        return [self.base * self.model.get_link_pose(i) for i in indices]

    def within_limits(self, q: np.ndarray, near: np.ndarray) -> np.ndarray | None:
        """``q`` with each revolute joint turned by whole turns to the value within its limits
        nearest ``near``; None when some joint has no such value. (IK starts from the seed,
        so its solution is almost always within the limits already.)"""
        if ((q >= self.low) & (q <= self.high)).all():
            return q
        turns = np.where(self.revolute, np.round((near - q) / (2 * math.pi)), 0.0)
        out = q + 2 * math.pi * turns
        for _ in range(2):  # the nearest value may lie a turn outside a limit
            out = np.where(out > self.high + 1e-9, out - 2 * math.pi * self.revolute, out)
            out = np.where(out < self.low - 1e-9, out + 2 * math.pi * self.revolute, out)
        ok = np.all((out >= self.low - 1e-9) & (out <= self.high + 1e-9))
        return out if ok else None

    def solve(self, target: sapien.Pose, near: Sequence[np.ndarray]) -> np.ndarray | None:
        """A configuration putting the tool at world pose ``target``, from the first seed that
        converges; None when none does (the pose is out of reach)."""
        local = self._base_inv * target
        for seed in near:
            seed = np.asarray(seed, dtype=float)
            q, ok, _err = self.model.compute_inverse_kinematics(
                self.tcp_index,
                local,
                initial_qpos=self._full(seed),
                active_qmask=self._mask,
                max_iterations=300,
                dt=CLIK_STEP,
            )
            if not ok:
                continue
            raw = np.asarray(q)[: self.n]
            q = self.within_limits(raw, seed[: self.n])
            if q is raw or (q is not None and self._hits(q, target)):
                return q  # turns by whole turns keep the pose; the check guards the limits
        return None

    def _hits(self, q: np.ndarray, target: sapien.Pose) -> bool:
        pose = self.tool_pose(q)
        return float(np.linalg.norm(pose.p - target.p)) < POSITION_TOL and _same_rotation(
            pose.q, target.q
        )


def _same_rotation(a: np.ndarray, b: np.ndarray, tol: float = 1e-3) -> bool:
    return abs(abs(float(np.dot(a, b))) - 1.0) < tol
