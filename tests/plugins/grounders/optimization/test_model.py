"""The program's half-planes, built as affine forms in numbers, are the placed boxes' edges."""

from __future__ import annotations

import pyomo.environ as pyo
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyomo.core.expr.visitor import identify_variables
from tamp_grounder_opt.formulation.model import Affine, ModelBuilder, Placed, Position, place_at

from tamp_core.domains import ground
from tamp_core.model.geometry import Rect
from tamp_core.skeleton import Skeleton
from tests.conftest import op_problem

offsets = st.floats(-0.2, 0.2)
sizes = st.floats(0.005, 0.3)
places = st.floats(0.0, 1.0)


def _placed(m: pyo.ConcreteModel, name: str, local: Rect, x: float, y: float, turn: int, free):
    """``local`` at (x, y) turned by ``turn``: position and turn as variables where ``free``
    says so (their values set), else as numbers."""
    if free[0]:
        m.add_component(f"x_{name}", pyo.Var(initialize=x))
        m.add_component(f"y_{name}", pyo.Var(initialize=y))
        x, y = m.component(f"x_{name}"), m.component(f"y_{name}")
    if free[1]:
        m.add_component(f"t_{name}", pyo.Var(domain=pyo.Binary, initialize=turn))
        turn = m.component(f"t_{name}")
    return Placed(Position(x, y, 0, "table", not free[0]), local, turn)


@settings(max_examples=200, deadline=None)
@given(
    local=st.builds(Rect, offsets, offsets, sizes, sizes),
    x=places,
    y=places,
    turn=st.integers(0, 1),
    free=st.tuples(st.booleans(), st.booleans()),
)
def test_edges_are_the_placed_box_bounds(local, x, y, turn, free):
    m = pyo.ConcreteModel()
    placed = _placed(m, "a", local, x, y, turn, free)
    x0, y0, x1, y1 = place_at(local, x, y, turn).bounds()
    low_x, high_x, low_y, high_y = (pyo.value(e.expression()) for e in placed.edges())
    assert (low_x, high_x, low_y, high_y) == pytest.approx((x0, x1, y0, y1), abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    a=st.builds(Rect, offsets, offsets, sizes, sizes),
    b=st.builds(Rect, offsets, offsets, sizes, sizes),
    x=places,
    y=places,
    turns=st.tuples(st.integers(0, 1), st.integers(0, 1)),
)
def test_a_gap_between_boxes_on_one_base_counts_the_base_once(a, b, x, y, turns):
    """Two boxes on the same base variables (a hand over the object it holds, a stacked box
    and its support): the base cancels out of the gap, which is the boxes' own."""
    m = pyo.ConcreteModel()
    m.x, m.y = pyo.Var(initialize=x), pyo.Var(initialize=y)
    m.t = pyo.Var(range(2), domain=pyo.Binary, initialize=dict(enumerate(turns)))
    base = Position(m.x, m.y, 0, "table", False)
    pa, pb = Placed(base, a, m.t[0]), Placed(base, b, m.t[1])
    gap = pa.edges()[0].minus(pb.edges()[1]).expression()  # a's low x - b's high x
    expected = place_at(a, x, y, turns[0]).bounds()[0] - place_at(b, x, y, turns[1]).bounds()[2]
    assert pyo.value(gap) == pytest.approx(expected, abs=1e-12)
    assert id(m.x) not in {id(v) for v in identify_variables(gap)}


def test_an_affine_form_of_a_number_has_no_variable():
    assert Affine.of(0.25).plus(1, 0.5, 0.125) == Affine(0.875)


@settings(max_examples=60, deadline=None)
@given(
    size=st.integers(3, 6),
    seed=st.integers(0, 10_000),
    moved=st.permutations(["b1", "b2", "b3", "b4", "b5"]),
    count=st.integers(0, 5),
)
def test_a_build_that_stops_at_the_first_conflict_finds_the_full_builds_first(
    size, seed, moved, count
):
    """``first_conflict`` ends the build at the first group no choice satisfies: the one a
    full build lists first, the only one it holds, with the groups built before it; without
    a constant conflict, it is the full build, every group of it."""
    problem = op_problem(size, seed)
    names = []
    for obj in [o for o in moved if o in problem.by_name][:count]:
        names += [f"pick({obj})", f"place-buffer({obj})"]
    names += ["pick(target)", "place(target)"]
    task = ground(problem)
    skeleton = Skeleton.from_actions(task, names)
    builder = ModelBuilder(problem, "aabb", "l1")
    full = builder.build(skeleton)
    early = builder.build(skeleton, first_conflict=True)
    if full.constant_conflicts:
        assert early.constant_conflicts == full.constant_conflicts[:1]
        assert list(early.groups) == list(full.groups)[: len(early.groups)]
    else:
        assert early.constant_conflicts == []
        assert list(early.groups) == list(full.groups)
