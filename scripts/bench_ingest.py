#!/usr/bin/env python3
"""In-process map ingest of a 2000 x 2000 map: the inflated domain and the node's world.

  .venv/bin/python scripts/bench_ingest.py --repeats 3

The map is bench_ros.py's warehouse (2000 x 2000 cells at 0.05 m), robot radius 0.2 m. First a
tb3_sandbox world is built (the node's first map: model look-up, imports), then ``--repeats``
times: ``OccupancyGridDomain`` alone, and ``lego_planner_ros.world.build_world`` (domain, sampler
choice, warmed-up planner; the map roadmap build it starts in the background is joined, untimed,
before the next repeat). The first repeat is a process's first big map (fresh pages for its
arrays), the node's case; run it in several fresh processes to see the spread.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)

    from bench_ros import warehouse_map

    from lego_core.domains.map_files import load_map_yaml
    from lego_core.domains.occupancy import OccupancyGridDomain
    from lego_core.geometry import edt
    from lego_core.graphs.map_roadmap import MapRoadmap
    from lego_planner_ros.convert import MapSnapshot
    from lego_planner_ros.params import Settings
    from lego_planner_ros.world import build_world

    s = Settings()
    tb3 = load_map_yaml(ROOT / "maps" / "tb3_sandbox.yaml")
    build_world(MapSnapshot(tb3.data, tb3.resolution, tb3.origin, "map", None, 1), s)
    MapRoadmap.join_builds()
    data = warehouse_map(2000, 0)
    domain_s, world_s = [], []
    for i in range(args.repeats):
        t = time.perf_counter()
        OccupancyGridDomain(data, 0.05, (0.0, 0.0, 0.0), robot_radius=s.robot_radius)
        domain_s.append(time.perf_counter() - t)
        t = time.perf_counter()
        build_world(MapSnapshot(data, 0.05, (0.0, 0.0, 0.0), "map", None, 2 + i), s)
        world_s.append(time.perf_counter() - t)
        MapRoadmap.join_builds()
    print(f"EDT backend: {'cv2' if edt.have_cv2() else 'scipy'}")
    print("domain build s:", [round(x, 3) for x in domain_s])
    print("build_world s (domain included):", [round(x, 3) for x in world_s])
    return 0


if __name__ == "__main__":
    sys.exit(main())
