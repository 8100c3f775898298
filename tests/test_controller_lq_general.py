"""The plain-float general-order LQ path (issue 18 item 2; controller/linalg.py ``*N``, controller/lq.py
``safe_lqN`` / ``care_lqN``): every kernel against an independent reference (numpy eigenvalues and characteristic
polynomials, scipy's Lyapunov and Riccati solvers, python-control's ``lqr``), the channel's closed-loop results
against the numpy path it replaces (Hamiltonian ``care``), and the N = 3 scalar kernels unchanged."""

import math

import control
import numpy as np
import pytest
import scipy.linalg

from trailarm.controller import linalg as L
from trailarm.controller.lq import LqGainScheduler, build, care_lqN, poly_power, safe_lq, safe_lqN


def _theta(rng, n, m):
    """A perturbed (each entry ×U(0.7, 1.3)) normalised model of order (n, m) of the quarter car's a/τ (the
    equation-error fit of controller/design.py; for (4, 2) its exact transfer function)."""

    th = np.array(_fit(n, m)) * rng.uniform(0.7, 1.3, size=n + m + 1)
    us = abs(th[-1] / th[m])
    return np.r_[th[: m + 1] * us, th[m + 1 :]]


_FITS: dict = {}


def _fit(n, m):
    from trailarm.controller.design import theta0_from_quarter_car

    if (n, m) not in _FITS:
        _FITS[n, m] = theta0_from_quarter_car(n=n, m=m, method="exact" if (n, m) == (4, 2) else "eqerr")
    return _FITS[n, m]


def _corner_n4():
    """The n = 4, m = 2 error system of the corner's exact a/τ (design.theta0_n4_from_quarter_car), normalised."""
    from trailarm.controller.design import theta0_from_quarter_car
    from trailarm.controller.params import AlqParams

    th = theta0_from_quarter_car(n=4, m=2, method="exact")
    us = AlqParams(theta0=th, n=4, m=2).resolved_torque_scale
    return tuple(x * us for x in th[:3]) + th[3:]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_charpoly_hurwitz_lyap_pd_against_numpy_and_scipy(n):
    rng = np.random.default_rng(40 + n)
    for _ in range(60):
        m = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-1.0, 2.0)
        ref = np.poly(m)
        np.testing.assert_allclose(L.charpolyN(m.tolist()), ref, rtol=1e-9, atol=1e-10 * np.max(np.abs(ref)))
        ev = np.linalg.eigvals(m).real
        margin = float(rng.uniform(0.0, 2.0))
        if abs(np.max(ev) + margin) > 1e-6 * (1.0 + np.max(np.abs(ev))):
            assert L.hurwitzN(m.tolist(), margin) == bool(np.max(ev) < -margin)
        a = m - np.eye(n) * (np.max(ev) + rng.uniform(0.5, 5.0))  # Hurwitz
        w = rng.normal(size=(n, n))
        w = w @ w.T
        p = np.array(L.lyapN(a.tolist(), w.tolist()))
        ps = scipy.linalg.solve_continuous_lyapunov(a.T, -w)
        assert np.max(np.abs(p - ps)) <= 1e-10 * np.max(np.abs(ps))
        assert L.pdN(p.tolist())
        lam = np.linalg.eigvalsh(p)
        assert not L.pdN((p - (lam[0] + 1e-3 * (lam[-1] - lam[0])) * np.eye(n) * 1.01).tolist())
    assert not L.hurwitzN([[math.nan] * n] * n) and not L.pdN([[math.nan] * n] * n)
    assert L.lyapN(np.zeros((n, n)).tolist(), np.eye(n).tolist()) is None  # singular: M and -M share eigenvalues


def test_general_kernels_equal_the_n3_kernels():
    """For N = 3 lyapN builds and eliminates the system of lyap3 (same bits); hurwitzN agrees with hurwitz3."""
    rng = np.random.default_rng(7)
    for _ in range(100):
        m = rng.normal(size=(3, 3)) * 20.0
        w = rng.normal(size=(3, 3))
        w = w + w.T
        assert L.lyap3(m.tolist(), w.tolist()) == tuple(tuple(r) for r in L.lyapN(m.tolist(), w.tolist()))
        margin = float(rng.uniform(0.0, 3.0))
        assert L.hurwitz3(m.tolist(), margin) == L.hurwitzN(m.tolist(), margin)


@pytest.mark.parametrize(("n", "m"), [(1, 0), (3, 0), (3, 1), (3, 2), (4, 0), (4, 1), (4, 2), (4, 3)])
def test_care_lqN_matches_scipy_and_python_control(n, m):
    """The plain-float design (Bass + Kleinman) equals scipy's CARE and control.lqr to <= 1e-10 relative."""
    rng = np.random.default_rng(200 + 10 * n + m)
    a_star = poly_power(15.0, n + 1)
    q = np.zeros((n + 1, n + 1))
    q[0, 0] = 1.0
    for lam in (1e-4, 1e-2, 1.0):
        for _ in range(5):
            a, b, _ = build(_theta(rng, n, m), n, m, 5.0, a_star)
            k, p, reason = care_lqN(a.tolist(), b.tolist(), lam, math.inf, 1e-6)
            assert reason == "ok"
            p_ref = scipy.linalg.solve_continuous_are(a, b[:, None], q, np.array([[lam]]))
            k_ref, _, _ = control.lqr(a, b[:, None], q, np.array([[lam]]))
            assert np.max(np.abs(np.array(p) - p_ref)) <= 1e-10 * np.max(np.abs(p_ref))
            assert np.max(np.abs(np.array(k) - k_ref[0])) <= 1e-10 * np.max(np.abs(k_ref))


