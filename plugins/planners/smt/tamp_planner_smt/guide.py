"""A search over moves that proposes skeletons for z3 to check, and proves horizons empty.

With one hand (:class:`tamp_planner_smt.horizon.OneHand`) a plan is a sequence of *moves*: a
grasp of an object and a release of it. At 10 dense discs z3's search at a horizon that the
learnt constraints had nearly emptied took 1–10 s per skeleton, and minutes to prove the
horizon empty; a depth-first search over moves, with the constraints as preconditions, does
both in milliseconds where the state space is small, which is where it matters.

The order of the search follows the lower bound's argument: an object waiting in a buffer
whose goal is free goes home; then the objects that can go straight to their goals, in the
dependency graph's order; then a park, first of an object that others wait for and that is
in a minimum feedback vertex set, and among objects without a goal the one nearest the hand
(a shorter path: on OP-10 and OP-11 a first skeleton 16-18 % cheaper, and faster to prove).
Every skeleton it proposes is checked by z3 with every step fixed (so the proposal need not be
trusted). The search is *complete* for the planner's
semantics (exactly one action per step, the goal reached first at the horizon, a constraint
forbidding its action wherever its literals hold, a stay constraint's stretches kept in
memory, rejected skeletons blocked at their own horizon), and it prunes only what cannot
reach the goal in the moves left; so a search that runs out of states without running out of
budget proves the horizon has no plan but those proposed before (each of them rejected, or
refused by z3, which ends the trust), and the planner goes on to the next without asking z3.

The states found dead are kept between calls at a horizon (:attr:`Guide.dead`): learnt
constraints only remove plans, so each call searches only what the last ones did not settle.
At 10 discs at density 0.6, where every skeleton adds a constraint, searching afresh each time
took up to 28,000 moves (5 s) per skeleton.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from tamp_core.constraints import Constraint, Feedback, StayConstraint
from tamp_core.domains import GroundAction, GroundedTask, Literal_
from tamp_core.graphs import minimum_feedback_vertex_set
from tamp_planner_smt.horizon import OneHand

Places = tuple[tuple[float, float] | None, tuple[float, float] | None]
"""An object's start and goal positions in the plane (None: unknown, or a goal region)."""
_Memory = tuple[frozenset[tuple[str, Literal_]], frozenset[tuple[int, frozenset[str]]]]
"""A replay's marks and pending moments of the stays (:class:`_Replay`)."""
_NO_MEMORY: _Memory = (frozenset(), frozenset())

NODES = 50_000
"""Moves the search tries per call before it leaves the horizon to z3."""
CLOCK_EVERY = 256
"""The search looks at the clock once per this many nodes (about a millisecond's worth)."""


@dataclass(frozen=True)
class Proposal:
    """What a search at one horizon found: a plan (action names), or none, and then
    whether that is a proof (the search ran out of states, not of budget)."""

    names: list[str] | None
    exhausted: bool = False


