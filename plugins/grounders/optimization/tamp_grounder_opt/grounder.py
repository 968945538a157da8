"""The optimization grounders ``aabb-mip`` and ``circle-miqcp`` (paper Sec. V).

Each grounds a whole skeleton at once: every hand orientation and buffer placement is a variable
of one program, solved to proven global optimality. An infeasible program yields an IIS of
constraint groups, reported as conflicts (step, action, object, conflicting object) for the
feedback policy to turn into symbolic constraints. A grounding from the solver is replayed
under the validator's rules before it is returned.
"""

from __future__ import annotations

import logging
import math
import os
import time
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from tamp_core.domains import GroundedTask
from tamp_core.errors import shown
from tamp_core.grounding import (
    GroundedStep,
    Grounding,
    GroundingResult,
    GroundingStatus,
    World,
)
from tamp_core.model import Problem
from tamp_core.roles import Grounder, OptionError, StepCheck
from tamp_core.rules import check_world_step
from tamp_core.skeleton import Skeleton

if TYPE_CHECKING:
    # The layers below are imported where they are used: they bring Pyomo (0.4 s) and the
    # solvers, which listing the plugins (tamp plugins) and a pipeline that names another
    # grounder never need.
    from tamp_grounder_opt.backends import Outcome
    from tamp_grounder_opt.formulation.model import GroundingModel, Group, Shape
    from tamp_grounder_opt.search.points import LonePoints

log = logging.getLogger("tamp.grounder.opt")
"""One debug record per program solved (``tamp solve -vv`` prints them): where a grounding
spends its time, program by program."""

BUDGET_SLACK = 1e-9
"""Added to a budget, so that a grounding that costs exactly that much is not cut off."""


MIN_LATTICE_M = 1e-7
"""The finest CP-SAT lattice: 0.1 µm, the scale of the solvers' own tolerances (a finer one
means nothing), and a coordinate of 1 km is still 1e10 steps, far inside CP-SAT's integers
(5e-324 overflowed)."""
MAX_LATTICE_M = 0.1
"""The coarsest CP-SAT lattice: 10 cm, coarser than any object the problems hold."""
MAX_WORKERS = 256
"""The most CP-SAT workers (``workers: 1e20`` was a TypeError inside OR-Tools)."""


Layer = Literal["formulation", "search", "backends", "tools"]
"""The layer of the grounder that reads an option (the packages of :mod:`tamp_grounder_opt`)."""
SetBy = Literal["user", "research"]
"""Who sets an option: a user (what to solve, with what, where the programs go), or research
(a knob of the search or of the proof, for ablations and measurements: its default is the
measured best)."""


def _option(layer: Layer, set_by: SetBy, description: str, **field) -> Any:
    """A field of :class:`OptOptions` of ``layer``, set by ``set_by``. Both open its
    description (``[user, backends] ...``), which is what the docs' option tables and ``tamp
    plugins --verbose`` show, and are kept in its JSON schema as ``layer`` and ``set_by``."""
    extra = {"layer": layer, "set_by": set_by}
    return Field(description=f"[{set_by}, {layer}] {description}", json_schema_extra=extra, **field)


SolverName = Literal["highs", "scip", "cpsat", "gurobi"]
"""The solvers an option may name."""


