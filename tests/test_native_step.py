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
