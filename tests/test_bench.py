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


@pytest.mark.fmu
def test_streamed_results_stay_on_disk(tmp_path):
    """The premise of ``rss_growth_ratio``: a streaming Recorder's run never loads its CSV back (writing the sidecar
    once read the whole file, so peak memory grew with simulated time)."""
    from tests.isolated import BUILD_SSP, run_isolated

    ssp = BUILD_SSP / "quarter_car.ssp"
    if not ssp.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    res = run_isolated(f"""
        import json
        from trailarm.cosim.master import Master
        from trailarm.cosim.recorder import Recorder
        with Master({str(ssp)!r}, observers=[Recorder(path={str(tmp_path / "qc.csv")!r})]) as m:
            res = m.run(0.5)
        loaded = res._data is not None
        side = json.load(open({str(tmp_path / "qc.csv.json")!r}))
        print(json.dumps(dict(loaded=loaded, columns=side["columns"], rows=len(res.time))), flush=True)
        import os
        os._exit(0)  # pythonfmu 0.7.0 can abort at exit (docs/performance.md, "Found on the way")
    """)
    assert res["loaded"] is False
    assert res["columns"][0] == "time" and "plant.arm_angle" in res["columns"]
    assert res["rows"] == 501
