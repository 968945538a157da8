"""The horizons the SMT planner searches between: a lower bound from action landmarks, and an
upper bound from the number of objects.

Starting at a horizon that is provably too short is not only wasted work: proving that ``2n``
objects cannot be moved in fewer than ``2n`` steps is a pigeonhole argument, which CDCL
solvers need exponential time for, and at 20 goal objects the proofs of the short horizons
alone took z3 more than five minutes. A bound computed from the grounded task skips them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tamp_core.constraints import Constraint, Feedback
from tamp_core.domains import GroundAction, GroundedTask
from tamp_core.graphs import minimum_feedback_vertex_set

MOVES_PER_OBJECT = 4
"""Actions an object needs at most in a plan worth having: picked from its start, put in a
buffer, picked from there and placed (or the stacking domain's unstack, put down, pick up and
stack)."""
MIN_MAX_HORIZON = 40
"""The upper bound is never below this, the fixed horizon of earlier releases."""


def landmark_lower_bound(task: GroundedTask) -> int:
    """The length every plan has at least: the number of :func:`action_landmarks`."""
    return len(action_landmarks(task))


def action_landmarks(task: GroundedTask) -> list[frozenset[str]]:
    """Pairwise disjoint action landmarks found by regression from the goal (action names).

    Every plan contains an achiever of each goal atom that is false initially: that set of
    actions is a (disjunctive action) landmark. When all those achievers share a precondition
    that is false initially, an achiever of it is a landmark too, and so on back. Landmarks that
    share no action are met by distinct steps of every plan, so their count is a lower bound on
    its length (for the op domain: a place and a pick for every object with a goal).
    """
    achievers: dict[str, list[GroundAction]] = {}
    for a in task.actions:
        for atom, value in a.effects:
            if value:
                achievers.setdefault(atom, []).append(a)
    found: list[frozenset[str]] = []
    for atom, value in task.goal:
        if not value or atom in task.init:
            continue
        found += _chain(atom, achievers, task.init)
    chosen: list[frozenset[str]] = []
    used: set[str] = set()
    for landmark in sorted(set(found), key=lambda s: (len(s), sorted(s))):
        if used.isdisjoint(landmark):
            chosen.append(landmark)
            used |= landmark
    return chosen


def _chain(
    atom: str, achievers: dict[str, list[GroundAction]], init: frozenset[str]
) -> list[frozenset[str]]:
    """The landmarks of ``atom``: its achievers, then those of a precondition they all share
    that is false initially, back until there is none."""
    chain: list[frozenset[str]] = []
    seen = {atom}
    while True:
        actions = achievers.get(atom, [])
        if not actions:
            return chain  # unreachable: no bound to add, the planner will find no plan
        chain.append(frozenset(a.name for a in actions))
        shared = set.intersection(*({p for p, v in a.pre if v} for a in actions))
        shared = sorted(p for p in shared if p not in init and p not in seen)
        if not shared:
            return chain
        atom = shared[0]
        seen.add(atom)


def default_max_horizon(task: GroundedTask, objects: int) -> int:
    """Room for every object to be moved twice, and never below the lower bound."""
    return max(MIN_MAX_HORIZON, MOVES_PER_OBJECT * objects, landmark_lower_bound(task))


@dataclass(frozen=True)
class OneHand:
    """A task with one hand: every action either grasps one object from an empty hand
    (requires and deletes ``hand``, adds ``holding(o)``) or releases the object it holds
    (requires and deletes ``holding(o)``, adds ``hand``), and the hand starts empty.

    Then a plan alternates grasp and release, and while ``o`` is held the next action is a
    release of ``o``: the facts the bounds below stand on.
    """

    hand: str
    grasps: dict[str, str]
    """Each grasp action's object."""
    releases: dict[str, str]
    """Each release action's object."""

    @staticmethod
    def of(task: GroundedTask) -> OneHand | None:
        """The task's hand structure, or None when it has none (the bounds then do not
        apply)."""
        hands = {atom for a in task.actions for atom, value in a.pre if value} & set(task.init)
        for hand in sorted(hands):
            grasps: dict[str, str] = {}
            releases: dict[str, str] = {}
            for a in task.actions:
                kind = _hand_role(a, hand)
                if kind is None:
                    break
                (grasps if kind[0] == "grasp" else releases)[a.name] = kind[1]
            else:
                if not any(atom.startswith("holding(") for atom in task.init):
                    return OneHand(hand, grasps, releases)
        return None

    def even_only(self, task: GroundedTask) -> bool:
        """Whether every plan has even length: every achiever of a goal atom is a release, so
        a plan (which ends by achieving one) ends with the hand empty, as it began."""
        goal_atoms = {atom for atom, value in task.goal if value}
        return all(
            a.name in self.releases
            for a in task.actions
            if any(value and atom in goal_atoms for atom, value in a.effects)
        )


