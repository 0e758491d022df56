"""A compiled (numba) exact segment traversal of a boolean grid: ``BlockedGrid``'s edge test.

``segments_blocked(blocked, ua, ub)`` answers exactly as ``BlockedGrid._traverse`` for finite
segments in cell units: the same float operations (the parameters where the segment crosses cell
boundaries, clipped to [0, 1], sorted; the cell of each piece's midpoint; off the grid is
blocked), segment by segment, stopping at a segment's first blocked piece. The numpy traversal is
~40 array operations per call (0.1-0.3 ms however few the segments); a cold query makes a few such
calls, so on small batches this kernel is what ``BlockedGrid.segments_blocked`` uses
(docs/measurements.md, "Session 6: ingest and cold query").

Compiled with ``cache=True`` and loaded at import (see ``lego_core.search.grid_astar``);
``AVAILABLE`` is False without numba, and the numpy traversal is used.
"""
from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - depends on the installation
    numba = None

#: False when numba does not import; callers then use their numpy paths.
AVAILABLE = numba is not None
#: Cells: a segment passing this close to a cell corner passes through it (``strict_corners``).
CORNER_TOLERANCE = 1e-9


def _njit(fn):
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


@_njit
def _segments_blocked(blocked, ua, ub, strict_corners):  # pragma: no cover - compiled
    h, w = blocked.shape
    m = ua.shape[0]
    out = np.zeros(m, dtype=np.bool_)
    for s in range(m):
        ax, ay = ua[s, 0], ua[s, 1]
        if not (0.0 <= ax <= w and 0.0 <= ay <= h and 0.0 <= ub[s, 0] <= w and 0.0 <= ub[s, 1] <= h):
            out[s] = True  # an end off the grid's closed box: the piece at that end is off it too
            continue
        dx, dy = ub[s, 0] - ax, ub[s, 1] - ay
        fx = np.floor(min(ax, ub[s, 0])) + 1.0
        fy = np.floor(min(ay, ub[s, 1])) + 1.0
        nx = max(int(np.ceil(max(ax, ub[s, 0])) - fx), 0)
        ny = max(int(np.ceil(max(ay, ub[s, 1])) - fy), 0)
        t = np.empty(2 + nx + ny)
        t[0] = 0.0
        t[1] = 1.0
        for i in range(nx):
            t[2 + i] = ((fx + i) - ax) / dx
        for i in range(ny):
            t[2 + nx + i] = ((fy + i) - ay) / dy
        for i in range(t.shape[0]):
            t[i] = min(max(t[i], 0.0), 1.0)
        t.sort()
        length = np.sqrt(dx * dx + dy * dy)
        for i in range(t.shape[0] - 1):
            tm = 0.5 * (t[i] + t[i + 1])
            px = ax + tm * dx
            py = ay + tm * dy
            col = int(np.floor(px))
            row = int(np.floor(py))
            if row < 0 or row >= h or col < 0 or col >= w or blocked[row, col]:
                out[s] = True
                break
            if strict_corners and 0.0 < t[i] and t[i + 1] < 1.0 and (t[i + 1] - t[i]) * length <= CORNER_TOLERANCE:
                cx = int(np.rint(px))  # through (or within CORNER_TOLERANCE of) a cell corner:
                cy = int(np.rint(py))  # all four cells there count
                for rr in range(cy - 1, cy + 1):
                    for cc in range(cx - 1, cx + 1):
                        if rr < 0 or rr >= h or cc < 0 or cc >= w or blocked[rr, cc]:
                            out[s] = True
                if out[s]:
                    break
    return out


def segments_blocked(blocked: np.ndarray, ua: np.ndarray, ub: np.ndarray, strict_corners: bool = False) -> np.ndarray:
    """bool[m]: ``BlockedGrid._traverse``'s answer for finite segments ``ua[i]-ub[i]`` in cell units
    (``strict_corners``: also blocked when it passes within ``CORNER_TOLERANCE`` cells of a corner
    of a blocked cell, as ``_traverse(..., strict_corners=True)``)."""
    return _segments_blocked(np.ascontiguousarray(blocked, dtype=np.bool_),
                             np.ascontiguousarray(ua, dtype=np.float64), np.ascontiguousarray(ub, dtype=np.float64),
                             bool(strict_corners))


@_njit
def _clearance_bound(bound, points, ox, oy, res):  # pragma: no cover - compiled
    h, w = bound.shape
    out = np.full(points.shape[0], -np.inf)
    for i in range(points.shape[0]):
        px, py = (points[i, 0] - ox) / res, (points[i, 1] - oy) / res
        if 0.0 <= px < w and 0.0 <= py < h:  # False for NaN too
            out[i] = bound[int(np.floor(py)), int(np.floor(px))] * res
    return out


def clearance_bound(bound: np.ndarray, points: np.ndarray, origin, resolution: float) -> np.ndarray:
    """``BlockedGrid.clearance_bound``'s answer: ``bound`` (float32 (H, W), cells) at each point's
    cell, in metres; -inf off the grid or not finite (one pass instead of ~12 numpy calls, ~0.1 ms
    for a learned query's 152 points on the session-7 machine)."""
    return _clearance_bound(bound, np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
                            float(origin[0]), float(origin[1]), float(resolution))


def _warm() -> None:
    """Compile, or load from numba's cache, the kernel now (at import), not in a query."""
    blocked = np.zeros((3, 3), dtype=np.bool_)
    segments_blocked(blocked, np.zeros((1, 2)), np.ones((1, 2)))
    blocked.setflags(write=False)  # a BlockedGrid's array is read-only: another numba type
    segments_blocked(blocked, np.zeros((1, 2)), np.ones((1, 2)))
    segments_blocked(blocked, np.zeros((1, 2)), np.ones((1, 2)), strict_corners=True)
    bound = np.ones((3, 3), dtype=np.float32)
    bound.setflags(write=False)  # BlockedGrid's bound is read-only
    for writeable in (True, False):
        points = np.zeros((1, 2))
        points.setflags(write=writeable)
        clearance_bound(bound, points, (0.0, 0.0), 1.0)


if AVAILABLE:
    _warm()
