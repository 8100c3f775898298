"""Long and repeated runs (issue 13, item 6).

* ``soak``: a 1-hour simulated drive of the full vehicle (Vehicle + 4 AlqController FMUs, our master, 1 kHz) on an
  ISO 8608 class D road at 50 km/h: no NaN anywhere in the recorded signals, resident memory flat (the growth between
  10 minutes and 60 minutes of simulated time stays under 20 MB), no envelope warning, status completed.
* ``soak``: 200 instantiate/initialize/step/terminate/free cycles of every project FMU in one process: every call
  succeeds, the last cycle's outputs equal the first's bit for bit, memory growth per cycle is bounded.
* default suite: the same cycle test with 10 cycles per FMU.

Runs in fresh processes (fmi-notes §1.3); ``make soak`` runs the marked ones.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from isolated import BUILD_SSP, project_fmu, run_isolated

CYCLES = """
import json, resource, sys
from pathlib import Path
from trailarm.cosim.fmi import FmuArchive, Instance, read_model

def rss_kb():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])

out = {}
for path in sys.argv[1:]:
    model = read_model(path)
    archive = FmuArchive(model)
    outs = [v for v in model.outputs if v.type == "Real"]
    first = last = None
    rss = []
    for cycle in range(CYCLES):
        inst = Instance(archive, f"i{cycle}")
        inst.instantiate()
        assert inst.setup_experiment(0.0, 1.0) == 0
        assert inst.enter_initialization_mode() == 0
        assert inst.exit_initialization_mode() == 0
        for n in range(20):
            assert inst.do_step(n * 1e-3, 1e-3) == 0, list(inst.messages)
        status, values = inst.get_values(outs)
        assert status == 0
        first = values if first is None else first
        last = values
        inst.close()
        assert inst.state == "freed"
        rss.append(rss_kb())
    archive.cleanup()
    out[model.model_name] = {"equal": first == last, "rss_kb": rss, "n": CYCLES}
print(json.dumps(out))
"""


def _cycles(n: int) -> dict:
    paths = [str(project_fmu(name)) for name in ("AlqController", "QuarterCar", "Vehicle")]
    code = CYCLES.replace("CYCLES", str(n)).replace("sys.argv[1:]", repr(paths))
    return run_isolated(code, timeout=3000)


def _check_cycles(result: dict, n: int, per_cycle_kb: float) -> None:
    assert set(result) == {"AlqController", "QuarterCar", "Vehicle"}
    for name, r in result.items():
        assert r["equal"], f"{name}: the last cycle's outputs differ from the first's"
        rss = r["rss_kb"]
        half = len(rss) // 2
        growth = (rss[-1] - rss[half]) / max(1, len(rss) - 1 - half)
        assert growth < per_cycle_kb, f"{name}: RSS grows {growth:.0f} kB per cycle ({rss[half]} -> {rss[-1]} kB)"


def test_instantiate_free_cycles_sample():
    _check_cycles(_cycles(10), 10, per_cycle_kb=2000)


@pytest.mark.soak
def test_200_instantiate_free_cycles_of_every_fmu():
    result = _cycles(200)
    print(json.dumps({k: {"rss_first": v["rss_kb"][0], "rss_mid": v["rss_kb"][100], "rss_last": v["rss_kb"][-1]}
                      for k, v in result.items()}))
    _check_cycles(result, 200, per_cycle_kb=50)


DRIVE = """
import json, math
from pathlib import Path
import numpy as np
from trailarm.cosim.master import Master
from trailarm.cosim.recorder import Recorder, StepHook

def rss_kb():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])

rss = []
def sample(n, t, master):
    rss.append((t, rss_kb()))

names = ["vehicle.acc_heave", "vehicle.acc_driver", "vehicle.heave", "vehicle.pitch", "vehicle.roll",
         "vehicle.a_FL", "vehicle.a_MR", "vehicle.tau_app_FL", "vehicle.tyre_RR", "ctrl_FL.tau_cmd",
         "ctrl_MR.tau_cmd", "ctrl_FL.theta_hat_b0"]
csv = Path(OUT) / "drive.csv"
params = {"vehicle.road_kind": "iso8608", "vehicle.road_class": "D", "vehicle.road_speed": 50 / 3.6}
with Master(SSP, params=params, observers=[Recorder(names, path=csv, decimation=10),
                                           StepHook(sample, every=60_000)]) as m:
    res = m.run(STOP)
data = np.loadtxt(csv, delimiter=",", skiprows=1)
print(json.dumps({"status": res.status, "rows": len(data), "finite": bool(np.isfinite(data).all()),
                  "rss": rss, "warnings": res.meta["warnings"], "wall": res.meta["wall_time"],
                  "rtf": res.meta["real_time_factor"], "peak_acc": float(np.abs(data[:, 1]).max())}))
"""


@pytest.mark.soak
def test_one_hour_drive_on_an_iso8608_class_d_road_at_50_kmh(tmp_path):
    code = DRIVE.replace("OUT", repr(str(tmp_path))).replace("SSP", repr(str(BUILD_SSP / "vehicle.ssp")))
    r = run_isolated(code.replace("STOP", "3600.0"), timeout=7200)
    print(json.dumps({k: v for k, v in r.items() if k != "rss"}), r["rss"][::10])
    assert r["status"] == "completed" and r["rows"] == 360_001
    assert r["finite"], "NaN or inf in the recorded signals"
    assert r["warnings"] == []
    rss = dict(r["rss"])
    assert rss[3600.0] - rss[600.0] < 20_000, f"RSS grew from {rss[600.0]} kB (10 min) to {rss[3600.0]} kB (60 min)"
    assert 0.1 < r["peak_acc"] < 3 * 9.81
    assert np.isfinite(r["rtf"])
