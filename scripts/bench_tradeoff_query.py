#!/usr/bin/env python3
"""The cost of a learned query on a map, before and after issue 13's cuts, next to a Halton query.

  PYTHONPATH=. .venv/bin/python scripts/bench_tradeoff_query.py                  # depot, N 200 500 1000
  PYTHONPATH=. .venv/bin/python scripts/bench_tradeoff_query.py --sizes 500 --profile lego-after

Per N, warmed-up planners on one map (roadmap "sampled", the node's settings: PRM* radius, 30 %
learned, anytime, shortcut; the benchmark's queries, lego_core/bench/map_problems.py) answer the
same queries, *interleaved* (query k by every variant before query k+1), so load changes on a
shared machine hit every variant alike:

* ``halton``: Halton nodes only;
* ``lego-before``: the learned sampler as shipped (float32 decoder, learned nodes connected with
  the full r-disc radius);
* ``lego-radius``: learned nodes connected within ``--radius-scale`` (0.35) of the radius;
* ``lego-after``: that and the bfloat16 decoder (the maps benchmark's setting).

Printed per variant: median / mean time, the ratio of medians to halton's, mean cost over the
16-connected grid optimum, and the median per-query sampling / search / roadmap times and edges
checked (the planner's stats; medians, as a preempted query on a busy machine swamps a mean). ``--profile VARIANT``: cProfile of that variant's queries after.
"""
from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--map", default="maps/depot.yaml")
    p.add_argument("--model", default=str(ROOT / "models" / "lego_depot.pt"))
    p.add_argument("--sizes", default="200,500,1000")
    p.add_argument("--queries", type=int, default=40)
    p.add_argument("--repeats", type=int, default=2, help="passes over the queries (new draws each pass)")
    p.add_argument("--radius-scale", type=float, default=0.35)
    p.add_argument("--learned-ratio", type=float, default=0.3, help="share of the roadmap from the learned sampler")
    p.add_argument("--profile", default="", help="a variant to profile after the table")
    a = p.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from lego_core.bench.map_problems import load_test_maps, map_queries
    from lego_core.planner import Planner, PlannerConfig
    from lego_core.samplers.registry import build_sampler

    with tempfile.TemporaryDirectory() as tmp:
        tm = load_test_maps([a.map], 0.2, Path(tmp))[0]
    d = tm.domain
    queries = map_queries(d, a.queries, 0)
    variants = {"halton": (None, 1.0, "float32"), "lego-before": (a.model, 1.0, "float32"),
                "lego-radius": (a.model, a.radius_scale, "float32"), "lego-after": (a.model, a.radius_scale, "bfloat16")}
    for n in [int(x) for x in a.sizes.split(",")]:
        planners = {}
        for name, (model, scale, precision) in variants.items():
            sampler = build_sampler("lego" if model else "halton", d, model)
            if model and precision != "float32":
                sampler.set_decoder_precision(precision)
            planners[name] = Planner(d, sampler, PlannerConfig(
                roadmap="sampled", num_samples=n, learned_ratio=a.learned_ratio, learned_radius_scale=scale))
            planners[name].warm_up()
        out = {name: [] for name in planners}
        for rep in range(a.repeats):
            for k, q in enumerate(queries):
                for name, pl in planners.items():
                    out[name].append((pl.plan(q.start, q.goal, seed=rep * len(queries) + k), q.optimum))
        base = np.median([r.planning_time_s for r, _ in out["halton"]])
        print(f"\n{tm.name}, N = {n}, {len(queries)} queries x {a.repeats}")
        print(f"{'variant':12s} {'ok':>7s} {'median ms':>9s} {'mean ms':>8s} {'/halton':>7s} {'cost':>6s} "
              f"{'sample':>6s} {'search':>6s} {'roadmap':>7s} {'edges':>6s}")
        for name, rs in out.items():
            t = np.array([r.planning_time_s for r, _ in rs]) * 1e3
            cost = np.mean([r.cost / o for r, o in rs if r.success])

            def mean(key):  # medians: under load, means are dominated by the odd preempted query
                return np.median([r.stats.get(key, 0.0) for r, _ in rs])

            print(f"{name:12s} {sum(r.success for r, _ in rs):3d}/{len(rs):3d} {np.median(t):9.2f} {t.mean():8.2f} "
                  f"{np.median(t) / (base * 1e3):7.2f} {cost:6.3f} {mean('sampling_time') * 1e3:6.2f} "
                  f"{mean('search_time') * 1e3:6.2f} {mean('roadmap_time') * 1e3:7.2f} {mean('edges_checked'):6.0f}")
        if a.profile in planners:
            prof = cProfile.Profile()
            prof.enable()
            for k, q in enumerate(queries):
                planners[a.profile].plan(q.start, q.goal, seed=10_000 + k)
            prof.disable()
            pstats.Stats(prof).sort_stats("cumulative").print_stats(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
