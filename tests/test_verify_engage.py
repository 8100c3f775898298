"""Issue 18 "verify, then engage" (controller/supervisor.py ``supervisor_verify``, native/alq_supervisor.c): the
channel starts on the ride path and engages the servo only while the applied torque read back equals the command.

* back to back: the native FMU equals the Python channel bit for bit through engagement, a mismatch trip, the hold
  and re-engagement (a synthetic read-back), and in the closed vehicle loop with an ideal and a lagging actuator;
* behaviour: an ideal actuator is verified after ``supervisor_verify_time`` and the servo stays engaged; a 5 ms lag
  is never verified, and the channel's torque is then bit for bit that of the ride path alone (``mode = "ride"``,
  an independent run); a held command is no evidence (no engagement without excitation);
* refusals naming the field, Python and native.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.native_support import OUTPUTS, assert_native_refuses, replay

TRIPS = OUTPUTS.index("supervisor_trips")
ACTIVE = OUTPUTS.index("supervisor_active")
RIDE = {"ride_gain": 10e3, "ride_cutoff": 1.5, "ride_cancel": 1.0, "arm_length": 0.6, "strut_lever": 0.654,
        "strut_c1": 2.0e3, "strut_c2_bump": 1.5e4, "strut_c2_reb": 3.5e4}
VERIFY = {"supervisor": True, "supervisor_verify": 0.1, "use_measured_torque": True, "supervisor_hold": 0.2,
          "supervisor_fade": 0.02, "tau_max": 5000.0, "lq_weight": 1e-2, "observer_pole": 15.0, **RIDE}


def _assert_bitwise(values, y, acc, tau, label):
    nat, py = replay(values, y, acc, tau)
    differing = np.nonzero(np.any(nat != py, axis=1))[0]
    assert len(differing) == 0, f"{label}: native and Python differ at {len(differing)} steps, first {differing[0]}"
    return py


def _synthetic_readback(values, n=3000, seed=51):
    """Random arm angle / acceleration; the read-back is the previous command exactly except in [n/3, n/2), where it
    is 2 % off (a mismatch): (y, acc, tau) as recorded from the Python channel."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    rng = np.random.default_rng(seed)
    y = 0.45 + 0.01 * np.sin(np.arange(n) * 0.004) + np.cumsum(rng.normal(0.0, 2e-5, n))
    acc = 0.2 + np.repeat(rng.normal(0.0, 0.5, n // 50), 50) + rng.normal(0.0, 0.3, n)
    ch = AlqChannel(alq_params(values))
    ch.reset(float(y[0]))
    tau = np.empty(n)
    cmd = ch.tau_cmd
    for k in range(n):
        tau[k] = cmd * (1.02 if n // 3 <= k < n // 2 else 1.0)
        cmd = ch.step(float(y[k]), float(acc[k]), float(tau[k]))
    return y, acc, tau


def test_back_to_back_engage_trip_hold_reengage():
    y, acc, tau = _synthetic_readback(VERIFY)
    py = _assert_bitwise(VERIFY, y, acc, tau, "synthetic read-back")
    active, trips = py[:, ACTIVE], py[:, TRIPS]
    n = len(y)
    assert active[0] == 1.0 and trips[0] == 0.0  # starts on the ride path, not counted as a trip
    first = int(np.argmax(active < 0.5))
    assert 8 <= first <= 30, first  # verify_time 10 ms of moving, exact read-back
    assert np.all(active[n // 3 + 2: n // 2] == 1.0) and trips[n // 2] == 1.0  # the mismatch trips it, held
    assert active[-1] == 0.0 and trips[-1] == 1.0  # exact again: re-engaged after the hold


def test_held_command_is_no_evidence():
    """A channel whose command does not move (the ride path at rest: constant acceleration, fixed arm angle) is
    never engaged, the read-back being exact."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    ch = AlqChannel(alq_params(VERIFY))
    ch.reset(0.45)
    for _ in range(2000):
        ch.step(0.45, 0.0, ch.tau_cmd)
    assert ch.supervisor_active and ch.supervisor is not None and ch.supervisor.weight == 0.0


def _vehicle(values, lag):
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import make_road
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.inprocess import CHANNEL_ACC_MEAS, CORNERS, vehicle_loop

    loop = vehicle_loop(make_road("bump", h=0.04, mode="space", speed=25 / 3.6), VehicleParams(tau_max=5000.0),
                        values, speed=25 / 3.6, realism=Realism(actuator_lag=lag) if lag else None)
    record = [f"a_meas_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS] + \
        sorted(set(CHANNEL_ACC_MEAS.values()))
    return loop.run(2500, 1e-3, record)


@pytest.mark.parametrize("lag", [0.0, 0.005])
def test_vehicle_ideal_engages_lagging_stays_on_the_ride_path(lag):
    """Vehicle, paper bump (not a set scenario), the shipped eq. 4 channel with verify-then-engage and the tuned ride
    path: the native FMU replays the front and middle channels bit for bit; the ideal actuator engages the servo
    after ~10 ms and never trips; the 5 ms lag never engages, and its torque is bit for bit the ride path's alone."""
    from trailarm.study.evaluation.baselines import skyhook_cancellation
    from trailarm.study.inprocess import CHANNEL_ACC_MEAS, CORNERS, vehicle_channel_values

    over = {"tau_max": 5000.0, "supervisor": True, "supervisor_verify": 0.1, "use_measured_torque": True,
            "ride_gain": 10e3, "ride_cutoff": 1.5, "ride_cancel": 1.0, **skyhook_cancellation()}
    values = {c: vehicle_channel_values(c, over) for c in CORNERS}
    out = _vehicle(values, lag)
    for c in ("FL", "ML"):
        py = _assert_bitwise(values[c], out[f"a_meas_{c}"][:-1], out[CHANNEL_ACC_MEAS[c]][:-1],
                             out[f"tau_app_{c}"][:-1], f"vehicle lag {lag} {c}")
        active = py[:, ACTIVE]
        if lag == 0.0:
            assert 8 <= int(np.argmax(active < 0.5)) <= 30 and py[-1, TRIPS] == 0.0
            assert np.all(active[100:] == 0.0)
        else:
            assert np.all(active == 1.0) and py[-1, TRIPS] == 0.0
    if lag:
        ride_only = {c: vehicle_channel_values(c, {**over, "mode": "ride", "supervisor": False}) for c in CORNERS}
        ref = _vehicle(ride_only, lag)
        for c in CORNERS:
            assert np.array_equal(out[f"tau_app_{c}"], ref[f"tau_app_{c}"]), c
            assert np.max(np.abs(ref[f"tau_app_{c}"])) > 10.0


def test_default_off_is_the_supervisor_of_before():
    """supervisor_verify = inf (default): the supervisor starts engaged (the bits of before are held by
    tests/test_supervisor.py); the ride path with verify is the fallback only, not added."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    ch = AlqChannel(alq_params({"supervisor": True}))
    ch.reset(0.45)
    assert not ch.supervisor_active and ch.supervisor is not None and ch.supervisor.weight == 1.0
    assert math.isinf(alq_params({}).supervisor_verify)


@pytest.mark.parametrize("bad, want", [
    ({"supervisor_verify": 0.0}, "AlqParams.supervisor_verify must be > 0"),
    ({"supervisor_verify_floor": -1.0}, "AlqParams.supervisor_verify_floor must be >= 0 N m"),
    ({"supervisor_verify_time": -0.1}, "AlqParams.supervisor_verify_time must be >= 0 s"),
])
def test_parameter_refusals_name_the_field_python_and_native(bad, want):
    from trailarm.study.inprocess import alq_params

    with pytest.raises(ValueError) as err:
        alq_params(bad)
    assert want in str(err.value)
    assert_native_refuses(bad, want)
