"""The solver back ends: HiGHS, SCIP and Gurobi through Pyomo's persistent interfaces
(:mod:`.solve`), and OR-Tools CP-SAT on an integer lattice (:mod:`.cpsat`, :mod:`.lattice`).

A back end takes a Pyomo model, any model, and knows nothing of grounding: it solves what it
is given and says what came of it, an :class:`~.outcome.Outcome`. :mod:`.program` reads a
linear program as arrays (from a model or from an MPS file), :mod:`.highs` holds HiGHS as the
grounder runs it.

May import: nothing of the other layers (``tamp_core`` and third-party libraries only).
"""
