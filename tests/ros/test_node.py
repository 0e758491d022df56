"""Cross-process tests of the lego_planner node: the real console script as a subprocess, clients here.

One node (config/planner.yaml) serves the whole module: the map arrives, goals on goal_pose yield a
plan, both services return valid paths (re-checked here against the map cells, independently of
lego_core), every bad input yields its error code and the node answers the next request, malformed
maps are rejected, 4 concurrent clients x 50 requests survive a map update, SIGINT exits 0.
"""
from __future__ import annotations

import math
import re
import signal
import threading
import time

import numpy as np
import pytest

from node_harness import (BLOCK_CENTRE, CONFIG, DOOR_B_CENTRE, LEFT, MAPS, ORIGIN, RES, RIGHT, RIGHT_HIGH,
                          ROOM_CENTRE, Checker, check_path_msg, local, make_test_map, node_env, read_log, wait_log)

pytestmark = pytest.mark.ros

ROBOT_RADIUS = 0.2  # config/planner.yaml
TOLERANCE = 0.25  # config/planner.yaml tolerance


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
    from lego_planner_msgs.msg import PlanResult
    from lego_planner_msgs.srv import PlanPath
    from nav_msgs.msg import Path as PathMsg
    from nav_msgs.srv import GetPlan
    from visualization_msgs.msg import MarkerArray

    from lego_planner_ros.client import LATCHED, ClientSession, start_node, stop_node
    from lego_planner_ros.convert import map_to_msg

    log = tmp_path_factory.mktemp("lego-node") / "node.log"
    # the sampler mechanics under test: the sampled roadmap answers (the map roadmap: test_node_maps.py)
    proc = start_node(CONFIG, params={"roadmap": "sampled"}, log_path=log, env=node_env())
    session = ClientSession("lego_node_test")
    h = type("Harness", (), {})()
    h.proc, h.log, h.session, h.node = proc, log, session, session.node
    h.plan_path = session.create_client(PlanPath, "plan_path")
    h.get_plan = session.create_client(GetPlan, "get_plan")
    h.goal_pub = session.node.create_publisher(PoseStamped, "goal_pose", 10)
    h.start_pub = session.node.create_publisher(PoseStamped, "start_pose", 10)
    h.initial_pub = session.node.create_publisher(PoseWithCovarianceStamped, "initialpose", 10)
    h.plans, h.results, h.roadmaps = [], [], []
    session.node.create_subscription(PathMsg, "plan", h.plans.append, LATCHED)
    session.node.create_subscription(PlanResult, "plan_result", h.results.append, 10)
    session.node.create_subscription(MarkerArray, "roadmap", h.roadmaps.append, LATCHED)
    h.maps = {"A": make_test_map("A"), "B": make_test_map("B")}
    h.checkers = {k: Checker(v, RES, ORIGIN, ROBOT_RADIUS) for k, v in h.maps.items()}
    h.map_count = 0

    def publish_map(data, resolution=RES, origin=ORIGIN, msg=None, accepted=True):
        msg = msg if msg is not None else map_to_msg(data, resolution, origin)
        session.publish_map(msg)
        if accepted:
            h.map_count += 1
            wait_log(log, r"map #\d+ accepted", h.map_count)
    h.publish_map = publish_map
    try:
        session.wait_for_service(h.plan_path, 30.0)
        session.wait_for_service(h.get_plan, 30.0)
        publish_map(h.maps["A"])
        yield h
    finally:
        session.close()
        rc = stop_node(proc, signal.SIGINT)
        h.rc = rc


def request(start=LEFT, goal=RIGHT, yaw=0.0, use_start=True, tolerance=0.0, num_samples=0, timeout=0.0,
            frame="map", start_frame=None):
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import pose

    req = PlanPath.Request()
    req.start = pose(*start, frame_id=frame if start_frame is None else start_frame)
    req.goal = pose(*goal, yaw=yaw, frame_id=frame)
    req.use_start, req.tolerance, req.num_samples, req.timeout = use_start, tolerance, num_samples, timeout
    return req


def call(h, req, timeout=30.0):
    return h.session.call(h.plan_path, req, timeout)


