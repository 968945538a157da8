"""The formulation: the paper's program (Sec. V, Eq. 1-4) over one skeleton, and what its rules
and objective imply about where a buffer may stand.

- :mod:`.model`: the program in Pyomo: its variables (hand orientations, buffer positions and
  parities), its constraint groups (the unit of an IIS) and its objective;
- :mod:`.bounds`: each buffer's least cost, and the boxes that a cost confines the buffers to
  (what the objective implies);
- :mod:`.freespace`: the regions that the objects standing still leave each buffer (what the
  rules over fixed poses imply).

May import: nothing of the other layers (``tamp_core`` and third-party libraries only). The
program is written once, whatever searches or solves it; the layers and what each may import
are listed in :mod:`tamp_grounder_opt`.
"""
