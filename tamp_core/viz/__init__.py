"""Pictures of problems and plans (top-down, matplotlib, headless)."""

from tamp_core.viz.topdown import (
    IMAGE_SUFFIXES,
    action_title,
    draw_problem,
    draw_storyboard,
    problem_figure,
    storyboard_figure,
    storyboard_frames,
    storyboard_layout,
    undrawable,
)

__all__ = [
    "IMAGE_SUFFIXES",
    "action_title",
    "draw_problem",
    "draw_storyboard",
    "problem_figure",
    "storyboard_figure",
    "storyboard_frames",
    "storyboard_layout",
    "undrawable",
]
