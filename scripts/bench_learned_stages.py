#!/usr/bin/env python3
"""Per-stage CPU time of learned map queries, and their path cost paired against one variant.

  PYTHONPATH=. .venv/bin/python scripts/bench_learned_stages.py maps/depot.yaml 500 halton,0.5/0,0.5/6 100 1

Arguments: map, N, variants, queries (default 40), query seed (default 0). A variant is
``halton`` or ``S/K`` (the map model's sampler, ``learned_radius_scale`` S, ``learned_max_neighbours``
K; ``S`` alone: the domain's K). Warmed-up planners (roadmap "sampled", the node's other settings)
answer the same queries interleaved, two passes. The planner's and LazySP's clocks are patched to
``time.process_time``, so the stage times it reports are CPU seconds (under load, wall-clock stage
times inflate with preemption). Prints per variant the medians of the plan's CPU time and stages,
iterations, edges checked, edges the clearance marked valid and roadmap edges, and the mean path
cost over the grid optimum; then each variant's cost minus the first lego variant's, query by query
(mean +- standard error of the paired differences).
"""
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv) -> int:
    import torch

    torch.set_num_threads(1)
    import lego_core.planner as P
    import lego_core.search.lazysp as L

    clock = types.SimpleNamespace(perf_counter=time.process_time)
    P.time = clock  # stage times in CPU seconds (the deadline too)
    L.time = clock
    from lego_core.bench.map_problems import load_test_maps, map_queries
    from lego_core.samplers.registry import build_sampler

    mp, n, variants = argv[0], int(argv[1]), argv[2].split(",")
    nq = int(argv[3]) if len(argv) > 3 else 40
    seed = int(argv[4]) if len(argv) > 4 else 0
    with tempfile.TemporaryDirectory() as tmp:
        tm = load_test_maps([mp], 0.2, Path(tmp))[0]
    d = tm.domain
    queries = map_queries(d, nq, seed)
    planners = {}
    for v in variants:
        if v == "halton":
            planners[v] = P.Planner(d, build_sampler("halton", d, None), P.PlannerConfig(roadmap="sampled", num_samples=n))
        else:
            scale, _, k = v.partition("/")
            planners[v] = P.Planner(d, build_sampler("lego", d, str(ROOT / "models" / "lego_maps.pt")), P.PlannerConfig(
                roadmap="sampled", num_samples=n, learned_radius_scale=float(scale),
                learned_max_neighbours=int(k) if k else None))
        planners[v].warm_up()
    results = {v: [] for v in planners}
    for rep in range(2):
        for k, q in enumerate(queries):
            for v, pl in planners.items():
                results[v].append((pl.plan(q.start, q.goal, seed=rep * nq + k), q.optimum))
    keys = ("sampling_time", "roadmap_time", "search_time", "shortcut_time", "search_iterations", "edges_checked",
            "edges_surely_free", "num_edges")
    print(f"{mp} N={n}: cpu ms, " + ", ".join(keys) + " (medians; times in CPU ms)")
    for v, rs in results.items():
        row = [np.median([r.stats.get(key, 0) for r, _ in rs]) for key in keys]
        cost = np.mean([r.cost / o for r, o in rs if r.success])
        total = np.median([r.planning_time_s for r, _ in rs]) * 1e3
        print(f"{v:9s} ok {sum(r.success for r, _ in rs)}/{len(rs)} cost {cost:.3f} cpu {total:.3f} "
              + " ".join(f"{x * 1e3:.3f}" if i < 4 else f"{x:.0f}" for i, x in enumerate(row)))
    ref = next((v for v in results if v != "halton"), None)
    if ref:
        base = np.array([r.cost / o if r.success else np.nan for r, o in results[ref]])
        for v, rs in results.items():
            diff = np.array([r.cost / o if r.success else np.nan for r, o in rs]) - base
            diff = diff[np.isfinite(diff)]
            print(f"cost {v} - {ref}: {diff.mean():+.4f} +- {diff.std(ddof=1) / np.sqrt(len(diff)):.4f} "
                  f"(mean +- s.e., {len(diff)} paired)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
