"""The master's C step (cosim/native_step.c, issue 19): the Gauss-Seidel per-step body in one C call gives the same
bits, the same failure (component, function, time, step, FMU log) and the same observer calls as the Python loop, for
native and pythonfmu FMUs; each run in a fresh interpreter (pythonfmu FMUs share one per process)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.isolated import BUILD_SSP, REPO

_RUN = r"""
import json, sys
import numpy as np
from trailarm.cosim.master import Master
from trailarm.cosim.recorder import Recorder
import trailarm.cosim.native_step as ns
ssp, stop, names, params = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3]), json.loads(sys.argv[4])
steps = []
class Count:
    def on_start(self, master):
        pass
    def on_step(self, n, t, master):
        steps.append((n, t))
    def on_finish(self, master, status):
        pass
with Master(ssp, params=params, observers=[Recorder(names), Count()]) as m:
    res = m.run(stop)
print(json.dumps({"native": ns._function() is not None, "status": res.status, "error": str(res.error),
                  "steps": steps[-1] if steps else None, "n": len(steps),
                  "values": {k: np.asarray(res[k]).tobytes().hex() for k in names}}))
"""


def _run(ssp, stop, names, params, python_loop):
    env = dict(os.environ, TRAILARM_PYTHON_LOOP="1" if python_loop else "0")
    proc = subprocess.run([sys.executable, "-c", _RUN, str(ssp), str(stop), json.dumps(names), json.dumps(params)],
                          capture_output=True, text=True, timeout=600, cwd=REPO, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def built():
    from trailarm.cosim.native_step import default_library

    if not default_library().is_file() or not (BUILD_SSP / "vehicle_all_native.ssp").is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    return BUILD_SSP


@pytest.mark.parametrize("system,stop,names,params", [
    ("vehicle_all_native", 2.0, ["vehicle.acc_driver", "ctrl_FL.tau_cmd", "vehicle.a_MR"], {}),
    ("quarter_car_all_native", 2.0, ["plant.acc_body", "controller.tau_cmd"], {"plant.road_kind": "sine"}),
    ("quarter_car", 0.5, ["plant.acc_body", "controller.tau_cmd"], {}),
])
def test_c_step_equals_the_python_loop(built, system, stop, names, params):
    a = _run(built / f"{system}.ssp", stop, names, params, python_loop=False)
    b = _run(built / f"{system}.ssp", stop, names, params, python_loop=True)
    assert a["native"] and not b["native"]
    assert a["status"] == b["status"] == "completed"
    assert a["steps"] == b["steps"] and a["n"] == b["n"] == round(stop / 1e-3)
    assert a["values"] == b["values"]


def test_c_step_reports_a_failing_step_like_the_python_loop(built):
    params = {"plant.road_h": 0.8, "plant.V_min_frac": 0.2, "plant.k_stop": 0.0, "plant.c_stop": 0.0}
    a = _run(built / "quarter_car_all_native.ssp", 2.0, ["plant.acc_body"], params, python_loop=False)
    b = _run(built / "quarter_car_all_native.ssp", 2.0, ["plant.acc_body"], params, python_loop=True)
    assert a["status"] == b["status"] == "stopped"
    assert a["error"] == b["error"] and "fmi2DoStep returned fmi2Error at t=0.116 s (step 116)" in a["error"]
    assert a["values"] == b["values"] and a["n"] == b["n"] == 116


# ---------------------------------------------------------------------------------------------- batched C loop
_RUN_BATCH = r"""
import json, sys
import numpy as np
from pathlib import Path
from trailarm.cosim.master import Master
from trailarm.cosim.recorder import Recorder, StepHook
import trailarm.cosim.native_step as ns
ssp, stop, names, params, csv, stop_at = (sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3]),
                                          json.loads(sys.argv[4]), sys.argv[5], int(sys.argv[6]))
batches = []
if ns.Batch is not None:
    call = ns.Batch.__call__
    def counted(self, n, nb):
        batches.append(nb - n)
        return call(self, n, nb)
    ns.Batch.__call__ = counted
