"""Issue 18: the band-limited ride path in C (controller/trailarm/controller/native/alq_ride.c) against the Python
reference (controller/ride.py) bit for bit, through AlqControllerNative.fmu: random inputs in mode ride and with the
path added to the ALQ servo (the servo's read-back excluding it; with the supervisor and the rate window, which act
on the whole command), a closed vehicle loop with a lagging actuator, the FMU state mid-run, and the parameter
refusals (naming the field like AlqParams)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.native_support import NativeController, assert_bitwise, assert_native_refuses, replay


def _random_inputs(seed, n=4000):
    rng = np.random.default_rng(seed)
    y = 0.45 + 0.01 * np.sin(np.arange(n) * 0.004) + np.cumsum(rng.normal(0.0, 2e-5, n))
    acc = 0.2 + np.repeat(rng.normal(0.0, 0.5, n // 50), 50) + rng.normal(0.0, 0.3, n)  # with an offset
    tau = rng.normal(0.0, 30.0, n)
    return y, acc, tau


#: the strut-damping cancellation of the front arm (study.evaluation.baselines.skyhook_cancellation, rounded)
STRUT = {"arm_length": 0.6, "strut_lever": 0.654, "strut_c1": 2.0e3, "strut_c2_bump": 1.5e4, "strut_c2_reb": 3.5e4}
#: a soft servo (the random arm angle is not the response of a plant to its command: the shipped gain saturates)
SOFT = {"lq_weight": 1e-2, "observer_pole": 15.0, "gamma": 10.0}

SETS = {
    # the ride path alone, with cancellation (both signs of the strut speed: bump and rebound coefficients)
    "ride_alone": dict(mode="ride", ride_gain=10e3, ride_cutoff=1.5, ride_cancel=1.0, tau_max=5000.0, **STRUT),
    # the ride path alone, no guard section (hf_cutoff inf), no cancellation, ideal actuator
    "ride_alone_no_guard": dict(mode="ride", ride_gain=4e3, ride_cutoff=3.0, hf_cutoff=1e30),
    # added to the eq. 4 servo, measured torque (the servo's read-back excludes the ride torque)
    "additive_measured": dict(**SOFT, ride_gain=10e3, ride_cutoff=1.5, ride_cancel=0.5, use_measured_torque=True,
                              tau_max=5000.0, **STRUT),
    # added to the anchored servo with its governor, the rate window and the supervisor (whole command)
    "additive_anchored_rate_supervisor": dict(
        reference_form="anchored", velocity_gain=8.0, velocity_cutoff=0.3, headroom=0.8, tau_max=5000.0,
        tau_rate_max=2.0e5, use_measured_torque=True, supervisor=True, supervisor_tracking=60.0,
        supervisor_hold=0.3, ride_gain=6e3, ride_cutoff=2.0, ride_cancel=1.0, **STRUT),
    # ordinary ALQ, own command read back (tau_applied not used), cancellation only
    "additive_ordinary_cancel_only": dict(**SOFT, mode="ordinary_alq", ride_cancel=0.8, tau_max=5000.0, **STRUT),
}


@pytest.mark.parametrize("name", sorted(SETS))
def test_back_to_back_random_inputs(name):
    seed = sorted(SETS).index(name) + 41
    y, acc, tau = _random_inputs(seed)
    py = assert_bitwise(SETS[name], y, acc, tau, name)
    torque = py[:, 0]
    assert np.max(np.abs(torque)) > 1.0, name  # the path is exercised (not a test of zeros) ...
    assert len(set(torque.tolist())) > 500, name  # ... and not only at the torque limit


def test_additive_path_changes_the_command():
    """The native FMU with the path added differs from the one without (the parameters reach the C channel)."""
    y, acc, tau = _random_inputs(40, 2000)
    with_ride, _ = replay(SETS["additive_measured"], y, acc, tau)
    base = {k: v for k, v in SETS["additive_measured"].items() if not k.startswith("ride_")}
    without, _ = replay(base, y, acc, tau)
    assert np.max(np.abs(with_ride[:, 0] - without[:, 0])) > 1.0


@pytest.mark.parametrize("mode", ["ride", "alq"])
def test_back_to_back_vehicle_lagging_actuator(mode):
    """Vehicle on the paper bump (not a set scenario), 5 ms actuator lag, 5 kN m, the ride path (c 10 kN s/m,
    1.5 Hz, full cancellation) alone or added to the shipped eq. 4 servo: the native FMU replays the front and middle
    channels of the closed loop bit for bit."""
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import make_road
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.evaluation.baselines import skyhook_cancellation
    from trailarm.study.inprocess import CHANNEL_ACC_MEAS, CORNERS, vehicle_channel_values, vehicle_loop

    ride = {"tau_max": 5000.0, "ride_gain": 10e3, "ride_cutoff": 1.5, "ride_cancel": 1.0, "mode": mode}
    values = {c: vehicle_channel_values(c, {**ride, **skyhook_cancellation()}) for c in CORNERS}
    loop = vehicle_loop(make_road("bump", h=0.04, mode="space", speed=25 / 3.6), VehicleParams(tau_max=5000.0),
                        values, speed=25 / 3.6, realism=Realism(actuator_lag=0.005))
    record = [f"a_meas_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS] + \
        sorted(set(CHANNEL_ACC_MEAS.values()))
    out = loop.run(2500, 1e-3, record)
    for c in ("FL", "ML"):
        py = assert_bitwise(values[c], out[f"a_meas_{c}"][:-1], out[CHANNEL_ACC_MEAS[c]][:-1],
                             out[f"tau_app_{c}"][:-1], f"vehicle {mode} {c}")
        assert np.max(np.abs(py[:, 0])) > 10.0


def test_state_replay_python_and_native():
    """get_state / set_state (Python) and the FMU state with serialization (C) mid-run replay bit for bit (the ride
    path's filters are part of both states)."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    values = SETS["additive_anchored_rate_supervisor"]
    y, acc, tau = _random_inputs(44, 1600)
    ch = AlqChannel(alq_params(values))
    ch.reset(float(y[0]))
    nat = NativeController(values)
    nat.initialize(float(y[0]))
    try:
        for k in range(800):
            ch.step(float(y[k]), float(acc[k]), float(tau[k]))
            nat.step(float(y[k]), float(acc[k]), float(tau[k]))
        snap = ch.get_state()
        blob = nat.slave.serializeFMUstate(nat.slave.getFMUstate())
        a = [ch.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        na = [nat.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        ch.set_state(snap)
        b = [ch.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        nat.slave.setFMUstate(nat.slave.deSerializeFMUstate(blob))
        nat.n = 800
        nb = [nat.step(float(y[k]), float(acc[k]), float(tau[k])) for k in range(800, 1600)]
        assert a == b and na == nb
        assert [r[0] for r in na] == a
        assert len(set(a)) > 100  # not a saturated history
    finally:
        nat.free()


@pytest.mark.parametrize("bad, want", [
    ({"ride_cancel": 1.5}, "AlqParams.ride_cancel must be in [0, 1]"),
    ({"ride_cutoff": 0.0}, "AlqParams.ride_cutoff must be > 0 Hz"),
    ({"ride_gain": -1.0}, "AlqParams.ride_gain must be >= 0"),
    ({"mode": "rides"}, "AlqParams.mode must be one of ('alq', 'ordinary_alq', 'passive', 'skyhook', 'ride')"),
])
def test_parameter_refusals_name_the_field_python_and_native(bad, want):
    from trailarm.study.inprocess import alq_params

    with pytest.raises(ValueError) as err:
        alq_params(bad)
    assert want in str(err.value)
    assert_native_refuses(bad, want)
