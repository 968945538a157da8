"""The roles of the TAMP loop (paper Fig. 3b), and problem families, as interfaces plugins implement.

Each role is constructed once per solve with the problem, its grounded task and the options
the pipeline gives (validated against the class's ``Options`` model), and then called by the
loop. A component names its options model once, as the role's type argument
(``class MyGrounder(Grounder[MyOptions])``): that sets ``Options`` and gives ``self.options``
that type for type checkers, so ``self.options.spacing`` checks under ``mypy --strict``. Every call gets the absolute ``deadline`` (``time.monotonic()`` seconds) and must return
by it: a timeout is a result, not an exception that escapes.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Generic, TypeVar, get_args, get_origin

from pydantic import BaseModel, ConfigDict

from tamp_core.constraints import Constraint, Feedback
from tamp_core.domains import GroundedTask
from tamp_core.grounding import GroundedStep, Grounding, GroundingResult, World
from tamp_core.model import Problem
from tamp_core.plan import Plan
from tamp_core.skeleton import Skeleton


class NoOptions(BaseModel):
    """Options model of a component that takes none: any key is an error."""

    model_config = ConfigDict(extra="forbid")


class OptionError(ValueError):
    """Raised by a component's constructor for options it cannot run with: names the option."""

    def __init__(self, option: str, message: str) -> None:
        super().__init__(message)
        self.option = option


class PlanningTimeout(Exception):
    """Raised inside a role when its deadline passes; the loop reports status ``timeout``."""


OptionsT = TypeVar("OptionsT", bound=BaseModel)
"""A component's options model: the type argument of its role (``Grounder[GridOptions]``)."""


class Component(ABC, Generic[OptionsT]):
    """What every role shares: a name, an options schema, construction from a problem.

    Generic in its options model so that ``self.options`` has the component's own type: a
    subclass of ``Grounder[GridOptions]`` gets ``Options = GridOptions`` without writing it,
    and one that sets ``Options`` too must set that model or a subclass of it (a mismatch is a
    ``TypeError`` where the class is defined, which the registry reports as a broken plugin).
    A component that subclasses the bare role and sets ``Options`` (plugin API 1.0) works as
    before; type checkers then see ``self.options`` as ``Any``.
    """

    name: ClassVar[str]
    Options: ClassVar[type[BaseModel]] = NoOptions
    """The options model the pipeline's ``options`` are validated against (strictly, as JSON)."""
    options: OptionsT
    """The validated options of this solve: an instance of :attr:`Options`."""

    def __init__(self, problem: Problem, task: GroundedTask, options: OptionsT, seed: int) -> None:
        self.problem, self.task, self.options, self.seed = problem, task, options, seed

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        declared = _options_argument(cls)
        if declared is None:
            return
        own = cls.__dict__.get("Options")
        if own is None:
            cls.Options = declared
        elif not (isinstance(own, type) and issubclass(own, declared)):
            raise TypeError(
                f"{cls.__qualname__}.Options is {getattr(own, '__qualname__', own)!r}, but the "
                f"class is declared with options {declared.__qualname__!r}: set one of them"
            )


def _options_argument(cls: type) -> type[BaseModel] | None:
    """The options model ``cls`` names as its role's type argument (``Grounder[X]`` gives X),
    or None when it names none: a bare role, or a type variable of a generic intermediate."""
    for base in cls.__dict__.get("__orig_bases__", ()):
        origin = get_origin(base)
        if isinstance(origin, type) and issubclass(origin, Component):
            (argument,) = get_args(base)
            if isinstance(argument, type) and issubclass(argument, BaseModel):
                return argument
    return None


