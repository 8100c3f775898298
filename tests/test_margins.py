"""Margin analysis of the ALQ loop at the torque input (issue 18 item 1; study/trailarm/study/margins/).

References: the channel's own time-domain run (the linearised channel must predict it), plant.realism.Actuator
(the actuator model), the nonlinear QuarterCar (the discrete plant model; the closed-loop stability verdict).
The last tests hold the shipped settings to the issue-18 targets.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from trailarm.plant.params import QuarterCarParams
from trailarm.plant.quarter_car import QuarterCar, static_equilibrium
from trailarm.plant.realism import Actuator, Realism
from trailarm.plant.roads import make_road
from trailarm.study import margins as M


def _simulate_lti(sys, u):
    a, b, c, d = sys
    x = np.zeros(a.shape[0])
    out = []
    for uk in u:
        uk = np.atleast_1d(uk)
        out.append(c @ x + d @ uk)
        x = a @ x + b @ uk
    return np.array(out)


@pytest.fixture(scope="module")
def qc_setting():
    return next(s for s in M.shipped_settings() if s.name == "quarter car")


def test_channel_lti_predicts_the_channel(qc_setting):
    """The Jacobian model reproduces the real channel's response to small random inputs (gamma = 0, no limit)."""
    from dataclasses import replace

    from trailarm.controller.channel import AlqChannel

    p = replace(qc_setting.params, gamma=0.0)
    y0 = static_equilibrium(qc_setting.plant, 0.0)[0]
    lti = M.channel_lti(p, y0)
    rng = np.random.default_rng(3)
    n = 400
    du = np.column_stack([1e-4 * rng.standard_normal(n), 1e-2 * rng.standard_normal(n), 5.0 * rng.standard_normal(n)])
    ch = AlqChannel(p)
    ch.reset(y0)
    tau0 = []
    for _ in range(n):  # the unperturbed run (the operating point need not be an equilibrium)
        tau0.append(ch.step(y0, 0.0, p.tau0))
    ch.reset(y0)
    tau = [ch.step(y0 + d[0], d[1], p.tau0 + d[2]) for d in du]
    pred = _simulate_lti(lti, du)[:, 0]
    resp = np.array(tau) - np.array(tau0)
    assert np.max(np.abs(pred - resp)) < 1e-5 * np.max(np.abs(resp))


def test_actuator_model_is_the_plants_actuator():
    rng = np.random.default_rng(1)
    u = 1e3 * rng.standard_normal(300)
    for lag, delay in ((0.015, 0), (0.0, 3), (0.03, 2), (0.0, 0)):
        act = Actuator(1, Realism(actuator_lag=lag, actuator_delay=delay * 1e-3))
        ref = np.array([act.apply([float(x)], 1e-3)[0] for x in u])
        got = _simulate_lti(M.actuator_lti(lag, delay), u)[:, 0]
        assert np.allclose(got, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref))), (lag, delay)


def test_plant_model_matches_the_nonlinear_quarter_car():
    """Small torque pulse on the flat road: the ZOH model's arm angle and body acceleration follow the plant."""
    qp = QuarterCarParams()
    qc = QuarterCar(qp)
    a0, acc0 = qc.arm_angle, qc.acc_body
    u = np.zeros(1500)
    u[10:60] = 20.0  # N m: strut speeds ~1e-4 m/s, the c1 (strict) linearisation holds
    ys, accs = [], []
    for k, uk in enumerate(u):
        ys.append(qc.arm_angle - a0)
        accs.append(qc.acc_body - acc0)
        qc.step(k * 1e-3, 1e-3, float(uk))
    pred = _simulate_lti(M.plant_lti(qp, None), u)
    for got, col in ((np.array(ys), 0), (np.array(accs), 1)):
        err = np.max(np.abs(pred[:, col] - got)) / np.max(np.abs(got))
        assert err < 0.03, (col, err)


def _closed_loop_torque(setting, params, lag: float, n: int) -> np.ndarray:
    from trailarm.controller.channel import AlqChannel

    qc = QuarterCar(setting.plant, road=make_road("bump", h=0.002, mode="time", speed=25 / 3.6),
                    realism=Realism(actuator_lag=lag))
    ch = AlqChannel(params)
    ch.reset(qc.arm_angle)
    taus = []
    for k in range(n):
        tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied)
        qc.step(k * 1e-3, 1e-3, tau)
        taus.append(tau)
    return np.abs(np.array(taus))


