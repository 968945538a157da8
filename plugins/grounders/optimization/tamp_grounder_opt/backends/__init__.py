"""The solver back ends: HiGHS, SCIP and Gurobi through Pyomo's persistent interfaces
(:mod:`.solve`), OR-Tools CP-SAT on an integer lattice (:mod:`.cpsat`, :mod:`.lattice`), and
an outer approximation of discs apart on HiGHS (:mod:`.outer`).

A back end takes a Pyomo model, any model, and knows nothing of grounding: it solves what it
is given and says what came of it. The grounder and the search use the back ends through this
package only, and this is all of it:

- :func:`make_solver` ``(name, lattice_m, workers)``: a solver that keeps a model (Pyomo's
  persistent interfaces; CP-SAT's translation; ``outer``, the exact outer approximation on
  HiGHS of discs apart, :mod:`.outer`), or ValueError saying why there is none;
- :func:`run` ``(solver, name, model, time_limit, gap, nodes, start)``: one solve, and what
  came of it, an :class:`Outcome`: optimal only when proven (to :data:`PROOF_GAP`), a time
  limit or a solver that cannot take the model an outcome with a reason, never an exception;
- :func:`mark_valid`: a constraint component marked as valid inequalities (cuts that every
  feasible point satisfies, not rules), which CP-SAT's proof of an exact lattice may leave out;
- a CP-SAT solver's ``packings`` (sets of boxes to keep apart, as lattice :class:`Box`\\ es of
  :class:`Side`\\ s, at least :data:`PACKING_MIN` of them) and ``stall`` (stop once its
  solutions stop improving);
- :func:`scip_iis`: the constraints of SCIP's own IIS of an infeasible model;
- :func:`available_cores`: whether :func:`run`'s ``race`` (two SCIP settings at once,
  :mod:`.race`) has the two cores it needs;
- :data:`HIGHS_SEARCH`, :func:`quiet_highs`: HiGHS as the grounder runs it;
  :func:`solve_rows` and :func:`least_cover`, programs handed to HiGHS as arrays (the
  relaxations over buffers, and the bound from their cuts); :class:`ConvexQP`, one convex
  QP solved many times over with other bounds and rows (the nodes of :mod:`..search.hulls`);
- :func:`points_apart` with :class:`Point`: SCIP on whether points in the plane can stand
  apart (coupled buffers of round objects).

Its modules: :mod:`.solve` (the Pyomo back ends, and the dispatch), :mod:`.cpsat` and
:mod:`.lattice` (CP-SAT on a lattice, and when that is exact), :mod:`.race` (two SCIP
settings at once, the first proof taken), :mod:`.program` (a linear
program as arrays, from a model or from an MPS file), :mod:`.highs` (HiGHS's settings, and
programs as arrays), :mod:`.scip` (points apart), :mod:`.outer` (the circle model on HiGHS,
by a lazy outer approximation), :mod:`.outcome`.

May import: nothing of the other layers (``tamp_core`` and third-party libraries only). The
tools may import its modules directly.
"""

from tamp_grounder_opt.backends.highs import (
    HIGHS_SEARCH,
    ConvexQP,
    least_cover,
    quiet_highs,
    solve_rows,
)
from tamp_grounder_opt.backends.lattice import PACKING_MIN, Box, Side
from tamp_grounder_opt.backends.outcome import PROOF_GAP, PROVEN_GAP, Outcome, Status, proven
from tamp_grounder_opt.backends.program import mark_valid
from tamp_grounder_opt.backends.race import available_cores
from tamp_grounder_opt.backends.scip import Point, points_apart
from tamp_grounder_opt.backends.solve import make_solver, run, scip_iis

__all__ = [
    "HIGHS_SEARCH",
    "PACKING_MIN",
    "PROOF_GAP",
    "PROVEN_GAP",
    "Box",
    "ConvexQP",
    "Outcome",
    "Point",
    "Side",
    "Status",
    "available_cores",
    "least_cover",
    "make_solver",
    "mark_valid",
    "points_apart",
    "proven",
    "quiet_highs",
    "run",
    "scip_iis",
    "solve_rows",
]
