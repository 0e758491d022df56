"""Halton sequences and r-disc roadmaps."""
import numpy as np
import pytest
from scipy.spatial.distance import cdist

from lego_core.graphs import CsrGraph, Roadmap, VertexKind, default_radius, halton_points


def test_halton_prefix_bounds_and_seed():
    lo, hi = np.array([-2.0, 1.0]), np.array([3.0, 4.0])
    dense = halton_points(2000, lo, hi, seed=5)
    assert np.array_equal(halton_points(200, lo, hi, seed=5), dense[:200])  # sparse graph = prefix
    assert np.array_equal(halton_points(100, lo, hi, seed=5, skip=200), dense[200:300])
    assert (dense >= lo).all() and (dense <= hi).all()
    assert not np.array_equal(halton_points(10, lo, hi, seed=6), dense[:10])
    # low discrepancy: every cell of a 10x10 grid of the box gets points
    cells = np.floor((dense - lo) / (hi - lo) * 10).astype(int)
    assert len({tuple(c) for c in cells}) == 100


def test_cached_halton_points_equal_a_fresh_engine():
    """halton_points serves slices of a cached, growing sequence: bit-identical to a new engine."""
    from scipy.stats import qmc

    from lego_core.graphs import halton as halton_module

    lo, hi = np.array([-2.0, 1.0]), np.array([3.0, 4.0])

    def fresh(n, seed, skip=0):
        engine = qmc.Halton(d=2, scramble=True, seed=np.random.default_rng(seed))
        if skip:
            engine.fast_forward(skip)
        return qmc.scale(engine.random(n), lo, hi)

    for n, skip in [(10, 0), (500, 0), (300, 1000), (2000, 0), (5, 3000), (1, 0)]:  # grows in steps
        assert np.array_equal(halton_points(n, lo, hi, seed=11, skip=skip), fresh(n, 11, skip)), (n, skip)
    past = halton_module._MAX_CACHED_POINTS  # past the cache's length: generated directly
    assert np.array_equal(halton_points(3, lo, hi, seed=11, skip=past - 1), fresh(3, 11, past - 1))
    out = halton_points(5, lo, hi, seed=11)
    out[:] = 0.0  # the result is the caller's: writing to it does not touch the cache
    assert np.array_equal(halton_points(5, lo, hi, seed=11), fresh(5, 11))
    assert np.array_equal(halton_points(4, [0, 0, 0], [1, 2, 3], seed=11), qmc.scale(
        qmc.Halton(d=3, scramble=True, seed=np.random.default_rng(11)).random(4), [0, 0, 0], [1, 2, 3]))
    with pytest.raises(ValueError):
        halton_points(3, [0.0, 1.0], [1.0, 1.0])


def _brute_force_pairs(v, r):
    d = cdist(v, v)
    i, j = np.nonzero(np.triu(d <= r, k=1))
    return set(zip(i.tolist(), j.tolist()))


def test_rdisc_edges_are_exactly_the_pairs_within_radius():
    v = halton_points(300, [0, 0], [1, 1], seed=1)
    rm = Roadmap.rdisc(v, 0.12)
    got = set(map(tuple, rm.edges.tolist()))
    assert got == _brute_force_pairs(v, 0.12)
    assert (rm.edges[:, 0] < rm.edges[:, 1]).all()  # each undirected edge once
    m = rm.csgraph()
    assert (m != m.T).nnz == 0  # symmetric adjacency
    assert np.allclose(rm.costs, np.linalg.norm(v[rm.edges[:, 0]] - v[rm.edges[:, 1]], axis=1))


def test_add_vertices_matches_building_from_scratch():
    v = halton_points(250, [0, 0], [1, 1], seed=2)
    rm = Roadmap.rdisc(v[:200], 0.15)
    rm.status[:5] = 1  # pretend some edges were checked: they must survive
    new = rm.add_vertices(v[200:], VertexKind.SAMPLED)
    assert new.tolist() == list(range(200, 250))
    assert set(map(tuple, rm.edges.tolist())) == _brute_force_pairs(v, 0.15)
    assert rm.status[:5].tolist() == [1] * 5 and (rm.status[5:] == 0).all()
    assert (rm.kinds[200:] == VertexKind.SAMPLED).all() and (rm.kinds[:200] == VertexKind.HALTON).all()


def test_add_vertices_against_a_kept_tree_with_per_point_kinds():
    v = halton_points(400, [0, 0], [1, 1], seed=4)
    extra = np.random.default_rng(0).random((60, 2))
    extra[0] = v[3]  # coincident with an existing vertex
    extra[1] = extra[2]  # and two new ones coincident with each other
    plain = Roadmap.rdisc(v, 0.1)
    kept = Roadmap.rdisc(v, 0.1)
    kept.index_vertices()
    kinds = np.array([VertexKind.SAMPLED] * 58 + [VertexKind.START, VertexKind.GOAL])
    plain.add_vertices(extra, VertexKind.SAMPLED)
    assert kept.add_vertices(extra, kinds).tolist() == list(range(400, 460))
    want = _brute_force_pairs(np.vstack([v, extra]), 0.1)
    assert set(map(tuple, plain.edges.tolist())) == want == set(map(tuple, kept.edges.tolist()))
    assert (kept.edges[:, 0] < kept.edges[:, 1]).all() and len(kept.edges) == len(want)
    assert kept.kinds[-2:].tolist() == [VertexKind.START, VertexKind.GOAL] and (kept.kinds[400:458] == 1).all()
    more = np.random.default_rng(1).random((5, 2))  # the kept tree no longer covers every vertex
    kept.add_vertices(more)
    assert set(map(tuple, kept.edges.tolist())) == _brute_force_pairs(np.vstack([v, extra, more]), 0.1)


