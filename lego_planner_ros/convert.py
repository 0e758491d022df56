"""Conversions between ROS messages and lego_core's numpy world, with the input checks a node needs.

No rclpy node here, only message types, so everything is testable without a running node.

Conventions:
  * poses are planar: x, y of the position and the yaw of the orientation; z, roll and pitch are
    ignored (they must still be finite);
  * a pose's quaternion must be normalized: | |q| - 1 | <= ``QUAT_TOL`` (1e-3), else INVALID_REQUEST.
    The all-zero quaternion is accepted and means "no orientation given": for a goal, the last pose
    of the path is then oriented along the path's last segment;
  * the map's float32 resolution is read back as the decimal it was written from (0.05, not
    0.0500000007), see ``resolution_from_float32``;
  * a pose's frame must be the map's frame; an empty frame_id means the map's frame (leading '/' of
    tf1 style names is ignored);
  * the path's poses: every vertex of the (shortcut) path, each segment split evenly so consecutive
    poses are at most ``spacing`` apart (corners are kept, so the poses never cut a corner the
    planner did not); each pose faces the next one; the last pose has the goal's orientation.
"""
from __future__ import annotations

import array
import math
from dataclasses import dataclass

import numpy as np

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from lego_planner_msgs.msg import PlanStats
from nav_msgs.msg import OccupancyGrid, Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from lego_core.errors import ErrorCode, PlanningError

QUAT_TOL = 1e-3
#: Largest map accepted (cells); 4000 x 4000 maps are the design target, this leaves headroom.
MAX_MAP_CELLS = 8000 * 8000
_UINT32_MAX = 2**32 - 1


# -- poses ---------------------------------------------------------------------------------------
def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def normalize_frame(frame_id: str) -> str:
    return frame_id.lstrip("/")


def check_frame(frame_id: str, expected: str, what: str) -> None:
    if frame_id and expected and normalize_frame(frame_id) != normalize_frame(expected):
        raise PlanningError(ErrorCode.WRONG_FRAME,
                            f"{what} is in frame '{frame_id}', but the map is in frame '{expected}'")


def pose_to_xy_yaw(pose_stamped: PoseStamped, what: str, expected_frame: str) -> tuple[np.ndarray, float | None]:
    """(xy, yaw or None) of a PoseStamped, or PlanningError(INVALID_REQUEST / WRONG_FRAME)."""
    p = pose_stamped.pose.position
    q = pose_stamped.pose.orientation
    pos = (p.x, p.y, p.z)
    quat = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in pos):
        raise PlanningError(ErrorCode.INVALID_REQUEST, f"{what} has non-finite coordinates {list(pos)}")
    if not all(math.isfinite(v) for v in quat):
        raise PlanningError(ErrorCode.INVALID_REQUEST, f"{what} has a non-finite orientation {list(quat)}")
    check_frame(pose_stamped.header.frame_id, expected_frame, what)
    norm = math.sqrt(sum(v * v for v in quat))
    if norm == 0.0:
        yaw = None  # no orientation given
    elif abs(norm - 1.0) > QUAT_TOL:
        raise PlanningError(ErrorCode.INVALID_REQUEST,
                            f"{what} has a non-normalized orientation quaternion (|q| = {norm:.6g})")
    else:
        yaw = yaw_from_quaternion(*quat)
    return np.array([p.x, p.y], dtype=float), yaw


# -- maps ----------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MapSnapshot:
    """One received map, immutable: the raw cells and their placement."""
    data: np.ndarray  # int8 (H, W), row 0 at the origin
    resolution: float
    origin: tuple[float, float, float]  # x, y, yaw
    frame_id: str
    stamp: Time
    seq: int = 0  # the node's count of received maps (1, 2, ...)

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    def describe(self) -> str:
        return (f"{self.width}x{self.height} cells at {self.resolution:g} m, origin "
                f"({self.origin[0]:g}, {self.origin[1]:g}), frame '{self.frame_id}'")


