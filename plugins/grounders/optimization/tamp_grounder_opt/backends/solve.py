"""Solving a grounding model with HiGHS, SCIP, Gurobi or CP-SAT, and reading back the proven
status.

A grounding is called optimal only when the solver, asked for a proof, says it converged, its
bound within :data:`~.outcome.PROVEN_GAP` of its incumbent (HiGHS and SCIP are asked to close
the gap to :data:`~.outcome.PROOF_GAP`); a time limit, a solver that is missing, or a solver
that cannot handle the model are outcomes with a reason, never an exception and never a
grounding presented as optimal.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from types import MappingProxyType

import pyomo.common.tee as pyomo_tee
import pyomo.environ as pyo  # noqa: F401 - must precede the solver factory (else it returns None)
from pyomo.common.enums import CaptureOutputMode
from pyomo.contrib.solver.common.factory import SolverFactory
from pyomo.contrib.solver.common.results import SolutionStatus, TerminationCondition
from pyomo.core.expr.visitor import identify_variables

from tamp_grounder_opt.backends.highs import HIGHS_SEARCH
from tamp_grounder_opt.backends.outcome import PROOF_GAP, Outcome, proven

SOLVERS = {"highs": "highs", "scip": "scip_persistent", "gurobi": "gurobi_persistent"}
"""Solvers driven through Pyomo's persistent interfaces; ``cpsat`` is ours (:mod:`cpsat`)."""
INSTALL = {
    "highs": "pip install highspy",
    "scip": "pip install pyscipopt",
    "gurobi": "pip install 'tamp-grounder-opt[gurobi]', which brings gurobipy and its "
    "size-limited licence",
    "cpsat": "pip install ortools",
}
VARS_ONLY = MappingProxyType(
    {
        "check_for_new_or_removed_constraints": False,
        "check_for_new_or_removed_vars": False,
        "check_for_new_or_removed_params": False,
        "check_for_new_objective": False,
        "update_constraints": False,
        "update_vars": True,
        "update_parameters": False,
        "update_named_expressions": False,
        "update_objective": False,
    }
)
"""A persistent interface's checks before a solve (``auto_updates``) when only variables
changed: the scan of every constraint that the default makes was most of the time of the
polish (:meth:`tamp_grounder_opt.grounder._OptimizationGrounder._polish`), which only fixes
binaries."""
GUROBI_LIMIT = 2000
"""Variables and rows that gurobipy's pip licence allows (each)."""


def make_solver(name: str, lattice_m: float = 1e-5, workers: int = 2):
    """A persistent solver interface (for ``cpsat``: a translation to a lattice of
    ``lattice_m`` metres, solved with ``workers`` workers; for ``outer``: the exact outer
    approximation on HiGHS of :mod:`.outer`), or ValueError saying why there is
    none."""
    if name == "outer":
        try:
            import highspy  # noqa: F401 - the outer approximation's solver
        except ImportError as err:
            raise ValueError(
                f"solver 'outer' is not available ({INSTALL['highs']}): {err}"
            ) from None
        from tamp_grounder_opt.backends.outer import OuterSolver

        return OuterSolver()
    if name == "cpsat":
        try:
            from tamp_grounder_opt.backends.cpsat import CpSatSolver
        except ImportError as err:
            raise ValueError(f"solver 'cpsat' is not available ({INSTALL[name]}): {err}") from None
        return CpSatSolver(lattice_m, workers)
    # HiGHS is given linear programs only, so a fixed variable need not be a parameter: it
    # stays a column whose bounds are fixed, and the polish, which fixes every binary, changes
    # bounds instead of rewriting every row that holds one
    options = {"treat_fixed_vars_as_params": False} if name == "highs" else {}
    solver = SolverFactory(SOLVERS[name], **options)
    available = solver.available() if solver is not None else None
    if not available:
        if name == "gurobi" and available is not None and available.name == "BadLicense":
            raise ValueError("solver 'gurobi' is not available: gurobipy found no valid licence")
        raise ValueError(f"solver {name!r} is not available ({INSTALL[name]})")
    if name == "gurobi":
        _hold_gurobi_environment(solver)
    return solver


def _hold_gurobi_environment(solver) -> None:
    """Count ``solver`` once more among the clients of Pyomo's shared Gurobi environment.

    Pyomo 6.11's persistent Gurobi interface releases each instance once more than it
    registers it when the instance never solves (as the one that answers ``available()``), so
    the count of clients falls below zero: the shared environment is then closed while other
    instances still hold models, and every later release warns on stdout ("Call to
    GurobiDirectBase.release_license() with -3 remaining environment clients"). One more
    registration per instance keeps the count from falling below zero, and once a solver
    has solved, the environment (and the licence) stays open until the process ends."""
    register = getattr(type(solver), "_register_env_client", None)
    if register is not None:
        register()


