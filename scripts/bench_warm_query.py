#!/usr/bin/env python3
"""A warm map-roadmap query in-process, stage by stage: the node's planner on bench_ros's maps.

  PYTHONPATH=. .venv/bin/python scripts/bench_warm_query.py                 # the three maps
  PYTHONPATH=. .venv/bin/python scripts/bench_warm_query.py --maps depot --requests 200 --msg

The planner is the node's (``PlannerConfig`` with the node's tolerance, roadmap "map", Halton
sampler: the map roadmap answers every warm query), on scripts/bench_ros.py's maps (tb3_sandbox,
depot, the generated 2000 x 2000 warehouse; robot radius 0.2 m) and its queries (same seeds), with
the map roadmap built before the first query and ``--warmup`` queries first. Per query the script
times ``Planner.plan`` and, by wrapping the functions in this process (the code under test is not
changed), each stage inside it: validation, the joins (KD-tree + batched exact checks), the graph
search (the map roadmap's search kernel, or scipy's Dijkstra calls where that is what the code
runs), the pruning, ``path_cost``; with ``--msg`` also the node's ``path_to_msg`` (poses at the map
resolution) and ``stats_to_msg`` of the result (needs the ROS messages). Stages that the code
under test does not have are left out. The heap is frozen (``gc.freeze``) before the queries, as
the node does (lego_planner_ros/runner.py). Wall-clock medians / p95 in ms, and the CPU time
(``time.process_time``) of all ``Planner.plan`` calls; ``--out``: the figures as JSON.
Run it against another tree (the "before") with PYTHONPATH pointing there: the maps, queries and
wrapped names are looked up in the tree that is imported.

  PYTHONPATH=. .venv/bin/python scripts/bench_warm_query.py --compare-search

times the map roadmap's search alone on the same queries' joins, CPU time per search: scipy's
Dijkstra (``MapRoadmap._search(..., method="dijkstra")``) and the compiled A* with 0, 4, 8 and 16
landmarks (``search.roadmap_astar``), with the nodes each A* expanded and the largest relative
difference of its optimum from the Dijkstra's (trees with roadmap_astar only).
"""
from __future__ import annotations

import argparse
import gc
import importlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

#: (stage, module, attribute): wrapped if the imported tree has it. "search" is the map roadmap's
#: search method where it has one, else scipy's dijkstra as map_roadmap calls it (one or more calls
#: per query, summed).
STAGES = [("plan", "lego_core.planner", "Planner.plan"),
          ("validate", "lego_core.planner", "Planner._validate"),
          ("map_query", "lego_core.graphs.map_roadmap", "MapRoadmap.shortest_path"),
          ("joins", "lego_core.graphs.map_roadmap", "MapRoadmap._joins"),
          ("search", "lego_core.graphs.map_roadmap", "MapRoadmap._search"),
          ("search", "lego_core.graphs.map_roadmap", "dijkstra"),
          ("prune", "lego_core.graphs.map_roadmap", "prune_path"),
          ("path_cost", "lego_core.planner", "path_cost")]


def install_timers(acc: dict) -> list[str]:
    """Wrap the stages' functions so each call adds its wall time to ``acc[stage]``; the stages
    found (a stage's first name that exists wins)."""
    found = []
    for stage, mod_name, attr in STAGES:
        if stage in found:
            continue
        mod = importlib.import_module(mod_name)
        owner, _, name = attr.rpartition(".")
        holder = getattr(mod, owner) if owner else mod
        fn = getattr(holder, name, None)
        if fn is None:
            continue

        def wrapper(*a, _fn=fn, _stage=stage, **k):
            t = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                acc[_stage] = acc.get(_stage, 0.0) + time.perf_counter() - t

        setattr(holder, name, wrapper)
        found.append(stage)
    return found


