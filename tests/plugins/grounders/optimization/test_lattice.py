"""Programs on an integer lattice: sound always, exact when the data are on the lattice."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.backends.cpsat import CpSatSolver
from tamp_grounder_opt.backends.lattice import LatticeError, translate
from tamp_grounder_opt.backends.program import from_file, from_pyomo, mark_valid, write
from tamp_grounder_opt.backends.solve import make_solver, run

STEP = 1e-3
"""Far above HiGHS's MIP feasibility tolerance (1e-6), which makes its optima up to that much
too good: at 1e-5, a difference row of 4 steps came out 3.9 steps tight. (Grounding programs
keep a 1e-5 m margin for that reason.)"""
HIGHS_TOL = 1e-5


def _on(n: int) -> float:
    return n * STEP


def tension_program(data) -> pyo.ConcreteModel:
    """An L1 path length over difference constraints and big-M disjunctions: the shape of a
    grounding program. ``data``: the box, difference rows, disjunctive pairs, path, all in
    lattice steps. As in a grounding program, the box is a rule (rows) and the variable bounds
    only confine: ``off`` wider (off the lattice unless 0); the big-M of each disjunction comes
    from them."""
    n, lo, hi, rows, pairs, path, off = data
    m = pyo.ConcreteModel()
    m.x = pyo.Var(range(n), bounds=(_on(lo) - off, _on(hi) + off))
    m.rows = pyo.ConstraintList()
    for i in range(n):
        m.rows.add(m.x[i] >= _on(lo))
        m.rows.add(m.x[i] <= _on(hi))
    for i, j, c in rows:
        m.rows.add(m.x[i] - m.x[j] >= _on(c))
    m.d = pyo.Var(range(len(pairs)), range(2), domain=pyo.Binary)
    for k, (i, j, gap) in enumerate(pairs):
        big = (hi - lo) * STEP + 2 * off + _on(gap)
        m.rows.add(m.x[i] - m.x[j] >= _on(gap) - big * (1 - m.d[k, 0]))
        m.rows.add(m.x[j] - m.x[i] >= _on(gap) - big * (1 - m.d[k, 1]))
        m.rows.add(m.d[k, 0] + m.d[k, 1] >= 1)
    m.u = pyo.Var(range(len(path) - 1), domain=pyo.NonNegativeReals)
    m.l1 = pyo.ConstraintList()
    for k, (a, b) in enumerate(zip(path, path[1:], strict=False)):
        ea = m.x[a] if isinstance(a, int) else _on(a[0])
        eb = m.x[b] if isinstance(b, int) else _on(b[0])
        m.l1.add(m.u[k] >= eb - ea)
        m.l1.add(m.u[k] >= ea - eb)
    m.objective = pyo.Objective(expr=sum(m.u.values()))
    return m


@st.composite
def tension_data(draw, off=None):
    n = draw(st.integers(2, 4))
    lo = draw(st.integers(-50, 0))
    hi = lo + draw(st.integers(20, 80))
    var = st.integers(0, n - 1)
    rows = draw(st.lists(st.tuples(var, var, st.integers(-30, 30)), max_size=3))
    rows = [(i, j, c) for i, j, c in rows if i != j]
    pairs = draw(st.lists(st.tuples(var, var, st.integers(1, 15)), max_size=3))
    pairs = [(i, j, g) for i, j, g in pairs if i != j]
    ends = st.one_of(var, st.tuples(st.integers(lo, hi)))
    path = draw(st.lists(ends, min_size=2, max_size=6))
    return n, lo, hi, rows, pairs, path, 0.0 if off is None else draw(off)


def _highs(model):
    return run(make_solver("highs"), "highs", model, 60)


def _cpsat(model, step=STEP):
    return run(CpSatSolver(step, 1), "cpsat", model, 60)


@settings(max_examples=40, deadline=None)
@given(data=tension_data(off=st.sampled_from([0.0, 3.3e-7, 1.234e-4])))
def test_on_the_lattice_the_optimum_is_the_continuous_one(data):
    """Data on the lattice (bounds anywhere: they only confine): CP-SAT proves the same optimum
    as HiGHS, or the same infeasibility."""
    model = tension_program(data)
    assert translate(from_pyomo(model), STEP).exact
    a, b = _highs(model), _cpsat(model)
    assert a.status in ("optimal", "infeasible")
    assert b.status == a.status
    if a.status == "optimal":
        assert b.objective == pytest.approx(a.objective, abs=HIGHS_TOL)


@settings(max_examples=40, deadline=None)
@given(data=tension_data(), below=st.integers(0, 3))
def test_a_cap_on_the_cost_says_whether_anything_is_that_cheap(data, below):
    """The row "costs at most B" (the objective's own coefficients) is a cap on the lattice
    objective, and keeps the program exact: CP-SAT finds the optimum under a cap at it, and
    nothing under a cap ``below`` steps lower (less by a thousandth of a step at ``below``
    0)."""
    model = tension_program(data)
    a = _highs(model)
    if a.status != "optimal":
        return
    cap = a.objective - (below * STEP if below else STEP / 1000)
    for limit, feasible in ((a.objective + STEP / 1000, True), (cap, False)):
        model.budget = pyo.Constraint(expr=sum(model.u.values()) <= limit)
        lat = translate(from_pyomo(model), STEP)
        assert lat.exact and lat.cap is not None
        b = _cpsat(model)
        if feasible:
            assert b.status == "optimal"
            assert b.objective == pytest.approx(a.objective, abs=HIGHS_TOL)
        else:
            assert b.status == "infeasible"
        model.del_component(model.budget)


def test_a_row_like_the_objective_but_not_it_stays_a_row():
    """Only a row with exactly the objective's coefficients is a cap."""
    model = tension_program((2, 0, 40, [], [], [0, 1, (5,)], 0.0))
    model.budget = pyo.Constraint(expr=2 * model.u[0] + model.u[1] <= 1.0)
    with pytest.raises(LatticeError, match="no finite bounds"):
        translate(from_pyomo(model), STEP)


@settings(max_examples=40, deadline=None)
@given(
    data=tension_data(off=st.just(0.0)),
    step=st.sampled_from([3e-3, 7e-3, 2.5e-2]),
)
def test_off_the_lattice_no_rule_is_broken_and_nothing_is_called_proven(data, step):
    """On a lattice the data are off, every point CP-SAT returns satisfies the continuous rows;
    it is never called optimal nor infeasible without the proof, and never beats HiGHS."""
    model = tension_program(data)
    exact = translate(from_pyomo(model), step).exact
    a, b = _highs(model), _cpsat(model, step)
    if b.status in ("optimal", "feasible"):
        for con in model.component_data_objects(pyo.Constraint, active=True):
            body = pyo.value(con.body)
            assert con.lower is None or body >= pyo.value(con.lower) - 1e-9
            assert con.upper is None or body <= pyo.value(con.upper) + 1e-9
        assert a.status == "optimal" and b.objective >= a.objective - HIGHS_TOL
        if b.status == "optimal":
            assert exact and b.objective == pytest.approx(a.objective, abs=HIGHS_TOL)
        else:
            assert "lattice" in b.reason
    if b.status == "infeasible":
        assert exact and a.status == "infeasible"
    if not exact:
        assert b.status not in ("optimal", "infeasible")


def test_a_crossing_off_the_lattice_is_optimal_on_the_lattice_only():
    """u >= x and u >= step - x cross at half a step: the continuous optimum (u = step/2) is
    off the lattice, and the lattice's (u = step) is reported as what it is."""
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(-1, 1))
    m.u = pyo.Var(domain=pyo.NonNegativeReals)
    m.c = pyo.ConstraintList()
    m.c.add(m.u >= m.x)
    m.c.add(m.u >= STEP - m.x)
    m.objective = pyo.Objective(expr=m.u)
    lat = translate(from_pyomo(m), STEP)
    assert not lat.exact and "cross off the lattice" in lat.why_not_exact()
    out = _cpsat(m)
    assert out.status == "feasible" and "optimal on the 0.001 m lattice only" in out.reason
    assert out.objective == pytest.approx(STEP) and _highs(m).objective == pytest.approx(STEP / 2)


