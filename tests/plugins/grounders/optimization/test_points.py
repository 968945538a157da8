"""Lone disc buffers placed by enumeration (points.py) against SCIP on the whole program: the
same status, the same optimum, and an IIS that is irreducible."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.formulation.model import ModelBuilder
from tamp_grounder_opt.grounder import CircleMiqcpGrounder, OptOptions
from tamp_grounder_opt.search.points import Disc, PointProgram, lone_points

from tamp_core.domains import ground
from tamp_core.families.rearrange import RearrangeFamily, dependency_graph
from tamp_core.graphs import minimum_feedback_vertex_set
from tamp_core.grounding import GroundingStatus
from tamp_core.model import Problem
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate
from tests.plugins.grounders.optimization.irreducible import assert_irreducible

FAR = 1e9


def _skeleton(problem: Problem) -> list[str]:
    """Park a minimum feedback vertex set, move the others in the graph's order, then the
    parked ones: a skeleton with buffers that stand at once (couplings)."""
    graph = dependency_graph(problem)
    parked = minimum_feedback_vertex_set(graph)
    names = [a for o in sorted(parked) for a in (f"pick({o})", f"place-buffer({o})")]
    left = set(graph) - parked
    at_start = set(graph) - parked
    while left:
        o = min(q for q in left if not (graph[q] & at_start) - {q})
        names += [f"pick({o})", f"place({o})"]
        left.discard(o)
        at_start.discard(o)
    names += [a for o in sorted(parked) for a in (f"pick-buffer({o})", f"place({o})")]
    return names


def _grounder(problem: Problem, points: bool) -> CircleMiqcpGrounder:
    options = OptOptions(solver="scip", objective="squared", lazy=True, points=points)
    return CircleMiqcpGrounder(problem, ground(problem), options, 0)


def _ground(problem: Problem, names: list[str], points: bool):
    g = _grounder(problem, points)
    return g.ground(Skeleton.from_actions(g.task, names), None, time.monotonic() + FAR)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(st.integers(4, 6), st.sampled_from([0.2, 0.3, 0.4]), st.integers(0, 10_000))
def test_enumeration_and_scip_agree_on_status_and_optimum(n, density, seed):
    """Derandomized: SCIP proves the whole program without a time limit, and some draws
    (n = 6 at D = 0.4) take it minutes; the same ten draws each run keep the suite's time
    bounded (``tamp bench`` is where speed is measured)."""
    problem = RearrangeFamily().generate(n, seed, "circle", density=density)
    names = _skeleton(problem)
    exact, scip = _ground(problem, names, True), _ground(problem, names, False)
    assert exact.status == scip.status
    if exact.status is GroundingStatus.GROUNDED:
        assert exact.grounding.optimal and scip.grounding.optimal
        assert abs(exact.grounding.objective - scip.grounding.objective) <= 1e-5
        plan_steps = exact.grounding.steps
        assert len(plan_steps) == len(names)


def test_the_decomposition_applies_to_rearrange_and_not_with_a_hand():
    problem = RearrangeFamily().generate(8, 2, "circle", density=0.3)
    task = ground(problem)
    skeleton = Skeleton.from_actions(task, _skeleton(problem))
    gm = ModelBuilder(problem, "circle", "squared").build(skeleton)
    lone = lone_points(problem, gm, "squared")
    assert lone is not None
    assert {p.step for p in lone.programs} == {
        s.step for s in skeleton.steps if s.action.name.startswith("place-buffer")
    }
    assert lone_points(problem, gm, "l1") is None


def _random_program(rng: np.random.Generator, discs: int) -> PointProgram:
    from tamp_grounder_opt.formulation.model import Group

    region = Group(1, "place-buffer(a)", "a", None, "table-region")
    program = PointProgram(1, (-0.5, 0.5, -0.5, 0.5), region, (-0.4, 0.4, -0.4, 0.4))
    for k in range(discs):
        x, y = rng.uniform(-0.5, 0.5, 2)
        group = Group(1, "place-buffer(a)", "a", f"o{k}", "object-overlap")
        program.discs.append(Disc(group, float(x), float(y), float(rng.uniform(0.2, 0.45))))
    program.anchors = [(*rng.uniform(-0.5, 0.5, 2), 1.0) for _ in range(2)]
    return program


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 14))
def test_the_enumerated_optimum_is_no_worse_than_any_feasible_grid_point(seed, discs):
    """A fine grid over the inner box: every grid point that clears every disc costs at least
    the enumerated optimum; none is feasible when the enumeration says infeasible."""
    program = _random_program(np.random.default_rng(seed), discs)
    best = program.solve()
    xs = np.linspace(-0.4, 0.4, 161)
    grid = np.stack(np.meshgrid(xs, xs), axis=-1).reshape(-1, 2)
    clear = np.ones(len(grid), dtype=bool)
    for d in program.discs:
        clear &= np.hypot(grid[:, 0] - d.x, grid[:, 1] - d.y) >= d.reach
    feasible = grid[clear]
    if best is None:
        assert len(feasible) == 0
        return
    x0, x1, y0, y1 = program.inner
    assert x0 - 1e-9 <= best[0] <= x1 + 1e-9 and y0 - 1e-9 <= best[1] <= y1 + 1e-9
    assert all(np.hypot(best[0] - d.x, best[1] - d.y) >= d.reach - 1e-9 for d in program.discs)
    costs = [program.cost(tuple(p)) for p in feasible]
    assert not costs or program.cost(best) <= min(costs) + 1e-9


def test_an_iis_is_infeasible_and_every_proper_subset_feasible():
    """Over 200 random programs, about a sixth of them infeasible."""
    examined = 0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        program = _random_program(rng, int(rng.integers(4, 15)))
        if program.solve() is not None:
            continue
        examined += 1
        iis = program.iis()
        assert program.solve(iis) is None
        for g in iis:
            assert program.solve([h for h in iis if h != g]) is not None
    assert examined >= 20


def test_a_rearrange_plan_through_the_enumeration_validates(registry):
    from tamp_core.loop import solve

    problem = RearrangeFamily().generate(10, 0, "circle", density=0.4)
    plan = solve(problem, "opt-iis", registry, timeout_s=120)
    assert plan.status == "solved" and len(plan.actions) == 24
    assert validate(problem, plan) == []


def _widest(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between a point of ``a`` and one of ``b``. The farthest point of a
    finite set from any point is a vertex of the set's convex hull, so only the hulls' vertices
    are compared (all pairs of two grids cost seconds per draw)."""
    ha, hb = _hull(a), _hull(b)
    return float(np.linalg.norm(ha[:, None, :] - hb[None, :, :], axis=2).max())


