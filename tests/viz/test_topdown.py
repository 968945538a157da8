"""The top-down pictures: written where asked, not blank, one panel per step, any hand angle."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from tamp_core.families.op import OpFamily  # noqa: E402
from tamp_core.model import Problem, problem_from_dict  # noqa: E402
from tamp_core.plan import Plan, PlanAction  # noqa: E402
from tamp_core.viz import (  # noqa: E402
    action_title,
    draw_problem,
    draw_storyboard,
    storyboard_figure,
    storyboard_frames,
    storyboard_layout,
)
from tamp_core.viz.topdown import DPI  # noqa: E402


@pytest.fixture(scope="module")
def op3() -> tuple[Problem, Plan]:
    """A real OP-3 plan from the smp2 pipeline (a couple of seconds)."""
    from tamp_core.loop import solve
    from tamp_core.pipeline import load_pipeline
    from tamp_core.plugins import load_registry

    spec, label = load_pipeline("smp2")
    for seed in range(3):
        problem = OpFamily().generate(3, seed)
        plan = solve(problem, spec, load_registry(), label, timeout_s=30)
        if plan.status == "solved":
            return problem, plan
    pytest.skip("smp2 solved no OP-3 instance (the planner, not the drawing, is at fault)")


def _read_png(path: Path) -> np.ndarray:
    assert path.is_file() and path.stat().st_size > 0
    return mpimg.imread(path)


def _assert_not_blank(image: np.ndarray) -> None:
    rgb = image[..., :3].reshape(-1, 3)
    assert rgb.std(axis=0).max() > 0.05
    packed = (rgb * 255).astype(np.uint32) @ np.array([1 << 16, 1 << 8, 1], dtype=np.uint32)
    assert len(np.unique(packed)) > 50


def _titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes if ax.get_title()]


def _action(step: int, name: str, obj: str, kind: str, hand: tuple, pose: tuple) -> PlanAction:
    location = "start" if kind == "grasp" else "buffer"
    return PlanAction(
        step=step,
        name=name,
        object=obj,
        kind=kind,
        location=location,
        hand_pose=hand,
        object_pose=pose,
    )


def test_draw_problem_writes_a_picture(tmp_path: Path) -> None:
    path = tmp_path / "missing" / "dir" / "problem.png"
    draw_problem(OpFamily().generate(4, 7), path)
    image = _read_png(path)
    height, width = image.shape[:2]
    assert 400 <= width <= 2000 and 400 <= height <= 2000
    _assert_not_blank(image)
    assert not plt.get_fignums(), "figures must be closed after saving"


@pytest.mark.parametrize(
    ("n_actions", "layout"),
    [
        (0, (1, 2, 2)),
        (1, (1, 3, 3)),
        (2, (1, 4, 4)),
        (6, (2, 4, 8)),
        (7, (3, 4, 9)),
        (24, (7, 4, 26)),
    ],
)
def test_storyboard_layout(n_actions: int, layout: tuple[int, int, int]) -> None:
    assert storyboard_layout(n_actions) == layout


def test_action_title() -> None:
    hand = (0.4, 0.1, math.pi / 2)
    assert action_title(_action(3, "pick(b2)", "b2", "grasp", hand, hand)) == "3: pick(b2) θ=90°"
    flat = (0.4, 0.1, -1e-12)
    assert action_title(_action(0, "pick(a)", "a", "grasp", flat, flat)) == "0: pick(a) θ=0°"


def test_storyboard_of_an_op3_plan(op3: tuple[Problem, Plan], tmp_path: Path) -> None:
    problem, plan = op3
    fig = storyboard_figure(problem, plan)
    try:
        titles = _titles(fig)
        size = fig.get_size_inches()
    finally:
        plt.close(fig)
    _, _, n_panels = storyboard_layout(len(plan.actions))
    assert len(titles) == n_panels
    assert titles[0] == "start" and titles[-1] == "goal reached"
    assert titles[1:-1] == [action_title(a) for a in plan.actions]

    path = tmp_path / "storyboard.png"
    draw_storyboard(problem, plan, path)
    image = _read_png(path)
    # matplotlib may truncate instead of rounding the pixel size
    assert abs(image.shape[0] - size[1] * DPI) <= 1 and abs(image.shape[1] - size[0] * DPI) <= 1
    _assert_not_blank(image)


def test_a_panel_shows_the_world_after_its_action(op3: tuple[Problem, Plan]) -> None:
    problem, plan = op3
    frames = storyboard_frames(problem, plan)
    assert frames[0].world.poses == {o.name: tuple(o.start) for o in problem.objects}
    for action, frame in zip(plan.actions, frames[1:-1], strict=True):
        assert frame.action is action
        assert frame.world.poses[action.object] == action.object_pose
    goal = problem.goals[0]
    assert frames[-1].world.poses[goal.object] == pytest.approx(goal.pose)


def test_a_long_plan_grows_the_figure_not_shrinks_it(op3: tuple[Problem, Plan]) -> None:
    problem, plan = op3
    long = plan.model_copy(
        update={
            "actions": [a.model_copy(update={"step": i}) for i, a in enumerate(plan.actions * 4)]
        }
    )
    short_fig, long_fig = storyboard_figure(problem, plan), storyboard_figure(problem, long)
    try:
        short_size, long_size = short_fig.get_size_inches(), long_fig.get_size_inches()
        short_panel = short_fig.axes[0].get_position().transformed(short_fig.transFigure)
        long_panel = long_fig.axes[0].get_position().transformed(long_fig.transFigure)
    finally:
        plt.close(short_fig)
        plt.close(long_fig)
    short_rows = storyboard_layout(len(plan.actions))[0]
    long_rows = storyboard_layout(len(long.actions))[0]
    assert long_size[1] / short_size[1] > 0.8 * long_rows / short_rows
    assert long_size[0] == pytest.approx(short_size[0])
    assert long_panel.width == pytest.approx(short_panel.width, rel=0.2)


def _round_things() -> Problem:
    """A cylinder and a compound object: shapes the OP family never makes."""
    return problem_from_dict(
        {
            "name": "round-things",
            "domain": "op",
            "table": {"center": [0.45, 0.0], "size": [0.6, 0.6]},
            "robot": {"base": [0.0, 0.0, 0.0]},
            "hand": {
                "grasp_depth": 0.02,
                "primitives": [
                    {"name": "finger", "type": "circle", "center": [-0.05, 0.0], "radius": 0.01},
                    {"name": "finger", "type": "circle", "center": [0.05, 0.0], "radius": 0.01},
                    {"name": "palm", "type": "box", "size": [0.14, 0.06], "bottom": 0.05},
                ],
            },
            "objects": [
                {
                    "name": "can",
                    "shape": {"type": "cylinder", "radius": 0.03, "height": 0.1},
                    "start": [0.4, 0.1, 0.0],
                },
                {
                    "name": "tee",
                    "shape": {
                        "type": "compound",
                        "parts": [
                            {"type": "box", "size": [0.08, 0.02], "height": 0.05},
                            {
                                "type": "box",
                                "center": [0.0, -0.03],
                                "size": [0.02, 0.04],
                                "height": 0.03,
                            },
                        ],
                    },
                    "start": [0.55, -0.1, 0.0],
                },
            ],
            "goals": [{"object": "can", "pose": [0.3, -0.15, 0.0]}],
        }
    )


def test_other_shapes_and_an_oblique_hand(tmp_path: Path) -> None:
    problem = _round_things()
    oblique = math.radians(30)
    plan = Plan(
        problem=problem.name,
        pipeline="handmade",
        status="solved",
        actions=[
            _action(0, "pick(can)", "can", "grasp", (0.4, 0.1, oblique), (0.4, 0.1, 0.0)),
            _action(1, "place(can)", "can", "release", (0.3, -0.15, oblique), (0.3, -0.15, 0.0)),
        ],
    )
    draw_problem(problem, tmp_path / "problem.png")
    draw_storyboard(problem, plan, tmp_path / "storyboard.png")
    _assert_not_blank(_read_png(tmp_path / "problem.png"))
    _assert_not_blank(_read_png(tmp_path / "storyboard.png"))
    fig = storyboard_figure(problem, plan)
    try:
        assert _titles(fig)[1] == "0: pick(can) θ=30°"
    finally:
        plt.close(fig)


@pytest.mark.parametrize(
    ("suffix", "magic"),
    [(".png", b"\x89PNG"), (".JPG", b"\xff\xd8\xff"), (".svg", b"<?xml"), (".pdf", b"%PDF")],
)
def test_a_picture_is_written_whole_in_the_format_of_its_suffix(
    tmp_path: Path, suffix: str, magic: bytes
) -> None:
    """The picture is drawn into a temporary file and renamed onto the path (issue 24), so
    the format comes from the path's suffix, not the temporary's; none is left behind, and a
    symlink at the path is refused with its target untouched."""
    from tamp_core.errors import InputError

    path = tmp_path / f"problem{suffix}"
    draw_problem(OpFamily().generate(3, 0), path)
    assert path.read_bytes().startswith(magic)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]
    link = tmp_path / f"link{suffix}"
    link.symlink_to(path)
    before = path.read_bytes()
    with pytest.raises(InputError, match="symlink"):
        draw_problem(OpFamily().generate(3, 1), link)
    assert path.read_bytes() == before


def test_a_storyboard_of_30_actions_may_be_drawn_and_of_31_not(op3: tuple[Problem, Plan]) -> None:
    """The limit of docs/reliability.md from both sides (``tamp show`` asks ``undrawable``
    before it draws; a 60-panel storyboard took 13.7 s of CPU)."""
    from tamp_core.viz.topdown import MAX_STORYBOARD_ACTIONS, undrawable

    problem, plan = op3
    assert MAX_STORYBOARD_ACTIONS == 30

    def of(n: int) -> Plan:
        actions = (plan.actions * n)[:n]
        return plan.model_copy(
            update={"actions": [a.model_copy(update={"step": i}) for i, a in enumerate(actions)]}
        )

    assert undrawable(problem, of(30)) is None
    assert undrawable(problem, of(31)) == ("actions", "31 actions: a storyboard draws at most 30")