def test_a_big_m_row_becomes_an_indicator_row():
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0.0, 0.123456789))
    m.d = pyo.Var(domain=pyo.Binary)
    m.c = pyo.Constraint(expr=m.x >= 5 * STEP - 0.0654321 * (1 - m.d))
    lat = translate(from_pyomo(m), STEP)
    assert lat.indicators == 1 and lat.exact
    (row,) = lat.rows
    assert row.coefs == [1] and row.lo == 5 and row.literal[1] == 1


def test_an_unbounded_variable_that_is_not_an_epigraph_is_an_error():
    m = pyo.ConcreteModel()
    m.x = pyo.Var()
    m.y = pyo.Var(bounds=(0, 1))
    m.c = pyo.Constraint(expr=m.x + m.y >= 0.5)
    m.objective = pyo.Objective(expr=m.y - m.x)
    with pytest.raises(LatticeError, match="no finite bound"):
        translate(from_pyomo(m), STEP)
    out = _cpsat(m)
    assert out.status == "error" and out.reason.startswith("cpsat: variable x")


def test_a_cut_marked_valid_keeps_the_proof():
    """A bound on a sum of move costs (not a difference constraint) is taken only as a marked
    valid inequality, which it is (it cuts off no grounding): then the proof holds. Unmarked,
    the move costs are no longer epigraph variables, and have no bound to put on a lattice."""

    def model(marked: bool):
        m = tension_program((2, 0, 100, [(0, 1, 20)], [], [(0,), 0, 1, (100,)], 0.0))
        m.cuts = pyo.ConstraintList()
        m.cuts.add(m.u[0] + m.u[1] >= 20.5 * STEP)
        if marked:
            mark_valid(m.cuts)
        return m

    with pytest.raises(LatticeError, match="mark_valid"):
        translate(from_pyomo(model(False)), STEP)
    marked = model(True)
    assert translate(from_pyomo(marked), STEP).exact
    out = _cpsat(marked)
    assert out.status == "optimal"
    assert out.objective == pytest.approx(_highs(marked).objective, abs=HIGHS_TOL)


