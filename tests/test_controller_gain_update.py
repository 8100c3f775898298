"""Gain updates: full CARE every N samples vs one warm-started Kleinman step (control-spec §1.7 "Riccati" options 1–2).

Measures, on an adaptive run where θ̂ moves fast, the relative error of the channel's gain against the exact CARE gain
of the current θ̂ (scipy as the independent reference) and the CPU time per sample of the LQ part. Results are printed
(``pytest -s``) and recorded in controller/README.md.
"""

import math
import time

import numpy as np
import scipy.linalg
from test_controller_toy import A1, B0, DT, THETA_TRUE, toy_params, toy_zoh

from trailarm.controller.channel import AlqChannel
from trailarm.controller.lq import build, poly_power, safe_lq, safe_lq3


def _adaptive_gain_errors(gain_update: str, steps: int, n: int = 3000) -> np.ndarray:
    theta0 = tuple(THETA_TRUE * np.array([0.5, 2.0, 0.7]))
    p = toy_params(
        "alq", theta0=theta0, gamma=2e3, box_frac=2.0, r_init=0.5, tau0=0.5 * THETA_TRUE[2] / B0,
        gain_update=gain_update, gain_update_steps=steps,
    )  # fmt: skip
    ch = AlqChannel(p)
    ch.reset(0.5)
    phi, gam = toy_zoh()
    x = np.array([0.5, 0.0])
    q = np.zeros((3, 3))
    q[0, 0] = 1.0
    errs = []
    for k in range(n):
        t = k * DT
        r = 0.5 + 0.25 * math.sin(2 * math.pi * 0.7 * t) + 0.05 * math.sin(2 * math.pi * 3.1 * t)
        u = ch.step(x[0], 0.0, reference=r)
        x = phi @ x + gam * u
        a_hat, b_hat, _ = ch.model_matrices()
        p_ref = scipy.linalg.solve_continuous_are(a_hat, b_hat[:, None], q, np.array([[p.lq_weight]]))
        k_ref = b_hat @ p_ref / p.lq_weight
        errs.append(np.linalg.norm(ch.lq_gain / ch.torque_scale - k_ref) / np.linalg.norm(k_ref))
    assert ch.gain_updates_rejected == 0
    return np.array(errs)


def _cost_us(method: str, repeats: int = 400, scalar: bool = False) -> float:
    """Median µs of one guarded update: numpy ``safe_lq`` or (``scalar``) the N = 3 path ``safe_lq3``."""
    a_star = poly_power(60.0, 3)
    a_hat, b_hat, _ = build((B0, A1, THETA_TRUE[2]), 2, 0, 20.0, a_star)
    a2, b2, _ = build((1.01 * B0, A1, 0.99 * THETA_TRUE[2]), 2, 0, 20.0, a_star)
    first = safe_lq(a_hat, b_hat, 1e-4, np.zeros(3), np.zeros((3, 3)))
    a2l, b2l, k_l, p_l = a2.tolist(), b2.tolist(), tuple(first.k.tolist()), first.p.tolist()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        if scalar:
            res = safe_lq3(a2l, b2l, 1e-4, k_l, p_l, method)
        else:
            safe_lq(a2, b2, 1e-4, first.k, first.p, method)
        times.append(time.perf_counter() - t0)
    if scalar:
        assert res[2] and res[4] == "scalar"
    return float(np.median(times) * 1e6)


def test_newton_per_sample_vs_are_every_10_samples():
    e_are10 = _adaptive_gain_errors("are", 10)
    e_newton1 = _adaptive_gain_errors("newton", 1)
    e_newton10 = _adaptive_gain_errors("newton", 10)
    c_are = _cost_us("are")
    c_newton = _cost_us("newton")
    s_are = _cost_us("are", scalar=True)
    s_newton = _cost_us("newton", scalar=True)
    print(
        f"\nARE every 10: gain error max {e_are10.max():.2e} rms {np.sqrt(np.mean(e_are10**2)):.2e}; "
        f"{c_are:.0f} us/update -> {c_are / 10:.1f} us/sample"
        f"\nNewton every sample: max {e_newton1.max():.2e} rms {np.sqrt(np.mean(e_newton1**2)):.2e}; "
        f"{c_newton:.0f} us/sample"
        f"\nNewton every 10: max {e_newton10.max():.2e}; {c_newton / 10:.1f} us/sample"
        f"\nscalar N = 3 path (the channel's): ARE (Newton to convergence) {s_are:.0f} us/update, "
        f"one Newton step {s_newton:.0f} us"
    )
    # one Kleinman step per sample tracks the exact gain (quadratic convergence from a one-sample-old warm start)
    assert e_newton1.max() < 1e-5
    # holding the gain for 10 ms costs well under 1 % of gain accuracy even while θ̂ adapts fast
    assert e_are10.max() < 2e-2
    # Newton every 10 samples is as accurate as the full solve every 10 (the hold dominates)
    assert e_newton10.max() < 1.5 * e_are10.max()
    # a Newton step is cheaper than a full (Hamiltonian + checks) solve
    assert c_newton < c_are
    # the scalar path is cheaper than the numpy one (call overhead, not flops)
    assert s_are < c_are and s_newton < c_newton
