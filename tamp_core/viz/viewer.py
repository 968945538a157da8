"""The HTML viewer: one self-contained file that shows a problem, or a plan in 3-D, animated.

The file holds everything it needs and fetches nothing: the scene's data as JSON
(:mod:`tamp_core.viz.scene`), three.js (bundled at install time from the npm package pinned in
``web/package-lock.json``, see docs/design-notes.md) and the viewer's own script
(``viewer.js`` beside this module). Its Content-Security-Policy forbids every network request,
so a page that tried one would fail in the browser rather than quietly depend on a server.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from tamp_core.errors import InputError
from tamp_core.files import write_text
from tamp_core.model import Problem
from tamp_core.plan import Plan
from tamp_core.roles import ArmMotion
from tamp_core.viz.scene import Json, scene_data

HERE = Path(__file__).parent
THREE = HERE / "vendor" / "three.js"
"""three.js and its orbit controls as one script setting ``window.THREE``: built by
``make install`` (``npm ci`` and esbuild in ``web/``), not kept in the repository."""
VIEWER = HERE / "viewer.js"
POLICY = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:"
)
"""Inline scripts and styles only: no request of any kind leaves the page."""
STYLE = """
html, body { margin: 0; height: 100%; overflow: hidden; font: 14px system-ui, sans-serif; }
#view { position: absolute; inset: 0 0 64px 0; }
#bar { position: absolute; left: 0; right: 0; bottom: 0; height: 64px; box-sizing: border-box;
  padding: 6px 12px; background: #f6f4ee; border-top: 1px solid #c9c2b0; display: grid;
  grid-template-columns: auto 1fr; grid-template-rows: 1fr 1fr; column-gap: 12px; }
#buttons { grid-row: 1 / 3; display: flex; gap: 4px; align-items: center; }
#buttons button { font-size: 16px; min-width: 36px; height: 34px; }
#scrub { width: 100%; }
#caption { white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }
#title { position: absolute; left: 12px; top: 8px; font-weight: 600; color: #333;
  background: rgba(255, 255, 255, 0.75); padding: 2px 6px; border-radius: 4px; }
#error { position: absolute; left: 12px; top: 40px; color: #b00; font-weight: 600; }
#tip { position: absolute; display: none; pointer-events: none; background: #fffdf6;
  border: 1px solid #a89f8a; padding: 2px 6px; border-radius: 3px; font-size: 13px; }
"""
BODY = """
<div id="view"></div>
<div id="title"></div>
<div id="error"></div>
<div id="tip"></div>
<div id="bar">
  <div id="buttons">
    <button id="first" title="start (Home)">|&#x25C0;</button>
    <button id="back" title="step back (Left)">&#x25C0;</button>
    <button id="play" title="play / pause (Space)">&#x25B6;</button>
    <button id="forward" title="step forward (Right)">&#x25B6;</button>
    <button id="last" title="end (End)">&#x25B6;|</button>
  </div>
  <input id="scrub" type="range" min="0" max="0" step="1" value="0" aria-label="step">
  <div id="caption"></div>
</div>
"""


class ViewerUnavailable(Exception):
    """The viewer's bundled three.js is not built here; the message says how to build it."""


def write_viewer(
    problem: Problem, plan: Plan | None, path: Path | str, arm: ArmMotion | None = None
) -> Path:
    """Write the viewer of ``problem`` (and ``plan``, with ``arm``'s links) to ``path``,
    whole or not at all."""
    page = viewer_html(scene_data(problem, plan, arm))
    write_text(path, page)
    return Path(path)


def viewer_html(data: Json) -> str:
    """The page for ``data`` (:func:`tamp_core.viz.scene.scene_data`)."""
    title = data["problem"] + (f" — {data['pipeline']}" if data.get("pipeline") else "")
    return "".join(
        [
            "<!doctype html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n",
            f'<meta http-equiv="Content-Security-Policy" content="{POLICY}">\n',
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>",
            BODY,
            '<script type="application/json" id="tamp-scene">',
            _json(data),
            "</script>\n<script>\n",
            _script(THREE),
            "\n</script>\n<script>\n",
            _script(VIEWER),
            "\n</script>\n</body>\n</html>\n",
        ]
    )


def _json(data: Json) -> str:
    """JSON that cannot end its script element: every ``<`` escaped as JSON allows."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
    return text.replace("<", "\\u003c")


def _script(path: Path) -> str:
    """A script to inline, refused if it could end its element early."""
    if not path.is_file():
        raise ViewerUnavailable(
            f"{path} is missing: the HTML viewer's three.js is built by `make install` "
            "(npm ci and esbuild in web/, with Node.js and npm)"
        )
    text = path.read_text(encoding="utf-8")
    lowered = text.lower()
    if "</script" in lowered or "<!--" in lowered:
        raise ViewerUnavailable(f"{path}: contains '</script' or '<!--', cannot be inlined")
    return text


def plan_arm(
    problem: Problem, plan: Plan | None, motion, registry, pipeline: str, plan_file: str
) -> tuple[ArmMotion | None, str | None]:
    """The arm of ``plan`` as the motion backend ``motion`` (the ``ComponentRef`` of the
    pipeline named ``pipeline``) draws it; or no arm and why not, when the plan has
    trajectories and the backend is not installed or draws no arm (the objects are shown all
    the same). A plan without trajectories (a planar pipeline's) has no arm to draw. A
    trajectory the robot cannot follow is an :class:`InputError` naming ``plan_file``."""
    from tamp_core.pipeline import component_options

    if plan is None or not any(a.trajectory for a in plan.actions):
        return None, None
    try:
        cls = registry.get("motion", motion.name, pipeline, "motion.name")
    except InputError as err:
        return None, err.message
    options = component_options(cls, motion, pipeline, "motion")
    try:
        arm = cls.arm_motion(problem, options, plan)
    except InputError as err:
        raise InputError(plan_file, err.field, err.message) from None
    if arm is None:
        return None, f"motion backend {motion.name!r} draws no arm"
    return arm, None
