"""The §1.9 toy plant: [JL] Fig. 5/6 reference step, estimator convergence, FOH/ZOH, projection, adaptive sign check
(control-spec §7 items 3, 6, 7)."""

import math

import numpy as np
import pytest
import scipy.linalg

from trailarm.controller.channel import AlqChannel
from trailarm.controller.model import GradientEstimator, projection_bounds
from trailarm.controller.params import AlqParams

W0 = 6.0 * math.pi
A1 = 2.0 * 0.3 * W0
A0 = W0**2
B0 = 0.5 * A0
THETA_TRUE = np.array([B0, A1, A0])
DT = 1e-3


def toy_zoh():
    """Exact ZOH discretisation of y = b0/(s² + a1 s + a0) u (scipy, independent of the controller)."""
    a = np.array([[0.0, 1.0], [-A0, -A1]])
    b = np.array([0.0, B0])
    m = np.zeros((3, 3))
    m[:2, :2] = a * DT
    m[:2, 2] = b * DT
    e = scipy.linalg.expm(m)
    return e[:2, :2], e[:2, 2]


def toy_params(mode: str, **kw) -> AlqParams:
    base = dict(
        mode=mode, r_min=0.2, r_max=0.8, r_init=0.8, theta0=(B0, A1, A0), torque_scale=1.0, lq_weight=1e-4,
        q1=20.0, observer_pole=60.0, filter_pole=30.0, gamma=0.0, tau0=0.8 * A0 / B0,
    )  # fmt: skip
    base.update(kw)
    return AlqParams(**base)


def run_step_test(mode: str, t_end: float = 2.0, **kw):
    """Plant at rest at 0.8, reference 0.8 → 0.2 at t = 1 s given externally (no eq (4) influence)."""
    ch = AlqChannel(toy_params(mode, **kw))
    ch.reset(0.8, reference=0.8)
    phi, gam = toy_zoh()
    x = np.array([0.8, 0.0])
    ys, us = [], []
    for k in range(int(round(t_end / DT))):
        r = 0.8 if k * DT < 1.0 else 0.2
        u = ch.step(x[0], 0.0, reference=r)
        ys.append(x[0])
        us.append(u)
        x = phi @ x + gam * u
    return np.array(ys), np.array(us), ch


def test_reference_step_ordinary_vs_amended():
    """§7 item 6 / §1.9 item 3: ordinary ALQ undershoots to ≈ −0.10, amended to ≈ 0.153, both settle at 0.2."""
    y_ord, u_ord, _ = run_step_test("ordinary_alq")
    y_am, u_am, _ = run_step_test("alq")
    assert y_ord[1000:].min() == pytest.approx(-0.10, abs=0.02)
    assert y_am[1000:].min() == pytest.approx(0.153, abs=0.01)
    assert y_am[1000:].min() > y_ord[1000:].min() + 0.2
    assert abs(y_ord[-1] - 0.2) < 1e-6 and abs(y_am[-1] - 0.2) < 1e-6
    # spec: amended peak |u| larger (58 vs 34 normalised units)
    assert np.abs(u_am).max() == pytest.approx(58.0, rel=0.05)
    assert np.abs(u_ord).max() == pytest.approx(34.0, rel=0.05)
    # before the step both hold the operating point exactly (consistent initial states, §2.3)
    assert np.max(np.abs(y_am[:1000] - 0.8)) < 1e-12


