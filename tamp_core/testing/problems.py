"""Problems for tests: every shipped family, generated and cached, and small hand-made scenes.

Generated problems are fully determined by family, size, seed and shape, so a test can name
them as a user names them on the command line (``tamp generate op --size 4 --seed 7``).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Protocol

from tamp_core.model import Problem
from tamp_core.roles import Family

FAMILIES: tuple[tuple[str, int | None, str], ...] = (
    ("op", 3, "box"),
    ("op", 3, "circle"),
    ("chess", None, "circle"),
    ("tower", None, "box"),
)
"""One small instance of every shipped family and shape: (family, size, shape)."""


@lru_cache(maxsize=64)
def problem(
    family: str, size: int | None = None, seed: int = 0, shape: str | None = None
) -> Problem:
    """``tamp generate FAMILY [--size N] --seed S [--shape SHAPE]``, from the installed family
    (so a third-party family works too); cached, so treat it as read-only."""
    from tamp_core.plugins import load_registry

    cls = load_registry().get("family", family, "tamp_core.testing.problem", "family")
    generator: Family = cls()
    return generator.generate(size, seed, shape or generator.shapes[0])


class ProblemFactory(Protocol):
    """What the ``tamp_problem`` fixture gives: :func:`problem`, for annotating a test
    (``def test_it(tamp_problem: ProblemFactory) -> None``)."""

    def __call__(
        self, family: str, size: int | None = None, seed: int = 0, shape: str | None = None
    ) -> Problem: ...


def op_problem(size: int, seed: int) -> Problem:
    """``tamp generate op --size SIZE --seed SEED``, a new one on every call."""
    from tamp_core.families.op import OpFamily

    return OpFamily().generate(size, seed)


def with_goals(problem: Problem, names: list[str]) -> Problem:
    """The same scene with goals for ``names``, each at the object's own start pose."""
    goals = [{"object": n, "pose": list(problem.start_pose(n))} for n in names]
    data = problem.model_dump(mode="json")
    data["goals"] = goals
    return Problem.model_validate(data)


def target_and_blocker(blocker_size: list[float], blocker_xy: list[float]) -> Problem:
    """The OP hand and table with a 30 mm target at (0.45, 0), one box beside it, and the
    target's goal at (0.3, 0.2): the smallest scene in which a grasp can be obstructed."""
    data = op_problem(3, 0).model_dump(mode="json")
    box = {"type": "box"}
    data["objects"] = [
        {"name": "target", "shape": {**box, "size": [0.03, 0.03, 0.03]}, "start": [0.45, 0.0, 0.0]},
        {"name": "b1", "shape": {**box, "size": blocker_size}, "start": [*blocker_xy, 0.0]},
    ]
    data["goals"] = [{"object": "target", "pose": [0.3, 0.2, 0.0]}]
    return Problem.model_validate(data)
