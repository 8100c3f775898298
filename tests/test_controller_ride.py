"""The band-limited ride path (controller/ride.py, issue 18): against its analytic transfer function, its margins
against those of the same analytic loop, the zero DC gain, the servo's read-back with the path added, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trailarm.controller.channel import AlqChannel
from trailarm.controller.params import AlqParams
from trailarm.errors import ParameterError

C, FR, FV, FHF, LA = 10e3, 2.0, 0.1, 20.0, 0.5
Y0 = 0.45


def _ride_params(**kw) -> AlqParams:
    base = {"mode": "ride", "ride_gain": C, "ride_cutoff": FR, "velocity_cutoff": FV, "hf_cutoff": FHF,
            "arm_length": LA}
    return AlqParams(**{**base, **kw})


def _analytic_acc_to_torque(s: np.ndarray) -> np.ndarray:
    """−c L cos(y0) · s/(s + w_v)² · w_hf/(s + w_hf) · (w_r/(s + w_r))² (continuous time)."""
    wv, wh, wr = 2 * math.pi * FV, 2 * math.pi * FHF, 2 * math.pi * FR
    return -C * LA * math.cos(Y0) * s / (s + wv) ** 2 * wh / (s + wh) * (wr / (s + wr)) ** 2


@pytest.mark.parametrize("f", [0.3, 1.0, 1.5, 3.0, 6.0])
def test_sine_response_matches_the_analytic_transfer_function(f):
    """Steady-state amplitude and phase of the torque for a sine of acceleration: the continuous transfer function
    (1 kHz sampling: gain within 1 %; the phase differs by a pure time shift of at most 3 ms: five sampled
    first-order stages in cascade, each taking the current input, half a sample of lead each)."""
    ch = AlqChannel(_ride_params())
    ch.reset(Y0)
    dt = 1e-3
    n = int(round(40.0 / dt))
    t = np.arange(n) * dt
    acc = np.sin(2 * math.pi * f * t)
    tau = np.array([ch.step(Y0, float(a)) for a in acc])
    keep = t >= 30.0  # transients of the 0.1 Hz high-pass gone
    basis = np.column_stack([np.sin(2 * math.pi * f * t[keep]), np.cos(2 * math.pi * f * t[keep])])
    (bs, bc), *_ = np.linalg.lstsq(basis, tau[keep], rcond=None)
    meas = complex(bs, bc)  # tau ~ Im(meas * e^{jwt}) -> gain and phase of the sine
    ref = _analytic_acc_to_torque(np.array([2j * math.pi * f]))[0]
    assert abs(abs(meas) / abs(ref) - 1.0) < 0.01
    delay = -np.angle(meas / ref) / (2 * math.pi * f)
    assert abs(delay) < 3e-3


def test_constant_offset_gives_no_static_torque():
    """An accelerometer offset (a constant reading from power-up, or a step later) leaves no static torque: the
    velocity estimate has zero DC gain."""
    ch = AlqChannel(_ride_params())
    ch.reset(Y0)
    taus = [ch.step(Y0, 0.5 if k > 2000 else 0.0) for k in range(60000)]
    peak = max(abs(x) for x in taus)
    assert peak > 100.0  # the step does reach the torque ...
    assert abs(taus[-1]) < 1e-3 * peak  # ... and decays to nothing


def test_margins_equal_those_of_the_analytic_loop():
    """The margin tool's linearisation of the ride code (central differences of ``step``) against the ride path's
    transfer function written down by hand -- every first-order stage ``(1 − e) z/(z − e)`` (exact ZOH of the input
    held over the interval ending at the sample), the velocity ``p − lp`` -- on the vehicle-front corner: the same
    frequency response and the same margins; and this setting (c = 20 kN s/m) meets the issue-18 targets there."""
    import control

    from trailarm.plant.quarter_car import static_equilibrium
    from trailarm.study import margins as M
    from trailarm.study.margins.analysis import freq_response

    c = 20e3
    qc = next(s for s in M.shipped_settings() if s.name == "vehicle front").plant
    y0 = static_equilibrium(qc, 0.0)[0]
    code = M.channel_lti(_ride_params(ride_gain=c), y0)
    dt = 1e-3
    z = control.tf([1.0, 0.0], [1.0], dt)
    ev, er = math.exp(-2 * math.pi * FV * dt), math.exp(-2 * math.pi * FR * dt)
    alpha = 1.0 - math.exp(-2 * math.pi * FHF * dt)
    guard = alpha * z / (z - (1 - alpha))
    leaky = (1 - ev) / (2 * math.pi * FV) * z / (z - ev)
    vel = leaky * (1 - (1 - ev) * z / (z - ev))
    g = -c * LA * math.cos(y0) * guard * vel * ((1 - er) * z / (z - er)) ** 2
    gd = control.ss(control.minreal(g, verbose=False))
    a, b, cc, d = (np.asarray(x) for x in (gd.A, gd.B, gd.C, gd.D))
    zeros = np.zeros((a.shape[0], 1))
    analytic = (a, np.hstack([zeros, b, zeros]), cc, np.hstack([[[0.0]], d, [[0.0]]]))
    w = 2 * math.pi * np.array([0.05, 0.3, 1.0, 2.0, 5.0, 20.0, 100.0])
    f_code = np.array([freq_response((code[0], code[1][:, 1:2], code[2], code[3][:, 1:2]), w)])
    f_ref = np.array([freq_response((a, b, cc, d), w)])
    # central differences of the code: 1e-3 near the 0.1 Hz double pole (z = 0.9994), < 1e-5 from 0.3 Hz up
    assert np.max(np.abs(f_code - f_ref) / np.abs(f_ref)) < 1e-3
    plant = M.plant_lti(qc, 0.15)
    m_code, m_ref = M.loop_margins(code, plant), M.loop_margins(analytic, plant)
    assert m_code.stable and m_ref.stable and m_ref.crossover_hz > 0.3
    assert abs(m_code.phase_margin_deg - m_ref.phase_margin_deg) < 0.01
    assert abs(m_code.gain_margin_db - m_ref.gain_margin_db) < 0.01
    assert abs(m_code.delay_margin_s - m_ref.delay_margin_s) < 1e-4
    assert m_code.meets() == []


def test_additive_path_leaves_the_servo_unchanged():
    """ALQ + ride path: the servo part of the command (total − ride torque) equals the command of the same channel
    without the path, the read-back being the channel's own command in both (the servo excludes the ride torque)."""
    rng = np.random.default_rng(7)
    base = AlqParams(lq_weight=1e-2, observer_pole=15.0, gamma=0.0)
    with_ride = AlqParams(lq_weight=1e-2, observer_pole=15.0, gamma=0.0, ride_gain=C, ride_cutoff=FR)
    a, b = AlqChannel(base), AlqChannel(with_ride)
    a.reset(Y0)
    b.reset(Y0)
    for _ in range(3000):
        y = Y0 + 1e-3 * rng.standard_normal()
        acc = 0.5 * rng.standard_normal()
        ta = a.step(y, acc, a.tau_cmd)
        tb = b.step(y, acc, b.tau_cmd)
        assert b._ride is not None
        servo = tb - b._ride.torque
        assert abs(servo - ta) <= 1e-9 * (abs(ta) + 1.0)
    assert a._ride is None  # ride_gain = 0: no path at all (the channel of before, bit for bit)