def _hull(points: np.ndarray) -> np.ndarray:
    """The vertices of the points' convex hull (all of them when they are collinear or few)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        return points


def _region(program: PointProgram, spacing: float) -> np.ndarray:
    """The grid points of ``program``'s inner box that clear every disc."""
    x0, x1, y0, y1 = program.inner
    xs = np.arange(x0, x1 + 1e-12, spacing)
    ys = np.arange(y0, y1 + 1e-12, spacing)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    clear = np.ones(len(grid), dtype=bool)
    for d in program.discs:
        clear &= np.hypot(grid[:, 0] - d.x, grid[:, 1] - d.y) >= d.reach
    return grid[clear]


def _apart_on_some_grid(a: PointProgram, b: PointProgram, reach: float) -> bool:
    """Two points of the regions stand ``reach`` apart, up to a grid's spacing, on a grid of
    1 cm or, where a region's thin slivers fall between its points, of 3 or 1 mm (seed
    1000000, 8 discs, reach 0.75: 0.658 m apart at 1 cm, 0.868 m at 3 mm)."""
    for spacing in SPACINGS:
        ra, rb = _region(a, spacing), _region(b, spacing)
        if len(ra) and len(rb) and _widest(ra, rb) >= reach - 2 * spacing:
            return True
    return False


