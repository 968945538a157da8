"""The outer approximation on HiGHS (backends/outer.py, option ``outer``) against SCIP: on random
programs of discs apart and squared moves, the same status and the same optimum within 1e-5;
through the circle grounder, the same optimum on OP-3 skeletons, groundings that validate, and
an IIS that is infeasible with every proper subset feasible."""

from __future__ import annotations

import time

import numpy as np
import pyomo.environ as pyo
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.backends.outer import OuterSolver, Unsupported, read
from tamp_grounder_opt.backends.solve import make_solver, run
from tamp_grounder_opt.grounder import CircleMiqcpGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.families.op import OpFamily
from tamp_core.grounding import GroundingStatus
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate
from tests.plugins.grounders.optimization.irreducible import assert_irreducible
from tests.plugins.grounders.optimization.test_grounder import TOY_PLAN, cramped

FAR = 1e9


def _program(draw_points, fixed, apart, starts, turns, budget):
    """Points in boxes, each (with ``turns``) carrying a disc offset by a binary quarter turn,
    apart from fixed discs and from each other; the cost is the squared moves from the starts
    through the points (epigraphs, as the grounder writes them), within ``budget`` if given."""
    m = pyo.ConcreteModel()
    n = len(draw_points)
    m.x = pyo.Var(range(n), bounds=lambda m, i: draw_points[i][0])
    m.y = pyo.Var(range(n), bounds=lambda m, i: draw_points[i][1])
    m.b = pyo.Var(range(n), domain=pyo.Binary, initialize=0)
    m.t = pyo.Var(range(n), domain=pyo.NonNegativeReals)
    m.cons = pyo.ConstraintList()

    def centre(i):
        off = draw_points[i][2] if turns else 0.0
        # the disc sits at (off, 0) from the point, or at (0, off) a quarter turn on
        return m.x[i] + (1 - m.b[i]) * off, m.y[i] + m.b[i] * off

    for i, j, r in apart:
        (ax, ay), (bx, by) = centre(i), centre(j)
        m.cons.add((ax - bx) ** 2 + (ay - by) ** 2 >= r**2)
    for i, (cx, cy, r) in fixed:
        ax, ay = centre(i)
        m.cons.add((ax - cx) ** 2 + (ay - cy) ** 2 >= r**2)
    m.squares = pyo.ConstraintList()
    for i, (sx, sy) in enumerate(starts):
        m.squares.add(m.t[i] >= (m.x[i] - sx) ** 2 + (m.y[i] - sy) ** 2)
    if budget is not None:
        m.budget = pyo.Constraint(expr=sum(m.t.values()) <= budget)
    m.objective = pyo.Objective(expr=sum(m.t.values()))
    return m


@st.composite
def programs(draw):
    n = draw(st.sampled_from([2, 3, 1]))
    coord = st.floats(0.0, 0.3)
    points = []
    for _ in range(n):
        x0, y0 = draw(coord), draw(coord)
        w, d = draw(st.floats(0.02, 0.2)), draw(st.floats(0.02, 0.2))
        points.append(((x0, x0 + w), (y0, y0 + d), draw(st.floats(0.0, 0.03))))
    fixed = []
    for _ in range(draw(st.integers(1, 4))):  # discs within a point's box: they bind
        i = draw(st.integers(0, n - 1))
        (x0, x1), (y0, y1), _ = points[i]
        at = (draw(st.floats(x0, x1)), draw(st.floats(y0, y1)), draw(st.floats(0.01, 0.08)))
        fixed.append((i, at))
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    apart = [(i, j, draw(st.floats(0.01, 0.08))) for i, j in pairs if draw(st.booleans())]
    starts = [(draw(coord), draw(coord)) for _ in range(n)]
    turns = draw(st.booleans())
    budget = draw(st.one_of(st.none(), st.floats(0.0, 0.05)))
    return points, fixed, apart, starts, turns, budget


