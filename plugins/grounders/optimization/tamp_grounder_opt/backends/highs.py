"""HiGHS as the grounder runs it: its search settings, and an instance that logs nothing.

Shared by the Pyomo back end (:mod:`solve`), the programs that call highspy directly
(:mod:`program`; the search's relaxations, :mod:`tamp_grounder_opt.search.relax`) and the
comparison tool; it imports nothing of the grounder.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

HIGHS_SEARCH: Mapping[str, bool] = MappingProxyType(
    {
        "mip_allow_cut_separation_at_nodes": False,
        "mip_find_analytic_centre": False,
        "mip_heuristic_run_rins": False,
        "mip_heuristic_run_rens": False,
    }
)
"""HiGHS's branch and bound as the grounder runs it: cuts at the root only, no analytic centre,
no RINS or RENS sub-MIPs. A grounding program's nodes cost HiGHS 4-6 ms each by default, while
Gurobi, which needs as many nodes or more without its cuts, spends under 1 ms on each: most of
HiGHS's time goes to separating cuts in the tree and to sub-MIP heuristics, which a program
with a start (the incumbent, for a proof) or a cap does not need. With these four switched off
the proofs of OP-7 and OP-12 take 1.4-2.2x less time over HiGHS's random seeds, and whole
groundings 1.1-1.4x (docs/design-notes.md, "Kept: HiGHS's search without its node cuts and
sub-MIPs")."""


def quiet_highs():
    """A ``highspy.Highs`` that logs nothing. Its constructor prints HiGHS's banner on stdout
    before any option can be set (enabling its callbacks logs the header), so it is built with
    the file descriptors captured, as Pyomo builds its own; then its log is switched off."""
    import highspy
    from pyomo.common.tee import capture_output

    with capture_output(capture_fd=True):
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h
