"""OMPL peers on the chains: a compound of SO(2) joints and real-vector coordinates, our validity
and edge checks, paths that cross +-pi the short way round."""
import numpy as np
import pytest

from lego_core.bench.peers import solve_with_ompl
from lego_core.domains.chain import PRESETS, ChainDomain, generate_chain_world
from lego_core.domains.periodic import Periodicity, SpaceComponent, space_components


def test_space_components_follow_the_periodicity():
    arm = ChainDomain(PRESETS["arm3"], np.zeros((0, 4)))
    assert arm.state_space_components() == tuple(SpaceComponent("so2", (i,)) for i in range(3))
    snake = ChainDomain(PRESETS["snake5"], np.zeros((0, 4)))  # x, y, heading, 2 limited joints
    assert snake.state_space_components() == (SpaceComponent("real", (0, 1)), SpaceComponent("so2", (2,)),
                                               SpaceComponent("real", (3, 4)))
    assert space_components(2, None) == (SpaceComponent("real", (0, 1)),)
    with pytest.raises(ValueError, match="only angles in"):
        space_components(1, Periodicity([0.0], [1.0]))


def test_rrtconnect_crosses_the_seam_on_a_free_arm():
    # a box on the right blocks the long way round; OMPL's SO(2) interpolation goes across +-pi
    d = ChainDomain(PRESETS["arm3"], np.array([[0.8, 0.45, 0.9, 0.55]]))
    start, goal = np.array([np.pi - 0.3, 0.0, 0.0]), np.array([-np.pi + 0.3, 0.0, 0.0])
    res = solve_with_ompl("ompl-rrtconnect", d, start, goal, 2.0, seed=1)
    assert res["success"]
    # the wrapped distance is 0.6; turning the other way round (through the box) would be >= 5.68
    assert 0.6 - 1e-9 <= res["cost"] < 3.0


def test_ompl_state_conversion_round_trips_and_interpolates_the_short_way():
    from ompl import base as ob

    from lego_core.bench.peers import _OmplSpace

    snake = ChainDomain(PRESETS["snake5"], np.zeros((0, 4)))
    sp = _OmplSpace(ob, snake)
    a, b = np.array([0.2, 0.3, np.pi - 0.1, 0.5, -0.5]), np.array([0.4, 0.3, -np.pi + 0.1, 0.5, -0.5])
    s, t, m = sp.space.allocState(), sp.space.allocState(), sp.space.allocState()
    sp.set_state(s, a)
    sp.set_state(t, b)
    assert np.allclose(sp.to_row(s), a) and np.allclose(sp.to_row(t), b)
    sp.space.interpolate(s, t, 0.5, m)
    mid = sp.to_row(m)
    assert np.allclose(mid[[0, 1, 3, 4]], [0.3, 0.3, 0.5, -0.5]) and np.isclose(abs(mid[2]), np.pi)


@pytest.mark.parametrize("name", ["arm3", "snake5"])
@pytest.mark.parametrize("planner", ["ompl-rrtconnect", "ompl-prm"])
def test_ompl_paths_on_chain_worlds_are_valid_under_our_checks(name, planner):
    d = generate_chain_world(PRESETS[name], seed=11, name=name)
    rng = np.random.default_rng(0)
    pts = d.denormalize(rng.random((2000, d.dim)))
    pts = pts[d.is_valid(pts)]
    start, goal = pts[0], pts[1]
    res = solve_with_ompl(planner, d, start, goal, 1.0, seed=2)
    assert res["time_s"] <= 1.0 + 0.5
    if res["success"]:  # solve_with_ompl re-checks the returned path with edges_valid
        assert res["cost"] >= d.distance(start[None], goal[None])[0] - 1e-9
    else:
        assert res["cost"] is None
