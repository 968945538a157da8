"""The arm: the UR5 of ``example-robot-data`` with a gripper built from the problem's hand.

The problem describes the hand as planar primitives, each with the height of its lowest point
above the fingertips (fingers 0, palm the finger length). The gripper here is exactly those
primitives extruded upwards to the flange, so the 3D hand and the planar rules the grounders
use agree on what a hand primitive touches. The fingers stay open (the grasp is a weld in
physics), which is what a top-down parallel-jaw grasp needs for collision checking.

The tool frame (link ``tcp``) sits at the fingertips, z pointing up the arm and x along the
closing direction, so a top-down grasp at hand pose ``(x, y, theta)`` is the tool pose
"at (x, y, z), turned by theta about the vertical".
"""

from __future__ import annotations

import functools
import importlib.metadata
import math
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from tamp_core.model.problem import Hand

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
ARM_LINKS = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
HAND_LINK = "hand"
TCP_LINK = "tcp"
HOME = (0.0, -1.9, 1.9, -1.571, -1.571, 0.0)
"""Elbow up, tool pointing down above the table's near half: a configuration clear of the
table and of every object of height below ~0.4 m, from which every transit starts."""
JOINT_RANGE = (-2 * math.pi, 2 * math.pi)
ELBOW_RANGE = (-math.pi, math.pi)


@dataclass(frozen=True)
class RobotFiles:
    """The generated URDF and SRDF of the arm with this problem's hand."""

    urdf: Path
    srdf: Path
    flange_height: float
    """Distance from the fingertips up to the flange: the length of the gripper."""


@functools.cache
def ur_description() -> Path:
    """The ``ur_description`` folder of the installed ``example-robot-data``."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise RuntimeError(
            "the UR5 model comes from example-robot-data: pip install example-robot-data"
        ) from None
    for f in files:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return Path(f.locate()).parent.parent
    raise RuntimeError("example-robot-data has no ur_description/urdf/ur5_robot.urdf")


def robot_files(hand: Hand, flange_height: float, visuals: bool = False) -> RobotFiles:
    """Write the URDF and SRDF of the UR5 with ``hand`` to a temporary folder."""
    top = max(p.bottom for p in hand.primitives)
    if flange_height < top + 0.005:
        raise ValueError(
            f"flange_height {flange_height} m must exceed the highest hand primitive's bottom "
            f"({top} m) by at least 5 mm"
        )
    root = ET.parse(ur_description() / "urdf" / "ur5_robot.urdf").getroot()
    _clean(root, visuals)
    _add_hand(root, hand, flange_height, visuals)
    folder = Path(tempfile.mkdtemp(prefix="tamp-sapien-"))
    urdf = folder / "ur5_hand.urdf"
    srdf = folder / "ur5_hand.srdf"
    ET.ElementTree(root).write(urdf)
    srdf.write_text(_srdf())
    return RobotFiles(urdf, srdf, flange_height)


def _clean(root: ET.Element, visuals: bool) -> None:
    """Absolute mesh paths; no visuals unless rendering; no Gazebo or transmission tags."""
    package = str(ur_description().parent.parent.parent)  # .../share
    for tag in ("gazebo", "transmission"):
        for el in root.findall(tag):
            root.remove(el)
    for link in root.findall("link"):
        if not visuals:
            for v in link.findall("visual"):
                link.remove(v)
        if link.get("name") == "ee_link":  # a 1 cm placeholder box inside the flange
            for c in link.findall("collision"):
                link.remove(c)
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            mesh.set("filename", f"{package}/{name.removeprefix('package://')}")


def _add_hand(root: ET.Element, hand: Hand, flange_height: float, visuals: bool) -> None:
    """The gripper link below the flange and the fingertip frame ``tcp``.

    ``ee_link``'s x axis points out of the flange; the hand frame has z = -x_ee (up the arm),
    x = y_ee and y = -z_ee, and its origin at the fingertips, ``flange_height`` out.
    """
    link = ET.SubElement(root, "link", name=HAND_LINK)
    _inertial(link, 0.9)
    for prim in hand.primitives:
        height = flange_height - prim.bottom
        z = prim.bottom + height / 2
        origin = f"{prim.center[0]} {prim.center[1]} {z}"
        if prim.type == "box":
            assert prim.size is not None
            shape = ("box", {"size": f"{prim.size[0]} {prim.size[1]} {height}"})
        else:
            shape = ("cylinder", {"radius": str(prim.radius), "length": str(height)})
        for kind in ("collision", "visual") if visuals else ("collision",):
            el = ET.SubElement(link, kind, name=prim.name)
            ET.SubElement(el, "origin", xyz=origin, rpy="0 0 0")
            ET.SubElement(ET.SubElement(el, "geometry"), shape[0], **shape[1])
    joint = ET.SubElement(root, "joint", name="hand_joint", type="fixed")
    ET.SubElement(joint, "parent", link="ee_link")
    ET.SubElement(joint, "child", link=HAND_LINK)
    # the rotation whose columns are the hand axes in ee_link: [[0,0,-1],[1,0,0],[0,-1,0]]
    rpy = f"{-math.pi / 2} 0 {math.pi / 2}"
    ET.SubElement(joint, "origin", xyz=f"{flange_height} 0 0", rpy=rpy)
    tcp = ET.SubElement(root, "link", name=TCP_LINK)
    _inertial(tcp, 0.01)
    fixed = ET.SubElement(root, "joint", name="tcp_joint", type="fixed")
    ET.SubElement(fixed, "parent", link=HAND_LINK)
    ET.SubElement(fixed, "child", link=TCP_LINK)
    ET.SubElement(fixed, "origin", xyz="0 0 0", rpy="0 0 0")


def _inertial(link: ET.Element, mass: float) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value=str(mass))
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(
        inertial, "inertia", ixx="0.001", ixy="0", ixz="0", iyy="0.001", iyz="0", izz="0.001"
    )


def disabled_pairs() -> list[tuple[str, str]]:
    """Link pairs that touch by construction (the UR5's SRDF plus the hand at the wrist)."""
    tree = ET.parse(ur_description() / "srdf" / "ur5.srdf").getroot()
    pairs = [(d.get("link1", ""), d.get("link2", "")) for d in tree.findall("disable_collisions")]
    pairs += [("wrist_3_link", HAND_LINK), ("wrist_2_link", HAND_LINK), ("ee_link", HAND_LINK)]
    pairs += [("wrist_3_link", "ee_link"), ("wrist_2_link", "ee_link"), (HAND_LINK, TCP_LINK)]
    return pairs


def _srdf() -> str:
    """SAPIEN needs ``reason`` on every pair (a ``KeyError`` otherwise)."""
    rows = "\n".join(
        f'  <disable_collisions link1="{a}" link2="{b}" reason="Default"/>'
        for a, b in disabled_pairs()
    )
    return f'<?xml version="1.0"?>\n<robot name="ur5">\n{rows}\n</robot>\n'
