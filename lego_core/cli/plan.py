"""lego-plan: plan one query on a map_server map (or a generated 2D wall world) from the command line.

  lego-plan --map maps/depot.yaml --start 2 2 --goal 25 12 --png out.png --json out.json

The default sampler is ``lego``: the shipped model for the world (``models/lego_2d.pt`` for the
generated wall worlds, ``models/lego_maps.pt`` for a map: the map-agnostic model, used on any map
inside its range of resolutions and robot radii, 0.025-0.1 m and 0.1-0.4 m: give --robot-radius)
makes 30 % of the roadmap, Halton the rest. When the model is missing or does not fit the world
(e.g. the default robot radius 0), the query runs with Halton sampling and the reason is printed
(like the ROS node).
The planner defaults (shortcutting on, anytime densification, 2 s) are ``PlannerConfig``'s, the
same as the node's ``config/planner.yaml``.

Exit code 0 on success, 1 when planning failed (the JSON says why), 2 on bad arguments or files.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from lego_core.domains.map_files import MapFileError
from lego_core.domains.occupancy import OccupancyGridDomain
from lego_core.domains.point2d import WorldConfig, generate_world
from lego_core.graphs.map_roadmap import MapRoadmap
from lego_core.planner import ROADMAPS, Planner, PlannerConfig, answered_by
from lego_core.samplers.base import DECODER_PRECISIONS
from lego_core.samplers.registry import SamplerOptions, choose_sampler, is_learned, sampler_names
from lego_core.samplers.thinning import WALL_WORLD_SPACING

PROJECT_ROOT = Path(__file__).resolve().parents[2]
DEFAULTS = PlannerConfig()


def default_model(sampler: str, on_map: bool) -> Path:
    """The shipped model of a learned sampler: models/<sampler>_maps.pt on a map (the map-agnostic
    model; only lego_maps.pt is shipped), models/<sampler>_2d.pt in a generated wall world."""
    return PROJECT_ROOT / "models" / (f"{sampler}_maps.pt" if on_map else f"{sampler}_2d.pt")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lego-plan", description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--map", type=Path, help="map_server YAML (image, resolution, origin, thresholds)")
    src.add_argument("--world-seed", type=int, help="plan in a generated unit-square wall world with this seed")
    p.add_argument("--gap", default="small", choices=["large", "medium", "small", "mixed"],
                   help="gap class of the generated world (with --world-seed)")
    p.add_argument("--start", type=float, nargs=2, required=True, metavar=("X", "Y"))
    p.add_argument("--goal", type=float, nargs=2, required=True, metavar=("X", "Y"))
    p.add_argument("--robot-radius", type=float, default=0.0, help="metres; obstacles are inflated by it")
    p.add_argument("--occupied-threshold", type=int, default=65, help="cells >= this are obstacles (0..100)")
    p.add_argument("--allow-unknown", action="store_true", help="treat unknown (-1) cells as free")
    p.add_argument("--sampler", default="lego", choices=sampler_names(),
                   help="a learned sampler (CVAE checkpoint, --model) or a classic one")
    p.add_argument("--model", type=Path, default=None,
                   help="checkpoint of a learned sampler (default: models/<sampler>_2d.pt for --world-seed, "
                        "models/<sampler>_maps.pt for --map)")
    p.add_argument("--learned-ratio", type=float, default=DEFAULTS.learned_ratio,
                   help="share of the roadmap from a learned sampler (the rest: Halton)")
    p.add_argument("--learned-spacing", type=float, default=None,
                   help="keep learned nodes at least this far apart, thinned from 3x as many draws (default: "
                        "0.03 for --world-seed, as lego-bench; 0 for --map: on the depot map it only cost time)")
    p.add_argument("--learned-radius-scale", type=float, default=DEFAULTS.learned_radius_scale,
                   help="r-disc radius of learned nodes as a fraction of the roadmap's, in (0, 1] (default: the "
                        "world's: 0.5 on a map, 1.0 in a generated wall world)")
    p.add_argument("--decoder-precision", choices=DECODER_PRECISIONS, default=DEFAULTS.decoder_precision,
                   help="precision of a CVAE sampler's decoder (default bfloat16: faster where the CPU has it, "
                        "float32 where not; float32: the model's own draws; the map model has no decoder)")
    p.add_argument("--num-samples", type=int, default=DEFAULTS.num_samples)
    p.add_argument("--radius", type=float, default=None, help="r-disc connection radius (default: PRM* radius)")
    p.add_argument("--timeout", type=float, default=DEFAULTS.timeout, help="seconds")
    p.add_argument("--goal-tolerance", type=float, default=DEFAULTS.goal_tolerance,
                   help="metres a blocked goal may move")
    p.add_argument("--no-anytime", action="store_true", help="fixed roadmap: no densification")
    p.add_argument("--shortcut", action=argparse.BooleanOptionalAction, default=DEFAULTS.shortcut,
                   help="shortcut the path against the map (--no-shortcut: the roadmap path, as lego-bench)")
    p.add_argument("--seed", type=int, default=DEFAULTS.seed)
    p.add_argument("--roadmap", default=DEFAULTS.roadmap, choices=ROADMAPS,
                   help="map: the map's checked skeleton roadmap when it has a path (maps only); sampled: the "
                        "sampler + Halton roadmap (the paper's); auto: sampled first")
    p.add_argument("--json", type=Path, help="write the result as JSON here")
    p.add_argument("--png", type=Path, help="draw map, roadmap and path here")
    return p


def _search_summary(stats: dict) -> str:
    """One line on what answered: the grid search's cells, or the roadmap's size and LazySP's work."""
    if stats.get("roadmap") == "grid":
        return (f"grid search (cold map): {stats.get('num_nodes', 0)} cells on the path, "
                f"{stats.get('grid_search_time', 0.0) * 1e3:.1f} ms; the map roadmap builds after it")
    return (f"roadmap: {stats.get('num_nodes', 0)} nodes, {stats.get('num_edges', 0)} edges, "
            f"{stats.get('edges_checked', 0)} checked, {stats.get('search_iterations', 0)} lazy iterations, "
            f"{stats.get('densify_rounds', 0)} densification rounds")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.map is not None:
            domain = OccupancyGridDomain.from_map_file(args.map, robot_radius=args.robot_radius,
                                                       occupied_threshold=args.occupied_threshold,
                                                       allow_unknown=args.allow_unknown)
        else:
            domain = generate_world(WorldConfig(gap=args.gap), seed=args.world_seed)
        spacing = args.learned_spacing
        if spacing is None:
            spacing = WALL_WORLD_SPACING if args.map is None else 0.0
        options = SamplerOptions(min_spacing=spacing)
        config = PlannerConfig(num_samples=args.num_samples, learned_ratio=args.learned_ratio,
                               connection_radius=args.radius, timeout=args.timeout, anytime=not args.no_anytime,
                               goal_tolerance=args.goal_tolerance, shortcut=args.shortcut, seed=args.seed,
                               roadmap=args.roadmap, learned_radius_scale=args.learned_radius_scale,
                               decoder_precision=args.decoder_precision)
    except (MapFileError, ValueError) as exc:
        print(f"lego-plan: {exc}", file=sys.stderr)
        return 2
    model = (args.model or default_model(args.sampler, args.map is not None)) if is_learned(args.sampler) else None
    choice = choose_sampler(args.sampler, domain, model, options)
    for note in (choice.fallback_note, choice.model_note):
        if note:
            print(f"lego-plan: note: {note}", file=sys.stderr)
    planner = Planner(domain, choice.sampler, config)
    result = planner.plan(np.array(args.start), np.array(args.goal), keep_roadmap=args.png is not None)
    MapRoadmap.join_builds()  # a map roadmap build the query started: finish it before the process exits
    sampler_label = answered_by(result, choice.label)
    out = result.to_json()
    out["sampler"] = sampler_label
    summary = (f"sampler: {sampler_label}\nsuccess: {result.success}  code: {int(result.error_code)} {result.error_code.name}"
               + (f"  ({result.error_msg})" if result.error_msg else "")
               + f"\ncost: {result.cost:.4g}  waypoints: {len(result.path)}  time: {result.planning_time_s * 1e3:.1f} ms"
               + "\n" + _search_summary(result.stats))
    print(summary)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2))
    if args.png:
        from lego_core.viz import save_plan_png

        args.png.parent.mkdir(parents=True, exist_ok=True)
        save_plan_png(domain, result, args.png, title=f"lego-plan: {sampler_label}, {result.error_code.name}, "
                                                       f"cost {result.cost:.3g}")
        print(f"wrote {args.png}")
    return 0 if result.success else 1


if __name__ == "__main__":
    sys.exit(main())
