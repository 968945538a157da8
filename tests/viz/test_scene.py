"""The HTML viewer's data, without a browser: every object, its colours, and the poses of every
step against the validator's own replay of the plan."""

from __future__ import annotations

import json
import math
import re

import pytest

from tamp_core.families.op import OpFamily
from tamp_core.families.tower import TowerFamily, certificate
from tamp_core.grounding import World
from tamp_core.plan import Plan, solved_plan
from tamp_core.validate import _replayed, validate
from tamp_core.viz.scene import final_poses, scene_data
from tamp_core.viz.topdown import face_colour, height_norm
from tamp_core.viz.viewer import THREE, viewer_html

TOL = 1e-6


@pytest.fixture(scope="module")
def op3():
    """A real OP-3 plan of the planar opt-iis pipeline."""
    from tamp_core.loop import solve
    from tamp_core.pipeline import load_pipeline
    from tamp_core.plugins import load_registry

    problem = OpFamily().generate(3, 0)
    spec, label = load_pipeline("opt-iis")
    plan = solve(problem, spec, load_registry(), label, timeout_s=120)
    assert plan.status == "solved" and validate(problem, plan) == []
    return problem, plan


@pytest.fixture(scope="module")
def tower():
    """A tower plan that stacks three blocks and unstacks two (the family's certificate)."""
    p = TowerFamily().generate(None, 3)
    plan = solved_plan(p.name, "certificate", certificate(p, 3))
    assert validate(p, plan) == []
    return p, plan


def _replay(problem, plan: Plan) -> list[World]:
    """The worlds the validator's replay goes through: each object where the hand puts it."""
    worlds = [World.initial(problem)]
    for action in plan.actions:
        worlds.append(worlds[-1].apply(_replayed(worlds[-1], action)))
    return worlds


def _same_angle(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) <= TOL


@pytest.mark.parametrize("case", ["op3", "tower"])
def test_every_step_holds_every_object_at_the_replayed_pose(case, request):
    problem, plan = request.getfixturevalue(case)
    data = scene_data(problem, plan)
    worlds = _replay(problem, plan)
    assert len(data["steps"]) == len(plan.actions) + 1
    for k, (step, world) in enumerate(zip(data["steps"], worlds, strict=True)):
        assert set(step["poses"]) == {o.name for o in problem.objects}, k
        held = world.held[0] if world.held else None
        bases = world.bases(problem)
        for name, (x, y, z, theta) in step["poses"].items():
            rx, ry, rtheta = world.poses[name]
            assert abs(x - rx) <= TOL and abs(y - ry) <= TOL, (k, name)
            assert _same_angle(theta, rtheta), (k, name)
            if name != held:  # a held object stays at the height it was grasped from
                assert abs(z - bases[name]) <= TOL, (k, name)


def test_the_tower_ends_stacked_and_a_held_block_keeps_its_height(tower):
    problem, plan = tower
    end = final_poses(problem, plan)
    goal = next(g for g in problem.goals if g.stack is not None)
    z = 0.0
    for name in goal.stack:  # bottom first, each on the top of the one below
        assert end[name][2] == pytest.approx(z, abs=TOL), name
        assert end[name][:2] == pytest.approx(list(goal.pose[:2]), abs=TOL), name
        z += problem.by_name[name].height
    steps = scene_data(problem, plan)["steps"]
    for k, action in enumerate(plan.actions, start=1):
        if action.kind == "grasp":
            before = steps[k - 1]["poses"][action.object][2]
            assert steps[k]["poses"][action.object][2] == pytest.approx(before, abs=TOL)
            level = problem.hand.grasp_level(problem.by_name[action.object])
            assert steps[k]["action"]["hand"][2] == pytest.approx(before + level, abs=TOL)
    lifted = [a for a in plan.actions if a.kind == "grasp" and a.object in goal.stack[1:]]
    assert lifted, "the certificate grasps no stacked block: the held-height check is idle"


def test_every_object_is_drawn_with_the_storyboards_colours(op3):
    problem, plan = op3
    data = scene_data(problem, plan)
    norm = height_norm(problem)
    assert [o["name"] for o in data["objects"]] == [o.name for o in problem.objects]
    for drawn, obj in zip(data["objects"], problem.objects, strict=True):
        expected = [face_colour(obj, fp.height, norm) for fp in obj.parts]
        assert [p["colour"] for p in drawn["parts"]] == expected
        assert [p["height"] for p in drawn["parts"]] == [fp.height for fp in obj.parts]
    assert len({p["colour"] for o in data["objects"] for p in o["parts"]}) > 1  # by height