SILENT: Mapping[str, Mapping[str, object]] = MappingProxyType(
    {
        "scip": MappingProxyType({"display/verblevel": 0}),
        "gurobi": MappingProxyType({"OutputFlag": 0}),
        "highs": MappingProxyType({"output_flag": False, "log_to_console": False}),
    }
)
"""Each Pyomo-driven solver's options that switch its own log off. A solver's log is nobody's
output here, and where it goes Pyomo may put a pipe: SCIP writing a full pipe while
``optimize()`` holds the GIL deadlocked a solve for ever (issue 23, 2; Pyomo #3084, with
HiGHS). :func:`solver_output_discarded` keeps a pipe from being there at all; these keep the
solvers from writing in the first place. CP-SAT (:mod:`cpsat`), outside Pyomo, logs nothing
either."""


def _scip_gaps(gap: float) -> dict[str, float]:
    """SCIP's gap limits: a proof (``gap`` 0) stops at :data:`PROOF_GAP` as it is defined
    (relative, and absolute below 1: both limits at once), not at a gap of exactly 0; HiGHS
    is given the same gap as its absolute one (``mip_abs_gap``).

    On a circle program, discs touching at the optimum, SCIP's spatial branch and bound
    closes the last 1e-8 of a gap by ever smaller boxes: OP-8 seed 2's hardest guess program
    (cylinders) had an incumbent and a bound 8.7e-8 apart after 8.5 s, and asked for a gap
    of 0 it was still open after 297 s (147 060 nodes in 60 s), the run ending without a
    plan. A bound within :data:`PROOF_GAP` is a proof as the grounder takes every solver's
    (:func:`~.outcome.proven`)."""
    if gap == 0:
        return {"limits/gap": PROOF_GAP, "limits/absgap": PROOF_GAP}
    return {"limits/gap": gap}


def _options(name: str, gap: float, nodes: int | None) -> dict:
    if name == "scip":
        # SCIP's default feasibility tolerance applies to squared distances; see STACK.md
        limit = {} if nodes is None else {"limits/totalnodes": nodes}
        return {"numerics/feastol": 1e-9, **_scip_gaps(gap), **limit, **SILENT[name]}
    if name == "gurobi":
        # no Cutoff (the solvers but HiGHS ignore it) and no node limit (a try, not a proof)
        return {"MIPGap": gap, **SILENT[name]}
    # HiGHS also stops at an absolute gap of 1e-6 by default: a proof is asked to close it.
    # No HiGHS log at all: Pyomo captures the solver's output during a solve, but not when it
    # hands HiGHS an objective between solves (an IIS check deactivates it), and then HiGHS
    # prints "Hessian has dimension ... but no nonzeros" on stdout; the option persists
    options: dict = {"mip_rel_gap": gap, "mip_abs_gap": PROOF_GAP if gap == 0 else 1e-6}
    options.update(HIGHS_SEARCH, **SILENT["highs"])
    if nodes is not None:
        options["mip_max_nodes"] = nodes
    return options


@contextmanager
def solver_output_discarded() -> Iterator[None]:
    """While a Pyomo solver interface solves, its solver writes to ``os.devnull``, never to a
    pipe.

    Pyomo's interfaces capture the solver's output with ``capture_output(capture_fd=True)``:
    file descriptors 1 and 2 become a pipe that a Python thread drains. A solver that writes
    from C while holding the GIL (PySCIPOpt's ``optimize()``) blocks once the pipe's 64 KiB
    are full, and the thread that would drain it waits for the GIL: the process sleeps for
    ever, past every time limit. So Pyomo's descriptor capture is switched off for the
    solve (its capture of Python's own streams, which release the GIL as they write, stays)
    and descriptors 1 and 2 point at ``os.devnull``, which cannot fill. Python's
    ``sys.stdout`` and ``sys.stderr`` keep writing where they did (Pyomo's warnings stay
    visible). A solver's log is off anyway (:data:`SILENT`): this is for what it prints
    regardless. Not for threads that solve at the same time (one solve per process here:
    the bench runs each in its own process)."""
    streams = (sys.stdout, sys.stderr)
    for stream in streams:
        with suppress(AttributeError, ValueError, OSError):
            stream.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    kept = [_on_saved(stream, saved) for stream in streams]
    mode = pyomo_tee.OVERRIDE_CAPTURE_OUTPUT
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in saved:
            os.dup2(null, fd)
        sys.stdout, sys.stderr = (k or s for k, s in zip(kept, streams, strict=True))
        pyomo_tee.OVERRIDE_CAPTURE_OUTPUT = mode & ~CaptureOutputMode.ENABLE_FD_CAPTURE
        yield
    finally:
        pyomo_tee.OVERRIDE_CAPTURE_OUTPUT = mode
        for k in kept:
            if k is not None:
                k.flush()
        sys.stdout, sys.stderr = streams
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)


