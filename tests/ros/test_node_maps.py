"""Which map a query plans on: never an older one than the newest the node had received.

The real node as a subprocess (config/planner.yaml: the map model's nodes on the test maps). Maps A and
B differ in the door of the middle wall: the centre of door B is wall in A and free in B, so a
query to it tells the map apart. Every map is published with its own header stamp, and PlanStats
must name the map (seq, stamp) the query used.
"""
from __future__ import annotations

import signal

import numpy as np
import pytest

from node_harness import (CONFIG, DOOR_B_CENTRE, LEFT, ORIGIN, RES, RIGHT, Checker, check_path_msg, make_test_map,
                          node_env, read_log, wait_log)

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import ClientSession, start_node, stop_node

    log = tmp_path_factory.mktemp("lego-maps") / "node.log"
    proc = start_node(CONFIG, log_path=log, env=node_env())
    session = ClientSession("lego_maps_test")
    h = type("Harness", (), {})()
    h.proc, h.log, h.session = proc, log, session
    h.plan_path = session.create_client(PlanPath, "plan_path")
    h.published = 0
    try:
        session.wait_for_service(h.plan_path, 30.0)
        yield h
    finally:
        session.close()
        rc = stop_node(proc, signal.SIGINT)
        assert rc == 0, read_log(log)[-3000:]


def publish(h, data, stamp_sec: int, resolution=RES):
    from builtin_interfaces.msg import Time

    from lego_planner_ros.convert import map_to_msg

    h.session.publish_map(map_to_msg(data, resolution, ORIGIN, stamp=Time(sec=stamp_sec, nanosec=7)))
    h.published += 1
    return h.published  # the node numbers received maps 1, 2, ...


def request(start, goal, timeout=0.0):
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import pose

    req = PlanPath.Request()
    req.start, req.goal = pose(*start), pose(*goal)
    req.use_start, req.timeout = True, float(timeout)
    return req


def test_request_sent_with_a_new_map_plans_on_it(node):
    """Three maps in a row, each followed at once (no wait for the node) by two requests: both are
    answered from that map, and say so."""
    h = node
    maps = {"A": make_test_map("A"), "B": make_test_map("B")}
    checkers = {k: Checker(v, RES, ORIGIN, 0.2) for k, v in maps.items()}
    for k, name in enumerate(("B", "A", "B")):
        seq = publish(h, maps[name], stamp_sec=100 + k)
        probe = h.session.call(h.plan_path, request(RIGHT, DOOR_B_CENTRE), timeout=60.0)
        crossing = h.session.call(h.plan_path, request(LEFT, RIGHT), timeout=60.0)
        for resp in (probe, crossing):
            assert resp.stats.map_seq == seq, (name, resp.stats.map_seq, seq, resp.error_msg)
            assert (resp.stats.map_stamp.sec, resp.stats.map_stamp.nanosec) == (100 + k, 7)
        if name == "B":
            assert probe.error_code == 0, probe.error_msg
            check_path_msg(probe.path, checkers["B"], RIGHT, DOOR_B_CENTRE)
        else:
            assert probe.error_code == 206, (probe.error_code, probe.error_msg)  # GOAL_OCCUPIED on A
        assert crossing.error_code == 0, crossing.error_msg
        check_path_msg(crossing.path, checkers[name], LEFT, RIGHT)
        # the path's header keeps Nav2's convention (planning time), the map is named in PlanStats
        assert crossing.path.header.stamp.sec != 100 + k
    assert "Traceback" not in read_log(h.log)


def test_request_during_a_slow_ingest_waits_or_times_out(node):
    """A 3000x3000 map takes a while to ingest: a request in that window waits for it within its
    timeout (and plans on it), or gets TIMEOUT when its timeout is shorter; never the old map."""
    h = node
    big = np.zeros((3000, 3000), dtype=np.int8)
    big[:, 1480:1520] = 100
    big[1400:1600, 1480:1520] = 0  # a door in a wall across the middle
    small = make_test_map("A")
    seq_small = publish(h, small, stamp_sec=200)
    assert h.session.call(h.plan_path, request(LEFT, RIGHT), timeout=60.0).stats.map_seq == seq_small
    seq = publish(h, big, stamp_sec=201)
    wait_log(h.log, rf"map #{seq} received", timeout=30.0)
    short = h.session.call(h.plan_path, request(LEFT, RIGHT, timeout=0.01), timeout=60.0)
    assert short.error_code == 207, (short.error_code, short.error_msg)  # TIMEOUT, not map A's answer
    assert f"map #{seq} is still being ingested" in short.error_msg and short.stats.map_seq == 0
    start, goal = (ORIGIN[0] + 20.0, ORIGIN[1] + 75.0), (ORIGIN[0] + 130.0, ORIGIN[1] + 75.0)
    resp = h.session.call(h.plan_path, request(start, goal, timeout=30.0), timeout=90.0)
    assert resp.error_code == 0, resp.error_msg
    assert resp.stats.map_seq == seq and resp.stats.map_stamp.sec == 201
    wait_log(h.log, rf"map #{seq} accepted", timeout=5.0)


