"""Arms as data: the shipped UR5 and Panda, a description file of one's own, bad descriptions,
joint limits, and a Panda plan solved, re-checked and executed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from tamp_sim_sapien.backend import SapienOmplBackend
from tamp_sim_sapien.ik import top_down
from tamp_sim_sapien.robot import ARMS_DIR, load_arm
from tamp_sim_sapien.scene import ArmScene

from tamp_core.cli import main
from tamp_core.domains import ground
from tamp_core.errors import InputError
from tamp_core.model import save_problem
from tamp_core.pipeline import PipelineSpec, assemble
from tamp_core.plan import load_plan
from tests.conftest import op_problem
from tests.plugins.sims.sapien.coal_check import check_plan


def test_the_shipped_arms_come_from_their_urdfs():
    ur5, panda = load_arm("ur5"), load_arm("panda")
    assert len(ur5.chain.joints) == 6 and len(panda.chain.joints) == 7
    assert ur5.chain.at_flange == {"ee_link", "wrist_3_link", "wrist_2_link"}
    # the Franka Hand hangs below the flange: the problem's hand replaces it
    assert {"panda_hand", "panda_leftfinger", "panda_rightfinger"} <= panda.chain.beyond
    assert panda.chain.limits[3] == (-3.0718, -0.0698)


def test_a_description_file_works_like_the_shipped_arm(tmp_path: Path):
    """Any URDF with a base, a flange and a home: here the Panda's, by absolute path."""
    data = yaml.safe_load((ARMS_DIR / "panda.yaml").read_text())
    shipped = load_arm("panda")
    data["urdf"] = str(shipped.path(shipped.urdf))
    data["name"] = "my-arm"
    (tmp_path / "my-arm.yaml").write_text(yaml.safe_dump(data))
    mine = load_arm(str(tmp_path / "my-arm.yaml"))
    assert mine.chain == shipped.chain
    problem = op_problem(3, 0)
    target = top_down(0.5, 0.1, 0.2, math.pi / 2)
    solved = []
    for arm in (shipped, mine):
        scene = ArmScene(problem, arm, 0.2, arm.table_height)
        q = scene.kinematics.solve(target, [np.array(arm.home)])
        assert q is not None and scene.free(q)
        solved.append(q)
    assert np.allclose(*solved)


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"home": [0.0] * 6}, "need 7 joint positions"),
        ({"flange_link": "panda_link9"}, "flange_link 'panda_link9' is not in"),
        ({"home": [0.0, -0.785, 0.0, 0.5, 0.0, 1.571, 0.785]}, "outside the limits"),
        ({"gripper": "franka"}, "gripper: Extra inputs are not permitted"),
    ],
)
def test_a_bad_description_is_an_input_error_naming_the_option(tmp_path, registry, change, says):
    data = {**yaml.safe_load((ARMS_DIR / "panda.yaml").read_text()), **change}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    problem = op_problem(3, 0)
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt"},
            "grounder": {"name": "opt"},
            "motion": {"name": "sapien-ompl", "options": {"robot": str(path)}},
        }
    )
    with pytest.raises(InputError) as err:
        assemble(spec, registry, problem, ground(problem), "my.yaml")
    assert "motion.options.robot" in str(err.value) and says in str(err.value)


def test_an_unknown_robot_lists_the_shipped_ones(registry):
    problem = op_problem(3, 0)
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt"},
            "grounder": {"name": "opt"},
            "motion": {"name": "sapien-ompl", "options": {"robot": "kuka"}},
        }
    )
    with pytest.raises(InputError) as err:
        assemble(spec, registry, problem, ground(problem), "my.yaml")
    assert "unknown robot 'kuka'" in str(err.value) and "panda, ur5" in str(err.value)


def test_ik_moves_a_joint_by_whole_turns_into_its_limits_nearest_the_seed():
    """The Panda's joint 6 lives in [-0.0175, 3.7525]: an IK answer of -2.8 is 3.48 there."""
    scene = ArmScene(op_problem(3, 0), load_arm("panda"), 0.2, 0.15)
    kin = scene.kinematics
    home = np.array(load_arm("panda").home)
    q = home.copy()
    q[5] = -2.8
    fixed = kin.within_limits(q, home)
    assert fixed is not None and fixed[5] == pytest.approx(-2.8 + 2 * math.pi)
    q[3] = 0.5  # joint 4 lives in [-3.07, -0.07]: no whole turn brings 0.5 there
    assert kin.within_limits(q, home) is None


@pytest.mark.slow
def test_a_panda_plan_solves_re_checks_and_executes_through_a_pipeline_file(tmp_path, capsys):
    """OP-3 seed 0 with `motion: {name: sapien-ompl, options: {robot: panda}}`."""
    pipeline = tmp_path / "panda.yaml"
    pipeline.write_text(
        "task_planner: {name: smt}\ngrounder: {name: opt}\nfeedback: iis\n"
        "motion: {name: sapien-ompl, options: {robot: panda}}\n"
    )
    problem = op_problem(3, 0)
    save_problem(problem, tmp_path / "p.yaml")
    args = ["solve", str(tmp_path / "p.yaml"), "--pipeline", str(pipeline), "--execute"]
    assert main([*args, "--out", str(tmp_path / "out")]) == 0
    assert "physics execution passed" in capsys.readouterr().out
    plan = load_plan(tmp_path / "out" / "plan.json")
    assert all(np.array(a.trajectory).shape[1] == 7 for a in plan.actions)
    options = SapienOmplBackend.Options(robot="panda")
    backend = SapienOmplBackend(problem, None, options, 0)
    assert check_plan(backend.motions.scene, plan, problem, resolution=0.005) == []
