"""The roadmap: vertices, undirected r-disc edges, and each edge's collision status.

Edges are stored once, as index pairs (i, j) with i < j, with their cost and a status
(``EdgeStatus``: UNKNOWN, VALID, INVALID). Lazy search fills the status in as it checks edges; the
status array is the edge cache of a world (``graphs.world.WorldRoadmaps`` keeps the roadmap of its
Halton vertices across queries). ``graph()`` gives the edges as the search graph type
(``graphs.csr.CsrGraph``), with the roadmap's edge ids.

Connection radius: ``default_radius`` is the PRM* radius of Karaman and Frazzoli as tightened by
Janson et al. (FMT*): r = gamma (log n / n)^(1/d) with gamma = 2 (1 + 1/d)^(1/d) (mu(X)/zeta_d)^(1/d)
scaled by ``gamma_scale`` (default 1.1, just above the asymptotic-optimality threshold), using the
bounds' volume for mu(X_free). For the LEGO offline graphs the dataset config instead fixes
r = 0.1 for both the 2000-node dense and the sparse unit-square graphs (``DatasetConfig``:
``dense_nodes`` 2000, ``sparse_nodes`` 350, the Halton share of the planner's default roadmap), as
the authors' code does: one radius for both is what makes the sparse graph a subgraph of the dense
one.
"""
from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from lego_core.graphs import nearest_pairs
from lego_core.graphs.csr import CsrGraph
from lego_core.domains.periodic import Periodicity
from lego_core.graphs.periodic import neighbour_tree


class EdgeStatus(IntEnum):
    """What is known of an edge's validity (the values stored in ``Roadmap.status``, int8)."""

    UNKNOWN = 0
    VALID = 1
    INVALID = -1


# The same values as plain ints: numpy compares an int8 array with an int ~5x faster than with an
# IntEnum member, and these comparisons sit in the lazy search's loop.
UNKNOWN, VALID, INVALID = int(EdgeStatus.UNKNOWN), int(EdgeStatus.VALID), int(EdgeStatus.INVALID)
# csgraph treats stored zeros as edges, but keep costs strictly positive anyway so duplicate
# vertices never create a zero-cost cycle.
_MIN_COST = 1e-12


class VertexKind(IntEnum):
    HALTON = 0
    SAMPLED = 1  # from the sampler (learned or classic)
    START = 2
    GOAL = 3
    DENSIFY = 4  # added by anytime densification


def default_radius(n: int, dim: int, volume: float = 1.0, gamma_scale: float = 1.1) -> float:
    n = max(int(n), 2)
    zeta = math.pi ** (dim / 2) / math.gamma(dim / 2 + 1)  # volume of the unit d-ball
    gamma = 2.0 * (1.0 + 1.0 / dim) ** (1.0 / dim) * (volume / zeta) ** (1.0 / dim)
    return gamma_scale * gamma * (math.log(n) / n) ** (1.0 / dim)