def test_goal_topic_yields_plan(ros):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from lego_planner_ros.client import pose

    h = ros
    # subscribers must be matched before publishing volatile topics
    assert h.session.spin_until(lambda: all(p.get_subscription_count() >= 1
                                            for p in (h.goal_pub, h.start_pub, h.initial_pub)), 20.0)
    h.start_pub.publish(pose(*LEFT))
    wait_log(h.log, r"start pose from start_pose")
    n_results = len(h.results)
    h.goal_pub.publish(pose(*RIGHT_HIGH, yaw=1.0))
    assert h.session.spin_until(lambda: len(h.results) > n_results, 20.0), "no plan_result"
    res = h.results[-1]
    assert res.error_code == 0, res.error_msg
    # the default model (models/lego_maps.pt, map-agnostic) serves the test map: 0.05 m cells, radius 0.2 m
    assert res.stats.sampler == "lego" and res.stats.num_learned_nodes > 0 and res.stats.num_nodes > 0
    assert h.session.spin_until(lambda: h.plans and len(h.plans[-1].poses) and
                                np.allclose([h.plans[-1].poses[-1].pose.position.x,
                                             h.plans[-1].poses[-1].pose.position.y], RIGHT_HIGH), 10.0)
    check_path_msg(h.plans[-1], h.checkers["A"], LEFT, RIGHT_HIGH, goal_yaw=1.0)

    # initialpose (RViz "2D Pose Estimate") sets the start as well
    init = PoseWithCovarianceStamped()
    init.header.frame_id = "map"
    init.pose.pose = pose(*local(1.5, 7.0)).pose
    h.initial_pub.publish(init)
    wait_log(h.log, r"start pose from initialpose")
    n_results = len(h.results)
    h.goal_pub.publish(pose(*RIGHT, yaw=-2.0))
    assert h.session.spin_until(lambda: len(h.results) > n_results, 20.0)
    assert h.results[-1].error_code == 0, h.results[-1].error_msg
    assert h.session.spin_until(lambda: np.allclose([h.plans[-1].poses[0].pose.position.x,
                                                     h.plans[-1].poses[0].pose.position.y], local(1.5, 7.0)), 10.0)
    check_path_msg(h.plans[-1], h.checkers["A"], local(1.5, 7.0), RIGHT, goal_yaw=-2.0)

    # a bad goal on the topic: an error in plan_result, an empty plan, and the node carries on
    n_results = len(h.results)
    h.goal_pub.publish(pose(*BLOCK_CENTRE))
    assert h.session.spin_until(lambda: len(h.results) > n_results, 20.0)
    assert h.results[-1].error_code == 206, h.results[-1].error_msg
    assert h.session.spin_until(lambda: len(h.plans[-1].poses) == 0, 10.0)


def test_services_return_valid_paths(ros):
    from nav_msgs.srv import GetPlan

    from lego_planner_ros.client import pose

    h = ros
    queries = [(LEFT, RIGHT, 0.3), (local(0.6, 7.4), RIGHT_HIGH, -1.2), (RIGHT, local(3.5, 7.0), 3.0),
               (LEFT, local(1.6, 1.7), 0.0)]
    for start, goal, yaw in queries:
        resp = call(h, request(start, goal, yaw))
        assert resp.error_code == 0, resp.error_msg
        pts = check_path_msg(resp.path, h.checkers["A"], start, goal, goal_yaw=yaw)
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        assert resp.stats.path_cost == pytest.approx(length, rel=1e-6)
        assert resp.stats.sampler == "lego"
        assert resp.stats.num_nodes >= resp.stats.num_halton_nodes > 0 and resp.stats.num_edges > 0
        assert resp.planning_time.sec < 3

        req = GetPlan.Request()
        req.start, req.goal = pose(*start), pose(*goal, yaw=yaw)
        plan = h.session.call(h.get_plan, req).plan
        check_path_msg(plan, h.checkers["A"], start, goal, goal_yaw=yaw)
    # the wall forces the path through the door (y 1.0..2.2 local): shortcutting must not cut it
    resp = call(h, request(local(3.0, 7.0), local(7.0, 7.0)))
    pts = check_path_msg(resp.path, h.checkers["A"], local(3.0, 7.0), local(7.0, 7.0))
    at_wall = pts[np.abs(pts[:, 0] - local(5.0, 0)[0]) < 0.3]
    assert len(at_wall) and (at_wall[:, 1] < local(0, 2.2)[1]).all()
    # shortcut on by default: a few corners, not the roadmap's zig-zag
    d = np.diff(pts, axis=0)
    headings = np.arctan2(d[:, 1], d[:, 0])
    corners = int((np.abs(np.remainder(np.diff(headings) + np.pi, 2 * np.pi) - np.pi) > 1e-6).sum())
    assert corners <= 6, f"{corners} corners"


