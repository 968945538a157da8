"""tamp-core: task and motion planning in clutter.

The public API is what ``__all__`` lists (docs/plugins.md, "Stability", says what may change
when): load a problem and a pipeline, solve, validate, and the role base classes and result
types a plugin is written against::

    from tamp_core import load_problem, solve, validate

    problem = load_problem("problem.yaml")
    plan = solve(problem, "opt-iis")
    assert plan.status == "solved" and validate(problem, plan) == []

Names are imported on first use, so ``import tamp_core`` stays cheap (the ``tamp`` command and
every pytest run in a venv with the testing kit import it).
"""

from __future__ import annotations

import sys
from importlib import import_module
from types import ModuleType
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_WHERE = {
    # solving and checking
    "load_problem": "tamp_core.model.problem",
    "save_problem": "tamp_core.model.problem",
    "load_pipeline": "tamp_core.pipeline",
    "solve": "tamp_core.loop",
    "validate": "tamp_core.validate",
    "load_plan": "tamp_core.plan",
    "save_plan": "tamp_core.plan",
    "Problem": "tamp_core.model.problem",
    "Pose": "tamp_core.model.geometry",
    "PipelineSpec": "tamp_core.pipeline",
    "Plan": "tamp_core.plan",
    "PlanAction": "tamp_core.plan",
    "Stats": "tamp_core.plan",
    "Violation": "tamp_core.rules",
    "InputError": "tamp_core.errors",
    # the roles a plugin implements
    "Component": "tamp_core.roles",
    "TaskPlanner": "tamp_core.roles",
    "Grounder": "tamp_core.roles",
    "MotionBackend": "tamp_core.roles",
    "FeedbackPolicy": "tamp_core.roles",
    "Family": "tamp_core.roles",
    "NoOptions": "tamp_core.roles",
    "OptionError": "tamp_core.roles",
    "PlanningTimeout": "tamp_core.roles",
    "RenderUnavailable": "tamp_core.roles",
    # what the roles receive and return
    "GroundedTask": "tamp_core.domains",
    "GroundAction": "tamp_core.domains",
    "ActionRole": "tamp_core.domains",
    "Skeleton": "tamp_core.skeleton",
    "SkeletonStep": "tamp_core.skeleton",
    "GroundedStep": "tamp_core.grounding",
    "Grounding": "tamp_core.grounding",
    "GroundingResult": "tamp_core.grounding",
    "GroundingStatus": "tamp_core.grounding",
    "Conflict": "tamp_core.grounding",
    "World": "tamp_core.grounding",
    "same_place": "tamp_core.grounding",
    "support_in": "tamp_core.grounding",
    "StepCheck": "tamp_core.roles",
    "StepFailure": "tamp_core.roles",
    "MotionResult": "tamp_core.roles",
    "ExecutionReport": "tamp_core.roles",
    "Constraint": "tamp_core.constraints",
    "Stay": "tamp_core.constraints",
    "StayConstraint": "tamp_core.constraints",
    "check_world_step": "tamp_core.rules",
    "outside_goal_region": "tamp_core.rules",
    # plugins
    "hookimpl": "tamp_core.hookspecs",
    "PLUGIN_API_VERSION": "tamp_core.hookspecs",
    "Registry": "tamp_core.plugins",
    "load_registry": "tamp_core.plugins",
    "ComponentFailure": "tamp_core.contracts",
    "ContractError": "tamp_core.contracts",
}

__all__ = ["__version__", *_WHERE]

# What type checkers and editors see (`X as X`: an explicit re-export, which `mypy --strict`
# and pyright need, since they cannot read `__all__` built from _WHERE); at run time,
# __getattr__ below.
if TYPE_CHECKING:
    from tamp_core.constraints import Constraint as Constraint
    from tamp_core.constraints import Stay as Stay
    from tamp_core.constraints import StayConstraint as StayConstraint
    from tamp_core.contracts import ComponentFailure as ComponentFailure
    from tamp_core.contracts import ContractError as ContractError
    from tamp_core.domains import ActionRole as ActionRole
    from tamp_core.domains import GroundAction as GroundAction
    from tamp_core.domains import GroundedTask as GroundedTask
    from tamp_core.errors import InputError as InputError
    from tamp_core.grounding import Conflict as Conflict
    from tamp_core.grounding import GroundedStep as GroundedStep
    from tamp_core.grounding import Grounding as Grounding
    from tamp_core.grounding import GroundingResult as GroundingResult
    from tamp_core.grounding import GroundingStatus as GroundingStatus
    from tamp_core.grounding import World as World
    from tamp_core.grounding import same_place as same_place
    from tamp_core.grounding import support_in as support_in
    from tamp_core.hookspecs import PLUGIN_API_VERSION as PLUGIN_API_VERSION
    from tamp_core.hookspecs import hookimpl as hookimpl
    from tamp_core.loop import solve as solve
    from tamp_core.model.geometry import Pose as Pose
    from tamp_core.model.problem import Problem as Problem
    from tamp_core.model.problem import load_problem as load_problem
    from tamp_core.model.problem import save_problem as save_problem
    from tamp_core.pipeline import PipelineSpec as PipelineSpec
    from tamp_core.pipeline import load_pipeline as load_pipeline
    from tamp_core.plan import Plan as Plan
    from tamp_core.plan import PlanAction as PlanAction
    from tamp_core.plan import Stats as Stats
    from tamp_core.plan import load_plan as load_plan
    from tamp_core.plan import save_plan as save_plan
    from tamp_core.plugins import Registry as Registry
    from tamp_core.plugins import load_registry as load_registry
    from tamp_core.roles import Component as Component
    from tamp_core.roles import ExecutionReport as ExecutionReport
    from tamp_core.roles import Family as Family
    from tamp_core.roles import FeedbackPolicy as FeedbackPolicy
    from tamp_core.roles import Grounder as Grounder
    from tamp_core.roles import MotionBackend as MotionBackend
    from tamp_core.roles import MotionResult as MotionResult
    from tamp_core.roles import NoOptions as NoOptions
    from tamp_core.roles import OptionError as OptionError
    from tamp_core.roles import PlanningTimeout as PlanningTimeout
    from tamp_core.roles import RenderUnavailable as RenderUnavailable
    from tamp_core.roles import StepCheck as StepCheck
    from tamp_core.roles import StepFailure as StepFailure
    from tamp_core.roles import TaskPlanner as TaskPlanner
    from tamp_core.rules import Violation as Violation
    from tamp_core.rules import check_world_step as check_world_step
    from tamp_core.rules import outside_goal_region as outside_goal_region
    from tamp_core.skeleton import Skeleton as Skeleton
    from tamp_core.skeleton import SkeletonStep as SkeletonStep
    from tamp_core.validate import validate as validate


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'tamp_core' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Package(ModuleType):
    """``tamp_core.validate`` is the function, though a submodule has that name too.

    Importing a submodule sets it as an attribute of its package, which would replace the
    function once anything imported ``tamp_core.validate`` (the module). The module is still
    ``sys.modules["tamp_core.validate"]``, and ``from tamp_core.validate import ...`` works.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _WHERE and isinstance(value, ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
