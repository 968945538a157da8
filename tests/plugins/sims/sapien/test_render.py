"""3D pictures: a real render where a Vulkan device exists, and the one-line message where not.

The no-device case is made real by pointing the Vulkan loader at no driver
(``VK_ICD_FILENAMES``), in a subprocess so that this test process keeps its own device.

Without a device the render tests skip; with ``TAMP_REQUIRE_RENDER=1`` (``make test-render``,
after ``make render-setup``) they fail instead, so that a machine meant to render proves it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tamp_core.model import save_problem
from tamp_core.plugins import load_registry

REQUIRE_RENDER = os.environ.get("TAMP_REQUIRE_RENDER") == "1"
"""The render tests must run: no SAPIEN or no Vulkan device is a failure, not a skip."""

if not REQUIRE_RENDER:
    pytest.importorskip("tamp_sim_sapien")

NO_DEVICE = {**os.environ, "VK_ICD_FILENAMES": "/nonexistent/icd.json"}
TAMP = [sys.executable, "-m", "tamp_core.cli"]


def _device() -> str | None:
    """None when SAPIEN can render here, else why not (checked in a subprocess: cheap to skip)."""
    code = "import sapien; sapien.render.RenderSystem()"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    return None if run.returncode == 0 else run.stderr.strip().splitlines()[-1]


def _need_a_device() -> None:
    """Skip the test without a Vulkan device, or fail under ``TAMP_REQUIRE_RENDER=1``."""
    reason = _device()
    if reason is None:
        return
    message = f"no Vulkan device ({reason}); `make render-setup` installs CPU rendering"
    if REQUIRE_RENDER:
        pytest.fail(f"{message} (TAMP_REQUIRE_RENDER=1: the render tests must run)", pytrace=False)
    pytest.skip(message)


@pytest.fixture(scope="module")
def problem_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("render") / "op3.yaml"
    save_problem(load_registry().get("family", "op")().generate(3, 0), path)
    return path


def test_show_3d_renders_start_and_goal(problem_file: Path, tmp_path: Path) -> None:
    _need_a_device()
    out = tmp_path / "scene.png"
    run = subprocess.run([*TAMP, "show", str(problem_file), "--3d", "-o", str(out)], text=True)
    assert run.returncode == 0
    image = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    assert image.shape == (360, 960, 3)
    left, right = image[:, :480], image[:, 480:]
    assert left.std() > 10 and right.std() > 10  # a scene, not a blank frame
    assert np.abs(left - right).mean() > 0.1  # the goal differs from the start


def test_without_a_device_show_3d_says_how_and_exits_2(problem_file: Path, tmp_path: Path):
    out = tmp_path / "scene.png"
    run = subprocess.run(
        [*TAMP, "show", str(problem_file), "--3d", "-o", str(out)],
        env=NO_DEVICE,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2
    lines = [line for line in run.stderr.splitlines() if "no 3D rendering" in line]
    assert len(lines) == 1 and "make render-setup" in lines[0]
    assert not out.exists()


def test_without_a_device_solve_render_still_solves(problem_file: Path, tmp_path: Path):
    run = subprocess.run(
        [*TAMP, "solve", str(problem_file), "--pipeline", "opt-iis-sapien"]
        + ["--out", str(tmp_path), "--render"],
        env=NO_DEVICE,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "plan.json").exists() and (tmp_path / "storyboard.png").exists()
    assert not (tmp_path / "animation.gif").exists()
    assert "make render-setup" in run.stderr


def test_solve_render_writes_an_animation(problem_file: Path, tmp_path: Path) -> None:
    _need_a_device()
    run = subprocess.run(
        [*TAMP, "solve", str(problem_file), "--pipeline", "opt-iis-sapien"]
        + ["--out", str(tmp_path), "--render"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    gif = Image.open(tmp_path / "animation.gif")
    assert gif.n_frames >= 6  # start, a few frames per action, goal
