"""The held-out evaluation through the sweep engine (issues 10 and 11): SSP runs of build/ssp/vehicle.ssp on a Dask
LocalCluster give the same metrics, bit for bit, as the in-process reference loop (``run_one``), for a Jacobi-coupling
scenario (the runner's ``algorithm``) and realism scenarios (actuator lag, accelerometer noise); a run that fails
becomes an error entry on both paths. Short runs (1.2 s of simulated time), two workers."""

from __future__ import annotations

from dataclasses import replace

import pytest

from tests.isolated import BUILD_SSP
from trailarm.study.evaluation import (
    HELDOUT_SET,
    engine_result,
    jobs_for,
    load_set,
    run_jobs_engine,
    run_one,
)

SCENARIOS = ("jacobi_bump_h040_v50", "lag_030_bump_h040_v50", "noise_002_iso_C_v45_s6")
BASELINES = ("passive", "alq_anchored")
STOP = 1.2


def test_engine_metrics_equal_the_in_process_reference_bitwise():
    ssp = BUILD_SSP / "vehicle.ssp"
    if not ssp.is_file():
        pytest.skip("build/ssp/vehicle.ssp missing: run make fmus")
    sset = load_set(HELDOUT_SET)
    scenarios = [replace(sset.get(n), stop_time=STOP) for n in SCENARIOS]
    assert scenarios[0].coupling == "jacobi" and scenarios[1].realism and scenarios[2].realism
    # too short for the 1 s MTVV window: the metrics fail on both paths, and the failure is an entry, not a loss
    short = replace(sset.get("bump_h040_v50"), name="too_short", stop_time=0.5)
    # + the nominal real actuator (issue 18; not on the lag scenario, which sets the actuator itself)
    jobs = jobs_for(scenarios, BASELINES, ("limited_5kNm", "nominal_real")) + \
        jobs_for([short], ("passive",), ("limited_5kNm",))
    assert ("lag_030_bump_h040_v50", "alq_anchored", "nominal_real") not in {(j[0].name, j[1], j[2]) for j in jobs}
    assert ("jacobi_bump_h040_v50", "alq_anchored", "nominal_real") in {(j[0].name, j[1], j[2]) for j in jobs}
    got = run_jobs_engine(jobs, workers=2, ssp=ssp)  # the pythonfmu system: bit for bit with the in-process loop
    assert len(got) == len(jobs)
    for job, g in zip(jobs, got, strict=True):
        ref = run_one(*job)
        assert (g["scenario"], g["baseline"], g["actuator"]) == (ref["scenario"], ref["baseline"], ref["actuator"])
        if job[0].name == "too_short":
            assert ref["metrics"] is None and g["metrics"] is None
            assert "too short" in ref["error"] and "too short" in g["error"], (ref["error"], g["error"])
            continue
        assert ref["error"] is None and g["error"] is None, g["error"]
        assert g["metrics"] == ref["metrics"], (job[0].name, job[1])  # exact float equality, every metric
    by = {(g["scenario"], g["baseline"]): g["metrics"] for g in got if g["metrics"]}
    # the Jacobi run is a different run (one step of delay), not the Gauss-Seidel one relabelled
    gs = run_one(replace(scenarios[0], coupling="gauss-seidel"), "alq_anchored", "limited_5kNm")["metrics"]
    assert gs["actuator"] != by[(SCENARIOS[0], "alq_anchored")]["actuator"]
    assert by[(SCENARIOS[1], "alq_anchored")]["actuator"]["max_abs_tau"] > 1.0  # the controller acts


def test_a_failed_engine_run_is_an_error_entry():
    s = load_set(HELDOUT_SET).get("bump_h040_v50")
    for status in ("failed", "timeout", "crashed", "lost"):
        r = engine_result(s, "alq", "ideal", {"status": status, "error": "boom", "wall_time": 1.0})
        assert r["metrics"] is None and r["error"] == f"{status}: boom"
    r = engine_result(s, "alq", "ideal", {"status": "completed", "series": {"data": {}}, "step_size": 1e-3})
    assert r["metrics"] is None and r["error"].startswith("metrics: KeyError")


