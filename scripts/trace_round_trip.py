#!/usr/bin/env python3
"""Where a warm plan_path round trip goes: phase timestamps in the node and in the client.

  .venv/bin/python scripts/trace_round_trip.py                      # depot and warehouse 2000x2000
  .venv/bin/python scripts/trace_round_trip.py --maps depot --requests 50 --set path_resolution:=0.1

The node runs as a subprocess with timing hooks installed (this file with ``--node``: rclpy's and the
node's functions wrapped, nothing of the node changed); the client is this process, one request at
a time, after the map roadmap is ready (the warm case, as in scripts/bench_ros.py, same maps and
queries). All stamps are CLOCK_MONOTONIC, which both processes share. Phases, per request:

  send         client: call_async (request converted and written to DDS)
  to_node      send done -> node starts taking the request, split in
    dds        send done -> the node's DDS reader received it (rmw's received_timestamp; negative
               when it arrived before the client's call_async returned)
    queued     received -> taken (the node's executor waking up, building its wait set, handing
               the task to a pool thread)
  take         node: take + convert the request to Python
  to_callback  taken -> service callback starts (task scheduling in the executor)
  before_plan  callback start -> Planner.plan called (world lookup, pose checks, TF)
  plan         Planner.plan
  build        path_to_msg (nav_msgs/Path of PoseStamped)
  after_build  path built -> callback returns (stats message, viz hand-off)
  to_send      callback returned -> send_response called
  send_reply   send_response: Python -> C conversion, serialization, DDS write
  to_client    reply sent -> client starts taking it (DDS, the client's executor waking up)
  take_reply   client: take + convert the reply to Python messages (the deserialization)
  to_result    reply taken -> the future done seen by the caller
  node_total   the node's share: its DDS reader has the request -> the reply is written (what a
               compiled client, which converts no Python messages, would wait for, plus DDS)
  client_total the round trip the client sees

Results: a table of medians / p95 per phase and bench_out/trace_round_trip.json.

  .venv/bin/python scripts/trace_round_trip.py --messages 151 229 1201

times the message work alone, in this process: ``path_to_msg`` of a straight path with that many
poses, ``serialize_message`` of a PlanPath response carrying it (the node's Python -> C conversion
and CDR) and ``deserialize_message`` (a Python client's conversion), median of 30, wall clock and
CPU time; it prints ROS_PYTHON_CHECK_FIELDS (the generated message classes' field checks: off
unless it is "1").
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

PHASES = [("send", "c_send0", "c_send1"), ("to_node", "c_send1", "n_take0"),
          ("dds", "c_send1", "n_received"), ("queued", "n_received", "n_take0"), ("take", "n_take0", "n_take1"),
          ("to_callback", "n_take1", "n_cb0"), ("before_plan", "n_cb0", "n_plan0"), ("plan", "n_plan0", "n_plan1"),
          ("build", "n_build0", "n_build1"), ("after_build", "n_build1", "n_cb1"), ("to_send", "n_cb1", "n_send0"),
          ("send_reply", "n_send0", "n_send1"), ("to_client", "n_send1", "c_take0"),
          ("take_reply", "c_take0", "c_take1"), ("to_result", "c_take1", "c_done"),
          ("node_total", "n_received", "n_send1"), ("client_total", "c_send0", "c_done")]


def now() -> int:
    return time.monotonic_ns()


def install_node_hooks(out_path: str) -> None:
    """Wrap the node's and rclpy's functions to stamp each plan_path request (per pool thread, so
    concurrent requests keep apart), its GC pauses and the map ingests; dump them at exit."""
    import atexit
    import threading

    import rclpy.executors
    import rclpy.service

    import lego_core.planner
    import lego_planner_ros.node as node_mod

    records, events, local = [], install_gc_log(), threading.local()
    # rmw's received_timestamp is the system clock: its offset to CLOCK_MONOTONIC
    offset = time.time_ns() - now()

    def stamp(name):
        cur = getattr(local, "cur", None)
        if cur is not None:
            cur[name] = now()

    orig_take = rclpy.executors.Executor._take_service

    def take_service(self, srv):
        if srv.srv_name.rsplit("/", 1)[-1] != "plan_path":
            return orig_take(self, srv)
        t0 = now()
        r = orig_take(self, srv)
        local.cur = {"n_take0": t0, "n_take1": now()}
        try:  # the request's rmw_service_info_t, in the returned coroutine's closure
            cells = dict(zip(r.__code__.co_freevars, (c.cell_contents for c in r.__closure__)))
            info = cells["request_and_header"][1]
            local.cur["n_received"] = info.received_timestamp - offset
        except Exception:  # noqa: BLE001
            pass
        return r

    rclpy.executors.Executor._take_service = take_service

    orig_send = rclpy.service.Service.send_response

    def send_response(self, response, header):
        if self.srv_name.rsplit("/", 1)[-1] != "plan_path":
            return orig_send(self, response, header)
        t0 = now()
        orig_send(self, response, header)
        cur = getattr(local, "cur", None) or {}
        records.append(dict(cur, n_send0=t0, n_send1=now(), poses=len(response.path.poses)))
        local.cur = None

    rclpy.service.Service.send_response = send_response

    def timed(fn, before, after):
        def wrapper(*a, **k):
            stamp(before)
            try:
                return fn(*a, **k)
            finally:
                stamp(after)
        return wrapper

    lego_core.planner.Planner.plan = timed(lego_core.planner.Planner.plan, "n_plan0", "n_plan1")
    node_mod.path_to_msg = timed(node_mod.path_to_msg, "n_build0", "n_build1")
    orig_cb = node_mod.LegoPlannerNode._srv_plan_path

    def srv_plan_path(self, request, response):
        cur = getattr(local, "cur", None)
        if cur is not None:
            cur["n_cb0"] = now()
            cur["key"] = [request.goal.pose.position.x, request.goal.pose.position.y]
        try:
            return orig_cb(self, request, response)
        finally:
            stamp("n_cb1")

    node_mod.LegoPlannerNode._srv_plan_path = srv_plan_path
    orig_ingest = node_mod.LegoPlannerNode._ingest_map

    def ingest(self, item):
        t0 = now()
        try:
            return orig_ingest(self, item)
        finally:
            events.append(("ingest", t0, now(), item[1]))

    node_mod.LegoPlannerNode._ingest_map = ingest
    atexit.register(lambda: Path(out_path).write_text(json.dumps({"requests": records, "events": events})))


def install_client_hooks() -> "threading.local":
    """Stamp the client's take of each reply (c_take0 / c_take1 on the calling thread's local)."""
    import threading

    import rclpy.executors

    local = threading.local()
    orig = rclpy.executors.Executor._take_client

    def take_client(self, client):
        t0 = now()
        r = orig(self, client)
        local.c_take0, local.c_take1 = t0, now()
        return r

    rclpy.executors.Executor._take_client = take_client
    return local


def install_gc_log() -> list:
    """A list that collects ("gc", start, end, generation) of this process's GC passes."""
    events, start = [], {}

    def on_gc(phase, info):
        if phase == "start":
            start["t"] = now()
        elif "t" in start:
            events.append(("gc", start.pop("t"), now(), info["generation"]))

    gc.callbacks.append(on_gc)
    return events