ANCHORED = {"reference_form": "anchored", "velocity_gain": 1.0, "velocity_cutoff": 0.1, "anchor_cutoff": 0.1,
            "lq_weight": 0.1, "observer_pole": 8.0}


@pytest.mark.parametrize("form", ["eq4", "anchored"])
def test_critical_lag_predicts_the_nonlinear_loop(qc_setting, form):
    """Below the predicted critical lag the nonlinear quarter-car loop settles, above it the torque grows (both
    reference forms: the acceleration paths differ)."""
    from dataclasses import replace

    params = qc_setting.params if form == "eq4" else replace(qc_setting.params, **ANCHORED)
    y0 = static_equilibrium(qc_setting.plant, 0.0)[0]
    m = M.loop_margins(M.channel_lti(params, y0), M.plant_lti(qc_setting.plant, None),
                       lag_grid=np.arange(1, 61) * 1e-3, max_delay_steps=1)
    assert 0.0 < m.lag_crit_s < 0.06
    n = 2500 if form == "eq4" else 6000
    below = _closed_loop_torque(qc_setting, params, 0.6 * m.lag_crit_s, n)
    above = _closed_loop_torque(qc_setting, params, 1.6 * m.lag_crit_s, n)
    assert below[-500:].max() < 0.2 * below[:1000].max()  # decays
    assert above[-500:].max() > 5.0 * below[:1000].max()  # grows until the nonlinearity bounds it


def test_rate_limit_equivalent_and_margins_consistent(qc_setting):
    y0 = static_equilibrium(qc_setting.plant, 0.0)[0]
    ctrl = M.channel_lti(qc_setting.params, y0)
    m = M.loop_margins(ctrl, M.plant_lti(qc_setting.plant, 0.15), lag_grid=np.array([0.01]))
    assert m.rate_min == pytest.approx(M.TAU_REF / m.lag_crit_s)
    # the exact whole-step delay margin brackets the frequency-domain one
    assert m.delay_margin_steps * 1e-3 <= m.delay_margin_s + 1e-3
    assert m.delay_margin_s <= (m.delay_margin_steps + 1) * 1e-3 + 2e-4


def test_bad_input_names_the_fix(tmp_path):
    with pytest.raises(M.MarginsError, match="trailarm build"):
        M.channel_settings(tmp_path / "missing.ssp")
    bad = tmp_path / "x.ssp"
    bad.write_text("not a zip")
    with pytest.raises(M.MarginsError, match="not an SSP archive"):
        M.channel_settings(bad)
    empty = tmp_path / "e.ssp"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
    with pytest.raises(M.MarginsError, match="cannot read the SSP|controller"):
        M.channel_settings(empty)


# ----------------------------------------------------------------------------------- shipped settings vs targets
@pytest.fixture(scope="module")
def shipped_rows():
    return {s.name: M.analyse(s, strut_speeds=(0.05, 0.5)) for s in M.shipped_settings()}


def test_shipped_settings_do_not_regress(shipped_rows):
    """Regression floor at today's values (issue 18 measured them): stable with the ideal actuator, GM >= 10 dB,
    PM >= 15 deg, a critical lag of at least 0.3 ms, on the strut-speed range."""
    for name, rows in shipped_rows.items():
        for r in rows:
            assert r["stable"], (name, r["v_hat"])
            assert r["gain_margin_db"] >= 10.0, (name, r)
            assert r["phase_margin_deg"] >= 15.0, (name, r)
            assert r["lag_crit_s"] >= 3e-4, (name, r)


@pytest.mark.xfail(strict=True, reason="issue 18: no shipped channel setting meets the margin targets yet "
                   "(docs/evaluation.md 'Margins'); strict: this fails once one does, then drop the mark")
def test_shipped_settings_meet_the_issue_18_targets(shipped_rows):
    misses = {(name, r["v_hat"]): r["misses"] for name, rows in shipped_rows.items() for r in rows if r["misses"]}
    assert not misses, misses