SPACINGS = (0.01, 0.003, 0.001)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.floats(0.3, 1.2))
@example(1_000_000, 8, 0.75)
def test_two_coupled_buffers_are_apart_exactly_when_their_regions_allow(seed, discs, reach):
    """The pair test is exact: when it says no, no two grid points of the two regions stand
    ``reach`` apart; when it says yes, two do, up to the spacing of a grid fine enough."""
    from tamp_grounder_opt.formulation.model import Group
    from tamp_grounder_opt.search.points import Coupling, LonePoints

    rng = np.random.default_rng(seed)
    a, b = _random_program(rng, discs), _random_program(rng, discs)
    b.step = 2
    group = Group(2, "place-buffer(b)", "b", "a", "object-overlap")
    lone = LonePoints([a, b], [Coupling(group, (1, 2), reach)])
    groups = [*a.groups(), *b.groups(), group]
    answer = lone.feasible(groups)
    spacing = 0.01
    ra, rb = _region(a, spacing), _region(b, spacing)
    if a.solve() is None or b.solve() is None:
        assert answer is False
        return
    assert answer is not None
    if not len(ra) or not len(rb):
        return  # regions thinner than the grid: nothing to compare against
    if answer:
        assert _apart_on_some_grid(a, b, reach)
    else:
        assert _widest(ra, rb) < reach


def test_a_coupling_left_out_of_the_active_groups_does_not_count():
    from tamp_grounder_opt.formulation.model import Group
    from tamp_grounder_opt.search.points import Coupling, LonePoints

    rng = np.random.default_rng(3)
    a, b = _random_program(rng, 0), _random_program(rng, 0)
    b.step = 2
    group = Group(2, "place-buffer(b)", "b", "a", "object-overlap")
    lone = LonePoints([a, b], [Coupling(group, (1, 2), 5.0)])  # no two points 5 m apart
    assert lone.feasible([*a.groups(), *b.groups(), group]) is False
    assert lone.feasible([*a.groups(), *b.groups()]) is True
    unknown = Group(2, "place-buffer(b)", "b", None, "goal")
    assert lone.feasible([*a.groups(), unknown]) is None


def _park_first(problem: Problem, parked: list[str]) -> list[str]:
    """Park ``parked`` in buffers, move every other object, then bring the parked home: the
    buffers stand together, coupled by their overlap rows."""
    rest = sorted(o.name for o in problem.objects if o.name not in parked)
    names = [a for o in parked for a in (f"pick({o})", f"place-buffer({o})")]
    names += [a for o in rest for a in (f"pick({o})", f"place({o})")]
    return names + [a for o in parked for a in (f"pick-buffer({o})", f"place({o})")]


@pytest.mark.parametrize(
    ("n", "seed", "parked"),
    [(6, 2, ["o0", "o1", "o2", "o3"]), (5, 1, ["o0", "o1", "o2"])],
)
def test_an_iis_found_by_geometry_is_irreducible_for_scip(n, seed, parked):
    """Buffers that stand together at D = 0.5 have no places apart; the IIS that plane
    geometry finds (SCIP only where three buffers are coupled) is infeasible for SCIP on
    the whole model, and without any one of its groups feasible."""
    problem = RearrangeFamily().generate(n, seed, "circle", density=0.5)
    g = _grounder(problem, True)
    skeleton = Skeleton.from_actions(g.task, _park_first(problem, parked))
    result = g.ground(skeleton, None, time.monotonic() + FAR)
    assert result.status is GroundingStatus.INFEASIBLE and result.conflicts
    assert any(c.rule == "object-overlap" and c.other in parked for c in result.conflicts)
    gm = g.builder.build(skeleton)
    iis = {grp for grp in gm.groups if grp.conflict() in result.conflicts}
    assert len(iis) == len(result.conflicts)
    assert_irreducible(gm, iis)


def test_the_parts_are_the_coupled_components_and_lone_buffers():
    from tamp_grounder_opt.formulation.model import Group
    from tamp_grounder_opt.search.points import Coupling, LonePoints

    rng = np.random.default_rng(5)
    programs = [_random_program(rng, 2) for _ in range(3)]
    for step, p in enumerate(programs, start=1):
        p.step = step
        p.region = Group(step, f"place-buffer(b{step})", f"b{step}", None, "table-region")
        p.discs = [replace(d, group=replace(d.group, step=step)) for d in p.discs]
    join = Group(3, "place-buffer(b3)", "b3", "b1", "object-overlap")
    lone = LonePoints(programs, [Coupling(join, (1, 3), 0.1)])
    everything = [g for p in programs for g in p.groups()] + [join]
    parts = lone.parts(everything)
    assert sorted(map(len, parts)) == [3, 7]
    assert set(parts[0]) == set(programs[1].groups())
    assert lone.parts([g for g in everything if g != join]) is not None
    assert len(lone.parts([g for g in everything if g != join])) == 3
    assert lone.parts([Group(9, "x", "x", None, "goal")]) is None