class Roadmap:
    def __init__(self, vertices: np.ndarray, edges: np.ndarray, costs: np.ndarray, radius: float,
                 kinds: np.ndarray | None = None, status: np.ndarray | None = None,
                 periodicity: Periodicity | None = None):
        self.vertices = np.asarray(vertices, dtype=float)
        self.edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.costs = np.maximum(np.asarray(costs, dtype=float), _MIN_COST)
        self.radius = float(radius)
        n = len(self.vertices)
        self.kinds = np.zeros(n, dtype=np.int8) if kinds is None else np.asarray(kinds, dtype=np.int8).copy()
        self.status = np.zeros(len(self.edges), dtype=np.int8) if status is None else np.asarray(status, np.int8).copy()
        self.edges_checked = 0  # collision checks this roadmap has performed
        # Optional KD-tree over the current vertices (index_vertices; a planner keeps one for its
        # Halton roadmap): add_vertices queries it instead of building one, while it covers them all.
        self._tree: cKDTree | None = None
        #: periodic coordinates of the space (a torus of joint angles), None: Euclidean. The r-disc
        #: rule measures distances with it (``graphs.periodic``).
        self.periodicity = periodicity

    # -- construction ----------------------------------------------------------------------------
    @classmethod
    def rdisc(cls, vertices: np.ndarray, radius: float, kinds=None, cost_fn=None,
              periodicity: Periodicity | None = None) -> "Roadmap":
        """All pairs closer than ``radius`` (KD-tree; across the seams of ``periodicity``), each edge once."""
        vertices = np.asarray(vertices, dtype=float)
        if len(vertices) > 1:
            pairs = neighbour_tree(vertices, periodicity).query_pairs(radius, output_type="ndarray").astype(np.int64)
        else:
            pairs = np.zeros((0, 2), dtype=np.int64)
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs
        costs = _costs(vertices, pairs, cost_fn)
        return cls(vertices, pairs, costs, radius, kinds=kinds, periodicity=periodicity)

    def copy(self) -> "Roadmap":
        rm = Roadmap(self.vertices.copy(), self.edges.copy(), self.costs.copy(), self.radius,
                     self.kinds, self.status, self.periodicity)
        rm._tree = self._tree  # immutable, and over the same vertices
        return rm

    def index_vertices(self, tree: cKDTree | None = None) -> cKDTree:
        """Keep a KD-tree over the current vertices (``tree``, if it is one over them, or a new one)
        for later ``add_vertices`` calls; returns it. Vertices added later are not in it: the next
        call after that builds a tree over all vertices as usual."""
        if tree is None or tree.n != self.num_vertices:
            tree = neighbour_tree(self.vertices, self.periodicity)
        self._tree = tree
        return tree

    def add_vertices(self, points: np.ndarray, kind: VertexKind | np.ndarray = VertexKind.SAMPLED, cost_fn=None,
                     radius: float | None = None, max_neighbours: int | None = None) -> np.ndarray:
        """Append vertices and connect them (to everything, and to each other) by the r-disc rule.

        ``kind``: one VertexKind for all points, or one per point. Returns the new vertices'
        indices. Existing edges, and their status, are untouched; the new edges are appended (new-old
        pairs, then new-new pairs, each edge once).

        ``max_neighbours`` k (None or 0: no limit): each new vertex joins only its k nearest old
        vertices and its k nearest other new vertices within the radius (a new-new pair is an edge
        when either end chose the other): the r-disc graph capped at k-nearest, for clustered
        points (a learned sampler's), where the r-disc rule gives each one dozens of short edges.
        """
        dim = self.vertices.shape[1] if self.vertices.ndim == 2 and self.vertices.shape[1] else np.shape(points)[-1]
        points = np.asarray(points, dtype=float).reshape(-1, dim)
        r = self.radius if radius is None else radius
        n_old = len(self.vertices)
        new_idx = np.arange(n_old, n_old + len(points))
        if len(points) == 0:
            return new_idx
        kinds = np.broadcast_to(np.asarray(kind, dtype=np.int8), (len(points),))
        if n_old == 0:
            self.vertices = np.zeros((0, dim))
        # Two queries (new x old against the old vertices' tree, which a planner keeps, and new x
        # new) give the same pairs as one query of the new points against all vertices: each pair's
        # distance is computed the same way (tests/unit/test_graphs.py compares them). With a kept
        # tree this skips building one over all vertices.
        parts_i, parts_j = [], []
        if max_neighbours and self.periodicity is None and nearest_pairs.available():
            pairs = nearest_pairs.capped_pairs(self.vertices, points, r, int(max_neighbours))
            parts_i, parts_j = [pairs[:, 0]], [pairs[:, 1]]
        else:
            new_tree = neighbour_tree(points, self.periodicity)
            old_tree = None
            if n_old:
                old_tree = self._tree if self._tree is not None and self._tree.n == n_old else neighbour_tree(self.vertices, self.periodicity)
            if max_neighbours:
                parts_i, parts_j = _nearest_pairs(points, n_old, new_tree, old_tree, r, int(max_neighbours))
            else:
                if old_tree is not None:
                    hits = new_tree.sparse_distance_matrix(old_tree, r, output_type="ndarray")
                    parts_i.append(hits["j"].astype(np.int64))  # old < new
                    parts_j.append(hits["i"].astype(np.int64) + n_old)
                if len(points) > 1:
                    hits = new_tree.sparse_distance_matrix(new_tree, r, output_type="ndarray")
                    keep = hits["j"] < hits["i"]  # each new-new pair once
                    parts_i.append(hits["j"][keep].astype(np.int64) + n_old)
                    parts_j.append(hits["i"][keep].astype(np.int64) + n_old)
        # (with output_type="ndarray", sparse_distance_matrix keeps zero distances: coincident
        # points get their edge; tests/unit/test_graphs.py checks it)
        if parts_i:
            new_edges = np.stack([np.concatenate(parts_i), np.concatenate(parts_j)], axis=1)
        else:
            new_edges = np.zeros((0, 2), dtype=np.int64)
        all_v = np.vstack([self.vertices, points]) if n_old else points
        self.vertices = all_v
        self.kinds = np.concatenate([self.kinds, kinds])
        self.edges = np.vstack([self.edges, new_edges])
        self.costs = np.concatenate([self.costs, np.maximum(_costs(all_v, new_edges, cost_fn), _MIN_COST)])
        self.status = np.concatenate([self.status, np.zeros(len(new_edges), dtype=np.int8)])
        return new_idx

    # -- queries ---------------------------------------------------------------------------------
    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    @property
    def num_edges(self) -> int:
        return len(self.edges)

    def check_edges(self, domain, edge_ids: np.ndarray) -> np.ndarray:
        """Collision-check the given edges whose status is UNKNOWN; returns their validity (bool)."""
        edge_ids = np.asarray(edge_ids, dtype=np.int64)
        todo = edge_ids[self.status[edge_ids] == UNKNOWN]
        if len(todo):
            a = self.vertices[self.edges[todo, 0]]
            b = self.vertices[self.edges[todo, 1]]
            ok = domain.edges_valid(a, b)
            self.status[todo] = np.where(ok, VALID, INVALID)
            self.edges_checked += len(todo)
        return self.status[edge_ids] == VALID

    def mark_surely_free(self, domain, edge_ids: np.ndarray) -> int:
        """Mark VALID those of the given UNKNOWN edges that the domain's cheap sufficient test
        (``Domain.edges_surely_free``) certifies, without a collision check (not counted in
        ``edges_checked``); returns how many."""
        edge_ids = np.asarray(edge_ids, dtype=np.int64)
        todo = edge_ids[self.status[edge_ids] == UNKNOWN]
        if len(todo) == 0:
            return 0
        ok = domain.edges_surely_free(self.vertices[self.edges[todo, 0]], self.vertices[self.edges[todo, 1]])
        if ok is None:
            return 0
        self.status[todo[ok]] = VALID
        return int(np.count_nonzero(ok))

    def check_all(self, domain) -> None:
        self.check_edges(domain, np.arange(self.num_edges))

    def graph(self, weights: np.ndarray | None = None) -> CsrGraph:
        """All edges (whatever their status) as a CsrGraph with the roadmap's edge ids; weights
        default to the costs."""
        return CsrGraph(self.num_vertices, self.edges, self.costs if weights is None else weights)

    def csgraph(self, mask: np.ndarray | None = None, weights: np.ndarray | None = None) -> sparse.csr_matrix:
        """Symmetric CSR adjacency of the edges selected by ``mask`` (default: not INVALID)."""
        if mask is None:
            mask = self.status != INVALID
        w = self.costs if weights is None else weights
        return CsrGraph(self.num_vertices, self.edges[mask], w[mask]).matrix

    def edge_ids_of_path(self, path: np.ndarray) -> np.ndarray:
        """Edge indices along a vertex path (ValueError if it uses a pair that is not an edge)."""
        try:
            return self.graph().path_edges(path)
        except ValueError:
            raise ValueError("path uses a pair of vertices that is not an edge of the roadmap") from None


