"""The two shapes of feedback to the task planner.

- :class:`Constraint`, ``(l_1 and ... and l_n) -> not action``, holds at every step ``s`` of
  every later skeleton (or of skeletons of one length, ``horizon``).
- :class:`StayConstraint` holds over stretches of states: while objects stay in buffers
  (:class:`Stay`), not all of a set of literals may hold at some state of each stay.

The feedback policies of :mod:`tamp_core.feedback` produce them; task planners enforce them.
They live in a module of their own so that the role interfaces can name them without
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
        lits = _text(self.literals) or "true"
        scope = "" if self.horizon is None else f" (horizon {self.horizon})"
        return f"[{lits}] -> !{self.action}{scope}"


@dataclass(frozen=True)
class Stay:
    """A stretch of consecutive states in which the atom ``during`` holds (an object in one
    buffer), and the literals ``seen`` (where other objects stand) that it must not see all
    of, each at some state of it."""

    during: str
    seen: frozenset[Literal_]

    def __str__(self) -> str:
        return f"{self.during}: some time {_text(self.seen)}"


@dataclass(frozen=True)
class StayConstraint:
    """Never, at one state, all of ``stays`` hold (their ``during`` atoms) with each stay, over
    its whole stretch, seeing every literal of its ``seen``.

    The shape of an IIS that lies within stays of objects in buffers: a buffer's pose is one
    choice for its whole stay, and it cannot avoid every footprint that is occupied at some
    moment of the stay (``seen``: where each other object stands). With several stays the IIS
    also keeps their buffers apart, which the grounding asks of any two stays that share a
    moment. Every skeleton with such stays fails for the same reason, wherever the moves sit
    in it, so one of these prunes what the per-step shape would need one constraint per
    skeleton for.

    A task planner that enforces it declares :attr:`tamp_core.roles.TaskPlanner.stays`; one
    that does not gets ``instead``, the per-step constraint of the paper learnt from the same
    failure.
    """

    stays: tuple[Stay, ...]
    """Sorted, so that the same constraint learnt twice compares equal."""
    instead: Constraint
    proof: bool = True
    horizon: None = None
    """Stays hold in every skeleton (the field mirrors :attr:`Constraint.horizon`)."""

    def __str__(self) -> str:
        return f"[{' | '.join(str(s) for s in self.stays)}] -> false"


def _text(literals: frozenset[Literal_]) -> str:
    return " & ".join(sorted(a if v else f"!{a}" for a, v in literals))


Feedback = Constraint | StayConstraint
"""What a feedback policy returns and a task planner is given."""