def test_the_iis_search_keeps_a_coupling_only_when_no_buffer_fails_alone():
    """Two buffers that stand at once (a coupling) where one of them fails alone: with the
    couplings last, QuickXplain returns that buffer's own IIS (a stay: a proof), and the
    deletion filter, which drops its first groups first, does too."""
    from types import SimpleNamespace

    from tamp_grounder_opt.formulation.model import Group
    from tamp_grounder_opt.grounder import _couplings_last
    from tamp_grounder_opt.search.iis import deletion_filter, quickxplain

    table = Group(1, "place-buffer(a)", "a", None, "table-region")
    start = Group(1, "place-buffer(a)", "a", "c", "object-overlap")
    pair = Group(3, "place-buffer(b)", "b", "a", "object-overlap")
    lone = SimpleNamespace(couplings=[SimpleNamespace(group=pair)])

    def feasible(active):  # a fails alone ({table, start}); so does a beside b ({table, pair})
        return not ({table, start} <= set(active) or {table, pair} <= set(active))

    groups = [table, pair, start]  # the model's order: by step, the coupling in between
    assert quickxplain(groups, feasible) == [table, pair]
    assert quickxplain(_couplings_last(groups, lone, "quickxplain"), feasible) == [table, start]
    ordered = _couplings_last(groups, lone, "deletion")
    assert sorted(deletion_filter(ordered, feasible), key=groups.index) == [table, start]


def _greedy_start(n: int, density: float, seed: int):
    """A rearrange instance's greedy skeleton, its own poses (a feasible start), and the
    lone discs of its whole program; None where the greedy search finds nothing in 5 s or
    the buffers are not joined (then nothing needs a start)."""
    from tamp_core.greedy import greedy_rearrangement

    problem = RearrangeFamily().generate(n, seed, "circle", density)
    found = greedy_rearrangement(problem, ground(problem), time.monotonic() + 5)
    if found is None:
        return None
    grounder = _grounder(problem, points=True)
    gm = grounder.builder.build(found.skeleton, first_conflict=True)
    lone = lone_points(problem, gm, "squared")
    if lone is None or lone.solve()[0] != "joined":
        return None
    return problem, grounder, found, gm, lone


def _feasible(lone, centres) -> bool:
    """Every buffer within its region and clear of its discs, and every coupling kept."""
    at = {p.step: c for p, c in zip(lone.programs, centres, strict=True)}
    for program in lone.programs:
        (x, y), (x0, x1, y0, y1) = at[program.step], program.inner
        if not (x0 - 1e-9 <= x <= x1 + 1e-9 and y0 - 1e-9 <= y <= y1 + 1e-9):
            return False
        if any(np.hypot(x - d.x, y - d.y) < d.reach - 1e-9 for d in program.discs):
            return False
    return all(
        np.hypot(at[a][0] - at[b][0], at[a][1] - at[b][1]) >= c.reach - 1e-9
        for c in lone.couplings
        for a, b in [c.steps]
    )


@settings(max_examples=8, deadline=None, derandomize=True)
@given(st.sampled_from([5, 6, 8]), st.integers(0, 10_000))
def test_the_descent_from_a_feasible_start_stays_feasible_and_never_costs_more(n, seed):
    """From the greedy search's own poses (D = 0.5): feasible centres at most as dear, and the
    lone programs' relaxation below both."""
    from hypothesis import assume

    case = _greedy_start(n, 0.5, seed)
    assume(case is not None)
    _problem, _grounder_, found, _gm, lone = case
    at = {s.step: s.hand_pose[:2] for s in found.grounding(_problem).steps}
    start = [at[p.step] for p in lone.programs]
    assert _feasible(lone, start)
    descended = lone.descend(start, time.monotonic() + FAR)
    assert _feasible(lone, descended)
    cost = lone.cost(dict(zip([p.step for p in lone.programs], descended, strict=True)))
    before = lone.cost(dict(zip([p.step for p in lone.programs], start, strict=True)))
    assert cost <= before + 1e-12
    least = lone.least_cost()
    assert least is not None and least <= cost + 1e-12


