"""Issue 18 items 3-4: the rate-aware command and the fail-soft supervisor (controller/supervisor.py,
native/alq_supervisor.c).

* back to back: the native FMU equals the Python channel bit for bit with the supervisor on and tripping (random
  inputs and a closed vehicle loop with a too-slow actuator) and with the rate-aware command and governor;
* the detectors against independent references (the band-pass gains from scipy.signal.freqz of the same sections,
  the mean of a product of sinusoids);
* behaviour: a too-slow actuator trips it and the energy injection stops (torque and arm-port power vanish, the ride
  gets better); a healthy ideal actuator on a paper case never trips and the channel is then bit for bit the one
  without supervisor; hysteresis (every active period lasts at least the hold time, no chatter of
  ``supervisor_active``); state save / restore mid-trip (Python and the C FMU state); parameter refusals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.native_support import OUTPUTS, NativeController, assert_bitwise, assert_native_refuses

TRIPS = OUTPUTS.index("supervisor_trips")  # columns of the replay outputs
ACTIVE = OUTPUTS.index("supervisor_active")


def _random_inputs(seed, n=4000):
    rng = np.random.default_rng(seed)
    y = 0.45 + 0.06 * np.sin(np.arange(n) * 0.004) + np.cumsum(rng.normal(0.0, 4e-4, n))
    acc = np.repeat(rng.normal(0.0, 2.5, n // 50), 50) + rng.normal(0.0, 0.3, n)
    tau = rng.normal(0.0, 30.0, n)
    tau[n // 3: 2 * n // 3] *= 0.01  # the "actuator" recovers for a third: the supervisor re-engages, trips again
    return y, acc, tau


SETS = {
    # tracking detector, passive fallback, the rate-aware command, eq. 4
    "tracking_rate": dict(use_measured_torque=True, tau_max=40.0, tau_rate_max=2.0e4, supervisor=True,
                          supervisor_tracking=6.0, supervisor_power=1e30, supervisor_hold=0.3,
                          supervisor_fade=0.05, supervisor_window=0.05),
    # power and duty detectors, dissipative fallback, the anchored governor extended to the rate window
    "power_duty_dissipative_anchored_governor": dict(
        reference_form="anchored", velocity_gain=8.0, velocity_cutoff=0.3, headroom=0.8, tau_max=40.0,
        tau_rate_max=5.0e3, use_measured_torque=True, supervisor=True, supervisor_power=0.05, supervisor_duty=0.6,
        supervisor_hold=0.2, supervisor_fade=0.0, supervisor_release=0.5, supervisor_dissipative=True),
}


@pytest.mark.parametrize("name", sorted(SETS))
def test_back_to_back_random_inputs_supervisor_tripping(name):
    y, acc, tau = _random_inputs({"tracking_rate": 31, "power_duty_dissipative_anchored_governor": 32}[name])
    values = SETS[name]
    py = assert_bitwise(values, y, acc, tau, name)
    trips = py[:, TRIPS]
    assert trips[-1] >= 2, trips[-1]  # tripped, re-engaged and tripped again
    active = py[:, ACTIVE]
    edges = np.diff(np.concatenate([[0.0], active]))
    assert np.sum(edges > 0) == trips[-1] and np.sum(edges < 0) >= 1  # every trip counted once, and released
    assert np.all(np.diff(trips) >= 0)
    assert np.all(np.abs(py[:, 0]) <= 40.0)


def test_rate_aware_command_stays_within_reach_of_the_applied_torque():
    """With the measured applied torque u_{k-1}, every command lies in [u_{k-1} - R dt, u_{k-1} + R dt] and in
    +-tau_max; the anchored governor keeps the unsaturated command inside the headroom of that window."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    y, acc, tau = _random_inputs(33, 3000)
    rate = 3.0e3
    for form in ("eq4", "anchored"):
        ch = AlqChannel(alq_params({"reference_form": form, "tau_max": 60.0, "tau_rate_max": rate,
                                    "velocity_gain": 8.0, "headroom": 0.9}))
        ch.reset(float(y[0]))
        hits = 0
        for k in range(len(y)):
            u = float(tau[k])
            c = ch.step(float(y[k]), float(acc[k]), u)
            lo, hi = max(-60.0, min(u - rate * 1e-3, 60.0)), min(60.0, max(u + rate * 1e-3, -60.0))
            assert lo - 1e-9 <= c <= hi + 1e-9
            edge = rate * 1e-3 * (0.9 if form == "anchored" else 1.0)  # the governor aims at the headroom
            hits += abs(abs(c - u) - edge) < 1e-9
        assert hits > 100, (form, hits)  # the window was the active constraint on many samples


