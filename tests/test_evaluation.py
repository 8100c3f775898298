"""Evaluation protocol (issue 10, docs/evaluation.md): the tuning and held-out sets never intersect, the held-out
set covers the issue's list, and every baseline runs through build/ssp/vehicle.ssp with the same bits as the
in-process loop the evaluation uses (the baselines are parameter sets of the one SSP, not private code paths)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, run_isolated
from trailarm.study.evaluation import (
    BASELINES,
    HELDOUT_SET,
    TUNING_SET,
    load_set,
    simulate,
    ssp_parameters,
)


@pytest.fixture(scope="module")
def sets():
    return load_set(TUNING_SET), load_set(HELDOUT_SET)


def test_sets_never_intersect(sets):
    tuning, heldout = sets
    assert not {s.name for s in tuning.scenarios} & {s.name for s in heldout.scenarios}
    assert not {s.key() for s in tuning.scenarios} & {s.key() for s in heldout.scenarios}
    # stronger: no held-out road (with its speed) is a tuning road, and the random-road seeds are disjoint
    roads_t = {tuple(sorted(s.road.items())) for s in tuning.scenarios}
    roads_h = {tuple(sorted(s.road.items())) for s in heldout.scenarios}
    assert not roads_t & roads_h
    seeds_t = {s.road["seed"] for s in tuning.scenarios if s.road["kind"] == "iso8608"}
    seeds_h = {s.road["seed"] for s in heldout.scenarios if s.road["kind"] == "iso8608"}
    assert not seeds_t & seeds_h


def test_heldout_covers_the_issue_list(sets):
    _, h = sets
    sc = h.scenarios
    bumps = [s for s in sc if s.road["kind"] == "bump" and not s.realism and s.coupling == "gauss-seidel"]
    assert {abs(s.road["h"]) for s in bumps} >= {0.02, 0.08} and any(s.road["h"] < 0 for s in bumps)
    assert min(s.road["speed_kmh"] for s in bumps) <= 15 and max(s.road["speed_kmh"] for s in bumps) >= 70
    ramps = [s for s in sc if s.road["kind"] == "ramp"]
    assert any(s.road["h"] > 0 for s in ramps) and any(s.road["h"] < 0 for s in ramps)
    iso = [s for s in sc if s.road["kind"] == "iso8608"]
    assert {s.road["road_class"] for s in iso} >= set("BCDE")
    assert len({s.road["seed"] for s in iso}) >= 3
    assert {s.road["speed_kmh"] for s in iso} >= {20.0, 70.0}
    sines = [s for s in sc if s.road["kind"] == "sine"]
    assert {s.road["h"] for s in sines} - {0.04} and {s.road["speed_kmh"] for s in sines} - {25.0, 70.0}
    keys = {k for s in sc for k in s.realism}
    assert keys >= {"payload_mass", "payload_x", "gas_precharge_scale", "damping_scale", "tyre_stiffness_scale",
                    "acc_bias", "acc_noise_rms", "angle_resolution", "road_grade", "actuator_lag",
                    "actuator_rate_max", "actuator_delay"}
    assert max(s.realism.get("acc_bias", 0.0) for s in sc) == 0.5
    assert min(s.realism.get("acc_bias", 0.0) for s in sc) == -0.5
    assert any(s.coupling == "jacobi" for s in sc)
    assert set(h.actuators) == {"limited_5kNm", "ideal", "nominal_real"}
    assert 5 <= len(h.representative) <= 20


def test_bad_set_file_names_the_problem(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[scenario]]\nname = "a"\nroad = { kind = "bump", h = 0.04, speed_kmh = 30.0 }\n'
                   'realism = { acc_biass = 0.1 }\n')
    with pytest.raises(ValueError, match="acc_biass"):
        load_set(bad)


STOP = 0.25


def test_every_baseline_runs_through_the_ssp_with_the_in_process_bits(sets):
    _, heldout = sets
    ssp = BUILD_SSP / "vehicle.ssp"
    if not ssp.is_file():
        pytest.skip("build/ssp/vehicle.ssp missing: run make fmus")
    # a plant-variation + sensor scenario keeps the realism parameters on the SSP path too
    scenario = heldout.get("bias_p050_bump_h040_v50")
    jobs = {b: ssp_parameters(scenario, b, "limited_5kNm") for b in BASELINES}
    code = f"""
    import json
    from trailarm.cosim.master import Master
    jobs = {jobs!r}
    out = {{}}
    names = ["vehicle.acc_driver", "vehicle.tau_app_FL", "vehicle.tau_app_MR", "vehicle.heave"]
    from trailarm.cosim.recorder import Recorder
    for b, params in jobs.items():
        rec = Recorder(names)
        with Master({str(ssp)!r}, params=params, observers=[rec]) as m:
            res = m.run({STOP})
        assert res.status == "completed", res.error
        out[b] = {{n: [float(x) for x in res[n]] for n in names}}
    print(json.dumps(out))
    """
    got = run_isolated(code, timeout=600)
    for b in BASELINES:
        ref = simulate(scenario, b, "limited_5kNm", stop_time=STOP)
        for name in ("acc_driver", "tau_app_FL", "tau_app_MR", "heave"):
            a = np.array(got[b][f"vehicle.{name}"])
            assert a.shape == ref[name].shape, (b, name)
            assert np.array_equal(a, ref[name]), (b, name, float(np.max(np.abs(a - ref[name]))))
        if b in ("passive", "passive_damped"):
            assert np.all(ref["tau_app_FL"] == 0.0)
        else:
            assert np.max(np.abs(ref["tau_app_FL"])) > 1.0  # the controller acts
    assert not math.isnan(got["skyhook"]["vehicle.acc_driver"][-1])


def test_heldout_block_shape_summary_and_plots(sets, tmp_path):
    from dataclasses import replace

    from trailarm.study.evaluation import assemble_heldout, jobs_for, plot_heldout, run_jobs, summarise

    _, heldout = sets
    scenarios = [replace(heldout.get("bump_h040_v50"), stop_time=1.0)]
    acts = ("limited_5kNm", "ideal")
    results = run_jobs(jobs_for(scenarios, BASELINES, acts), workers=1)
    block = assemble_heldout(results, scenarios, acts)
    assert set(block) == {"bump_h040_v50/limited_5kNm", "bump_h040_v50/ideal"}
    for by_b in block.values():
        assert set(by_b) == set(BASELINES) - {"passive"}
        for b, sigs in by_b.items():
            if "error" in sigs:  # a run that diverged is reported, not dropped (skyhook + ideal actuator does)
                assert b == "skyhook" and "non-finite" in sigs["error"]
                continue
            assert {"heave", "pitch", "driver", "crew", "actuator", "suspension"} <= set(sigs)
            v = sigs["driver"]["weighted_rms"]
            assert set(v) == {"passive", "active", "reduction_pct"}
            assert v["reduction_pct"] == pytest.approx(100.0 * (v["passive"] - v["active"]) / v["passive"])
    # the zero-torque baselines use no energy; the controllers do
    assert block["bump_h040_v50/ideal"]["passive_damped"]["actuator"]["energy"]["active"] == 0.0
    assert block["bump_h040_v50/ideal"]["alq"]["actuator"]["energy"]["active"] > 0.0
    summary = summarise(block, acts)
    e = summary["limited_5kNm"]["alq_anchored"]
    assert e["n_scenarios"] == 1 and e["n_failed"] == 0
    assert e["driver_rms_reduction_pct"]["median"] == pytest.approx(
        block["bump_h040_v50/limited_5kNm"]["alq_anchored"]["driver"]["weighted_rms"]["reduction_pct"])
    assert e["actuator_max_abs_tau"]["max"] <= 5000.0 + 1e-9
    written = plot_heldout(block, acts, tmp_path)
    assert len(written) >= 8 and all(p.stat().st_size > 1000 for p in written)


def test_nominal_real_actuator_is_applied_and_left_out_where_the_scenario_sets_the_actuator(sets):
    from trailarm.study.evaluation import NOT_APPLICABLE, actuator_applies, assemble_heldout, jobs_for

    _, heldout = sets
    lag = heldout.get("lag_030_bump_h040_v50")
    bump = heldout.get("bump_h040_v50")
    p = ssp_parameters(bump, "alq_anchored", "nominal_real")
    assert (p["vehicle.tau_max"], p["vehicle.actuator_lag"], p["vehicle.actuator_rate_max"],
            p["vehicle.actuator_delay"]) == (5000.0, 0.015, 200e3, 0.001)
    assert p["ctrl_FL.tau_max"] == 5000.0
    assert "vehicle.actuator_lag" not in ssp_parameters(bump, "alq_anchored", "limited_5kNm")
    assert actuator_applies(lag, "limited_5kNm") and not actuator_applies(lag, "nominal_real")
    jobs = jobs_for([lag, bump], BASELINES, ("limited_5kNm", "nominal_real"))
    names = {(j[0].name, j[1], j[2]) for j in jobs}
    assert ("lag_030_bump_h040_v50", "lq_fixed", "nominal_real") not in names
    assert ("bump_h040_v50", "lq_fixed", "nominal_real") in names
    assert ("lag_030_bump_h040_v50", "passive", "limited_5kNm") in names  # the passive reference still runs
    block = assemble_heldout([], [lag], ("limited_5kNm", "nominal_real"))
    assert NOT_APPLICABLE in block["lag_030_bump_h040_v50/nominal_real"]
    # in-process: the plant gets the actuator (1 ms delay: nothing applied in the first step; then the lag)
    cols = simulate(bump, "lq_fixed", "nominal_real", stop_time=0.3)
    ideal = simulate(bump, "lq_fixed", "limited_5kNm", stop_time=0.3)
    assert np.max(np.abs(cols["tau_app_FL"])) <= 5000.0
    assert not np.array_equal(cols["tau_app_FL"], ideal["tau_app_FL"])


def test_supervisor_trips_are_summed_and_shown_when_the_controller_reports_them(sets):
    from trailarm.study.evaluation import assemble_heldout, format_scenarios, format_summary, run_metrics, summarise
    from trailarm.study.evaluation.studies import probe_verdicts

    _, heldout = sets
    s = heldout.get("bump_h040_v50")
    cols = simulate(s, "alq_anchored", "limited_5kNm", stop_time=1.5)
    plain = run_metrics(cols)
    assert plain["supervisor"] == {"trips": 0.0, "active_share": 0.0}  # reported; off by default, never trips
    n = len(cols["time"])
    trips = {**cols, **{f"supervisor_trips_{c}": np.r_[np.zeros(n - 10), np.full(10, k)]
                        for k, c in enumerate(("FL", "FR", "ML", "MR"))}}
    m = run_metrics(trips)
    assert m["supervisor"] == {"trips": 6.0, "active_share": 0.0}  # final counts of the four channels: 0 + 1 + 2 + 3
    ref = run_metrics({**cols, **{f"supervisor_trips_{c}": np.zeros(n) for c in ("FL", "FR", "ML", "MR")}})
    results = [{"scenario": s.name, "baseline": "passive", "actuator": "limited_5kNm", "metrics": ref, "error": None},
               {"scenario": s.name, "baseline": "alq_anchored", "actuator": "limited_5kNm", "metrics": m,
                "error": None}]
    block = assemble_heldout(results, [s], ("limited_5kNm",), ("passive", "alq_anchored"))
    probe = probe_verdicts([{"baseline": "alq_anchored", "actuator": "limited_5kNm", "error": None,
                             "metrics": {"actuator": {"tail_tau_rms": 900.0, "max_abs_tau": 1000.0}}}])
    summary = summarise(block, ("limited_5kNm",), ("passive", "alq_anchored"), probe)
    e = summary["limited_5kNm"]["alq_anchored"]
    assert e["supervisor_trips"] == {"total": 6.0, "max": 6.0, "runs_tripped": 1, "n": 1} and e["loop_settles"] is False
    text = format_summary(summary, "t")
    assert "trips" in text and "LIMIT CYCLE" in text and "6/1" in text
    rows = format_scenarios(block, "limited_5kNm", [s.name], probe, baselines=("alq_anchored",))
    assert "LIMIT CYCLE" in rows and rows.splitlines()[3].split()[-1] == "6"
    assert "trips" not in format_summary(summarise(block, ("limited_5kNm",), ("passive",)), "t")