def own_capture_lock() -> None:
    """Give this process a lock of its own for Pyomo's output capture; run once here, at
    import, and in every forked child (``os.register_at_fork``, below).

    Once :mod:`multiprocessing` is imported, the lock that every Pyomo ``capture_output``
    takes is a ``multiprocessing.Lock``: a semaphore that a forked child shares with its
    parent. A child killed while it held it (a racer that lost, :mod:`.race`; a supervised
    solve stopped at its deadline) left it taken for good: the parent's next solve waited
    200 s for it and failed ("Deadlock starting capture_output"). Each process captures
    only its own descriptors, so its own lock is all it needs.

    At import, too: where multiprocessing starts processes by ``spawn`` (``tamp bench``'s
    runs), that semaphore is a named one, registered with multiprocessing's resource
    tracker and unregistered only by a finaliser. The supervised solve's forked child
    (:mod:`tamp_core.supervise`), which first imports Pyomo there, ends by ``os._exit``,
    where no finaliser runs, so every run left one behind and the benchmark ended with
    "There appear to be 450 leaked semaphore objects". Dropped here, the semaphore is
    unlinked and unregistered at once."""
    import threading

    from pyomo.common import dependencies

    dependencies.capture_output_lock = threading.Lock()


own_capture_lock()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=own_capture_lock)


def _on_saved(stream, saved: dict[int, int]):
    """A text stream on the saved copy of the descriptor ``stream`` writes to, when that is
    1 or 2 (else None: ``stream`` does not write through them)."""
    try:
        fd = stream.fileno()
    except (AttributeError, ValueError, OSError):
        return None
    if fd not in saved:
        return None
    encoding = getattr(stream, "encoding", None) or "utf-8"
    return os.fdopen(saved[fd], "w", encoding=encoding, closefd=False, buffering=1)


def _unconstrained(model) -> bool:
    """No active constraint and a constant objective: nothing for a solver to decide."""
    if next(model.component_data_objects(pyo.Constraint, active=True), None) is not None:
        return False
    return next(identify_variables(model.objective.expr), None) is None


def run(
    solver,
    name: str,
    model,
    time_limit: float,
    gap: float = 0.0,
    nodes: int | None = None,
    start: bool = False,
    vars_only: bool = False,
    race: bool = False,
) -> Outcome:
    """Solve ``model`` within ``time_limit`` seconds, to a relative ``gap`` (0: a proof, to
    :data:`~.outcome.PROOF_GAP`); load the solution when there is one. Only gap 0 can report
    ``optimal``.

    ``nodes``: a limit on branch-and-bound nodes, a measure of effort that, unlike time,
    gives the same outcome on every run (HiGHS and SCIP; CP-SAT has no nodes, Gurobi is not
    given it). ``start``: the integer variables' current values are a solution to start from
    (ignored by CP-SAT). ``vars_only``: since ``solver`` last solved ``model``, only its
    variables changed (bounds, fixing), so HiGHS's persistent interface checks those alone
    (:data:`VARS_ONLY`) instead of scanning every constraint for changes; the others check
    everything, as SCIP's interface has no such settings (it refused them: the polish of
    every circle grounding failed, and its values stood unpolished). ``race``: a SCIP solve
    without a node limit runs twice at once, with two settings, and the first proof wins
    (:mod:`.race`)."""
    if time_limit <= 0:
        return Outcome("timeout", reason="no time left")
    if _unconstrained(model):
        # every value is optimal (HiGHS calls such an empty model's termination 'unknown'):
        # the variables keep their initial values
        value = float(pyo.value(model.objective))
        return Outcome("optimal", value, value)
    if name == "cpsat":
        return solver.solve(model, time_limit, gap)
    if name == "outer":
        return solver.solve(model, time_limit, gap, start)
    if start and name == "scip":
        _start_every_value(solver, model)
    options = _options(name, gap, nodes)

    def solve(extra: Mapping[str, object]) -> Outcome:
        return _solved(solver, name, model, time_limit, gap, {**options, **extra}, start, vars_only)

    if race and name == "scip" and nodes is None:
        from tamp_grounder_opt.backends.race import raced

        return raced(solve, solver, model)
    return solve({})


