"""How far the arm may move from a contact-free configuration before it can touch anything.

A PhysX check that reports no contact at all says more than "free": every pair of shapes is at
least the contact distance apart (the sum of the two contact offsets), since PhysX generates a
contact for every pair closer than that. Along a straight joint-space segment no point of the
arm, its hand or what it carries moves faster than ``sum_i R_i |dq_i|``, where ``R_i`` bounds
the distance of any point beyond joint ``i`` from its axis (Schwarzer, Saha and Latombe,
"Adaptive dynamic collision checking for single and multiple articulated robots in complex
environments", IEEE T-RO 21(3), 2005); two points of the arm approach each other no faster
either, since a joint above both moves them together. So every configuration of the segment
within ``clearance / sum_i R_i |dq_i|`` of a contact-free one is free: it is proven, not
sampled, and needs no check.

The bounds hold for every configuration: each rigid part's own points are measured from the
axis of the joint that carries it, and everything beyond the next joint is bounded through that
joint's origin by the triangle inequality.
"""

from __future__ import annotations

import math

import numpy as np

from tamp_sim_sapien.sim import sapien


def shape_points(shape) -> np.ndarray:
    """Points whose convex hull contains ``shape``, in its link's frame."""
    if isinstance(shape, sapien.physx.PhysxCollisionShapeConvexMesh):
        local = np.asarray(shape.get_vertices()) * np.asarray(shape.get_scale())
    elif isinstance(shape, sapien.physx.PhysxCollisionShapeBox):
        local = _corners(np.asarray(shape.get_half_size()))
    elif isinstance(shape, sapien.physx.PhysxCollisionShapeCylinder):
        r, h = shape.get_radius(), shape.get_half_length()
        local = _corners(np.array([h, r, r]))  # PhysX cylinders lie along x
    else:
        raise TypeError(f"no bound for a {type(shape).__name__}")
    return transform(shape.get_local_pose(), local)


def _corners(half: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return signs * half


def transform(pose: sapien.Pose, points: np.ndarray) -> np.ndarray:
    m = pose.to_transformation_matrix()
    return points @ m[:3, :3].T + m[:3, 3]


def reach_bounds(origins: np.ndarray, axes: np.ndarray, parts: list[np.ndarray]) -> np.ndarray:
    """``R_i`` for a serial arm of revolute joints, from one configuration (all in one frame).

    ``origins[i]`` and ``axes[i]`` place joint ``i``'s axis (unit direction); ``parts[i]`` are
    the points carried rigidly by joint ``i`` (up to the next joint; the last joint's part holds
    the hand and what it carries).
    """
    n = len(origins)
    reach = np.zeros(n)
    beyond = -math.inf  # the farthest any point beyond joint i + 1 can be from its origin
    for i in reversed(range(n)):
        own = parts[i]
        if i + 1 < n:
            hop = float(np.linalg.norm(origins[i + 1] - origins[i]))
            off_axis = _axis_distance(origins[i + 1][None, :], origins[i], axes[i])[0]
        reach[i] = max(
            _axis_distance(own, origins[i], axes[i]).max(initial=0.0),
            off_axis + beyond if i + 1 < n else 0.0,
        )
        spread = float(np.linalg.norm(own - origins[i], axis=1).max(initial=0.0))
        beyond = max(spread, hop + beyond) if i + 1 < n else spread
    return reach


def _axis_distance(points: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> np.ndarray:
    rel = points - origin
    return np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