@settings(max_examples=6, deadline=None, derandomize=True)
@given(programs())
def test_outer_and_scip_agree_on_status_and_optimum(args):
    """Six derandomized draws (fifteen took 57 s here): the option is a research one, and its
    speed is measured in the design notes, not here."""
    scip = run(make_solver("scip"), "scip", _program(*args), 120)
    model = _program(*args)
    outer = run(make_solver("outer"), "outer", model, 120)
    assert scip.status in ("optimal", "infeasible")
    assert outer.status == scip.status, (outer, scip)
    if scip.status == "optimal":
        assert outer.objective == pytest.approx(scip.objective, abs=1e-5)
        assert outer.bound <= outer.objective + 1e-12
        # the point it reports satisfies every row, within SCIP's tolerance
        program = read(model)
        assert program.feasible(np.array([float(v.value) for v in program.vars]))


def test_a_row_of_another_kind_is_an_error_outcome_not_an_exception():
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(-1, 1))
    m.y = pyo.Var(bounds=(-1, 1))
    m.c = pyo.Constraint(expr=m.x * m.y >= 0.1)  # indefinite
    m.objective = pyo.Objective(expr=m.x)
    with pytest.raises(Unsupported):
        read(m)
    outcome = OuterSolver().solve(m, 10)
    assert outcome.status == "error" and "indefinite" in outcome.reason


# OP-3 with cylinders: the final skeletons of opt-iis plans (seeds 0 and 1)
SKELETONS = {
    0: ["pick(b1)", "place-buffer(b1)", "pick(b2)", "place-buffer(b2)"],
    1: ["pick(b1)", "place-buffer(b1)", "pick(b2)", "place-buffer(b2)"],
}


def _grounder(problem, outer: bool, **kw) -> CircleMiqcpGrounder:
    options = OptOptions(solver="scip", objective="squared", lazy=True, outer=outer, **kw)
    return CircleMiqcpGrounder(problem, ground(problem), options, 0)


@pytest.mark.parametrize("seed", [1])
def test_the_grounder_on_outer_finds_scips_optimum_and_it_validates(seed):
    from tamp_core.plan import solved_plan

    problem = OpFamily().generate(3, seed, "circle")
    names = [*SKELETONS[seed], "pick(target)", "place(target)"]
    results = {}
    for outer in (False, True):
        g = _grounder(problem, outer, points=False)
        skeleton = Skeleton.from_actions(g.task, names)
        results[outer] = g.ground(skeleton, None, time.monotonic() + FAR)
    scip, mine = results[False], results[True]
    assert scip.status == mine.status == GroundingStatus.GROUNDED
    assert mine.grounding.optimal and scip.grounding.optimal
    assert mine.grounding.objective == pytest.approx(scip.grounding.objective, abs=1e-5)
    plan = solved_plan(problem.name, "test", mine.grounding.steps)
    assert validate(problem, plan) == []


def test_an_iis_on_outer_is_infeasible_and_every_proper_subset_feasible():
    """The toy with round objects on a table too small for b1: the skeleton is infeasible,
    and the conflicts are an IIS as SCIP sees it."""
    from tamp_core.model import Problem

    data = cramped().model_dump(mode="json")
    for obj in data["objects"]:
        obj["shape"] = {"type": "cylinder", "radius": 0.02, "height": obj["shape"]["size"][2]}
    problem = Problem.model_validate(data)
    g = _grounder(problem, True, points=False)
    skeleton = Skeleton.from_actions(g.task, TOY_PLAN)
    result = g.ground(skeleton, None, time.monotonic() + FAR)
    assert result.status == GroundingStatus.INFEASIBLE and result.conflicts
    gm = g.builder.build(skeleton)
    iis = [grp for grp in gm.groups if grp.conflict() in result.conflicts]
    assert len(iis) == len(result.conflicts)
    assert_irreducible(gm, iis)
