"""Top-down pictures of stacks: each stack labelled once, top first; the tower goal captioned."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from tamp_core.families.tower import TowerFamily, certificate  # noqa: E402
from tamp_core.plan import solved_plan  # noqa: E402
from tamp_core.viz import storyboard_figure, storyboard_frames  # noqa: E402
from tamp_core.viz.topdown import problem_figure  # noqa: E402


@pytest.fixture(scope="module")
def tower():
    p = TowerFamily().generate(None, 3)
    return p, solved_plan(p.name, "certificate", certificate(p, 3))


def _texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_the_problem_labels_each_stack_once(tower):
    p, _ = tower
    fig = problem_figure(p)
    try:
        texts = _texts(fig.axes[0])
        assert "t3/t2" in texts and "o5/o4" in texts
        assert "t2" not in texts and "t3" not in texts  # hidden under, or part of, a stack label
        assert "tower: t1 < t2 < t3" in texts
    finally:
        plt.close(fig)


def test_the_storyboard_shows_the_tower_built(tower):
    p, plan = tower
    frames = storyboard_frames(p, plan)
    assert frames[-1].world.support == {"t2": "t1", "t3": "t2", "o5": "o4"}
    fig = storyboard_figure(p, plan)
    try:
        last = fig.axes[len(frames) - 1]
        assert "t3/t2/t1" in _texts(last)
    finally:
        plt.close(fig)