def test_back_to_back_vehicle_too_slow_actuator_trips():
    """Vehicle, shipped channel (eq. 4) with the supervisor on its default detector, 40 ms actuator lag, 5 kN m, on
    the paper bump (not a set scenario): the native FMU replays every channel bit for bit, and it trips."""
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import make_road
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.inprocess import CHANNEL_ACC_MEAS, CORNERS, vehicle_channel_values, vehicle_loop

    sup = {"tau_max": 5000.0, "supervisor": True}
    values = {c: vehicle_channel_values(c, sup) for c in CORNERS}
    loop = vehicle_loop(make_road("bump", h=0.04, mode="space", speed=25 / 3.6), VehicleParams(tau_max=5000.0),
                        values, speed=25 / 3.6, realism=Realism(actuator_lag=0.04))
    record = [f"a_meas_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS] + \
        sorted(set(CHANNEL_ACC_MEAS.values()))
    out = loop.run(3000, 1e-3, record)
    for c in ("FL", "ML"):
        py = assert_bitwise(values[c], out[f"a_meas_{c}"][:-1], out[CHANNEL_ACC_MEAS[c]][:-1],
                             out[f"tau_app_{c}"][:-1], f"vehicle {c}")
        assert py[-1, TRIPS] >= 1


# ---------------------------------------------------------------------------------------------- detectors
def _sup(**kw):
    from trailarm.controller.params import AlqParams
    from trailarm.controller.supervisor import Supervisor

    return Supervisor(AlqParams(supervisor=True, **kw))


def _section_gain(f_lo, f_hi, f, dt=1e-3):
    """|H| at f of the detector band-pass (HP = 1 - LP_lo, then LP_hi), from scipy's freqz of each section."""
    from scipy.signal import freqz

    a_lo = 1 - math.exp(-2 * math.pi * f_lo * dt)
    a_hi = 1 - math.exp(-2 * math.pi * f_hi * dt)
    w = 2 * math.pi * f * dt
    _, h_lp = freqz([a_lo], [1, -(1 - a_lo)], worN=[w])
    _, h_lp2 = freqz([a_hi], [1, -(1 - a_hi)], worN=[w])
    return (1 - h_lp[0]) * h_lp2[0]


@pytest.mark.parametrize("f", [3.0, 10.0, 30.0, 120.0])
def test_tracking_detector_is_the_band_limited_rms(f):
    """A sinusoidal tracking error A sin(2 pi f t): E -> A |H(f)| / sqrt(2) with H the 5-50 Hz band-pass."""
    s = _sup(supervisor_tracking=1e30, supervisor_window=0.5)
    amp, dt = 100.0, 1e-3
    vals = []
    for k in range(8000):
        e = amp * math.sin(2 * math.pi * f * k * dt)
        s.step(0.0, e, 0.0, 0.0)
        if k >= 4000:
            vals.append(s.tracking_ms)
    want = amp * abs(_section_gain(5.0, 50.0, f)) / math.sqrt(2)
    assert math.sqrt(np.mean(vals)) == pytest.approx(want, rel=0.02)


@pytest.mark.parametrize("phase", [0.0, math.pi / 3, math.pi])
def test_power_detector_is_the_band_limited_mean_power(phase):
    """u = U sin(wt), rate = W sin(wt + phi) at 10 Hz: P -> U W |H|^2 cos(phi) / 2 (positive = energy injected)."""
    s = _sup(supervisor_power=1e30, supervisor_tracking=1e30, supervisor_window=0.5)
    f, dt, uu, ww = 10.0, 1e-3, 1000.0, 0.5
    vals = []
    for k in range(8000):
        t = k * dt
        u = uu * math.sin(2 * math.pi * f * t)
        s.step(0.0, u, u, ww * math.sin(2 * math.pi * f * t + phase))
        if k >= 4000:
            vals.append(s.power)
    want = uu * ww * abs(_section_gain(4.0, 20.0, f)) ** 2 * math.cos(phase) / 2
    assert np.mean(vals) == pytest.approx(want, rel=0.02, abs=1e-3 * uu * ww)


def test_trip_fade_hold_release_and_hysteresis():
    """Trip on the first sample above the threshold, linear fade in supervisor_fade, held at least supervisor_hold,
    no release while a detector sits between release x threshold and the threshold, release below it, fade back."""
    s = _sup(supervisor_tracking=50.0, supervisor_power=1e30, supervisor_window=0.01, supervisor_fade=0.1,
             supervisor_hold=0.5, supervisor_release=0.5)
    dt = 1e-3

    def run(amp, n):
        out = []
        for _ in range(n):
            k = len(hist)
            e = amp * math.sin(2 * math.pi * 20.0 * k * dt)
            out.append((s.step(1000.0, e, 0.0, 0.0), s.active, s.weight, math.sqrt(s.tracking_ms)))
            hist.append(out[-1])
        return out

    hist: list = []
    a = run(200.0, 1000)  # well above: trips
    first = next(i for i, r in enumerate(a) if r[1])
    assert a[first][3] > 50.0 and all(r[3] <= 50.0 for r in a[:first])
    assert s.trips == 1
    w = [r[2] for r in a[first:first + 100]]
    assert np.allclose(np.diff(w), -dt / 0.1) and a[first + 101][2] == 0.0  # linear fade over 0.1 s
    assert a[first + 150][0] == 0.0  # passive fallback: zero request
    b = run(80.0, 1500)  # between 25 and 50 N m (x |H(20 Hz)|): held by the hysteresis, no new trip
    assert all(r[1] for r in b) and s.trips == 1
    c = run(10.0, 1500)  # below release: re-engages and fades back to the full command
    rel = next(i for i, r in enumerate(c) if not r[1])
    assert c[rel + 101][2] == 1.0 and c[-1][0] == 1000.0 and s.trips == 1


def test_healthy_ideal_actuator_never_trips_and_changes_no_bit():
    """Quarter car (quarter_car.ssp channel), paper bump, ideal actuator, supervisor on with its default detector:
    no trip, and the torque history is bit for bit the one without supervisor."""
    from trailarm.study.inprocess import run_quarter_car

    base = {"plant.road_kind": "bump", "plant.road_mode": "space", "controller.use_measured_torque": True}
    off = run_quarter_car(stop_time=6.0, overrides=base)
    on_loop = run_quarter_car(stop_time=6.0, overrides={**base, "controller.supervisor": True,
                                                        })
    np.testing.assert_array_equal(off["tau_cmd"], on_loop["tau_cmd"])
    assert np.max(np.abs(off["tau_cmd"])) > 1000.0


def test_too_slow_actuator_trips_and_the_energy_injection_stops():
    """Vehicle, shipped channel, 40 ms lag (unstable: critical lag ~ 1-2 ms, docs/evaluation.md "Margins"), paper
    bump: with the supervisor (hold longer than the run) it trips, the applied torque and the arm-port power then
    vanish, and the ride is better than without it; its hysteresis gives one trip per channel and no chatter."""
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import make_road
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.inprocess import CORNERS, vehicle_channel_values, vehicle_loop
    from trailarm.study.ride import ride_metrics

    def run(extra):
        values = {c: vehicle_channel_values(c, {"tau_max": 5000.0, **extra}) for c in CORNERS}
        loop = vehicle_loop(make_road("bump", h=0.04, mode="space", speed=25 / 3.6), VehicleParams(tau_max=5000.0),
                            values, speed=25 / 3.6, realism=Realism(actuator_lag=0.04))
        rec = ["acc_driver"] + [f"tau_app_{c}" for c in CORNERS] + [f"adot_{c}" for c in CORNERS] + \
            [f"ctrl_{c}.supervisor_active" for c in CORNERS] + [f"ctrl_{c}.supervisor_trips" for c in CORNERS]
        return loop.run(8000, 1e-3, rec)

    off = run({})
    on = run({"supervisor": True, "supervisor_hold": 100.0})
    for c in CORNERS:
        assert on[f"ctrl_{c}.supervisor_trips"][-1] == 1
        act = on[f"ctrl_{c}.supervisor_active"]
        assert np.sum(np.diff(act) != 0) == 1  # one rising edge, held: no chatter
        t_trip = int(np.argmax(act > 0))
        assert t_trip < 4000
        tail = slice(t_trip + 1000, None)
        assert np.sqrt(np.mean(on[f"tau_app_{c}"][tail] ** 2)) < 1.0  # N m: the actuator is quiet
        power = on[f"tau_app_{c}"][tail] * on[f"adot_{c}"][tail]
        assert np.max(np.abs(power)) < 1.0  # W: no energy injected
        assert np.sqrt(np.mean(off[f"tau_app_{c}"][tail] ** 2)) > 500.0  # without it the loop keeps pumping
    drv_on = ride_metrics(on["acc_driver"], 1000.0, "Wk")["weighted_rms"]
    drv_off = ride_metrics(off["acc_driver"], 1000.0, "Wk")["weighted_rms"]
    assert drv_on < 0.5 * drv_off, (drv_on, drv_off)


def test_state_replay_mid_trip_python_and_native():
    """get_state / set_state (Python) and the FMU state with serialization (C) taken while tripped replay bit for
    bit."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    values = SETS["tracking_rate"]
    y, acc, tau = _random_inputs(31, 1600)
    ch = AlqChannel(alq_params(values))
    ch.reset(float(y[0]))
    nat = NativeController(values)
    nat.initialize(float(y[0]))
    try:
        for k in range(800):
            ch.step(float(y[k]), float(acc[k]), float(tau[k]))
            nat.step(float(y[k]), float(acc[k]), float(tau[k]))
        assert ch.supervisor_active or ch.supervisor.weight < 1.0 or ch.supervisor_trips > 0
        snap = ch.get_state()
        state = nat.slave.getFMUstate()
        blob = nat.slave.serializeFMUstate(state)
        a = [ch.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        na = [nat.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        ch.set_state(snap)
        b = [ch.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        nat.slave.setFMUstate(nat.slave.deSerializeFMUstate(blob))
        nat.n = 800
        nb = [nat.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        assert a == b and na == nb
        assert [r[0] for r in na] == a
    finally:
        nat.free()


@pytest.mark.parametrize("bad, want", [
    ({"supervisor_release": 1.0}, "AlqParams.supervisor_release must be in (0, 1)"),
    ({"supervisor_window": 0.0}, "AlqParams.supervisor_window must be > 0 s"),
    ({"supervisor_hold": -1.0}, "AlqParams.supervisor_hold must be >= 0 s"),
    ({"tau_rate_max": 0.0}, "AlqParams.tau_rate_max must be > 0 N m/s"),
    ({"supervisor": True, "supervisor_tracking": 1e30}, "AlqParams.supervisor is on but every detector is off"),
])
def test_parameter_refusals_name_the_field_python_and_native(bad, want):
    from trailarm.study.inprocess import alq_params

    with pytest.raises(ValueError, match=None) as err:
        alq_params(bad)
    assert want in str(err.value)
    assert_native_refuses(bad, want)


def test_evaluation_counts_the_trips_per_run():
    """study.evaluation: every run's metrics carry supervisor.trips (sum over the four channels) and active_share;
    the summary per actuator and baseline counts them (an ad-hoc scenario, not a set one)."""
    from trailarm.study.evaluation import Scenario, assemble_heldout, jobs_for, run_jobs, summarise

    sc = Scenario(name="slow_actuator", group="actuator", road={"kind": "bump", "h": 0.04, "speed_kmh": 25.0},
                  stop_time=3.0, realism={"actuator_lag": 0.04})
    ctrl = {"supervisor": True, "supervisor_hold": 100.0}
    res = run_jobs(jobs_for([sc], ("lq_fixed",), ("limited_5kNm",), ctrl) + jobs_for([sc], ("passive",),
                                                                                       ("limited_5kNm",)), workers=1)
    by = {r["baseline"]: r["metrics"] for r in res}
    assert by["lq_fixed"]["supervisor"]["trips"] == 4.0  # every channel trips once and is held
    assert 0.3 < by["lq_fixed"]["supervisor"]["active_share"] < 1.0
    assert by["passive"]["supervisor"] == {"trips": 0.0, "active_share": 0.0}
    table = assemble_heldout(res, [sc], ("limited_5kNm",), ("passive", "lq_fixed"))
    s = summarise(table, ("limited_5kNm",), ("passive", "lq_fixed"))["limited_5kNm"]["lq_fixed"]["supervisor_trips"]
    assert s == {"total": 4.0, "max": 4.0, "runs_tripped": 1, "n": 1}


def test_hold_backs_off_for_every_further_trip():
    """A channel that keeps tripping stays off longer: the n-th hold is supervisor_hold * backoff^(n-1)."""
    s = _sup(supervisor_tracking=50.0, supervisor_window=0.005, supervisor_fade=0.0, supervisor_hold=0.1,
             supervisor_backoff=3.0)
    held = []
    k = 0
    for _ in range(3):
        while not s.active:  # a 20 Hz tracking error far above the threshold trips at once
            s.step(0.0, 500.0 * math.sin(2 * math.pi * 20.0 * k * 1e-3), 0.0, 0.0)
            k += 1
        n = 0
        while s.active:  # the actuator follows again: the hold alone keeps it off
            s.step(0.0, 0.0, 0.0, 0.0)
            n += 1
            k += 1
        held.append(n)
    assert held == [100, 300, 900] and s.trips == 3
