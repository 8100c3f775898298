"""Realism parameters of the plants (plant/realism.py, issue 10): each does what it says, against independent
references.

* a constant accelerometer bias shifts the measured accelerations by exactly the bias, the true (ride) outputs not at
  all;
* the first-order actuator lag: the torque applied over each step is the mean of the analytic step response
  ``1 - exp(-t/T)`` over that step (reference by numerical quadrature);
* a delay of n steps applies the command of n steps earlier; the rate limit ramps at rate_max;
* encoder quantisation and noise statistics; plant variations balance the weight (sum of tyre loads = m g cos(grade));
* the defaults leave every output bit-identical (the stored trajectories of test_reference_trajectories check the
  true outputs against the code before this change; here the measured outputs against the true ones).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from trailarm.plant.quarter_car import QuarterCar
from trailarm.plant.realism import Realism
from trailarm.plant.roads import make_road
from trailarm.plant.vehicle import Vehicle

H = 1e-3
V25 = 25 / 3.6
ROAD = dict(h=0.04, mode="time", speed=V25)


def _run_vehicle(realism=None, n=300, taus=None):
    v = Vehicle(road=make_road("bump", **ROAD), realism=realism)
    out = []
    for k in range(n):
        tau = taus[k] if taus is not None else [400.0 * math.sin(0.02 * k), -300.0, 200.0, 0.0]
        v.step(k * H, H, tau)
        out.append(dict(v.outputs))
    return out


def test_defaults_measured_equal_true_and_explicit_defaults_bit_identical():
    a = _run_vehicle(None, n=200)
    b = _run_vehicle(Realism(), n=200)
    assert a == b
    for o in a:
        assert o["a_meas_FL"] == o["a_FL"] and o["a_meas_MR"] == o["a_MR"]
        assert o["acc_meas_driver"] == o["acc_driver"] and o["acc_meas_hull_mid"] == o["acc_hull_mid"]


def test_bias_shifts_measured_acceleration_by_exactly_the_bias_and_leaves_ride_outputs_true():
    nominal = _run_vehicle(None, n=300)
    biased = _run_vehicle(Realism(acc_bias=0.3), n=300)
    for o, b in zip(nominal, biased, strict=True):
        assert b["acc_meas_driver"] - o["acc_driver"] == pytest.approx(0.3, abs=1e-12)
        assert b["acc_meas_hull_mid"] - o["acc_hull_mid"] == pytest.approx(0.3, abs=1e-12)
        for name in ("acc_driver", "acc_heave", "acc_pitch", "heave", "a_FL", "tau_app_FL"):
            assert b[name] == o[name], name  # open loop: the plant itself is unchanged
    qn, qb = QuarterCar(), QuarterCar(realism=Realism(acc_bias=-0.5))
    for k in range(100):
        qn.step(k * H, H, 50.0 * k)
        qb.step(k * H, H, 50.0 * k)
        assert qb.acc_body == qn.acc_body
        assert qb.acc_body_meas - qn.acc_body == pytest.approx(-0.5, abs=1e-12)


@pytest.mark.parametrize("lag", [0.005, 0.03])
def test_actuator_lag_applies_the_step_mean_of_the_analytic_first_order_response(lag):
    u = 1000.0
    q = QuarterCar(realism=Realism(actuator_lag=lag))
    applied = []
    for k in range(80):
        q.step(k * H, H, u)
        applied.append(q.tau_applied)
    for k, tau in enumerate(applied):
        mean, _ = quad(lambda t: u * (1.0 - math.exp(-t / lag)), k * H, (k + 1) * H)
        assert tau == pytest.approx(mean / H, rel=1e-9, abs=1e-9)
    v = Vehicle(realism=Realism(actuator_lag=lag))
    v.step(0.0, H, [u, -u, 0.0, 0.0])
    first, _ = quad(lambda t: u * (1.0 - math.exp(-t / lag)), 0.0, H)
    assert v.outputs["tau_app_FL"] == pytest.approx(first / H, rel=1e-9)
    assert v.outputs["tau_app_FR"] == pytest.approx(-first / H, rel=1e-9)


@pytest.mark.parametrize("n_delay", [1, 3])
def test_actuator_delay_of_n_steps(n_delay):
    rng = np.random.default_rng(7)
    cmds = [list(rng.uniform(-3000.0, 3000.0, 4)) for _ in range(40)]
    v = Vehicle(realism=Realism(actuator_delay=n_delay * H))
    for k, c in enumerate(cmds):
        v.step(k * H, H, c)
        expect = cmds[k - n_delay] if k >= n_delay else [0.0] * 4
        assert [v.outputs[f"tau_app_{c_}"] for c_ in ("FL", "FR", "ML", "MR")] == expect
    with pytest.raises(ValueError, match="actuator_delay"):
        Vehicle(realism=Realism(actuator_delay=1.5e-3)).step(0.0, H, [0.0] * 4)


def test_rate_limit_ramps_at_rate_max():
    q = QuarterCar(realism=Realism(actuator_rate_max=2.0e5))  # 200 N.m per step
    for k in range(8):
        q.step(k * H, H, 1000.0)
        expect = min(1000.0, 200.0 * k + 100.0) if k < 5 else 1000.0  # mean of the ramp over the step
        assert q.tau_applied == pytest.approx(expect if k < 5 else 1000.0, abs=1e-9)


def test_angle_quantisation_and_noise_statistics_and_seed():
    res = 1e-3
    out = _run_vehicle(Realism(angle_resolution=res, acc_noise_rms=0.02, sensor_seed=3), n=2000)
    a = np.array([o["a_FL"] for o in out])
    am = np.array([o["a_meas_FL"] for o in out])
    assert np.all(np.abs(am - a) <= 0.5 * res + 1e-15)
    assert np.allclose(am / res, np.round(am / res), atol=1e-9)
    e = np.array([o["acc_meas_driver"] - o["acc_driver"] for o in out])
    e2 = np.array([o["acc_meas_hull_mid"] - o["acc_hull_mid"] for o in out])
    assert 0.018 < np.std(e) < 0.022 and abs(np.mean(e)) < 0.002
    assert abs(np.corrcoef(e, e2)[0, 1]) < 0.1  # independent sensors
    again = _run_vehicle(Realism(angle_resolution=res, acc_noise_rms=0.02, sensor_seed=3), n=50)
    other = _run_vehicle(Realism(angle_resolution=res, acc_noise_rms=0.02, sensor_seed=4), n=50)
    assert again == out[:50]
    assert other[10]["acc_meas_driver"] != out[10]["acc_meas_driver"]


@pytest.mark.parametrize("realism", [
    Realism(payload_mass=3390.0, payload_x=0.5),
    Realism(payload_mass=2000.0, payload_x=-0.5, gas_precharge_scale=1.2, tyre_stiffness_scale=0.8),
    Realism(road_grade=0.1),
])
def test_varied_plant_starts_at_its_static_equilibrium_and_carries_its_weight(realism):
    nominal = Vehicle()
    v = Vehicle(realism=realism)
    p = v.params
    loads = [v.outputs[f"tyre_{c}"] for c in ("FL", "FR", "ML", "MR", "RL", "RR")]
    weight = p.m_total * p.g * math.cos(realism.road_grade)
    assert sum(loads) == pytest.approx(weight, rel=1e-9)  # vertical balance, independent of the solver
    assert v.static_residual() < 1e-8
    front = v.outputs["tyre_FL"] - nominal.outputs["tyre_FL"]
    rear = v.outputs["tyre_RL"] - nominal.outputs["tyre_RL"]
    if realism.road_grade > 0.0:
        assert rear > 0.0 > front  # climbing: load transfer to the rear
    elif realism.payload_x > 0.0:
        assert front > rear  # payload ahead of the CG loads the front more
    v.step(0.0, H, [0.0] * 4)
    assert abs(v.outputs["acc_heave"]) < 1e-6


def test_grade_term_of_the_accelerometer():
    g = 9.81
    gamma = 0.1
    v = Vehicle(realism=Realism(road_grade=gamma))
    o = v.outputs
    expect = o["acc_driver"] + g * (math.cos(gamma) - 1.0) + g * math.sin(gamma) * o["pitch"]
    assert o["acc_meas_driver"] == pytest.approx(expect, abs=1e-12)


def test_damping_scale_scales_every_damper():
    v = Vehicle(realism=Realism(damping_scale=2.0))
    n = Vehicle()
    assert v.design.strut_front.c2_bump == 2.0 * n.design.strut_front.c2_bump
    assert v.design.strut_mid.c1 == 2.0 * n.design.strut_mid.c1
    assert v.params.rear.c_r_reb == 2.0 * n.params.rear.c_r_reb
    assert v.q0.tolist() == n.q0.tolist()  # damping does not move the static state


@pytest.mark.parametrize("kw, field", [({"acc_noise_rms": -1.0}, "acc_noise_rms"), ({"damping_scale": 0.0},
                                       "damping_scale"), ({"sensor_seed": -2}, "sensor_seed"),
                                      ({"actuator_rate_max": 0.0}, "actuator_rate_max"),
                                      ({"road_grade": math.nan}, "road_grade")])
def test_bad_realism_values_name_the_field(kw, field):
    with pytest.raises(ValueError, match=f"Realism.{field}"):
        Realism(**kw)