def test_corner_n4_design_and_warm_update():
    """The hop-mode design model of issue 18: design, warm-started update (scalar path, ≤ 8 iterations) and the
    one-step Newton update agree with scipy; the numpy safe_lq gives the same gain to rounding."""
    a, b, _ = build(_corner_n4(), 4, 2, 5.0, poly_power(15.0, 5))
    q = np.zeros((5, 5))
    q[0, 0] = 1.0
    for lam in (1e-4, 1e-2, 1.0):
        p_ref = scipy.linalg.solve_continuous_are(a, b[:, None], q, np.array([[lam]]))
        k0, p0, reason = care_lqN(a.tolist(), b.tolist(), lam, math.inf, 1e-6)
        assert reason == "ok" and np.max(np.abs(np.array(p0) - p_ref)) <= 1e-10 * np.max(np.abs(p_ref))
        a2 = a.copy()
        a2[:4, 0] *= 1.02  # a 2 % model change: the warm start converges in the scalar path
        k, p, ok, reason, path = safe_lqN(a2.tolist(), b.tolist(), lam, k0, p0)
        p2 = scipy.linalg.solve_continuous_are(a2, b[:, None], q, np.array([[lam]]))
        assert ok and path == "scalar" and np.max(np.abs(np.array(p) - p2)) <= 1e-10 * np.max(np.abs(p2))
        res = safe_lq(a2, b, lam, np.array(k0), np.array(p0))
        assert res.accepted and np.max(np.abs(res.k - np.array(k))) <= 1e-10 * np.max(np.abs(res.k))


def test_safe_lqN_guards_and_fallback():
    a, b, _ = build(_corner_n4(), 4, 2, 5.0, poly_power(15.0, 5))
    a, b = a.tolist(), b.tolist()
    k0, p0, _ = care_lqN(a, b, 1e-2, math.inf, 1e-6)
    # gain bound: rejected by the full solve too, previous gain kept
    k, p, ok, reason, path = safe_lqN(a, b, 1e-2, k0, p0, gain_bound=1e-3 * math.sqrt(sum(x * x for x in k0)))
    assert not ok and reason == "gain bound exceeded" and path == "care" and k == k0 and p == p0
    # a destabilising warm start (Â − B̂k not Hurwitz) goes to the full plain-float design, which accepts
    bad = tuple(-10.0 * x for x in k0)
    k, p, ok, reason, path = safe_lqN(a, b, 1e-2, bad, p0)
    assert ok and path == "care" and np.allclose(k, k0, rtol=1e-10)
    # an unstabilisable pair (b = 0) is refused with the reason, never raises
    k, p, ok, reason, path = safe_lqN(a, [0.0] * 5, 1e-2, bad, p0)
    assert not ok and reason.startswith("solver failed") and k == bad


def test_scheduler_general_path_equals_the_numpy_path_in_the_channel(monkeypatch):
    """The n = 4, m = 2 channel (adapting, 3 s of random inputs): the plain-float path gives the closed-loop command
    of the numpy path (Hamiltonian care + numpy guards) to rounding, with every update on the scalar path."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.controller.design import theta0_from_quarter_car
    from trailarm.controller.params import AlqParams

    th = theta0_from_quarter_car(n=4, m=2, method="exact")
    params = AlqParams(theta0=th, n=4, m=2, lq_weight=1e-2, observer_pole=15.0, k_ref=25.0, lpf_cutoff=0.2,
                       gamma=1e4)

    def run(numpy_general):
        monkeypatch.setattr(LqGainScheduler, "numpy_general", numpy_general)
        ch = AlqChannel(params)
        ch.reset(0.45)
        rng = np.random.default_rng(3)
        out, th_hat = [], []
        for k in range(3000):
            out.append(ch.step(0.45 + 0.02 * math.sin(k * 0.01) + rng.normal(0.0, 1e-4), 2.0 * math.sin(k * 0.013)))
            th_hat.append(ch.theta_hat)
        return np.array(out), np.array(th_hat), ch

    a, tha, ca = run(False)
    b, thb, cb = run(True)
    assert ca._lq.accepted == cb._lq.accepted == 300 and ca._lq.last_path == "scalar"
    assert np.max(np.abs(tha[-1] - tha[0]) / np.abs(tha[0])) > 1e-4  # θ̂ moved: the updates solve new problems
    assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
    assert np.max(np.abs(a)) > 10.0
