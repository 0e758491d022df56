"""Reports of a time-vs-cost run (``bench.tradeoff``): a table per panel, the dominance verdicts,
JSON, Markdown and the one plot (``viz.save_tradeoff_png``)."""
from __future__ import annotations

import json
from pathlib import Path

from lego_core.bench.report import _fmt, _render

#: The keys every row of a time-vs-cost JSON carries (tests/unit/test_tradeoff.py checks them).
ROW_KEYS = ("method", "kind", "num_samples", "status", "success_rate", "successes", "n", "ci95",
            "normalized_cost_mean", "normalized_cost_median", "plan_time_s_median", "plan_time_s_p95")


def _ms(v):
    return _fmt(v if v is None else v * 1e3, "{:.1f}")


def panel_lines(panel: dict, markdown: bool = False) -> list[str]:
    head = ["method", "N", "success", "95% CI (Wilson)", "median (ms)", "p95 (ms)", "norm. cost mean", "median"]
    rows = []
    for r in panel["rows"]:
        n = "-" if r.get("num_samples") is None else str(r["num_samples"])
        if r.get("status", "ok") != "ok":
            rows.append([r["method"], n, r["status"], "", "", "", "", ""])
            continue
        rows.append([r["method"], n, f"{r['success_rate']:.2f}", f"[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]",
                     _ms(r["plan_time_s_median"]), _ms(r["plan_time_s_p95"]), _fmt(r["normalized_cost_mean"]),
                     _fmt(r["normalized_cost_median"])])
    return _render(head, rows, markdown)


def _which(sizes: list) -> str:
    """"yes (N=...)" naming the candidate's sizes that beat a point, or "no"."""
    return f"yes (N={','.join(map(str, sizes))})" if sizes else "no"


def verdict_lines(panel: dict) -> list[str]:
    """The dominance checks and the times to a near-optimal path, one line each."""
    a = panel.get("analysis") or {}
    out = []
    for d in a.get("dominance", []):
        pts = ", ".join(f"N={p['num_samples']}: shorter {_which(p['shorter_at'])} / faster {_which(p['faster_at'])}"
                        for p in d["points"])
        out.append(f"{d['candidate']} vs {d['baseline']}: dominates {d['dominates']} "
                   f"(>= {d['shorter_by']:.0%} shorter and no slower at every point: {d['shorter_everywhere']}; "
                   f">= {d['faster_by']:g}x faster and no longer: {d['faster_everywhere']}) [{pts}]")
    near = a.get("time_to_near_optimal") or {}
    if near:
        parts = [f"{m} {_ms(v['time_s'])} ms (N={v['num_samples']})" if v and v.get("num_samples") else
                 (f"{m} {_ms(v['time_s'])} ms" if v else f"{m} never") for m, v in near.items()]
        out.append(f"time to mean cost <= {a['near_optimal_within']:g} x reference at success >= "
                   f"{a['near_optimal_min_success']:g}: " + "; ".join(parts))
        out.append(f"lego+anytime first to a near-optimal path: {a.get('lego_first_to_near_optimal')}")
    return out


def panel_title(result: dict, panel: dict) -> str:
    extra = ""
    if "map" in panel:
        m = panel["map"]
        extra = f" ({m['cells'][0]}x{m['cells'][1]} cells at {m['resolution']:g} m, robot radius {m['robot_radius']:g} m)"
    return f"{panel['name']}{extra}: {panel['num_problems']} problems, cost over the {result['cost_reference']}"


def print_report(result: dict) -> None:
    for panel in result["panels"]:
        print(f"\n{panel_title(result, panel)}")
        print("\n".join(panel_lines(panel)))
        for line in verdict_lines(panel):
            print(line)


def write_json(result: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2))


def write_markdown(result: dict, path: Path, command: str, plot: Path | None = None) -> None:
    lines = [f"# lego-bench: time vs cost ({result['domain']}, N = {', '.join(map(str, result['sizes']))})", "",
             f"Command: `{command}`", ""]
    for panel in result["panels"]:
        lines += [f"## {panel_title(result, panel)}", "", *panel_lines(panel, markdown=True), ""]
        lines += [f"- {v}" for v in verdict_lines(panel)] + [""]
        if panel.get("build_s"):
            lines += ["One-time per-map work (not in the times): " +
                      ", ".join(f"{k} {v:.2f} s" for k, v in panel["build_s"].items()), ""]
    lines += ["Success: share of problems solved (95% Wilson interval). Median time: over solved problems, "
              "p95: over all. Normalized cost: path cost over the reference, mean and median over solved problems.",
              "Dominance: a candidate point counts against a baseline point only at a success rate >= the "
              "baseline's (lego_core/bench/dominance.py)."]
    if plot is not None:
        lines += ["", f"![time vs cost]({plot.name})"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def write_plot(result: dict, path: Path) -> Path:
    """The one plot: a panel per test set, median time (x, log) vs mean normalized cost (y)."""
    from lego_core.viz import save_tradeoff_png

    return save_tradeoff_png(result["panels"], path, title=f"time vs cost, {result['domain']}: "
                             f"cost over the {result['cost_reference']}")