def test_roadmap_markers(ros):
    from visualization_msgs.msg import Marker

    h = ros
    resp = call(h, request(LEFT, RIGHT_HIGH))
    assert resp.error_code == 0
    end = resp.path.poses[-1].pose.position

    def latest_is_ours():
        if not h.roadmaps:
            return False
        path = [m for m in h.roadmaps[-1].markers if m.ns == "path"]
        return bool(path) and math.isclose(path[0].points[-1].x, end.x) and math.isclose(path[0].points[-1].y, end.y)
    assert h.session.spin_until(latest_is_ours, 10.0), "no roadmap markers for the last plan"
    markers = h.roadmaps[-1].markers
    assert markers[0].action == Marker.DELETEALL
    by_ns = {m.ns: m for m in markers[1:]}
    assert by_ns["halton"].type in (Marker.POINTS, Marker.SPHERE_LIST) and len(by_ns["halton"].points) > 10
    assert by_ns["edges"].type == Marker.LINE_LIST and len(by_ns["edges"].points) % 2 == 0
    assert by_ns["path"].type == Marker.LINE_STRIP
    assert len(by_ns["learned"].points) > 10  # the default map model's nodes
    assert all(m.header.frame_id == "map" for m in markers)


def test_bad_inputs_yield_error_codes(ros):
    from nav_msgs.srv import GetPlan

    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import pose

    h = ros
    R = PlanPath.Response
    nan, inf = math.nan, math.inf
    outside = local(-3.0, 2.0)

    def non_normalized():
        r = request()
        r.goal.pose.orientation.z = r.goal.pose.orientation.w = 0.9
        return r

    def nan_orientation():
        r = request()
        r.start.pose.orientation.x = nan
        return r

    cases = [
        ("start outside", request(start=outside), R.START_OUTSIDE_MAP, "outside"),
        ("goal outside", request(goal=local(4.0, 9.5)), R.GOAL_OUTSIDE_MAP, "outside"),
        ("start occupied", request(start=BLOCK_CENTRE), R.START_OCCUPIED, "occupied"),
        ("start in unknown", request(start=local(1.0, 4.0)), R.START_OCCUPIED, "occupied"),
        ("goal occupied", request(goal=BLOCK_CENTRE), R.GOAL_OCCUPIED, "occupied"),
        ("goal occupied, small tolerance", request(goal=BLOCK_CENTRE, tolerance=0.1), R.GOAL_OCCUPIED, "0.1"),
        ("nan start", request(start=(nan, 1.0)), R.INVALID_REQUEST, "non-finite"),
        ("inf goal", request(goal=(2.0, inf)), R.INVALID_REQUEST, "non-finite"),
        ("nan orientation", nan_orientation(), R.INVALID_REQUEST, "orientation"),
        ("non-normalized quaternion", non_normalized(), R.INVALID_REQUEST, "non-normalized"),
        ("negative tolerance", request(tolerance=-1.0), R.INVALID_REQUEST, "tolerance"),
        ("nan timeout", request(timeout=nan), R.INVALID_REQUEST, "timeout"),
        ("huge num_samples", request(num_samples=4_000_000_000), R.INVALID_REQUEST, "limit"),
        ("huge timeout", request(timeout=1e9), R.INVALID_REQUEST, "limit"),
        ("goal frame", request(frame="odom", start_frame="map"), R.WRONG_FRAME, "odom"),
        ("start frame", request(start_frame="base_link"), R.WRONG_FRAME, "base_link"),
        ("sealed room", request(goal=ROOM_CENTRE), R.NO_VALID_PATH, "connected"),
        ("timeout", request(goal=RIGHT_HIGH, timeout=1e-6), R.TIMEOUT, "budget"),
    ]
    good = request(LEFT, RIGHT)
    for name, req, code, words in cases:
        resp = call(h, req)
        assert resp.error_code == code, f"{name}: got {resp.error_code} {resp.error_msg!r}"
        assert words in resp.error_msg, f"{name}: {resp.error_msg!r}"
        assert len(resp.path.poses) == 0
        nxt = call(h, good)
        assert nxt.error_code == 0, f"after {name}: {nxt.error_msg}"
        check_path_msg(nxt.path, h.checkers["A"], LEFT, RIGHT)

    # a blocked goal within tolerance moves to the nearest free point (as Nav2 does)
    near_block = local(2.5, 4.91)  # 0.09 m below the block: blocked by the 0.2 m inflation
    resp = call(h, request(goal=near_block, yaw=0.5))
    assert resp.error_code == 0, resp.error_msg
    pts = check_path_msg(resp.path, h.checkers["A"], LEFT, near_block, goal_yaw=0.5, goal_tol=TOLERANCE)
    assert not h.checkers["A"].free([near_block])[0] and h.checkers["A"].free(pts[-1:])[0]

    # the all-zero quaternion means "no orientation": the last pose faces along the path
    req = request()
    req.goal.pose.orientation.w = 0.0
    resp = call(h, req)
    assert resp.error_code == 0, resp.error_msg
    check_path_msg(resp.path, h.checkers["A"], LEFT, RIGHT)

    # get_plan: an empty path, the reason in the log
    req = GetPlan.Request()
    req.start, req.goal = pose(*LEFT), pose(*BLOCK_CENTRE)
    assert len(h.session.call(h.get_plan, req).plan.poses) == 0
    wait_log(h.log, r"get_plan: no path \(GOAL_OCCUPIED\)")
    req.goal = pose(nan, 0.0)
    assert len(h.session.call(h.get_plan, req).plan.poses) == 0
    wait_log(h.log, r"get_plan: no path \(INVALID_REQUEST\)")
    assert call(h, good).error_code == 0
    assert "Traceback" not in read_log(h.log)


