"""A compiled (numba) early-exit A* on a boolean grid: the cold grid query's search.

``astar8(blocked, s, g)``: a shortest path under ``grid_shortest_path``'s 8-connected moves (side
moves between free cells, a diagonal only when both side cells are free; lengths 1 and sqrt(2)),
with the octile distance as heuristic (consistent for these moves), so its cost is the grid
optimum; ties in f go to the larger g (deeper first), which expands fewer cells.

Why compiled code of our own: no library has an early-exit 8-connected search with that corner
rule (skimage's MCP allows corner cuts; scipy's Dijkstra has no target), and the numpy stand-in,
a coarse MCP search and a Dijkstra on the fine cells of its corridor
(``grid_search.corridor_grid_path``), is several numpy/scipy calls of 0.1-0.5 ms each. On
bench_cold's queries the A* took 0.41 ms median against 2.56 ms for the corridor search
(docs/measurements.md, "Session 6: ingest and cold query").

Compiled with ``cache=True`` (the machine code is kept beside this file, or in numba's user cache
directory) and loaded when this module is imported, so no query pays the JIT: importing costs
~0.3-0.5 s for numba itself and ~0.45 s to load the cached kernel (seconds to compile it the first
time on a machine). ``AVAILABLE`` is False without numba; ``cold_grid_path`` then uses the corridors.
"""
from __future__ import annotations

import numpy as np

from lego_core.compiled import njit as _njit, numba

#: False when numba does not import; callers then use their numpy paths.
AVAILABLE = numba is not None


@_njit
def _astar8(blocked, sr, sc, gr, gc):  # pragma: no cover - compiled
    h, w = blocked.shape
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hn = np.empty(cap, dtype=np.int64)
    sq2 = np.sqrt(2.0)
    src = sr * w + sc
    dst = gr * w + gc
    g[src] = 0.0
    a0 = abs(sr - gr)
    b0 = abs(sc - gc)
    hf[0] = max(a0, b0) + (sq2 - 1.0) * min(a0, b0)
    hg[0] = 0.0
    hn[0] = src
    size = 1
    drs = np.array([-1, 1, 0, 0, -1, -1, 1, 1])
    dcs = np.array([0, 0, -1, 1, -1, 1, -1, 1])
    found = False
    while size > 0:
        u = hn[0]  # pop the least f (ties: the larger g, deeper first)
        size -= 1
        if size > 0:
            lf = hf[size]
            lg = hg[size]
            ln = hn[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                r = c + 1
                if r < size and (hf[r] < hf[c] or (hf[r] == hf[c] and hg[r] > hg[c])):
                    c = r
                if hf[c] < lf or (hf[c] == lf and hg[c] > lg):
                    hf[i] = hf[c]
                    hg[i] = hg[c]
                    hn[i] = hn[c]
                    i = c
                else:
                    break
            hf[i] = lf
            hg[i] = lg
            hn[i] = ln
        if closed[u]:
            continue
        closed[u] = True
        if u == dst:
            found = True
            break
        ur = u // w
        uc = u - ur * w
        gu = g[u]
        for k in range(8):
            vr = ur + drs[k]
            vc = uc + dcs[k]
            if vr < 0 or vr >= h or vc < 0 or vc >= w or blocked[vr, vc]:
                continue
            if k >= 4:
                if blocked[ur, vc] or blocked[vr, uc]:
                    continue
                step = sq2
            else:
                step = 1.0
            v = vr * w + vc
            if closed[v]:
                continue
            nv = gu + step
            if nv < g[v]:
                g[v] = nv
                parent[v] = u
                a = abs(vr - gr)
                b = abs(vc - gc)
                fv = nv + max(a, b) + (sq2 - 1.0) * min(a, b)
                if size == cap:
                    cap *= 2
                    hf2 = np.empty(cap)
                    hg2 = np.empty(cap)
                    hn2 = np.empty(cap, dtype=np.int64)
                    hf2[:size] = hf[:size]
                    hg2[:size] = hg[:size]
                    hn2[:size] = hn[:size]
                    hf = hf2
                    hg = hg2
                    hn = hn2
                i = size
                size += 1
                while i > 0:
                    p = (i - 1) // 2
                    if fv < hf[p] or (fv == hf[p] and nv > hg[p]):
                        hf[i] = hf[p]
                        hg[i] = hg[p]
                        hn[i] = hn[p]
                        i = p
                    else:
                        break
                hf[i] = fv
                hg[i] = nv
                hn[i] = v
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    count = 1
    v = dst
    while v != src:
        v = parent[v]
        count += 1
    out = np.empty((count, 2), dtype=np.int64)
    v = dst
    for i in range(count - 1, -1, -1):
        out[i, 0] = v // w
        out[i, 1] = v - (v // w) * w
        v = parent[v]
    return out


def astar8(blocked: np.ndarray, s: tuple[int, int], g: tuple[int, int]) -> np.ndarray | None:
    """(k, 2) int cells of a shortest 8-connected path from free cell ``s`` to free cell ``g``
    (both ends included), or None when there is none."""
    cells = _astar8(np.ascontiguousarray(blocked, dtype=np.bool_), int(s[0]), int(s[1]), int(g[0]), int(g[1]))
    return cells if len(cells) else None


def _warm() -> None:
    """Compile, or load from numba's cache, the kernel now (at import), not in a query."""
    blocked = np.zeros((3, 3), dtype=np.bool_)
    astar8(blocked, (0, 0), (2, 2))
    blocked.setflags(write=False)  # a BlockedGrid's array is read-only: another numba type
    astar8(blocked, (0, 0), (2, 2))


if AVAILABLE:
    _warm()
