"""The manipulator of the manip7 / manip8 domains: the KUKA LBR iiwa 7 from ``pybullet_data`` holding a stick.

The robot's URDF is generated from ``kuka_iiwa/model.urdf`` (mesh paths made absolute) with two
links added to its flange (link 7):
  * ``hand``: a small box fixed to the flange face (the gripper body), ``HAND_LENGTH`` along its z;
  * ``stick``: a thin box of ``StickSpec.length`` held crosswise (along the hand's x axis) at the
    end of the hand. 7D: a fixed joint (the stick welded to the hand, held at its middle). 8D: a
    *prismatic* joint along the stick's axis, limits +-``StickSpec.grip_range`` (metres): the 8th
    coordinate is where along the stick the hand holds it (0: the middle; s: the stick's centre
    is s from the hand), so the configuration space is 7 joint angles + 1 length.
Joint limits come from the URDF (the iiwa's; the prismatic joint's from ``StickSpec``), read by
``parse_chain``, which also gives the joint frames for the numpy forward kinematics (``Chain.fk``):
pybullet computes the same poses (tests/unit/test_manip.py compares them), numpy does it for
thousands of states at once (the problem sampler classifies hand positions with it).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

BASE_URDF = "kuka_iiwa/model.urdf"
#: the gripper body between the flange (link 7's frame) and the stick: a box this long along z
HAND_LENGTH = 0.10
HAND_WIDTH = 0.05
#: the flange face: this far along link 7's z from its frame (the hand starts there)
FLANGE_OFFSET = 0.045


@dataclass(frozen=True)
class StickSpec:
    """The held stick: a box ``length`` x ``thickness`` x ``thickness``."""

    length: float = 0.6
    thickness: float = 0.03
    #: 8D: the grip coordinate's range, +- this (metres along the stick); 0: welded (7D)
    grip_range: float = 0.0

    def __post_init__(self):
        if not (self.length > 0 and self.thickness > 0 and 0 <= self.grip_range < self.length / 2):
            raise ValueError(f"stick needs length > 0, thickness > 0 and 0 <= grip_range < length/2, got {self}")

    def to_dict(self) -> dict:
        return asdict(self)


def data_path() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath())


def _box_link(name: str, size: tuple[float, float, float], xyz: tuple[float, float, float], rgba: str) -> str:
    s = " ".join(f"{v:.6g}" for v in size)
    o = " ".join(f"{v:.6g}" for v in xyz)
    return (f'  <link name="{name}">\n    <inertial><origin xyz="{o}"/><mass value="0.1"/>'
            '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>\n'
            f'    <visual><origin xyz="{o}"/><geometry><box size="{s}"/></geometry>'
            f'<material name="{name}_colour"><color rgba="{rgba}"/></material></visual>\n'
            f'    <collision><origin xyz="{o}"/><geometry><box size="{s}"/></geometry></collision>\n  </link>\n')


@lru_cache(maxsize=8)
def robot_urdf(stick: StickSpec) -> str:
    """The URDF text of the iiwa with hand and stick (see the module docstring)."""
    root = data_path() / "kuka_iiwa"
    text = (root / "model.urdf").read_text().replace('filename="meshes/', f'filename="{root}/meshes/')
    hand = _box_link("hand", (HAND_WIDTH, HAND_WIDTH, HAND_LENGTH), (0, 0, HAND_LENGTH / 2), "0.3 0.3 0.3 1")
    stick_link = _box_link("stick", (stick.length, stick.thickness, stick.thickness), (0, 0, 0), "0.85 0.55 0.1 1")
    grip = stick.grip_range
    stick_joint = (f'  <joint name="stick_grip" type="prismatic"><parent link="hand"/><child link="stick"/>'
                   f'<origin xyz="0 0 {HAND_LENGTH + stick.thickness / 2:.6g}"/><axis xyz="1 0 0"/>'
                   f'<limit effort="10" lower="{-grip:.6g}" upper="{grip:.6g}" velocity="1"/></joint>\n'
                   if grip > 0 else
                   f'  <joint name="stick_weld" type="fixed"><parent link="hand"/><child link="stick"/>'
                   f'<origin xyz="0 0 {HAND_LENGTH + stick.thickness / 2:.6g}"/></joint>\n')
    extra = (hand + f'  <joint name="hand_weld" type="fixed"><parent link="lbr_iiwa_link_7"/><child link="hand"/>'
             f'<origin xyz="0 0 {FLANGE_OFFSET:.6g}"/></joint>\n' + stick_link + stick_joint)
    return text.replace("</robot>", extra + "</robot>")


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str  # revolute | prismatic | fixed
    origin: np.ndarray  # 4x4 transform parent link frame -> joint frame at q = 0
    axis: np.ndarray
    lower: float
    upper: float
    child: str


class Chain:
    """The serial chain of a URDF from its root link: joints in order, limits of the movable ones."""

    def __init__(self, joints: list[Joint]):
        self.joints = joints
        self.movable = [j for j in joints if j.kind != "fixed"]
        self.lower = np.array([j.lower for j in self.movable])
        self.upper = np.array([j.upper for j in self.movable])

    @property
    def dof(self) -> int:
        return len(self.movable)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(m, len(joints), 4, 4): the world frame of every joint's child link for states q (m, dof)."""
        q = np.asarray(q, dtype=float).reshape(-1, self.dof)
        m = len(q)
        T = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
        out = np.empty((m, len(self.joints), 4, 4))
        k = 0
        for i, j in enumerate(self.joints):
            T = T @ j.origin
            if j.kind == "revolute":
                T = T @ _axis_rotation(j.axis, q[:, k])
                k += 1
            elif j.kind == "prismatic":
                M = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
                M[:, :3, 3] = q[:, k, None] * j.axis
                T = T @ M
                k += 1
            out[:, i] = T
        return out

    def frame_of(self, link: str) -> int:
        return next(i for i, j in enumerate(self.joints) if j.child == link)


