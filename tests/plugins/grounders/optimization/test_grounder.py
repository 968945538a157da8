"""The optimization grounders: valid, optimal, and honest about infeasibility."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.backends.solve import make_solver, run
from tamp_grounder_opt.formulation.model import path_cost
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
from tamp_grounder_sampling.sampler import SamplingGrounder, SamplingOptions
from tamp_sim_planar.backend import PlanarBackend

from tamp_core.domains import ground
from tamp_core.grounding import GroundedStep, GroundingStatus, World
from tamp_core.loop import solve
from tamp_core.model import Problem
from tamp_core.pipeline import load_pipeline
from tamp_core.rules import check_step, hand_clearance
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate
from tests.conftest import op_problem, target_and_blocker
from tests.plugins.grounders.optimization.irreducible import assert_irreducible

FAR = 1e9
QUARTERS = (0.0, math.pi / 2)


def toy() -> Problem:
    """A target hemmed in by one tall box on its diagonal, which blocks both of its grasps."""
    return target_and_blocker([0.04, 0.04, 0.15], [0.487, 0.037])


TOY_PLAN = ["pick(b1)", "place-buffer(b1)", "pick(target)", "place(target)"]


def _grounder(problem, solver="highs", objective="l1", **kw):
    return AabbMipGrounder(
        problem, ground(problem), OptOptions(solver=solver, objective=objective, **kw), 0
    )


def _ground(problem, names, **kw):
    g = _grounder(problem, **kw)
    return g.ground(Skeleton.from_actions(g.task, names), None, time.monotonic() + FAR)


def test_toy_is_what_it_claims():
    p = toy()
    poses = {o.name: o.start for o in p.objects}
    for th in QUARTERS:
        assert hand_clearance(p, poses, "target", (0.45, 0.0, th), 0)


def test_toy_optimum_matches_brute_force():
    """The MIP's optimum equals the best of a fine grid of buffer poses and orientations."""
    p = toy()
    result = _ground(p, TOY_PLAN)
    assert result.status == GroundingStatus.GROUNDED and result.grounding.optimal
    best = math.inf
    h = 0.004
    x0, y0, x1, y1 = p.table.region.bounds()
    b1, target, goal = p.by_name["b1"].start, p.by_name["target"].start, p.goal_of("target")
    for bx, by in itertools.product(np.arange(x0, x1, h), np.arange(y0, y1, h)):
        # L1 path: b1's start -> buffer -> target -> goal (orientations change no position)
        cost = abs(bx - b1[0]) + abs(by - b1[1]) + abs(target[0] - bx) + abs(target[1] - by)
        if cost >= best:
            continue
        if _toy_feasible(p, (float(bx), float(by))):
            best = cost
    best += abs(goal[0] - target[0]) + abs(goal[1] - target[1])
    assert result.grounding.objective <= best + 1e-6
    assert result.grounding.objective >= best - 4 * h  # the grid's resolution


def _toy_feasible(p: Problem, buffer) -> bool:
    world = World.initial(p)
    for g_b1, r_b1, g_t, r_t in itertools.product(QUARTERS, repeat=4):
        steps = [
            ("pick(b1)", "b1", "grasp", "start", (*p.by_name["b1"].start[:2], g_b1)),
            ("place-buffer(b1)", "b1", "release", "buffer", (*buffer, r_b1)),
            ("pick(target)", "target", "grasp", "start", (0.45, 0.0, g_t)),
            ("place(target)", "target", "release", "goal", (0.3, 0.2, r_t)),
        ]
        w, ok = world, True
        for i, (name, obj, kind, loc, hand) in enumerate(steps):
            pose = w.poses[obj] if kind == "grasp" else w.released_pose(obj, hand)
            if kind == "release" and loc == "goal" and abs(pose[2] % math.pi) > 1e-9:
                ok = False  # the target's goal orientation is 0 (mod pi, it is square... any)
            if check_step(p, w.poses, obj, kind, hand, pose, i):
                ok = False
                break
            w = w.apply(GroundedStep(i, name, obj, kind, loc, hand, pose))
        if ok:
            return True
    return False


