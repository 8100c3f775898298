"""The swap sees the actuator (issue 18 item 8): ExudynVehicle / VehicleExudyn.fmu take the actuator realism of
Vehicle (``actuator_lag``, ``actuator_rate_max``, ``actuator_delay``) through the same ``plant.realism.Actuator``: a
torque-command step gives the same applied-torque trajectory through both plants, the first-order lag equals its
analytic step mean, the lag shows in the arm response of the Exudyn engine (and agrees with our plant's), the
state snapshot carries the actuator, the FMU declares the parameters as Vehicle.fmu does, and what the Exudyn
plant does not model is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from trailarm.plant.exudyn_vehicle import ExudynVehicle  # noqa: E402
from trailarm.plant.realism import Realism  # noqa: E402
from trailarm.plant.vehicle import Vehicle  # noqa: E402
from trailarm.plant.vehicle_params import VehicleParams  # noqa: E402

H = 1e-3
N = 100
#: the nominal real actuator of the report (study.cases.ACTUATOR_REALISM["nominal_real"])
NOMINAL = Realism(actuator_lag=0.015, actuator_rate_max=200.0e3, actuator_delay=0.001)
STEP = [6000.0, 0.0, 0.0, -3000.0]  # commands FL, FR, ML, MR [N m]; FL saturates at 5 kN.m


def _run(cls, realism: Realism, n: int = N) -> dict[str, np.ndarray]:
    m = cls(VehicleParams(tau_max=5000.0), realism=realism)
    a0 = m.outputs["a_FL"]
    out: dict[str, list[float]] = {"tau_app_FL": [], "tau_app_MR": [], "da_FL": []}
    for k in range(n):
        m.step(k * H, H, STEP)
        out["tau_app_FL"].append(m.outputs["tau_app_FL"])
        out["tau_app_MR"].append(m.outputs["tau_app_MR"])
        out["da_FL"].append(m.outputs["a_FL"] - a0)
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def runs():
    return {(name, tag): _run(cls, r) for name, cls in (("exudyn", ExudynVehicle), ("ours", Vehicle))
            for tag, r in (("ideal", Realism()), ("nominal", NOMINAL))}


def test_a_command_step_gives_the_same_applied_torque_through_both_plants(runs):
    ex, ours = runs[("exudyn", "nominal")], runs[("ours", "nominal")]
    for name in ("tau_app_FL", "tau_app_MR"):
        np.testing.assert_array_equal(ex[name], ours[name], err_msg=name)  # one actuator implementation
    tau = ex["tau_app_FL"]
    # independent of the implementation: 1 step of delay, then the 200 kN.m/s ramp (step means 100, 300, ...)
    assert tau[0] == 0.0
    assert tau[1] == pytest.approx(100.0) and tau[2] == pytest.approx(300.0)
    assert np.all(np.diff(tau) <= 200.0e3 * H + 1e-9)  # the rate limit (between step means)
    assert 0.3 * 5000.0 < tau[15] < 0.75 * 5000.0  # a 15 ms lag: far from the 5 kN.m command after 15 ms
    assert tau[-1] == pytest.approx(5000.0, rel=2e-2) and np.max(np.abs(tau)) <= 5000.0  # saturated command
    np.testing.assert_array_equal(runs[("exudyn", "ideal")]["tau_app_FL"], np.full(N, 5000.0))


def test_the_lag_alone_is_the_analytic_step_mean_on_the_exudyn_plant():
    T = 0.02
    got = _run(ExudynVehicle, Realism(actuator_lag=T), n=40)["tau_app_MR"]
    k = np.arange(40)
    # mean over step k of u (1 - e^(-t/T)), t in [k h, (k+1) h]
    ref = -3000.0 * (1.0 - (T / H) * (1.0 - math.exp(-H / T)) * np.exp(-k * H / T))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-9)


def test_the_lag_shows_in_the_arm_response_and_matches_our_plant(runs):
    ideal, lag = runs[("exudyn", "ideal")]["da_FL"], runs[("exudyn", "nominal")]["da_FL"]
    assert lag[19] < 0.4 * ideal[19]  # 20 ms: the arm has barely moved behind the lagged actuator
    assert lag[99] > 0.8 * ideal[99]  # 100 ms: it catches up
    ours = runs[("ours", "nominal")]["da_FL"]
    for k in (49, 99):  # the two engines agree on the lagged response (cross-validation: docs/plants.md)
        assert lag[k] == pytest.approx(ours[k], rel=0.05), k


def test_the_state_snapshot_carries_the_actuator():
    m = ExudynVehicle(VehicleParams(tau_max=5000.0), realism=NOMINAL)
    for k in range(10):
        m.step(k * H, H, STEP)
    snap = m.get_state()

    def cont() -> list[float]:
        rows = []
        for k in range(10, 20):
            m.step(k * H, H, [-4000.0, 1000.0, 0.0, 0.0])
            rows.append((m.outputs["tau_app_FL"], m.outputs["tau_app_FR"], m.outputs["a_FL"]))
        return rows

    a = cont()
    m.set_state(snap)
    assert cont() == a
    m.reset()
    assert m.outputs["tau_app_FL"] == 0.0
    m.step(0.0, H, STEP)
    assert m.outputs["tau_app_FL"] == 0.0  # the delay FIFO was emptied by the reset


def test_what_the_exudyn_plant_does_not_model_is_refused():
    with pytest.raises(ValueError, match="acc_bias"):
        ExudynVehicle(realism=Realism(acc_bias=0.1))
    with pytest.raises(ValueError, match="damping_scale"):
        ExudynVehicle(realism=Realism(damping_scale=2.0))
    with pytest.raises(ValueError, match="Realism"):
        ExudynVehicle(realism={"actuator_lag": 0.01})
    m = ExudynVehicle(realism=Realism(actuator_delay=0.0015))
    with pytest.raises(ValueError, match="whole number of steps"):  # the same check as Vehicle's
        m.step(0.0, H, [0.0] * 4)


def test_the_fmu_declares_the_actuator_parameters_as_vehicle_fmu():
    from fmpy import read_model_description

    from tests.isolated import project_fmu

    ours = {v.name: v for v in read_model_description(str(project_fmu("Vehicle"))).modelVariables}
    ex = {v.name: v for v in read_model_description(str(project_fmu("VehicleExudyn"))).modelVariables}
    for n in ("actuator_lag", "actuator_rate_max", "actuator_delay"):
        assert ex[n].causality == "parameter", n
        for attr in ("unit", "description", "start", "min", "max", "variability", "type"):
            assert getattr(ex[n], attr) == getattr(ours[n], attr), (n, attr)
        assert ex[n].unit and ex[n].description
    assert "acc_bias" not in ex and "damping_scale" not in ex  # not modelled, not declared


def test_the_fmu_applies_the_actuator_as_the_in_process_model(tmp_path):
    from tests.isolated import fmpy_cli, project_fmu

    n = 60
    t = np.arange(n + 1) * H
    csv = tmp_path / "tau.csv"
    np.savetxt(csv, np.column_stack([t, *(np.full_like(t, v) for v in STEP)]), delimiter=",",
               header="time,tau_FL,tau_FR,tau_ML,tau_MR", comments="", fmt="%.17g")
    out = tmp_path / "veh.csv"
    names = ("tau_app_FL", "tau_app_MR", "a_FL")
    proc = fmpy_cli("simulate", str(project_fmu("VehicleExudyn")), "--input-file", str(csv), "--output-interval",
                    "1e-3", "--stop-time", repr(float(t[-1])), "--start-values", "road_kind", "flat", "tau_max", "5000",
                    "actuator_lag", "0.015", "actuator_rate_max", "200000", "actuator_delay", "0.001",
                    "--output-file", str(out), "--output-variables", *names)
    assert proc.returncode == 0, proc.stderr
    res = np.genfromtxt(out, delimiter=",", names=True)
    m = ExudynVehicle(VehicleParams(tau_max=5000.0), realism=NOMINAL)
    ref = {k: [m.outputs[k]] for k in names}
    for k in range(n):
        m.step(t[k], H, STEP)
        for name in names:
            ref[name].append(m.outputs[name])
    for name in names:
        np.testing.assert_array_equal(res[name], np.array(ref[name]), err_msg=name)
    assert res["tau_app_FL"][1] == 0.0 and 0.0 < res["tau_app_FL"][16] < 5000.0  # delay, then the lag


def test_the_swap_takes_the_actuator_scenarios_and_keeps_failed_runs():
    from trailarm.study.swap import actuator_cases, held_out_cases, tabulate

    rep = held_out_cases()
    assert "lag_030_bump_h040_v50" in rep and rep["lag_030_bump_h040_v50"].params["vehicle.actuator_lag"] == 0.03
    assert not any(n.startswith(("bias_", "payload_", "damping_", "jacobi_")) for n in rep)  # not modelled there
    act = actuator_cases()
    assert len(act) == 14 and {k for sc in act.values() for k in sc.params if "actuator_" in k} == {
        "vehicle.actuator_lag", "vehicle.actuator_rate_max", "vehicle.actuator_delay"}
    runs = [{"plant": "exudyn", "case": "c", "actuator": "ideal", "mode": m, "set": "s", "error": "diverged"}
            for m in ("passive", "alq")]
    assert tabulate(runs) == {"s": {"c": {"ideal": {"exudyn": {"error": "diverged"}}}}}


def test_a_lag_scenario_through_both_swap_systems():
    """The swap's SSP runs (our master, the four AlqController channels) of a held-out lag scenario: the lag reaches
    the Exudyn plant through its FMU parameter, and both plants give the same ALQ response within a few %."""
    from tests.isolated import run_isolated
    from trailarm.study.swap import PLANTS

    if not all(p.is_file() for p in PLANTS.values()):
        pytest.skip("the swap systems are not built: make fmus")
    got = run_isolated("""
        import json
        from dataclasses import replace
        from trailarm.study.swap import SwapCase, held_out_cases, run_one
        sc = held_out_cases()["lag_030_bump_h040_v50"]
        short = SwapCase(replace(sc.case, stop_time=1.2), sc.params, sc.scenario_set)
        no_lag = SwapCase(short.case, {k: v for k, v in sc.params.items() if k != "vehicle.actuator_lag"})
        print(json.dumps({"ex": run_one("exudyn", short, "limited_5kNm", "alq"),
                          "ours": run_one("ours", short, "limited_5kNm", "alq"),
                          "ex_ideal": run_one("exudyn", no_lag, "limited_5kNm", "alq")}))
    """, timeout=600)
    ex, ours, ex_ideal = got["ex"], got["ours"], got["ex_ideal"]
    assert "error" not in ex and "error" not in ours and "error" not in ex_ideal
    assert ex["max_abs_tau_app"] != ex_ideal["max_abs_tau_app"]  # the 30 ms lag changes the loop
    assert ex["max_abs_tau_app"] == pytest.approx(ours["max_abs_tau_app"], rel=0.05)
    for sig in ("heave", "driver"):
        assert ex["rms"][sig] == pytest.approx(ours["rms"][sig], rel=0.05), sig
