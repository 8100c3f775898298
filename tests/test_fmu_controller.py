"""The AlqController FMU: validation, units, standalone runs under the fmpy CLI bit-for-bit equal to the in-process
channel, state save/restore, refusal of bad parameters and step sizes (FMU loading in fresh processes)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.isolated import fmpy_cli as _fmpy
from tests.isolated import project_fmu, run_isolated


@pytest.fixture(scope="module")
def fmu():
    return project_fmu("AlqController")


def test_fmpy_validate_and_interface(fmu):
    out = _fmpy("validate", str(fmu))
    assert "No problems found" in out.stdout + out.stderr, out.stdout + out.stderr
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    by_name = {v.name: v for v in md.modelVariables}
    assert {n for n, v in by_name.items() if v.causality == "input"} == {"arm_angle", "acc_vertical", "tau_applied",
                                                                          "body_velocity", "arm_rate"}
    assert by_name["arm_angle"].unit == "rad" and by_name["acc_vertical"].unit == "m/s2"
    assert by_name["tau_cmd"].unit == "N.m" and by_name["reference"].unit == "rad"
    for name in ("theta_hat_b0", "theta_hat_a1", "theta_hat_a0", "lq_gain_1", "estimation_error"):
        assert by_name[name].causality == "output"
    for v in md.modelVariables:
        assert v.description, v.name
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False


def _inputs(n_steps: int = 3000):
    """Arm angle, acceleration and applied torque of a quarter car on the bump driven by a torque sweep."""
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.plant.roads import BumpRoad

    qc = QuarterCar(road=BumpRoad(h=0.04))
    rows = []
    for n in range(n_steps + 1):
        rows.append((n * 1e-3, qc.arm_angle, qc.acc_body, qc.tau_applied))
        qc.step(n * 1e-3, 1e-3, 2000.0 * np.sin(2 * np.pi * 1.5 * n * 1e-3))
    return np.array(rows)


@pytest.mark.parametrize("mode", ["alq", "ordinary_alq", "passive"])
def test_fmpy_cli_with_input_csv_gives_the_in_process_torque_bitwise(fmu, tmp_path, mode):
    from trailarm.controller import AlqChannel, AlqParams

    data = _inputs(2000 if mode == "ordinary_alq" else 3000)
    csv = tmp_path / "in.csv"
    np.savetxt(csv, data, delimiter=",", header="time,arm_angle,acc_vertical,tau_applied", comments="", fmt="%.17g")
    out = tmp_path / "out.csv"
    stop = float(data[-1, 0])
    proc = _fmpy("simulate", str(fmu), "--input-file", str(csv), "--output-interval", "1e-3", "--stop-time",
                 repr(stop), "--start-values", "mode", mode, "--output-file", str(out),
                 "--output-variables", "tau_cmd", "reference")
    assert proc.returncode == 0, proc.stderr
    res = np.genfromtxt(out, delimiter=",", names=True)
    ch = AlqChannel(AlqParams(mode=mode))
    ch.reset(data[0, 1])
    tau, ref = [ch.tau_cmd], [ch.reference]
    for _, a, acc, _tau_app in data[:-1]:
        tau.append(ch.step(a, acc))
        ref.append(ch.reference)
    np.testing.assert_array_equal(res["tau_cmd"], np.array(tau))
    np.testing.assert_array_equal(res["reference"], np.array(ref))
    if mode == "passive":
        assert not np.any(res["tau_cmd"])
    else:
        assert np.max(np.abs(res["tau_cmd"])) > 100.0


def test_state_restore_is_bitwise_and_bad_inputs_are_refused(fmu):
    res = run_isolated(f"""
        import json, math
        from ctypes import c_double
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        path = {str(fmu)!r}
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier='AlqController', instanceName='c')
        s.instantiate(); s.setupExperiment(startTime=0.0)
        s.setReal([vr['tau_max']], [5000.0])
        s.enterInitializationMode(); s.exitInitializationMode()
        def run(n0, n1):
            out = []
            for n in range(n0, n1):
                s.setReal([vr['arm_angle'], vr['acc_vertical']],
                          [0.45 + 0.05 * math.sin(n * 0.01), 2.0 * math.cos(n * 0.013)])
                s.doStep(n * 1e-3, 1e-3)
                out.append(s.getReal([vr['tau_cmd'], vr['theta_hat_b0'], vr['lq_gain_1'], vr['reference']]))
            return out
        run(0, 500)
        st = s.getFMUstate()
        blob = s.serializeFMUstate(st)
        a = run(500, 900)
        s.setFMUstate(st)
        b = run(500, 900)
        st2 = s.deSerializeFMUstate(blob); s.setFMUstate(st2)
        c = run(500, 900)
        s.setReal([vr['arm_angle']], [float('nan')])
        status = s.dll.fmi2DoStep(s.component, c_double(0.9), c_double(1e-3), 1)
        print(json.dumps(dict(a=a, b=b, c=c, maxtau=max(abs(r[0]) for r in a), nan_status=int(status))))
    """)
    assert res["a"] == res["b"] == res["c"]
    assert res["maxtau"] <= 5000.0
    assert res["nan_status"] == 3  # NaN input: fmi2Error with a message (the importer raises), not a crash


def test_impossible_parameters_are_refused_naming_the_field(fmu):
    proc = _fmpy("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                 "r_min", "0.8", "--debug-logging")
    assert proc.returncode != 0
    assert "r_min" in proc.stdout + proc.stderr and "invalid parameters" in proc.stdout + proc.stderr
    proc = _fmpy("simulate", str(fmu), "--output-interval", "1e-3", "--stop-time", "0.01", "--start-values",
                 "mode", "fuzzy", "--debug-logging")
    assert proc.returncode != 0 and "mode" in proc.stdout + proc.stderr