def _solved(solver, name, model, time_limit, gap, options, start, vars_only) -> Outcome:
    """One solve through Pyomo's interface, its solution loaded, and what came of it."""
    try:
        with solver_output_discarded():
            res = solver.solve(
                model,
                time_limit=time_limit,
                load_solutions=False,
                raise_exception_on_nonoptimal_result=False,
                solver_options=options,
                warmstart_discrete_vars=start,
                tee=False,
                **({"auto_updates": dict(VARS_ONLY)} if vars_only and name == "highs" else {}),
            )
    except Exception as err:  # noqa: BLE001 - e.g. HiGHS refusing a MIQP: a reported outcome
        if "size-limited" in str(err):
            return Outcome("error", reason=_size_limited(model))
        return Outcome("error", reason=f"{name}: {type(err).__name__}: {err}")
    tc = res.termination_condition
    if tc in (TerminationCondition.provenInfeasible, TerminationCondition.infeasibleOrUnbounded):
        return Outcome("infeasible")
    has_solution = res.solution_status in (SolutionStatus.optimal, SolutionStatus.feasible)
    if has_solution:
        keeping_fixed_values(model, res.solution_loader.load_vars)
    if tc == TerminationCondition.convergenceCriteriaSatisfied and has_solution:
        inc, bound = res.incumbent_objective, res.objective_bound
        optimal = gap == 0.0 and proven(inc, bound)
        return Outcome("optimal" if optimal else "feasible", inc, bound)
    if tc in (TerminationCondition.maxTimeLimit, TerminationCondition.iterationLimit):
        # a node limit ends a try as a time limit does (its status), but says which it was
        limit = "time limit" if tc == TerminationCondition.maxTimeLimit else "node limit"
        if has_solution:
            return Outcome("feasible", res.incumbent_objective, res.objective_bound, limit)
        return Outcome("timeout", reason=f"{limit} reached inside the solver")
    return Outcome("error", reason=f"{name}: termination {tc.name}")


def keeping_fixed_values(model, load: Callable[[], object]) -> None:
    """``load()`` a solution into ``model``, every fixed variable then set back to the value
    it was fixed at.

    HiGHS, given a fixed variable as a column with equal bounds, returns that column's value
    as its arithmetic left it: the polish of OP-9 seed 10 fixed a binary at 1 and got
    0.9999999999999997 back. The grounding read from it was right, but its row "one side of
    the pair" no longer held exactly, and Pyomo's standard-form writer (the program's size in
    ``-vv``'s log, ``--export-programs``, CP-SAT's translation) raised "trivially
    infeasible constraint": the solve ended in an error."""
    fixed = [(v, v.value) for v in model.component_data_objects(pyo.Var) if v.fixed]
    load()
    for var, value in fixed:
        var.set_value(value, skip_validation=True)


def _start_every_value(solver, model) -> None:
    """Make ``solver`` (Pyomo's SCIP interface) start from every variable's value, continuous
    ones too, where Pyomo's start gives SCIP the integers only: a circle program's buffers are
    continuous, and its binaries alone are no solution. A whole solution (a partial one was
    rejected with its mutable parameters unset, though they were given), the parameters and
    the objective's own variable included, each value first moved into its variable's bounds
    (:func:`_within_bounds`, the model's value too, so that the objective agrees); SCIP keeps
    it only if it is feasible."""

    def start() -> None:
        scip = solver._solver_model
        sol = scip.createSol()
        for pyomo_var, scip_var in solver._pyomo_var_to_solver_var_map.items():
            pyomo_var.set_value(_within_bounds(pyomo_var), skip_validation=True)
            sol[scip_var] = pyomo_var.value
        for param, scip_var in solver._pyomo_param_to_solver_param_map.items():
            sol[scip_var] = param.value  # a mutable parameter is a fixed variable in SCIP
        if solver._obj_var is not None:
            with suppress(ValueError, TypeError):  # a variable without a value: no start
                sol[solver._obj_var] = pyo.value(model.objective)
        scip.addSol(sol)

    solver._mipstart = start  # called by solve() once the model is up to date


def _within_bounds(var) -> float:
    """``var``'s value (0 without one: what a whole solution gives a variable left unset)
    moved into its bounds: a binary that its bounds fix at 1 may hold the 0 it was
    initialised with, and SCIP would reject the whole start."""
    value = 0.0 if var.value is None else float(var.value)
    lb, ub = var.bounds
    if lb is not None:
        value = max(value, lb)
    return value if ub is None else min(value, ub)


def scip_iis(solver) -> list:
    """The Pyomo constraints whose rows SCIP's own ``generateIIS`` puts in an irreducible
    infeasible subset, for the model that ``solver`` (a ``scip`` solver of
    :func:`make_solver`) last found infeasible; in SCIP's order."""
    by_name = {scip.name: con for con, scip in solver._pyomo_con_to_solver_con_map.items()}
    subscip = solver._solver_model.generateIIS().getSubscip()
    return [by_name[cons.name] for cons in subscip.getConss() if cons.name in by_name]


def _size_limited(model) -> str:
    from tamp_grounder_opt.backends.program import from_pyomo

    rows, columns = from_pyomo(model).shape
    return (
        f"gurobi: its size-limited licence refuses this program ({columns} variables, {rows} "
        f"rows; it allows {GUROBI_LIMIT} of each): use a full licence or another solver"
    )
