"""``bench/run.py --quick`` runs end to end and writes a valid ``bench.json`` with every key (no timing asserted:
benchmarks are never timed tests; the figures themselves live in docs/performance.md)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
KEYS = ("controller_step_us", "controller_fmu_step_us", "quarter_car_rtf", "vehicle_rtf", "vehicle_inprocess_rtf",
        "fmi_overhead_ratio", "libcosim_speedup", "rss_growth_ratio", "report_wall_s",
        "quarter_car_master_us_per_step", "quarter_car_inprocess_us_per_step", "quarter_car_libcosim_us_per_step",
        "quarter_car_master_overhead_ratio", "quarter_car_libcosim_speedup")
#: undefined (left out) when a run shows no co-simulation overhead at all -- possible in the very short quick runs
OPTIONAL = ("libcosim_overhead_ratio", "quarter_car_libcosim_overhead_ratio")


@pytest.mark.fmu
def test_quick_bench_writes_valid_json(tmp_path):
    out, doc = tmp_path / "bench.json", tmp_path / "performance.md"
    doc.write_text("# notes kept\n\n<!-- bench:begin -->\nold table\n<!-- bench:end -->\n\ntail kept\n")
    proc = subprocess.run([sys.executable, str(REPO / "bench" / "run.py"), "--quick", "--out", str(out), "--doc",
                           str(doc)], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    bench = json.loads(out.read_text())
    assert bench["quick"] is True and bench["machine"]["cores"] >= 1
    for key in KEYS + tuple(k for k in OPTIONAL if k in bench):
        entry = bench[key]
        assert entry["min"] <= entry["median"] <= entry["max"], key
        assert all(math.isfinite(v) and v > 0 for v in entry["runs"]), key
        assert entry["met"] in (True, False, None), key
    # the bench checks its own premises: co-simulation == in-process loop, FMU == in-process channel
    assert bench["extra"]["quarter_car"]["cosim_equals_inprocess_bitwise"] is True
    assert bench["extra"]["vehicle"]["cosim_equals_inprocess_bitwise"] is True
    assert bench["extra"]["controller"]["fmu_bitwise_equal_to_inprocess"] is True
    text = doc.read_text()
    assert text.startswith("# notes kept") and text.rstrip().endswith("tail kept") and "old table" not in text
    assert "| `vehicle_rtf` |" in text
