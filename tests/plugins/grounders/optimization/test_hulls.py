"""The branch and bound over the buffers' hulls (search/hulls.py) against SCIP on the same
programs: the same status and optimum, hulls that hold every free point, bounds below every
feasible point sampled, incumbents that keep every rule, and no proof from a QP that HiGHS
could not settle."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.backends import ConvexQP
from tamp_grounder_opt.formulation.model import Group
from tamp_grounder_opt.grounder import CircleMiqcpGrounder, OptOptions
from tamp_grounder_opt.search import hulls
from tamp_grounder_opt.search.hulls import branch_and_bound
from tamp_grounder_opt.search.points import Coupling, Disc, LonePoints, PointProgram

from tamp_core.domains import ground
from tamp_core.families.rearrange import RearrangeFamily
from tamp_core.greedy import greedy_rearrangement
from tamp_core.grounding import GroundingStatus
from tamp_core.plan import solved_plan
from tamp_core.validate import validate
from tests.plugins.grounders.optimization.test_points import _feasible

FAR = 1e9
LIMIT = 20.0
NO_SHRINK = (Phase.explicit, Phase.generate)
"""The derandomized draws only, as drawn: shrinking a failing one, or replaying the example
database's, re-runs searches of up to LIMIT each."""
BOX = (-0.5, 0.5, -0.5, 0.5)


def _lone(draw_discs, anchors, pairs, joins) -> LonePoints:
    """Buffers at steps 1, 2, …, each in ``BOX`` with its discs (x, y, reach) and anchors
    (x, y), coupled by ``pairs`` (i, j, reach), joined by moves ``joins`` (i, j)."""
    programs = []
    for i, (discs, ends) in enumerate(zip(draw_discs, anchors, strict=True)):
        step = i + 1
        region = Group(step, f"place-buffer(o{step})", f"o{step}", None, "table-region")
        program = PointProgram(step, BOX, region, BOX)
        for k, (x, y, r) in enumerate(discs):
            group = Group(step, f"place-buffer(o{step})", f"o{step}", f"f{k}", "object-overlap")
            program.discs.append(Disc(group, x, y, r))
        program.anchors.extend((x, y, 1.0) for x, y in ends)
        programs.append(program)
    couplings = [
        Coupling(
            Group(j + 1, f"place-buffer(o{j + 1})", f"o{j + 1}", f"o{i + 1}", "object-overlap"),
            (i + 1, j + 1),
            r,
        )
        for i, j, r in pairs
    ]
    return LonePoints(programs, couplings, tuple((i + 1, j + 1, 1.0) for i, j in joins))


@st.composite
def programs(draw):
    """Two or three buffers, each among one to four discs, coupled and joined at random."""
    n = draw(st.integers(2, 3))
    coord = st.floats(-0.5, 0.5)
    discs = [
        draw(st.lists(st.tuples(coord, coord, st.floats(0.08, 0.3)), min_size=1, max_size=4))
        for _ in range(n)
    ]
    anchors = [draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=2)) for _ in range(n)]
    pairs = [
        (i, j, draw(st.floats(0.1, 0.3)))
        for i in range(n)
        for j in range(i + 1, n)
        if draw(st.booleans())
    ]
    joins = [(i, i + 1) for i in range(n - 1) if draw(st.booleans())]
    return _lone(discs, anchors, pairs, joins)


def _scip(lone: LonePoints) -> tuple[str, float | None, float | None]:
    """SCIP's spatial branch and bound on the same program, to a gap of 1e-7 and a feasibility
    tolerance of 1e-8 (at 1e-9 and 1e-9 one draw took it over ten minutes): its status
    (optimal, infeasible, or timeout at ``LIMIT``), its best objective and its bound."""
    import pyscipopt

    m = pyscipopt.Model()
    m.hideOutput()
    m.setParam("limits/gap", 1e-7)
    m.setParam("numerics/feastol", 1e-8)
    m.setParam("limits/time", LIMIT)
    at = {}
    for p in lone.programs:
        x0, x1, y0, y1 = p.inner
        at[p.step] = (m.addVar(lb=x0, ub=x1), m.addVar(lb=y0, ub=y1))
        x, y = at[p.step]
        for d in p.discs:
            m.addCons((x - d.x) ** 2 + (y - d.y) ** 2 >= d.reach**2)
    for c in lone.couplings:
        (ax, ay), (bx, by) = at[c.steps[0]], at[c.steps[1]]
        m.addCons((ax - bx) ** 2 + (ay - by) ** 2 >= c.reach**2)
    cost = sum(
        w * ((at[p.step][0] - x) ** 2 + (at[p.step][1] - y) ** 2)
        for p in lone.programs
        for x, y, w in p.anchors
    )
    cost += sum(
        w * ((at[a][0] - at[b][0]) ** 2 + (at[a][1] - at[b][1]) ** 2) for a, b, w in lone.joins
    )
    t = m.addVar(lb=0)
    m.addCons(t >= cost)
    m.setObjective(t)
    m.optimize()
    status = m.getStatus()
    if status == "infeasible":
        return "infeasible", None, None
    found = m.getObjVal() if m.getNSols() else None
    if status == "timelimit":
        return "timeout", found, m.getDualbound()
    assert status in ("optimal", "gaplimit"), status  # gaplimit: the gap asked for is met
    return "optimal", found, found


