"""VehicleExudyn.fmu (issue 14): validates clean, has Vehicle.fmu's interface, runs under ``fmpy simulate`` and
equals the in-process Exudyn model bit for bit, restores its FMU state exactly, refuses bad parameters and reports an
engine failure instead of crashing; the swap SSP differs from vehicle.ssp in the plant only."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

pytest.importorskip("exudyn")

from tests.isolated import BUILD_SSP, fmpy_cli, project_fmu, run_isolated  # noqa: E402


@pytest.fixture(scope="module")
def fmu():
    return project_fmu("VehicleExudyn")


def test_validates_and_has_the_interface_of_vehicle_fmu(fmu):
    out = fmpy_cli("validate", str(fmu))
    assert "No problems found" in out.stdout + out.stderr, out.stdout + out.stderr
    from fmpy import read_model_description

    ours = {v.name: v for v in read_model_description(str(project_fmu("Vehicle"))).modelVariables}
    ex = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    for causality in ("input", "output"):
        names = {n for n, v in ours.items() if v.causality == causality}
        assert names == {n for n, v in ex.items() if v.causality == causality}, causality
        for n in names:
            assert (ex[n].unit, ex[n].type) == (ours[n].unit, ours[n].type), n
    # the parameters the SSPs and the report set exist with the same names and units
    for n in ("road_kind", "road_mode", "road_h", "road_speed", "tau_max", "m_total", "k_t", "c2_reb"):
        assert n in ex and ex[n].causality == "parameter" and ex[n].unit == ours[n].unit, n
    for v in ex.values():
        assert v.description, v.name


def test_fmpy_cli_with_torque_input_equals_the_in_process_model(fmu, tmp_path):
    from trailarm.plant.exudyn_vehicle import ExudynVehicle
    from trailarm.plant.roads import SineRoad
    from trailarm.plant.vehicle_params import VehicleParams

    n = 300
    t = np.arange(n + 1) * 1e-3
    tau = 3000.0 * np.sin(2 * np.pi * 2.0 * t)
    csv = tmp_path / "tau.csv"
    np.savetxt(csv, np.column_stack([t, tau, -tau, 0.5 * tau, np.zeros_like(t)]), delimiter=",",
               header="time,tau_FL,tau_FR,tau_ML,tau_MR", comments="", fmt="%.17g")
    out = tmp_path / "veh.csv"
    names = ("acc_driver", "a_FL", "roll", "tau_app_FL", "tyre_RR", "p_ML")
    proc = fmpy_cli("simulate", str(fmu), "--input-file", str(csv), "--output-interval", "1e-3", "--stop-time",
                    repr(float(t[-1])), "--start-values", "road_kind", "sine", "road_mode", "space", "road_speed",
                    repr(70 / 3.6), "tau_max", "2500", "--output-file", str(out), "--output-variables", *names)
    assert proc.returncode == 0, proc.stderr
    res = np.genfromtxt(out, delimiter=",", names=True)
    v = ExudynVehicle(VehicleParams(tau_max=2500.0), road=SineRoad(h=0.04, mode="space", speed=70 / 3.6))
    ref = {k: [v.outputs[k]] for k in names}
    for k in range(n):
        v.step(t[k], 1e-3, [tau[k], -tau[k], 0.5 * tau[k], 0.0])
        for name in ref:
            ref[name].append(v.outputs[name])
    for name, values in ref.items():
        np.testing.assert_array_equal(res[name], np.array(values), err_msg=name)
    assert np.max(np.abs(res["tau_app_FL"])) == 2500.0  # saturation inside the plant
    assert np.max(np.abs(res["roll"])) > 1e-5  # opposite torques left/right roll the hull


def test_fmu_state_restore_replays_the_same_bits(fmu):
    res = run_isolated(f"""
        import json, numpy as np
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        path = {str(fmu)!r}
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="x")
        s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
        out = [vr["acc_driver"], vr["a_FL"], vr["p_MR"]]
        t = 0.0
        for k in range(50):
            s.setReal([vr["tau_FL"]], [1000.0]); s.doStep(t, 1e-3); t += 1e-3
        state = s.getFMUstate()
        blob = s.serializeFMUstate(state)
        def run(t):
            rows = []
            for k in range(50):
                s.setReal([vr["tau_FL"]], [-800.0 + 20.0 * k]); s.doStep(t, 1e-3); t += 1e-3
                rows.append(s.getReal(out))
            return rows
        a = run(t)
        s.setFMUstate(state)
        b = run(t)
        s.setFMUstate(s.deSerializeFMUstate(blob))
        c = run(t)
        print(json.dumps({{"a": a, "b": b, "c": c}}))
    """)
    assert res["a"] == res["b"] == res["c"]
    assert res["a"][0] != res["a"][-1]


def test_bad_parameters_and_engine_failure_give_clear_errors(fmu, tmp_path):
    proc = fmpy_cli("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                    "I_yy", "-1", "--debug-logging")
    assert proc.returncode != 0 and "I_yy" in proc.stdout + proc.stderr
    proc = fmpy_cli("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                    "road_kind", "cobbles", "--debug-logging")
    assert proc.returncode != 0 and "road_kind" in proc.stdout + proc.stderr
    # an absurd torque (3 MN.m, unlimited actuator) makes the engine's Newton iteration fail: a logged error and a
    # failed step, not a crash
    csv = tmp_path / "tau.csv"
    np.savetxt(csv, [[0.0, -3e6], [0.01, -3e6]], delimiter=",", header="time,tau_FL", comments="")
    proc = fmpy_cli("simulate", str(fmu), "--input-file", str(csv), "--output-interval", "1e-3", "--stop-time",
                    "0.01", "--debug-logging")
    text = proc.stdout + proc.stderr
    assert "[ERROR]" in text and "Exudyn step at t" in text and "failed" in text, text[-2000:]


def test_swap_ssp_differs_from_vehicle_ssp_in_the_plant_only():
    """vehicle_exudyn.ssp is derived from ssp/vehicle by the build (study/project.py DERIVED_SYSTEMS): the same
    components, connectors, connections, parameter sets and experiment; only the plant FMU differs."""
    from trailarm.cosim.ssp import load_system

    project_fmu("VehicleExudyn")
    a, b = BUILD_SSP / "vehicle.ssp", BUILD_SSP / "vehicle_exudyn.ssp"
    if not (a.is_file() and b.is_file()):
        pytest.skip("build the SSPs first (trailarm build)")
    with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
        na, nb = set(za.namelist()), set(zb.namelist())
        assert na - {"resources/Vehicle.fmu"} == nb - {"resources/VehicleExudyn.fmu"}
        for name in na & nb:
            if name.endswith(".ssv"):
                assert za.read(name) == zb.read(name), name  # identical controller and plant parameter sets
    sa, sb = load_system(a), load_system(b)
    assert list(sa.components) == list(sb.components)
    for name, ca in sa.components.items():
        cb = sb.components[name]
        assert cb.source == ca.source.replace("Vehicle.fmu", "VehicleExudyn.fmu") and ca.connectors == cb.connectors
        assert ("VehicleExudyn" in cb.source) == (name == "vehicle"), name
    assert sa.connections == sb.connections and sa.parameters == sb.parameters and sa.units == sb.units
    assert (sa.start_time, sa.stop_time, sa.step_size, sa.algorithm, sa.order) == \
        (sb.start_time, sb.stop_time, sb.step_size, sb.algorithm, sb.order)


def test_swap_closed_loop_short_run_through_our_master(tmp_path):
    """The controller tuned on our plant runs on vehicle_exudyn.ssp (0.6 s of the bump, ideal actuator) and acts as
    on our plant: the same torque commands within 10 % (peak and RMS; measured 6 %), arm angles within 3 mrad
    (swing 0.09 rad)."""
    project_fmu("VehicleExudyn")
    if not (BUILD_SSP / "vehicle_exudyn.ssp").is_file():
        pytest.skip("build the SSPs first (trailarm build)")
    res = run_isolated(f"""
        import json, numpy as np
        from trailarm.cosim.master import Master
        from trailarm.cosim.recorder import Recorder
        from trailarm.study.cases import CASES
        from trailarm.study.report import run_parameters
        out = {{}}
        ssps = {{"ours": {str(BUILD_SSP / "vehicle.ssp")!r}, "exudyn": {str(BUILD_SSP / "vehicle_exudyn.ssp")!r}}}
        for plant, ssp in ssps.items():
            names = ["ctrl_FL.tau_cmd", "ctrl_ML.tau_cmd", "vehicle.a_FL", "vehicle.acc_driver"]
            with Master(ssp, params=run_parameters(CASES["bump_25"], "ideal", "alq"), observers=[Recorder(names)]) as m:
                r = m.run(0.6)
            assert r.status == "completed", r.error
            out[plant] = {{n: np.asarray(r[n]).tolist() for n in names}}
        print(json.dumps(out))
    """)
    o, e = res["ours"], res["exudyn"]
    for n in ("ctrl_FL.tau_cmd", "ctrl_ML.tau_cmd"):
        a, b = np.array(o[n]), np.array(e[n])
        assert np.max(np.abs(a)) > 1000.0  # the controller works hard on the bump
        assert np.max(np.abs(b - a)) < 0.10 * np.max(np.abs(a)), n
        assert np.sqrt(np.mean((b - a) ** 2)) < 0.10 * np.sqrt(np.mean(a**2)), n
    assert np.max(np.abs(np.array(e["vehicle.a_FL"]) - np.array(o["vehicle.a_FL"]))) < 3e-3