def test_compound_and_fixed_objects_keep_their_parts(op3):
    problem, _ = op3
    data = problem.model_dump(mode="json")
    data["objects"][0]["shape"] = {
        "type": "compound",
        "parts": [
            {"type": "box", "center": [0.0, 0.0], "size": [0.02, 0.01], "height": 0.05},
            {"type": "circle", "center": [0.005, 0.0], "radius": 0.008, "height": 0.09},
        ],
    }
    data["objects"][1]["movable"] = False
    data["goals"] = [g for g in data["goals"] if data["objects"][1]["name"] not in json.dumps(g)]
    from tamp_core.model import problem_from_dict

    changed = problem_from_dict(data)
    objects = scene_data(changed)["objects"]
    kinds = [(p["kind"], p.get("size") or p.get("radius")) for p in objects[0]["parts"]]
    assert kinds == [("box", [0.02, 0.01]), ("cylinder", 0.008)]
    assert {p["colour"] for p in objects[1]["parts"]} == {"#c8c8c8"}  # fixed: grey
    assert not objects[1]["movable"]


def test_goals_are_outlined_where_the_problem_puts_them(tower):
    problem, _ = tower
    goals = scene_data(problem)["goals"]
    expected = [(n, g.pose) for g in problem.goals for n in g.members]
    assert [(g["object"], tuple(g["pose"][:2])) for g in goals] == [
        (n, tuple(p[:2])) for n, p in expected
    ]


def test_a_problem_name_cannot_end_the_data_script():
    problem = OpFamily().generate(3, 0)
    evil = problem.model_copy(update={"name": "x</script><script>alert(1)</script>"})
    page = viewer_html(scene_data(evil))
    assert "alert(1)</script>" not in page
    data = re.search(r'<script type="application/json" id="tamp-scene">(.*?)</script>', page, re.S)
    assert json.loads(data.group(1))["problem"] == evil.name
    assert "<title>x&lt;/script&gt;" in page


def test_the_page_embeds_the_pinned_three_js_and_requests_nothing():
    lock = json.loads((THREE.parents[3] / "web" / "package-lock.json").read_text())
    version = lock["packages"]["node_modules/three"]["version"]
    revision = version.split(".")[1]
    page = viewer_html(scene_data(OpFamily().generate(3, 0)))
    assert f'="{revision}"' in THREE.read_text()  # three's REVISION, as bundled
    assert "default-src 'none'" in page  # the browser refuses every request
    assert not re.search(r"<script[^>]*\ssrc=|<link[^>]*\shref=", page)


def test_arm_link_poses_reach_each_recorded_hand_pose():
    """SAPIEN's link poses along an opt-iis-sapien plan: the fingertips' frame at the end of
    each action is the action's hand pose (fingertips at the grasp level)."""
    pytest.importorskip("tamp_sim_sapien")
    from tamp_core.loop import solve
    from tamp_core.pipeline import component_options, load_pipeline
    from tamp_core.plugins import load_registry

    problem = OpFamily().generate(3, 0)
    registry = load_registry()
    spec, label = load_pipeline("opt-iis-sapien")
    plan = solve(problem, spec, registry, label, timeout_s=120)
    assert plan.status == "solved"
    cls = registry.get("motion", spec.motion.name)
    arm = cls.arm_motion(problem, component_options(cls, spec.motion, "p", "motion"), plan)
    assert arm is not None and len(arm.frames) == len(plan.actions)
    data = scene_data(problem, plan, arm)
    for k, action in enumerate(plan.actions):
        assert len(arm.frames[k]) >= len(action.trajectory)  # densified, never thinned
        x, y, z, qw, qx, qy, qz = arm.frames[k][-1][arm.tcp]
        hx, hy, hz, htheta = data["steps"][k + 1]["action"]["hand"]
        assert math.dist((x, y, z), (hx, hy, hz)) < 1e-3, k
        assert abs(qx) < 1e-3 and abs(qy) < 1e-3  # the tool points straight down
        assert abs(math.remainder(2 * math.atan2(qz, qw) - htheta, 2 * math.pi)) < 1e-3, k
    assert data["arm"]["links"][arm.tcp] == "tcp"