class OptOptions(BaseModel):
    """The optimization grounders' options, grouped by the layer that reads them: the
    formulation, the back ends, the search, the tools.

    A user sets ``objective``, ``solver`` (with ``solver: cpsat``, also ``workers`` and
    ``lattice_m``) and ``export_programs``. The others (``proof_solver``, ``outer``, ``race``
    and the search's ``confine``, ``points``, ``hulls``, ``decide``, ``race_decide``,
    ``lazy``, ``iis``) are research knobs: each changes how a skeleton's program is settled,
    and its default is the measured best (docs/grounders.md)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    # ---- the formulation: the program itself
    objective: Literal["squared", "l1"] = _option(
        "formulation",
        "user",
        "sum of squared hand moves between steps (the paper's), or their L1 length",
        default="squared",
    )

    # ---- the back ends: what solves the programs
    solver: SolverName = _option(
        "backends",
        "user",
        "highs, scip, gurobi (optional, through Pyomo) or cpsat (OR-Tools CP-SAT on an integer "
        "lattice of lattice_m metres; AABB model with objective l1 only)",
        default="scip",
    )
    workers: int = _option(
        "backends", "user", "cpsat: parallel search workers", default=2, ge=1, le=MAX_WORKERS
    )
    lattice_m: float = _option(
        "backends",
        "user",
        "cpsat: the lattice step in metres (see backends/cpsat.py)",
        default=1e-5,
        ge=MIN_LATTICE_M,
        le=MAX_LATTICE_M,
    )
    proof_solver: SolverName | None = _option(
        "backends",
        "research",
        "the solver of the last, hardest program of a skeleton (the proof of its optimum "
        "after the pairs' relaxations); none: the solver",
        default=None,
    )
    outer: bool = _option(
        "backends",
        "research",
        "circle-miqcp: the grounding programs SCIP would solve go to an exact lazy outer "
        "approximation on "
        "HiGHS instead (backends/outer.py: each disc pair's non-overlap as a disjunction over an "
        "inscribed polygon's edges, refined at the solution's angle, the squared moves by "
        "tangent cuts, until a checked point is within the proof gap of the bound); not with "
        "iis: scip. false: SCIP's spatial branch and bound",
        default=False,
    )

    race: bool = _option(
        "backends",
        "research",
        "circle-miqcp on SCIP, with two cores or more: each program without a node limit is "
        "solved twice at once, SCIP as shipped here and without its sub-MIP heuristics in a "
        "forked child, and the first proof wins (backends/race.py; off: on whole OP-6 solves "
        "it was not faster, docs/design-notes.md); false: one SCIP solve",
        default=False,
    )

    # ---- the search: how a skeleton's program is settled (research knobs)
    confine: bool = _option(
        "search",
        "research",
        "solve with each buffer bounded near the hand's path by a guessed cost, then prove the "
        "optimum for the whole table (exact, and much smaller programs); false solves over the "
        "whole table at once",
        default=True,
    )
    points: bool = _option(
        "search",
        "research",
        "circle-miqcp: place lone buffers of centred discs exactly by enumeration when the hand "
        "blocks nothing (search/points.py), the solver only where buffers interact; false: "
        "every program goes to the solver",
        default=True,
    )
    hulls: bool = _option(
        "search",
        "research",
        "circle-miqcp with points: the whole program of joined lone discs from a start (the "
        "greedy rearrangement's) settled by a branch and bound of our own over boxes of the "
        "buffers' centres, each box less its discs relaxed to its convex hull "
        "(search/hulls.py); false: SCIP",
        default=True,
    )

    decide: Literal["cpsat"] | None = _option(
        "search",
        "research",
        "the guesses of a cost that the solver does not settle in a few thousand nodes, near "
        "the optimum of a hard skeleton, decided one by one by CP-SAT with its packing "
        "constraint (see search/confined.py); none: the proof_solver proves the optimum",
        default="cpsat",
    )
    race_decide: bool = _option(
        "search",
        "research",
        "with decide, two cores or more and no export_programs: a hard guess is decided by "
        "CP-SAT on one core and proven by the proof_solver on the other at once, each in a "
        "forked child, and the first proof wins (search/confined.py; OP-9 seed 10: 36 s "
        "against 61 s, docs/design-notes.md); false: CP-SAT first, then the proof_solver if "
        "CP-SAT cannot answer",
        default=True,
    )
    lazy: bool = _option(
        "search",
        "research",
        "add pairwise groups over buffer positions only when a solution violates them (exact; "
        "much faster on long skeletons)",
        default=False,
    )
    iis: Literal["quickxplain", "deletion", "scip", "none"] = _option(
        "search",
        "research",
        "how an IIS of groups is found: QuickXplain or a deletion filter on the persistent "
        "model, SCIP's own generateIIS (then made irreducible over groups), or not",
        default="quickxplain",
    )

    # ---- the tools: the programs written out
    export_programs: str | None = _option(
        "tools",
        "user",
        "a folder: every program solved is written there as MPS and LP, with an index.csv "
        "(tamp solve --export-programs DIR sets it; see tools/export.py)",
        default=None,
    )

    @field_validator("export_programs")
    @classmethod
    def _a_folder(cls, value: str | None) -> str | None:
        """A folder, or where one can be created: checked when the pipeline is loaded, not
        when the first program is written."""
        if value is None:
            return value
        path = Path(value)
        try:
            if path.is_symlink():
                raise ValueError(
                    f"{shown(value)} is a symlink; outputs are never written through one"
                )
            for at in (path, *path.parents):  # the first that exists must be a folder
                if at.exists():
                    if not at.is_dir():
                        raise ValueError(f"{shown(str(at))} is a file, not a folder")
                    break
        except OSError as err:
            raise ValueError(f"{shown(value)}: {err.strerror or err}") from None
        return value

    @model_validator(mode="after")
    def _linear_for_highs(self) -> OptOptions:
        for solver in {self.solver, self.proof_solver} & {"highs", "cpsat"}:
            if self.objective == "squared":
                name = {"highs": "HiGHS", "cpsat": "CP-SAT"}[solver]
                raise ValueError(
                    f"{name} cannot solve mixed-integer programs with a quadratic objective: "
                    f"use objective: l1 with {solver}, or solver: scip"
                )
        return self


def _import_the_search() -> None:
    """Import what grounding a skeleton uses, when the grounder is made (the set-up), not
    inside the first skeleton's grounding: in a fresh process those imports and the solver's
    (highspy, through Pyomo) were about 60 ms of an OP-3 solve's 0.16 s of planning. Listing
    the plugins, or a pipeline that names another grounder, still imports none of it (the
    module's top imports the layers only for type checking). CP-SAT (OR-Tools) stays lazy:
    only a hard guess asks it (option ``decide``). NumPy's ``ma``, which NumPy imports at the
    first ``np.unique`` (the implied bounds'), was another 15 ms."""
    import numpy.ma  # noqa: F401

    import tamp_grounder_opt.formulation.freespace
    import tamp_grounder_opt.search.confined
    import tamp_grounder_opt.search.iis
    import tamp_grounder_opt.search.packing
    import tamp_grounder_opt.search.points
    import tamp_grounder_opt.search.relax
    import tamp_grounder_opt.search.warmstart  # noqa: F401


class _OptimizationGrounder(Grounder[OptOptions]):
    proves_infeasibility = True  # HiGHS / SCIP prove a skeleton's program infeasible

    shape: ClassVar[Shape]

    def __init__(self, problem: Problem, task: GroundedTask, options: OptOptions, seed: int):
        super().__init__(problem, task, options, seed)
        if options.iis == "scip" and options.solver != "scip":
            raise OptionError("iis", "iis: scip needs solver: scip")
        for option in ("solver", "proof_solver"):
            if self.shape == "circle" and getattr(options, option) in ("highs", "cpsat"):
                raise OptionError(
                    option, "the circle model is a non-convex MIQCP: it needs scip (or gurobi)"
                )
        from tamp_grounder_opt.formulation.model import ModelBuilder
        from tamp_grounder_opt.tools.export import ProgramExport

        self.builder = ModelBuilder(problem, self.shape, options.objective)
        self.needed: set[Group] = set()
        """The lazy groups a solution of the skeleton being grounded violated
        (:meth:`solve_lazily`)."""
        self.export = ProgramExport(options.export_programs) if options.export_programs else None
        self.start: Grounding | None = None
        """The core's grounding of the skeleton being grounded (:meth:`ground_from`), if any."""
        _import_the_search()
        self.unavailable = self._solvers_missing()
        """Why a solver the options name cannot run (None: each can), reported by every
        grounding: found once, when the grounder is made, since availability does not change
        within a solve (making the solvers again for each skeleton cost each a few ms)."""

    def ground(self, skeleton: Skeleton, check: StepCheck, deadline: float) -> GroundingResult:
        from tamp_grounder_opt.search.confined import ConfinedSearch
        from tamp_grounder_opt.search.relax import NO_BUFFER, Screening, cuts_of, screen

        self.needed = set()
        if self.export is not None:
            self.export.start(len(skeleton))
        if self.unavailable is not None:
            return GroundingResult(GroundingStatus.ERROR, reason=self.unavailable)
        whole = self.builder.build(skeleton, first_conflict=True)
        if whole.constant_conflicts:
            group = whole.constant_conflicts[0]
            return self._infeasible([group], 0.0, f"{_describe(group)} whatever the choices")
        pair = whole.unary_conflict()
        if pair is not None:
            return self._infeasible(pair, 0.0, "; ".join(_describe(g) for g in pair))
        # a conflict among binaries and fixed poses only is refuted by a tiny program
        screening = screen(whole, lambda m: self.solve_once(m, deadline, kind="relax"), [NO_BUFFER])
        if screening.stopped is None and screening.infeasible is None:
            exact = self._points(skeleton, whole, deadline)
            if exact is not None:
                return exact
            gm, outcome = ConfinedSearch(self, skeleton, whole, deadline).run()
            if outcome.status != "infeasible":
                if outcome.status in ("timeout", "error"):
                    return self._stopped(outcome)
                optimal = outcome.status == "optimal"
                self._polish(gm, deadline)
                bound = None if optimal else outcome.bound
                result = self._grounding(skeleton, gm, outcome.objective, optimal, bound)
                # why a grounding is not proven optimal (a time limit; optimal on a lattice only)
                return replace(result, reason=outcome.reason) if result.grounding else result
            # infeasible over the whole table: a relaxation over a buffer or two may say why
            screening = cuts_of(
                whole, lambda m: self.solve_once(m, deadline, kind="relax"), deadline
            )
            if screening.infeasible is None and screening.stopped is None:
                screening = Screening(infeasible=tuple(whole.groups))
        if screening.stopped is not None:
            return self._stopped(screening.stopped)
        return self._explain(whole, deadline, list(screening.infeasible))

    def ground_from(
        self, skeleton: Skeleton, start: Grounding, check: StepCheck, deadline: float
    ) -> GroundingResult:
        """:meth:`ground`, with ``start`` (the greedy rearrangement's own poses) as the circle
        model's start where the lone discs' search leaves one solve of the whole program
        (:meth:`_points`): on rearrange D = 0.6, n = 10, SCIP found no solution of that
        program in 133 s (seed 2, 46 actions), and the feasibility check before it took as
        long by itself. A start is a certificate of feasibility, so that check is skipped,
        and SCIP improves on the start instead of searching for a first solution."""
        self.start = start
        try:
            return self.ground(skeleton, check, deadline)
        finally:
            self.start = None

    def _points(
        self, skeleton: Skeleton, gm: GroundingModel, deadline: float
    ) -> GroundingResult | None:
        """The grounding where :mod:`.search.points` applies: each lone buffer placed exactly,
        and where the optima of two buffers that stand at once collide, one solve of the whole
        program (small: the search of :mod:`.search.confined` confines buffers it does not have,
        and on TRLB's discs its rounds took 19 s where this one solve takes 0.6). Infeasible with
        the IIS of a buffer that has no place. None: the usual search decides."""
        from tamp_grounder_opt.search.points import lone_points

        if self.shape != "circle" or not self.options.points:
            return None
        lone = lone_points(self.problem, gm, self.options.objective)
        if lone is None:
            log.debug("    lone discs: not this program's shape; the search decides")
            return None
        started = time.monotonic()
        status, found = lone.solve()
        if status == "infeasible":
            iis = found.iis()
            spent = time.monotonic() - started
            return self._infeasible(iis, spent, "; ".join(_describe(g) for g in iis))
        if status == "optimal":
            objective = lone.write(gm, found)
            return self._grounding(skeleton, gm, objective, optimal=True)
        if self.start is not None and _start_at(gm, self.start):
            return self._from_start(skeleton, gm, lone, self.start, deadline)
        if lone.feasible(list(gm.groups), deadline) is False:
            log.debug("    lone discs: two buffers have no places apart")
            return self._explain(gm, deadline, list(gm.groups), lone)
        log.debug("    lone discs: buffers joined by a move or a collision; one solve")
        outcome = self.solve_once(gm, deadline, kind="table")
        if outcome.status in ("timeout", "error"):
            return self._stopped(outcome)
        if outcome.status == "infeasible":
            return self._explain(gm, deadline, list(gm.groups), lone)
        optimal = outcome.status == "optimal"
        bound = None if optimal else outcome.bound
        return self._grounding(skeleton, gm, outcome.objective, optimal, bound)

    def _from_start(
        self,
        skeleton: Skeleton,
        gm: GroundingModel,
        lone: LonePoints,
        start: Grounding,
        deadline: float,
    ) -> GroundingResult:
        """The whole program of joined lone discs solved from ``start`` (:meth:`ground_from`),
        improved first by the discs' descent (:meth:`.search.points.LonePoints.descend`):
        SCIP's heuristics did not better the greedy's poses in 38 s (rearrange D = 0.6, seed
        2: gap 108 %), where the descent takes milliseconds. Then the branch and bound over
        the buffers' hulls (:mod:`.search.hulls`; option ``hulls``), or SCIP. The bound is
        the better of the solver's and the lone programs' own
        (:meth:`~.search.points.LonePoints.least_cost`). Where the solver finds nothing, not
        even the start, the descent's centres stand if they keep every rule; else the
        grounder has run out of time, and the core keeps its own."""
        from tamp_grounder_opt.backends import proven

        at = {s.step: s.hand_pose[:2] for s in start.steps}
        centres = lone.descend([at[p.step] for p in lone.programs], deadline)
        cost = _centres_at(gm, lone, centres)
        log.debug(f"    lone discs: a start, {cost:.6g} after the descent; one solve from it")
        if self.options.hulls:
            outcome = self._hulls(gm, lone, centres, deadline)
        else:
            outcome = self.solve_once(gm, deadline, kind="table", start=True)
        if outcome.status == "error":
            return self._stopped(outcome)
        if outcome.status == "infeasible":
            return self._explain(gm, deadline, list(gm.groups), lone)
        least = lone.least_cost()
        objective = outcome.objective
        if objective is None:  # no solution: the descent's centres, as they were
            objective = _centres_at(gm, lone, centres)
        bound = max(b for b in (outcome.bound, least, 0.0) if b is not None)
        optimal = outcome.status == "optimal" or proven(objective, bound)
        result = self._grounding(skeleton, gm, objective, optimal, None if optimal else bound)
        if result.status == GroundingStatus.ERROR and outcome.objective is None:
            return GroundingResult(GroundingStatus.TIMEOUT, reason=outcome.reason)
        return result

    def _hulls(
        self,
        gm: GroundingModel,
        lone: LonePoints,
        centres: list[tuple[float, float]],
        deadline: float,
    ) -> Outcome:
        """:func:`.search.hulls.branch_and_bound` from ``centres``, its incumbent written to
        ``gm``; its outcome on the program's scale."""
        from tamp_grounder_opt.search.hulls import branch_and_bound

        started = time.monotonic()
        solved = branch_and_bound(lone, centres, deadline)
        outcome = solved.outcome
        log.debug(
            f"    hulls: {outcome.status} in {time.monotonic() - started:.2f}s, "
            f"{solved.nodes} nodes, objective {outcome.objective}, bound {outcome.bound}"
        )
        if solved.centres is not None:
            _centres_at(gm, lone, solved.centres)
        return outcome

    def _polish(self, gm: GroundingModel, deadline: float) -> None:
        """Solve once more with every binary fixed where the solution has it: a solver's
        optimum may sit within its feasibility tolerance (1e-6) off the exact vertex, and the
        program left over is a linear one whose vertex it then returns exactly. The values
        are kept only when that solve is optimal (else the solution stands as it was).

        A CP-SAT solution needs none: it is a point of the lattice, exact, not within a
        tolerance of one. (With the binaries fixed, some rows are no longer difference rows
        on the lattice, so CP-SAT could only call the polish "optimal on the lattice only",
        and the solution stood anyway.) Nor does the outer approximation's: its point is a
        convex QP's, checked against every row (:mod:`.backends.outer`)."""
        if self._backend(gm.solver_name or self.options.solver) in ("cpsat", "outer"):
            return
        import pyomo.environ as pyo

        binaries = [
            v for v in gm.model.component_data_objects(pyo.Var) if v.is_binary() and not v.fixed
        ]
        values = {id(v): v.value for v in gm.model.component_data_objects(pyo.Var)}
        for v in binaries:
            v.fix(round(v.value or 0))
        try:
            # the search's last solve of gm left this solution; only the binaries are fixed since
            polished = self.solve_once(gm, deadline, kind="polish", vars_only=True)
            if polished.status == "optimal":
                return
            for v in gm.model.component_data_objects(pyo.Var):
                v.set_value(values[id(v)], skip_validation=True)
        finally:
            for v in binaries:
                v.unfix()

    @staticmethod
    def _stopped(outcome: Outcome) -> GroundingResult:
        status = GroundingStatus.TIMEOUT if outcome.status == "timeout" else GroundingStatus.ERROR
        return GroundingResult(status, reason=outcome.reason)

    def _solvers_missing(self) -> str | None:
        """Why a solver the options name cannot run, found by making each (which imports
        highspy, or SCIP's or Gurobi's module); None when each can."""
        try:
            self._make_solver()
            if self.options.proof_solver is not None:
                self._make_solver(self.options.proof_solver)
        except ValueError as err:
            return str(err)
        return None

    def _make_solver(self, name: str | None = None):
        from tamp_grounder_opt.backends import make_solver

        options = self.options
        return make_solver(name or options.solver, options.lattice_m, options.workers)

    def _backend(self, name: str) -> str:
        """The back end that solves a program given to solver ``name``: the outer
        approximation instead of SCIP for the circle model with option ``outer``."""
        if name == "scip" and self.shape == "circle" and self.options.outer:
            return "outer" if self.options.iis != "scip" else name
        return name

    def _races(self, name: str) -> bool:
        """Whether a SCIP solve of the circle model races two settings (option ``race``)."""
        if name != "scip" or self.shape != "circle" or not self.options.race:
            return False
        from tamp_grounder_opt.backends import available_cores

        return available_cores() >= 2

    def decides(self) -> bool:
        """Whether hard guesses go to CP-SAT (option ``decide``): it needs the AABB model,
        the L1 objective and OR-Tools."""
        if self.options.decide != "cpsat" or self.shape != "aabb":
            return False
        if self.options.objective != "l1":
            return False
        try:
            self._make_solver("cpsat")
        except ValueError:
            return False
        return True

    def races(self) -> bool:
        """Whether a hard guess races CP-SAT's decision against the proof solver's proof
        (option ``race_decide``): it needs two cores, ``fork``, and no programs written out
        (a race's programs are solved in children, in no fixed order)."""
        if not self.options.race_decide or self.export is not None or not hasattr(os, "fork"):
            return False
        from tamp_grounder_opt.backends import available_cores

        return available_cores() >= 2

    def solver_for(self, gm: GroundingModel, name: str):
        """A solver kept for ``gm``: CP-SAT gets the packings of its boxes
        (:mod:`tamp_grounder_opt.search.packing`)."""
        from tamp_grounder_opt.search.packing import packings

        solver = self._make_solver(name)
        if name == "cpsat":
            solver.packings = partial(packings, gm)
        return solver

    def solve_once(
        self,
        gm: GroundingModel,
        deadline: float,
        nodes: int | None = None,
        kind: str = "table",
        start: bool = False,
        vars_only: bool = False,
    ) -> Outcome:
        """One solve of ``gm`` as its groups are set, by a solver kept for this model (a
        persistent interface then updates, instead of rebuilding, between solves), with
        ``start`` from the values of its variables (those of ``gm.start``'s grounding, carried
        over, if it has one); ``vars_only`` when nothing but variables
        changed since that solver's last solve of ``gm`` (:func:`.backends.run`). With
        ``export_programs``, the program is written first, named by ``kind``
        (:mod:`.tools.export`)."""
        from tamp_grounder_opt.backends import run
        from tamp_grounder_opt.search.warmstart import carry_over

        name = self._backend(gm.solver_name or self.options.solver)
        if gm.solver is None:
            gm.solver = self.solver_for(gm, name)
        if start and gm.start is not None:
            carry_over(gm.start, gm)
        began = time.monotonic()
        if self.export is not None:
            outcome = self.export.run(kind, gm.solver, name, gm.model, deadline, nodes, start)
        else:
            outcome = run(
                gm.solver,
                name,
                gm.model,
                deadline - began,
                nodes=nodes,
                start=start,
                vars_only=vars_only,
                race=self._races(name),
            )
        if log.isEnabledFor(logging.DEBUG):
            log.debug(_solved(kind, name, gm, outcome, time.monotonic() - began, nodes, start))
        return outcome

    def free_space_of(self, skeleton: Skeleton, turns=None):
        from tamp_grounder_opt.formulation.freespace import free_space

        return free_space(self.problem, skeleton, turns) if self.shape == "aabb" else {}

    def solve_within(
        self,
        skeleton: Skeleton,
        boxes,
        cuts,
        deadline: float,
        budget: float | None = None,
        nodes: int | None = None,
        solver: str | None = None,
        start: GroundingModel | None = None,
    ):
        """The program within ``boxes`` and its outcome (:meth:`solve_model`), solved by
        ``solver`` (none: the grounder's), from the grounding in ``start`` if given."""
        gm = self.builder.build(skeleton, boxes)
        gm.solver_name, gm.start = solver, start
        return gm, self.solve_model(gm, cuts, deadline, budget, nodes)

    def solve_model(
        self,
        gm: GroundingModel,
        cuts,
        deadline: float,
        budget: float | None = None,
        nodes: int | None = None,
    ) -> Outcome:
        """Solve ``gm`` carrying ``cuts`` and, with ``budget``, the row "costs at most the
        budget" (infeasible then means: nothing is that cheap here)."""
        import pyomo.environ as pyo

        from tamp_grounder_opt.backends import Outcome
        from tamp_grounder_opt.search.relax import add_cuts

        if gm.constant_conflicts or gm.empty:
            return Outcome("infeasible")
        add_cuts(gm, cuts)
        if budget is not None:
            limit = budget + BUDGET_SLACK * (1 + abs(budget))
            gm.model.budget = pyo.Constraint(expr=sum(gm.costs) <= limit)
        kind = "guess" if budget is None else "proof"
        return self.solve_lazily(gm, deadline, nodes, kind)

    def solve_lazily(
        self, gm: GroundingModel, deadline: float, nodes: int | None = None, kind: str = "table"
    ) -> Outcome:
        """Solve with the pairwise groups over buffer positions off, switching on those the
        solution violates, until it violates none.

        Exact: the model solved is a relaxation of the full one, so its optimum, once feasible
        for every group, is the full model's optimum; and if a relaxation is infeasible, so is
        the full model. Most pairs never bind (the table is large), so the models solved stay
        small: this is what makes grounding a long skeleton fast.

        A group that a solution of this skeleton violated once, in any of its programs
        (``needed``), starts on in the next ones: any set of groups switched on is a
        relaxation, and the guesses and the proof of one skeleton bind the same pairs, so
        each would otherwise repeat the rounds that found them (circle OP-5 seeds 0-4 and
        10000-10004: the same optima, median CPU 8.4 s -> 4.8 s; design notes).
        """
        if self.options.lazy:
            for group in gm.lazy:
                if group not in self.needed:
                    gm.groups[group].deactivate()
        while True:
            # each round from the start: it satisfies every group, the round's solution not
            outcome = self.solve_once(gm, deadline, nodes, kind, start=gm.start is not None)
            if outcome.status not in ("optimal", "feasible"):
                return outcome
            violated = gm.violated()
            if not violated:
                return outcome
            for group in violated:
                gm.groups[group].activate()
                self.needed.add(group)

    def _grounding(
        self, skeleton, gm: GroundingModel, objective, optimal, bound: float | None = None
    ) -> GroundingResult:
        """The solution in ``gm`` as a grounding, replayed under the validator's rules; its
        objective is the whole path's. ``bound``, a lower bound on the program's optimum, is
        reported on the same scale: plus the moves the program leaves out (constants)."""
        import pyomo.environ as pyo

        from tamp_grounder_opt.formulation.model import path_cost

        world = World.initial(self.problem)
        steps = []
        for sk in skeleton.steps:
            hand = gm.hand_pose(sk.step)
            obj = sk.role.object
            pose = world.poses[obj] if sk.role.kind == "grasp" else world.released_pose(obj, hand)
            step = GroundedStep(
                sk.step, sk.action.name, obj, sk.role.kind, sk.role.location, hand, pose
            )
            bad = check_world_step(self.problem, world, step)
            if bad:
                return GroundingResult(
                    GroundingStatus.ERROR,
                    reason=f"the solver's grounding breaks a rule (numerics?): {bad[0]}",
                )
            world = world.apply(step)
            steps.append(step)
        # the reported objective is the whole path's, the constant moves included
        cost = path_cost([s.hand_pose for s in steps], self.options.objective)
        if bound is not None:
            constant = cost - pyo.value(gm.model.objective)
            bound = min(math.floor((bound + constant) * 1e9) / 1e9, round(cost, 9))
        return GroundingResult(
            GroundingStatus.GROUNDED,
            Grounding(tuple(steps), objective=round(cost, 9), optimal=optimal, bound=bound),
        )

    def _explain(
        self,
        gm: GroundingModel,
        deadline: float,
        groups: list[Group],
        lone: LonePoints | None = None,
    ) -> GroundingResult:
        """An IIS among ``groups``, which are infeasible together: the reason the skeleton
        cannot be grounded. With ``lone`` (the buffers as lone discs), plane geometry
        answers a subset's feasibility where it can (:meth:`points.LonePoints.feasible`),
        exactly and in milliseconds, the solver the rest; and the search runs within the
        first of the independent parts (:meth:`points.LonePoints.parts`) that is
        infeasible alone, fewest groups first."""
        from tamp_grounder_opt.search.iis import SEARCHES, IisTimeout, deletion_filter

        if self.options.iis == "none":
            return GroundingResult(GroundingStatus.INFEASIBLE, reason="proven infeasible")
        started = time.monotonic()
        gm.model.objective.deactivate()

        def feasible(active, geometry: bool = True) -> bool:
            answer = lone.feasible(active, deadline) if lone is not None and geometry else None
            if answer is not None:
                return answer
            on = set(active)
            for g, block in gm.groups.items():
                block.activate() if g in on else block.deactivate()
            outcome = self.solve_once(gm, deadline, kind="iis")
            if outcome.status in ("timeout", "error"):
                raise IisTimeout(outcome.reason)
            return outcome.status != "infeasible"

        try:
            parts = lone.parts(groups) if lone is not None else None
            if parts is not None and len(parts) > 1:
                groups = next((p for p in parts if not feasible(p)), groups)
            if lone is not None:
                groups = _couplings_last(groups, lone, self.options.iis)
            if self.options.iis == "scip":
                # SCIP finds an irreducible set of rows; the groups owning them are infeasible
                # together, and a deletion filter over those few makes them irreducible
                if feasible(groups, geometry=False):  # generateIIS reads this solve
                    raise IisTimeout("the groups given are feasible together")
                groups = scip_iis_groups(gm, gm.solver)
                iis = deletion_filter(groups, feasible)
            else:
                iis = SEARCHES[self.options.iis](groups, feasible)
        except IisTimeout as err:
            spent = time.monotonic() - started
            return GroundingResult(
                GroundingStatus.INFEASIBLE,
                reason=f"proven infeasible; IIS search stopped: {err}",
                iis_s=spent,
            )
        spent = time.monotonic() - started
        return self._infeasible(iis, spent, "; ".join(_describe(g) for g in iis))

    @staticmethod
    def _infeasible(groups: list[Group], iis_s: float, why: str) -> GroundingResult:
        return GroundingResult(
            GroundingStatus.INFEASIBLE,
            conflicts=tuple(g.conflict() for g in groups),
            reason=f"proven infeasible: {why}",
            iis_s=iis_s,
        )


def scip_iis_groups(gm: GroundingModel, solver) -> list[Group]:
    """The groups whose constraints SCIP's ``generateIIS`` puts in its IIS."""
    from tamp_grounder_opt.backends import scip_iis

    owner = {id(block): group for group, block in gm.groups.items()}
    found = []
    for con in scip_iis(solver):
        group = owner.get(id(con.parent_block()))
        if group is not None and group not in found:
            found.append(group)
    return found


def _solved(
    kind: str,
    solver: str,
    gm: GroundingModel,
    outcome: Outcome,
    seconds: float,
    nodes: int | None,
    start: bool,
) -> str:
    """One line on a program solved: what it asked, of which solver, and the answer."""
    import pyomo.environ as pyo

    from tamp_grounder_opt.tools.export import program_size

    model = gm.model
    variables, rows, _ = program_size(model)
    asked = [f"{variables} variables, {rows} rows"]
    budget = model.component("budget")
    if budget is not None and budget.active:
        asked.append(f"cost <= {pyo.value(budget.upper):.6g}")
    if nodes is not None:
        asked.append(f"{nodes} nodes")
    if start:
        asked.append("from a start")
    answer = outcome.status
    if outcome.objective is not None:
        answer += f" {outcome.objective:.6g}"
    if outcome.reason:
        answer += f" ({outcome.reason})"
    return f"{kind} program, {solver} ({', '.join(asked)}): {answer} in {seconds:.2f} s"


def _describe(g: Group) -> str:
    against = f" vs {g.other}" if g.other else ""
    part = f" ({g.part})" if g.part else ""
    return f"step {g.step} {g.action}: {g.rule}{part}{against}"


class AabbMipGrounder(_OptimizationGrounder):
    """Axis-aligned boxes (Eq. 2): a MIP; circles are covered by their bounding boxes."""

    name = "aabb-mip"
    shape = "aabb"


class CircleMiqcpGrounder(_OptimizationGrounder):
    """Circles (Eq. 3-4): a non-convex MIQCP; boxes are covered by their circumscribed circles."""

    name = "circle-miqcp"
    shape = "circle"


def _couplings_last(groups: list[Group], lone: LonePoints, search: str) -> list[Group]:
    """``groups`` ordered so that the IIS search keeps two buffers' coupling only when no
    buffer fails alone: one buffer's feasibility is plane geometry (milliseconds; a coupling
    needs SCIP), and its IIS becomes a stay, a proof. QuickXplain keeps the groups first in
    its order where it can; the deletion filter drops them first."""
    coupled = {c.group for c in lone.couplings}
    alone = [g for g in groups if g not in coupled]
    pairs = [g for g in groups if g in coupled]
    return pairs + alone if search == "deletion" else alone + pairs


def _start_at(gm: GroundingModel, start: Grounding) -> bool:
    """Ready ``gm`` for a solve from ``start``: each turn the model has takes the start's
    (θ = b·π/2, b in {0, 1}), and every other continuous variable loses its value (a
    relaxation's, from an earlier solve), so that no stale value spoils the start; the
    positions and the moves' costs are set by :func:`_centres_at`. False (and nothing set) if
    ``start`` is not of this skeleton."""
    import pyomo.environ as pyo

    if sorted(s.step for s in start.steps) != sorted(gm.hand):
        return False
    for var in gm.model.component_data_objects(pyo.Var, descend_into=True):
        if not var.is_integer() and not var.fixed:
            var.set_value(None, skip_validation=True)
    for step in start.steps:
        b = gm.hand[step.step][2]
        turn = round(step.hand_pose[2] / (math.pi / 2)) % 4
        if not isinstance(b, int) and not b.fixed and turn in (0, 1):
            b.set_value(turn, skip_validation=True)
    return True


def _centres_at(gm: GroundingModel, lone: LonePoints, centres: list[tuple[float, float]]) -> float:
    """Set the buffers' centres and the moves' costs to ``centres``; their whole cost."""
    lone.write(gm, centres)
    _costs_at(gm)
    return lone.cost({p.step: c for p, c in zip(lone.programs, centres, strict=True)})


def _costs_at(gm: GroundingModel) -> None:
    """Each move's cost variables at the values the hand's positions give them: the squared
    move's epigraph ``t``, or the L1 move's two parts ``u`` (:meth:`ModelBuilder._objective`)."""
    m = gm.model
    for i, move in enumerate(gm.moves):
        (x0, y0, _), (x1, y1) = gm.hand_pose(move.step - 1), gm.hand_pose(move.step)[:2]
        dx, dy = x1 - x0, y1 - y0
        if hasattr(m, "t"):
            m.t[i].set_value(dx * dx + dy * dy, skip_validation=True)
        else:
            m.u[i, 0].set_value(abs(dx), skip_validation=True)
            m.u[i, 1].set_value(abs(dy), skip_validation=True)
