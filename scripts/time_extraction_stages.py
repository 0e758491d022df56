"""Where a 2D dataset problem's time goes: world graphs, drawing, preparing, and each scheme's extraction.

  PYTHONPATH=. python scripts/time_extraction_stages.py --worlds 10 --problems 2

The worlds and problems are lego-dataset's (walls, mixed gaps, seed 0, config/dataset.yaml). Each
scheme is timed alone on the same prepared graphs; "lego given diverse" is LEGO reusing the diverse
scheme's path set, as ``lego-dataset --scheme lego,diverse,...`` does (generate.extract_schemes).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lego_core.data.generate import build_world, extract_schemes, load_config, world_specs  # noqa: E402
from lego_core.data.problems import problem_rng, sample_problem  # noqa: E402
from lego_core.extraction import get_scheme, prepare  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--worlds", type=int, default=10)
    p.add_argument("--problems", type=int, default=2)
    a = p.parse_args(argv)
    cfg = load_config(None, {"family": "walls", "gap": "mixed", "worlds": a.worlds, "problems": a.problems, "seed": 0})
    stages = ["world graphs", "draw problem", "prepare", "sp", "bottleneck", "diverse", "lego", "lego given diverse"]
    t = dict.fromkeys(stages, 0.0)
    n = 0
    for spec in world_specs(cfg):
        t0 = time.perf_counter()
        wg = build_world(spec, cfg)
        t["world graphs"] += time.perf_counter() - t0
        for j in range(cfg.problems):
            t0 = time.perf_counter()
            problem, _ = sample_problem(wg, problem_rng(cfg.seed, spec.index, j), cfg.max_attempts)
            t["draw problem"] += time.perf_counter() - t0
            if problem is None:
                continue
            n += 1
            t0 = time.perf_counter()
            graphs = prepare(problem, wg.dense, wg.sparse)
            t["prepare"] += time.perf_counter() - t0
            for s in ("sp", "bottleneck", "diverse", "lego"):
                t0 = time.perf_counter()
                get_scheme(s).extract_graphs(graphs, cfg.extraction)
                t[s] += time.perf_counter() - t0
            shared = extract_schemes(graphs, ("diverse", "lego"), cfg.extraction)
            t["lego given diverse"] += shared["lego"].stats["time_s"]
    print(f"{n} problems on {a.worlds} worlds (ms per problem)")
    for k in stages:
        print(f"  {k:20s} {1e3 * t[k] / max(n, 1):8.1f}")
    common = t["world graphs"] + t["draw problem"] + t["prepare"]
    separate = 4 * common + t["sp"] + t["bottleneck"] + t["diverse"] + t["lego"]
    together = common + t["sp"] + t["bottleneck"] + t["diverse"] + t["lego given diverse"]
    print(f"four single-scheme runs {1e3 * separate / max(n, 1):.0f} ms per problem, one run of all four "
          f"{1e3 * together / max(n, 1):.0f} ms ({separate / together:.2f}x less)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