class Guide:
    """Proposes skeletons for a one-hand task whose objects with goals have one goal release
    each (``goal_release``: each goal release action and its object)."""

    def __init__(
        self,
        task: GroundedTask,
        hand: OneHand,
        goal_release: dict[str, str],
        places: Mapping[str, Places] | None = None,
    ):
        self.task = task
        self.places = dict(places or {})
        """Where each object starts and where its goal is, by name: the search parks first
        the object nearest where the hand is (:meth:`_Search._order`)."""
        self.goal_action = {o: a for a, o in goal_release.items()}
        self.grasps: dict[str, list[GroundAction]] = {}
        self.releases: dict[str, list[GroundAction]] = {}
        for a in task.actions:
            if a.name in hand.grasps:
                self.grasps.setdefault(hand.grasps[a.name], []).append(a)
            else:
                self.releases.setdefault(hand.releases[a.name], []).append(a)
        self.per_move = _goal_literals_per_move(task, hand)
        self.moved_by = hand.grasps
        """The object each grasp action picks up (the hand's own map)."""
        self.rejected: set[tuple[str, ...]] = set()
        self.proposed: set[tuple[str, ...]] = set()
        self.dead: dict[int, dict[tuple[frozenset[str], int], list[_Memory]]]
        self.dead = {}
        """Per horizon: states (with the moves left) whose every continuation the search
        tried and found no plan, with the stays' marks and pending moments they had.
        Constraints are only ever added, so such a state stays dead, and so does any with
        more of either (one more only brings a stay nearer to being broken): later searches
        at the horizon skip them instead of trying again what failed before."""

    def propose(
        self,
        graph: dict[str, set[str]],
        constraints: Sequence[Feedback],
        horizon: int,
        deadline: float | None = None,
    ) -> Proposal:
        """A plan of exactly ``horizon`` steps under every constraint that holds there, not
        rejected and not proposed before; or none, exhausted when the search proved that no
        other is left. Past ``deadline`` (a :func:`time.monotonic` time) the search stops as
        its node budget stops it: with none, not exhausted."""
        if horizon % 2:
            return Proposal(None, exhausted=True)  # a one-hand plan ends with the hand empty
        objects = set(self.goal_action)
        graph = {o: graph.get(o, set()) & objects for o in objects}
        replay = _Replay(self.task, constraints, horizon)
        dead = self.dead.setdefault(horizon, {})
        until = math.inf if deadline is None else deadline
        search = _Search(self, replay, graph, horizon // 2, dead, until)
        names = search.run()
        if names is not None:
            self.proposed.add(tuple(names))
            return Proposal(names)
        return Proposal(None, exhausted=search.complete)

    def reject(self, names: Sequence[str]) -> None:
        self.rejected.add(tuple(names))


def _goal_literals_per_move(task: GroundedTask, hand: OneHand) -> float:
    """The most goal literals one move (a grasp, then a release) can make true: the moves
    left times this bounds the goal literals still missing. Unbounded when the goal has a
    negative literal (a deletion could make it true)."""
    if any(not value for _, value in task.goal):
        return float("inf")
    goal_atoms = {atom for atom, _ in task.goal}

    def adds(names) -> int:
        return max(
            (
                sum(1 for atom, v in task.action(n).effects if v and atom in goal_atoms)
                for n in names
            ),
            default=0,
        )

    return adds(hand.grasps) + adds(hand.releases)


class _Search:
    """The depth-first search at one horizon."""

    def __init__(
        self,
        guide: Guide,
        replay: _Replay,
        graph: dict[str, set[str]],
        moves: int,
        dead: dict[tuple[frozenset[str], int], list[_Memory]],
        until: float = math.inf,
    ):
        self.guide, self.root, self.graph, self.moves, self.dead = guide, replay, graph, moves, dead
        self.buffered = minimum_feedback_vertex_set(graph)
        self.waited = {q for qs in graph.values() for q in qs}
        self.start_atom = {o: f"at({o}, start)" for o in guide.grasps}
        self.budget = NODES
        self.until = until
        """When the search stops, as when its budget runs out (a monotonic time)."""
        self.skipped = 0
        """Plans skipped for having been proposed or rejected before."""
        self.complete = True
        """False once the budget cut the search."""

    def run(self) -> list[str] | None:
        return self._dfs(self.root, self.moves, [])

    def _dfs(self, replay: _Replay, left: int, names: list[str]) -> list[str] | None:
        missing = replay.goal_missing()
        if missing == 0 or left == 0:
            if missing == 0 and left == 0:
                return self._finished(names)
            return None  # the goal first reached before the horizon, or not at it
        if missing > left * self.guide.per_move:
            return None
        state, marks, pending = replay.state, replay.marks, replay.pending
        if any(m <= marks and p <= pending for m, p in self.dead.get((state, left), ())):
            return None
        skipped = self.skipped
        for obj, release_first in self._order(replay, names):
            for grasp in self.guide.grasps.get(obj, ()):
                held = replay.step(grasp)
                if held is None:
                    continue
                for release in self._releases(obj, release_first):
                    after = held.step(release)
                    if after is None:
                        continue
                    self.budget -= 1
                    if self.budget % CLOCK_EVERY == 0 and time.monotonic() > self.until:
                        self.budget = -1  # the callers above stop too, as at the budget's end
                    if self.budget < 0:
                        self.complete = False
                        return None
                    names += [grasp.name, release.name]
                    found = self._dfs(after, left - 1, names)
                    if found is not None:
                        return found
                    del names[-2:]
        if self.skipped == skipped:
            # below it only states and constraints decided: dead on every path to it (a
            # skipped plan is skipped for its path, not its state)
            self.dead.setdefault((state, left), []).append((marks, pending))
        return None

    def _finished(self, names: list[str]) -> list[str] | None:
        plan = tuple(names)
        if plan in self.guide.rejected or plan in self.guide.proposed:
            # skipped for its path, not its state: what leads to it is not dead
            self.skipped += 1
            return None
        return list(names)

    def _hand_after(self, names: Sequence[str]) -> tuple[float, float] | None:
        """Roughly where the hand is after ``names``: the last object's goal if it went
        there, else its start (None: no move yet, or no places known)."""
        if not names:
            return None
        obj = self.guide.moved_by.get(names[-2])
        start, goal = self.guide.places.get(obj, (None, None))
        return goal if goal is not None and names[-1] == self.guide.goal_action.get(obj) else start

    def _away(self, hand: tuple[float, float] | None, obj: str) -> float:
        """How far ``obj``'s start is from ``hand``; 0 (the name decides) for an object with
        a goal: its buffer is a stop on its way there, not near its start, and on rearrange
        D = 0.4, n = 10 the nearest first made two of five plans dearer (one by 11 %)."""
        start = self.guide.places.get(obj, (None, None))[0]
        if hand is None or start is None or obj in self.guide.goal_action:
            return 0.0
        return math.hypot(start[0] - hand[0], start[1] - hand[1])

    def _releases(self, obj: str, goal_first: bool) -> list[GroundAction]:
        releases = self.guide.releases.get(obj, [])
        goal = self.guide.goal_action.get(obj)
        return sorted(releases, key=lambda a: (a.name == goal) != goal_first)

    def _order(self, replay: _Replay, names: Sequence[str] = ()) -> list[tuple[str, bool]]:
        """(object, try its goal release first?) in the order tried, after the moves
        ``names``.

        Parks of equal standing (waited for, in the feedback vertex set) of objects without
        a goal go nearest first: the start nearest where the last move left the hand (that
        object's goal, or its start, near which its buffer is). Every order is complete, so
        this changes only which of the shortest skeletons comes first; by name, the hand
        crossed the table and back (OP-10 seed 3: 1.84 against 1.54 for the first skeleton
        that grounds, and 10 times as long to prove; docs/design-notes.md#nearest-park)."""
        state, graph = replay.state, self.graph
        home = self.guide.goal_action
        at_goal = {o for o in home if replay.released_at_goal(o)}
        at_start = {o for o, atom in self.start_atom.items() if atom in state}
        ready, parked, parks, rest = [], [], [], []
        for o in sorted(self.guide.grasps):
            if o in at_goal:
                rest.append(o)
            elif o in graph and not (graph[o] & at_start) - {o}:
                (ready if o in at_start else parked).append(o)
            elif o in at_start:
                parks.append(o)
            else:
                rest.append(o)
        hand = self._hand_after(names)
        parks.sort(
            key=lambda o: (o not in self.waited, o not in self.buffered, self._away(hand, o), o)
        )
        order = [(o, True) for o in parked + ready]
        order += [(o, False) for o in parks]
        return order + [(o, True) for o in rest]


class _Replay:
    """The task's state along a candidate, with the constraints as extra preconditions.

    A stay constraint needs a memory of its stays. ``marks`` holds the pair ``(d, l)`` when
    the stay atom ``d`` holds and the literal ``l`` held at some state of its stretch (the
    pairs depend on no constraint, so constraints share them). A constraint is broken when
    all its stays hold with every pair of each marked. One of several stays needs more:
    ``pending`` holds ``(i, P)`` when all the stays of constraint ``i`` held at some state
    and ``P`` are the stay atoms of that moment still holding, the others having ended with
    all their literals seen; a step that leaves every pair of ``P`` marked is not allowed.
    Marks are updated from what a step changes only (a literal true before was marked
    before): at 10 dense discs, recomputing them from the whole state was 44 % of a solve.
    """

    def __init__(self, task: GroundedTask, constraints: Sequence[Feedback], horizon: int):
        self.task = task
        self.state: frozenset[str] = task.init
        self.forbidden: dict[str, list[Constraint]] = {}
        for c in constraints:
            if isinstance(c, Constraint) and (c.horizon is None or c.horizon == horizon):
                self.forbidden.setdefault(c.action, []).append(c)
        self.stays = [c.stays for c in constraints if isinstance(c, StayConstraint)]
        self.durings = [frozenset(one.during for one in stays) for stays in self.stays]
        """The stay atoms of each stay constraint."""
        self.literals: dict[str, set[Literal_]] = {}
        """The literals marked under each stay atom."""
        self.watch: dict[Literal_, set[str]] = {}
        """The stay atoms under which each literal is marked."""
        self.by_pair: dict[tuple[str, Literal_], list[int]] = {}
        self.by_during: dict[str, list[int]] = {}
        self.seen_of: dict[tuple[int, str], frozenset[tuple[str, Literal_]]] = {}
        """The pairs each stay of each constraint must not see all of."""
        for i, stays in enumerate(self.stays):
            for one in stays:
                self.seen_of[i, one.during] = frozenset((one.during, lit) for lit in one.seen)
                self.by_during.setdefault(one.during, []).append(i)
                self.literals.setdefault(one.during, set()).update(one.seen)
                for lit in one.seen:
                    self.watch.setdefault(lit, set()).add(one.during)
                    self.by_pair.setdefault((one.during, lit), []).append(i)
        self.goal_atoms = [(atom, value) for atom, value in task.goal]
        changed = {(atom, True) for atom in self.state}
        memory = self._memory(_NO_MEMORY, self.state, changed)
        self.marks, self.pending = _NO_MEMORY if memory is None else memory
        self.broken = memory is None
        """The initial state already breaks a stay: no plan at all."""

    def step(self, action: GroundAction) -> _Replay | None:
        """The replay after ``action``, or None when the action is not allowed here."""
        state = self.state
        if self.broken or any((atom in state) != value for atom, value in action.pre):
            return None
        if any(
            all((atom in state) == value for atom, value in c.literals)
            for c in self.forbidden.get(action.name, ())
        ):
            return None
        changed = {(atom, value) for atom, value in action.effects if (atom in state) != value}
        added = {atom for atom, value in changed if value}
        nxt_state = frozenset((state - {atom for atom, v in changed if not v}) | added)
        memory = (self.marks, self.pending)
        if self.stays:
            memory = self._memory(memory, nxt_state, changed)
            if memory is None:
                return None
        nxt = object.__new__(_Replay)
        nxt.__dict__.update(self.__dict__)
        nxt.state, (nxt.marks, nxt.pending) = nxt_state, memory
        return nxt

    def _memory(
        self, memory: _Memory, state: frozenset[str], changed: set[Literal_]
    ) -> _Memory | None:
        """The marks and pending moments in ``state``, entered with ``memory`` by a step that
        made the literals ``changed`` true; None when a stay constraint would be broken."""
        marks, pending = memory
        ended = {atom for atom, v in changed if not v and atom in self.literals}
        if ended:
            pending = self._ended(ended, marks, pending, state)
            marks = frozenset((d, lit) for d, lit in marks if d not in ended)
        new: set[tuple[str, Literal_]] = set()
        touched: set[int] = set()
        for atom, value in changed:
            if value and atom in self.literals:  # a stay begins: every literal true now is seen
                new.update((atom, (a, v)) for a, v in self.literals[atom] if (a in state) == v)
                touched.update(self.by_during[atom])
            for d in self.watch.get((atom, value), ()):
                if d in state:
                    new.add((d, (atom, value)))
        new -= marks
        if new:
            marks = marks | new
            for pair in new:
                touched.update(self.by_pair[pair])
        for i in touched:
            # a moment now of all the constraint's stays, or one pending from before
            if self.durings[i] <= state and self._all_seen(i, self.durings[i], marks):
                return None
        for i, p in pending:
            if i in touched and self._all_seen(i, p, marks):
                return None
        return marks, pending

    def _ended(
        self,
        ended: set[str],
        marks: frozenset[tuple[str, Literal_]],
        pending: frozenset[tuple[int, frozenset[str]]],
        state: frozenset[str],
    ) -> frozenset[tuple[int, frozenset[str]]]:
        """The pending moments after the stays ``ended`` end (in ``state``).

        While all of a constraint's stays hold, the current state is a moment of them all,
        and the marks are what each has seen: nothing needs remembering. One of them ending
        with every literal seen leaves that moment pending for the others; one ending short
        of that makes a moment it was in harmless."""
        out = {(i, p - ended) for i, p in pending if self._all_seen(i, p & ended, marks)}
        for i in {i for d in ended for i in self.by_during[d]}:
            rest = self.durings[i] - ended
            if rest and rest <= state and self._all_seen(i, self.durings[i] & ended, marks):
                out.add((i, rest))
        return frozenset(out)

    def _all_seen(
        self, i: int, durings: frozenset[str], marks: frozenset[tuple[str, Literal_]]
    ) -> bool:
        """Whether each stay of constraint ``i`` under ``durings`` has every literal marked."""
        return all(self.seen_of[i, d] <= marks for d in durings)

    def goal_missing(self) -> int:
        """Goal literals that do not hold (0: the goal is reached)."""
        return sum(1 for atom, value in self.goal_atoms if (atom in self.state) != value)

    def goal_reached(self) -> bool:
        return self.goal_missing() == 0

    def released_at_goal(self, obj: str) -> bool:
        return f"at({obj}, goal)" in self.state
