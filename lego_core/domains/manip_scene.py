"""The pybullet side of the manipulator domains: DIRECT clients per process, a scene in each, collision queries.

Clients: one per robot-and-obstacle geometry (``SceneKey``: the stick, the table's and the
obstacle's sizes) per process, created lazily by the first query (``scene(key)``) and never shared
across a fork: a dataset's or benchmark's worker process connects its own (a client remembers the
pid it was made in). A process working on one domain has one client. No GUI, no network, no
stepping: bodies are only placed and checked. (One client per geometry rather than one for all:
``performCollisionDetection`` works on every body of its client, so a second robot in the same
client doubled the cost of a check.)

Scene: the robot (the generated URDF of ``manip_robot``, fixed base, self-collision on with
parent-child pairs excluded), a floor box, the table (a box reaching below the floor, so its
pose's height is the table's height) and the obstacle box. Worlds of one geometry share the scene:
a query first moves table and obstacle to its world's poses (two calls, skipped when that world is
already in place), so a process holds one robot per geometry, not one per world.

Collision of one state: set all joints (one ``resetJointStatesMultiDof``), ``performCollisionDetection``,
then the robot's contacts (``getContactPoints(bodyA=robot)``: robot-environment and robot-robot); a
contact with distance < 0 (penetration) is a collision. States are checked one after another (pybullet
has no batched state query); a lock per scene serializes threads.
"""
from __future__ import annotations

import os
import tempfile
import threading
from dataclasses import dataclass

import numpy as np

from lego_core.domains.manip_robot import StickSpec, robot_urdf

FLOOR_HALF = (2.5, 2.5, 0.05)
#: the table box's half height: its top is at 2 * TABLE_HALF_HEIGHT + (pose z - TABLE_HALF_HEIGHT)
TABLE_HALF_HEIGHT = 0.5


@dataclass(frozen=True)
class SceneKey:
    stick: StickSpec
    table_half: tuple[float, float]  # half depth and half width of the table top
    obstacle_half: tuple[float, float, float]


_scenes: dict[SceneKey, "Scene"] = {}
_scenes_pid = os.getpid()
_scenes_lock = threading.Lock()


def scene(key: SceneKey) -> "Scene":
    """The scene of ``key`` in this process (its own DIRECT client, connected on first use)."""
    global _scenes_pid
    with _scenes_lock:
        if _scenes_pid != os.getpid():  # a forked child: the parent's clients are not ours
            _scenes.clear()
            _scenes_pid = os.getpid()
        sc = _scenes.get(key)
        if sc is None:
            sc = _scenes[key] = Scene(key)
        return sc


def _box(pb, cid: int, half, rgba, pos) -> int:
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(half), physicsClientId=cid)
    vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=list(half), rgbaColor=list(rgba), physicsClientId=cid)
    return pb.createMultiBody(0, col, vis, basePosition=list(pos), physicsClientId=cid)