def test_add_vertex_coincident_with_existing_vertex_gets_an_edge():
    v = halton_points(50, [0, 0], [1, 1], seed=3)
    rm = Roadmap.rdisc(v, 0.3)
    (idx,) = rm.add_vertices(v[7:8], VertexKind.START)
    ids = rm.edge_ids_of_path(np.array([idx, 7]))
    assert len(ids) == 1


def test_default_radius_is_the_prm_star_radius():
    r = default_radius(500, 2, 1.0, gamma_scale=1.0)
    gamma = 2 * (1.5 ** 0.5) * (1 / np.pi) ** 0.5
    assert r == pytest.approx(gamma * (np.log(500) / 500) ** 0.5)
    assert default_radius(2000, 2) < default_radius(200, 2)
    assert default_radius(500, 2, volume=400.0) == pytest.approx(20 * default_radius(500, 2, 1.0))


def test_edge_status_constants_are_the_enum_values():
    from lego_core.graphs.roadmap import INVALID, UNKNOWN, VALID, EdgeStatus

    assert (UNKNOWN, VALID, INVALID) == (EdgeStatus.UNKNOWN, EdgeStatus.VALID, EdgeStatus.INVALID) == (0, 1, -1)
    assert Roadmap.rdisc(halton_points(20, [0, 0], [1, 1]), 0.5).status.dtype == np.int8


def _small_graph():
    #   0 - 1 - 3      edge ids: (0,1)=0 (1,3)=1 (0,2)=2 (2,3)=3 (3,4)=4
    #    \     /|
    #      2    4
    edges = np.array([[0, 1], [1, 3], [0, 2], [2, 3], [3, 4]])
    return CsrGraph(5, edges, np.array([1.0, 1.0, 1.5, 1.5, 2.0]))


def test_csr_graph_lookups():
    g = _small_graph()
    assert g.path_edges(np.array([0, 1, 3, 4])).tolist() == [0, 1, 4]
    assert g.path_edges(np.array([4, 3, 2, 0])).tolist() == [4, 3, 2]  # either direction
    assert g.path_edges(np.array([2])).tolist() == []
    assert g.path_cost(np.array([0, 2, 3])) == 3.0
    for bad in ([0, 3], [4, 0], [0, 1, 4]):
        with pytest.raises(ValueError, match="not an edge"):
            g.path_edges(np.array(bad))
    # row_entries: every out-entry of the vertices, in CSR order
    pos = g.row_entries(np.array([3, 0]))
    assert sorted(zip(g.rows[pos].tolist(), g.cols[pos].tolist())) == [(0, 1), (0, 2), (3, 1), (3, 2), (3, 4)]
    assert g.incident_edges(np.array([4])).tolist() == [4]
    assert g.incident_edges(np.array([4, 4, 0])).tolist() == [0, 2, 4]
    assert g.incident_edges(np.array([4]), hops=2).tolist() == [1, 3, 4]
    assert g.incident_edges(np.zeros(0, dtype=np.int64)).tolist() == []


def test_csr_graph_search_and_removal():
    g = _small_graph()
    path, cost = g.shortest_path(0, 4)
    assert path.tolist() == [0, 1, 3, 4] and cost == 4.0
    g.remove_edges(np.array([1]))
    path, cost = g.shortest_path(0, 4)
    assert path.tolist() == [0, 2, 3, 4] and cost == 5.0
    assert np.isinf(g.base_data[g.entries([1, 3], [3, 1])]).all() and g.weights[1] == 1.0
    # per-search weights replace the matrix's, removals included
    path, _ = g.shortest_path(0, 4, weights=np.array([1.0, 1.0, 9.0, 9.0, 1.0]))
    assert path.tolist() == [0, 1, 3, 4]
    g.remove_edges(np.array([4]))
    assert g.shortest_path(0, 4) == (None, float("inf"))
    with pytest.raises(ValueError, match="weights"):
        CsrGraph(3, np.array([[0, 1]]), np.array([1.0, 2.0]))


def test_roadmap_graph_has_the_roadmap_edge_ids_and_brute_force_neighbourhoods():
    v = halton_points(200, [0, 0], [1, 1], seed=6)
    rm = Roadmap.rdisc(v, 0.15)
    rm.add_vertices(np.random.default_rng(0).random((20, 2)))  # appended edges break the sort order
    g = rm.graph()
    assert np.array_equal(g.edges, rm.edges)
    lo, hi = np.minimum(g.rows, g.cols), np.maximum(g.rows, g.cols)
    assert np.array_equal(rm.edges[g.eid], np.stack([lo, hi], axis=1))  # each entry names its edge
    assert len(g.eid) == 2 * rm.num_edges
    seeds = np.array([3, 150, 210])
    touch = np.isin(rm.edges, seeds).any(axis=1)
    assert g.incident_edges(seeds).tolist() == np.flatnonzero(touch).tolist()
    ring = np.union1d(seeds, rm.edges[touch].ravel())
    assert g.incident_edges(seeds, hops=2).tolist() == np.flatnonzero(np.isin(rm.edges, ring).any(axis=1)).tolist()
    m = rm.csgraph(np.arange(rm.num_edges) % 3 != 0)
    keep = rm.edges[np.arange(rm.num_edges) % 3 != 0]
    assert m.nnz == 2 * len(keep) and (m != m.T).nnz == 0
    assert np.allclose(np.asarray(m[keep[:, 0], keep[:, 1]]).ravel(), rm.costs[np.arange(rm.num_edges) % 3 != 0])
