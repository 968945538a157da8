"""Irreducible infeasible subsets of constraint groups.

Both searches work on the persistent model: a group is switched off by deactivating its Pyomo
block, which the persistent solver interface turns into a cheap update, not a rebuild.

- *Deletion filter* (Chinneck): drop each group in turn; keep it dropped if the rest stays
  infeasible. |G| solves, and the result is irreducible.
- *QuickXplain* (Junker): divide and conquer; about k·log(|G|/k) solves for an IIS of size k,
  far fewer than |G| when the IIS is small, as it is here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from tamp_grounder_opt.formulation.model import Group

Feasible = Callable[[Sequence[Group]], bool]
"""Whether the model with exactly these groups active is feasible (raises IisTimeout)."""


class IisTimeout(Exception):
    """The IIS search ran out of time."""


def deletion_filter(groups: Sequence[Group], feasible: Feasible) -> list[Group]:
    kept = list(groups)
    for g in list(groups):
        trial = [h for h in kept if h != g]
        if not feasible(trial):
            kept = trial
    return kept


def quickxplain(groups: Sequence[Group], feasible: Feasible) -> list[Group]:
    def qx(background: list[Group], added: bool, candidates: list[Group]) -> list[Group]:
        if added and not feasible(background):
            return []
        if len(candidates) == 1:
            return candidates
        half = len(candidates) // 2
        first, second = candidates[:half], candidates[half:]
        delta2 = qx(background + first, bool(first), second)
        delta1 = qx(background + delta2, bool(delta2), first)
        return delta1 + delta2

    if not groups:
        return []
    return qx([], False, list(groups))


SEARCHES: dict[str, Callable[[Sequence[Group], Feasible], list[Group]]] = {
    "deletion": deletion_filter,
    "quickxplain": quickxplain,
}
