"""The HTML viewer in a real headless Chromium: it loads offline without a console error, holds
one mesh per object, and its controls put every object where the plan says.

Two viewers, both written by the installed ``tamp`` command: a Chess plan of
``opt-iis-sapien`` (``tamp solve --render``: the arm along its trajectories; the issue's
acceptance case), and a tower plan that stacks blocks (``tamp show --html``: no arm, heights
that follow the stacks). Poses are read back from the page's own state (``window.tampViewer``:
each object mesh's world matrix), never from the data the page was given.

Skips without Playwright or Chromium (fails under ``TAMP_REQUIRE_BROWSER=1``: tests/browser.py).
``TAMP_VIEWER_SCREENSHOT=docs/images/viewer.png`` keeps the screenshot for the README.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tamp_core.families.tower import TowerFamily, certificate
from tamp_core.grounding import World
from tamp_core.model import load_problem, save_problem
from tamp_core.plan import load_plan, save_plan, solved_plan
from tamp_core.validate import _replayed, validate
from tests.browser import chromium, chromium_session
from tests.installed import tamp_command

MAX_BYTES = 10_000_000
"""The issue's bound on a Chess viewer."""
POSE_TOL = 1e-4
"""Metres and radians between a pose read back from the page and the plan's: the page holds
six decimals and three.js float32 matrices."""
HANG_GUARD_MS = 60_000
"""How long a page may take to load or to start playing before the test calls it hung."""


@pytest.fixture(scope="module", autouse=True)
def _browser_available() -> None:
    chromium()


NO_VULKAN = {**os.environ, "VK_ICD_FILENAMES": "/nonexistent/icd.json"}
"""``tamp solve --render`` without SAPIEN's GIF (half a minute of CPU rendering where a
Vulkan device exists): the viewer needs none, and the GIF has tests of its own."""