def test_malformed_maps_are_rejected(ros):
    from lego_planner_ros.convert import map_to_msg

    h = ros
    a = h.maps["A"]
    bad = []
    m = map_to_msg(a, RES, ORIGIN)
    m.info.width = a.shape[1] + 1  # data length != width * height
    bad.append(("length", m, "width\\*height"))
    m = map_to_msg(a, RES, ORIGIN)
    m.info.resolution = 0.0
    bad.append(("zero resolution", m, "resolution"))
    m = map_to_msg(a, RES, ORIGIN)
    m.info.resolution = math.nan
    bad.append(("nan resolution", m, "resolution"))
    bad.append(("empty", map_to_msg(np.zeros((0, 0), np.int8), RES, ORIGIN), "empty"))
    bad.append(("rotated", map_to_msg(a, RES, (ORIGIN[0], ORIGIN[1], 0.5)), "rotated"))
    m = map_to_msg(make_test_map("B"), RES, ORIGIN)
    m.header.frame_id = "odom"
    bad.append(("frame", m, "frame"))
    n0 = len(re.findall("rejected map", read_log(h.log)))
    for i, (name, msg, words) in enumerate(bad):
        h.publish_map(None, msg=msg, accepted=False)
        text = wait_log(h.log, "rejected map", n0 + i + 1)
        last = [line for line in text.splitlines() if "rejected map" in line][-1]
        assert re.search(words, last), f"{name}: {last}"
        assert "previous map stays in use" in last
        # map A still in use: the low door is open, the high one closed
        resp = call(h, request(local(3.0, 7.0), local(7.0, 7.0)))
        assert resp.error_code == 0, f"after the {name} map: {resp.error_msg}"
        check_path_msg(resp.path, h.checkers["A"], local(3.0, 7.0), local(7.0, 7.0))
    h.publish_map(h.maps["A"])  # leave the latched topic with a good map


def test_real_map_files(ros):
    """The bundled map_server maps as map_server would publish them."""
    from lego_core.domains.map_files import load_map_yaml

    h = ros
    rng = np.random.default_rng(3)
    for name in ("depot", "tb3_sandbox"):
        m = load_map_yaml(MAPS / f"{name}.yaml")
        h.publish_map(m.data, m.resolution, m.origin)
        checker = Checker(m.data, m.resolution, m.origin, ROBOT_RADIUS)
        free = np.argwhere(~checker.blocked)
        ok = 0
        for _ in range(6):
            (r0, c0), (r1, c1) = free[rng.integers(len(free), size=2)]
            s = (m.origin[0] + (c0 + 0.5) * m.resolution, m.origin[1] + (r0 + 0.5) * m.resolution)
            g = (m.origin[0] + (c1 + 0.5) * m.resolution, m.origin[1] + (r1 + 0.5) * m.resolution)
            resp = call(h, request(s, g))
            if resp.error_code == 0:
                check_path_msg(resp.path, checker, s, g, spacing=m.resolution)
                ok += 1
            else:  # depot has sealed free islands: a specific code, never anything else
                assert resp.error_code in (208,), resp.error_msg
        assert ok >= 3, name
    h.publish_map(h.maps["A"])