@settings(max_examples=25, deadline=None, derandomize=True, phases=NO_SHRINK)
@given(programs())
def test_the_branch_and_bound_and_scip_agree_on_status_and_optimum(lone):
    """The same status, and the same optimum within both proofs' tolerances. Where a deadline
    stops either search (a ring of optima is covered by many small boxes; some draws take both
    past ``LIMIT``), each one's bound stays below the other's incumbent, and an incumbent keeps
    every rule."""
    solved = branch_and_bound(lone, None, time.monotonic() + LIMIT)
    status, optimum, bound = _scip(lone)
    tolerance = 1e-6 * max(1, optimum or 0.0) + 1e-7  # PROVEN_GAP, absolute below 1; SCIP's
    if "timeout" in (solved.outcome.status, status):
        ours = solved.outcome
        assert ours.status != "infeasible" or optimum is None  # SCIP found no point either
        assert status != "infeasible" or ours.objective is None
        if ours.objective is not None:
            assert _feasible(lone, solved.centres)
            assert bound is None or bound <= ours.objective + tolerance
        if optimum is not None and ours.bound is not None:
            assert ours.bound <= optimum + tolerance
        return
    assert solved.outcome.status == status
    if status == "optimal":
        assert solved.outcome.objective == pytest.approx(optimum, abs=tolerance)
        assert _feasible(lone, solved.centres)
        at = {p.step: c for p, c in zip(lone.programs, solved.centres, strict=True)}
        assert lone.cost(at) == pytest.approx(solved.outcome.objective, abs=1e-12)