@settings(max_examples=6, deadline=None)
@given(size=st.integers(3, 4), seed=st.integers(0, 300))
def test_opt_iis_plans_validate_with_the_optimal_makespan(registry, size, seed):
    problem = op_problem(size, seed)
    spec, label = load_pipeline("opt-iis")
    plan = solve(problem, spec, registry, label, timeout_s=120)
    assert plan.status == "solved", plan.message
    assert validate(problem, plan) == []
    assert plan.stats.makespan == 2 * size
    assert plan.stats.objective is not None and plan.stats.objective_optimal is True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_optimum_is_no_worse_than_sampled_groundings(seed):
    """On the optimal skeleton, no SMP2 grounding (over many seeds) beats the MIP's optimum."""
    problem = op_problem(3, seed)
    spec, label = load_pipeline("opt-iis")
    from tamp_core.plugins import load_registry

    plan = solve(problem, spec, load_registry(), label, timeout_s=120)
    names = [a.name for a in plan.actions]
    task = ground(problem)
    skeleton = Skeleton.from_actions(task, names)
    backend = PlanarBackend(problem, task, None, 0)
    found = 0
    for s in range(200):
        sampler = SamplingGrounder(problem, task, SamplingOptions(mode="smp2"), s)
        r = sampler.ground(skeleton, backend.check_step, time.monotonic() + FAR)
        if r.status == GroundingStatus.GROUNDED:
            found += 1
            cost = path_cost([st.hand_pose for st in r.grounding.steps], "l1")
            assert plan.stats.objective <= cost + 1e-6
    assert found > 0


def test_highs_and_scip_agree_on_the_linear_optimum():
    p = toy()
    a = _ground(p, TOY_PLAN, solver="highs", objective="l1")
    b = _ground(p, TOY_PLAN, solver="scip", objective="l1")
    assert a.grounding.optimal and b.grounding.optimal
    assert a.grounding.objective == pytest.approx(b.grounding.objective, abs=1e-6)


def test_lazy_and_full_models_agree():
    problem = op_problem(4, 1)
    spec, label = load_pipeline("opt-iis")
    from tamp_core.plugins import load_registry

    plan = solve(problem, spec, load_registry(), label, timeout_s=120)
    names = [a.name for a in plan.actions]
    full = _ground(problem, names)
    lazy = _ground(problem, names, lazy=True)
    assert full.grounding.objective == pytest.approx(lazy.grounding.objective, abs=1e-6)


def cramped() -> Problem:
    """The toy on a table so small that b1 has nowhere to go: every buffer is infeasible."""
    data = toy().model_dump(mode="json")
    data["table"] = {"center": [0.44, 0.02], "size": [0.15, 0.10]}
    data["goals"] = [{"object": "target", "pose": [0.40, 0.04, 0.0]}]
    return Problem.model_validate(data)


def test_iis_is_infeasible_and_irreducible():
    """Every group of the IIS is needed: with all of them the model is infeasible, and
    without any one of them it becomes feasible."""
    p = cramped()
    g = _grounder(p)
    skeleton = Skeleton.from_actions(g.task, TOY_PLAN)
    result = g.ground(skeleton, None, time.monotonic() + FAR)
    assert result.status == GroundingStatus.INFEASIBLE
    # b1 fits on the table only where it blocks the target's pick or its place
    assert {(c.step, c.rule) for c in result.conflicts} == {
        (1, "table-region"),
        (2, "hand-clearance"),
        (3, "hand-clearance"),
    }
    gm = g.builder.build(skeleton)
    iis = [grp for grp in gm.groups if grp.conflict() in result.conflicts]
    assert len(iis) == len(result.conflicts)
    assert_irreducible(gm, iis, "highs")


def test_a_time_limit_inside_the_iis_search_is_a_reported_status():
    """The skeleton is proven infeasible, then the IIS search runs out of time: the result is
    infeasible with the reason and no conflicts (none was proven), never a grounding."""
    p = cramped()
    g = _grounder(p)
    skeleton = Skeleton.from_actions(g.task, TOY_PLAN)
    gm = g.builder.build(skeleton)
    assert run(make_solver("highs"), "highs", gm.model, 60).status == "infeasible"
    result = g._explain(gm, time.monotonic() - 1, list(gm.groups))  # the deadline has passed
    assert result.status == GroundingStatus.INFEASIBLE and result.grounding is None
    assert result.conflicts == () and "IIS search stopped" in result.reason


def test_the_three_iis_searches_agree():
    """Deletion filter, QuickXplain and SCIP's generateIIS find the same conflicts here."""
    a = _ground(cramped(), TOY_PLAN, iis="deletion")
    b = _ground(cramped(), TOY_PLAN, iis="quickxplain")
    c = _ground(cramped(), TOY_PLAN, solver="scip", iis="scip")
    assert a.status == b.status == c.status == GroundingStatus.INFEASIBLE
    assert set(a.conflicts) == set(b.conflicts) == set(c.conflicts)
    assert len(a.conflicts) == 3


def test_time_limit_is_a_status_not_a_grounding():
    """A skeleton whose program must be solved (the toy's: no conflict refutes it before a
    solve, and with time it is grounded) and no time left: the grounder reaches its first
    solve, which says so, and the result is the status ``timeout``, never a grounding or an
    infeasibility."""
    assert _ground(toy(), TOY_PLAN).status == GroundingStatus.GROUNDED
    g = _grounder(toy())
    solve_once, outcomes = g.solve_once, []

    def spied(gm, deadline, *args, **kwargs):
        outcome = solve_once(gm, deadline, *args, **kwargs)
        outcomes.append(outcome.status)
        return outcome

    g.solve_once = spied
    result = g.ground(Skeleton.from_actions(g.task, TOY_PLAN), None, time.monotonic() - 1)
    assert outcomes == ["timeout"]
    assert (result.status, result.reason) == (GroundingStatus.TIMEOUT, "no time left")
    assert result.grounding is None and result.conflicts == ()


