"""LazySP (Dellin and Srinivasa 2016): search with unchecked edges assumed free, check the edges of
the candidate path, drop the invalid ones, repeat until the candidate is fully valid.

Inner search: ``"dijkstra"`` (default) runs scipy's C Dijkstra on a CSR matrix whose weights are
updated in place (invalid edges get +inf); ``"astar"`` is a pure-Python A* with the Euclidean
heuristic (admissible and consistent for Euclidean edge costs). Both return a shortest path of the
current graph, so the lazy loop and its result are the same; Dijkstra in C is several times faster
than the Python A* on the 500-node roadmaps we plan on (see scripts/bench_core.py), so it is the
default. Selector: ``"path"`` checks all unchecked edges of the candidate in one vectorized call
(LazySP's "expand" selector), ``"forward"`` only the first unchecked one, and ``"incident"``
(default) does what "path" does and, when it finds invalid edges, also checks every unchecked edge
at their endpoints in one further vectorized call. Collisions are spatially correlated, so this cuts
LazySP's iterations on wall worlds ~7x (160 -> 23 on 500-node small-gap roadmaps, 29 -> 11 ms
median; scripts/bench_core.py) while returning the same shortest path: it only checks more edges.
``"incident2"`` widens that to every unchecked edge at the endpoints *and their neighbours* (two
hops). That pays where an edge check is cheap next to an iteration (a C Dijkstra, two check calls
of ~90 us fixed cost each, numpy bookkeeping: ~0.3 ms): on the 2D wall worlds (exact box test,
~0.5 us an edge) it takes 16 -> 6 iterations and 4.6 -> 2.4 ms median per 500-node small-gap
query (2x the edges checked); on occupancy grids (~15 us an edge) it is 4x slower
(depot.yaml: 4.9 -> 21 ms). Measured with 40 queries each, min of 4 runs. The planner's
``lazy_selector="auto"`` picks between the two by domain.
"""
from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from lego_core.graphs.roadmap import INVALID, UNKNOWN, VALID, Roadmap
from lego_core.search.dijkstra import path_from_predecessors


SELECTORS = ("path", "forward", "incident", "incident2")


@dataclass
class SearchResult:
    success: bool
    path: np.ndarray | None  # vertex indices
    cost: float
    iterations: int = 0
    edges_checked: int = 0
    timed_out: bool = False
    time_s: float = 0.0
    collision_time_s: float = 0.0
    stats: dict = field(default_factory=dict)


class _SymmetricCsr:
    """Both directions of every edge in CSR order, with each entry's edge id.

    The CSR matrix is built once per search and its ``data`` updated in place when edges turn out
    invalid (+inf weight), so an iteration costs one C Dijkstra and a few vectorized look-ups.
    """

    def __init__(self, roadmap: Roadmap, weights: np.ndarray):
        n = roadmap.num_vertices
        e = roadmap.edges
        m = len(e)
        # scipy sorts the COO entries into CSR in C; data carries edge id + 1 (no duplicates exist).
        ids = np.arange(1, m + 1, dtype=np.float64)
        order = sparse.csr_matrix((np.concatenate([ids, ids]), (np.concatenate([e[:, 0], e[:, 1]]),
                                                                np.concatenate([e[:, 1], e[:, 0]]))), shape=(n, n))
        order.sort_indices()
        self.indptr = order.indptr.astype(np.int64)
        self.cols = order.indices.astype(np.int64)
        self.eid = order.data.astype(np.int64) - 1
        rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(self.indptr))
        self.key = rows * n + self.cols  # sorted, since CSR order is (row, col)
        self.n, self.m = n, m
        self.matrix = sparse.csr_matrix((weights[self.eid], order.indices.copy(), order.indptr.copy()), shape=(n, n))

    def set_infinite(self, edge_ids: np.ndarray) -> None:
        mask = np.zeros(self.m, dtype=bool)
        mask[edge_ids] = True
        self.matrix.data[mask[self.eid]] = np.inf

    def edges_of_path(self, path: np.ndarray) -> np.ndarray:
        return self.eid[np.searchsorted(self.key, path[:-1] * self.n + path[1:])]

    def _entries(self, vertices: np.ndarray) -> np.ndarray:
        """CSR positions of all entries in the rows of the given vertices."""
        starts = self.indptr[vertices]
        lens = self.indptr[vertices + 1] - starts
        total = int(lens.sum())
        # starts[k] .. starts[k] + lens[k] - 1 for every k, in one vectorized gather
        return np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(total)

    def incident(self, vertices: np.ndarray, hops: int = 1) -> np.ndarray:
        """Sorted ids of the edges at the given vertices (hops=2: and at their neighbours), each once."""
        vertices = np.asarray(vertices, dtype=np.int64)
        for _ in range(hops - 1):
            near = np.zeros(self.n, dtype=bool)
            near[vertices] = True
            near[self.cols[self._entries(vertices)]] = True
            vertices = np.flatnonzero(near)
        mask = np.zeros(self.m, dtype=bool)
        mask[self.eid[self._entries(vertices)]] = True
        return np.flatnonzero(mask)