def test_an_mps_file_gives_the_same_lattice_program(tmp_path):
    model = tension_program((3, -10, 60, [(0, 1, 5)], [(1, 2, 7)], [(0,), 0, 1, 2, (3,)], 0.0))
    path = tmp_path / "p.mps"
    model.write(str(path), io_options={"symbolic_solver_labels": True})
    a, b = translate(from_pyomo(model), STEP), translate(from_file(path), STEP)
    assert a.exact and b.exact
    assert len(a.rows) == len(b.rows) and sorted(a.objective.values()) == sorted(
        b.objective.values()
    )
    assert np.array_equal(np.sort(a.lo), np.sort(b.lo))


def test_a_written_file_keeps_the_valid_mark(tmp_path):
    """Exported programs carry the grounder's cuts: their rows are written as ``valid_...``, so
    the file read back is still exact on the lattice."""
    m = tension_program((2, 0, 100, [(0, 1, 20)], [], [(0,), 0, 1, (100,)], 0.0))
    m.cuts = pyo.ConstraintList()
    m.cuts.add(m.u[0] + m.u[1] >= 20.5 * STEP)
    mark_valid(m.cuts)
    path = tmp_path / "p.mps"
    write(from_pyomo(m), path)
    back = from_file(path)
    assert back.valid is not None and back.valid.sum() == 1
    assert translate(back, STEP).exact
