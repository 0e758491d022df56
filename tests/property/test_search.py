"""Properties of lazy search and planning on random worlds.

* LazySP returns the cost of Dijkstra on the fully collision-checked graph (every inner search,
  every selector);
* every returned path is collision-free when re-checked at 1/4 of the domain's edge resolution by a
  checker written here, independent of lego_core's.
"""
import numpy as np
import pytest

from lego_core.domains.occupancy import OccupancyGridDomain
from lego_core.domains.point2d import WorldConfig, generate_world
from lego_core.graphs import Roadmap, halton_points
from lego_core.planner import Planner, PlannerConfig
from lego_core.search import eager_shortest_path, lazy_shortest_path


def independent_wall_check(boxes, path, step):
    """Points every ``step`` along the path, none inside (or on) a box."""
    for p, q in zip(path[:-1], path[1:]):
        n = max(int(np.ceil(np.linalg.norm(q - p) / step)), 1)
        for t in np.linspace(0.0, 1.0, n + 1):
            x, y = p + t * (q - p)
            for xmin, ymin, xmax, ymax in boxes:
                if xmin <= x <= xmax and ymin <= y <= ymax:
                    return False
    return True


def independent_grid_check(blocked, resolution, origin, path, step):
    h, w = blocked.shape
    for p, q in zip(path[:-1], path[1:]):
        n = max(int(np.ceil(np.linalg.norm(q - p) / step)), 1)
        for t in np.linspace(0.0, 1.0, n + 1):
            x, y = p + t * (q - p)
            c = int(np.floor((x - origin[0]) / resolution))
            r = int(np.floor((y - origin[1]) / resolution))
            if not (0 <= r < h and 0 <= c < w) or blocked[r, c]:
                return False
    return True


def _free_pair(domain, rng):
    while True:
        pts = domain.lower + rng.random((2, 2)) * domain.extent
        if domain.is_valid(pts).all():
            return pts


@pytest.mark.parametrize("gap", ["small", "medium", "large"])
def test_lazysp_cost_equals_dijkstra_on_the_checked_graph(gap):
    rng = np.random.default_rng(11)
    for world_seed in range(6):
        w = generate_world(WorldConfig(family="walls", gap=gap), seed=world_seed)
        v = halton_points(400, w.lower, w.upper, seed=world_seed)
        v = v[w.is_valid(v)]
        s, g = _free_pair(w, rng)
        base = Roadmap.rdisc(v, 0.12)
        base.add_vertices(np.array([s, g]))
        si, gi = base.num_vertices - 2, base.num_vertices - 1
        _, want = eager_shortest_path(base.copy(), w, si, gi)
        for inner in ("dijkstra", "astar"):
            for selector in ("path", "forward", "incident", "incident2"):
                res = lazy_shortest_path(base.copy(), w, si, gi, inner=inner, selector=selector)
                if np.isinf(want):
                    assert not res.success
                else:
                    assert res.success and res.cost == pytest.approx(want, rel=1e-12), (inner, selector)


@pytest.mark.parametrize("family", ["walls", "walls+squares", "squares"])
def test_planned_paths_are_collision_free_under_an_independent_check(family):
    rng = np.random.default_rng(3)
    solved = 0
    for world_seed in range(5):
        w = generate_world(WorldConfig(family=family, gap="small"), seed=world_seed)
        planner = Planner(w, None, PlannerConfig(num_samples=300, timeout=5.0, seed=world_seed))
        for _ in range(4):
            s, g = _free_pair(w, rng)
            res = planner.plan(s, g)
            if not res.success:
                continue
            solved += 1
            assert np.allclose(res.path[0], s) and np.allclose(res.path[-1], g)
            assert independent_wall_check(w.boxes, res.path, w.edge_resolution / 4)
    assert solved >= 15  # anytime densification solves nearly everything


def test_planned_paths_on_a_real_map_are_collision_free():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    d = OccupancyGridDomain.from_map_file(root / "maps" / "depot.yaml", robot_radius=0.25)
    planner = Planner(d, None, PlannerConfig(num_samples=400, timeout=5.0, shortcut=True))
    rng = np.random.default_rng(0)
    solved = 0
    for _ in range(12):
        s, g = _free_pair(d, rng)
        res = planner.plan(s, g)
        if d.same_component(s, g):
            assert res.success, res.error_msg
        if res.success:
            solved += 1
            assert independent_grid_check(d.grid.blocked, d.resolution, d.origin, res.path, d.edge_resolution / 4)
    assert solved >= 6
