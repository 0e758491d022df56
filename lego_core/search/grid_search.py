"""Shortest paths on the inflated grid of an occupancy domain: the yardstick and judge for 2D maps.

``grid_shortest_path(domain, start, goal)`` moves between the centres of free cells of
``domain.grid`` (the obstacle grid inflated by the robot radius; outside the map is blocked), 8- or
16-connected, and returns the path in world coordinates, start and goal included, with its length.
The "grid optimum" of a query is that length.

Moves: 8-connected takes the 4 side and 4 diagonal neighbours, a diagonal only when both side cells
it passes between are free (the domain's exact segment test rejects some segments through the
corner of a blocked cell: it counts the corner point as part of one of the four cells there).
16-connected adds the 8 knight moves (1, 2), each only when the 2 further cells its segment passes
through are free. Every move is a straight segment the domain accepts, so the path is valid.

Implementation: scipy's C Dijkstra (``scipy.sparse.csgraph.dijkstra``, single source, whole
component) on a CSR cell graph built once per domain object with vectorized masks and cached.
Chosen by measurement over scikit-image's ``MCP_Geometric`` (Cython Dijkstra that stops at the
goal): on 1024 x 1024 mazes the full scipy search took 0.11-0.19 s a query, MCP 0.02-0.23 s, and
MCP's moves are a cell cost, so it cannot forbid the corner cuts the domain rejects (its paths were
10 % shorter than a valid path on a 2-cell maze). ``mcp_shortest_cost`` keeps MCP as a timing
reference (early exit, corner cuts allowed: a lower bound on the cost). Figures:
docs/measurements.md, "Maps: mazes, rooms, caves".

One-off paths on a map seen for the first time (the planner's cold answer), where building the
whole cell graph (``grid_shortest_path``: its CSR build and whole-component Dijkstra pay off only
over many queries on one map) costs more than the query: ``cold_grid_path`` tries the straight
segment, then ``corridor_grid_path`` (an early-exit search on a coarse grid, then the exact cell
graph of only the fine cells near the coarse path), then ``early_exit_grid_path`` (MCP's early-exit
4-connected search on the whole fine grid). Each returns straight runs merged into single
segments (start, the cells where the direction changes, goal). With numba installed the
corridors are replaced by ``astar_grid_path``, a compiled early-exit A* with the same moves
(``search.grid_astar``): exact, and 6x faster than the corridor search on 200 x 200 maps.
"""
from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from lego_core.search import grid_astar

CONNECTIVITIES = (8, 16)


@dataclass
class GridPath:
    success: bool
    path: np.ndarray  # (k, 2) world coordinates: start, cell centres, goal; empty on failure
    cost: float  # metres (inf on failure)
    cells: np.ndarray  # (k - 2, 2) int (row, col) of the cell centres visited
    message: str = ""


def _fail(message: str) -> GridPath:
    return GridPath(False, np.zeros((0, 2)), float("inf"), np.zeros((0, 2), dtype=np.int64), message)


