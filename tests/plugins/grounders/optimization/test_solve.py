"""Solving through Pyomo: no solver writes through a pipe that can fill (issue 23, 2)."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from pyomo.common.tee import capture_output
from tamp_grounder_opt.backends.solve import SILENT, _options, solver_output_discarded

from tamp_core.cli import main


@pytest.mark.parametrize("name", ["highs", "scip", "gurobi"])
@pytest.mark.parametrize("gap", [0.0, 1e-4])
@pytest.mark.parametrize("nodes", [None, 50])
def test_every_solver_is_asked_to_log_nothing(name, gap, nodes):
    """Whatever a solve asks (a proof, a gap, a node cap), each Pyomo-driven solver's own log
    is off: a log that is never written cannot fill a pipe."""
    options = _options(name, gap, nodes)
    assert SILENT[name].items() <= options.items()
    off = {"scip": ("display/verblevel", 0), "gurobi": ("OutputFlag", 0)}
    if name in off:
        key, value = off[name]
        assert options[key] == value
    else:
        assert options["output_flag"] is False and options["log_to_console"] is False


def _is_pipe(fd: int) -> bool:
    return stat.S_ISFIFO(os.fstat(fd).st_mode)


def test_pyomo_capture_puts_no_pipe_under_the_solver():
    """Inside :func:`solver_output_discarded`, Pyomo's ``capture_output(capture_fd=True)`` (as
    its SCIP, HiGHS and Gurobi interfaces solve) leaves descriptors 1 and 2 on a file that
    cannot fill, and more than a pipe's 64 KiB written there from C-level descriptors
    returns; afterwards Pyomo captures descriptors again as before."""
    with solver_output_discarded(), capture_output(capture_fd=True):
        assert not _is_pipe(1) and not _is_pipe(2)
        os.write(1, b"x" * (1 << 18))
        os.write(2, b"x" * (1 << 18))
    with capture_output(capture_fd=True):
        assert _is_pipe(1)


def test_python_output_during_a_solve_still_reaches_its_stream(capfd):
    """Only the solver's descriptors are discarded: what Python itself prints during a solve
    (Pyomo's warnings) goes where it went before."""
    capfd.readouterr()
    with solver_output_discarded():
        print("from python", flush=True)
        print("to stderr", file=sys.stderr, flush=True)
        os.write(1, b"from C\n")
    out, err = capfd.readouterr()
    assert out == "from python\n" and err == "to stderr\n"


def test_the_direct_scip_solves_write_nowhere(capfd, monkeypatch):
    """``points_apart`` solves with PySCIPOpt directly, outside Pyomo: what its solver writes
    from C on descriptor 1 (SoPlex's "Cannot set feasibility tolerance to small value 1e-12
    without GMP", past SCIP's hidden output, in rearrange D = 0.6 searches) is discarded,
    the way ``solver_output_discarded`` does for Pyomo's solves, and the answer is SCIP's."""
    import pyscipopt
    from tamp_grounder_opt.backends import Point, points_apart

    class Noisy(pyscipopt.Model):
        def optimize(self):
            os.write(1, b"Cannot set feasibility tolerance to small value 1e-12 without GMP\n")
            super().optimize()

    monkeypatch.setattr(pyscipopt, "Model", Noisy)
    capfd.readouterr()
    box = (0.0, 1.0, 0.0, 1.0)
    assert points_apart({0: Point(box), 1: Point(box)}, [(0, 1, 0.5)], None) is True
    assert points_apart({0: Point(box), 1: Point(box)}, [(0, 1, 2.0)], None) is False
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.slow
def test_a_scip_solve_that_logs_a_lot_ends_at_its_timeout(tmp_path: Path):
    """Issue 23, 2: cylinders at density 0.5 (``circle-miqcp`` on SCIP). One of this instance's
    programs keeps SCIP branching for over 20 s, printing a line per 100 nodes: before the fix
    its log filled Pyomo's 64 KiB pipe while ``optimize()`` held the GIL, and ``tamp solve
    --timeout 20`` slept at 0 % CPU for ever (it still slept 45 s in). Now it ends at its own
    timeout, well inside the harness's, and prints only its summary."""
    problem = tmp_path / "cylinders.yaml"
    args = ["--size", "5", "--density", "0.5", "--seed", "1", "--shape", "circle"]
    assert main(["generate", "rearrange", *args, "-o", str(problem)]) == 0
    solve = [sys.executable, "-m", "tamp_core.cli", "solve", str(problem)]
    solve += ["--pipeline", "opt-iis", "--timeout", "20", "--out", str(tmp_path / "out")]
    try:
        done = subprocess.run(solve, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired as err:
        pytest.fail(f"tamp solve --timeout 20 still running after 60 s: {err}")
    lines = done.stdout.splitlines()
    assert lines[0].startswith("rearrange-d50-n5-seed1 with opt-iis: "), done.stdout
    assert "SCIP" not in done.stdout and done.stderr == ""


@pytest.mark.parametrize("seed", [29, 225])
def test_a_proof_that_highs_ends_within_its_tolerances_is_a_proof(seed: int):
    """OP-4 seeds 29 and 225: asked to close the gap to PROOF_GAP (1e-7), HiGHS converges
    2.2e-7 and 8.8e-7 above its bound (its tolerances are 1e-6). Within PROVEN_GAP that is
    the optimum proven, not an unproven grounding; the plan validates, and its bound is the
    objective's to PROVEN_GAP."""
    from tamp_grounder_opt.backends.outcome import PROOF_GAP, PROVEN_GAP

    from tamp_core.loop import solve
    from tamp_core.plugins import load_registry
    from tamp_core.validate import validate
    from tests.conftest import op_problem

    assert PROOF_GAP < PROVEN_GAP == 1e-6
    problem = op_problem(4, seed)
    plan = solve(problem, "opt-iis", load_registry(), timeout_s=120)
    assert plan.status == "solved" and validate(problem, plan) == []
    assert plan.stats.objective_optimal is True
    gap = plan.stats.objective - plan.stats.objective_bound
    assert 0 <= gap <= PROVEN_GAP * max(1.0, plan.stats.objective)


def _two_choices():
    """``min x`` with ``x >= 0.5 + b`` over a binary ``b``: 0.5 with b free, 1.5 with b fixed
    at 1."""
    import pyomo.environ as pyo

    m = pyo.ConcreteModel()
    m.b = pyo.Var(domain=pyo.Binary)
    m.x = pyo.Var(bounds=(0, 10))
    m.low = pyo.Constraint(expr=m.x >= 0.5 + m.b)
    m.objective = pyo.Objective(expr=m.x)
    return m


@pytest.mark.parametrize("name", ["highs", "scip"])
@pytest.mark.parametrize("vars_only", [False, True])
def test_a_solve_after_fixing_sees_the_fixed_binary(name: str, vars_only: bool):
    """The polish fixes binaries and solves again with ``vars_only`` (HiGHS's interface then
    checks the variables alone): the optimum moves with the fixed binary, exactly as after a
    full check of the model, and HiGHS gets it as a fixed column. SCIP's interface, which has
    no such settings, checks everything (given them, it refused the solve, and every circle
    polish failed)."""
    from tamp_grounder_opt.backends import make_solver, run

    m = _two_choices()
    solver = make_solver(name)
    first = run(solver, name, m, 60.0)
    assert first.status == "optimal" and first.objective == pytest.approx(0.5)
    m.b.fix(1)
    fixed = run(solver, name, m, 60.0, vars_only=vars_only)
    assert fixed.status == "optimal" and fixed.objective == pytest.approx(1.5)
    if name == "highs":
        lp = solver._solver_model.getLp()
        column = solver._pyomo_var_to_solver_var_map[id(m.b)]
        assert lp.col_lower_[column] == lp.col_upper_[column] == 1.0
    m.b.unfix()
    again = run(solver, name, m, 60.0, vars_only=vars_only)
    assert again.status == "optimal" and again.objective == pytest.approx(0.5)


@pytest.mark.parametrize("started", [True, False])
def test_scip_starts_from_every_variables_value(started: bool):
    """A disc's centre (continuous) kept 0.5 from a fixed one, its squared move from (0, 0) in
    an epigraph ``t``, a mutable weight (a fixed variable in SCIP) and a binary its bounds fix
    at 1 that holds 0, a variable above its bounds and one with no value. With SCIP stopped at its first solution, that solution is the start
    given (every variable's value, ``t`` and the weight included, each value moved into its
    bounds), which Pyomo's own start (the integers only) could not give; without the start,
    SCIP's first is another point."""
    import pyomo.environ as pyo
    from tamp_grounder_opt.backends.solve import _start_every_value, make_solver

    m = pyo.ConcreteModel()
    m.x, m.y = pyo.Var(bounds=(-1, 1)), pyo.Var(bounds=(-1, 1))
    m.t = pyo.Var(domain=pyo.NonNegativeReals)
    m.w = pyo.Param(mutable=True, initialize=1.0)
    m.apart = pyo.Constraint(expr=(m.x - 0.1) ** 2 + m.y**2 >= 0.25)
    m.square = pyo.Constraint(expr=m.t >= m.x**2 + m.y**2)
    m.z = pyo.Var(domain=pyo.Binary, bounds=(1, 1), initialize=0)  # fixed by its bounds
    m.v = pyo.Var(bounds=(0, 0.5), initialize=0.9)  # above its bounds
    m.u = pyo.Var(bounds=(0.25, 1))  # no value
    m.objective = pyo.Objective(expr=m.w * m.t + m.z + m.v + m.u)
    m.x.set_value(0.9), m.y.set_value(0.9), m.t.set_value(1.62)
    solver = make_solver("scip")
    if started:
        _start_every_value(solver, m)
    options = {**_options("scip", 0.0, None), "limits/solutions": 1}
    with solver_output_discarded():
        res = solver.solve(
            m,
            load_solutions=False,
            raise_exception_on_nonoptimal_result=False,
            solver_options=options,
            warmstart_discrete_vars=started,
        )
    assert (res.incumbent_objective == pytest.approx(3.37, abs=1e-9)) is started


def test_a_node_limit_says_it_was_a_node_limit():
    """A try ended by its node limit is reported as that (a -vv line said "time limit")."""
    from tamp_grounder_opt.backends.solve import make_solver, run

    from tests.plugins.grounders.optimization.test_outer import _program
    from tests.plugins.grounders.optimization.test_race import BRANCHING

    outcome = run(make_solver("scip"), "scip", _program(*BRANCHING), 60, nodes=1)
    assert outcome.status in ("feasible", "timeout")
    assert "node limit" in outcome.reason and "time" not in outcome.reason


def _one_side_chosen(chosen: float):
    """The row "one side of the pair" over four selectors, the second fixed at ``chosen``."""
    import pyomo.environ as pyo

    m = pyo.ConcreteModel()
    m.d = pyo.Var(range(4), domain=pyo.Binary)
    m.x = pyo.Var(bounds=(0, 1))
    m.one_side = pyo.Constraint(expr=sum(m.d[k] for k in range(4)) >= 1)
    m.near = pyo.Constraint(expr=m.x >= 0.5 * m.d[1])
    for k in range(4):
        m.d[k].fix(0.0)
    m.d[1].fix(chosen)
    m.objective = pyo.Objective(expr=m.x)
    return m


def test_a_loaded_solution_leaves_each_fixed_variable_at_its_fixed_value():
    """HiGHS returned a binary the polish had fixed at 1 as 0.9999999999999997 (OP-9 seed 10);
    whatever a solution says of a fixed variable, the variable keeps the value it was fixed
    at, and the free ones take the solution's."""
    from tamp_grounder_opt.backends.solve import keeping_fixed_values

    m = _one_side_chosen(1.0)

    def load():  # what HiGHS's loader did: every column's value, fixed ones included
        m.d[1].set_value(0.9999999999999997, skip_validation=True)
        m.x.set_value(0.5)

    keeping_fixed_values(m, load)
    assert m.d[1].value == 1.0 and m.x.value == 0.5
    assert [m.d[k].value for k in (0, 2, 3)] == [0.0, 0.0, 0.0]


def test_a_highs_solve_of_a_fixed_program_keeps_the_fixed_values():
    """The same through a real HiGHS solve, the polish's way (the binaries fixed, the
    persistent interface told only the variables changed)."""
    from tamp_grounder_opt.backends import make_solver, run

    m = _one_side_chosen(1.0)
    solver = make_solver("highs")
    got = run(solver, "highs", m, 60.0, vars_only=True)
    assert got.status == "optimal" and got.objective == pytest.approx(0.5)
    assert [m.d[k].value for k in range(4)] == [0.0, 1.0, 0.0, 0.0]


def test_the_size_of_a_program_whose_fixed_row_misses_by_a_rounding_is_still_counted():
    """``-vv`` logs each program's size through Pyomo's standard-form writer, which calls a
    row whose variables are all fixed "trivially infeasible" when it misses its bound by
    3e-16: the log counts the rows instead, and the solve goes on (it ended in an error)."""
    from tamp_grounder_opt.tools.export import program_size

    assert program_size(_one_side_chosen(0.9999999999999997)) == (5, 2, 4)
    assert program_size(_one_side_chosen(1.0))[1] == 1  # the standard form drops the fixed row


FOUR_DISCS = [
    (-0.16245616529030604, -0.18866100939119748),
    (0.1343060415679479, -0.02689317283797865),
    (0.1049120329831768, -0.19915757865955575),
    (-0.021845122378079423, 0.08861601293631305),
]
"""Targets of four discs 0.2 apart, each drawn to its own: the optimum has discs touching."""


def _discs_drawn_to(targets, apart: float = 0.2):
    """Points in the square [-1, 1]², each at least ``apart`` from the others, the sum of
    their squared distances to ``targets`` minimised: a circle program in miniature."""
    import pyomo.environ as pyo

    m = pyo.ConcreteModel()
    n = range(len(targets))
    m.x = pyo.Var(n, bounds=(-1, 1))
    m.y = pyo.Var(n, bounds=(-1, 1))
    m.t = pyo.Var(n, bounds=(0, None))
    m.near = pyo.Constraint(
        n, rule=lambda m, i: (m.x[i] - targets[i][0]) ** 2 + (m.y[i] - targets[i][1]) ** 2 <= m.t[i]
    )
    pairs = [(i, j) for i in n for j in n if i < j]
    m.apart = pyo.Constraint(
        pairs, rule=lambda m, i, j: (m.x[i] - m.x[j]) ** 2 + (m.y[i] - m.y[j]) ** 2 >= apart**2
    )
    m.objective = pyo.Objective(expr=sum(m.t[i] for i in n))
    return m


def test_a_scip_proof_ends_once_the_gap_is_within_the_proof_gap(monkeypatch):
    """A SCIP proof stops at PROOF_GAP, not at a gap of exactly 0: SCIP's spatial
    branching spends its longest stretch closing the last 1e-8 where discs touch (OP-8 seed
    2 with cylinders: 8.5 s to a gap of 8.7e-8, not closed in 297 s, and no plan). Here
    SCIP proves within 1000 nodes the optimum that a gap of exactly 0 leaves open past
    them; the bound is the optimum's to PROOF_GAP, and the optimum the one that the gap of
    0 proves in the end."""
    from tamp_grounder_opt.backends import solve
    from tamp_grounder_opt.backends.outcome import PROOF_GAP

    def proof(nodes: int | None):
        return solve.run(
            solve.make_solver("scip"), "scip", _discs_drawn_to(FOUR_DISCS), 60, nodes=nodes
        )

    within = proof(1000)
    assert within.status == "optimal", within
    assert 0 <= within.objective - within.bound <= PROOF_GAP
    monkeypatch.setattr(solve, "_scip_gaps", lambda gap: {"limits/gap": 0.0})
    assert proof(1000).status == "feasible"  # a gap of 0: still open at the node limit
    exact = proof(None)
    assert exact.status == "optimal"
    assert abs(within.objective - exact.objective) <= PROOF_GAP
