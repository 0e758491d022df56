#!/usr/bin/env python3
"""What ``learn_online`` buys on one map, through the node: the same queries before, during and after.

  .venv/bin/python scripts/bench_learn_online.py                          # maps/depot.yaml, 60 problems
  .venv/bin/python scripts/bench_learn_online.py --map maps/tb3_sandbox.yaml --problems 30 --queries 20

The node runs as a subprocess with config/planner.yaml plus ``learn_online: true`` and ``roadmap:
sampled`` (so plans use the sampler). Phases, each over the same ``--queries`` random feasible
queries (bench_ros's picker), one request at a time: *before* (the shipped model, while the node
waits ``--delay`` s before its job starts), *during* (the queries again and again while the child
trains: the latency a robot sees meanwhile), *after* (once the log says the model was swapped in,
or that it had no gain). Reported per phase: round trip median / p95, the planner's time, mean
path length and the sampler label; and the job's time and held-out cross entropy from the node's
log. Results: a table on stdout and bench_out/bench_learn_online.json.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench_ros import pick_queries, wait_log  # noqa: E402

DONE = r"learn_online: map #1: fine-tuned in (\d+) s.*?(?:held-out cross entropy ([\d.]+) -> ([\d.]+) nats)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", type=Path, default=ROOT / "maps" / "depot.yaml")
    ap.add_argument("--problems", type=int, default=60, help="learn_online_problems")
    ap.add_argument("--queries", type=int, default=30)
    ap.add_argument("--delay", type=float, default=30.0, help="learn_online_delay: the 'before' phase runs in it")
    ap.add_argument("--robot-radius", type=float, default=0.2)
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds to wait for the job")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "bench_out" / "bench_learn_online.json")
    args = ap.parse_args(argv)

    os.environ.setdefault("HOME", tempfile.gettempdir())
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="lego-bench-roslog-"))
    os.environ["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"

    from lego_core.domains.map_files import load_map_yaml
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import ClientSession, pose, start_node, stop_node
    from lego_planner_ros.convert import map_to_msg

    m = load_map_yaml(args.map)
    queries = pick_queries(m.data, m.resolution, m.origin, args.robot_radius, args.queries, args.seed)
    log = Path(tempfile.mkdtemp(prefix="lego-online-")) / "node.log"
    params = {"learn_online": True, "learn_online_problems": args.problems, "learn_online_delay": args.delay,
              "roadmap": "sampled", "robot_radius": args.robot_radius, "publish_roadmap": False, "seed": args.seed}
    proc = start_node(ROOT / "config" / "planner.yaml", params=params, log_path=log)
    phases: dict[str, list] = {"before": [], "during": [], "after": []}

    def run(cs, client, phase):
        for s, g in queries:
            req = PlanPath.Request()
            req.start, req.goal, req.use_start = pose(*s), pose(*g), True
            t = time.perf_counter()
            resp = cs.call(client, req, timeout=60.0)
            dt = time.perf_counter() - t
            pts = np.array([[p.pose.position.x, p.pose.position.y] for p in resp.path.poses])
            length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else None
            phases[phase].append({"ok": resp.error_code == 0, "rtt_s": dt, "sampler": resp.stats.sampler,
                                  "planning_s": resp.planning_time.sec + resp.planning_time.nanosec * 1e-9,
                                  "length_m": length})

    t_job = None
    try:
        with ClientSession("lego_bench_online") as cs:
            client = cs.create_client(PlanPath, "plan_path")
            cs.wait_for_service(client, 30.0)
            cs.publish_map(map_to_msg(m.data, m.resolution, m.origin))
            wait_log(log, r"map #1 accepted", 1, 120.0)
            t0 = time.monotonic()
            run(cs, client, "before")
            if time.monotonic() - t0 > args.delay:
                print(f"warning: the before phase took longer than --delay {args.delay} s", flush=True)
            wait_log(log, r"fine-tuning .* in the background", 1, args.delay + 60.0)
            t_job = time.monotonic()
            end = t_job + args.timeout
            while time.monotonic() < end and not re.search(r"plans now sample with it|no gain|fine-tuning failed",
                                                           log.read_text(errors="replace")):
                run(cs, client, "during")
                print(f"\r{len(phases['during'])} requests during the job, {time.monotonic() - t_job:.0f} s",
                      end="", flush=True)
            print()
            run(cs, client, "after")
    finally:
        rc = stop_node(proc, signal.SIGINT)
    text = log.read_text(errors="replace")
    found = re.search(DONE, text)
    job = {"time_s": int(found.group(1)) if found else None,
           "init_val_loss": float(found.group(2)) if found and found.group(2) else None,
           "best_val_loss": float(found.group(3)) if found and found.group(3) else None,
           "swapped": "plans now sample with it" in text, "log": [ln for ln in text.splitlines() if "learn_online" in ln]}
    rows = {}
    for phase, recs in phases.items():
        if not recs:
            continue
        rtt = np.array([r["rtt_s"] for r in recs]) * 1e3
        plan = np.array([r["planning_s"] for r in recs]) * 1e3
        lengths = [r["length_m"] for r in recs if r["ok"] and r["length_m"] is not None]
        rows[phase] = {"requests": len(recs), "solved": sum(r["ok"] for r in recs),
                       "round_trip_ms": {"median": float(np.median(rtt)), "p95": float(np.percentile(rtt, 95))},
                       "planning_ms_median": float(np.median(plan)), "mean_length_m": float(np.mean(lengths)),
                       "samplers": sorted({r["sampler"] for r in recs})}
        print(f"{phase:7s} {len(recs):5d} requests, {rows[phase]['solved']} solved | round trip median "
              f"{rows[phase]['round_trip_ms']['median']:6.1f} ms p95 {rows[phase]['round_trip_ms']['p95']:6.1f} | "
              f"planning {rows[phase]['planning_ms_median']:5.1f} ms | mean length {rows[phase]['mean_length_m']:.3f} m | "
              f"{rows[phase]['samplers']}")
    print(f"job: {job['time_s']} s, held-out cross entropy {job['init_val_loss']} -> {job['best_val_loss']} nats, "
          f"swapped in: {job['swapped']}; node exit code {rc}; load average {os.getloadavg()}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"config": {k: str(v) for k, v in vars(args).items()}, "phases": rows, "job": job,
                                    "queries": phases, "node_exit_code": rc, "load_average": os.getloadavg()},
                                   indent=1))
    print(f"wrote {args.out}")
    return 0 if rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