class _GridCache:
    """Per-domain search structures (the MCP object holds per-search state: one lock each)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.mcp = None
        self.mcp_sides = None  # 4-connected, for early_exit_grid_path
        self.graphs: dict[int, sparse.csr_matrix] = {}  # connectivity -> cell graph


_caches: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_caches_lock = threading.Lock()


def _cache(domain) -> _GridCache:
    with _caches_lock:
        c = _caches.get(domain)
        if c is None:
            c = _caches[domain] = _GridCache()
        return c


def _moves(connectivity: int) -> list[tuple[int, int, list[tuple[int, int]]]]:
    """(dr, dc, cells besides its two ends that must be free for the move)."""
    moves = [(dr, dc, [(dr, 0), (0, dc)] if dr and dc else [])
             for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]
    if connectivity == 8:
        return moves
    for dr, dc in ((1, 2), (2, 1)):
        for sr in (-1, 1):
            for sc in (-1, 1):
                a, b = dr * sr, dc * sc
                # the segment (0,0)->(a,b) crosses the two cells next to its midpoint
                if abs(a) == 2:
                    mids = [(a // 2, 0), (a // 2, b)]
                else:
                    mids = [(0, b // 2), (a, b // 2)]
                moves.append((a, b, mids))
    return moves


def cell_graph(blocked: np.ndarray, connectivity: int = 8) -> sparse.csr_matrix:
    """CSR graph over all cells (index row * W + col) with an edge for every allowed move between
    free cells, weighted by its length in cells."""
    h, w = blocked.shape
    free = ~blocked
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, lens = [], [], []
    pad = 2
    fp = np.pad(free, pad, constant_values=False)
    for dr, dc, mids in _moves(connectivity):
        ok = free & fp[pad + dr:pad + dr + h, pad + dc:pad + dc + w]
        for mr, mc in mids:
            ok &= fp[pad + mr:pad + mr + h, pad + mc:pad + mc + w]
        r, c = np.nonzero(ok)
        rows.append(idx[r, c])
        cols.append(idx[r + dr, c + dc])
        lens.append(np.full(len(r), np.hypot(dr, dc)))
    return sparse.csr_matrix((np.concatenate(lens), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(h * w, h * w))


def grid_shortest_path(domain, start, goal, connectivity: int = 8) -> GridPath:
    """Shortest 8- (or 16-) connected path between the cells of ``start`` and ``goal`` on the
    domain's inflated grid, as world coordinates from ``start`` to ``goal``. Fails (success False,
    cost inf, a message) when start or goal is blocked or no path exists."""
    if connectivity not in CONNECTIVITIES:
        raise ValueError(f"connectivity must be one of {CONNECTIVITIES}, got {connectivity}")
    grid = domain.grid
    start = np.asarray(start, dtype=float).reshape(2)
    goal = np.asarray(goal, dtype=float).reshape(2)
    blocked = grid.points_blocked(np.stack([start, goal]))
    if blocked[0]:
        return _fail(f"start {start.tolist()} is blocked or outside the map")
    if blocked[1]:
        return _fail(f"goal {goal.tolist()} is blocked or outside the map")
    (rs, rg), (cs, cg) = grid.cells_of(np.stack([start, goal]))
    s, g = (int(rs), int(cs)), (int(rg), int(cg))
    cells = _cell_path(_cache(domain), grid.blocked, s, g, connectivity)
    if cells is None:
        return _fail(f"no grid path from {start.tolist()} to {goal.tolist()}")
    centres = grid.cell_centers(cells[:, 0], cells[:, 1])
    path = np.vstack([start, centres, goal])
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return GridPath(True, path, cost, cells)


def mcp_shortest_cost(domain, start, goal) -> float:
    """Cost (metres, between cell centres) of skimage ``MCP_Geometric``'s 8-connected path with corner
    cuts allowed: a timing reference for an early-exit grid search and a lower bound on
    ``grid_shortest_path``'s cell-to-cell cost. inf when blocked or unreachable."""
    from skimage.graph import MCP_Geometric

    grid = domain.grid
    pts = np.stack([np.asarray(start, float).reshape(2), np.asarray(goal, float).reshape(2)])
    if grid.points_blocked(pts).any():
        return float("inf")
    (rs, rg), (cs, cg) = grid.cells_of(pts)
    cache = _cache(domain)
    with cache.lock:
        if cache.mcp is None:
            cache.mcp = MCP_Geometric(np.where(grid.blocked, np.inf, 1.0), fully_connected=True)
        cum, _ = cache.mcp.find_costs([(int(rs), int(cs))], [(int(rg), int(cg))], find_all_ends=True)
        return float(cum[int(rg), int(cg)]) * grid.resolution