def gc_pauses(events, t0, t1):
    """(ms, gen-2 collections) of the node's GC pauses that began within [t0, t1]."""
    pauses = [(b - a, g) for kind, a, b, g in events if kind == "gc" and t0 <= a <= t1]
    return sum(d for d, _ in pauses) / 1e6, sum(1 for _, g in pauses if g == 2)


def node_main(argv: list[str]) -> int:
    out = argv[0]
    install_node_hooks(out)
    from lego_planner_ros.node import main
    sys.argv = ["lego_planner_node"] + argv[1:]
    return main()


def message_costs(pose_counts: list[int], repeats: int = 30) -> None:
    """Median ms of building, serializing and deserializing PlanPath responses of n poses, wall clock
    and this process's CPU time (on a shared machine the CPU figure is the one to compare)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from lego_planner_msgs.srv import PlanPath
    from lego_planner_ros.convert import path_to_msg
    from std_msgs.msg import Header

    header = Header(frame_id="map")
    path = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 30.0]])
    print(f"ROS_PYTHON_CHECK_FIELDS={os.environ.get('ROS_PYTHON_CHECK_FIELDS', '(unset)')}")
    for n in pose_counts:
        spacing = 60.0 / max(n - 1, 1)
        resp = PlanPath.Response()
        t = {"build": [], "serialize": [], "deserialize": []}
        cpu = {k: [] for k in t}
        for _ in range(repeats):
            c0, t0 = time.process_time(), time.perf_counter()
            resp.path = path_to_msg(path, header, spacing, 0.0)
            c1, t1 = time.process_time(), time.perf_counter()
            data = serialize_message(resp)
            c2, t2 = time.process_time(), time.perf_counter()
            deserialize_message(data, PlanPath.Response)
            c3, t3 = time.process_time(), time.perf_counter()
            for k, v, c in zip(t, (t1 - t0, t2 - t1, t3 - t2), (c1 - c0, c2 - c1, c3 - c2)):
                t[k].append(v * 1e3)
                cpu[k].append(c * 1e3)
        print(f"{len(resp.path.poses):5d} poses, {len(data)} bytes: "
              + ", ".join(f"{k} {np.median(v):.2f} ms (CPU {np.median(cpu[k]):.2f})" for k, v in t.items()),
              flush=True)
    print(f"load average {os.getloadavg()}")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--node":
        return node_main(argv[1:])
    if argv and argv[0] == "--messages":
        message_costs([int(a) for a in argv[1:]] or [151, 229, 1201])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--maps", nargs="+", default=["depot", "warehouse"], choices=["tb3", "depot", "warehouse"])
    ap.add_argument("--requests", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--out", type=Path, default=ROOT / "bench_out" / "trace_round_trip.json")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--freeze-client", action="store_true",
                    help="gc.freeze() this client process's heap after start-up (its own GC passes out of the figures)")
    args = ap.parse_args(argv)

    os.environ.setdefault("HOME", tempfile.gettempdir())
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="lego-trace-roslog-"))
    os.environ["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"

    import subprocess

    from bench_ros import pick_queries, wait_log, warehouse_map
    from lego_core.domains.map_files import load_map_yaml
    from lego_planner_msgs.srv import PlanPath
    from lego_planner_ros.client import ClientSession, pose, stop_node
    from lego_planner_ros.convert import map_to_msg

    all_maps = {}
    for key in args.maps:
        if key == "warehouse":
            all_maps[key] = ("warehouse 2000x2000", warehouse_map(2000, args.seed), 0.05, (0.0, 0.0, 0.0))
        else:
            m = load_map_yaml(ROOT / "maps" / ("tb3_sandbox.yaml" if key == "tb3" else "depot.yaml"))
            all_maps[key] = (f"{key} {m.data.shape[1]}x{m.data.shape[0]}", m.data, m.resolution, m.origin)
    tmp = Path(tempfile.mkdtemp(prefix="lego-trace-"))
    log, node_out = tmp / "node.log", tmp / "node_stamps.json"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--node", str(node_out), "--ros-args",
           "--params-file", str(ROOT / "config" / "planner.yaml"), "-p", "publish_roadmap:=false"]
    for kv in args.set:
        k, _, v = kv.replace(":=", "=").partition("=")
        cmd += ["-p", f"{k.strip()}:={v.strip()}"]
    proc = subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT)
    client_recs = []
    local = install_client_hooks()
    client_gc = install_gc_log()
    if args.freeze_client:
        gc.collect()
        gc.freeze()
    try:
        with ClientSession("lego_trace_client") as cs:
            client = cs.create_client(PlanPath, "plan_path")
            cs.wait_for_service(client, 30.0)
            for k, key in enumerate(args.maps):
                name, data, res, origin = all_maps[key]
                cs.publish_map(map_to_msg(data, res, origin))
                wait_log(log, r"map #\d+ accepted", k + 1, 120.0)
                wait_log(log, rf"map #{k + 1}: map roadmap (ready|build failed)", 1, 300.0)
                pairs = pick_queries(data, res, origin, 0.2, args.requests + args.warmup, args.seed + k)
                for i, (s, g) in enumerate(pairs):
                    req = PlanPath.Request()
                    req.start, req.goal, req.use_start = pose(*s), pose(*g), True
                    t0 = now()
                    fut = client.call_async(req)
                    t1 = now()
                    while not fut.done():
                        cs.executor.spin_once(timeout_sec=1.0)
                    rec = dict(c_take0=local.c_take0, c_take1=local.c_take1, c_send0=t0, c_send1=t1, c_done=now(),
                               map=name, warm=i >= args.warmup)
                    client_recs.append(rec)
    finally:
        rc = stop_node(proc, signal.SIGINT)
    dump = json.loads(node_out.read_text()) if node_out.exists() else {"requests": [], "events": []}
    node_recs = dump["requests"]
    for r in node_recs:
        r["gc_ms"], r["gc_gen2"] = gc_pauses(dump["events"], r.get("n_take0", r["n_send0"]), r["n_send1"])
    if len(node_recs) != len(client_recs):
        print(f"node stamped {len(node_recs)} requests, client {len(client_recs)}", file=sys.stderr)
        return 1
    report = {"overrides": args.set, "requests": args.requests, "load_avg": os.getloadavg(), "maps": []}
    for key in args.maps:
        name = all_maps[key][0]
        rows = [dict(c, **n) for c, n in zip(client_recs, node_recs) if c["map"] == name and c["warm"]]
        phases = {}
        for ph, a, b in PHASES:
            v = np.array([(r[b] - r[a]) / 1e6 for r in rows if a in r and b in r])
            if len(v):
                phases[ph] = {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}
        total = np.array([(r["c_done"] - r["c_send0"]) / 1e6 for r in rows])
        poses = np.array([r["poses"] for r in rows])
        for r in rows:
            r["c_gc_ms"], r["c_gc_gen2"] = gc_pauses(client_gc, r["c_send0"], r["c_done"])
        c_gc = np.array([r["c_gc_ms"] for r in rows])
        phases["client_gc"] = {"median": float(np.median(c_gc)), "p95": float(np.percentile(c_gc, 95)),
                               "max": float(c_gc.max()), "gen2_collections": int(sum(r["c_gc_gen2"] for r in rows))}
        gc_ms = np.array([r["gc_ms"] for r in rows])
        phases["node_gc"] = {"median": float(np.median(gc_ms)), "p95": float(np.percentile(gc_ms, 95)),
                             "max": float(gc_ms.max()), "gen2_collections": int(sum(r["gc_gen2"] for r in rows))}
        entry = {"map": name, "round_trip_ms": {"median": float(np.median(total)),
                                                "p95": float(np.percentile(total, 95))},
                 "poses_median": float(np.median(poses)), "phases_ms": phases}
        report["maps"].append(entry)
        print(f"\n{name}: round trip median {entry['round_trip_ms']['median']:.2f} ms, p95 "
              f"{entry['round_trip_ms']['p95']:.2f} ms, {len(rows)} requests, poses median {np.median(poses):.0f}")
        for ph, v in phases.items():
            label = f"  {ph}" if ph in ("dds", "queued") else ph
            print(f"  {label:12s} median {v['median']:7.3f} ms   p95 {v['p95']:7.3f} ms"
                  + (f"   max {v['max']:.3f} ms, {v['gen2_collections']} gen-2 collections" if "max" in v else ""))
    print(f"\nload average {os.getloadavg()}; node exit code {rc}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    return 0 if rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
