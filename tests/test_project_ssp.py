"""The project's SSP packages (build/ssp/quarter_car.ssp, vehicle.ssp) and their FMUs, end to end:

* every FMU in every SSP passes ``fmpy validate``; ``fmpy.ssp.read_ssd`` reads every SSP;
* our master's Gauss-Seidel run equals the in-process loop bit for bit, and its Jacobi run equals the same loop with
  one step of actuation delay bit for bit -- the *documented* one-step difference, and nothing else;
* libcosim (an independent C++ master) runs both SSPs and agrees with our Jacobi run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO, run_libcosim

SSPS = ["quarter_car", "vehicle"]


@pytest.fixture(scope="module")
def built():
    missing = [n for n in SSPS if not (BUILD_SSP / f"{n}.ssp").is_file()]
    if missing:
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    return {n: BUILD_SSP / f"{n}.ssp" for n in SSPS}


@pytest.mark.parametrize("name", SSPS)
def test_every_fmu_validates_and_fmpy_reads_the_ssd(built, name, tmp_path):
    from fmpy.ssp.ssd import read_ssd
    from fmpy.validation import validate_fmu

    ssd = read_ssd(str(built[name]))
    assert ssd.system.elements
    with zipfile.ZipFile(built[name]) as zf:
        fmus = [n for n in zf.namelist() if n.endswith(".fmu")]
        assert fmus
        for member in fmus:
            path = tmp_path / member.replace("/", "_")
            path.write_bytes(zf.read(member))
            assert validate_fmu(str(path)) == [], member


@pytest.mark.parametrize("algorithm,delay", [("gauss-seidel", 0), ("jacobi", 1)])
def test_quarter_car_cosimulation_equals_in_process_loop_bitwise(built, algorithm, delay):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.inprocess import run_quarter_car

    names = ["plant.arm_angle", "plant.acc_body", "plant.tau_applied", "controller.tau_cmd", "controller.reference"]
    with Master(built["quarter_car"], algorithm=algorithm, observers=[Recorder(names)]) as master:
        res = master.run(3.0)
    ref = run_quarter_car(3.0, actuation_delay=delay)
    for name in names:
        np.testing.assert_array_equal(res[name], ref[name.split(".")[1]], err_msg=name)
    assert np.max(np.abs(ref["tau_cmd"])) > 100.0  # the controller really acts


def test_vehicle_cosimulation_equals_in_process_loop_bitwise(built):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.plant.roads import BumpRoad
    from trailarm.study.inprocess import run_vehicle

    names = ["vehicle.acc_heave", "vehicle.acc_pitch", "vehicle.acc_driver", "vehicle.a_FL", "vehicle.a_MR",
             "vehicle.tau_app_FL", "vehicle.tau_app_ML"]
    with Master(built["vehicle"], observers=[Recorder(names)]) as master:
        res = master.run(2.0)
    ref = run_vehicle(BumpRoad(h=0.04), stop_time=2.0, speed=25 / 3.6)
    for name in names:
        np.testing.assert_array_equal(res[name], ref[name.split(".")[1]], err_msg=name)


def _libcosim(path, names, steps):
    from trailarm.cosim.ssp import load_system

    system = load_system(path)
    wanted = [(n.split(".")[0], system.components[n.split(".")[0]].model.variables[n.split(".")[1]].vr)
              for n in names]
    return run_libcosim(path, wanted, steps)


@pytest.mark.parametrize("name,steps,names", [
    ("quarter_car", 2000, ["plant.arm_angle", "controller.tau_cmd", "plant.tau_applied"]),
    ("vehicle", 600, ["vehicle.a_FL", "vehicle.a_ML", "ctrl_FL.tau_cmd", "ctrl_MR.tau_cmd", "vehicle.acc_driver"]),
])
def test_libcosim_runs_the_ssp_and_matches_our_jacobi(built, name, steps, names):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder

    theirs = _libcosim(built[name], names, steps)
    with Master(built[name], algorithm="jacobi", observers=[Recorder(names)]) as master:
        res = master.run(steps * 1e-3)
    mine = np.column_stack([res[n][1:] for n in names])
    assert theirs.shape == mine.shape
    assert np.max(np.abs(theirs - mine)) <= 1e-9, np.max(np.abs(theirs - mine), axis=0)
    tau = names.index(next(n for n in names if n.endswith("tau_cmd")))
    assert np.max(np.abs(mine[:, tau])) > 100.0  # torque commands are non-trivial


def test_cli_simulate_writes_csv_and_sidecar(built, tmp_path):
    out = tmp_path / "qc.csv"
    proc = subprocess.run([sys.executable, "-m", "trailarm", "simulate", str(built["quarter_car"]), "--stop-time", "1",
                           "--quiet", "--output", str(out), "--record", "plant.arm_angle", "controller.tau_cmd",
                           "--param", "controller.mode=passive"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    header = out.read_text().splitlines()[0]
    assert header == "time,plant.arm_angle,controller.tau_cmd"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (1001, 3) and np.all(data[:, 2] == 0.0)  # passive: no torque
    meta = json.loads((tmp_path / "qc.csv.json").read_text())
    assert meta["step_size"] == 0.001 and meta["algorithm"] == "gauss-seidel"
    assert meta["units"]["plant.arm_angle"] == "rad"


def test_cli_refuses_unknown_parameter_and_wrong_step_with_clear_messages(built):
    proc = subprocess.run([sys.executable, "-m", "trailarm", "simulate", str(built["quarter_car"]),
                           "--stop-time", "0.1",
                           "--quiet", "--param", "controller.lq_wieght=1"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode != 0
    assert "lq_wieght" in proc.stderr and "lq_weight" in proc.stderr  # names the bad name and suggests the fix
    proc = subprocess.run([sys.executable, "-m", "trailarm", "simulate", str(built["quarter_car"]),
                           "--stop-time", "0.1",
                           "--quiet", "--step", "0.0015"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode != 0
    assert "integer multiple of the model step 0.001" in proc.stdout + proc.stderr


def test_cli_info_lists_components_connections_and_parameters(built):
    proc = subprocess.run([sys.executable, "-m", "trailarm", "info", str(built["vehicle"])], capture_output=True,
                          text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    for text in ("ctrl_FL", "ctrl_MR", "vehicle.acc_meas_driver -> ctrl_FR.acc_vertical",
                 "vehicle.acc_meas_hull_mid -> ctrl_ML.acc_vertical", "ctrl_FL.theta0_b0"):
        assert text in proc.stdout, text