def early_exit_grid_path(domain, start, goal) -> GridPath:
    """A 4-connected path from ``start`` to ``goal`` through free cells of the domain's inflated
    grid: skimage ``MCP_Geometric`` stopping at the goal's cell. 4-connected because a side move
    between two free cells is always a segment the domain accepts, while a diagonal past a blocked
    side cell may not be; and two cells joined by ``grid_shortest_path``'s moves are joined by side
    moves too, so it fails only where that fails. The staircase it returns is for shortcutting.
    ``cells``: every cell visited."""
    from skimage.graph import MCP_Geometric

    grid = domain.grid
    pts = np.stack([np.asarray(start, float).reshape(2), np.asarray(goal, float).reshape(2)])
    if grid.points_blocked(pts).any():
        return _fail(f"start {pts[0].tolist()} or goal {pts[1].tolist()} is blocked or outside the map")
    (rs, rg), (cs, cg) = grid.cells_of(pts)
    cache = _cache(domain)
    with cache.lock:  # the MCP object holds the search's state
        if cache.mcp_sides is None:
            cache.mcp_sides = MCP_Geometric(np.where(grid.blocked, np.inf, 1.0), fully_connected=False)
        cache.mcp_sides.find_costs([(int(rs), int(cs))], [(int(rg), int(cg))], find_all_ends=True)
        try:
            cells = np.asarray(cache.mcp_sides.traceback((int(rg), int(cg))), dtype=np.int64).reshape(-1, 2)
        except ValueError:  # skimage: "no minimum-cost path was found"
            return _fail(f"no grid path from {pts[0].tolist()} to {pts[1].tolist()}")
    path = np.vstack([pts[0], grid.cell_centers(*_turning_cells(cells).T), pts[1]])
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return GridPath(True, path, cost, cells)


#: corridor_grid_path's coarse cells: COARSE_FACTOR x COARSE_FACTOR fine cells each.
COARSE_FACTOR = 2
#: cold_grid_path's corridors, coarsest first: on bench_cold's 200 x 200 maps a 4x-coarser corridor
#: holds a fine path for 69 % of the queries in 1.0 ms median, the 2x one for 89 % in 1.9 ms (its
#: coarse search on 4x the cells), so 4x then 2x answers most queries in about half the time;
#: docs/measurements.md, "Session 6: ingest and cold query".
COLD_CORRIDOR_FACTORS = (4, 2)