def _hand_role(action: GroundAction, hand: str) -> tuple[str, str] | None:
    """``("grasp", o)``, ``("release", o)``, or None when the action is neither."""
    pre = {atom for atom, value in action.pre if value}
    added = {atom for atom, value in action.effects if value}
    deleted = {atom for atom, value in action.effects if not value}
    held = [atom for atom in added | pre if atom.startswith("holding(")]
    if len(held) != 1:
        return None
    obj = held[0][len("holding(") : -1]
    holding = held[0]
    if hand in pre and hand in deleted and holding in added and holding not in pre:
        return ("grasp", obj)
    if holding in pre and holding in deleted and hand in added and hand not in pre:
        return ("release", obj)
    return None


def learnt_extra_steps(graph: dict[str, set[str]] | None) -> int:
    """Steps beyond the landmarks that the learnt proofs force: twice a minimum feedback
    vertex set of their :func:`learnt_dependencies` (0 without any)."""
    return 0 if graph is None else 2 * len(minimum_feedback_vertex_set(graph))


def learnt_dependencies(
    task: GroundedTask,
    hand: OneHand,
    landmarks: list[frozenset[str]],
    constraints: Sequence[Feedback],
) -> dict[str, set[str]] | None:
    """The graph ``o -> q`` of learnt proofs "``o``'s goal release is impossible while ``q``
    stands where it started", over the objects with a goal; None when the landmarks are not
    one goal release and one set of grasps per object (the argument below needs that).

    Why a minimum feedback vertex set of it costs two steps per vertex. Each object ``o``
    with a goal has two landmarks, a release ``{r_o}`` that reaches its goal and the set of
    all its grasps. Call ``o`` direct when the plan grasps it exactly once: that grasp is then
    followed at once by ``r_o`` (one hand). A proof ``at(q, start) -> not r_o``, where
    ``at(q, start)`` holds initially, no action adds it and only grasps of ``q`` delete it,
    means a grasp of ``q`` comes before ``r_o``; if both are direct, ``q``'s whole move comes
    before ``o``'s. So the direct objects' graph is acyclic, and the others, at least a
    feedback vertex set, are grasped twice and released twice: two steps each that no
    landmark counts.
    """
    goal_release = goal_releases(hand, landmarks)
    if goal_release is None:
        return None
    objects = set(goal_release.values())
    added = {atom for a in task.actions for atom, value in a.effects if value}
    deleters: dict[str, set[str]] = {}
    for a in task.actions:
        for atom, value in a.effects:
            if not value:
                deleters.setdefault(atom, set()).add(a.name)
    graph: dict[str, set[str]] = {o: set() for o in objects}
    for c in constraints:
        if not isinstance(c, Constraint) or not c.proof or c.horizon is not None:
            continue
        if len(c.literals) != 1:
            continue
        ((atom, value),) = c.literals
        o = goal_release.get(c.action)
        if not value or o is None or atom not in task.init or atom in added:
            continue
        owners = {hand.grasps.get(a) for a in deleters.get(atom, ())}
        if len(owners) != 1 or None in owners:
            continue
        (q,) = owners
        if q in objects and q != o:
            graph[o].add(q)
    return graph


def goal_releases(hand: OneHand, landmarks: list[frozenset[str]]) -> dict[str, str] | None:
    """Each goal release action and its object, when the landmarks are exactly one goal
    release and the set of all grasps for each object with a goal; else None."""
    goal_release: dict[str, str] = {}
    grasped: set[str] = set()
    for landmark in landmarks:
        owners = {hand.grasps.get(a) for a in landmark}
        if len(landmark) == 1 and (name := next(iter(landmark))) in hand.releases:
            goal_release[name] = hand.releases[name]
        elif len(owners) == 1 and None not in owners:
            (o,) = owners
            if landmark == {g for g, owner in hand.grasps.items() if owner == o}:
                grasped.add(o)
    objects = set(goal_release.values())
    if objects != grasped or 2 * len(objects) != len(landmarks):
        return None
    if len(goal_release) != len(objects):
        return None
    return goal_release
