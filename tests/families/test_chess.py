"""Chess instances: deterministic, well formed, with reachable goals and the paper's geometry."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.families import chess
from tamp_core.families.chess import (
    BLUE,
    FILES,
    PIECES,
    RED,
    START_RANKS,
    ChessFamily,
    reference_plan,
    square_center,
)
from tamp_core.grounding import GroundedStep
from tamp_core.model import Problem
from tamp_core.model.geometry import intersects, outside_by
from tamp_core.plan import Plan, solved_plan
from tamp_core.rules import check_step
from tamp_core.validate import validate

seeds = st.integers(0, 10_000)
QUARTERS = chess.ORIENTATIONS
UR5_REACH_M = 0.85


def _grasp_free(problem: Problem, poses, name: str, at) -> list[float]:
    """Hand orientations that grasp ``name`` at ``at`` with everything else at ``poses``."""
    return [
        th
        for th in QUARTERS
        if not check_step(problem, {**poses, name: at}, name, "grasp", (at[0], at[1], th), at, 0)
    ]


def _release_free(problem: Problem, poses, name: str, at) -> list[float]:
    return [
        th
        for th in QUARTERS
        if not check_step(problem, poses, name, "release", (at[0], at[1], th), at, 0)
    ]


def _only(problem: Problem, names: dict[str, tuple]) -> Problem:
    """The problem with only the named objects, standing at the given poses."""
    data = problem.model_dump(mode="json", exclude_none=True)
    data["objects"] = [
        {**o.model_dump(mode="json", exclude_none=True), "start": list(names[o.name])}
        for o in problem.objects
        if o.name in names
    ]
    data["goals"] = [{"object": n, "pose": list(p)} for n, p in names.items()]
    return Problem.model_validate(data)


def as_plan(problem: Problem) -> Plan:
    moves = reference_plan(problem)
    assert moves is not None
    steps = [
        GroundedStep(i, m.action, m.object, m.kind, m.location, m.hand_pose, m.object_pose)
        for i, m in enumerate(moves)
    ]
    return solved_plan(problem.name, "reference", steps)


@settings(max_examples=15, deadline=None)
@given(seed=seeds)
def test_generation_is_deterministic_per_seed(seed):
    a, b = ChessFamily().generate(None, seed), ChessFamily().generate(None, seed)
    assert a == b
    assert a.name == f"chess-seed{seed}" and a.family == "chess" and a.seed == seed


def test_different_seeds_give_different_instances():
    starts = {tuple(o.start for o in ChessFamily().generate(None, s).objects) for s in range(8)}
    assert len(starts) == 8


@settings(max_examples=15, deadline=None)
@given(seed=seeds)
def test_instances_are_well_formed(seed):
    """8 blue pieces with back-rank goals, the red ones without; distinct squares of the start
    ranks, inside the table, no overlaps; cylinders of the documented sizes; the op domain."""
    p = ChessFamily().generate(None, seed)
    assert p.domain == "op" and p.size is None
    assert [o.name for o in p.objects] == [b[0] for b in BLUE] + [r[0] for r in RED]
    kinds = {name: kind for name, kind, *_ in BLUE + RED}
    squares = {square_center(f, r): (f, r) for f in FILES for r in range(1, 9)}
    for o in p.objects:
        height, radius = PIECES[kinds[o.name]]
        assert o.shape.type == "cylinder"
        assert (o.shape.height, o.shape.radius) == (height, radius)
        assert squares[tuple(o.start[:2])][1] in START_RANKS
        assert all(outside_by(q, p.table.region) <= 0 for q, _ in o.footprint(o.start))
    for a, b in itertools.combinations(p.objects, 2):
        assert not any(
            intersects(x, y) for x, _ in a.footprint(a.start) for y, _ in b.footprint(b.start)
        )
    assert {g.object: tuple(g.pose[:2]) for g in p.goals} == {
        name: square_center(file, 1) for name, _, file in BLUE
    }


def test_the_board_is_within_reach_of_the_ur5_beside_the_table():
    p = ChessFamily().generate(None, 0)
    x, y, _ = p.robot.base
    corners = [square_center(f, r) for f in "ah" for r in (1, 8)]
    assert max(math.dist((x, y), c) for c in corners) < UR5_REACH_M - 0.1
    x0, y0, x1, y1 = p.table.region.bounds()
    assert x0 > x  # the robot stands beside the table, not on it
    half = 4 * chess.SQUARE
    cx, cy = chess.BOARD_CENTER
    assert x0 <= cx - half and cx + half <= x1 and y0 <= cy - half and cy + half <= y1


def test_goals_are_reachable_when_set_up_shortest_first():
    """Goal squares do not overlap, and placing the pieces shortest first (rooks, knights,
    bishops, queen, king) every release at a goal, and the grasp there, is clear."""
    p = ChessFamily().generate(None, 0)
    placed: dict[str, tuple] = {}
    order = sorted(p.goals, key=lambda g: p.by_name[g.object].height)
    for g in order:
        placed[g.object] = tuple(g.pose)
        scene = _only(p, placed)
        poses = {n: tuple(v) for n, v in placed.items()}
        assert _release_free(scene, poses, g.object, g.pose), g.object
        assert _grasp_free(scene, poses, g.object, g.pose), g.object


def test_a_short_piece_cannot_be_set_up_next_to_a_taller_neighbour():
    """The paper's Sec. VI-A-b: the bishop c1 cannot be placed once the queen stands at d1 (in
    either orientation), but the queen can be placed next to the bishop."""
    p = ChessFamily().generate(None, 0)
    bc, q = p.goal_of("bc"), p.goal_of("q")
    scene = _only(p, {"bc": bc, "q": q})
    poses = {"bc": bc, "q": q}
    assert _release_free(scene, poses, "bc", bc) == []
    assert _release_free(scene, poses, "q", q) != []
    k = p.goal_of("k")
    scene = _only(p, {"bf": p.goal_of("bf"), "k": k})
    assert _release_free(scene, {"bf": p.goal_of("bf"), "k": k}, "bf", p.goal_of("bf")) == []


@pytest.mark.parametrize("short", ["ra", "nb", "bc"])
@pytest.mark.parametrize("df, dr", [(1, 0), (0, 1), (1, 1), (-1, 1)])
def test_a_short_piece_cannot_be_grasped_next_to_the_queen(short, df, dr):
    """Fig. 1c-d: with the queen on any adjacent square, no top-down grasp of a shorter piece
    is clear; on its own, the same piece is graspable."""
    p = ChessFamily().generate(None, 0)
    here = (*square_center("d", 5), 0.0)
    there = (*square_center(FILES[3 + df], 5 + dr), 0.0)
    scene = _only(p, {short: here, "q": there})
    assert _grasp_free(scene, {short: here, "q": there}, short, here) == []
    alone = _only(p, {short: here})
    assert _grasp_free(alone, {short: here}, short, here) == list(QUARTERS)


def test_the_fingers_fit_around_every_piece_and_reach_the_next_square():
    """Open, the fingers clear the widest base (the king's) and overlap a piece on the next
    square along the closing direction: that is why neighbours matter at all."""
    fingers = [h for h in ChessFamily().generate(None, 0).hand.primitives if h.bottom == 0]
    inner = min(abs(h.center[0]) - h.radius for h in fingers)
    outer = max(abs(h.center[0]) + h.radius for h in fingers)
    widest = max(r for _, r in PIECES.values())
    narrowest = min(r for _, r in PIECES.values())
    assert inner > widest
    assert outer > chess.SQUARE - narrowest


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5, 6, 7])
def test_the_reference_plan_validates(seed):
    """Every goal is reachable: the generator's witness plan passes the independent validator."""
    p = ChessFamily().generate(None, seed)
    plan = as_plan(p)
    assert len(plan.actions) >= 2 * len(BLUE)
    assert validate(p, plan) == []


@settings(max_examples=5, deadline=None)
@given(seed=seeds)
def test_the_reference_plan_validates_for_any_seed(seed):
    p = ChessFamily().generate(None, seed)
    assert validate(p, as_plan(p)) == []


def test_sizes_and_box_shapes_are_refused():
    with pytest.raises(ValueError, match="no size"):
        ChessFamily().generate(3, 0)
    with pytest.raises(ValueError, match="circle"):
        ChessFamily().generate(None, 0, "box")


@pytest.mark.slow
def test_generate_solve_validate_show(tmp_path, capsys) -> None:
    """The issue's acceptance run: seed 3 solved by OPT-IIS, validated, and drawn."""
    from tamp_core.cli import main
    from tamp_core.plan import load_plan

    problem, out = tmp_path / "chess3.yaml", tmp_path / "out"
    assert main(["generate", "chess", "--seed", "3", "-o", str(problem)]) == 0
    assert main(["solve", str(problem), "--pipeline", "opt-iis", "--out", str(out)]) == 0
    plan = load_plan(out / "plan.json")
    assert plan.stats.makespan >= 16  # each of the 8 pieces is picked and placed at least once
    assert main(["validate", str(problem), str(out / "plan.json")]) == 0
    assert main(["show", str(problem), "-o", str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.png").stat().st_size > 0
    capsys.readouterr()