def resolution_from_float32(res: float) -> float:
    """The resolution the map was made with: OccupancyGrid carries it as a float32 (0.05 arrives as
    0.0500000007...), so take the shortest decimal that rounds to that float32 (0.05). The node's world
    is then the one lego_core builds from the map file itself (same inflation at exact multiples of
    the cell size, same map fingerprint for models trained on it)."""
    return float(np.format_float_positional(np.float32(res), unique=True, trim="0"))


def map_from_msg(msg: OccupancyGrid, default_frame: str = "map", seq: int = 0) -> MapSnapshot:
    """The map as an immutable snapshot; ValueError with the reason when it is malformed."""
    info = msg.info
    w, h = int(info.width), int(info.height)
    n = len(msg.data)
    if w <= 0 or h <= 0:
        raise ValueError(f"map is empty ({w} x {h} cells, {n} data values)")
    if n != w * h:
        raise ValueError(f"map data has {n} values but width*height = {w}*{h} = {w * h}")
    if w * h > MAX_MAP_CELLS:
        raise ValueError(f"map has {w * h} cells ({w} x {h}); at most {MAX_MAP_CELLS} are accepted")
    res = float(info.resolution)
    if not (math.isfinite(res) and res > 0):
        raise ValueError(f"map resolution must be a positive finite number, got {res}")
    res = resolution_from_float32(res)
    o = info.origin
    q = o.orientation
    vals = (o.position.x, o.position.y, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"map origin is not finite: {list(vals)}")
    yaw = 0.0 if (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0) else yaw_from_quaternion(q.x, q.y, q.z, q.w)
    if isinstance(msg.data, array.array) or isinstance(msg.data, (bytes, bytearray, memoryview)):
        data = np.frombuffer(msg.data, dtype=np.int8)
    else:
        data = np.asarray(msg.data, dtype=np.int16)
        if data.size and (data.min() < -128 or data.max() > 127):
            raise ValueError("map data values must be int8")
        data = data.astype(np.int8)
    data = data.reshape(h, w).copy()
    data.setflags(write=False)
    frame = msg.header.frame_id or default_frame
    stamp = Time(sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
    return MapSnapshot(data, res, (float(o.position.x), float(o.position.y), float(yaw)), frame, stamp, seq)


def map_to_msg(data: np.ndarray, resolution: float, origin=(0.0, 0.0, 0.0), frame_id: str = "map",
               stamp: Time | None = None) -> OccupancyGrid:
    """An OccupancyGrid of an int8 (H, W) array (row 0 at the origin) - for clients, tests and the demo."""
    data = np.ascontiguousarray(data, dtype=np.int8)
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.info.resolution = float(resolution)
    msg.info.width = int(data.shape[1])
    msg.info.height = int(data.shape[0])
    msg.info.origin.position.x = float(origin[0])
    msg.info.origin.position.y = float(origin[1])
    yaw = float(origin[2]) if len(origin) > 2 else 0.0
    msg.info.origin.orientation = quaternion_from_yaw(yaw)
    msg.data = array.array("b", data.tobytes())  # array.array('b') is assigned without a per-cell copy
    return msg


# -- paths ---------------------------------------------------------------------------------------
def densify_path(path: np.ndarray, spacing: float) -> np.ndarray:
    """The path's vertices with each segment split into equal pieces no longer than ``spacing``."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(path) == 0:
        return path
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12])
    path = path[keep]
    if len(path) == 1 or not (spacing > 0):
        return path
    seg = np.diff(path, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    pieces = np.maximum(np.ceil(lengths / spacing - 1e-9).astype(np.int64), 1)
    idx = np.repeat(np.arange(len(seg)), pieces)
    offsets = np.cumsum(pieces) - pieces
    t = (np.arange(int(pieces.sum())) - np.repeat(offsets, pieces)) / np.repeat(pieces, pieces)
    pts = path[idx] + t[:, None] * seg[idx]
    return np.vstack([pts, path[-1:]])


def path_yaws(points: np.ndarray, goal_yaw: float | None) -> np.ndarray:
    """Yaw of each pose: towards the next pose; the last one the goal's (or the last segment's)."""
    n = len(points)
    yaws = np.zeros(n)
    if n >= 2:
        d = np.diff(points, axis=0)
        yaws[:-1] = np.arctan2(d[:, 1], d[:, 0])
        yaws[-1] = yaws[-2]
    if n and goal_yaw is not None:
        yaws[-1] = goal_yaw
    return yaws


def _slots_of(cls) -> set:
    return set(getattr(cls, "__slots__", ()))


#: The generated message classes keep each field ``f`` in a slot ``_f`` (rosidl's Python generator);
#: when they do, ``path_to_msg`` fills the slots directly instead of running every constructor.
_DIRECT_POSES = (_slots_of(Point) >= {"_x", "_y", "_z", "_check_fields"}
                 and _slots_of(Quaternion) >= {"_x", "_y", "_z", "_w", "_check_fields"}
                 and _slots_of(Pose) >= {"_position", "_orientation", "_check_fields"}
                 and _slots_of(PoseStamped) >= {"_header", "_pose", "_check_fields"})


def _pose_stamped_list(header: Header, xy: list, qz: list, qw: list) -> list:
    """PoseStamped messages (sharing ``header``) at the given positions and yaw quaternions, equal to
    ones built by the constructors, which cost ~6x more (keyword parsing, a type assertion per
    field): 1201 poses (60 m at 0.05 m) 19 ms through the constructors, 3.4 ms by filling the slots
    (same process, load ~9; docs/measurements.md, "Node performance (session 5)")."""
    if not _DIRECT_POSES:
        out = []
        for (x, y), z, w in zip(xy, qz, qw):
            ps = PoseStamped()
            ps.header = header
            ps.pose.position.x, ps.pose.position.y = x, y
            ps.pose.orientation.z, ps.pose.orientation.w = z, w
            out.append(ps)
        return out
    check = PoseStamped()._check_fields  # what the constructors would set (ROS_PYTHON_CHECK_FIELDS)
    new_point, new_quat, new_pose, new_ps = Point.__new__, Quaternion.__new__, Pose.__new__, PoseStamped.__new__
    out = []
    append = out.append
    for (x, y), z, w in zip(xy, qz, qw):
        pt = new_point(Point)
        pt._x, pt._y, pt._z, pt._check_fields = x, y, 0.0, check
        q = new_quat(Quaternion)
        q._x, q._y, q._z, q._w, q._check_fields = 0.0, 0.0, z, w, check
        pose = new_pose(Pose)
        pose._position, pose._orientation, pose._check_fields = pt, q, check
        ps = new_ps(PoseStamped)
        ps._header, ps._pose, ps._check_fields = header, pose, check
        append(ps)
    return out


def path_to_msg(path: np.ndarray, header: Header, spacing: float, goal_yaw: float | None) -> Path:
    """nav_msgs/Path: the path's vertices, segments split so poses are at most ``spacing`` apart
    (Nav2's planners publish poses at about the costmap resolution, and controllers such as MPPI
    count poses in that unit), each facing the next; every pose shares ``header``."""
    msg = Path()
    msg.header = header
    pts = densify_path(path, spacing)
    half = 0.5 * path_yaws(pts, goal_yaw)
    msg.poses = _pose_stamped_list(header, pts.tolist(), np.sin(half).tolist(), np.cos(half).tolist())
    return msg


def path_from_msg(msg: Path) -> np.ndarray:
    return np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses], dtype=float).reshape(-1, 2)


# -- stats and durations ------------------------------------------------------------------------
def _u32(v) -> int:
    try:
        v = int(v)
    except (TypeError, ValueError, OverflowError):
        return 0
    return max(0, min(v, _UINT32_MAX))


def _f64(v, default=0.0) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return default


def stats_to_msg(stats: dict, sampler_label: str, snap: "MapSnapshot | None" = None) -> PlanStats:
    """PlanStats of a query's stats dict; ``snap``: the map it was planned on (seq and stamp)."""
    m = PlanStats()
    m.sampler = sampler_label
    if snap is not None:
        m.map_seq = _u32(snap.seq)
        m.map_stamp = snap.stamp
    for name in ("num_nodes", "num_edges", "num_learned_nodes", "num_halton_nodes", "edges_checked",
                 "search_iterations", "densify_rounds"):
        setattr(m, name, _u32(stats.get(name, 0)))
    m.sampling_time = _f64(stats.get("sampling_time", 0.0))
    m.search_time = _f64(stats.get("search_time", 0.0))
    m.path_cost = _f64(stats.get("path_cost", float("nan")), float("nan"))
    return m