@settings(max_examples=20, deadline=None, derandomize=True, phases=NO_SHRINK)
@given(programs(), st.integers(0, 2**32 - 1))
def test_the_bound_is_below_every_feasible_point_sampled(lone, seed):
    """Stopped early (a few nodes), the bound is still a bound: no feasible point sampled
    costs less; and the incumbent is never dearer than the start it was given."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-0.5, 0.5, size=(4000, len(lone.programs), 2))
    feasible = [c for c in points if _feasible(lone, c)]
    start = feasible[0] if feasible else None
    for limit in (0.0, 0.05):
        solved = branch_and_bound(lone, start, time.monotonic() + limit)
        if solved.outcome.status == "infeasible":
            assert not feasible
            continue
        bound = solved.outcome.bound
        for c in feasible:
            at = {p.step: tuple(xy) for p, xy in zip(lone.programs, c, strict=True)}
            assert lone.cost(at) >= bound - 1e-9
        if start is not None:
            at = {p.step: tuple(xy) for p, xy in zip(lone.programs, start, strict=True)}
            assert solved.outcome.objective <= lone.cost(at) + 1e-12
            assert _feasible(lone, solved.centres)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    st.tuples(
        st.floats(-0.5, 0.4), st.floats(0.01, 0.6), st.floats(-0.5, 0.4), st.floats(0.01, 0.6)
    ),
    st.lists(
        st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(0.02, 0.4)),
        min_size=0,
        max_size=6,
    ),
    st.integers(0, 2**32 - 1),
)
def test_a_hull_holds_every_free_point_of_its_box_and_no_more(box, discs, seed):
    """The hull of a box less discs holds each free point of the box (a relaxation), its
    corners are free points (the tightest polygon that does), and no hull means no free
    point."""
    x0, w, y0, h = box
    box = np.array([x0, x0 + w, y0, y0 + h])
    centres = np.array([(x, y) for x, y, _ in discs]).reshape(-1, 2)
    reach = np.array([r for _, _, r in discs])
    samples = np.random.default_rng(seed).uniform(box[[0, 2]], box[[1, 3]], size=(3000, 2))
    free = samples[(np.linalg.norm(samples[:, None] - centres[None], axis=2) >= reach).all(1)]
    found = hulls._buffer_hull(box, centres, reach)
    if found is None:
        assert not len(free)
        return
    tight, rows = found
    assert (free[:, 0] >= tight[0] - 1e-12).all() and (free[:, 0] <= tight[1] + 1e-12).all()
    assert (free[:, 1] >= tight[2] - 1e-12).all() and (free[:, 1] <= tight[3] + 1e-12).all()
    for nx, ny, lower in rows:
        assert (free @ np.array([nx, ny]) >= lower - 1e-12).all()
    corners = hulls._vertices(tuple(box), centres, reach)
    assert (np.linalg.norm(corners[:, None] - centres[None], axis=2) >= reach - 1e-9).all()


def test_a_qp_that_highs_cannot_settle_is_split_not_pruned(monkeypatch):
    """Every third QP of the search fails (as HiGHS's solve errors did): the nodes are split
    without a point, and the search ends on the optimum it finds without the failures."""
    lone = _lone(
        [[(0.0, 0.0, 0.2), (0.25, 0.1, 0.15)], [(0.1, -0.2, 0.2)], [(-0.2, 0.2, 0.25)]],
        [[(0.05, 0.05)], [(0.1, -0.15), (0.3, -0.3)], [(-0.2, 0.25)]],
        [(0, 1, 0.2), (1, 2, 0.15)],
        [(0, 1)],
    )
    clean = branch_and_bound(lone, None, time.monotonic() + LIMIT)
    assert clean.outcome.status == "optimal"
    solve, calls = ConvexQP.solve, [0]

    def flaky(self, *args):
        calls[0] += 1
        if calls[0] % 3 == 0:
            return "error", math.nan, None
        return solve(self, *args)

    monkeypatch.setattr(ConvexQP, "solve", flaky)
    faulty = branch_and_bound(lone, None, time.monotonic() + LIMIT)
    assert calls[0] > 3
    assert faulty.outcome.status == "optimal"
    assert faulty.outcome.objective == pytest.approx(clean.outcome.objective, rel=1e-6)


def test_a_convex_qp_is_solved_and_an_infeasible_one_said_so():
    """``min (x − 1)² + (y − 1)²`` over ``x + y >= 3``: (1.5, 1.5), 0.5; within [0, 1]²
    the row cannot hold."""
    qp = ConvexQP(2 * np.eye(2), np.array([-2.0, -2.0]), 2.0)
    rows = (np.array([0], np.int32), np.array([0, 1], np.int32), np.ones(2), np.array([3.0]))
    status, value, x = qp.solve(np.full(2, -10.0), np.full(2, 10.0), rows, 10.0)
    assert status == "optimal"
    assert value == pytest.approx(0.5, abs=1e-9)
    assert x == pytest.approx([1.5, 1.5], abs=1e-7)
    assert qp.solve(np.zeros(2), np.ones(2), rows, 10.0)[0] == "infeasible"


def test_the_greedy_skeleton_of_a_dense_rearrangement_is_grounded_at_a_proven_optimum():
    """rearrange D = 0.6, n = 10, seed 3: the greedy's 42 actions (11 buffers, 97 discs, 25
    couplings, 11 moves joining buffers). SCIP left this grounding 4.8 % from its bound in
    the benchmark (`64fda27`); the branch and bound proves it, below the greedy's own poses,
    and the plan validates."""
    from tamp_grounder_opt.formulation.model import path_cost

    problem = RearrangeFamily().generate(10, 3, "circle", 0.6)
    task = ground(problem)
    found = greedy_rearrangement(problem, task, time.monotonic() + 60)
    assert found is not None
    start = found.grounding(problem)
    grounder = CircleMiqcpGrounder(problem, task, OptOptions(), 0)
    result = grounder.ground_from(found.skeleton, start, None, time.monotonic() + 300)
    assert result.status == GroundingStatus.GROUNDED, result.reason
    grounding = result.grounding
    assert grounding.optimal
    assert grounding.objective < path_cost([s.hand_pose for s in start.steps], "squared")
    assert validate(problem, solved_plan(problem.name, "opt", grounding.steps)) == []