def test_highs_with_a_quadratic_objective_is_a_configuration_error():
    with pytest.raises(ValueError, match="HiGHS cannot solve"):
        OptOptions(solver="highs", objective="squared")


def test_scip_squared_objective_is_optimal_and_valid():
    """SCIP's squared-objective grounding of the toy is proven optimal, and the independent
    validator accepts it as a plan."""
    from tamp_core.plan import solved_plan

    p = toy()
    r = _ground(p, TOY_PLAN, solver="scip", objective="squared")
    assert r.status == GroundingStatus.GROUNDED and r.grounding.optimal
    assert validate(p, solved_plan(p.name, "aabb-mip", r.grounding.steps)) == []


@pytest.mark.parametrize("seed", [0, 1])
def test_circle_variant_is_solved_by_the_miqcp(registry, seed):
    """``opt`` picks the circle MIQCP for round objects; its plan validates at makespan 2X."""
    from tamp_core.families.op import OpFamily

    problem = OpFamily().generate(3, seed, "circle")
    spec, label = load_pipeline("opt-iis")
    plan = solve(problem, spec, registry, label, timeout_s=120)
    assert plan.status == "solved", plan.message
    assert validate(problem, plan) == [] and plan.stats.makespan == 6


def test_scip_iis_needs_scip(registry, tmp_path, capsys):
    """Asking HiGHS for SCIP's IIS is bad input naming the option, exit code 2: one line
    naming the pipeline file and ``grounder.options.iis``, saying that it needs SCIP; nothing
    is solved or written."""
    from tamp_core.cli import main

    pipeline = tmp_path / "p.yaml"
    pipeline.write_text(
        "task_planner: {name: smt}\ngrounder: {name: aabb-mip, options: {solver: highs, "
        "objective: l1, iis: scip}}\nfeedback: iis\nmotion: {name: planar}\n"
    )
    problem = tmp_path / "op.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(problem)]) == 0
    capsys.readouterr()
    assert main(["solve", str(problem), "--pipeline", str(pipeline), "--out", str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert err.splitlines() == [
        f"tamp: error: {pipeline}: grounder.options.iis: iis: scip needs solver: scip"
    ]
    assert out == "" and not (tmp_path / "plan.json").exists()


def test_gurobi_cross_check():
    """Where gurobipy is installed (its size-limited licence: a test oracle only, never a
    dependency), Gurobi finds the same optimum and judges our IIS infeasible and irreducible."""
    pytest.importorskip("gurobipy")
    from pyomo.contrib.solver.common.factory import SolverFactory
    from pyomo.contrib.solver.common.results import TerminationCondition

    gurobi = SolverFactory("gurobi_persistent")

    def solve_with_gurobi(model):
        return gurobi.solve(model, load_solutions=False, raise_exception_on_nonoptimal_result=False)

    g = _grounder(toy())
    gm = g.builder.build(Skeleton.from_actions(g.task, TOY_PLAN))
    res = solve_with_gurobi(gm.model)
    assert res.termination_condition == TerminationCondition.convergenceCriteriaSatisfied
    res.solution_loader.load_vars()
    cost = path_cost([gm.hand_pose(t) for t in range(len(TOY_PLAN))], "l1")
    ours = _ground(toy(), TOY_PLAN)
    assert cost == pytest.approx(ours.grounding.objective, abs=1e-6)

    result = _ground(cramped(), TOY_PLAN)
    g = _grounder(cramped())
    gm = g.builder.build(Skeleton.from_actions(g.task, TOY_PLAN))
    gm.model.objective.deactivate()
    iis = {grp for grp in gm.groups if grp.conflict() in result.conflicts}

    def infeasible(active) -> bool:
        for grp, block in gm.groups.items():
            block.activate() if grp in active else block.deactivate()
        return solve_with_gurobi(gm.model).termination_condition in (
            TerminationCondition.provenInfeasible,
            TerminationCondition.infeasibleOrUnbounded,
        )

    assert infeasible(iis)
    assert not any(infeasible(iis - {grp}) for grp in iis)


def test_a_skeleton_with_nothing_to_decide_is_grounded_not_an_error():
    """One object, its goal free of everything: no constraint and a constant objective (HiGHS
    reports such an empty model's termination as 'unknown')."""
    data = op_problem(3, 0).model_dump(mode="json")
    data["objects"] = [
        {
            "name": "target",
            "shape": {"type": "box", "size": [0.03, 0.03, 0.03]},
            "start": [0.4, 0.0, 0.0],
        }
    ]
    data["goals"] = [{"object": "target", "pose": [0.5, 0.1, 0.0]}]
    r = _ground(Problem.model_validate(data), ["pick(target)", "place(target)"])
    assert r.status == GroundingStatus.GROUNDED and r.grounding.optimal
    assert r.grounding.objective == pytest.approx(0.2)


def test_a_solver_that_is_not_installed_is_a_reported_error(tmp_path):
    """In a process where highspy cannot be imported (as if never installed), opt-iis ends
    with status error naming the solver and what to install, not a traceback."""
    import subprocess
    import sys

    script = """
import sys
sys.modules["highspy"] = None  # any import of it now fails, as when it is not installed
from tamp_core.families.op import OpFamily
from tamp_core.loop import solve
from tamp_core.pipeline import load_pipeline
from tamp_core.plugins import load_registry
from tests.plugins.grounders.optimization.irreducible import assert_irreducible
spec, label = load_pipeline("opt-iis")
plan = solve(OpFamily().generate(3, 0), spec, load_registry(), label, timeout_s=60)
print(plan.status, "|", plan.message)
"""
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=True
    )
    status, message = out.stdout.strip().splitlines()[-1].split(" | ", 1)
    assert status == "error"
    assert "'highs' is not available" in message and "pip install highspy" in message


def test_the_search_and_its_solver_are_imported_with_the_grounder_not_in_its_first_grounding():
    """Making the grounder (the set-up) imports the search's modules and the solver's, so that
    a skeleton's grounding, which the planning time counts, imports nothing; before it is
    made, none of them is imported."""
    import subprocess
    import sys

    script = """
import sys
from tamp_core.domains import ground
from tamp_core.families.op import OpFamily
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
names = ["tamp_grounder_opt.search.confined", "tamp_grounder_opt.search.relax", "highspy"]
before = [n for n in names if n in sys.modules]
problem = OpFamily().generate(3, 0)
AabbMipGrounder(problem, ground(problem), OptOptions(solver="highs", objective="l1"), 0)
print(before, [n for n in names if n not in sys.modules])
"""
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=True
    )
    assert out.stdout.strip().splitlines()[-1] == "[] []"