def _nearest_pairs(points, n_old, new_tree, old_tree, r: float, k: int) -> tuple[list, list]:
    """``add_vertices``' pairs under ``max_neighbours`` k by KD-trees (periodic spaces, or without
    numba; ``graphs.nearest_pairs`` otherwise): (i parts, j parts), i < j, each edge once. Distances
    up to r inclusive, as the r-disc rule (``sparse_distance_matrix``) counts them."""
    bound = np.nextafter(r, np.inf)  # cKDTree.query keeps distances strictly below its bound
    m = len(points)
    parts_i, parts_j = [], []
    if old_tree is not None:
        _, near = old_tree.query(points, k=min(k, n_old), distance_upper_bound=bound)
        near = near.reshape(m, -1)
        ok = near < n_old  # missing neighbours come back as n_old
        parts_i.append(near[ok].astype(np.int64))
        parts_j.append(np.nonzero(ok)[0].astype(np.int64) + n_old)
    if m > 1:
        _, near = new_tree.query(points, k=min(k + 1, m), distance_upper_bound=bound)  # the point itself first
        near = near.reshape(m, -1)
        own = np.repeat(np.arange(m), near.shape[1]).reshape(m, -1)
        ok = (near < m) & (near != own)
        a, b = own[ok], near[ok]
        key = np.unique(np.minimum(a, b) * m + np.maximum(a, b))  # either end's choice, once
        parts_i.append(key // m + n_old)
        parts_j.append(key % m + n_old)
    return parts_i, parts_j


def _costs(vertices: np.ndarray, pairs: np.ndarray, cost_fn) -> np.ndarray:
    if len(pairs) == 0:
        return np.zeros(0)
    a, b = vertices[pairs[:, 0]], vertices[pairs[:, 1]]
    return cost_fn(a, b) if cost_fn is not None else np.linalg.norm(b - a, axis=1)
