"""The manipulator domains (manip7, manip8): URDF, kinematics, collision, limits, problems, conditions, a plan."""
import dataclasses
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from lego_core.data.problems import WorldSpec, problem_rng, sample_problem, world_graphs
from lego_core.domains.manip import PRESETS, ManipDomain, ManipWorldConfig, _pose, bisection_order, generate_manip_world
from lego_core.domains.manip_robot import FLANGE_OFFSET, HAND_LENGTH
from lego_core.domains.registry import domain_entry
from lego_core.planner import Planner, PlannerConfig
from lego_core.problem import Problem
from lego_core.samplers.registry import build_sampler

#: the iiwa's joint offsets along the arm when all joints are zero (kuka_iiwa/model.urdf)
IIWA_OFFSETS = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081]
#: its limits: +-170, 120, 170, 120, 170, 120, 175 degrees
IIWA_LIMITS = np.radians([170, 120, 170, 120, 170, 120, 175])
FAR = _pose(0.0, [0.0, 3.0, -10.0])  # table and obstacle out of reach: robot and floor only
#: the hand-checked configurations below assume this stick (the presets' is calibrated, longer)
STICK_06 = ManipWorldConfig(stick_length=0.6)


def empty(name="manip7"):
    return ManipDomain(dataclasses.replace(STICK_06, grip_range=PRESETS[name].grip_range), FAR, FAR, name=name)


@pytest.mark.parametrize("name", ["manip7", "manip8"])
def test_urdf_loads_with_limits_from_it(name):
    d = empty(name)
    sc = d._scene()
    assert len(sc.joint_indices) == d.dim == {"manip7": 7, "manip8": 8}[name]
    assert np.allclose(sc.lower, d.lower) and np.allclose(sc.upper, d.upper)  # pybullet's = the parsed URDF's
    assert np.allclose(d.upper[:7], IIWA_LIMITS, atol=1e-6) and np.allclose(d.lower[:7], -IIWA_LIMITS, atol=1e-6)
    if name == "manip8":
        assert d.lower[7] == -0.2 and d.upper[7] == 0.2
    assert d.periodicity is None and sc.link_names[-2:] == ["hand", "stick"]


def test_forward_kinematics_by_hand():
    d = empty("manip8")
    zero = np.zeros(8)
    frames = d.link_poses(zero)  # pybullet
    flange_z = sum(IIWA_OFFSETS)  # all joints zero: the arm stands straight up
    assert np.allclose(frames[6, :3, 3], [0, 0, flange_z], atol=1e-6)
    assert np.allclose(frames[6, :3, :3], np.eye(3), atol=1e-6)
    grip_z = flange_z + FLANGE_OFFSET + HAND_LENGTH + d.config.stick_thickness / 2
    assert np.allclose(d.grip_points(zero[None])[0], [0, 0, grip_z])
    # joint 2 at +90 degrees: everything beyond the shoulder (0.36 m up) lies flat, along +x
    q = zero.copy()
    q[1] = np.pi / 2
    assert np.allclose(d.link_poses(q)[6, :3, 3], [flange_z - 0.36, 0, 0.36], atol=1e-6)
    # the grip coordinate slides the stick along its own axis
    q[7] = 0.15
    stick = d.link_poses(q)[-1]
    q[7] = 0.0
    assert np.allclose(stick[:3, 3] - d.link_poses(q)[-1][:3, 3], 0.15 * stick[:3, 0], atol=1e-6)
    # numpy forward kinematics = pybullet's, anywhere
    rng = np.random.default_rng(0)
    for s in d.lower + rng.random((10, 8)) * d.extent:
        assert np.allclose(d.chain.fk(s[None])[0], d.link_poses(s), atol=1e-5)


def test_known_colliding_and_free_configurations():
    d = empty()
    assert d.is_valid(np.zeros((1, 7)))[0] and d.contacts(np.zeros(7)) == []  # upright: free
    down = np.zeros(7)
    down[1] = 2.0  # bent 115 degrees forward: hand and stick in the floor
    assert not d.is_valid(down[None])[0]
    assert {"hand", "stick"} <= {link for link, other, _ in d.contacts(down) if other == "floor"}
    folded = np.array([0, 0, 0, 2.09, 0, 2.09, 0])  # elbow and wrist folded: the stick hits the upper arm
    assert not d.is_valid(folded[None])[0]
    assert any(other == "robot:stick" for _, other, _ in d.contacts(folded))
    # a table in front of the horizontal arm, its top above the arm's height: the arm is in it
    flat = np.zeros(7)
    flat[1] = np.pi / 2
    table = _pose(0.0, [0.8, 0.0, 0.45 - 0.5])  # the table box is 1 m tall: top at 0.45
    world = ManipDomain(STICK_06, table, FAR)
    assert not world.is_valid(flat[None])[0]
    assert "table" in {other for _, other, _ in world.contacts(flat)}
    assert world.is_valid(np.zeros((1, 7)))[0]
    flat[0] = 2.9  # about the other way round (joint 1 stops at 2.97): clear of the table, above the floor
    assert world.is_valid(flat[None])[0]
    # the same state in another world of the same scene: poses are moved per query
    assert not world.is_valid(np.array([[0, np.pi / 2, 0, 0, 0, 0, 0]]))[0] and d.is_valid(np.zeros((1, 7)))[0]


def test_bounds_are_part_of_validity():
    d = empty()
    q = np.zeros((2, 7))
    q[1, 0] = IIWA_LIMITS[0] + 0.01  # upright and collision-free, but past joint 1's limit
    assert d.is_valid(q).tolist() == [True, False]


