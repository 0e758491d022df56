"""lego-plan, the command line, as a user runs it."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

import lego_core

ROOT = Path(__file__).resolve().parents[2]
LEGO_PLAN = Path(sys.executable).parent / "lego-plan"


def run(*args):
    return subprocess.run([str(LEGO_PLAN), *map(str, args)], capture_output=True, text=True, timeout=120)


def test_plan_on_a_map_writes_json_and_png(tmp_path):
    p = run("--map", ROOT / "maps" / "depot.yaml", "--start", 2, 2, "--goal", 25, 12, "--robot-radius", 0.2,
            "--json", tmp_path / "out.json", "--png", tmp_path / "out.png", "--shortcut")
    assert p.returncode == 0, p.stderr
    out = json.loads((tmp_path / "out.json").read_text())
    assert out["success"] is True and out["error_code"] == 0 and out["error_msg"] == ""
    assert out["path"][0] == [2.0, 2.0] and out["path"][-1] == [25.0, 12.0]
    assert out["cost"] >= ((25 - 2) ** 2 + (12 - 2) ** 2) ** 0.5 and out["planning_time_s"] > 0
    assert {"num_nodes", "num_edges", "edges_checked", "search_iterations"} <= set(out["stats"])
    assert (tmp_path / "out.png").stat().st_size > 10_000
    assert "success: True" in p.stdout


def test_learned_sampler_is_the_default_and_falls_back_with_a_reason(tmp_path):
    # a wall world: the shipped 2D LEGO model plans
    p = run("--world-seed", 3, "--gap", "small", "--start", 0.1, 0.1, "--goal", 0.9, 0.9, "--json", tmp_path / "a.json")
    out = json.loads((tmp_path / "a.json").read_text())
    assert out["sampler"] == "lego" and "sampler: lego" in p.stdout
    assert p.returncode == (0 if out["success"] else 1)
    assert out["stats"]["num_learned_nodes"] == 150 and out["stats"]["sampler"] == "lego"
    # (--roadmap sampled below: the sampler answers, not the default's cold grid search)
    # the map model (the default on maps) on a map it never saw, for a robot in its range: used
    p = run("--map", ROOT / "maps" / "tb3_sandbox.yaml", "--start", -1.5, -0.5, "--goal", 1.5, 0.5,
            "--robot-radius", 0.2, "--roadmap", "sampled", "--json", tmp_path / "m.json")
    out = json.loads((tmp_path / "m.json").read_text())
    assert out["sampler"] == "lego" and out["stats"]["num_learned_nodes"] == 150, p.stderr
    # ... for lego-plan's default robot radius 0: out of the model's range, Halton plans, stderr says why
    p = run("--map", ROOT / "maps" / "tb3_sandbox.yaml", "--start", -1.5, -0.5, "--goal", 1.5, 0.5,
            "--roadmap", "sampled", "--json", tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["sampler"] == "halton(fallback)"
    assert "robot radius 0 m is outside" in p.stderr and "falling back to Halton" in p.stderr
    # the depot model (a CVAE of one map) on another map: refused, Halton plans, and stderr says why
    p = run("--map", ROOT / "maps" / "tb3_sandbox.yaml", "--start", -1.5, -0.5, "--goal", 1.5, 0.5,
            "--model", ROOT / "models" / "lego_depot.pt", "--roadmap", "sampled", "--json", tmp_path / "b.json")
    out = json.loads((tmp_path / "b.json").read_text())
    assert out["sampler"] == "halton(fallback)"
    assert "trained on another map" in p.stderr and "falling back to Halton" in p.stderr
    # the depot model on the depot map inflated for another robot: used, with a note
    p = run("--map", ROOT / "maps" / "depot.yaml", "--start", 2, 2, "--goal", 25, 12, "--roadmap", "sampled",
            "--json", tmp_path / "c.json", "--model", ROOT / "models" / "lego_depot.pt")
    assert json.loads((tmp_path / "c.json").read_text())["sampler"] == "lego"
    assert "trained with robot radius 0.2 m, this map is inflated by 0 m" in p.stderr
    # a model file that is not there
    p = run("--world-seed", 3, "--start", 0.1, 0.1, "--goal", 0.9, 0.9, "--model", tmp_path / "none.pt")
    assert "none.pt' not found" in p.stderr and "falling back to Halton" in p.stderr
    assert "sampler: halton(fallback)" in p.stdout


def test_plan_errors_have_codes_and_exit_1(tmp_path):
    p = run("--map", ROOT / "maps" / "depot.yaml", "--start", -5, 2, "--goal", 25, 12, "--json", tmp_path / "e.json")
    assert p.returncode == 1
    out = json.loads((tmp_path / "e.json").read_text())
    assert out["success"] is False and out["error_code"] == 203 and "outside" in out["error_msg"]
    assert out["cost"] is None and out["path"] == []


def test_missing_map_is_a_clear_error():
    p = run("--map", "/nonexistent/map.yaml", "--start", 0, 0, "--goal", 1, 1)
    assert p.returncode == 2 and "not found" in p.stderr


def test_lego_core_never_imports_ros():
    code = ("import sys, pkgutil, importlib, lego_core\n"
            "for m in pkgutil.walk_packages(lego_core.__path__, 'lego_core.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'nav_msgs', 'geometry_msgs')]\n"
            "assert not bad, bad\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert lego_core.__version__


def test_summary_line_says_what_answered():
    from lego_core.cli.plan import _search_summary

    grid = _search_summary({"roadmap": "grid", "num_nodes": 12, "grid_search_time": 0.004})
    assert grid.startswith("grid search (cold map): 12 cells") and "4.0 ms" in grid
    lazy = _search_summary({"num_nodes": 500, "num_edges": 9000, "edges_checked": 120, "search_iterations": 3})
    assert lazy == "roadmap: 500 nodes, 9000 edges, 120 checked, 3 lazy iterations, 0 densification rounds"


def test_learned_radius_scale_and_decoder_precision_reach_the_planner(monkeypatch, capsys, tmp_path):
    from lego_core.cli import plan as plan_cli

    seen = []

    class Recording(plan_cli.Planner):
        def __init__(self, domain, sampler=None, config=None, **kw):
            super().__init__(domain, sampler, config, **kw)
            seen.append((config, self.learned_radius_scale()))

    monkeypatch.setattr(plan_cli, "Planner", Recording)
    common = ["--world-seed", "3", "--start", "0.1", "0.1", "--goal", "0.9", "0.9", "--sampler", "halton"]
    assert plan_cli.main(common + ["--learned-radius-scale", "0.25", "--decoder-precision", "float32"]) == 0
    cfg, scale = seen[-1]
    assert (cfg.learned_radius_scale, cfg.decoder_precision, scale) == (0.25, "float32", 0.25)
    assert plan_cli.main(common) == 0  # defaults: the world's scale (a wall world: the paper's 1.0)
    assert (seen[-1][0].learned_radius_scale, seen[-1][0].decoder_precision, seen[-1][1]) == (None, "bfloat16", 1.0)
    assert plan_cli.main(["--map", str(ROOT / "maps" / "depot.yaml"), "--start", "2", "2", "--goal", "25", "12",
                          "--robot-radius", "0.2", "--sampler", "halton"]) == 0
    assert seen[-1][1] == 0.5  # on a map: the map's default
    capsys.readouterr()
    n = len(seen)
    assert plan_cli.main(common + ["--learned-radius-scale", "1.5"]) == 2
    assert "learned_radius_scale must lie in (0, 1]" in capsys.readouterr().err and len(seen) == n
    with pytest.raises(SystemExit):  # argparse: not one of the choices
        plan_cli.main(common + ["--decoder-precision", "float16"])
    assert "invalid choice: 'float16'" in capsys.readouterr().err