def test_concurrent_clients_with_map_update(ros):
    """4 clients x 50 requests, each client in its own thread and rclpy context; map B replaces map A
    after 100 answers. Every path is valid on A or on B (each crosses the wall through the door of
    one of them), and every request sent after B was confirmed is valid on B."""
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import ClientSession

    h = ros
    A, B = h.checkers["A"], h.checkers["B"]
    rng = np.random.default_rng(11)

    def free_both(p):
        return bool(A.free([p])[0] and B.free([p])[0])

    pairs = []
    while len(pairs) < 200:
        s = local(rng.uniform(0.4, 4.3), rng.uniform(0.4, 7.6))
        g = local(rng.uniform(5.7, 7.1), rng.uniform(0.4, 7.6))
        if free_both(s) and free_both(g):
            pairs.append((s, g))
    answers = []  # (client, sent_at, start, goal, response)
    lock = threading.Lock()
    errors = []
    ready = threading.Barrier(5)

    def client(k):
        try:
            with ClientSession(f"lego_load_client_{k}") as cs:
                cl = cs.create_client(PlanPath, "plan_path")
                cs.wait_for_service(cl, 30.0)
                ready.wait(60)
                for i in range(50):
                    s, g = pairs[k * 50 + i]
                    sent = time.monotonic()
                    resp = cs.call(cl, request(s, g), timeout=60.0)
                    with lock:
                        answers.append((k, sent, s, g, resp))
        except Exception as exc:  # noqa: BLE001
            errors.append(f"client {k}: {type(exc).__name__}: {exc}")
            ready.abort()

    threads = [threading.Thread(target=client, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    t0 = time.monotonic()
    try:
        ready.wait(60)
        assert h.session.spin_until(lambda: len(answers) >= 100 or errors, 120.0)
        h.publish_map(h.maps["B"], accepted=False)
        # confirm map B is in use: the centre of door B is wall in A, free in B
        while True:
            assert time.monotonic() - t0 < 120, "map B not confirmed within 120 s"
            # the session's deep response queue and call's re-send (lego_planner_ros/client.py) keep
            # this probe's reply while 4 other clients hammer the service
            probe = h.session.call(h.plan_path, request(RIGHT, DOOR_B_CENTRE), timeout=60.0, resend_after=5.0)
            if probe.error_code == 0:
                break
            assert probe.error_code == 206, probe.error_msg
        confirmed = time.monotonic()
        check_path_msg(probe.path, B, RIGHT, DOOR_B_CENTRE)
    finally:
        for t in threads:
            t.join(180)
    assert not errors, errors
    assert len(answers) == 200
    on = {"A": 0, "B": 0}
    for k, sent, s, g, resp in answers:
        assert resp.error_code == 0, f"client {k}: {resp.error_code} {resp.error_msg}"
        pts = np.array([[p.pose.position.x, p.pose.position.y] for p in resp.path.poses])
        valid_a, valid_b = A.path_valid(pts), B.path_valid(pts)
        assert valid_a or valid_b, f"client {k}: path valid on neither map"
        assert np.allclose(pts[0], s) and np.allclose(pts[-1], g)
        if sent > confirmed:
            assert valid_b, f"client {k}: request sent after map B was confirmed was planned on map A"
        on["B" if valid_b else "A"] += 1
    assert on["A"] >= 100 and on["B"] >= 1, on
    h.map_count += 1
    wait_log(h.log, r"map #\d+ accepted", h.map_count)
    assert "Traceback" not in read_log(h.log)
    assert h.proc.poll() is None, "the node died"


def test_sigint_exits_cleanly(ros):
    """Last in the module: stop the node with SIGINT while a client is connected."""
    from lego_planner_ros.client import stop_node

    h = ros
    assert h.proc.poll() is None
    rc = stop_node(h.proc, signal.SIGINT)
    log = read_log(h.log)
    assert rc == 0, f"exit code {rc}:\n{log[-3000:]}"
    assert "Traceback" not in log, log[-3000:]
