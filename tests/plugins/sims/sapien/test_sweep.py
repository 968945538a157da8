"""Straight moves that skip checks only where a contact-free check proves them free: the reach
bounds hold for real arms at random configurations, and a sweep never steps over an obstacle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_sim_sapien.backend import SapienOmplBackend
from tamp_sim_sapien.ik import top_down
from tamp_sim_sapien.motions import coarse_to_fine
from tamp_sim_sapien.robot import CARRY_LINK
from tamp_sim_sapien.sim import sapien
from tamp_sim_sapien.sweep import shape_points, transform

from tests.conftest import target_and_blocker

SCENES: dict[str, object] = {}
# link poses come back in float32: about 2**-16 m of rounding per point at arm scale
FLOAT32_SLACK = 1e-4


def _scene(robot: str):
    """A scene with the arm carrying a tall box 12 cm below the fingertips, off centre."""
    if robot not in SCENES:
        problem = target_and_blocker([0.05, 0.06, 0.18], [0.6, 0.2])
        backend = SapienOmplBackend(problem, None, SapienOmplBackend.Options(robot=robot), 0)
        scene = backend.motions.scene
        scene.hold("b1", sapien.Pose([0.01, -0.02, -0.12], [0.92388, 0, 0, 0.38268]))
        SCENES[robot] = (backend, scene)
    return SCENES[robot]


def _points(scene, q: np.ndarray) -> list[np.ndarray]:
    """Every link's shape corners (the carried box among them), in the world, at ``q``."""
    links = scene.robot.get_links()
    poses = scene.kinematics.link_poses(q, range(len(links)))
    out = []
    for link, pose in zip(links, poses, strict=True):
        if link.name == CARRY_LINK:
            out.append(scene._held_points(poses[[li.name for li in links].index("tcp")]))
        else:
            out += [transform(pose, shape_points(s)) for s in link.get_collision_shapes()]
    return out


@pytest.mark.parametrize("robot", ["ur5", "panda"])
@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_no_point_moves_faster_than_the_reach_bound(robot, data):
    _backend, scene = _scene(robot)
    arm = scene.arm
    n = len(arm.chain.joints)
    floats = st.floats(-0.6, 0.6, allow_nan=False)
    low, high = scene.kinematics.low, scene.kinematics.high
    q = np.clip(np.array(arm.home) + data.draw(st.lists(floats, min_size=n, max_size=n)), low, high)
    dq = np.array(data.draw(st.lists(st.floats(-0.3, 0.3), min_size=n, max_size=n)))
    bound = float(scene.reach() @ np.abs(dq))
    before = np.vstack(_points(scene, q))
    after = np.vstack(_points(scene, q + dq))
    moved = np.linalg.norm(after - before, axis=1)
    assert moved.max() <= bound + FLOAT32_SLACK
    # two points of the arm approach each other no faster than one point moves: their distance
    # (not the vector between them, which turns with any joint above both) changes by at most
    # the bound
    pick = np.linspace(0, len(before) - 1, 40).astype(int)
    gap_before = np.linalg.norm(before[pick][:, None] - before[pick][None], axis=2)
    gap_after = np.linalg.norm(after[pick][:, None] - after[pick][None], axis=2)
    assert np.abs(gap_after - gap_before).max() <= bound + FLOAT32_SLACK


def test_a_sweep_never_steps_over_an_obstacle():
    """A straight move low across a tall box: found blocked, by the box."""
    problem = target_and_blocker([0.05, 0.05, 0.25], [0.55, 0.0])
    backend = SapienOmplBackend(problem, None, SapienOmplBackend.Options(), 0)
    m, kin = backend.motions, backend.motions.scene.kinematics
    home = np.array(backend.motions.scene.arm.home)
    a = kin.solve(top_down(0.55, -0.15, 0.06, 0.0), [home])
    b = kin.solve(top_down(0.55, 0.15, 0.06, 0.0), [a])
    assert a is not None and b is not None
    assert m.scene.free(a) and m.scene.free(b)
    failure = m.sweep(a, b, "across")
    assert failure is not None and "b1" in failure.objects


def test_a_free_sweep_proves_more_than_it_checks():
    """High above the table a quarter turn of the hand takes far fewer checks than one per
    resolution step, and every configuration of it is free."""
    backend, scene = _scene("ur5")
    m, kin = backend.motions, scene.kinematics
    a = kin.solve(top_down(0.45, 0.0, 0.45, 0.0), [np.array(scene.arm.home)])
    b = kin.solve(top_down(0.45, 0.0, 0.45, np.pi / 2), [a])
    count = {"n": 0}
    check = scene.collisions

    def counted(q):
        count["n"] += 1
        return check(q)

    scene.collisions = counted
    try:
        assert m.sweep(a, b, "turn") is None
    finally:
        scene.collisions = check
    steps = np.linalg.norm(b - a) / m.settings.resolution
    assert count["n"] < steps / 2
    assert all(scene.free(a + t * (b - a)) for t in np.linspace(0, 1, 200))


@given(st.integers(0, 300))
def test_coarse_to_fine_visits_every_configuration_once_ends_first(n):
    configurations = np.arange(n)[:, None]
    order = coarse_to_fine(configurations)[:, 0]
    assert sorted(order.tolist()) == list(range(n))
    if n >= 2:
        assert order[0] == 0 and order[1] == n - 1
