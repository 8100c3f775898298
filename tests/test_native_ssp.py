"""build/ssp/vehicle_native.ssp: the vehicle with four native controller FMUs (ssp/vehicle_native).

* libcosim (an independent C++ master) runs it and agrees with our Jacobi run;
* it is the vehicle.ssp closed loop (Python controllers) to 1e-12 of each signal's peak (the initial LQ gains differ in
  the last bits, tests/test_native_fmu.py, and the plant keeps those differences).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO, run_libcosim

NAMES = ["vehicle.a_FL", "vehicle.a_ML", "ctrl_FL.tau_cmd", "ctrl_MR.tau_cmd", "vehicle.acc_driver"]


@pytest.fixture(scope="module")
def built():
    wanted = {n: BUILD_SSP / f"{n}.ssp" for n in ("vehicle", "vehicle_native")}
    if not all(p.is_file() for p in wanted.values()):
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    return wanted


def test_vehicle_native_packs_the_native_controller(built):
    from trailarm.cosim.ssp import load_system

    system = load_system(built["vehicle_native"])
    kinds = {name: c.model.model_identifier if hasattr(c.model, "model_identifier") else c.source
             for name, c in system.components.items()}
    assert all("AlqControllerNative" in str(kinds[f"ctrl_{c}"]) for c in ("FL", "FR", "ML", "MR")), kinds


def test_libcosim_runs_vehicle_native_like_our_jacobi(built):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.cosim.ssp import load_system

    steps = 600
    system = load_system(built["vehicle_native"])
    wanted = [(n.split(".")[0], system.components[n.split(".")[0]].model.variables[n.split(".")[1]].vr)
              for n in NAMES]
    theirs = run_libcosim(built["vehicle_native"], wanted, steps)
    with Master(built["vehicle_native"], algorithm="jacobi", observers=[Recorder(NAMES)]) as master:
        res = master.run(steps * 1e-3)
    mine = np.column_stack([res[n][1:] for n in NAMES])
    assert theirs.shape == mine.shape
    np.testing.assert_array_equal(theirs, mine)
    assert np.max(np.abs(mine[:, 2])) > 100.0


def test_vehicle_native_closed_loop_equals_the_python_controllers(built):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder

    runs = {}
    for name in ("vehicle", "vehicle_native"):
        with Master(built[name], observers=[Recorder(NAMES)]) as master:
            runs[name] = master.run(2.0)
    for n in NAMES:
        a, b = runs["vehicle_native"][n], runs["vehicle"][n]
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), n  # measured: <= 3e-14