def _run(*args: str | Path) -> subprocess.CompletedProcess:
    run = subprocess.run(
        [str(tamp_command()), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=900,
        env=NO_VULKAN,
    )
    assert run.returncode == 0, run.stderr
    return run


@pytest.fixture(scope="module")
def chess(tmp_path_factory) -> Path:
    """``tamp solve chess --pipeline opt-iis-sapien --render``: its folder."""
    pytest.importorskip("tamp_sim_sapien")
    folder = tmp_path_factory.mktemp("chess")
    _run("generate", "chess", "--seed", "0", "-o", folder / "problem.yaml")
    _run(
        "solve", folder / "problem.yaml", "--pipeline", "opt-iis-sapien", "--out", folder,
        "--render", "--timeout", "600",
    )  # fmt: skip
    assert (folder / "storyboard.png").is_file()  # --render's other picture, beside it
    return folder


@pytest.fixture(scope="module")
def tower(tmp_path_factory) -> Path:
    """``tamp show tower plan --html``, of the tower family's certificate plan (it stacks)."""
    folder = tmp_path_factory.mktemp("tower")
    problem = TowerFamily().generate(None, 3)
    plan = solved_plan(problem.name, "certificate", certificate(problem, 3))
    save_problem(problem, folder / "problem.yaml")
    save_plan(plan, folder / "plan.json")
    _run("show", folder / "problem.yaml", folder / "plan.json", "--html", folder / "plan.html")
    return folder


@pytest.fixture(scope="module")
def session():
    with chromium_session() as open_context:
        yield open_context


@pytest.fixture(scope="module")
def context(session):
    return session(viewport={"width": 1100, "height": 700})


class Page:
    """A viewer opened in the browser, with what it logged and requested."""

    def __init__(self, context, path: Path) -> None:
        self.page = context.new_page()
        self.messages: list[tuple[str, str]] = []
        self.requests: list[str] = []
        self.page.on("console", lambda m: self.messages.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.messages.append(("pageerror", str(e))))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.url = path.resolve().as_uri()
        self.page.goto(self.url)
        self.page.wait_for_function(
            "() => window.tampViewer && tampViewer.ready", timeout=HANG_GUARD_MS
        )

    def js(self, expression: str):
        return self.page.evaluate(expression)

    def errors(self) -> list[tuple[str, str]]:
        return [(kind, text) for kind, text in self.messages if kind in ("error", "pageerror")]


def _open(context, folder: Path) -> Page:
    return Page(context, folder / "plan.html")


def _expected_final(folder: Path) -> dict[str, tuple[float, float, float, float]]:
    """Each object's pose at the end, from the plan file: the last pose an action records for
    it (else its start), at the height the validator's replay leaves it at."""
    problem = load_problem(folder / "problem.yaml")
    plan = load_plan(folder / "plan.json")
    assert validate(problem, plan) == []
    world = World.initial(problem)
    for action in plan.actions:
        world = world.apply(_replayed(world, action))
    bases = world.bases(problem)
    poses = {name: pose for name, pose in problem.start_poses.items()}
    for action in plan.actions:
        poses[action.object] = action.object_pose
    return {name: (x, y, bases[name], theta) for name, (x, y, theta) in poses.items()}


def _assert_poses(drawn: dict, expected: dict) -> None:
    assert set(drawn) == set(expected)
    for name, (x, y, z, theta) in expected.items():
        dx, dy, dz, dtheta = drawn[name]
        assert max(abs(dx - x), abs(dy - y), abs(dz - z)) <= POSE_TOL, (name, drawn[name])
        assert abs(math.remainder(dtheta - theta, 2 * math.pi)) <= POSE_TOL, (name, drawn[name])


def test_the_chess_viewer_is_small_and_loads_offline_without_errors(context, chess):
    size = (chess / "plan.html").stat().st_size
    assert size <= MAX_BYTES
    page = _open(context, chess)
    assert page.errors() == []
    assert page.requests == [page.url]  # the file itself, and nothing else
    assert page.js("tampViewer.data.arm !== null")  # the sapien plan's arm is drawn
    assert page.js("tampViewer.revision") == page.js("THREE.REVISION")


@pytest.mark.parametrize("case", ["chess", "tower"])
def test_the_scene_holds_one_mesh_per_object(context, case, request):
    folder = request.getfixturevalue(case)
    names = sorted(o.name for o in load_problem(folder / "problem.yaml").objects)
    page = _open(context, folder)
    assert sorted(page.js("tampViewer.objectMeshes()")) == names
    assert sorted(page.js("Object.keys(tampViewer.meshes)")) == names


@pytest.mark.parametrize("case", ["chess", "tower"])
def test_scrubbing_to_the_last_step_puts_every_object_at_its_final_pose(context, case, request):
    folder = request.getfixturevalue(case)
    problem = load_problem(folder / "problem.yaml")
    expected = _expected_final(folder)
    page = _open(context, folder)
    last = page.js("tampViewer.steps")
    assert last == len(load_plan(folder / "plan.json").actions)
    page.page.locator("#scrub").fill(str(last))  # the slider, as a user drags it
    assert page.js("tampViewer.step") == last
    _assert_poses(page.js("tampViewer.objectPoses()"), expected)
    page.page.locator("#scrub").fill("0")
    start = {n: (*p[:2], 0.0, p[2]) for n, p in problem.start_poses.items()}
    start = {
        n: (x, y, World.initial(problem).bases(problem)[n], t) for n, (x, y, _, t) in start.items()
    }
    _assert_poses(page.js("tampViewer.objectPoses()"), start)
    moved = [n for n in expected if math.dist(expected[n][:3], start[n][:3]) > 0.01]
    assert moved, "no object moves: the final-pose check would prove nothing"
    assert page.errors() == []


def test_the_buttons_and_keys_step_through_the_plan(context, tower):
    plan = load_plan(tower / "plan.json")
    page = _open(context, tower)
    last = len(plan.actions)
    page.page.keyboard.press("End")
    assert page.js("tampViewer.step") == last
    assert f"step {last} / {last}: {plan.actions[-1].name}" in page.js("tampViewer.caption()")
    page.page.click("#back")
    assert page.js("tampViewer.step") == last - 1
    assert page.js("tampViewer.caption()").startswith(f"step {last - 1} / {last}: ")
    page.page.click("#first")
    page.page.click("#forward")
    assert page.js("tampViewer.step") == 1
    assert plan.actions[0].name in page.js("tampViewer.caption()")
    hand = page.js("tampViewer.handPose()")  # no arm: the hand at the action's pose
    x, y, theta = plan.actions[0].hand_pose
    assert math.dist(hand[:2], (x, y)) <= POSE_TOL
    assert abs(math.remainder(hand[3] - theta, 2 * math.pi)) <= POSE_TOL
    page.page.keyboard.press("ArrowLeft")
    assert page.js("tampViewer.step") == 0
    assert page.js("tampViewer.handPose()") is None  # nothing grasped yet: no hand shown


def test_play_moves_the_arm_to_each_hand_pose(context, chess):
    plan = load_plan(chess / "plan.json")
    page = _open(context, chess)
    home = page.js("tampViewer.armLinks()")
    page.page.click("#play")
    assert page.js("tampViewer.playing")
    page.page.wait_for_function("() => tampViewer.step >= 1", timeout=HANG_GUARD_MS)
    page.page.click("#play")  # pause
    assert not page.js("tampViewer.playing")
    assert page.js("tampViewer.armLinks()") != home
    for k in (1, len(plan.actions)):
        page.js(f"tampViewer.setStep({k})")
        x, y, theta = plan.actions[k - 1].hand_pose
        hand = page.js("tampViewer.handPose()")  # the fingertips' frame of SAPIEN's arm
        assert math.dist(hand[:2], (x, y)) <= 1e-3, k
        assert abs(math.remainder(hand[3] - theta, 2 * math.pi)) <= 1e-3, k
    assert page.errors() == []


def test_a_screenshot_shows_the_scene(context, chess, tmp_path):
    plan = load_plan(chess / "plan.json")
    page = _open(context, chess)
    held = next(k for k, a in enumerate(plan.actions, start=1) if a.kind == "grasp" and k > 2)
    page.js(f"tampViewer.setStep({held})")  # the arm down at a grasp, mid-plan
    shot = tmp_path / "viewer.png"
    page.page.screenshot(path=str(shot))
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert image.shape[:2] == (700, 1100)
    view = image[:-64].reshape(-1, 3)  # above the control bar
    assert len(np.unique(view, axis=0)) > 200  # shaded objects, not a blank canvas
    keep = os.environ.get("TAMP_VIEWER_SCREENSHOT")
    if keep:
        shutil.copyfile(shot, keep)


def test_pointing_at_an_object_names_it(context, tower):
    names = [o.name for o in load_problem(tower / "problem.yaml").objects]
    page = _open(context, tower)
    points = {n: page.js(f"tampViewer.screenPoint({n!r})") for n in names}
    tip = page.page.locator("#tip")
    for name, (x, y, _) in points.items():
        page.page.mouse.move(x, y)
        assert tip.is_visible() and tip.text_content().split()[0] in names, name
    nearest = min(points, key=lambda n: points[n][2])  # in front of every other object
    page.page.mouse.move(*points[nearest][:2])
    assert tip.text_content().split()[0] == nearest
    page.page.mouse.move(2, 2)  # the sky
    assert not tip.is_visible()


def test_without_webgl_the_page_says_so(session, tower):
    page = session(("--disable-3d-apis",)).new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto((tower / "plan.html").resolve().as_uri())
    page.wait_for_function("() => window.tampViewer", timeout=HANG_GUARD_MS)
    assert page.evaluate("tampViewer.ready") is False
    assert "cannot draw the scene (no WebGL)" in page.locator("#error").text_content()
    assert errors  # and the browser's console has the error itself
