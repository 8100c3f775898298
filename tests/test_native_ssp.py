"""build/ssp/vehicle_native.ssp: the vehicle with four native controller FMUs (derived from ssp/vehicle by
study/project.py DERIVED_SYSTEMS).

* it is vehicle.ssp with the controller FMUs swapped and nothing else (connections, connectors, parameters, units,
  experiment);

* libcosim (an independent C++ master) runs it and agrees with our Jacobi run;
* it is the vehicle.ssp closed loop (Python controllers) bit for bit (tests/test_native_fmu.py: the two controllers
  compute the same bits), also for the issue-10 baselines (skyhook, anchored ALQ) against the in-process loop.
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


def test_vehicle_native_is_vehicle_with_the_controllers_swapped(built):
    from trailarm.cosim.ssp import load_system

    a, b = load_system(built["vehicle"]), load_system(built["vehicle_native"])
    assert list(a.components) == list(b.components)
    for name, ca in a.components.items():
        cb = b.components[name]
        want = ca.source.replace("AlqController.fmu", "AlqControllerNative.fmu")
        assert cb.source == want and ca.connectors == cb.connectors, name
        assert ("AlqControllerNative" in cb.source) == name.startswith("ctrl_"), name
    assert a.connections == b.connections and len(a.connections) == 4 * 6  # arm, acc, torque, velocity, rate, cmd
    assert a.parameters == b.parameters and a.units == b.units
    assert (a.start_time, a.stop_time, a.step_size, a.algorithm, a.order) == \
        (b.start_time, b.stop_time, b.step_size, b.algorithm, b.order)
    assert b.name == "VehicleAlqNative"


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
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), n
        np.testing.assert_array_equal(a, b, err_msg=n)


@pytest.mark.parametrize("baseline", ["skyhook", "alq_anchored"])
def test_vehicle_native_issue10_baselines_equal_the_in_process_python_loop(built, baseline):
    """The skyhook mode (body_velocity / arm_rate wired from vel_body_* / adot_*) and the anchored ALQ through
    vehicle_native.ssp, on a held-out scenario with an accelerometer bias (measured outputs a_meas_* / acc_meas_*) and
    the 5 kN m actuator, against the in-process Python closed loop (study/evaluation.simulate): bit for bit."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.evaluation import HELDOUT_SET, load_set, simulate, ssp_parameters

    stop = 0.5
    scenario = load_set(HELDOUT_SET).get("bias_p050_bump_h040_v50")
    names = ["vehicle.acc_driver", "vehicle.tau_app_FL", "vehicle.tau_app_MR", "vehicle.heave"]
    with Master(built["vehicle_native"], params=ssp_parameters(scenario, baseline, "limited_5kNm"),
                observers=[Recorder(names)]) as master:
        res = master.run(stop)
    assert res.status == "completed", res.error
    ref = simulate(scenario, baseline, "limited_5kNm", stop_time=stop)
    for n in names:
        a, b = np.asarray(res[n]), ref[n.split(".", 1)[1]]
        assert a.shape == b.shape, n
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), n
        np.testing.assert_array_equal(a, b, err_msg=n)
    assert np.max(np.abs(ref["tau_app_FL"])) > 100.0  # the controller acts


def test_vehicle_native_hop_model_equals_the_python_controllers(built):
    """issue 18: every channel switched to its corner's n = 4, m = 2 design model (model_n, model_m, theta0_* set
    through the SSP parameters; anchored form, 5 kN m) in vehicle.ssp (pythonfmu face) and vehicle_native.ssp: the
    closed loops are bit for bit the same, and the face's theta0 mapping reaches the channel (lq_gain_5 != 0)."""
    from trailarm.controller.design import fmu_model_values, hop_model_from_quarter_car
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.plant.vehicle_params import VehicleParams, static_wheel_loads
    from trailarm.study.project import corner_quarter_car

    front, mid, _ = static_wheel_loads(VehicleParams())
    params = {}
    for c in ("FL", "FR", "ML", "MR"):
        model = hop_model_from_quarter_car(corner_quarter_car(front if c.startswith("F") else mid))
        values = {**fmu_model_values(model.theta0, 4, 2), "reference_form": "anchored", "tau_max": 5000.0}
        params.update({f"ctrl_{c}.{k}": v for k, v in values.items()})
    names = NAMES + ["ctrl_FL.lq_gain_5", "ctrl_ML.theta_hat_a3"]
    runs = {}
    for name in ("vehicle", "vehicle_native"):
        with Master(built[name], params=params, observers=[Recorder(names)]) as master:
            runs[name] = master.run(1.0)
        assert runs[name].status == "completed", runs[name].error
    for n in names:
        np.testing.assert_array_equal(runs["vehicle_native"][n], runs["vehicle"][n], err_msg=n)
    assert np.all(np.asarray(runs["vehicle"]["ctrl_FL.lq_gain_5"])[1:] != 0.0)
    a3_mid = hop_model_from_quarter_car(corner_quarter_car(mid)).theta0[3]
    assert runs["vehicle"]["ctrl_ML.theta_hat_a3"][-1] == a3_mid  # gamma = 0 in vehicle.ssp: theta_hat = theta0
    assert np.max(np.abs(runs["vehicle"]["ctrl_FL.tau_cmd"])) > 10.0