def _multisine(n_steps: int, amp: float = 1.0, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    f = np.geomspace(0.5, 20.0, 12)
    ph = rng.uniform(0.0, 2.0 * math.pi, 12)
    t = np.arange(n_steps) * DT
    return amp * np.sin(2.0 * math.pi * np.outer(t, f) + ph).sum(axis=1)


def _run_estimator(foh: bool, t_end: float = 10.0, init=(0.5, 2.0, 0.7), b0_min_frac=0.1):
    theta0 = tuple(THETA_TRUE * np.asarray(init))
    lo, hi = projection_bounds(theta0, 0, 5.0, b0_min_frac)
    est = GradientEstimator(2, 0, theta0, 30.0, DT, 1e3, 1.0, lo, hi, foh=foh)
    est.reset(0.0, 0.0)
    phi, gam = toy_zoh()
    x = np.zeros(2)
    u = _multisine(int(round(t_end / DT)))
    u_prev = 0.0
    hist = []
    for k in range(u.size):
        est.propagate_u(u_prev)
        est.propagate_y(x[0])
        est.adapt(x[0])
        hist.append(list(est.theta))
        x = phi @ x + gam * u[k]
        u_prev = u[k]
    return np.array(hist), lo


def test_estimator_converges_with_foh_and_zoh_is_biased():
    """§7 item 7: FOH on y → max |θ̂/θ* − 1| < 1 % within 10 s (reference 0.12 % at 5 s); ZOH → ≈ 2.5 % bias on b0 and
    a0."""
    hist, _ = _run_estimator(foh=True)
    rel = np.abs(hist / THETA_TRUE - 1.0).max(axis=1)
    assert rel[-1] < 0.01
    assert rel[4999] < 0.005
    hist_z, _ = _run_estimator(foh=False)
    rel_z = hist_z[-1] / THETA_TRUE - 1.0
    assert rel_z[0] == pytest.approx(0.0245, abs=0.004)
    assert rel_z[2] == pytest.approx(0.0245, abs=0.004)


def test_projection_keeps_b0_above_bound():
    """§7 item 7: sgn(b0)·b̂0 ≥ b_min at all times, also when the data pull b̂0 below it."""
    hist, lo = _run_estimator(foh=True, t_end=4.0, init=(2.0, 1.0, 1.0), b0_min_frac=0.8)
    b_min = 0.8 * 2.0 * B0
    assert lo[0] == pytest.approx(b_min)
    assert np.all(hist[:, 0] >= b_min)
    assert np.any(hist[:, 0] == b_min)  # the bound is active (unconstrained it would converge to B0 < b_min)


def test_channel_estimator_open_loop_through_tau_applied():
    """Open-loop identification through the channel: passive mode, the measured applied torque drives the estimator
    (§1.6)."""
    theta0 = tuple(THETA_TRUE * np.array([0.5, 2.0, 0.7]))
    p = toy_params("passive", theta0=theta0, gamma=1e3, tau0=0.0, r_init=0.5, box_frac=3.0, b0_min_frac=0.1)
    ch = AlqChannel(p)
    ch.reset(0.5)
    phi, gam = toy_zoh()
    x = np.array([0.0, 0.0])
    u = _multisine(10000)
    u_prev = 0.0
    for k in range(u.size):
        cmd = ch.step(0.5 + x[0], 0.0, tau_applied=u_prev)
        assert cmd == 0.0
        x = phi @ x + gam * u[k]
        u_prev = u[k]
    assert np.max(np.abs(ch.theta_hat / THETA_TRUE - 1.0)) < 0.01


def test_adaptive_run_closed_loop_hurwitz_after_every_accepted_update():
    """§7 item 3: max Re eig(Â − B̂K̂c) < 0 after every accepted gain update of an adaptive run (§1.9 item 5 set-up)."""
    theta0 = tuple(THETA_TRUE * np.array([0.5, 2.0, 0.7]))
    p = toy_params("alq", theta0=theta0, gamma=2e3, box_frac=2.0, b0_min_frac=0.2, r_init=0.5, tau0=0.5 * A0 / B0)
    ch = AlqChannel(p)
    ch.reset(0.5)
    phi, gam = toy_zoh()
    x = np.array([0.5, 0.0])
    accepted = 0
    checked = 0
    n = 6000
    rng = np.random.default_rng(2)
    dither = 0.02 * rng.standard_normal(n)
    err = []
    for k in range(n):
        t = k * DT
        r = 0.5 + 0.25 * math.sin(2.0 * math.pi * 0.7 * t) + 0.05 * math.sin(2.0 * math.pi * 3.1 * t)
        u = ch.step(x[0], 0.0, reference=r) + dither[k]
        x = phi @ x + gam * u
        err.append(x[0] - r)
        if ch.gain_updates_accepted > accepted:
            accepted = ch.gain_updates_accepted
            a_hat, b_hat, _ = ch.model_matrices()
            k_c = ch.lq_gain / ch.torque_scale
            assert np.max(np.linalg.eigvals(a_hat - np.outer(b_hat, k_c)).real) < 0.0
            checked += 1
        # the estimate must actually move for the check to mean something
    assert checked >= 500
    assert np.max(np.abs(ch.theta_hat / np.asarray(theta0) - 1.0)) > 0.05
    assert np.sqrt(np.mean(np.square(err[2000:]))) < 0.03


def test_unrolled_estimator_equals_general_code_bitwise():
    """The n = 2, m = 0 unrolled filters and regressor perform the general code's operations in the same order."""
    theta0 = (0.5 * (6 * math.pi) ** 2, 2 * 0.3 * 6 * math.pi, (6 * math.pi) ** 2)
    lo, hi = projection_bounds(theta0, 0, 0.9, 0.2)
    ests = [GradientEstimator(2, 0, theta0, 30.0, DT, 1e5, 1.0, lo, hi, sigma0=0.1, dead_zone=1e-6) for _ in (0, 1)]
    ests[1]._n2 = ests[1]._n2m0 = False  # general branches
    for e in ests:
        e.reset(0.01, 0.0)
    rng = np.random.default_rng(4)
    for _ in range(500):
        u, y = rng.normal(), 0.05 * rng.normal()
        out = []
        for e in ests:
            e.propagate_u(u)
            e.propagate_y(y)
            out.append(e.adapt(y))
        assert out[0] == out[1]
        assert ests[0].theta == ests[1].theta and ests[0].xi_u == ests[1].xi_u and ests[0].xi_y == ests[1].xi_y