class TaskPlanner(Component[OptionsT]):
    """Proposes plan skeletons, shortest first, and honours constraints at every step."""

    complete: ClassVar[bool] = False
    """Declared by a planner whose end of skeletons (``next_skeleton`` returning None) is a
    proof that none is left up to its max horizon under the constraints it was given. Only
    then can a plan be ``infeasibility_proven`` (docs/concepts.md)."""

    stays: ClassVar[bool] = False
    """Declared by a planner that enforces :class:`~tamp_core.constraints.StayConstraint`;
    the loop gives any other planner each stay's per-step ``instead``."""

    @abstractmethod
    def next_skeleton(self, deadline: float) -> Skeleton | None:
        """The next skeleton not yet rejected, or None when none exists up to the max horizon."""

    @abstractmethod
    def add_constraints(self, constraints: Sequence[Feedback]) -> None:
        """Constraints that hold at every step of every later skeleton (stay constraints
        only for a planner that declares :attr:`stays`)."""

    @abstractmethod
    def reject(self, skeleton: Skeleton) -> None:
        """Never propose exactly this skeleton again."""

    @property
    def horizon(self) -> int:
        """The horizon currently searched (for progress reports)."""
        return 0


StepCheck = Callable[[World, GroundedStep], "StepFailure | None"]
"""A fast check of one grasp or release in a world, as the motion backend sees it."""


@dataclass(frozen=True)
class StepFailure:
    step: int
    reason: str
    objects: tuple[str, ...] = ()


class Grounder(Component[OptionsT]):
    """Chooses grasp orientations and placements for every step of a skeleton."""

    proves_infeasibility: ClassVar[bool] = False
    """Declared by a grounder whose ``infeasible`` is a proof that the skeleton has no
    grounding (an exact solver's). Constraints learnt from an undeclared grounder's
    ``infeasible`` prune the search but prove nothing, so that a grounder that is wrong cannot
    make a solvable problem ``infeasibility_proven``."""

    @abstractmethod
    def ground(self, skeleton: Skeleton, check: StepCheck, deadline: float) -> GroundingResult:
        """Ground ``skeleton``. Samplers may test each choice with ``check``; optimisers prove."""

    def ground_from(
        self, skeleton: Skeleton, start: Grounding, check: StepCheck, deadline: float
    ) -> GroundingResult:
        """Ground ``skeleton`` knowing ``start``, a grounding of it that the core found (the
        greedy rearrangement's own poses, for the loop's incumbent: docs, concepts,
        Incumbents). An optimiser may search from it, so that it returns a grounding at least
        as good where it would otherwise run out of time with none; ``start`` is the core's
        guess, not checked, and proves nothing. By default it is ignored."""
        return self.ground(skeleton, check, deadline)


@dataclass(frozen=True)
class MotionResult:
    ok: bool
    failed_step: int | None = None
    reason: str = ""
    objects: tuple[str, ...] = ()
    trajectories: tuple[object, ...] | None = None
    timed_out: bool = False


@dataclass(frozen=True)
class ExecutionReport:
    """The outcome of executing a plan in a backend's physics (``tamp solve --execute``)."""

    ok: bool
    summary: str
    details: tuple[str, ...] = ()
    """One line per object: its final pose error and the verdict."""


class RenderUnavailable(Exception):
    """A backend can render but not here (no Vulkan device); the message says how to enable it."""


LinkPose = tuple[float, float, float, float, float, float, float]
"""A link's pose: position ``x, y, z`` (metres, z above the table top) and the quaternion
``qw, qx, qy, qz``."""


@dataclass(frozen=True)
class ArmMotion:
    """The arm along a plan's trajectories, as link poses: what the HTML viewer draws.

    A plan records joint values only; turning them into link poses needs the robot model, which
    only the motion backend has (:meth:`MotionBackend.arm_motion`). ``frames[k]`` holds the
    link poses along action ``k``'s trajectory (one tuple per link, in the order of ``links``);
    the held object and the hand follow the link ``tcp``, the fingertips' frame (z up the arm,
    x the fingers' closing direction, as the hand's own frame).
    """

    robot: str
    links: tuple[str, ...]
    parents: tuple[int | None, ...]
    """Each link's parent, an index into ``links`` (None at the root)."""
    tcp: int
    flange_height: float
    """The hand's length, fingertips to flange: its primitives rise from ``bottom`` to here."""
    frames: tuple[tuple[tuple[LinkPose, ...], ...], ...]