@pytest.mark.parametrize("name", ["halton", "uniform", "gaussian"])
def test_every_sampler_respects_the_joint_limits(name):
    d = generate_manip_world(PRESETS["manip8"], seed=3)
    states = build_sampler(name, d).sample(Problem(d, np.zeros(8), np.zeros(8)), 300,
                                           np.random.default_rng(0)).states
    assert len(states) == 300
    assert (states >= d.lower).all() and (states <= d.upper).all() and d.is_valid(states).all()


def test_edges():
    table = _pose(0.0, [0.8, 0.0, 0.45 - 0.5])  # in front of the robot (+x), top at 0.45
    d = ManipDomain(STICK_06, table, FAR)
    upright, turned = np.zeros(7), np.zeros(7)
    turned[0] = 1.0
    left = np.array([np.pi / 2, np.pi / 2, 0, 0, 0, 0, 0])  # flat along +y, beside the table
    right = np.array([-np.pi / 2, np.pi / 2, 0, 0, 0, 0, 0])  # flat along -y
    assert d.is_valid(np.array([upright, turned, left, right])).all()
    # upright turning about the base: free; flat from +y to -y: joint 1 sweeps the arm through the table
    assert d.edges_valid(np.array([upright, left]), np.array([turned, right])).tolist() == [True, False]
    assert d.edges_valid(np.array([left]), np.array([upright]))[0]  # up, then down the other side would be free
    # the edge check is at least as fine as a sampled check at the stated joint-space step
    rng = np.random.default_rng(1)
    q = d.lower + rng.random((200, 7)) * d.extent
    q = q[d.is_valid(q)][:24]
    e0, e1 = q[:12], q[12:24]
    assert d.edges_valid(e0, e1).tolist() == d.edges_valid_sampled(e0, e1, d.edge_resolution).tolist()
    steps = d.edge_steps(e0, e1)
    assert ((np.abs(e1 - e0) @ d.sweep_radius) / steps <= d.workspace_step + 1e-12).all()


def test_bisection_order():
    assert bisection_order(8).tolist() == [4, 2, 6, 1, 3, 5, 7]
    for n in (2, 3, 7, 100):
        assert sorted(bisection_order(n).tolist()) == list(range(1, n))


def test_worlds_problems_and_conditions():
    entry = domain_entry("manip8")
    spec = WorldSpec(index=0, kind="manip8", seed=11, world_config=entry.world_config("walls", "small"))
    d, again = spec.build(), spec.build()
    assert np.array_equal(d.table_pose, again.table_pose) and np.array_equal(d.obstacle_pose, again.obstacle_pose)
    assert not np.array_equal(d.table_pose, generate_manip_world(PRESETS["manip8"], seed=12).table_pose)
    # the wall stands on the table top
    assert np.isclose(d.obstacle_pose[2, 3] - d.config.obstacle_half[2], d.table_top)
    pairs = d.problem_pairs(np.random.default_rng(4), 64)
    assert pairs.shape == (64, 2, 8)
    assert np.array_equal(pairs, d.problem_pairs(np.random.default_rng(4), 64))
    sides = d.side_of_obstacle(pairs.reshape(-1, 8)).reshape(64, 2)
    assert (sides[:, 0] * sides[:, 1] == -1).all() and len(set(sides[:, 0].tolist())) == 2
    c = d.condition(pairs[0, 0], pairs[0, 1])
    assert c.shape == (48,) and np.allclose(c[16:32], d.table_pose.ravel()) and np.allclose(c[32:], d.obstacle_pose.ravel())
    assert np.allclose(c[:8], d.normalize(pairs[0, 0]))
    spec_ = d.condition_spec(10)
    assert spec_ == entry.condition_spec(10, 8) and spec_["y_dim"] == 48 and spec_["grid"] == 0
    assert empty().condition(np.zeros(7), np.zeros(7)).shape == (46,)


def _validity_in_child(args):
    seed, states = args
    return generate_manip_world(PRESETS["manip7"], seed=seed).is_valid(states).tolist()


def test_worker_processes_get_their_own_client():
    d = generate_manip_world(PRESETS["manip7"], seed=2)
    q = d.lower + np.random.default_rng(0).random((40, 7)) * d.extent
    here = d.is_valid(q).tolist()  # the parent's client exists before the fork
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        assert pool.submit(_validity_in_child, (2, q)).result() == here


def test_small_plan_end_to_end():
    d = generate_manip_world(PRESETS["manip7"], seed=1002)
    wg = world_graphs(d, 300, 100, 2.6 / d.volume ** (1 / 7))
    problem, _ = sample_problem(wg, problem_rng(5, 0, 0), 3000)
    assert problem is not None and not d.edges_valid(problem.start[None], problem.goal[None])[0]
    planner = Planner(d, build_sampler("halton", d), PlannerConfig(num_samples=300, connection_radius=2.6, timeout=30.0))
    res = planner.plan(problem.start, problem.goal, seed=0)
    assert res.success, res.error_msg
    path = res.path
    assert np.allclose(path[0], problem.start) and np.allclose(path[-1], problem.goal)
    assert d.is_valid(path).all() and d.edges_valid(path[:-1], path[1:]).all()


def test_bad_configurations_are_refused():
    with pytest.raises(ValueError, match="low <= high"):
        ManipWorldConfig(side_band=(0.3, 0.1))
    with pytest.raises(ValueError, match="grip_range"):
        ManipWorldConfig(grip_range=0.5)  # beyond the stick's half length
    with pytest.raises(ValueError, match="workspace_step"):
        ManipWorldConfig(workspace_step=0.0)