def test_run_key_has_the_algorithm_only_when_given():
    import hashlib
    import json

    from trailarm.study.sweep import run_key

    args = ("ab" * 32, {"vehicle.road_speed": 5.0}, 1.0, "rev")
    # the key document of the sweeps journaled before the algorithm existed: their keys stay valid
    old = {"ssp": "ab" * 32, "params": [["vehicle.road_speed", {"float": (5.0).hex()}]], "stop_time": (1.0).hex(),
           "revision": "rev", "measured": None}
    expected = hashlib.sha256(json.dumps(old, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    assert run_key(*args) == run_key(*args, algorithm=None) == expected
    assert run_key(*args, algorithm="jacobi") != run_key(*args)
    assert run_key(*args, algorithm="jacobi") != run_key(*args, algorithm="gauss-seidel")


def test_heldout_sweep_spec_runs_the_evaluation_jobs(tmp_path):
    """studies/heldout.toml's generator, on 2 scenarios x 2 baseline cases (4 runs, 1.2 s): `trailarm sweep` gives
    the ride metrics of the in-process reference bit for bit (the Jacobi case through the spec's ``algorithm``)."""
    import subprocess
    import sys

    import pyarrow.parquet as pq

    from tests.isolated import REPO
    from trailarm.study.sweep import run_sweep
    from trailarm.study.sweep_spec import load_spec

    ssp = BUILD_SSP / "vehicle.ssp"
    if not ssp.is_file():
        pytest.skip("build/ssp/vehicle.ssp missing: run make fmus")
    spec = tmp_path / "heldout_check.toml"
    names = SCENARIOS[:2]
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "make_heldout_spec.py"), "--only", *names,
                           "--baselines", "passive", "alq_anchored/limited_5kNm", "--stop-time", str(STOP),
                           "--out", str(spec)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # the committed study file is the generator's current output for the whole set (not stale), 111 x 10 cases
    regen = tmp_path / "heldout_full.toml"
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "make_heldout_spec.py"), "--out", str(regen)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    committed = (REPO / "studies" / "heldout.toml").read_text().splitlines()
    fresh = regen.read_text().splitlines()
    assert [x for x in committed if not x.startswith("system =")] == \
        [x for x in fresh if not x.startswith("system =")], "studies/heldout.toml is stale: run the tool"
    full = load_spec(REPO / "studies" / "heldout.toml")
    # 2 zero-torque baselines + 4 controllers x 3 actuators (ideal, 5 kN.m, nominal real)
    assert len(full.cases["scenario"]) == len(load_set(HELDOUT_SET).scenarios) and len(full.cases["baseline"]) == 14
    out = tmp_path / "sweep"
    doc = run_sweep(spec, out, workers=2, progress=False, log=lambda m: None)
    assert doc["counts"] == {"completed": 4}
    rows = pq.read_table(out / "results.parquet").to_pylist()
    sset = load_set(HELDOUT_SET)
    for row in rows:
        scenario = replace(sset.get(row["case.scenario"]), stop_time=STOP)
        baseline, _, actuator = row["case.baseline"].partition("/")
        ref = run_one(scenario, baseline, actuator or "limited_5kNm")["metrics"]
        for sig in ("heave", "pitch", "driver", "crew"):
            for key in ("weighted_rms", "peak_weighted", "peak", "vdv"):
                assert row[f"{sig}.{key}"] == ref[sig][key], (row["case.scenario"], row["case.baseline"], sig, key)
    # a second run skips every finished run (the per-case stop time and algorithm are part of the keys)
    again = run_sweep(spec, out, workers=1, progress=False, log=lambda m: None)
    assert again["to_run"] == 0 and again["skipped"] == 4


@pytest.mark.parametrize("body, match", [
    ('[[case]]\nparams = { "vehicle.road_h" = 0.04 }\n', r"case\[0\]\.name is missing"),
    ('[[case]]\nname = "a"\nstop = 1.0\n', r"unknown key 'stop'"),
    ('[[case]]\nname = "a"\nalgorithm = "jacoby"\n', r"case 'a'\.algorithm must be one of gauss-seidel, jacobi"),
    ('[[case]]\nname = "a"\n[[case]]\nname = "a"\n', r"case 'a' appears twice"),
    ('[params]\n"vehicle.road_h" = 0.04\n[[case]]\nname = "a"\nparams = { "vehicle.road_h" = 0.02 }\n',
     r"params\.'vehicle\.road_h' is also set in \[params\]"),
    ('[[case]]\nname = "a"\naxis = "x"\nstop_time = 1.0\n[[case]]\nname = "b"\naxis = "y"\nstop_time = 2.0\n',
     r"stop_time is set by cases of the axes x, y"),
])
def test_bad_case_tables_name_the_problem(body, match):
    import tomllib

    from trailarm.study.sweep_spec import SpecError, parse_spec

    with pytest.raises(SpecError, match=match):
        parse_spec(tomllib.loads('system = "x.ssp"\nstop_time = 1.0\n' + body))
