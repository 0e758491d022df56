"""Wrap-around on the chains' torus in the parts that measure distance: the A* heuristic, the
thinning of learned nodes and the sampled edge check (two joints at +pi - e and -pi + e are 2e apart)."""
import numpy as np
import pytest

from lego_core.domains.chain import PRESETS, ChainDomain
from lego_core.graphs.roadmap import Roadmap
from lego_core.samplers.thinning import greedy_thin, spread_indices, thin_to
from lego_core.search.lazysp import lazy_shortest_path

EPS = 0.05


def _free_arm3():
    return ChainDomain(PRESETS["arm3"], np.zeros((0, 4)))


def test_distance_is_short_across_the_seam():
    d = _free_arm3()
    a = np.array([[np.pi - EPS, 0.0, 0.0]])
    b = np.array([[-np.pi + EPS, 0.0, 0.0]])
    assert d.distance(a, b)[0] == pytest.approx(2 * EPS)
    assert d.distance(a, a)[0] == 0.0
    # the Euclidean domains keep the plain norm
    from lego_core.domains.point2d import WorldConfig, generate_world

    w = generate_world(WorldConfig(), seed=0)
    assert w.distance(np.array([[0.1, 0.2]]), np.array([[0.4, 0.6]]))[0] == pytest.approx(0.5)


def test_astar_finds_the_path_across_the_seam():
    """The short path goes source (pi - e) -> m (pi - 0.02) -> target (-pi + e), cost 0.1; a long way
    round (the other way past 0) costs ~6.2. A Euclidean heuristic puts m ~2 pi from the target
    (inadmissible) and A* would return the long way; the wrapped one agrees with Dijkstra."""
    d = _free_arm3()
    ring = np.linspace(np.pi - EPS, -np.pi + EPS, 85)  # steps of 0.0736 < the radius
    pts = np.zeros((len(ring) + 1, 3))
    pts[:-1, 0] = ring
    pts[-1, 0] = np.pi - 0.02
    rm = Roadmap.rdisc(pts, 0.08, cost_fn=d.edge_cost, periodicity=d.periodicity)
    source, target = 0, len(ring) - 1
    got = {inner: lazy_shortest_path(rm.copy(), d, source, target, inner=inner) for inner in ("dijkstra", "astar")}
    assert got["dijkstra"].success and got["dijkstra"].cost == pytest.approx(2 * EPS)
    assert got["astar"].success and got["astar"].cost == pytest.approx(2 * EPS)
    assert got["astar"].path.tolist() == [source, len(pts) - 1, target]


def test_thinning_counts_states_across_the_seam_as_close():
    d = _free_arm3()
    states = np.array([[np.pi - EPS / 4, 0.0, 0.0], [-np.pi + EPS / 4, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert greedy_thin(states, EPS, periodicity=d.periodicity).tolist() == [0, 2]
    assert greedy_thin(states, EPS).tolist() == [0, 1, 2]  # the plain metric: 2 pi apart
    assert spread_indices(states, 2, EPS, d.periodicity).tolist() == [0, 2]
    assert np.array_equal(thin_to(states, 2, EPS, d.periodicity), states[[0, 2]])


def test_sampled_edge_check_goes_the_short_way_round():
    # a box on the right blocks the long way round (through angle 0), not the short one across +-pi
    d = ChainDomain(PRESETS["arm3"], np.array([[0.8, 0.45, 0.9, 0.55]]))
    a = np.array([[np.pi - EPS, 0.0, 0.0]])
    b = np.array([[-np.pi + EPS, 0.0, 0.0]])
    assert d.edges_valid(a, b)[0]
    assert d.edges_valid_sampled(a, b, 0.01)[0]
    # and it sees the box on an edge that sweeps through it
    c = np.array([[-0.3, 0.0, 0.0]])
    e = np.array([[0.3, 0.0, 0.0]])
    assert not d.edges_valid(c, e)[0] and not d.edges_valid_sampled(c, e, 0.01)[0]


def test_sampled_and_exact_edge_checks_agree_on_random_chain_edges():
    rng = np.random.default_rng(4)
    from lego_core.domains.chain import generate_chain_world

    for name in ("arm3", "snake5"):
        d = generate_chain_world(PRESETS[name], seed=3, name=name)
        pts = d.denormalize(rng.random((4000, d.dim)))
        pts = pts[d.is_valid(pts)][:200]
        a, b = pts[:100], pts[100:200]
        b = d.wrap(a + 0.3 * d.difference(a, b))  # short edges, many across the seam
        exact = d.edges_valid(a, b)
        sampled = d.edges_valid_sampled(a, b, d.edge_resolution)
        assert 0 < exact.sum() < len(a)
        # both test the same wrapped segment; the sampled test at the guaranteed resolution
        # (a finer spacing than the exact test's workspace step) can only find more collisions
        assert np.all(sampled <= exact) and (sampled == exact).mean() > 0.95
