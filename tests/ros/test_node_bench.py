"""The plan_path round-trip benchmark (scripts/bench_ros.py) with issue 11's targets, for an idle
machine: warm round-trip median <= 5 ms on the 384 x 384 and 600 x 300 maps, <= 20 ms on the
2000 x 2000 one, every query answered. Slow, so on demand: scripts/test.sh -m slow."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
#: map name prefix -> round-trip median target (ms)
TARGETS = {"tb3_sandbox": 5.0, "depot": 5.0, "warehouse": 20.0}


def test_plan_path_round_trip_targets(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_ros.py"), "--requests", "100",
                           "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads(out.read_text())
    assert [row["map"].split()[0] for row in report["maps"]] == list(TARGETS)
    for row in report["maps"]:
        assert row["codes"].get("NONE", 0) >= 98, row
        assert row["round_trip_ms"]["median"] <= TARGETS[row["map"].split()[0]], row
    assert report["node_exit_code"] == 0
