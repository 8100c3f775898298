"""Issue 10 controller additions against independent references: the anchored reference's velocity estimate (zero DC
gain, the integral of the acceleration in band), the reference governor (the unsaturated command stays within the
headroom because the law is affine in r, not because of a clip), and the skyhook mode's strut-damping cancellation
(equal and opposite to the plant's own strut damping torque, plant.elements.strut_force)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trailarm.controller.channel import AlqChannel
from trailarm.controller.params import AlqParams
from trailarm.controller.reference import AnchoredReference
from trailarm.plant.elements import strut_force
from trailarm.plant.quarter_car import QuarterCar
from trailarm.plant.roads import make_road

DT = 1e-3


def test_velocity_estimate_has_zero_dc_gain_and_integrates_in_band():
    ref = AnchoredReference(0.25, 0.7, 0.45, velocity_gain=1.0, velocity_cutoff=0.2, anchor_cutoff=math.inf,
                            dt=DT)
    ref.reset(0.45)
    for _ in range(1000):  # offset from power-up: invisible
        ref.update(0.45, 0.5)
        assert ref.velocity == pytest.approx(0.0, abs=1e-12)
    peak = 0.0
    for _ in range(60000):  # offset that appears later: transient of b/(e w_v), then back to 0
        ref.update(0.45, 1.0)
        peak = max(peak, ref.velocity)
    w = 2 * math.pi * 0.2
    assert peak == pytest.approx(0.5 / (math.e * w), rel=0.02)
    assert abs(ref.velocity) < 1e-4
    # a 3 Hz acceleration A sin(w t): velocity amplitude A/w (in band), within the filters' phase/gain error
    ref.reset(0.45)
    A, wf = 1.0, 2 * math.pi * 3.0
    v = []
    for k in range(8000):
        ref.update(0.45, A * math.sin(wf * k * DT))
        v.append(ref.velocity)
    amp = 0.5 * (max(v[-2000:]) - min(v[-2000:]))
    assert amp == pytest.approx(A / wf, rel=0.03)


def _closed_loop_offset(params: AlqParams, offset: float, step_at: int | None, n: int = 12000):
    from trailarm.plant.realism import Realism

    qc = QuarterCar(realism=Realism(acc_bias=offset if step_at is None else 0.0))
    ch = AlqChannel(params)
    ch.reset(qc.arm_angle_meas)
    for k in range(n):
        acc = qc.acc_body_meas + (offset if step_at is not None and k >= step_at else 0.0)
        qc.step(k * DT, DT, ch.step(qc.arm_angle_meas, acc, qc.tau_applied))
    return qc, ch


@pytest.mark.parametrize("offset", [0.5, -0.5])
def test_constant_offset_leaves_no_static_torque_or_height_change(offset):
    p = AlqParams(reference_form="anchored", velocity_gain=1.0, velocity_cutoff=0.1, anchor_cutoff=0.1,
                  tau_max=5000.0)
    free = QuarterCar()
    for step_at in (None, 1000):  # offset from power-up, and appearing after 1 s (then decays)
        qc, ch = _closed_loop_offset(p, offset, step_at, n=25000)
        assert abs(qc.tau_applied) < 0.01 * 5000.0
        assert abs(qc.body_z - free.body_z) < 1e-3
    eq4 = AlqParams(k_ref=25.0, lpf_cutoff=0.2, lq_weight=1e-2, observer_pole=15.0, tau_max=5000.0)
    qc, ch = _closed_loop_offset(eq4, offset, None, n=8000)
    assert abs(qc.tau_applied) > 0.2 * 5000.0  # eq. 4 (paper form): the offset asks for static torque


def test_governor_keeps_the_unsaturated_command_within_the_headroom():
    qc = QuarterCar(road=make_road("bump", h=0.08, mode="time", speed=50 / 3.6))
    tau_max, head = 2000.0, 0.8
    p = AlqParams(reference_form="anchored", velocity_gain=8.0, tau_max=tau_max, headroom=head)
    ch = AlqChannel(p)
    ch.reset(qc.arm_angle)
    free = AlqChannel(AlqParams(reference_form="anchored", velocity_gain=8.0, tau_max=math.inf))
    qf = QuarterCar(road=make_road("bump", h=0.08, mode="time", speed=50 / 3.6))
    free.reset(qf.arm_angle)
    worst, demand = 0.0, 0.0
    for k in range(3000):
        tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied)
        worst = max(worst, abs(ch.tau_unsat))
        qc.step(k * DT, DT, tau)
        qf.step(k * DT, DT, free.step(qf.arm_angle, qf.acc_body, qf.tau_applied))
        demand = max(demand, abs(free.tau_unsat))
    assert demand > 3.0 * tau_max  # the ungoverned law would ask for much more
    assert worst <= head * tau_max * 1.02  # first order across interpolation segments


def test_skyhook_mode_cancels_the_plants_strut_damping_torque():
    qc = QuarterCar()
    geo, sd = qc.geometry, qc.strut_design
    a0 = qc.params.arm.a0
    ln, lever, _, _ = geo.strut(a0)
    p = AlqParams(mode="skyhook", skyhook_c=0.0, arm_length=qc.params.arm.L_a, strut_lever=lever, strut_c1=sd.c1,
                  strut_c2_bump=sd.c2_bump, strut_c2_reb=sd.c2_reb)
    ch = AlqChannel(p)
    ch.reset(a0)
    gas = strut_force(ln, 0.0, sd)[0]
    for rate in (-2.0, -0.3, 0.4, 1.5):
        plant_damping = (strut_force(ln, lever * rate, sd)[0] - gas) * lever  # torque of the damper on the arm
        assert ch.step(a0, 0.0, body_velocity=0.0, arm_rate=rate) == pytest.approx(-plant_damping, rel=1e-12)
    sky = AlqChannel(AlqParams(mode="skyhook", skyhook_c=2.0e4, arm_length=0.5, tau_max=1500.0))
    sky.reset(0.45)
    assert sky.step(0.45, 0.0, body_velocity=0.1) == pytest.approx(-2.0e4 * 0.1 * 0.5 * math.cos(0.45))
    assert sky.step(0.45, 0.0, body_velocity=1.0) == -1500.0
    with pytest.raises(ValueError, match="body_velocity"):
        sky.step(0.45, 0.0, body_velocity=math.nan)


def test_anchored_state_replays_bit_for_bit():
    p = AlqParams(reference_form="anchored", tau_max=3000.0)
    ch = AlqChannel(p)
    ch.reset(0.45)
    rng = np.random.default_rng(1)
    inputs = [(0.45 + 0.02 * rng.standard_normal(), rng.standard_normal()) for _ in range(400)]
    for y, a in inputs[:200]:
        ch.step(y, a)
    snap = ch.get_state()
    first = [ch.step(y, a) for y, a in inputs[200:]]
    ch.set_state(snap)
    assert [ch.step(y, a) for y, a in inputs[200:]] == first