class Scene:
    def __init__(self, key: SceneKey):
        import pybullet as pb

        cid = pb.connect(pb.DIRECT)
        self.pb, self.cid, self.key = pb, cid, key
        self.lock = threading.RLock()
        self.origin = np.zeros(3)
        with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
            f.write(robot_urdf(key.stick))
        try:
            flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
            self.robot = pb.loadURDF(f.name, basePosition=self.origin.tolist(), useFixedBase=True, flags=flags,
                                     physicsClientId=cid)
        finally:
            os.unlink(f.name)
        infos = [pb.getJointInfo(self.robot, j, physicsClientId=cid) for j in range(pb.getNumJoints(self.robot, physicsClientId=cid))]
        self.joint_indices = [i[0] for i in infos if i[2] != pb.JOINT_FIXED]
        self.link_names = [i[12].decode() for i in infos]
        self.lower = np.array([infos[j][8] for j in self.joint_indices])
        self.upper = np.array([infos[j][9] for j in self.joint_indices])
        self.floor = _box(pb, cid, FLOOR_HALF, (0.8, 0.8, 0.8, 1), self.origin - [0, 0, FLOOR_HALF[2]])
        tx, ty = key.table_half
        self.table = _box(pb, cid, (tx, ty, TABLE_HALF_HEIGHT), (0.55, 0.35, 0.2, 1), self.origin + [0, 0, -5])
        self.obstacle = _box(pb, cid, key.obstacle_half, (0.2, 0.4, 0.8, 1), self.origin + [0, 0, -5])
        # the base stands on the floor: that contact is not a collision
        pb.setCollisionFilterPair(self.robot, self.floor, -1, -1, 0, physicsClientId=cid)
        self._placed = None

    # -- world -------------------------------------------------------------------------------------
    def place(self, world_id, table_pose: np.ndarray, obstacle_pose: np.ndarray) -> None:
        """Move table and obstacle to 4x4 poses in the robot's base frame (no-op if already there)."""
        if self._placed == world_id:
            return
        for body, T in ((self.table, table_pose), (self.obstacle, obstacle_pose)):
            pos = (self.origin + T[:3, 3]).tolist()
            self.pb.resetBasePositionAndOrientation(body, pos, _quaternion(T[:3, :3]), physicsClientId=self.cid)
        self._placed = world_id

    # -- queries -----------------------------------------------------------------------------------
    def set_state(self, q) -> None:
        """Set the joints to q (a state, or its values as a list of 1-lists, which is what pybullet takes)."""
        values = q if isinstance(q, list) else np.asarray(q, dtype=float).reshape(-1, 1).tolist()
        self.pb.resetJointStatesMultiDof(self.robot, self.joint_indices, values, physicsClientId=self.cid)

    def in_collision(self, q) -> bool:
        """Whether the robot at q penetrates itself (parent-child pairs excluded), the floor, the table or the obstacle."""
        self.set_state(q)
        self.pb.performCollisionDetection(physicsClientId=self.cid)
        for c in self.pb.getContactPoints(bodyA=self.robot, physicsClientId=self.cid):
            if c[8] < 0.0:
                return True
        return False

    def states_free(self, world_id, table_pose, obstacle_pose, states: np.ndarray) -> np.ndarray:
        """bool[m]: states (m, dof) free of collision in the given world."""
        states = np.asarray(states, dtype=float)
        out = np.ones(len(states), dtype=bool)
        with self.lock:
            self.place(world_id, table_pose, obstacle_pose)
            for i, q in enumerate(states[:, :, None].tolist()):
                out[i] = not self.in_collision(q)
        return out

    def first_collision(self, world_id, table_pose, obstacle_pose, states: np.ndarray) -> int:
        """Index of the first state in ``states`` (in the given order) that collides, or -1."""
        with self.lock:
            self.place(world_id, table_pose, obstacle_pose)
            for i, q in enumerate(np.asarray(states, dtype=float)[:, :, None].tolist()):
                if self.in_collision(q):
                    return i
        return -1

    def contacts(self, world_id, table_pose, obstacle_pose, q) -> list[tuple[str, str, float]]:
        """(link of the robot, what it touches, distance) of each penetrating contact at q (for tests and messages)."""
        names = {-1: "base", **dict(enumerate(self.link_names))}
        other = {self.floor: "floor", self.table: "table", self.obstacle: "obstacle"}
        with self.lock:
            self.place(world_id, table_pose, obstacle_pose)
            self.set_state(q)
            self.pb.performCollisionDetection(physicsClientId=self.cid)
            return [(names[c[3]], other.get(c[2], "robot:" + names.get(c[4], "?")), float(c[8]))
                    for c in self.pb.getContactPoints(bodyA=self.robot, physicsClientId=self.cid) if c[8] < 0]

    def link_poses(self, q) -> np.ndarray:
        """(links, 4, 4) world frames (URDF link frames, relative to the robot base) of every link at q."""
        with self.lock:
            self.set_state(q)
            states = self.pb.getLinkStates(self.robot, list(range(len(self.link_names))), computeForwardKinematics=1,
                                           physicsClientId=self.cid)
        out = np.tile(np.eye(4), (len(states), 1, 1))
        for k, s in enumerate(states):
            out[k, :3, :3] = np.array(self.pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
            out[k, :3, 3] = np.asarray(s[4]) - self.origin
        return out


def _quaternion(R: np.ndarray) -> list[float]:
    """(x, y, z, w) of a rotation matrix (pybullet's order)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(R, float)).as_quat().tolist()
