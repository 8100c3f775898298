"""The QuarterCar FMU: validation, fmpy CLI, instances, state save/restore, step-size and parameter refusal.

Every FMU-loading check runs in a fresh process (tests/isolated.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.isolated import fmpy_cli, project_fmu, run_isolated


@pytest.fixture(scope="module")
def fmu():
    return project_fmu("QuarterCar")


def test_fmpy_validate_finds_no_problems(fmu):
    out = fmpy_cli("validate", str(fmu))
    assert "No problems found" in out.stdout + out.stderr, out.stdout + out.stderr


def test_units_and_descriptions_on_every_variable(fmu):
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real" and v.name not in ("n_poly", "V_min_frac", "gas_precharge_scale", "damping_scale",
                                                   "tyre_stiffness_scale"):
            assert v.unit, f"{v.name} has no unit"
    assert float(md.defaultExperiment.stepSize) == 0.001
    outputs = [u.variable.name for u in md.outputs]
    for name in ("arm_angle", "arm_rate", "acc_body", "body_z", "tyre_force", "strut_pressure", "tau_applied",
                 "road_z_used"):
        assert name in outputs


def test_fmpy_cli_runs_builtin_bump_and_matches_in_process_model(fmu, tmp_path):
    out = tmp_path / "qc.csv"
    proc = fmpy_cli("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "5", "--output-file", str(out))
    assert proc.returncode == 0, proc.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert len(data) == 5001
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.plant.roads import BumpRoad

    qc = QuarterCar(road=BumpRoad(h=0.04))
    arm = [qc.arm_angle]
    for n in range(5000):
        qc.step(n * 1e-3, 1e-3, 0.0)
        arm.append(qc.arm_angle)
    np.testing.assert_array_equal(data["arm_angle"], np.array(arm))  # same code, same bits
    assert data["tau_applied"].max() == 0.0
    assert np.ptp(data["arm_angle"]) > 0.05


def test_two_instances_are_independent_and_state_restore_is_bitwise(fmu):
    res = run_isolated(f"""
        import json, numpy as np
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        path = {str(fmu)!r}
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        unz = extract(path)
        def make(name, tau):
            s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=name)
            s.instantiate(); s.setupExperiment(startTime=0.0)
            s.setString([vr['road_kind']], ['flat'])
            s.enterInitializationMode(); s.exitInitializationMode()
            return s
        a, b = make('a', 1000.0), make('b', -1000.0)
        ya, yb = [], []
        for n in range(300):
            a.setReal([vr['tau_cmd']], [1000.0]); b.setReal([vr['tau_cmd']], [-1000.0])
            a.doStep(n * 1e-3, 1e-3); b.doStep(n * 1e-3, 1e-3)
            ya.append(a.getReal([vr['arm_angle']])[0]); yb.append(b.getReal([vr['arm_angle']])[0])
        # save at step 300, run 200 more, restore, rerun: same bits; also through serialize/deserialize
        st = a.getFMUstate()
        blob = a.serializeFMUstate(st)
        def run(s, n0):
            out = []
            for n in range(n0, n0 + 200):
                s.setReal([vr['tau_cmd']], [2000.0 * np.sin(n * 1e-2)])
                s.doStep(n * 1e-3, 1e-3)
                out.append(s.getReal([vr['arm_angle'], vr['acc_body'], vr['tyre_force']]))
            return out
        first = run(a, 300)
        a.setFMUstate(st)
        second = run(a, 300)
        st2 = a.deSerializeFMUstate(blob)
        a.setFMUstate(st2)
        third = run(a, 300)
        a.freeFMUstate(st); a.freeFMUstate(st2)
        for s in (a, b): s.terminate(); s.freeInstance()
        print(json.dumps(dict(ya=ya, yb=yb, first=first, second=second, third=third)))
    """)
    ya, yb = np.array(res["ya"]), np.array(res["yb"])
    a0 = 0.45
    assert ya[-1] > a0 > yb[-1], "+tau must raise the arm angle, -tau lower it, independently"
    assert res["first"] == res["second"] == res["third"]


def test_wrong_step_size_is_refused_with_a_message(fmu):
    res = run_isolated(f"""
        import json
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                               fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free)
        from fmpy.logging import addLoggerProxy
        from ctypes import byref, c_double
        msgs = []
        def logger(env, inst, status, cat, msg):
            msgs.append(msg.decode())
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        path = {str(fmu)!r}
        md = read_model_description(path)
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName='qc')
        s.instantiate(callbacks=cb, loggingOn=True); s.setupExperiment(startTime=0.0)
        s.enterInitializationMode(); s.exitInitializationMode()
        do = s.dll.fmi2DoStep
        status = do(s.component, c_double(0.0), c_double(0.0015), 1)
        status_2ms = do(s.component, c_double(0.0), c_double(0.002), 1)
        status_gap = do(s.component, c_double(0.005), c_double(0.001), 1)
        print(json.dumps(dict(status=int(status), ok=int(status_2ms), gap=int(status_gap), msgs=msgs)))
    """)
    assert res["status"] == 3 and res["gap"] == 3  # fmi2Error (importers raise), not a quiet discard
    assert res["ok"] == 0  # 2 ms = two 1 ms steps
    text = " ".join(res["msgs"])
    assert "communication step size 0.0015" in text and "integer multiple of the model step 0.001" in text
    assert "expected currentCommunicationPoint = 0.002" in text


def test_invalid_parameter_is_refused_naming_the_parameter(fmu):
    proc = fmpy_cli("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                    "m_w", "-5", "--debug-logging")
    assert proc.returncode != 0
    assert "m_w" in proc.stdout + proc.stderr and "invalid parameters" in proc.stdout + proc.stderr