def _axis_rotation(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(m, 4, 4) rotations by ``angles`` about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    R = np.eye(3) + s * K + (1 - c) * (K @ K)
    out = np.broadcast_to(np.eye(4), (len(angles), 4, 4)).copy()
    out[:, :3, :3] = R
    return out


@lru_cache(maxsize=8)
def parse_chain(urdf_text: str) -> Chain:
    """The URDF's joints in chain order (each joint's parent is the previous one's child)."""
    root = ET.fromstring(urdf_text)
    joints = {}
    for el in root.findall("joint"):
        origin = el.find("origin")
        xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
        rpy = np.array([float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = _rpy_matrix(rpy), xyz
        axis_el, limit = el.find("axis"), el.find("limit")
        axis = np.array([float(v) for v in axis_el.get("xyz").split()]) if axis_el is not None else np.array([0, 0, 1.0])
        lo = float(limit.get("lower", 0)) if limit is not None else 0.0
        hi = float(limit.get("upper", 0)) if limit is not None else 0.0
        joints[el.find("parent").get("link")] = Joint(el.get("name"), el.get("type"), T, axis, lo, hi,
                                                      el.find("child").get("link"))
    children = {j.child for j in joints.values()}
    link = next(p for p in joints if p not in children)  # the root link
    chain = []
    while link in joints:
        chain.append(joints[link])
        link = joints[link].child
    return Chain(chain)


def sweep_radii(chain: Chain, stick: StickSpec, mesh_pad: float = 0.1) -> np.ndarray:
    """Per movable coordinate, a bound on how far any robot or stick point moves per unit of it
    (metres per radian for a joint: the distance from its axis to the farthest point beyond it;
    1 for the grip coordinate): the sum of the joint offsets beyond the joint (hand and stick
    joints included), plus the stick's farthest point from its joint and ``mesh_pad`` for the link
    meshes around their frames (the iiwa's links are < 0.1 m from the segments between frames)."""
    offsets = [float(np.linalg.norm(j.origin[:3, 3])) for j in chain.joints]
    tool = float(np.hypot(stick.length / 2 + stick.grip_range, stick.thickness))
    radii = []
    for i, j in enumerate(chain.joints):
        if j.kind == "revolute":
            radii.append(sum(offsets[i + 1:]) + tool + mesh_pad)
        elif j.kind == "prismatic":
            radii.append(1.0)
    return np.array(radii)