def compare_search(name: str, mr, pairs) -> dict:
    """CPU ms per search on the queries' joins: scipy's Dijkstra and the A* with 0/4/8/16 landmarks."""
    from lego_core.search import roadmap_astar

    joins = [(np.asarray(s, float), np.asarray(g, float)) for s, g in pairs]
    joins = [(s, g, mr._joins(s, g)) for s, g in joins]
    joins = [(s, g, ns, ds, ng, dg) for s, g, (direct, (ns, ds), (ng, dg)) in joins if not direct and len(ns) and len(ng)]

    def through(s, g, nodes):
        return float(np.linalg.norm(np.diff(np.vstack([s, mr.vertices[nodes], g]), axis=0), axis=1).sum())

    rows, ref = {}, []
    for s, g, ns, ds, ng, dg in joins:
        c = time.process_time()
        nodes = mr._search(s, g, ns, ds, ng, dg, method="dijkstra")
        rows.setdefault("dijkstra", []).append((time.process_time() - c, 0))
        ref.append(through(s, g, nodes))
    entry = {"map": name, "searches": len(joins), "search_cpu_ms": {}}
    for count in (0, 4, 8, 16):
        c = time.process_time()
        table = roadmap_astar.landmark_distances(mr.graph, count) if count else None
        build = time.process_time() - c
        worst = 0.0
        for (s, g, ns, ds, ng, dg), best in zip(joins, ref):
            c = time.process_time()
            nodes, _, expanded = roadmap_astar.astar_csr(*mr._csr, mr._xy, ns, ds, ng, dg, g, table)
            rows.setdefault(f"astar_{count}", []).append((time.process_time() - c, expanded))
            worst = max(worst, abs(through(s, g, nodes) - best) / best)
        entry.setdefault("landmark_build_cpu_s", {})[count] = build
        entry.setdefault("max_rel_cost_diff", {})[count] = worst
    print(f"\n{name}: {len(joins)} searches (CPU ms per search; nodes expanded)")
    for k, v in rows.items():
        t, e = np.array(v).T
        entry["search_cpu_ms"][k] = {"median": float(np.median(t) * 1e3), "p95": float(np.percentile(t, 95) * 1e3),
                                     "expanded_median": float(np.median(e)), "expanded_p95": float(np.percentile(e, 95))}
        extra = "" if k == "dijkstra" else (
            f"   expanded median {np.median(e):.0f} p95 {np.percentile(e, 95):.0f}; landmarks built in "
            f"{entry['landmark_build_cpu_s'][int(k.split('_')[1])]:.3f} s; max rel. cost diff "
            f"{entry['max_rel_cost_diff'][int(k.split('_')[1])]:.1e}")
        print(f"  {k:10s} median {np.median(t) * 1e3:7.3f} ms   p95 {np.percentile(t, 95) * 1e3:7.3f} ms{extra}")
    return entry


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--maps", nargs="+", default=["tb3", "depot", "warehouse"], choices=["tb3", "depot", "warehouse"])
    ap.add_argument("--requests", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--msg", action="store_true", help="also time path_to_msg and stats_to_msg (ROS messages)")
    ap.add_argument("--compare-search", action="store_true",
                    help="time the search alone: scipy's Dijkstra and the A* with 0/4/8/16 landmarks")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)

    import lego_core
    root = Path(lego_core.__file__).resolve().parents[1]  # the tree under test
    sys.path.insert(0, str(root / "scripts"))
    from bench_ros import pick_queries, warehouse_map

    from lego_core.domains.map_files import load_map_yaml
    from lego_core.domains.occupancy import OccupancyGridDomain
    from lego_core.graphs.map_roadmap import MapRoadmap
    from lego_core.planner import Planner, PlannerConfig

    acc: dict = {}
    stages = install_timers(acc)
    if args.msg:
        os.environ.setdefault("HOME", "/tmp")
        from std_msgs.msg import Header

        from lego_planner_ros.convert import path_to_msg, stats_to_msg
        stages += ["path_to_msg", "stats_to_msg"]
    print(f"tree {root}; stages {stages}; load average {os.getloadavg()}", flush=True)
    report = {"tree": str(root), "load_avg_start": os.getloadavg(), "maps": []}
    order = {"tb3": 0, "depot": 1, "warehouse": 2}  # bench_ros's map index: its query seed offset
    for key in args.maps:
        if key == "warehouse":
            name, data, res, origin = "warehouse 2000x2000", warehouse_map(2000, args.seed), 0.05, (0.0, 0.0, 0.0)
        else:
            m = load_map_yaml(root / "maps" / ("tb3_sandbox.yaml" if key == "tb3" else "depot.yaml"))
            name, data, res, origin = f"{key} {m.data.shape[1]}x{m.data.shape[0]}", m.data, m.resolution, m.origin
        domain = OccupancyGridDomain(data, res, origin, robot_radius=0.2)
        planner = Planner(domain, config=PlannerConfig(goal_tolerance=0.25))  # the node's tolerance
        t = time.perf_counter()
        mr = MapRoadmap.of(domain)
        build_s = time.perf_counter() - t
        planner.warm_up()
        pairs = pick_queries(data, res, origin, 0.2, args.requests + args.warmup, args.seed + order[key])
        if args.compare_search:
            report["maps"].append(compare_search(name, mr, pairs[args.warmup:]))
            continue
        gc.collect()
        gc.freeze()  # as the node's runner does after start-up: the modules' objects out of the GC's passes
        rows, cpu, poses, failed = [], 0.0, [], 0
        for i, (s, g) in enumerate(pairs):
            acc.clear()
            c0 = time.process_time()
            result = planner.plan(s, g)
            c1 = time.process_time()
            if args.msg and result.success:
                header = Header(frame_id="map")
                t = time.perf_counter()
                msg = path_to_msg(result.path, header, res, 0.0)
                acc["path_to_msg"] = time.perf_counter() - t
                t = time.perf_counter()
                stats_to_msg(result.stats, "map_roadmap")
                acc["stats_to_msg"] = time.perf_counter() - t
                poses.append(len(msg.poses))
            if i < args.warmup:
                continue
            cpu += c1 - c0
            failed += not result.success
            rows.append(dict(acc, cost=result.cost, vertices=len(result.path)))
        entry = {"map": name, "nodes": len(mr.vertices), "arcs": int(mr.graph.nnz), "build_s": build_s,
                 "failed": failed, "cpu_ms_per_plan": 1e3 * cpu / len(rows),
                 "mean_cost": float(np.mean([r["cost"] for r in rows])),
                 "path_vertices_median": float(np.median([r["vertices"] for r in rows])),
                 "poses_median": float(np.median(poses)) if poses else None, "stages_ms": {}}
        for stage in stages:
            v = np.array([r.get(stage, 0.0) for r in rows]) * 1e3
            entry["stages_ms"][stage] = {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}
        report["maps"].append(entry)
        print(f"\n{name}: {entry['nodes']} nodes, {entry['arcs']} arcs (built in {build_s:.2f} s); "
              f"{len(rows)} queries, {failed} failed, mean cost {entry['mean_cost']:.4f} m, path vertices median "
              f"{entry['path_vertices_median']:.0f}" + (f", poses median {entry['poses_median']:.0f}" if poses else "")
              + f"; CPU {entry['cpu_ms_per_plan']:.3f} ms per plan")
        for stage, v in entry["stages_ms"].items():
            print(f"  {stage:12s} median {v['median']:7.3f} ms   p95 {v['p95']:7.3f} ms")
    report["load_avg_end"] = os.getloadavg()
    print(f"\nload average {report['load_avg_end']}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