def test_rejected_map_keeps_the_previous_one(node):
    """A malformed map is rejected; queries go on with the last good map and wait no longer."""
    from lego_planner_ros.convert import map_to_msg

    h = node
    good = publish(h, make_test_map("A"), stamp_sec=300)
    assert h.session.call(h.plan_path, request(LEFT, RIGHT), timeout=60.0).stats.map_seq == good
    bad = map_to_msg(make_test_map("A"), RES, ORIGIN)
    bad.data[5] = -7  # neither unknown (-1) nor an occupancy 0..100
    h.session.publish_map(bad)
    h.published += 1
    wait_log(h.log, rf"rejected map #{h.published}: occupancy values must be -1 \(unknown\) or 0\.\.100, found -7",
             timeout=30.0)
    resp = h.session.call(h.plan_path, request(LEFT, RIGHT, timeout=1.0), timeout=60.0)
    assert resp.error_code == 0 and resp.stats.map_seq == good, (resp.error_code, resp.error_msg)


def test_maze_is_solved_by_the_default_map_roadmap(node):
    """A 256 x 256 maze of 2-cell corridors (0.05 m cells, robot radius 0.2 m: 4-cell walls), where the
    sampled roadmap times out: with the default roadmap "map" every feasible query succeeds, valid on
    the map: within 1.05 of the grid optimum from the map roadmap; a query sent while the node still
    builds it (the first, sent at once) gets the cold grid search's answer ("grid_search", within
    1.15), and once the build is done the map roadmap answers."""
    from lego_core.domains import map_generators as mg
    from lego_core.domains.occupancy import OccupancyGridDomain
    from lego_core.search.grid_search import grid_shortest_path

    h = node
    data = np.asarray(mg.maze(256, corridor=10, wall=2, seed=4, resolution=RES).data, dtype=np.int8)
    judge = Checker(data, RES, ORIGIN, 0.2)
    domain = OccupancyGridDomain(data, RES, ORIGIN, robot_radius=0.2)
    rng = np.random.default_rng(9)
    free = np.argwhere(~domain.grid.blocked)
    queries = []
    while len(queries) < 8:
        a, b = free[rng.integers(len(free), size=2)]
        s, g = domain.grid.cell_centers(*a), domain.grid.cell_centers(*b)
        if np.linalg.norm(s - g) > 3.0 and domain.same_component(s, g):
            queries.append((s, g))
    seq = publish(h, data, stamp_sec=400)

    def ask(i, s, g, answers):
        resp = h.session.call(h.plan_path, request(s, g, timeout=10.0), timeout=60.0)
        assert resp.error_code == 0, (i, resp.error_code, resp.error_msg)
        assert resp.stats.map_seq == seq and resp.stats.sampler in answers, resp.stats.sampler
        pts = check_path_msg(resp.path, judge, s, g)
        optimum = grid_shortest_path(domain, np.asarray(s), np.asarray(g)).cost
        bound = 1.05 if resp.stats.sampler == "map_roadmap" else 1.15
        assert resp.stats.path_cost <= bound * optimum, (i, resp.stats.sampler, resp.stats.path_cost, optimum)
        assert len(pts) >= 2

    for i, (s, g) in enumerate(queries):
        ask(i, s, g, ("map_roadmap", "grid_search"))
    wait_log(h.log, rf"map #{seq}: map roadmap ready", timeout=10.0)
    for i, (s, g) in enumerate(queries[:2]):
        ask(i, s, g, ("map_roadmap",))
    assert "Traceback" not in read_log(h.log)
