"""Joint-space motion planning with OMPL's geometric planners (RRT-Connect by default).

OMPL objects stay local to :func:`plan_path` and the path is turned into numpy at once: OMPL
objects kept in module globals make nanobind report leaked instances at exit. The validity
checking resolution is set to about 0.01 rad, as OMPL's default (~0.15 rad for this arm) steps
over thin links and fingers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

ou.setLogLevel(ou.LogLevel.LOG_WARN)

PLANNERS = (
    "RRTConnect",
    "RRT",
    "RRTstar",
    "InformedRRTstar",
    "SORRTstar",
    "BITstar",
    "AORRTC",
    "PRM",
    "PRMstar",
    "KPIECE1",
    "BKPIECE1",
    "LBKPIECE1",
    "FMT",
    "BFMT",
)
"""OMPL geometric planners selectable by name (those the ``ompl`` 2.0 bindings expose)."""

SIMPLIFY_S = 0.5
"""Seconds at most spent simplifying one path."""

Validity = Callable[[np.ndarray], bool]


@dataclass(frozen=True)
class PathResult:
    path: np.ndarray | None
    """Waypoints (n × dof), start and goal included; None when no path was found."""
    planning_s: float
    simplify_s: float = 0.0


def plan_path(
    start: np.ndarray,
    goal: np.ndarray,
    bounds: Sequence[tuple[float, float]],
    valid: Validity,
    time_limit: float,
    planner: str = "RRTConnect",
    resolution: float = 0.01,
    simplify: bool = True,
    seed: int | None = None,
) -> PathResult:
    """A collision-free joint path from ``start`` to ``goal`` found within ``time_limit``."""
    if planner not in PLANNERS:
        raise ValueError(f"unknown OMPL planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    _seed_once(seed)
    dof = len(start)
    space = ob.RealVectorStateSpace(dof)
    box = ob.RealVectorBounds(dof)
    for i, (low, high) in enumerate(bounds):
        box.setLow(i, low)
        box.setHigh(i, high)
    space.setBounds(box)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: valid(np.fromiter((s[i] for i in range(dof)), float)))
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
    setup.setStartAndGoalStates(_state(space, start), _state(space, goal))
    setup.setPlanner(getattr(og, planner)(info))
    t0 = time.perf_counter()
    solved = setup.solve(max(time_limit, 1e-3))
    planning_s = time.perf_counter() - t0
    if not solved or not setup.haveExactSolutionPath():
        return PathResult(None, planning_s)
    simplify_s = 0.0
    path = setup.getSolutionPath()
    if simplify:
        # SimpleSetup.simplifySolution runs a whole pass whatever its time limit (5-12 s on a
        # long RRT path here); a vertex reduction and a bounded pass give most of the gain.
        t1 = time.perf_counter()
        simplifier = setup.getPathSimplifier()
        simplifier.reduceVertices(path)
        simplifier.simplify(path, max(min(SIMPLIFY_S, time_limit - planning_s), 0.01), False)
        simplify_s = time.perf_counter() - t1
    waypoints = np.array(
        [[path.getState(i)[j] for j in range(dof)] for i in range(path.getStateCount())]
    )
    return PathResult(waypoints, planning_s, simplify_s)


_SEEDED: list[int] = []


def _seed_once(seed: int | None) -> None:
    """OMPL's seed is process-wide and can be set only before its first random number."""
    if seed is not None and not _SEEDED:
        ou.RNG.setSeed(max(seed, 1))
        _SEEDED.append(seed)


def _state(space: ob.RealVectorStateSpace, q: np.ndarray):
    state = space.allocState()
    for i, v in enumerate(q):
        state[i] = float(v)
    return state


def interpolate(a: np.ndarray, b: np.ndarray, resolution: float) -> np.ndarray:
    """Configurations from ``a`` to ``b`` (both included), at most ``resolution`` apart."""
    n = max(int(np.ceil(np.linalg.norm(b - a) / resolution)), 1)
    return a + (b - a) * np.linspace(0.0, 1.0, n + 1)[:, None]


def densify(path: np.ndarray, resolution: float) -> np.ndarray:
    """Every segment of ``path`` interpolated at ``resolution``."""
    parts = [interpolate(path[i], path[i + 1], resolution)[:-1] for i in range(len(path) - 1)]
    return np.vstack([*parts, path[-1:]]) if parts else path.copy()