def stats_to_dict(m: PlanStats) -> dict:
    """PlanStats as plain JSON-able values: NaN -> None, map_stamp -> seconds."""
    out = {}
    for name in m.get_fields_and_field_types():
        v = getattr(m, name)
        if isinstance(v, Time):
            v = v.sec + v.nanosec * 1e-9
        elif isinstance(v, float) and math.isnan(v):
            v = None
        out[name] = v
    return out


def duration_msg(seconds: float) -> Duration:
    seconds = max(0.0, float(seconds)) if math.isfinite(seconds) else 0.0
    sec = int(seconds)
    return Duration(sec=sec, nanosec=min(int(round((seconds - sec) * 1e9)), 999_999_999))


# -- roadmap markers ----------------------------------------------------------------------------
def _points(xy: np.ndarray, z: float = 0.0) -> list:
    return [Point(x=x, y=y, z=z) for x, y in np.asarray(xy, dtype=float).reshape(-1, 2).tolist()]


def roadmap_markers(roadmap, path: np.ndarray | None, header: Header, resolution: float,
                    max_edges: int = 20000) -> MarkerArray:
    """DELETEALL, then: learned (sampled) nodes (SPHERE_LIST, ns 'learned'), Halton nodes incl.
    densification (POINTS, 'halton'), the roadmap edges not known to be in collision (LINE_LIST,
    'edges', at most ``max_edges``), the path (LINE_STRIP, 'path'). Empty ones are left out.
    Sizes scale with the map resolution."""
    from lego_core.graphs.roadmap import INVALID, VertexKind

    out = MarkerArray()
    clear = Marker()
    clear.header = header
    clear.action = Marker.DELETEALL
    out.markers.append(clear)
    size = max(2.0 * resolution, 0.04)

    def marker(ns, mtype, scale, rgba, z=0.0):
        m = Marker()
        m.header = header
        m.ns = ns
        m.id = 0
        m.type = mtype
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.pose.position.z = z
        m.scale.x = m.scale.y = m.scale.z = scale
        m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
        m.frame_locked = False
        return m

    if roadmap is not None:
        kinds = np.asarray(roadmap.kinds)
        v = np.asarray(roadmap.vertices)
        learned = v[kinds == VertexKind.SAMPLED]
        halton = v[(kinds == VertexKind.HALTON) | (kinds == VertexKind.DENSIFY)]
        e = np.asarray(roadmap.edges)[np.asarray(roadmap.status) != INVALID][:max_edges]
        if len(learned):
            m = marker("learned", Marker.SPHERE_LIST, 2.0 * size, (1.0, 0.5, 0.05, 0.95), z=0.02)
            m.points = _points(learned)
            out.markers.append(m)
        if len(halton):
            m = marker("halton", Marker.POINTS, size, (0.12, 0.47, 0.71, 0.9), z=0.01)
            m.points = _points(halton)
            out.markers.append(m)
        if len(e):
            m = marker("edges", Marker.LINE_LIST, 0.25 * size, (0.5, 0.5, 0.5, 0.35))
            m.points = _points(v[e.reshape(-1)])
            out.markers.append(m)
    if path is not None and len(path) >= 2:
        m = marker("path", Marker.LINE_STRIP, 1.0 * size, (0.84, 0.15, 0.16, 1.0), z=0.03)
        m.points = _points(path)
        out.markers.append(m)
    return out
