"""Any commensurate communication step, for every project FMU (issue 12): a step that is an integer multiple of
1 ms runs as that many 1 kHz steps with the inputs held, so

* ``fmpy simulate X.fmu`` with its defaults (output interval = the default step doubled until <= 1000 intervals,
  here 8 ms) gives a full result, not the two rows of a refused first step;
* a 2 ms step gives, bit for bit, the 1 ms result sampled every 2nd step (inputs are constant here, so holding them
  over 2 ms is what the 1 ms run does too).

Refusals (a step that is no multiple, a gap in the communication points, non-finite inputs) are tested per FMU in
tests/test_fmu_layer.py, test_fmu_quarter_car.py, test_fmu_controller.py and test_native_fmu.py."""

from __future__ import annotations

import pytest

from tests.isolated import project_fmu, run_isolated

FMUS = ["QuarterCar", "Vehicle", "AlqController", "AlqControllerNative"]


@pytest.mark.parametrize("name", FMUS)
def test_fmpy_simulate_defaults_and_2ms_equals_1ms_subsampled(name):
    path = project_fmu(name)
    res = run_isolated(f"""
        import json
        import numpy as np
        from fmpy import simulate_fmu, read_model_description
        path = {str(path)!r}
        md = read_model_description(path)
        full = simulate_fmu(path)                     # every default, as `fmpy simulate X.fmu`
        a = simulate_fmu(path, stop_time=0.2, output_interval=1e-3)
        b = simulate_fmu(path, stop_time=0.2, output_interval=2e-3)
        outs = [v.name for v in md.modelVariables if v.causality == 'output']
        sub = {{n: bool(np.array_equal(a[n][::2], b[n])) for n in outs}}
        moving = [n for n in outs if np.ptp(a[n]) > 0]
        print(json.dumps(dict(rows=len(full), t_end=float(full['time'][-1]), stop=float(md.defaultExperiment.stopTime),
                              time_equal=bool(np.allclose(a['time'][::2], b['time'], rtol=0, atol=1e-12)),
                              sub=sub, moving=moving, n_a=len(a), n_b=len(b))))
    """)
    dt = 8e-3  # fmpy: 1 ms doubled while more than 1000 output intervals
    assert res["t_end"] == pytest.approx(res["stop"], abs=1e-9)
    assert res["rows"] == round(res["stop"] / dt) + 1
    assert res["n_a"] == 201 and res["n_b"] == 101 and res["time_equal"]
    assert all(res["sub"].values()), res["sub"]
    if name in ("QuarterCar", "Vehicle"):
        assert res["moving"], "the plant outputs move (bump road), so the comparison is not trivial"
