"""SCIP on small programs given directly, not through Pyomo: points in the plane that must
stand apart. Imports nothing of the grounder.

The search asks it whether a few coupled buffers of round objects can all be placed at once
(:mod:`tamp_grounder_opt.search.points`): a dozen rows over a few variables, where the whole
grounding model through Pyomo costs a solve of every variable (0.3 s a question in IIS
searches). Its solves write nowhere, as Pyomo's do (:func:`.solve.solver_output_discarded`):
``hideOutput`` silences SCIP, but SoPlex printed "Cannot set feasibility tolerance to small
value 1e-12 without GMP" on stdout in dense disc searches (rearrange D = 0.6).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

APART_OPTIONS: Mapping[str, float] = MappingProxyType(
    {
        "numerics/feastol": 1e-9,  # as in solve.py: rows on squared distances
        "heuristics/multistart/freq": -1,
        "heuristics/subnlp/freq": -1,
    }
)
"""A feasibility question needs no NLP heuristics: on TRLB's discs, with them, SCIP spent
0.18 s of a 0.22 s infeasibility proof in multistart and Ipopt; without, 0.02 s."""


@dataclass(frozen=True)
class Point:
    """A point to place: in ``box`` (x0, x1, y0, y1), at least ``r`` from each ``(x, y, r)``
    of ``away``."""

    box: tuple[float, float, float, float]
    away: Sequence[tuple[float, float, float]] = ()


def points_apart(
    points: Mapping[int, Point], apart: Sequence[tuple[int, int, float]], deadline: float | None
) -> bool | None:
    """Whether the points can all be placed with each ``(a, b, r)`` of ``apart`` at least
    ``r`` from each other: True, False, or None when SCIP ran out of time (``deadline``,
    monotonic) or did not decide."""
    import pyscipopt  # only circle programs with coupled buffers ask this

    from tamp_grounder_opt.backends.solve import solver_output_discarded

    model = pyscipopt.Model()
    model.hideOutput()
    for option, value in APART_OPTIONS.items():
        model.setParam(option, value)
    if deadline is not None:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        model.setParam("limits/time", left)
    at = {}
    for key, p in points.items():
        x0, x1, y0, y1 = p.box
        x = model.addVar(f"x{key}", lb=x0, ub=x1)
        y = model.addVar(f"y{key}", lb=y0, ub=y1)
        at[key] = (x, y)
        for cx, cy, r in p.away:
            model.addCons((x - cx) ** 2 + (y - cy) ** 2 >= r**2)
    for a, b, r in apart:
        (ax, ay), (bx, by) = at[a], at[b]
        model.addCons((ax - bx) ** 2 + (ay - by) ** 2 >= r**2)
    with solver_output_discarded():  # SoPlex warns on stdout past SCIP's hidden output
        model.optimize()
    return {"optimal": True, "infeasible": False}.get(model.getStatus())
