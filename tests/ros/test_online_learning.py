"""learn_online: the node fine-tunes the map model on its map in a child process and swaps it in.

The real node as a subprocess (config/planner.yaml plus learn_online on, no delay, a few problems,
roadmap sampled so that plans use the sampler), on the synthetic test map (0.05 m cells, robot
radius 0.2 m: inside the map model's range). While the child trains, requests are answered as
before (never blocked); once the log says the model is swapped in, plans report
``lego(online)``. The learner alone (no node) is checked for what its job records: the
fine-tuning's held-out cross entropy before and after, and a model that loads for the map.
"""
from __future__ import annotations

import re
import signal
import time

import numpy as np
import pytest

from node_harness import CONFIG, LEFT, ORIGIN, RES, RIGHT, Checker, check_path_msg, make_test_map, node_env, read_log, \
    wait_log

pytestmark = pytest.mark.ros

ROBOT_RADIUS = 0.2  # config/planner.yaml
#: Problems of the node's job: on the test map (seed 0) 20 give a held-out gain (6.941 -> 6.940 nats:
#: tiny, but epoch 1 beats the start model), 8 give none (epoch 0 stays best).
PROBLEMS, FEW_PROBLEMS = 20, 8
#: the child's budget: imports (~5 s), 20 problems on a 200 x 160 map (~35 s), 12 epochs; generous for CI
TRAIN_TIMEOUT = 300.0


class _Log:
    def __init__(self):
        self.lines = []

    def info(self, m):
        self.lines.append(("info", m))

    warning = info

    def error(self, m):
        self.lines.append(("error", m))


def test_learner_fine_tunes_in_a_child_process_and_keeps_the_model_without_a_gain(tmp_path):
    from builtin_interfaces.msg import Time

    from lego_core.problem import Problem
    from lego_planner_ros.convert import MapSnapshot
    from lego_planner_ros.online_learning import ONLINE_SUFFIX, OnlineLearner, is_map_model_sampler
    from lego_planner_ros.params import Settings
    from lego_planner_ros.world import WorldCache, build_world

    settings = Settings().with_values({"learn_online": True, "learn_online_delay": 0.0,
                                       "learn_online_problems": FEW_PROBLEMS, "roadmap": "sampled"})
    snap = MapSnapshot(make_test_map("A"), RES, ORIGIN, "map", Time(), seq=1)
    world, _ = build_world(snap, settings)
    assert is_map_model_sampler(world.planner.sampler), world.sampler_label  # the map model serves this map
    swapped = []

    def swap(domain, sampler, label):
        swapped.append((domain, sampler, label))
        return True

    log = _Log()
    learner = OnlineLearner(log, swap, workdir=tmp_path)
    learner.map_current(world, WorldCache.key(snap), settings)
    t0 = time.monotonic()
    while not learner.history and time.monotonic() - t0 < TRAIN_TIMEOUT:
        learner.poll()
        time.sleep(0.2)
    (record,) = learner.history
    assert record["rc"] == 0, log.lines
    # the fine-tuning is measured: held-out cross entropy of the start model and of the result
    assert np.isfinite(record["init_val_loss"]) and np.isfinite(record["best_val_loss"])
    assert record["best_val_loss"] == pytest.approx(record["init_val_loss"])  # 8 problems: no epoch beat it
    assert not record["swapped"] and not swapped  # no gain: the model in use stays
    assert any("no gain on the held-out problems" in m for _, m in log.lines), log.lines
    # the checkpoint the job wrote is a map model that loads for this map and samples valid nodes
    from lego_planner_ros.sampler_factory import choose

    (ckpt,) = tmp_path.glob("map1_run1.pt")
    choice = choose("lego", str(ckpt), world.domain)
    assert choice.fallback_note is None and is_map_model_sampler(choice.sampler)
    nodes = choice.sampler.sample(Problem(world.domain, LEFT, RIGHT), 50, np.random.default_rng(0)).states
    assert len(nodes) == 50 and world.domain.is_valid(nodes).all()
    # the same map again: not learned a second time
    learner.map_current(world, WorldCache.key(snap), settings)
    learner.poll()
    assert not learner.running and len(learner.history) == 1 and ONLINE_SUFFIX == "(online)"
    learner.stop()


def test_node_swaps_in_the_fine_tuned_model_and_keeps_answering_meanwhile(tmp_path):
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import ClientSession, pose, start_node, stop_node
    from lego_planner_ros.convert import map_to_msg

    log = tmp_path / "node.log"
    proc = start_node(CONFIG, params={"learn_online": True, "learn_online_delay": 0.0,
                                      "learn_online_problems": PROBLEMS, "roadmap": "sampled"},
                      log_path=log, env=node_env())
    session = ClientSession("lego_online_test")
    data = make_test_map("A")
    checker = Checker(data, RES, ORIGIN, ROBOT_RADIUS)

    def plan():
        req = PlanPath.Request()
        req.start, req.goal, req.use_start = pose(*LEFT), pose(*RIGHT), True
        resp = session.call(cl, req, timeout=30.0, resend_after=5.0)
        assert resp.error_code == 0, resp.error_msg
        check_path_msg(resp.path, checker, LEFT, RIGHT)
        return resp

    try:
        cl = session.create_client(PlanPath, "plan_path")
        session.wait_for_service(cl, 30.0)
        session.publish_map(map_to_msg(data, RES, ORIGIN))
        wait_log(log, r"fine-tuning .* on this map in the background", timeout=60.0)
        during = []
        t0 = time.monotonic()
        while "plans now sample with it" not in read_log(log) and time.monotonic() - t0 < TRAIN_TIMEOUT:
            t = time.perf_counter()
            resp = plan()
            during.append((time.perf_counter() - t, resp.stats.sampler))
        text = wait_log(log, r"plans now sample with it \(lego\(online\)\)", timeout=10.0)
        assert during, "the job ended before a request could be sent during it"
        # never blocked: every request during the job was answered by the shipped model, in request
        # time (the swap can land while the loop's last request is in flight: that one may be online)
        labels = [s for _, s in during]
        assert all(s == "lego" for s in labels[:-1]) and labels[-1] in ("lego", "lego(online)"), labels
        assert max(dt for dt, _ in during) < 10.0, during
        assert re.search(r"held-out cross entropy [\d.]+ -> [\d.]+ nats", text), text[-2000:]
        after = plan()
        assert after.stats.sampler == "lego(online)"
    finally:
        session.close()
        rc = stop_node(proc, signal.SIGINT)
    assert rc == 0, read_log(log)[-3000:]