SEED_104_GREEDY = (
    "pick(o1) place-buffer(o1) pick(o5) place-buffer(o5) pick(o8) place(o8) pick(o7) "
    "place-buffer(o7) pick(o9) place-buffer(o9) pick(o0) place(o0) pick(o3) place-buffer(o3) "
    "pick(o6) place-buffer(o6) pick(o4) place(o4) pick-buffer(o7) place-buffer(o7) "
    "pick-buffer(o9) place(o9) pick-buffer(o3) place(o3) pick-buffer(o5) place-buffer(o5) "
    "pick-buffer(o1) place-buffer(o1) pick-buffer(o6) place-buffer(o6) pick-buffer(o7) "
    "place(o7) pick-buffer(o1) place-buffer(o1) pick-buffer(o6) place(o6) pick-buffer(o1) "
    "place(o1) pick(o2) place-buffer(o2) pick-buffer(o5) place(o5) pick-buffer(o2) place(o2)"
)
"""The greedy rearrangement's skeleton of ``rearrange`` circles n = 10, D = 0.6, seed 104, as
it was when the bug below was found (its search has changed since)."""


@pytest.mark.slow
def test_coupled_discs_are_decided_within_the_grounders_deadline():
    """``rearrange`` circles n = 10, D = 0.6, seed 104, the greedy rearrangement's skeleton of
    44 actions: its lone discs' coupled buffers went to SCIP with no time limit (the check
    before the one solve took no deadline), and the grounding, given 8 s, had not returned
    after 300. It must now end within SCIP's reaction to its limit; the child that grounds is
    stopped, and the test failed, 3 s past the deadline."""
    from tamp_core.families.rearrange import RearrangeFamily
    from tamp_core.pipeline import assemble
    from tamp_core.plugins import load_registry
    from tamp_core.skeleton import Skeleton
    from tamp_core.supervise import supervised

    problem = RearrangeFamily().generate(10, 104, "circle", 0.6)
    task = ground(problem)
    skeleton = Skeleton.from_actions(task, SEED_104_GREEDY.split())
    registry = load_registry()
    spec, _ = load_pipeline("opt-iis", registry)
    parts = assemble(spec, registry, problem, task, "opt-iis")
    check = parts.motion.check_step

    def work(_send):
        return parts.grounder.ground(skeleton, check, deadline).status

    deadline = time.monotonic() + 8.0
    status = supervised(work, deadline, lambda _note: None, grace_s=3.0)
    assert status in (GroundingStatus.TIMEOUT, GroundingStatus.GROUNDED)