hooked = []
def hook(n, t, master):
    hooked.append((n, t, master.get(names[0])))
    return n != stop_at
every = Recorder(names, chunk=700)                    # raw rows from C; chunks fill inside batches
decimated = Recorder(names, decimation=7, chunk=50)   # sampled in Python at its steps only
streamed = Recorder(names, path=csv)
with Master(ssp, params=params, observers=[every, decimated, StepHook(hook, every=333), streamed]) as m:
    res = m.run(stop)
d = decimated.results(res.meta, res.status)
streamed.results(res.meta, res.status)
print(json.dumps({"status": res.status, "error": str(res.error), "n": m.n, "hooked": hooked,
                  "batches": [len(batches), max(batches, default=0)],
                  "values": {k: np.asarray(res[k]).tobytes().hex() for k in names},
                  "steps": np.asarray(res.steps).tolist()[-3:], "rows": len(res.time),
                  "decimated": {k: np.asarray(d[k]).tobytes().hex() for k in names},
                  "csv": Path(csv).read_text(), "sidecar_steps": res.meta["n_steps"]}))
"""


def _run_batch(ssp, stop, names, params, csv, python_loop, stop_at=-1):
    env = dict(os.environ, TRAILARM_PYTHON_LOOP="1" if python_loop else "0")
    proc = subprocess.run([sys.executable, "-c", _RUN_BATCH, str(ssp), str(stop), json.dumps(names),
                           json.dumps(params), str(csv), str(stop_at)],
                          capture_output=True, text=True, timeout=600, cwd=REPO, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("system,stop,names,params,stop_at", [
    ("vehicle_all_native", 3.0, ["vehicle.acc_driver", "ctrl_FL.tau_cmd", "vehicle.a_MR"], {}, -1),
    ("quarter_car_all_native", 3.0, ["plant.acc_body", "controller.tau_cmd"], {"plant.road_kind": "sine"}, 1998),
])
def test_batched_c_loop_equals_the_python_loop(built, tmp_path, system, stop, names, params, stop_at):
    """Recorders (every step, decimated, streamed) and a step hook that reads a value and may stop the run: with
    only such observers the master runs batches of steps in one C call (native_step.Batch) and everything they
    see and record is the Python loop's, bit for bit and row for row."""
    a = _run_batch(built / f"{system}.ssp", stop, names, params, tmp_path / "a.csv", False, stop_at)
    b = _run_batch(built / f"{system}.ssp", stop, names, params, tmp_path / "b.csv", True, stop_at)
    assert b["batches"] == [0, 0]  # the Python loop
    n = round(stop / 1e-3) if stop_at < 0 else stop_at
    assert a["n"] == b["n"] == a["sidecar_steps"] == n and a["rows"] == b["rows"] == n + 1
    assert a["batches"][0] < n / 100 and a["batches"][1] > 100  # batched (at most to the next hook call)
    assert a["status"] == b["status"] == ("completed" if stop_at < 0 else "stopped")
    for key in ("hooked", "values", "steps", "decimated", "csv"):
        assert a[key] == b[key], key


def test_batched_c_loop_reports_a_failing_step_like_the_python_loop(built, tmp_path):
    params = {"plant.road_h": 0.8, "plant.V_min_frac": 0.2, "plant.k_stop": 0.0, "plant.c_stop": 0.0}
    ssp, names = built / "quarter_car_all_native.ssp", ["plant.acc_body"]
    a = _run_batch(ssp, 2.0, names, params, tmp_path / "a.csv", False)
    b = _run_batch(ssp, 2.0, names, params, tmp_path / "b.csv", True)
    assert a["status"] == b["status"] == "stopped" and a["batches"][0] >= 1
    assert a["error"] == b["error"] and "fmi2DoStep returned fmi2Error at t=0.116 s (step 116)" in a["error"]
    assert a["n"] == b["n"] == 116 and a["rows"] == b["rows"] == 117
    for key in ("hooked", "values", "steps", "decimated", "csv"):
        assert a[key] == b[key], key