def test_cli_on_the_packed_ssp_matches_the_sources(capsys):
    """`trailarm margins build/ssp/vehicle.ssp` reads the packed parameter sets (with the build's computed θ0) and
    gives the margins of the same channels as the SSP sources + computed θ0; exit 1 (targets missed today)."""
    import subprocess
    import sys

    from tests.isolated import BUILD_SSP, REPO
    from trailarm.study.cli import main

    ssp = BUILD_SSP / "vehicle.ssp"
    if not ssp.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    packed = {s.name: s for s in M.channel_settings(ssp)}
    sources = {s.name: s for s in M.shipped_settings()}
    assert set(packed) == {"vehicle front", "vehicle middle"}
    for name, s in packed.items():
        assert s.params == sources[name].params
    rc = main(["margins", str(ssp), "--nominal-only"])
    out = capsys.readouterr().out
    assert rc == 1
    assert out.count("vehicle front") == len(M.STRUT_SPEEDS) and "MISSED" in out
    assert main(["margins", str(ssp), "--param", "no_such=1"]) == 2


def test_whole_vehicle_critical_lag_predicts_the_vehicle(qc_setting):
    """The whole-vehicle linearisation (9 DOF, four channels) places the shipped setting's critical lag between
    two in-process vehicle runs that settle and that grow (ideal torque, 5 mm bump; not a set scenario)."""
    from trailarm.study.evaluation.run import simulate
    from trailarm.study.evaluation.scenarios import Scenario

    sets = {s.name: s for s in M.shipped_settings()}
    m = M.vehicle_margins(sets["vehicle front"].params, sets["vehicle middle"].params, 0.05, "FL",
                          lag_grid=np.arange(1, 11) * 1e-3)
    assert m.stable and 0.0 < m.lag_crit_s < 0.01
    peaks = {}
    for f in (0.6, 1.6):
        sc = Scenario("margin_check", "actuator", {"kind": "bump", "h": 0.005, "speed_kmh": 25.0}, 4.0,
                      {"actuator_lag": round(f * m.lag_crit_s, 5)})
        tau = np.abs(simulate(sc, "lq_fixed", "ideal")["tau_app_FL"])
        peaks[f] = (tau[:1000].max(), tau[-1000:].max())
    assert peaks[0.6][1] < 0.2 * peaks[0.6][0]
    assert peaks[1.6][1] > 5.0 * peaks[0.6][0]


def test_the_documented_stable_setting_meets_the_targets_on_the_nominal_corners():
    """docs/controller-fmu.md recommends reference_form = anchored, lq_weight = 1 for a real actuator: it must meet
    every issue-18 margin target on the nominal front and middle corners at every strut speed (0.05-0.5 m/s)."""
    sets = M.with_overrides([s for s in M.shipped_settings() if s.name.startswith("vehicle")],
                            {"reference_form": "anchored", "lq_weight": "1.0", "observer_pole": "15"})
    for s in sets:
        for r in M.analyse(s):
            assert not r["misses"], (s.name, r["v_hat"], r["misses"])


def test_hop_model_keeps_the_servo_margins():
    """issue 18 item 2 (controller/README.md): with the anchored form at the shipped stiffness (λ 1e-2, observer 15),
    the n = 4 design model (`--param theta0=hop`: the corner's exact a/τ) raises the critical lag of the vehicle
    front loop on the nominal corner at v̂ = 0.05 m/s, where n = 2 is worst, from ≈ 10 ms to ≈ 84 ms (measured;
    worst over the strut speeds 9.9 → 57.8 ms), and the phase margin by > 5°; the CLI refuses any other theta0
    text."""
    front = [s for s in M.shipped_settings() if s.name == "vehicle front"]
    base = {"reference_form": "anchored"}
    (n2,) = M.with_overrides(front, base)
    (n4,) = M.with_overrides(front, {**base, "theta0": "hop"})
    assert (n4.params.n, n4.params.m, len(n4.params.theta0)) == (4, 2, 7)
    r2 = M.analyse(n2, strut_speeds=(0.05,))[0]
    r4 = M.analyse(n4, strut_speeds=(0.05,))[0]
    assert r2["lag_crit_s"] < 0.015 and r4["lag_crit_s"] > 0.05, (r2["lag_crit_s"], r4["lag_crit_s"])
    assert r4["phase_margin_deg"] > r2["phase_margin_deg"] + 5.0
    with pytest.raises(M.MarginsError, match="theta0=hop"):
        M.with_overrides(front, {"theta0": "1,2,3"})
