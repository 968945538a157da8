"""The search: how one skeleton's program is settled, exactly, with the fewest and smallest
solves.

- :mod:`.confined`: guessed costs, the boxes they confine the buffers to, and the proof that a
  grounding is optimal over the whole table (:class:`~.confined.ConfinedSearch`);
- :mod:`.relax`: relaxations over a few buffers at a time: refutations and cuts;
- :mod:`.warmstart`: a grounding found, as the start of a wider program;
- :mod:`.packing`: boxes that every grounding keeps apart, as CP-SAT's packings;
- :mod:`.points`: lone discs placed exactly by enumeration;
- :mod:`.iis`: irreducible infeasible subsets of groups (QuickXplain, a deletion filter).

May import: the formulation and the back ends (through :mod:`tamp_grounder_opt.backends`,
their interface). Never the tools or the grounder: the search is handed the grounder that runs
it, as a :class:`~.confined.Grounding`.
"""
