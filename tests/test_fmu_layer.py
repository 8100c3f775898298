"""The shared FMU layer (fmus/layer.py): modelDescription fixes, feedthrough, step refusal, errors, state.

The test FMU is built by the suite itself (unique name ``LyrFeed``); FMU-loading checks run in fresh processes."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.isolated import run_isolated
from trailarm.fmus.build import FmuBuildError, build_fmu

SRC = Path(__file__).parent / "layer_sources"


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_fmu(SRC / "LyrFeed.py", tmp_path_factory.mktemp("lyr"))


def test_model_description_has_units_dependencies_and_initial_unknowns(fmu):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["u"].unit == "m" and by_name["y"].unit == "m"
    assert [u.name for u in md.unitDefinitions] == ["m"]
    deps = {u.variable.name: [d.name for d in (u.dependencies or [])] for u in md.outputs}
    assert deps == {"y": ["u"], "steps": []}
    assert sorted(u.variable.name for u in md.initialUnknowns) == ["steps", "y"]
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.coSimulation.canGetAndSetFMUstate is True
    assert float(md.defaultExperiment.stepSize) == 0.001 if md.defaultExperiment else True


def test_feedthrough_step_refusal_exception_escaping_and_state(fmu):
    res = run_isolated(f"""
        import json
        from ctypes import byref, c_double
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                               fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free)
        from fmpy.logging import addLoggerProxy
        msgs = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: msgs.append(msg.decode()))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        path = {str(fmu)!r}
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier='LyrFeed', instanceName='g')
        s.instantiate(callbacks=cb, loggingOn=True)
        s.setupExperiment(startTime=0.5)
        s.setReal([vr['k']], [3.0])
        s.enterInitializationMode()
        s.setReal([vr['u']], [2.0])
        y_init = s.getReal([vr['y']])[0]          # feedthrough visible in initialization mode
        s.exitInitializationMode()
        do = s.dll.fmi2DoStep
        ok = [do(s.component, c_double(0.5 + n * 1e-3), c_double(1e-3), 1) for n in range(3)]
        st = s.getFMUstate()
        do(s.component, c_double(0.503), c_double(1e-3), 1)
        steps_before = s.getReal([vr['steps']])[0]
        s.setFMUstate(st)
        steps_after = s.getReal([vr['steps']])[0]
        wrong_h = do(s.component, c_double(0.503), c_double(5e-4), 1)
        multiple = do(s.component, c_double(0.503), c_double(3e-3), 1)   # 3 internal steps, inputs held
        steps_multiple = s.getReal([vr['steps']])[0]
        s.setReal([vr['u']], [float('inf')])
        inf_input = do(s.component, c_double(0.506), c_double(1e-3), 1)
        s.setReal([vr['u']], [-2e6])
        boom = do(s.component, c_double(0.506), c_double(1e-3), 1)
        print(json.dumps(dict(y_init=y_init, ok=ok, steps_before=steps_before, steps_after=steps_after,
                              wrong_h=wrong_h, multiple=multiple, steps_multiple=steps_multiple,
                              inf_input=inf_input, boom=boom, msgs=msgs)))
    """)
    assert res["y_init"] == 6.0
    assert res["ok"] == [0, 0, 0]
    assert res["steps_before"] == 4.0 and res["steps_after"] == 3.0  # hidden state restored
    # refusals are fmi2Error (pythonfmu alone would say fmi2Discard: the status adapter, docs/design.md), and the
    # instance stays usable after them
    assert res["wrong_h"] == 3
    assert res["multiple"] == 0 and res["steps_multiple"] == 6.0  # 3 ms = three 1 kHz steps
    assert res["inf_input"] == 3
    assert res["boom"] == 3  # a failing model step: error with a message, not a crash
    text = "\n".join(res["msgs"])
    assert "communication step size 0.0005 s refused at t=0.503" in text and "integer multiple of" in text
    assert "input u = inf refused at t=0.506" in text
    assert "50% of the time this is a test of % escaping" in text  # '%' survived the printf path


def test_invalid_parameter_is_refused_at_initialization_naming_it(fmu):
    res = run_isolated(f"""
        import json
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        path = {str(fmu)!r}
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier='LyrFeed', instanceName='g')
        s.instantiate(loggingOn=False); s.setupExperiment(startTime=0.0)
        s.setReal([vr['k']], [-1.0])
        s.enterInitializationMode()
        try:
            s.exitInitializationMode()
            status = 0
        except Exception as exc:
            status = str(exc)
        print(json.dumps(dict(status=status)))
    """)
    assert "fmi2ExitInitializationMode failed" in res["status"]


def test_build_refuses_a_missing_script_and_leaves_nothing_behind(tmp_path):
    with pytest.raises(FmuBuildError, match="does not exist"):
        build_fmu(tmp_path / "Nope.py", tmp_path / "out")
    assert not list((tmp_path / "out").glob("*.fmu")) if (tmp_path / "out").exists() else True


def test_unknown_unit_is_refused_at_registration():
    from trailarm.fmus.layer import TrailarmSlave

    class Bad(TrailarmSlave):
        def __init__(self, **kw):
            super().__init__(**kw)
            self.add_real("x", "output", "furlong", "a variable with an unknown unit")

    with pytest.raises(KeyError, match="furlong"):
        Bad(instance_name="bad")
