"""Tower instances: deterministic, well formed, and needing exactly the 14 actions they claim."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.cli import main
from tamp_core.domains import GroundedTask, ground, problem_pddl
from tamp_core.families.tower import SKELETON, TOWER, TowerFamily, certificate
from tamp_core.model import Problem
from tamp_core.model.geometry import intersects
from tamp_core.model.problem import load_problem, stack_bases
from tamp_core.plan import load_plan, save_plan, solved_plan
from tamp_core.rules import hand_clearance
from tamp_core.validate import validate

seeds = st.integers(0, 10_000)
QUARTERS = (0.0, math.pi / 2)


def _both_grasps_blocked_by(problem: Problem, name: str) -> set[str]:
    """Objects that, alone beside ``name`` at the start, block both of its top-down grasps."""
    poses = problem.start_poses
    x, y, _ = poses[name]
    found = []
    for th in QUARTERS:
        hits = hand_clearance(problem, poses, name, (x, y, th), 0, stack_bases(problem, {}))
        found.append({v.objects[1] for v in hits})
    return found[0] & found[1]


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_generation_is_deterministic_per_seed(seed):
    a, b = TowerFamily().generate(None, seed), TowerFamily().generate(None, seed)
    assert a == b
    assert a.name == f"tower-seed{seed}" and a.domain == "tower" and a.size is None


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_instances_are_well_formed(seed):
    """Distinct heights, two initial stacks of two, one three-block stack goal; and the facts
    the 14-action lower bound rests on."""
    p = TowerFamily().generate(None, seed)
    heights = sorted(o.height for o in p.objects)
    assert all(b - a >= 0.002 - 1e-9 for a, b in zip(heights, heights[1:], strict=False))
    assert p.start_supports == {"t3": "t2", "o5": "o4"}
    (goal,) = p.goals
    assert goal.stack == list(TOWER)
    assert p.goal_supports == {"t2": "t1", "t3": "t2"}
    # o1 stands on the tower's goal; o2 and o3 each block both grasps of t1 and t2
    bottom = p.by_name["t1"].footprint(goal.pose)
    assert any(
        intersects(a, b)
        for a, _ in bottom
        for b, _ in p.by_name["o1"].footprint(p.start_pose("o1"))
    )
    assert "o2" in _both_grasps_blocked_by(p, "t1")
    assert "o3" in _both_grasps_blocked_by(p, "t2")
    # nothing else stands on the goal footprint at the start
    for o in p.objects:
        if o.name not in ("o1", "t1"):
            assert not any(
                intersects(a, b) for a, _ in bottom for b, _ in o.footprint(p.start_pose(o.name))
            ), o.name


@pytest.fixture(scope="module")
def tower_task() -> GroundedTask:
    """The ground task of every Tower instance: seeds change poses and sizes, never what the
    PDDL problem says (checked per seed below), so one grounding serves them all."""
    return ground(TowerFamily().generate(None, 0))


@settings(max_examples=20, deadline=None)
@given(seed=seeds)
def test_the_certificate_passes_every_rule(tower_task: GroundedTask, seed: int) -> None:
    """The generator's 14-action plan, as a solved plan, is valid to the independent validator
    (symbolic replay, every geometric rule, the stats) for any seed: no check of the
    generator's own is trusted here."""
    p = TowerFamily().generate(None, seed)
    renamed = problem_pddl(p).replace(p.name, "tower-seed0", 1)
    assert renamed == problem_pddl(TowerFamily().generate(None, 0))
    steps = certificate(p, seed)
    assert steps is not None
    plan = solved_plan(p.name, "certificate", steps)
    assert [str(v) for v in validate(p, plan, tower_task)] == []
    assert [a.name for a in plan.actions] == [name for name, *_ in SKELETON]
    assert plan.stats.makespan == 14


@pytest.mark.parametrize("seed", [0, 3, 11])
def test_tamp_validate_accepts_the_certificate(tmp_path: Path, seed: int, capsys) -> None:
    """The same through the command: ``tamp generate`` writes the problem, the certificate is
    saved as plan.json, and ``tamp validate`` (grounding the instance anew) exits 0."""
    problem, plan_file = tmp_path / "tower.yaml", tmp_path / "plan.json"
    assert main(["generate", "tower", "--seed", str(seed), "-o", str(problem)]) == 0
    p = load_problem(problem)
    save_plan(solved_plan(p.name, "certificate", certificate(p, seed)), plan_file)
    capsys.readouterr()
    assert main(["validate", str(problem), str(plan_file)]) == 0
    assert capsys.readouterr().err == ""


def test_no_size_and_box_only():
    with pytest.raises(ValueError, match="no size"):
        TowerFamily().generate(3, 0)
    with pytest.raises(ValueError, match="shapes box"):
        TowerFamily().generate(None, 0, "circle")


@pytest.mark.parametrize("pipeline", ["opt-iis"])
def test_generate_solve_validate(tmp_path: Path, pipeline: str, capsys) -> None:
    """The issue's acceptance run: seed 3 solved by OPT-IIS in 14 actions and validated."""
    problem, out = tmp_path / "tower3.yaml", tmp_path / "out"
    assert main(["generate", "tower", "--seed", "3", "-o", str(problem)]) == 0
    assert load_problem(problem) == TowerFamily().generate(None, 3)
    assert main(["solve", str(problem), "--pipeline", pipeline, "--out", str(out)]) == 0
    plan = load_plan(out / "plan.json")
    assert plan.stats.makespan == 14
    assert main(["validate", str(problem), str(out / "plan.json")]) == 0
    assert main(["show", str(problem), str(out / "plan.json"), "-o", str(tmp_path / "s.png")]) == 0
    capsys.readouterr()
