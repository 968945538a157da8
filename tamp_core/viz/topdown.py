"""Top-down pictures of a problem and of a plan, for ``tamp show`` and ``tamp solve --render``.

Everything the framework decides happens in the table plane (Assumption 1), so a view from
above shows all that matters: footprints, goals and where the hand goes. Height, the one
dimension such a view loses, is carried by colour, because it is what makes an object block a
grasp or not.

Figures are built by :func:`problem_figure` and :func:`storyboard_figure` (handy in notebooks
and tests) and written by :func:`draw_problem` and :func:`draw_storyboard`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless: the CLI renders on servers and in CI

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import colors, patches, patheffects  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from tamp_core.errors import shown  # noqa: E402
from tamp_core.files import replacing  # noqa: E402
from tamp_core.grounding import World  # noqa: E402
from tamp_core.model import Circle, Pose, Primitive, Problem, Rect  # noqa: E402
from tamp_core.model.geometry import quarter_turns, transform  # noqa: E402
from tamp_core.model.problem import Hand, HandPrimitive, Object  # noqa: E402
from tamp_core.plan import Plan, PlanAction  # noqa: E402

DPI = 120
MAX_STORYBOARD_ACTIONS = 30
"""A storyboard has a panel per action, and each takes about 0.25 s of CPU to lay out and draw:
30 actions (the makespan of OP-15) draw in about 8 s."""
IMAGE_SUFFIXES = tuple(f".{kind}" for kind in sorted(FigureCanvasBase.get_supported_filetypes()))
"""The file names a picture can be written to: matplotlib picks the format by the suffix."""
COLUMNS = 4
"""Storyboard panels per row."""
PANEL_IN = 3.6
"""Storyboard panel width (inches): fixed, so a long plan grows the figure, not shrinks the text."""
STORYBOARD_MARGIN_IN = (1.3, 1.4)
"""Extra storyboard width (colour bar) and height (title, legend, axis labels), in inches."""
PROBLEM_AXES_IN = 6.8
"""Width of the problem view; its height follows the scene's aspect ratio."""
PROBLEM_MARGIN_IN = (1.7, 1.5)
ASPECT_RANGE = (0.5, 1.6)
"""Height/width limits of a view, so an odd scene cannot make a panel a sliver."""

TABLE_FACE, TABLE_EDGE = "#f3eee2", "#a89f8a"
HIGHLIGHT = "#d62728"
FINGER, PALM = "#1f4e9e", "#e07b00"
FIXED_FACE, FIXED_EDGE = "#c8c8c8", "#555555"
"""Fixed obstacles (``movable: false``): grey and hatched, not coloured by height, since
whether they block is never a question of moving them."""
REGION = "#2b6cb0"
# viridis without its pale yellow end, which would vanish on the light table
CMAP = colors.ListedColormap(plt.get_cmap("viridis")(np.linspace(0.0, 0.82, 256)), "height")
HALO = [patheffects.withStroke(linewidth=2.5, foreground="white")]

_Bounds = tuple[float, float, float, float]
"""A view's ``(x0, y0, x1, y1)`` in metres."""


@dataclass(frozen=True)
class Frame:
    """One storyboard panel: a title, the world to show and the action whose hand is drawn."""

    title: str
    world: World
    action: PlanAction | None = None


# --- public API -------------------------------------------------------------------------------


def draw_problem(problem: Problem, path: Path | str) -> None:
    """Write a top-down picture of ``problem``: what must move where, and what is in the way."""
    _save(problem_figure(problem), path)