def _astar(csr: _SymmetricCsr, weights: np.ndarray, vertices: np.ndarray, source: int, target: int):
    goal = vertices[target]
    h = np.linalg.norm(vertices - goal, axis=1)
    indptr, cols, eid = csr.indptr, csr.cols.tolist(), csr.eid.tolist()
    w = weights.tolist()
    g = {source: 0.0}
    parent = {source: -1}
    closed = set()
    heap = [(h[source], 0.0, source)]
    while heap:
        f, gu, u = heapq.heappop(heap)
        if u in closed:
            continue
        if u == target:
            path = [u]
            while parent[path[-1]] >= 0:
                path.append(parent[path[-1]])
            return np.array(path[::-1], dtype=np.int64), gu
        closed.add(u)
        for k in range(indptr[u], indptr[u + 1]):
            wk = w[eid[k]]
            if wk == np.inf:
                continue
            v = cols[k]
            gv = gu + wk
            if gv < g.get(v, np.inf):
                g[v] = gv
                parent[v] = u
                heapq.heappush(heap, (gv + h[v], gv, v))
    return None, float("inf")


def lazy_shortest_path(roadmap: Roadmap, domain, source: int, target: int, *, inner: str = "dijkstra",
                       selector: str = "incident", deadline: float | None = None,
                       max_iterations: int = 100_000) -> SearchResult:
    """Lazy shortest path from ``source`` to ``target``; edge results are stored in ``roadmap.status``.

    ``deadline`` is a ``time.perf_counter()`` value; past it the search stops with ``timed_out``.
    """
    if inner not in ("dijkstra", "astar"):
        raise ValueError(f"inner search must be 'dijkstra' or 'astar', got {inner!r}")
    if selector not in SELECTORS:
        raise ValueError(f"selector must be one of {', '.join(map(repr, SELECTORS))}, got {selector!r}")
    t0 = time.perf_counter()
    checked0 = roadmap.edges_checked
    weights = np.where(roadmap.status == INVALID, np.inf, roadmap.costs)
    csr = _SymmetricCsr(roadmap, weights)
    collision_time = 0.0
    iterations = 0

    def result(success, path, cost, timed_out=False):
        return SearchResult(success, path, cost, iterations, roadmap.edges_checked - checked0, timed_out,
                            time.perf_counter() - t0, collision_time)

    while iterations < max_iterations:
        if deadline is not None and time.perf_counter() > deadline:
            return result(False, None, float("inf"), timed_out=True)
        iterations += 1
        if inner == "dijkstra":
            dist, pred = dijkstra(csr.matrix, directed=True, indices=source, return_predecessors=True)
            path = path_from_predecessors(pred, source, target)
            cost = float(dist[target]) if path is not None else float("inf")
        else:
            path, cost = _astar(csr, weights, roadmap.vertices, source, target)
        if path is None:
            return result(False, None, float("inf"))
        eids = csr.edges_of_path(path)
        unknown = eids[roadmap.status[eids] == UNKNOWN]
        if len(unknown) == 0:
            return result(True, path, cost)
        to_check = unknown[:1] if selector == "forward" else unknown
        tc = time.perf_counter()
        roadmap.check_edges(domain, to_check)
        collision_time += time.perf_counter() - tc
        bad = to_check[roadmap.status[to_check] == INVALID]
        if selector in ("incident", "incident2") and len(bad):
            # Collisions are spatially correlated (a wall blocks all edges across it): also check
            # the unknown edges at the invalid edges' endpoints (and their neighbours'), in one call.
            near = csr.incident(np.unique(roadmap.edges[bad].ravel()), hops=2 if selector == "incident2" else 1)
            near = near[roadmap.status[near] == UNKNOWN]
            if len(near):
                tc = time.perf_counter()
                roadmap.check_edges(domain, near)
                collision_time += time.perf_counter() - tc
                bad = np.concatenate([bad, near[roadmap.status[near] == INVALID]])
        weights[bad] = np.inf
        csr.set_infinite(bad)
        if len(bad) == 0 and np.all(roadmap.status[eids] == VALID):
            return result(True, path, cost)
    return result(False, None, float("inf"))