class MotionBackend(Component[OptionsT]):
    """Checks and plans the motions of a grounded skeleton."""

    @classmethod
    def render(
        cls, problem: Problem, options: OptionsT, plan: Plan | None, output: Path, animate: bool
    ) -> Path | None:
        """Draw the scene in 3D to ``output``; None when this backend has no renderer.

        ``animate=False``: start and goal side by side (goal after ``plan`` if given, else the
        problem's goals), a PNG; ``animate=True``: an animation of ``plan``'s trajectories.
        Raises :class:`RenderUnavailable` when rendering is possible in principle but not on
        this machine. A class method, like :meth:`execute`, so the renderer stays in the plugin.
        """
        return None

    @classmethod
    def execute(cls, problem: Problem, options: OptionsT, plan: Plan) -> ExecutionReport | None:
        """Replay ``plan``'s trajectories in this backend's physics; None when it has none.

        A class method so that ``tamp validate --physics`` can run it on a plan file without
        building the rest of a pipeline; the simulator stays inside the plugin.
        """
        return None

    @classmethod
    def arm_motion(cls, problem: Problem, options: OptionsT, plan: Plan) -> ArmMotion | None:
        """The arm's link poses along ``plan``'s trajectories; None when this backend has no
        arm (or the plan no trajectories). A class method, like :meth:`render`, so that
        ``tamp show --html`` can draw a plan file's arm with the robot model kept in the plugin.
        """
        return None

    @abstractmethod
    def check_step(self, world: World, step: GroundedStep) -> StepFailure | None:
        """Can the hand perform this one grasp or release in ``world``?"""

    @abstractmethod
    def refine(self, skeleton: Skeleton, grounding: Grounding, deadline: float) -> MotionResult:
        """Plan (or check) the motions of every step; report the first step that fails."""


class FeedbackPolicy(ABC):
    """Turns a failed grounding or motion into constraints for the task planner."""

    name: ClassVar[str]

    def __init__(self, task: GroundedTask) -> None:
        self.task = task

    @abstractmethod
    def after_grounding(self, skeleton: Skeleton, result: GroundingResult) -> Sequence[Feedback]:
        """Constraints learnt from a grounding that is not ``grounded``."""

    @abstractmethod
    def after_motion(self, skeleton: Skeleton, result: MotionResult) -> Sequence[Constraint]:
        """Constraints learnt from a motion failure."""


class Family(ABC):
    """A generator of problems, fully determined by its size and seed."""

    name: ClassVar[str]
    sizes: ClassVar[range | None] = None
    """The sizes it accepts, or None when it has no size parameter."""
    default_size: ClassVar[int | None] = None
    shapes: ClassVar[tuple[str, ...]] = ("box",)
    """Primitive models it can generate (``tamp generate --shape``); the first is the default."""
    densities: ClassVar[tuple[float, float] | None] = None
    """The densities it takes (``tamp generate --density``, inclusive), or None when it has no
    density parameter; a family with one takes ``density`` as a keyword of :meth:`generate`."""
    default_density: ClassVar[float | None] = None

    @abstractmethod
    def generate(self, size: int | None, seed: int, shape: str = "box") -> Problem:
        """A well-formed problem for ``size``, ``seed`` and ``shape``, the same on every call."""

    def makespan_bound(self, problem: Problem) -> int | None:
        """A lower bound on the makespan of every plan of ``problem``, when the family knows
        one (the benchmark reports plans against it); None by default."""
        return None


def generate_problem(
    family: Family, size: int | None, seed: int, shape: str, density: float | None = None
) -> Problem:
    """``family.generate``, with ``density`` passed only to a family that takes one (a family
    written before densities existed keeps its three-parameter ``generate``)."""
    if family.densities is None:
        return family.generate(size, seed, shape)
    return family.generate(size, seed, shape, density=density)  # type: ignore[call-arg]


ROLES: dict[str, type] = {
    "task_planner": TaskPlanner,
    "grounder": Grounder,
    "motion": MotionBackend,
    "feedback": FeedbackPolicy,
    "family": Family,
}
"""Role names as used by the registry, pipelines and ``tamp plugins``."""


def role_of(cls: type) -> str:
    for role, base in ROLES.items():
        if issubclass(cls, base):
            return role
    raise TypeError(f"{cls.__name__} implements none of the roles {', '.join(ROLES)}")
