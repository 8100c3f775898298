"""In-process closed loop AlqChannel + nonlinear quarter car on the [JL] bump (eq (11), h = 0.04 m, 25 km/h, time).

Gauss–Seidel exchange: at t_k the controller reads the plant outputs (arm angle, body acceleration, applied torque over
[t_{k−1}, t_k)) and its command is held over [t_k, t_{k+1}). The body acceleration ``acc_body`` of the quarter car is
the eq (4) input. Default AlqParams (one parameter set, controller/README.md) against the same plant with zero torque
(mode "passive").
"""

import math

import numpy as np
import pytest

from trailarm.controller.channel import AlqChannel
from trailarm.controller.params import AlqParams
from trailarm.plant.params import QuarterCarParams
from trailarm.plant.quarter_car import QuarterCar
from trailarm.plant.roads import BumpRoad

DT = 1e-3
T_END = 6.0  # bump at 0–0.25 s, then 5.75 s of decay (control-spec §4.5: same window for both runs)


def closed_loop(mode: str, tau_max: float, plant_tau_max: float = math.inf) -> dict:
    plant_params = QuarterCarParams(tau_max=plant_tau_max)
    qc = QuarterCar(plant_params, road=BumpRoad(h=0.04), n_sub=1)
    params = AlqParams(mode=mode, tau_max=tau_max)
    ch = AlqChannel(params)
    ch.reset(qc.arm_angle)
    n = int(round(T_END / DT))
    out = {key: np.empty(n) for key in ("acc", "arm", "tau", "tau_app", "ref")}
    theta = np.empty((n, 3))
    for k in range(n):
        tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied)
        out["acc"][k] = qc.acc_body
        out["arm"][k] = qc.arm_angle
        out["tau"][k] = tau
        out["ref"][k] = ch.reference
        theta[k] = ch.theta_hat
        qc.step(k * DT, DT, tau)
        out["tau_app"][k] = qc.tau_applied
    out["theta"] = theta
    out["channel"] = ch
    return out


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.fixture(scope="module")
def passive():
    return closed_loop("passive", math.inf)


@pytest.mark.parametrize(("tau_max", "min_reduction"), [(math.inf, 0.55), (5e3, 0.30)])
def test_alq_reduces_body_acceleration(passive, tau_max, min_reduction):
    active = closed_loop("alq", tau_max, plant_tau_max=tau_max)
    p = AlqParams()
    a_rms, p_rms = rms(active["acc"]), rms(passive["acc"])
    reduction = 1.0 - a_rms / p_rms
    print(
        f"\ntau_max={tau_max:g}: body acc RMS passive {p_rms:.3f}, ALQ {a_rms:.3f} m/s^2 (-{100 * reduction:.1f} %); "
        f"peak {np.abs(passive['acc']).max():.2f} -> {np.abs(active['acc']).max():.2f} m/s^2; "
        f"|tau| max {np.abs(active['tau']).max():.0f} N m; "
        f"arm [{active['arm'].min():.3f}, {active['arm'].max():.3f}] rad"
    )
    assert reduction > min_reduction
    assert np.abs(active["acc"]).max() < np.abs(passive["acc"]).max()
    # torque limit: the command and the applied torque never exceed tau_max
    assert np.all(np.abs(active["tau"]) <= tau_max)
    assert np.all(np.abs(active["tau_app"]) <= tau_max)
    if math.isfinite(tau_max):
        assert np.abs(active["tau"]).max() == tau_max  # the limit is binding on this bump
    # the arm stays inside the reference range and so do the references
    assert p.r_min < active["arm"].min() and active["arm"].max() < p.r_max
    assert np.all((active["ref"] >= p.r_min) & (active["ref"] <= p.r_max))
    # θ̂ bounded by the projection box, everything finite, no rejected gain update, and the transient decays
    theta0 = np.asarray(p.theta0_resolved)
    assert np.all(np.isfinite(active["theta"]))
    assert np.all(np.abs(active["theta"] - theta0) <= p.box_frac * np.abs(theta0) * (1 + 1e-12))
    assert np.all(np.isfinite(active["tau"])) and np.all(np.isfinite(active["acc"]))
    ch = active["channel"]
    assert ch.gain_updates_rejected == 0 and ch.gain_updates_accepted == int(T_END / DT) // p.gain_update_steps
    assert rms(active["acc"][-2000:]) < rms(passive["acc"][-2000:])