def test_a_start_that_only_a_descent_betters_is_bettered():
    """Two buffers that must stand apart, each started far from its target: one round moves
    each to its best place beside the other, dearer than alone, cheaper than the start."""
    from tamp_grounder_opt.formulation.model import Group
    from tamp_grounder_opt.search.points import Coupling, LonePoints

    region = Group(1, "place-buffer(a)", "a", None, "table-region")
    a = PointProgram(1, (-1, 1, -1, 1), region, (-1, 1, -1, 1), anchors=[(0.0, 0.0, 1.0)])
    b = replace(a, step=2, region=replace(region, step=2), anchors=[(0.1, 0.0, 1.0)])
    apart = Group(2, "place-buffer(b)", "b", "a", "object-overlap")
    lone = LonePoints([a, b], [Coupling(apart, (1, 2), 0.5)])
    start = [(-0.9, 0.0), (0.9, 0.0)]
    descended = lone.descend(start, time.monotonic() + FAR)
    (ax, ay), (bx, by) = descended
    assert np.hypot(ax - bx, ay - by) >= 0.5 - 1e-9
    cost = lone.cost({1: descended[0], 2: descended[1]})
    assert lone.least_cost() == pytest.approx(0.0)
    assert 0.0 < cost < lone.cost({1: start[0], 2: start[1]})


def test_a_grounding_from_the_greedy_poses_is_no_dearer_and_validates(monkeypatch):
    """Rearrange n = 5, D = 0.5, seed 0 (a 20-action greedy skeleton, 7 couplings and 3 moves
    joining buffers): ``ground_from`` the greedy's own poses returns a grounding with an
    objective no higher than theirs and a bound below it, and the plan validates. The start
    is the certificate of feasibility: the geometric check is not asked."""
    from tamp_grounder_opt.formulation.model import path_cost
    from tamp_grounder_opt.search.points import LonePoints

    def asked(*_args, **_kwargs):
        raise AssertionError("a start needs no feasibility check")

    monkeypatch.setattr(LonePoints, "feasible", asked)

    from tamp_core.plan import solved_plan

    case = _greedy_start(5, 0.5, 0)
    assert case is not None
    problem, grounder, found, _gm, _lone = case
    start = found.grounding(problem)
    result = grounder.ground_from(found.skeleton, start, None, time.monotonic() + 10)
    assert result.status == GroundingStatus.GROUNDED, result.reason
    grounding = result.grounding
    own = path_cost([s.hand_pose for s in start.steps], "squared")
    assert grounding.objective <= own + 1e-9
    assert grounding.optimal or grounding.bound <= grounding.objective
    assert validate(problem, solved_plan(problem.name, "opt", grounding.steps)) == []


def test_a_move_that_joins_two_buffers_pulls_each_toward_the_other():
    """Buffers at steps 1 and 2, each with one fixed end (at 0 and at 1 on the x axis), and a
    move from one to the other: the whole cost ``a² + (1 − b)² + (a − b)²`` is least at
    a = 1/3, b = 2/3 (1/3), which the descent reaches; alone, each would sit on its anchor
    (the relaxation's 0)."""
    from tamp_grounder_opt.formulation.model import Group
    from tamp_grounder_opt.search.points import LonePoints

    region = Group(1, "place-buffer(a)", "a", None, "table-region")
    a = PointProgram(1, (-2, 2, -2, 2), region, (-2, 2, -2, 2), anchors=[(0.0, 0.0, 1.0)])
    b = replace(a, step=2, region=replace(region, step=2), anchors=[(1.0, 0.0, 1.0)])
    lone = LonePoints([a, b], [], joins=((1, 2, 1.0),))
    (ax, ay), (bx, by) = lone.descend([(-1.0, 0.5), (1.5, -0.5)], time.monotonic() + FAR)
    assert (ax, ay, bx, by) == pytest.approx((1 / 3, 0.0, 2 / 3, 0.0), abs=1e-5)
    assert lone.cost({1: (ax, ay), 2: (bx, by)}) == pytest.approx(1 / 3, abs=1e-9)
    assert lone.cost({1: (0.0, 0.0), 2: (1.0, 0.0)}) == pytest.approx(1.0)  # the join's move
    assert lone.least_cost() == pytest.approx(0.0)