def corridor_grid_path(domain, start, goal, factor: int = COARSE_FACTOR, margin: int = 1) -> GridPath:
    """An 8-connected grid path (the moves of ``grid_shortest_path``) from ``start`` to ``goal``
    found in two levels: skimage ``MCP_Geometric``'s early-exit search on a coarse grid whose cell
    (``factor`` x ``factor`` fine cells) is free when any of its fine cells is (so every fine path
    has a coarse image), then the exact Dijkstra of ``grid_shortest_path`` on only the free fine
    cells within ``margin`` coarse cells of the coarse path (a cropped cell graph). Shortest within
    that corridor, not always on the whole grid. Fails (a message) when the corridor holds no fine
    path: a coarse cell free by one fine cell can join passages that do not meet."""
    from skimage.graph import MCP_Geometric

    grid = domain.grid
    pts = np.stack([np.asarray(start, float).reshape(2), np.asarray(goal, float).reshape(2)])
    if grid.points_blocked(pts).any():
        return _fail(f"start {pts[0].tolist()} or goal {pts[1].tolist()} is blocked or outside the map")
    (rs, rg), (cs, cg) = grid.cells_of(pts)
    s, g = (int(rs), int(cs)), (int(rg), int(cg))
    blocked = grid.blocked
    h, w = blocked.shape
    hc, wc = -(-h // factor), -(-w // factor)
    coarse_blocked = _coarsen(blocked, factor)
    mcp = MCP_Geometric(np.where(coarse_blocked, np.inf, 1.0), fully_connected=True)
    cs_, cg_ = (s[0] // factor, s[1] // factor), (g[0] // factor, g[1] // factor)
    mcp.find_costs([cs_], [cg_], find_all_ends=True)
    try:
        coarse = np.asarray(mcp.traceback(cg_), dtype=np.int64).reshape(-1, 2)
    except ValueError:
        return _fail(f"no coarse grid path from {pts[0].tolist()} to {pts[1].tolist()}")
    clo = np.maximum(coarse.min(axis=0) - margin, 0)  # the coarse bounding box of the corridor
    chi = np.minimum(coarse.max(axis=0) + margin + 1, (hc, wc))
    lo, hi = clo * factor, np.minimum(chi * factor, (h, w))
    span = chi - clo
    band = np.zeros((span[0] + 2 * margin, span[1] + 2 * margin), dtype=bool)  # coarse cells near the path
    rel = coarse - clo
    for dr in range(2 * margin + 1):
        for dc in range(2 * margin + 1):
            band[rel[:, 0] + dr, rel[:, 1] + dc] = True
    band = band[margin:margin + span[0], margin:margin + span[1]]
    near = np.repeat(np.repeat(band, factor, axis=0), factor, axis=1)[:hi[0] - lo[0], :hi[1] - lo[1]]
    sub = blocked[lo[0]:hi[0], lo[1]:hi[1]] | ~near
    cells = _free_cell_path(sub, (s[0] - lo[0], s[1] - lo[1]), (g[0] - lo[0], g[1] - lo[1]))
    if cells is None:
        return _fail(f"the coarse corridor from {pts[0].tolist()} to {pts[1].tolist()} holds no grid path")
    cells = cells + lo
    path = np.vstack([pts[0], grid.cell_centers(*_turning_cells(cells).T), pts[1]])
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return GridPath(True, path, cost, cells)


def astar_grid_path(domain, start, goal) -> GridPath:
    """``grid_shortest_path``'s optimum (8-connected, no corner cuts) by the compiled early-exit A*
    (``search.grid_astar``; numba required), straight runs merged as in ``corridor_grid_path``."""
    grid = domain.grid
    pts = np.stack([np.asarray(start, float).reshape(2), np.asarray(goal, float).reshape(2)])
    if grid.points_blocked(pts).any():
        return _fail(f"start {pts[0].tolist()} or goal {pts[1].tolist()} is blocked or outside the map")
    (rs, rg), (cs, cg) = grid.cells_of(pts)
    cells = grid_astar.astar8(grid.blocked, (int(rs), int(cs)), (int(rg), int(cg)))
    if cells is None:
        return _fail(f"no grid path from {pts[0].tolist()} to {pts[1].tolist()}")
    path = np.vstack([pts[0], grid.cell_centers(*_turning_cells(cells).T), pts[1]])
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return GridPath(True, path, cost, cells)


def cold_grid_path(domain, start, goal) -> GridPath:
    """A valid grid path for a map's first query, cheapest first: start alone when it is the goal,
    the straight segment when the grid's strict-corner test accepts it (which implies the domain's
    edge test; ``cells`` empty for both), else
    ``astar_grid_path`` when numba is installed (its failure is final: the A* is exact), else
    ``corridor_grid_path`` with each of ``COLD_CORRIDOR_FACTORS``, else ``early_exit_grid_path``;
    the last one's failure when all fail."""
    pts = np.stack([np.asarray(start, float).reshape(2), np.asarray(goal, float).reshape(2)])
    if np.array_equal(pts[0], pts[1]) and not domain.grid.points_blocked(pts[:1])[0]:
        return GridPath(True, pts[:1], 0.0, np.zeros((0, 2), dtype=np.int64))
    if not domain.grid.segments_blocked(pts[:1], pts[1:], strict_corners=True)[0]:  # implies edges_valid
        return GridPath(True, pts, float(np.linalg.norm(pts[1] - pts[0])), np.zeros((0, 2), dtype=np.int64))
    if grid_astar.AVAILABLE:
        return astar_grid_path(domain, pts[0], pts[1])
    for factor in COLD_CORRIDOR_FACTORS:
        found = corridor_grid_path(domain, pts[0], pts[1], factor=factor)
        if found.success:
            return found
    return early_exit_grid_path(domain, pts[0], pts[1])


def _turning_cells(cells: np.ndarray) -> np.ndarray:
    """The first and last cell and every cell where the step direction changes."""
    if len(cells) <= 2:
        return cells
    step = np.diff(cells, axis=0)
    turns = (step[1:] != step[:-1]).any(axis=1)
    keep = np.concatenate([[True], turns, [True]])
    return cells[keep]


def _coarsen(blocked: np.ndarray, factor: int) -> np.ndarray:
    """bool (ceil(H / factor), ceil(W / factor)): a coarse cell is blocked when all its fine cells
    are (cells beyond the grid count as blocked)."""
    h, w = blocked.shape
    hc, wc = -(-h // factor), -(-w // factor)
    if h % factor or w % factor:
        padded = np.ones((hc * factor, wc * factor), dtype=bool)
        padded[:h, :w] = blocked
    else:
        padded = blocked
    out = padded[0::factor, 0::factor].copy()
    for i in range(factor):
        for j in range(factor):
            if i or j:
                out &= padded[i::factor, j::factor]
    return out


def _free_cell_path(blocked: np.ndarray, s, g) -> np.ndarray | None:
    """(k, 2) cells of a shortest 8-connected path (``grid_shortest_path``'s moves) from cell ``s``
    to cell ``g`` (both free), or None: Dijkstra on a graph of only the free cells (a corridor's
    bounding box is mostly blocked: ~15 % of its cells free on 200 x 200 maps)."""
    h, w = blocked.shape
    wp = w + 2
    free = np.zeros((h + 2, wp), dtype=bool)  # a blocked border: every neighbour index is inside
    free[1:-1, 1:-1] = ~blocked
    free = free.ravel()
    flat = np.flatnonzero(free)
    n = len(flat)
    ids = np.full(free.size, -1, dtype=np.int64)
    ids[flat] = np.arange(n)
    moves = _moves(8)
    step = np.array([dr * wp + dc for dr, dc, _ in moves])
    side_r = np.array([dr * wp if dc else 0 for dr, dc, _ in moves])  # 0: the cell itself (free)
    side_c = np.array([dc if dr else 0 for dr, dc, _ in moves])
    base = flat[:, None]
    ok = free[base + step] & free[base + side_r] & free[base + side_c]  # (n, 8), all moves at once
    src, move = np.nonzero(ok)  # row-major: sources ascending
    dst = ids[flat[src] + step[move]]
    length = np.array([np.hypot(dr, dc) for dr, dc, _ in moves])[move]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))])
    graph = sparse.csr_matrix((length, dst, indptr), shape=(n, n))
    src, dst = int(ids[(s[0] + 1) * wp + s[1] + 1]), int(ids[(g[0] + 1) * wp + g[1] + 1])
    nodes = _dijkstra_nodes(graph, src, dst)
    if nodes is None:
        return None
    cells = flat[nodes]
    return np.stack([cells // wp - 1, cells % wp - 1], axis=1)


def _dijkstra_nodes(graph: sparse.csr_matrix, src: int, dst: int) -> np.ndarray | None:
    """The node ids of a shortest ``src`` -> ``dst`` path of ``graph`` (scipy Dijkstra), or None."""
    dist, pred = dijkstra(graph, directed=True, indices=src, return_predecessors=True)
    if not np.isfinite(dist[dst]):
        return None
    out = [dst]
    while out[-1] != src:
        out.append(int(pred[out[-1]]))
    return np.array(out[::-1], dtype=np.int64)


def _cell_path(cache: _GridCache, blocked: np.ndarray, s, g, connectivity: int) -> np.ndarray | None:
    with cache.lock:
        graph = cache.graphs.get(connectivity)
        if graph is None:
            graph = cache.graphs[connectivity] = cell_graph(blocked, connectivity)
    w = blocked.shape[1]
    src, dst = s[0] * w + s[1], g[0] * w + g[1]
    flat = _dijkstra_nodes(graph, src, dst)
    if flat is None:
        return None
    return np.stack([flat // w, flat % w], axis=1)