def undrawable(problem: Problem, plan: Plan, storyboard: bool = True) -> tuple[str, str] | None:
    """Why ``plan`` cannot be drawn as a storyboard of ``problem`` (the plan's field and what
    is wrong with it), or None. A storyboard draws the poses the plan records, valid or not, so
    they must be poses of the problem's objects; and one panel per action must fit a picture.
    ``storyboard=False``: only what the HTML viewer needs, the objects, since it shows any
    number of actions and boxes turned by any angle."""
    if storyboard and len(plan.actions) > MAX_STORYBOARD_ACTIONS:
        n = len(plan.actions)
        return "actions", f"{n} actions: a storyboard draws at most {MAX_STORYBOARD_ACTIONS}"
    for i, action in enumerate(plan.actions):
        obj = problem.by_name.get(action.object)
        if obj is None:
            return f"actions[{i}].object", f"no object named {shown(action.object)}"
        if storyboard and obj.has_box and quarter_turns(action.object_pose[2]) is None:
            return f"actions[{i}].object_pose", "a box can only be turned by multiples of pi/2"
    return None


def draw_storyboard(problem: Problem, plan: Plan, path: Path | str) -> None:
    """Write one panel per plan step, so a plan can be checked by eye step by step."""
    _save(storyboard_figure(problem, plan), path)


