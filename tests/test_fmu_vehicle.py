"""The Vehicle FMU: validation, outputs and units, standalone runs under the fmpy CLI equal to the in-process model
bit for bit (built-in road, external torque input), road parameters, refusal of bad parameters."""

from __future__ import annotations

import numpy as np
import pytest

from tests.isolated import fmpy_cli as _fmpy
from tests.isolated import project_fmu


@pytest.fixture(scope="module")
def fmu():
    return project_fmu("Vehicle")


def test_fmpy_validate_and_interface(fmu):
    out = _fmpy("validate", str(fmu))
    assert "No problems found" in out.stdout + out.stderr, out.stdout + out.stderr
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    by_name = {v.name: v for v in md.modelVariables}
    assert {n for n, v in by_name.items() if v.causality == "input"} == {"tau_FL", "tau_FR", "tau_ML", "tau_MR"}
    expect = {"a_FL": "rad", "a_MR": "rad", "acc_driver": "m/s2", "acc_hull_mid": "m/s2", "acc_heave": "m/s2",
              "acc_crew": "m/s2", "acc_pitch": "rad/s2", "acc_roll": "rad/s2", "heave": "m", "pitch": "rad",
              "roll": "rad", "defl_RR": "m", "tyre_RL": "N", "p_ML": "Pa", "tau_app_FR": "N.m"}
    for name, unit in expect.items():
        assert by_name[name].causality == "output" and by_name[name].unit == unit, name
    for v in md.modelVariables:
        assert v.description, v.name


def test_fmpy_cli_bump_and_torque_input_equal_the_in_process_model(fmu, tmp_path):
    from trailarm.plant.roads import SineRoad
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams

    n = 1500
    t = np.arange(n + 1) * 1e-3
    tau = 3000.0 * np.sin(2 * np.pi * 2.0 * t)
    csv = tmp_path / "tau.csv"
    np.savetxt(csv, np.column_stack([t, tau, -tau, 0.5 * tau, np.zeros_like(t)]), delimiter=",",
               header="time,tau_FL,tau_FR,tau_ML,tau_MR", comments="", fmt="%.17g")
    out = tmp_path / "veh.csv"
    proc = _fmpy("simulate", str(fmu), "--input-file", str(csv), "--output-interval", "1e-3", "--stop-time",
                 repr(float(t[-1])), "--start-values", "road_kind", "sine", "road_mode", "space", "road_speed",
                 repr(70 / 3.6), "tau_max", "2500", "--output-file", str(out), "--output-variables", "acc_driver",
                 "a_FL", "roll", "tau_app_FL", "tyre_RR")
    assert proc.returncode == 0, proc.stderr
    res = np.genfromtxt(out, delimiter=",", names=True)
    v = Vehicle(VehicleParams(tau_max=2500.0), road=SineRoad(h=0.04, mode="space", speed=70 / 3.6))
    ref = {k: [v.outputs[k]] for k in ("acc_driver", "a_FL", "roll", "tau_app_FL", "tyre_RR")}
    for k in range(n):
        v.step(t[k], 1e-3, [tau[k], -tau[k], 0.5 * tau[k], 0.0])
        for name in ref:
            ref[name].append(v.outputs[name])
    for name, values in ref.items():
        np.testing.assert_array_equal(res[name], np.array(values), err_msg=name)
    assert np.max(np.abs(res["tau_app_FL"])) == 2500.0  # saturation inside the plant
    assert np.max(np.abs(res["roll"])) > 1e-4  # opposite torques left/right roll the hull


def test_invalid_parameter_and_unknown_road_are_refused(fmu):
    proc = _fmpy("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                 "I_yy", "-1", "--debug-logging")
    assert proc.returncode != 0 and "I_yy" in proc.stdout + proc.stderr
    proc = _fmpy("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                 "road_kind", "cobbles", "--debug-logging")
    assert proc.returncode != 0 and "road_kind" in proc.stdout + proc.stderr
