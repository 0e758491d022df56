#!/usr/bin/env python3
"""plan_path round-trip benchmark of the lego_planner node (the node as a subprocess, the client here).

  .venv/bin/python scripts/bench_ros.py                  # both maps, defaults below
  .venv/bin/python scripts/bench_ros.py --requests 300 --no-roadmap --set path_resolution:=0.1

Maps: the bundled TurtleBot3 sandbox (384 x 384 cells, 0.05 m), Nav2's depot (600 x 300) and a generated 2000 x 2000 warehouse
(100 m x 100 m at 0.05 m: rack rows with 2.6 m aisles, cross aisles, pillars). Queries: random pairs of
free cells in the largest free component of the inflated map (seeded), so every query has a path.
One request at a time, back to back (--pause S: S seconds of quiet before each request, so that it
finds the node's publisher worker done with the previous query's plan and markers, which it
publishes after the reply; docs/measurements.md, session 7, for what that changes); the round trip
is measured around ``call_async`` .. result (Python) or inside the C client, after a few warm-up
requests, and (unless --no-wait-roadmap) after the node logged its map roadmap ready: the
warm case; queries during the background build are answered by the sampled roadmap and share
the CPU with the build, so the time from publishing to the map roadmap is reported apart. Node parameters: config/planner.yaml (sampler lego -> Halton fallback until a
model exists, 500 samples, robot radius 0.2 m, shortcut, roadmap markers published unless
--no-roadmap). Results: a table on stdout and bench_out/bench_ros.json.

Clients (--client): ``python`` (rclpy, lego_planner_ros.client.ClientSession: its round trip includes
converting the reply to Python messages, ~15 us per pose) and ``c``, the compiled client of
scripts/rcl_client (rcl C API, as a Nav2 / rclcpp client sees the round trip; built here into
bench_out/rcl_client, timed inside the C program). ``both`` (the default when the C client builds;
otherwise python alone, and the bench says so) sends every query to both, alternating which goes
first, and checks that the two replies to a query agree on error code and pose count. Both
clients exist for the whole run, so with rmw_fastrtps each receives the other's replies too (every
client of a service gets every reply and drops the ones not its own).

CPU, per query (robust to the load of a shared machine, unlike the wall-clock round trip): the
client's process CPU time over its round trip (``time.process_time`` / the C client's
CLOCK_PROCESS_CPUTIME_ID: all threads, DDS included), and the node's (its threads' schedstat) from
the request to the next request: the query's whole cost in the node, publishing included, plus the
idle CPU of the pause (``node_idle_cpu_ms_per_s`` in the JSON).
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


def warehouse_map(n: int = 2000, seed: int = 0) -> np.ndarray:
    """int8 (n, n) at 0.05 m: border, rack rows (1.2 m deep, 14 m long) with 2.6 m aisles, 4 m cross
    aisles between rack blocks, scattered 0.4 m pillars."""
    rng = np.random.default_rng(seed)
    g = np.zeros((n, n), dtype=np.int8)
    g[:4, :] = g[-4:, :] = g[:, :4] = g[:, -4:] = 100
    rack, aisle, length, cross = 24, 52, 280, 80  # cells
    y = 120
    while y + rack < n - 120:
        x = 120
        while x + length < n - 120:
            g[y:y + rack, x:x + length] = 100
            x += length + cross
        y += rack + aisle
    for _ in range(150):
        r, c = rng.integers(10, n - 18, size=2)
        if not g[r - 10:r + 18, c - 10:c + 18].any():
            g[r:r + 8, c:c + 8] = 100
    return g


def pick_queries(data, resolution, origin, robot_radius, count, seed):
    from scipy import ndimage

    from lego_core.domains.occupancy import OccupancyGridDomain

    d = OccupancyGridDomain(data, resolution, origin, robot_radius=robot_radius)
    lab, _ = ndimage.label(~d.grid.blocked, structure=np.ones((3, 3), dtype=int))
    sizes = np.bincount(lab.ravel())
    sizes[0] = 0
    cells = np.argwhere(lab == sizes.argmax())
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < count:
        (r0, c0), (r1, c1) = cells[rng.integers(len(cells), size=2)]
        s = d.grid.cell_centers(r0, c0)
        g = d.grid.cell_centers(r1, c1)
        if np.linalg.norm(s - g) > 1.0:
            pairs.append((tuple(map(float, s)), tuple(map(float, g))))
    return pairs


def wait_log(path, pattern, count, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if len(re.findall(pattern, Path(path).read_text(errors="replace"))) >= count:
            return
        time.sleep(0.05)
    raise TimeoutError(f"{pattern!r} not in the node log after {timeout} s")


def process_cpu_s(pid: int) -> float:
    """CPU seconds the live threads of process ``pid`` have run (/proc/<pid>/task/*/schedstat, ns
    resolution; /proc/<pid>/stat counts in 10 ms ticks)."""
    total = 0
    for stat in Path(f"/proc/{pid}/task").glob("*/schedstat"):
        try:
            total += int(stat.read_text().split()[0])
        except (OSError, ValueError, IndexError):  # a thread that ended meanwhile
            pass
    return total * 1e-9


def summary(values) -> dict:
    a = np.asarray(values, dtype=float)
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def choose_clients(wanted: str | None, build_dir: Path) -> tuple[list[str], Path | None, str]:
    """The clients to run, the C client's binary (None when it does not run) and a note saying why.
    An explicit ``c`` / ``both`` that cannot be built raises CompiledClientUnavailable /
    CompiledClientBuildFailed."""
    from rcl_client.compiled_client import CompiledClientBuildFailed, CompiledClientUnavailable, build_client

    if wanted == "python":
        return ["python"], None, "python client only (--client python)"
    try:
        binary = build_client(build_dir)
    except (CompiledClientUnavailable, CompiledClientBuildFailed) as e:
        if wanted is not None:
            raise
        return ["python"], None, f"python client only: the C client did not build ({e})"
    if wanted == "c":
        return ["c"], binary, "C client only (--client c)"
    return ["python", "c"], binary, "python and C clients, alternating per query"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requests", type=int, default=200, help="measured requests per map")
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--client", choices=["python", "c", "both"], default=None,
                    help="which client measures (default: both when the C client builds, else python)")
    ap.add_argument("--pause", type=float, default=0.0,
                    help="seconds of quiet before each request (default 0: back to back), e.g. for the node's "
                         "publisher worker to finish the previous query's plan and markers, published after the reply")
    ap.add_argument("--no-roadmap", action="store_true", help="publish_roadmap:=false")
    ap.add_argument("--no-wait-roadmap", action="store_true",
                    help="measure right after the map is accepted, while its map roadmap may still be building")
    ap.add_argument("--params-file", type=Path, default=ROOT / "config" / "planner.yaml")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="extra node parameter, e.g. --set path_resolution:=0.1 (repeatable)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench_out" / "bench_ros.json")
    ap.add_argument("--build-dir", type=Path, default=ROOT / "bench_out" / "rcl_client",
                    help="where the C client is compiled")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.requests < 1 or args.warmup < 0 or not args.pause >= 0:
        ap.error("--requests must be >= 1, --warmup and --pause >= 0")

    os.environ.setdefault("HOME", tempfile.gettempdir())
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="lego-bench-roslog-"))
    os.environ["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"

    sys.path.insert(0, str(ROOT / "scripts"))
    from rcl_client.compiled_client import CompiledClient, CompiledClientBuildFailed, CompiledClientUnavailable

    try:
        clients, binary, note = choose_clients(args.client, args.build_dir)
    except (CompiledClientUnavailable, CompiledClientBuildFailed) as e:
        print(f"bench_ros: --client {args.client}: the C client cannot be built: {e}", file=sys.stderr)
        return 2
    print(f"clients: {note}", flush=True)

    from lego_core.domains.map_files import load_map_yaml
    from lego_core.errors import ErrorCode
    from lego_planner_msgs.srv import PlanPath

    from lego_planner_ros.client import ClientSession, pose, start_node, stop_node
    from lego_planner_ros.convert import map_to_msg

    tb3 = load_map_yaml(ROOT / "maps" / "tb3_sandbox.yaml")
    depot = load_map_yaml(ROOT / "maps" / "depot.yaml")
    maps = [("tb3_sandbox 384x384", tb3.data, tb3.resolution, tb3.origin),
            (f"depot {depot.data.shape[1]}x{depot.data.shape[0]}", depot.data, depot.resolution, depot.origin),
            ("warehouse 2000x2000", warehouse_map(2000, args.seed), 0.05, (0.0, 0.0, 0.0))]
    tmp = Path(tempfile.mkdtemp(prefix="lego-bench-"))
    log = tmp / "node.log"
    params = {"publish_roadmap": not args.no_roadmap}
    for kv in args.set:
        k, _, v = kv.replace(":=", "=").partition("=")
        params[k.strip()] = v.strip()
    proc = start_node(args.params_file, params=params, log_path=log)
    report = {"params_file": str(args.params_file), "overrides": {k: str(v) for k, v in params.items()},
              "publish_roadmap": not args.no_roadmap, "clients": clients, "clients_note": note, "pause_s": args.pause,
              "requests": args.requests, "cpu_count": os.cpu_count(), "load_average_start": os.getloadavg(),
              "maps": []}
    mismatched = 0
    c_client = None
    try:
        with ClientSession("lego_bench_client") as cs:
            client = cs.create_client(PlanPath, "plan_path")
            cs.wait_for_service(client, 60.0)
            if binary is not None:
                c_client = CompiledClient(binary, wait=60.0, node_name="lego_bench_rcl_client",
                                          log_path=tmp / "rcl_client.log")

            def ask(name, s, g):
                """(round trip s, error code, poses, planning s, client CPU s) of one query by client ``name``."""
                if name == "c":
                    r = c_client.call(s, g)
                    return r.round_trip_s, r.error_code, r.poses, r.planning_time_s, r.client_cpu_s
                req = PlanPath.Request()
                req.start, req.goal, req.use_start = pose(*s), pose(*g), True
                c = time.process_time()
                t = time.perf_counter()
                resp = cs.call(client, req, timeout=60.0)
                dt = time.perf_counter() - t
                return (dt, resp.error_code, len(resp.path.poses),
                        resp.planning_time.sec + resp.planning_time.nanosec * 1e-9, time.process_time() - c)

            cpu0, t_idle = process_cpu_s(proc.pid), time.monotonic()
            time.sleep(1.0)
            report["node_idle_cpu_ms_per_s"] = round((process_cpu_s(proc.pid) - cpu0) * 1e3
                                                     / (time.monotonic() - t_idle), 3)

            for k, (name, data, res, origin) in enumerate(maps):
                t0 = time.monotonic()
                cs.publish_map(map_to_msg(data, res, origin))
                wait_log(log, r"map #\d+ accepted", k + 1, 120.0)
                map_ready = time.monotonic() - t0
                roadmap_ready = None
                if not args.no_wait_roadmap:
                    wait_log(log, rf"map #{k + 1}: map roadmap (ready|build failed)", 1, 300.0)
                    roadmap_ready = time.monotonic() - t0
                pairs = pick_queries(data, res, origin, 0.2, args.requests + args.warmup,
                                     args.seed + k)
                # per client, per measured query: (rtt s, code, poses, planning s, client CPU s, 0 if it asked
                # first else 1, node CPU s); the node's CPU of a query is from its request to the next one:
                # its publisher worker's plan and markers, after the reply, included when --pause gives it
                # the time (back to back, part of them lands on the next request), and the idle CPU between
                got = {c: [] for c in clients}
                last = None  # (client, answer) of the previous request, whose node CPU is still open
                for i, (s, g) in enumerate(pairs):
                    for order, c in enumerate(clients if i % 2 == 0 else clients[::-1]):
                        time.sleep(args.pause)
                        node_cpu = process_cpu_s(proc.pid)
                        if last is not None:
                            last[0].append(last[1] + (node_cpu - last[2],))
                        answer = ask(c, s, g) + (order,)
                        last = (got[c], answer, node_cpu) if i >= args.warmup else None
                time.sleep(args.pause)
                last[0].append(last[1] + (process_cpu_s(proc.pid) - last[2],))
                row = {"map": name, "cells": int(data.size), "map_publish_to_ready_s": round(map_ready, 3),
                       "map_publish_to_map_roadmap_s": roadmap_ready and round(roadmap_ready, 3), "clients": {}}
                for c, answers in got.items():
                    rtt, codes_, poses, plan_t, client_cpu, order, node_cpu = zip(*answers)
                    codes = {}
                    for code in codes_:
                        codes[ErrorCode(code).name] = codes.get(ErrorCode(code).name, 0) + 1
                    row["clients"][c] = {"round_trip_ms": summary(np.array(rtt) * 1e3),
                                         "planning_ms": summary(np.array(plan_t) * 1e3),
                                         "client_cpu_ms": summary(np.array(client_cpu) * 1e3),
                                         "node_cpu_ms": summary(np.array(node_cpu) * 1e3),
                                         "poses": summary(poses), "codes": codes,
                                         "per_query": {"round_trip_ms": [round(v * 1e3, 3) for v in rtt],
                                                       "node_cpu_ms": [round(v * 1e3, 3) for v in node_cpu],
                                                       "asked_first": [o == 0 for o in order]}}
                if len(clients) == 2:
                    diff = [{"query": i, "python": a[1:3], "c": b[1:3]}
                            for i, (a, b) in enumerate(zip(got["python"], got["c"])) if a[1:3] != b[1:3]]
                    row["replies_compared"] = len(got["c"])
                    row["mismatches"] = diff
                    mismatched += len(diff)
                report["maps"].append(row)
                for c, r in row["clients"].items():
                    rt, pl = r["round_trip_ms"], r["planning_ms"]
                    print(f"{name:22s} {c:6s} round trip median {rt['median']:7.1f} ms  p95 {rt['p95']:7.1f} ms  "
                          f"max {rt['max']:7.1f} ms | planning median {pl['median']:6.1f} ms p95 {pl['p95']:6.1f} ms"
                          f" | CPU median client {r['client_cpu_ms']['median']:5.1f} node {r['node_cpu_ms']['median']:5.1f} ms"
                          f" | poses median {r['poses']['median']:.0f} | {r['codes']}", flush=True)
                print(f"{name:22s} map ready {map_ready:.2f} s"
                      + (f", map roadmap {roadmap_ready:.2f} s" if roadmap_ready is not None else "")
                      + (f" | replies agree (code, poses): {row['replies_compared'] - len(row['mismatches'])}"
                         f"/{row['replies_compared']}" if "mismatches" in row else ""), flush=True)
    finally:
        c_rc = c_client.close() if c_client is not None else None
        rc = stop_node(proc, signal.SIGINT)
    report["node_exit_code"] = rc
    report["c_client_exit_code"] = c_rc
    report["load_average_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    print(f"node exit code {rc}" + (f", C client exit code {c_rc}" if c_rc is not None else "")
          + f"; load average {report['load_average_start'][0]:.2f} -> {report['load_average_end'][0]:.2f};"
          f" wrote {args.out}")
    if mismatched:
        print(f"bench_ros: {mismatched} queries got a different (code, poses) from the two clients", file=sys.stderr)
    return 0 if rc == 0 and c_rc in (None, 0) and not mismatched else 1


if __name__ == "__main__":
    sys.exit(main())