def problem_figure(problem: Problem) -> Figure:
    """The figure :func:`draw_problem` writes; the caller owns it (close it with ``plt.close``)."""
    norm, bounds = _height_norm(problem), _problem_bounds(problem)
    size = _figsize(PROBLEM_AXES_IN, bounds, 1, 1, PROBLEM_MARGIN_IN)
    fig, ax = plt.subplots(figsize=size, layout="constrained")
    _draw_table(ax, problem)
    _draw_goals(ax, problem, norm)
    _draw_objects(
        ax, problem, _start_poses(problem), norm, fontsize=10, support=problem.start_supports
    )
    _draw_goal_arrows(ax, problem)
    _draw_robot(ax, problem)
    _set_view(ax, bounds, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(problem.name, fontsize=13, fontweight="bold")
    _height_colorbar(fig, ax, norm)
    fig.legend(
        handles=_problem_legend() + _extra_legend(problem),
        loc="outside lower center",
        ncols=3,
        fontsize=9,
    )
    return fig


def storyboard_figure(problem: Problem, plan: Plan) -> Figure:
    """The figure :func:`draw_storyboard` writes; the caller owns it (close it with ``plt.close``)."""
    frames = storyboard_frames(problem, plan)
    rows, cols, _ = storyboard_layout(len(plan.actions))
    norm, bounds = _height_norm(problem), _storyboard_bounds(problem, frames)
    size = _figsize(PANEL_IN, bounds, rows, cols, STORYBOARD_MARGIN_IN)
    fig, axes = plt.subplots(rows, cols, figsize=size, layout="constrained", squeeze=False)
    for i, (ax, frame) in enumerate(zip(axes.flat, frames, strict=False)):
        _draw_frame(ax, problem, frame, norm, bounds)
        _label_outer(ax, i, len(frames), cols)
    for ax in axes.flat[len(frames) :]:
        ax.set_axis_off()
    fig.suptitle(f"{problem.name} — {plan.pipeline}", fontsize=14, fontweight="bold")
    _height_colorbar(fig, axes.flat[: len(frames)], norm, shrink=min(0.8, 2.0 / rows))
    fig.legend(
        handles=_storyboard_legend() + _extra_legend(problem),
        loc="outside lower center",
        ncols=4,
        fontsize=9,
    )
    return fig


def storyboard_layout(n_actions: int, columns: int = COLUMNS) -> tuple[int, int, int]:
    """``(rows, cols, n_panels)`` of a storyboard: a panel per action plus "start" and "goal"."""
    n_panels = n_actions + 2
    cols = min(columns, n_panels)
    return math.ceil(n_panels / cols), cols, n_panels


def storyboard_frames(problem: Problem, plan: Plan) -> list[Frame]:
    """Replay ``plan``: panel *i* shows the world *after* action *i*, with that action's hand."""
    world = World.initial(problem)
    frames = [Frame("start", world)]
    for action in plan.actions:
        world = world.apply(action.grounded())
        frames.append(Frame(action_title(action), world, action))
    last = "goal reached" if plan.status == "solved" else f"end ({plan.status})"
    frames.append(Frame(last, world))
    return frames


def action_title(action: PlanAction) -> str:
    """A panel title such as ``3: pick(b2) θ=90°`` (θ is the hand's yaw)."""
    degrees = round(math.degrees(action.hand_pose[2]))
    return f"{action.step}: {action.name} θ={degrees}°"


# --- one storyboard panel ---------------------------------------------------------------------


def _draw_frame(
    ax: Axes, problem: Problem, frame: Frame, norm: colors.Normalize, bounds: _Bounds
) -> None:
    highlight = frame.action.object if frame.action else None
    _draw_table(ax, problem)
    _draw_goals(ax, problem, norm, linewidth=1.2)
    _draw_objects(
        ax,
        problem,
        frame.world.poses,
        norm,
        fontsize=7.5,
        highlight=highlight,
        support=frame.world.support,
    )
    if frame.action is not None:
        _draw_hand(ax, problem, frame.action.hand_pose)
    _set_view(ax, bounds, fontsize=7)
    ax.set_title(frame.title, fontsize=10)


def _label_outer(ax: Axes, index: int, n_panels: int, cols: int) -> None:
    """Axis names on the left column and on the lowest panel of each column only."""
    if index % cols == 0:
        ax.set_ylabel("y [m]", fontsize=8)
    if index + cols >= n_panels:
        ax.set_xlabel("x [m]", fontsize=8)


# --- scene elements ---------------------------------------------------------------------------


def _draw_table(ax: Axes, problem: Problem) -> None:
    ax.add_patch(_patch(problem.table.region, facecolor=TABLE_FACE, edgecolor=TABLE_EDGE, lw=1.5))


def _draw_objects(
    ax: Axes,
    problem: Problem,
    poses: dict[str, Pose],
    norm: colors.Normalize,
    fontsize: float,
    highlight: str | None = None,
    support: dict[str, str] | None = None,
) -> None:
    """Footprints filled by height; the manipulated object gets a thick red edge.

    A stack is drawn bottom up, the upper objects with a dashed edge, and labelled once with
    its names top first (``t3/t2``): seen from above, only the top of a stack shows.
    """
    support = support or {}
    carried = set(support.values())
    for obj in sorted(problem.objects, key=lambda o: _depth(o.name, support)):
        pose = poses[obj.name]
        hot = obj.name == highlight
        stacked = obj.name in support
        for prim, height in obj.footprint(pose):
            edge, lw = (HIGHLIGHT, 2.8) if hot else ("#222222", 0.8)
            style = {
                "facecolor": face_colour(obj, height, norm),
                "edgecolor": edge,
                "lw": lw,
                "zorder": 3 + 0.1 * _depth(obj.name, support),
                "linestyle": "--" if stacked else "-",
            }
            if not obj.movable:
                style |= {"edgecolor": FIXED_EDGE, "hatch": "////"}
            ax.add_patch(_patch(prim, **style))
        if obj.name not in carried:  # the top of its stack (or standing alone)
            text = "/".join(_column(obj.name, support))
            bold = hot or highlight in _column(obj.name, support)
            _label(ax, pose, text, fontsize, bold=bold)


def _column(top: str, support: dict[str, str]) -> list[str]:
    """``top`` and what it stands on, down to the table."""
    names = [top]
    while names[-1] in support:
        names.append(support[names[-1]])
    return names


def _depth(name: str, support: dict[str, str]) -> int:
    """How many objects ``name`` stands on (0 on the table)."""
    return len(_column(name, support)) - 1


def _draw_goals(ax: Axes, problem: Problem, norm: colors.Normalize, linewidth: float = 1.8) -> None:
    """Goal footprints as dashed outlines in the object's colour, so start and goal pair up;
    a stack goal is its bottom's footprint, captioned with the order, bottom first."""
    for goal in problem.goals:
        if goal.region is not None:
            _draw_region(ax, goal.bottom, goal.region.rect, linewidth)
            continue
        pose = goal.pose
        assert pose is not None  # a goal has a pose or a region
        for prim, height in problem.by_name[goal.bottom].footprint(pose):
            style = {"fill": False, "edgecolor": CMAP(norm(height)), "zorder": 2}
            ax.add_patch(_patch(prim, lw=linewidth, linestyle=(0, (4, 2)), **style))
        if goal.stack is not None:
            ax.annotate(
                "tower: " + " < ".join(goal.stack),
                pose[:2],
                xytext=(0, -18),
                textcoords="offset points",
                ha="center",
                va="top",
                fontsize=8,
                color="#333333",
                path_effects=HALO,
                zorder=8,
            )


def _draw_region(ax: Axes, name: str, region: Rect, linewidth: float) -> None:
    """A region goal: the rectangle's outline, solid (a goal footprint is dashed), captioned
    with its object: any place inside it will do."""
    style = {"fill": False, "edgecolor": REGION, "zorder": 2}
    ax.add_patch(_patch(region, lw=linewidth, **style))
    ax.annotate(
        f"{name}: anywhere here",
        (region.cx, region.cy + region.d / 2),
        xytext=(0, 3),
        textcoords="offset points",
        ha="center",
        va="bottom",
        fontsize=8,
        color=REGION,
        path_effects=HALO,
        zorder=8,
    )


def _goal_point(problem: Problem, name: str) -> tuple[float, float]:
    """Where an arrow to ``name``'s goal points: its goal pose, or its region's centre."""
    region = problem.goal_region(name)
    if region is not None:
        return region.cx, region.cy
    pose = next(g.pose for g in problem.goals if name in g.members)
    assert pose is not None
    return pose[0], pose[1]


def _goal_places(problem: Problem) -> list[Primitive]:
    """What the goals cover: each pose goal's footprint (a stack's bottom's), each region."""
    out: list[Primitive] = []
    for goal in problem.goals:
        if goal.region is not None:
            out.append(goal.region.rect)
        elif goal.pose is not None:
            out += [p for p, _ in problem.by_name[goal.bottom].footprint(goal.pose)]
    return out


def _draw_goal_arrows(ax: Axes, problem: Problem) -> None:
    starts = problem.start_poses
    for name, goal_pose in ((n, _goal_point(problem, n)) for g in problem.goals for n in g.members):
        start = starts[name]
        arrow = patches.FancyArrowPatch(
            start[:2],
            goal_pose[:2],
            arrowstyle="-|>",
            mutation_scale=16,
            color="#444444",
            lw=1.4,
            shrinkA=8,
            shrinkB=8,
            connectionstyle="arc3,rad=0.15",
            zorder=4,
        )
        ax.add_patch(arrow)


def _draw_robot(ax: Axes, problem: Problem) -> None:
    """The base as a square with a heading tick: it tells which side the arm reaches from."""
    x, y, theta = problem.robot.base
    ax.plot(x, y, marker="s", markersize=13, color="#555555", zorder=5)
    length = 0.05
    ax.annotate(
        "",
        xy=(x + length * math.cos(theta), y + length * math.sin(theta)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "color": "#555555", "lw": 1.5},
        zorder=5,
    )
    ax.annotate(
        "robot",
        (x, y),
        xytext=(0, -14),
        textcoords="offset points",
        ha="center",
        va="top",
        fontsize=10,
        fontweight="bold",
        color="#333333",
    )


def _draw_hand(ax: Axes, problem: Problem, pose: Pose) -> None:
    """Hand primitives at ``pose``: fingers (at the fingertips' level) solid, the palm pale."""
    for part in sorted(problem.hand.primitives, key=lambda h: -h.bottom):  # palm below fingers
        colour = hand_colour(problem.hand, part)
        finger = colour == FINGER
        style = {
            "facecolor": colors.to_rgba(colour, 0.45 if finger else 0.12),
            "edgecolor": colour,
            "lw": 1.4 if finger else 1.2,
            "zorder": 6,
        }
        ax.add_patch(_hand_patch(part.primitive, pose, **style))
    ax.plot(pose[0], pose[1], marker="+", color=FINGER, markersize=7, zorder=7)


def _label(ax: Axes, pose: Pose, text: str, fontsize: float, bold: bool = False) -> None:
    ax.text(
        pose[0],
        pose[1],
        text,
        ha="center",
        va="center",
        fontsize=fontsize,
        fontweight="bold" if bold else "normal",
        color="black",
        path_effects=HALO,
        zorder=8,
    )


# --- primitives as patches --------------------------------------------------------------------


def _patch(prim: Primitive, **style: Any) -> patches.Patch:
    if isinstance(prim, Circle):
        return patches.Circle((prim.cx, prim.cy), prim.r, **style)
    x0, y0, _, _ = prim.bounds()
    return patches.Rectangle((x0, y0), prim.w, prim.d, **style)


def _hand_patch(prim: Primitive, pose: Pose, **style: object) -> patches.Patch:
    """Place a hand primitive; unlike a box on the table, the hand may turn by any angle."""
    if isinstance(prim, Circle) or quarter_turns(pose[2]) is not None:
        return _patch(transform(prim, pose), **style)
    return patches.Polygon(_rotated_corners(prim, pose), closed=True, **style)


def _rotated_corners(rect: Rect, pose: Pose) -> list[tuple[float, float]]:
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    local = [
        (rect.cx + sx * rect.w / 2, rect.cy + sy * rect.d / 2)
        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    return [(x + c * u - s * v, y + s * u + c * v) for u, v in local]


# --- colour, extent, legends ------------------------------------------------------------------


def height_norm(problem: Problem) -> colors.Normalize:
    """The height scale of the object colours: the problem's lowest part to its highest."""
    return _height_norm(problem)


def face_colour(obj: Object, height: float, norm: colors.Normalize) -> str:
    """The fill of a part of ``obj`` reaching ``height``: by height on the colour scale, grey
    for a fixed obstacle. One choice for every picture of a problem (the top-down drawings and
    the HTML viewer), so they read alike."""
    return FIXED_FACE if not obj.movable else colors.to_hex(CMAP(norm(height)))


def hand_colour(hand: Hand, part: HandPrimitive) -> str:
    """A hand primitive's colour: blue for the fingers (the lowest primitives), orange for the
    palm above them."""
    lowest = min(h.bottom for h in hand.primitives)
    return FINGER if part.bottom <= lowest else PALM


def _height_norm(problem: Problem) -> colors.Normalize:
    heights = [part.height for obj in problem.objects for part in obj.parts]
    low, high = min(heights), max(heights)
    if high - low < 1e-9:  # all the same height: any colour will do, keep the scale honest
        low = 0.0
    return colors.Normalize(low, high)


def _height_colorbar(
    fig: Figure, ax: Axes | Iterable[Axes], norm: colors.Normalize, shrink: float = 0.8
) -> None:
    """One scale for the whole figure, at most a couple of panels tall however long the plan."""
    mappable = ScalarMappable(norm, CMAP)
    bar = fig.colorbar(mappable, ax=ax, shrink=shrink, aspect=30 * shrink / 0.8, pad=0.02)
    bar.set_label("object height [m]", fontsize=10)
    bar.ax.tick_params(labelsize=8)


def _extent(prims: Iterable[Primitive]) -> _Bounds:
    boxes = [
        (p.cx - p.r, p.cy - p.r, p.cx + p.r, p.cy + p.r) if isinstance(p, Circle) else p.bounds()
        for p in prims
    ]
    x0s, y0s, x1s, y1s = zip(*boxes, strict=True)
    return min(x0s), min(y0s), max(x1s), max(y1s)


def _problem_bounds(problem: Problem) -> _Bounds:
    x, y, _ = problem.robot.base
    prims: list[Primitive] = [problem.table.region, Circle(x, y, 0.04)]
    for obj in problem.objects:
        prims += [p for p, _ in obj.footprint(problem.start_pose(obj.name))]
    prims += _goal_places(problem)
    return _pad(_extent(prims), 0.03)


def _storyboard_bounds(problem: Problem, frames: list[Frame]) -> _Bounds:
    """One extent for every panel, so that panels compare at a glance.

    It is where things happen (objects, goals, hands), not the whole table: objects are a few
    centimetres on a table of tens, and a panel is small.
    """
    prims: list[Primitive] = _goal_places(problem)
    for frame in frames:
        for obj in problem.objects:
            prims += [p for p, _ in obj.footprint(frame.world.poses[obj.name])]
        if frame.action is not None:
            prims += [
                _hand_extent(h.primitive, frame.action.hand_pose) for h in problem.hand.primitives
            ]
    x0, y0, x1, y1 = _pad(_extent(prims), 0.04)
    t0, t1, t2, t3 = _pad(problem.table.region.bounds(), 0.015)
    return max(x0, t0), max(y0, t1), min(x1, t2), min(y1, t3)


def _hand_extent(prim: Primitive, pose: Pose) -> Primitive:
    if isinstance(prim, Circle) or quarter_turns(pose[2]) is not None:
        return transform(prim, pose)
    xs, ys = zip(*_rotated_corners(prim, pose), strict=True)
    return Rect(
        (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, max(xs) - min(xs), max(ys) - min(ys)
    )


def _figsize(
    view_in: float, bounds: _Bounds, rows: int, cols: int, margin_in: tuple[float, float]
) -> tuple[float, float]:
    """Size a figure so that equal-aspect views fill their cells instead of floating in them."""
    x0, y0, x1, y1 = bounds
    aspect = min(max((y1 - y0) / (x1 - x0), ASPECT_RANGE[0]), ASPECT_RANGE[1])
    return cols * view_in + margin_in[0], rows * view_in * aspect + margin_in[1]


def _pad(bounds: _Bounds, margin: float) -> _Bounds:
    x0, y0, x1, y1 = bounds
    return x0 - margin, y0 - margin, x1 + margin, y1 + margin


def _set_view(ax: Axes, bounds: _Bounds, fontsize: float) -> None:
    x0, y0, x1, y1 = bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=fontsize)
    ax.grid(True, color="#dddddd", lw=0.5, zorder=0)
    ax.set_axisbelow(True)


def _problem_legend() -> list[object]:
    return [
        patches.Patch(
            fill=False, edgecolor="#555555", linestyle=(0, (4, 2)), label="goal footprint"
        ),
        Line2D([], [], color="#444444", marker=">", label="start → goal"),
        Line2D([], [], color="#555555", marker="s", linestyle="none", label="robot base"),
    ]


def _storyboard_legend() -> list[object]:
    return [
        patches.Patch(facecolor=colors.to_rgba(FINGER, 0.45), edgecolor=FINGER, label="finger"),
        patches.Patch(facecolor=colors.to_rgba(PALM, 0.12), edgecolor=PALM, label="palm"),
        patches.Patch(facecolor="white", edgecolor=HIGHLIGHT, lw=2.5, label="manipulated object"),
        patches.Patch(
            fill=False, edgecolor="#555555", linestyle=(0, (4, 2)), label="goal footprint"
        ),
    ]


def _extra_legend(problem: Problem) -> list[object]:
    """Entries for what only some problems have: region goals, fixed obstacles."""
    out: list[object] = []
    if any(g.region is not None for g in problem.goals):
        out.append(patches.Patch(fill=False, edgecolor=REGION, label="goal region"))
    if problem.fixed:
        out.append(
            patches.Patch(
                facecolor=FIXED_FACE, edgecolor=FIXED_EDGE, hatch="////", label="fixed obstacle"
            )
        )
    return out


def _start_poses(problem: Problem) -> dict[str, Pose]:
    return dict(problem.start_poses)


def _save(fig: Figure, path: Path | str) -> None:
    """Write ``fig`` whole or not at all (:func:`tamp_core.files.replacing`), in the format
    its suffix names (the temporary file's own suffix names none)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path) as temporary:
            kind = path.suffix[1:].lower() or plt.rcParams["savefig.format"]
            fig.savefig(temporary, dpi=DPI, format=kind)
    finally:
        plt.close(fig)
