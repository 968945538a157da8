"""tamp-grounder-opt: the ``aabb-mip`` and ``circle-miqcp`` grounders and IIS feedback.

The package in layers, top down. A module imports from its own layer and from the layers below
it that its layer's docstring names, never from a layer above
(``tests/plugins/grounders/optimization/test_layers.py``):

- the grounder: this hook, :mod:`.grounder` (the Grounder classes and their options,
  ``OptOptions``, grouped by the layer that reads them) and :mod:`.compare` (the documented
  command's name for :mod:`.tools.compare`); it may import every layer;
- :mod:`.tools`: the programs written out and compared across solvers (export, compare); they
  may import the back ends;
- :mod:`.search`: how a skeleton's program is settled: guesses, confinement, proofs,
  relaxations, starts, packings, lone discs, IIS searches; it may import the formulation and
  the back ends (through :mod:`.backends`, their interface);
- :mod:`.formulation`: the paper's program (variables, groups, objective) and what its rules
  and objective imply (least costs, free space); it imports no other layer;
- :mod:`.backends`: HiGHS, SCIP, Gurobi and CP-SAT behind one interface: a Pyomo model in, an
  outcome out; it imports no other layer.

The formulation and the back ends know nothing of each other: the program is written once,
whatever solves it, and a solver knows nothing of grounding.
"""

from tamp_core.hookspecs import hookimpl

TAMP_PLUGIN_API = "1.2"
"""The tamp-core plugin API this plugin is written against (checked when it loads); 1.1 for
the roles generic in their options model."""


@hookimpl
def tamp_components() -> list[type]:
    from tamp_grounder_opt.grounder import AabbMipGrounder, CircleMiqcpGrounder

    return [AabbMipGrounder, CircleMiqcpGrounder]
