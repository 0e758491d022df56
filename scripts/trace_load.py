#!/usr/bin/env python3
"""The load scenario of tests/ros/test_node_load.py with the traced node: what the slow replies wait for.

  .venv/bin/python scripts/trace_load.py                      # 1000 requests, 4 client threads
  .venv/bin/python scripts/trace_load.py --requests 400 --set path_resolution:=0.1

Two 200 x 160 test maps (tests/ros/node_harness.py) alternate every 0.5 s on ``map`` while client
threads of this process call plan_path; the node runs with scripts/trace_round_trip.py's hooks.
Per reply: the phases of trace_round_trip.py (node: received -> taken -> callback -> plan ->
build -> send; client: reply written -> taken -> done), and for the slowest ones the node's and
this process's GC pauses and the map ingests that overlapped them. Unlike the test it does not
check the paths (the test does); it keeps no reply messages (see the test's ``summary``).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT / "tests" / "ros"))

COLUMNS = [("round_trip", "c_send0", "c_done"), ("queued", "n_received", "n_take0"), ("take", "n_take0", "n_take1"),
           ("to_cb", "n_take1", "n_cb0"), ("pre", "n_cb0", "n_plan0"), ("plan", "n_plan0", "n_plan1"),
           ("build", "n_build0", "n_build1"), ("post", "n_plan1", "n_cb1"), ("to_send", "n_cb1", "n_send0"),
           ("send", "n_send0", "n_send1"), ("to_client", "n_send1", "c_take0"), ("c_take", "c_take0", "c_take1"),
           ("c_rest", "c_take1", "c_done")]


def overlap_ms(events, t0, t1, kind="gc"):
    return sum(min(b, t1) - max(a, t0) for k, a, b, _ in events if k == kind and a < t1 and b > t0) / 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requests", type=int, default=1000)
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--swap-period", type=float, default=0.5)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--slowest", type=int, default=25, help="replies listed one by one")
    ap.add_argument("--out", type=Path, default=ROOT / "bench_out" / "trace_load.json")
    args = ap.parse_args(argv)

    os.environ.setdefault("HOME", tempfile.gettempdir())
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="lego-trace-load-roslog-"))
    os.environ["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"

    from builtin_interfaces.msg import Time
    from lego_planner_msgs.srv import PlanPath
    from node_harness import CONFIG, ORIGIN, RES, Checker, local, make_test_map, wait_log
    from trace_round_trip import install_client_hooks, install_gc_log, now

    from lego_planner_ros.client import ClientSession, pose, stop_node
    from lego_planner_ros.convert import map_to_msg

    tmp = Path(tempfile.mkdtemp(prefix="lego-trace-load-"))
    log, node_out = tmp / "node.log", tmp / "node_stamps.json"
    cmd = [sys.executable, str(ROOT / "scripts" / "trace_round_trip.py"), "--node", str(node_out), "--ros-args",
           "--params-file", str(CONFIG), "-p", "publish_roadmap:=false"]
    for kv in args.set:
        k, _, v = kv.replace(":=", "=").partition("=")
        cmd += ["-p", f"{k.strip()}:={v.strip()}"]
    proc = subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    maps = [make_test_map("A"), make_test_map("B")]
    checkers = [Checker(m, RES, ORIGIN, 0.2) for m in maps]
    rng = np.random.default_rng(5)  # the test's queries
    pairs = []
    while len(pairs) < args.requests:
        s = local(rng.uniform(0.4, 4.3), rng.uniform(0.4, 7.6))
        g = local(rng.uniform(5.7, 7.1), rng.uniform(0.4, 7.6))
        if all(c.free([s])[0] and c.free([g])[0] for c in checkers):
            pairs.append((s, g))
    client_local, client_gc = install_client_hooks(), install_gc_log()
    answers, errors, published = [], [], []
    lock, stop = threading.Lock(), threading.Event()
    publisher = ClientSession("trace_load_map_publisher")
    try:
        def publish(k):
            publisher.publish_map(map_to_msg(maps[k % 2], RES, ORIGIN, stamp=Time(sec=1000 + k)))
            published.append(k)

        publish(0)
        wait_log(log, r"map #1 accepted", timeout=60.0)

        def swapper():
            k = 1
            while not stop.wait(args.swap_period):
                publish(k)
                k += 1

        def client(c):
            try:
                with ClientSession(f"trace_load_client_{c}") as cs:
                    cl = cs.create_client(PlanPath, "plan_path")
                    cs.wait_for_service(cl, 30.0)
                    for i in range(c, args.requests, args.clients):
                        req = PlanPath.Request()
                        req.start, req.goal, req.use_start = pose(*pairs[i][0]), pose(*pairs[i][1]), True
                        t0 = now()
                        resp = cs.call(cl, req, timeout=60.0, resend_after=5.0)
                        rec = dict(c_send0=t0, c_done=now(), c_take0=client_local.c_take0,
                                   c_take1=client_local.c_take1, ok=resp.error_code == 0,
                                   key=[req.goal.pose.position.x, req.goal.pose.position.y])
                        with lock:
                            answers.append(rec)
            except Exception as exc:  # noqa: BLE001
                errors.append(f"client {c}: {type(exc).__name__}: {exc}")

        swap = threading.Thread(target=swapper)
        swap.start()
        threads = [threading.Thread(target=client, args=(c,)) for c in range(args.clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(600)
        stop.set()
        swap.join(10)
    finally:
        publisher.close()
        rc = stop_node(proc, signal.SIGINT)
    dump = json.loads(node_out.read_text())
    by_key = {tuple(r["key"]): r for r in dump["requests"] if "key" in r}
    rows = [dict(a, **by_key[tuple(a["key"])]) for a in answers if tuple(a["key"]) in by_key]
    events = dump["events"]
    m = np.array([[(r[b] - r[a]) / 1e6 if a in r and b in r else np.nan for _, a, b in COLUMNS] for r in rows])
    print(f"{len(answers)} replies ({sum(a['ok'] for a in answers)} successes), {len(rows)} matched to the node's "
          f"stamps, {len(published)} maps, errors {errors}; node exit code {rc}; load average {os.getloadavg()}")
    print("ms          " + " ".join(f"{n:>10s}" for n, _, _ in COLUMNS))
    print("median      " + " ".join(f"{v:10.2f}" for v in np.nanmedian(m, axis=0)))
    print("p99         " + " ".join(f"{v:10.2f}" for v in np.nanpercentile(m, 99, axis=0)))
    slow = []
    for j in np.argsort(-m[:, 0])[:args.slowest]:
        r = rows[j]
        t0, t1 = r["c_send0"], r["c_done"]
        extra = {"node_gc_ms": overlap_ms(events, t0, t1), "client_gc_ms": overlap_ms(client_gc, t0, t1),
                 "ingest_ms": overlap_ms(events, t0, t1, "ingest")}
        slow.append(dict(zip([n for n, _, _ in COLUMNS], m[j].tolist()), **extra))
        print("slow        " + " ".join(f"{v:10.2f}" for v in m[j])
              + f" | overlapping: node GC {extra['node_gc_ms']:.1f}, client GC {extra['client_gc_ms']:.1f}, "
                f"ingest {extra['ingest_ms']:.1f} ms")
    first = min(r["n_take0"] for r in rows)
    node_gc = [((b - a) / 1e6, g) for k, a, b, g in events if k == "gc" and a >= first]
    ingests = [(b - a) / 1e6 for k, a, b, _ in events if k == "ingest"]
    print(f"node GC during the run: {len(node_gc)} passes, {sum(d for d, _ in node_gc):.0f} ms, max "
          f"{max((d for d, _ in node_gc), default=0):.1f} ms; client GC: {len(client_gc)} passes, "
          f"{sum(b - a for _, a, b, _ in client_gc) / 1e6:.0f} ms, max "
          f"{max(((b - a) / 1e6 for _, a, b, _ in client_gc), default=0):.1f} ms; "
          f"ingests {len(ingests)}, median {np.median(ingests):.1f} ms, max {max(ingests):.1f} ms")
    report = {"requests": args.requests, "clients": args.clients, "overrides": args.set, "load_avg": os.getloadavg(),
              "round_trip_ms": {"p50": float(np.median(m[:, 0])), "p99": float(np.percentile(m[:, 0], 99)),
                                "max": float(m[:, 0].max())},
              "median_ms": dict(zip([n for n, _, _ in COLUMNS], np.nanmedian(m, axis=0).tolist())),
              "p99_ms": dict(zip([n for n, _, _ in COLUMNS], np.nanpercentile(m, 99, axis=0).tolist())),
              "slowest": slow}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    return 0 if rc == 0 and not errors and len(rows) == args.requests else 1


if __name__ == "__main__":
    sys.exit(main())
