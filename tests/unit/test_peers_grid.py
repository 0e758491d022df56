"""The OMPL peer's grid checker (occupancy maps): one look-up per state, paths judged exactly."""
import numpy as np
import pytest

from lego_core.bench.peers import grid_validity, run_peer, solve_with_ompl
from lego_core.domains.occupancy import OccupancyGridDomain


def _wall_map():
    data = np.zeros((40, 40), dtype=np.int8)
    data[:30, 20] = 100  # a wall from the bottom, open above row 30
    return OccupancyGridDomain(data, resolution=0.1, robot_radius=0.0)


class _Spec:
    def build(self):
        return _wall_map()


def test_grid_validity_is_the_inflated_grid_lookup():
    d = _wall_map()
    valid = grid_validity(d)
    pts = np.array([[0.5, 0.5], [2.05, 1.0], [2.05, 3.5], [-0.1, 1.0], [4.1, 1.0]])
    got = [valid(p) for p in pts]
    assert got == [True, False, True, False, False]
    assert got[:3] == list(d.is_valid(pts[:3]))


def test_grid_checker_plans_around_the_wall_and_is_judged_exactly():
    d = _wall_map()
    r = solve_with_ompl("ompl-rrtconnect", d, np.array([0.5, 0.5]), np.array([3.5, 0.5]), 1.0, seed=1, checker="grid")
    assert r["success"], r
    path = np.asarray(r["path"])
    assert np.allclose(path[0], [0.5, 0.5]) and np.allclose(path[-1], [3.5, 0.5])
    assert d.edges_valid(path[:-1], path[1:]).all()
    assert path[:, 1].max() > 3.0  # it went over the wall's open end
    assert r["cost"] == pytest.approx(float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()))


def test_run_peer_passes_the_checker_and_refuses_unknown_ones():
    out = run_peer("ompl-rrtconnect", [(_Spec(), [0.5, 0.5], [3.5, 0.5], 1.0, 3)], workers=1, progress=False,
                   checker="grid")
    assert out[0]["success"]
    with pytest.raises(ValueError, match="checker must be one of"):
        run_peer("ompl-rrtconnect", [], checker="fast")
