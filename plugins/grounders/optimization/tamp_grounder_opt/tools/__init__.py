"""The tools: the grounder's programs written out, and compared across solvers.

- :mod:`.export`: every program the grounder solves, written to a folder as MPS and LP with an
  index (option ``export_programs``, ``tamp solve --export-programs DIR``);
- :mod:`.compare`: those programs solved by every solver here, in one table
  (``python -m tamp_grounder_opt.compare``).

May import: the back ends (their modules too, not only their interface: the comparison solves
files through each solver's own API and CP-SAT's lattice translation). Never the formulation,
the search or the grounder; the grounder imports :mod:`.export` (its option
``export_programs``), so the tools sit below it.
"""