def test_validation_names_the_field():
    with pytest.raises(ParameterError, match="ride_cancel"):
        AlqParams(ride_cancel=1.5)
    with pytest.raises(ParameterError, match="ride_cutoff"):
        AlqParams(ride_cutoff=0.0)
    with pytest.raises(ParameterError, match="ride_gain"):
        AlqParams(ride_gain=-1.0)
    assert not AlqParams().ride_active and AlqParams(mode="ride").ride_active


@pytest.mark.parametrize("variation", ["damping x0.5", "payload -25%", "damping x4"])
def test_final_setting_meets_the_margin_targets_on_the_hardest_corners(variation):
    """docs/evaluation.md "Design for a real actuator": the final ride-path setting (c 10 kN s/m, f_r 1.5 Hz, full
    cancellation below it) meets every issue-18 margin target on the corners where its margins are smallest (damping
    x0.5: PM 51 deg) and on the heavily damped one, at the slowest and the fastest strut speed."""
    from dataclasses import replace

    from trailarm.study import margins as M
    from trailarm.study.evaluation.baselines import skyhook_cancellation
    from trailarm.study.margins.lti import PLANT_VARIATIONS
    from trailarm.study.margins.settings import analyse

    s = next(s for s in M.shipped_settings() if s.name == "vehicle front")
    s = replace(s, params=replace(s.params, mode="ride", ride_gain=10e3, ride_cutoff=1.5, ride_cancel=1.0,
                                  **skyhook_cancellation()))
    rows = analyse(s, strut_speeds=(0.05, 0.5), variations={variation: PLANT_VARIATIONS[variation]})
    for r in rows:
        assert r["misses"] == [], (variation, r["v_hat"], r["misses"])
