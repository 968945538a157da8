"""The one shape of feedback to the task planner: ``(l_1 and ... and l_n) -> not action``.

A constraint holds at every step ``s`` of every later skeleton (or of skeletons of one length,
``horizon``). The feedback policies of :mod:`tamp_core.feedback` produce them; task planners
enforce them. It lives in a module of its own so that the role interfaces can name it without
importing the policies.
"""

from __future__ import annotations

from dataclasses import dataclass

from tamp_core.domains import Literal_


@dataclass(frozen=True)
class Constraint:
    """At every step: if all ``literals`` hold, ``action`` is not taken."""

    literals: frozenset[Literal_]
    action: str
    horizon: int | None = None
    """Holds in skeletons of this length only; None: in every skeleton."""
    proof: bool = True
    """True when it only removes skeletons that cannot be grounded, so that running out of
    skeletons under such constraints proves the problem infeasible."""

    def __str__(self) -> str:
        lits = " & ".join(sorted(a if v else f"!{a}" for a, v in self.literals)) or "true"
        scope = "" if self.horizon is None else f" (horizon {self.horizon})"
        return f"[{lits}] -> !{self.action}{scope}"
