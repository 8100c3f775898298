"""Certainty-equivalence realisation and LQ gain (control-spec §1.2–§1.5, §7 items 1–3)."""

import math

import control
import numpy as np
import pytest
import scipy.linalg

from trailarm.controller.lq import LqGainScheduler, build, e_system_vectors, poly_power, safe_lq


def _random_theta(rng, n, m):
    b = rng.uniform(0.2, 3.0, size=m + 1) * rng.choice([-1.0, 1.0])
    a = rng.uniform(-5.0, 50.0, size=n)
    return np.r_[b, a]


@pytest.mark.parametrize(("n", "m"), [(2, 0), (2, 1), (3, 1), (4, 2)])
def test_realisation_charpoly_and_transfer_function(n, m):
    """§7 item 1: char poly of Â − K̂oCᵀ is A_o* (1e-9), and C(sI − Â)⁻¹B̂ = ẐpQ1/(R̂pQm) at 5 frequencies."""
    rng = np.random.default_rng(100 + 10 * n + m)
    q1 = 20.0
    big_n = n + 1
    a_star = poly_power(60.0, big_n)
    target = np.r_[1.0, a_star]
    for _ in range(10):
        th = _random_theta(rng, n, m)
        a_hat, b_hat, k_o = build(th, n, m, q1, a_star)
        c = np.zeros(big_n)
        c[0] = 1.0
        cp = np.poly(a_hat - np.outer(k_o, c))
        np.testing.assert_allclose(cp, target, rtol=1e-9)
        zp = th[: m + 1]
        rp = np.r_[1.0, th[m + 1 :]]
        for w in (0.5, 3.0, 10.0, 50.0, 200.0):
            s = 1j * w
            g_ss = c @ np.linalg.solve(s * np.eye(big_n) - a_hat, b_hat)
            g_tf = np.polyval(zp, s) * (s + q1) / (np.polyval(rp, s) * s)
            assert abs(g_ss - g_tf) <= 1e-9 * abs(g_tf)


def test_worked_default_n2_m0():
    """§1.5 worked default: B̂ = [0, b0, b0 q1], K̂o = [α2 − a1, α1 − a0, α0]."""
    a_star = poly_power(60.0, 3)
    b_hat, k_o = e_system_vectors((2.0, 3.0, 5.0), 2, 0, 20.0, a_star)
    assert b_hat == (0.0, 2.0, 40.0)
    assert k_o == (a_star[0] - 3.0, a_star[1] - 5.0, a_star[2])
    a_hat, _, _ = build((2.0, 3.0, 5.0), 2, 0, 20.0, a_star)
    np.testing.assert_array_equal(a_hat, [[-3.0, 1.0, 0.0], [-5.0, 0.0, 1.0], [0.0, 0.0, 0.0]])


def _solve(th, lam, n=2, m=0, q1=20.0):
    a_star = poly_power(60.0, n + 1)
    a_hat, b_hat, _ = build(th, n, m, q1, a_star)
    big_n = n + 1
    res = safe_lq(a_hat, b_hat, lam, np.zeros(big_n), np.zeros((big_n, big_n)), "are")
    return a_hat, b_hat, res


def test_lq_residual_pd_chang_letov_and_python_control():
    """§7 item 2 on the §1.9 toy model and random models; reference: control.lqr and scipy.solve_continuous_are."""
    w0 = 6.0 * math.pi
    toy = (0.5 * w0**2, 2 * 0.3 * w0, w0**2)
    rng = np.random.default_rng(7)
    cases = [(toy, 1e-4)] + [(tuple(_random_theta(rng, 2, 0)), float(10 ** rng.uniform(-5, 0))) for _ in range(10)]
    for th, lam in cases:
        a_hat, b_hat, res = _solve(th, lam)
        assert res.accepted, res.reason
        p, k = res.p, res.k
        c = np.array([1.0, 0.0, 0.0])
        resid = a_hat.T @ p + p @ a_hat - np.outer(p @ b_hat, p @ b_hat) / lam + np.outer(c, c)
        assert np.linalg.norm(resid) < 1e-8 * np.linalg.norm(p)
        assert np.min(np.linalg.eigvalsh(p)) > 0.0
        # independent references
        k_ctl, _, _ = control.lqr(a_hat, b_hat[:, None], np.outer(c, c), np.array([[lam]]))
        np.testing.assert_allclose(k, np.ravel(k_ctl), rtol=1e-7)
        p_sp = scipy.linalg.solve_continuous_are(a_hat, b_hat[:, None], np.outer(c, c), np.array([[lam]]))
        np.testing.assert_allclose(p, p_sp, rtol=1e-7, atol=1e-12 * np.max(np.abs(p_sp)))
        # Chang–Letov: eig(Â − B̂K) = stable roots of R R~ + λ⁻¹ Z Z~, R = RpQm, Z = ZpQ1
        r_poly = np.polymul(np.r_[1.0, th[1:]], [1.0, 0.0])
        z_poly = np.polymul([th[0]], [1.0, 20.0])

        def mirror(poly):
            deg = len(poly) - 1
            return np.array([cf * (-1) ** (deg - i) for i, cf in enumerate(poly)])

        rl = np.polyadd(np.polymul(r_poly, mirror(r_poly)), np.polymul(z_poly, mirror(z_poly)) / lam)
        roots = np.roots(rl)
        stable = np.sort_complex(roots[roots.real < 0])
        eig = np.sort_complex(np.linalg.eigvals(a_hat - np.outer(b_hat, k)))
        np.testing.assert_allclose(eig, stable, rtol=1e-6)


def test_toy_closed_loop_lq_poles_match_spec():
    """§1.7: toy plant, λ = 1e-4, Q1 = s + 20 → LQ poles ≈ −93 ± 96j and −20."""
    w0 = 6.0 * math.pi
    a_hat, b_hat, res = _solve((0.5 * w0**2, 2 * 0.3 * w0, w0**2), 1e-4)
    eig = np.sort_complex(np.linalg.eigvals(a_hat - np.outer(b_hat, res.k)))
    assert abs(eig[0] - (-93 - 96j)) < 1.5 and abs(eig[1] - (-93 + 96j)) < 1.5
    assert abs(eig[2] + 20.0) < 0.5


def test_safe_lq_guards_keep_previous_gain():
    a_star = poly_power(60.0, 3)
    a_good, b_good, _ = build((100.0, 10.0, 300.0), 2, 0, 20.0, a_star)
    good = safe_lq(a_good, b_good, 1e-3, np.zeros(3), np.zeros((3, 3)))
    assert good.accepted
    # b0 = 0: (Â, B̂) not stabilisable (B̂ = 0, integrator pole at 0) -> rejected, previous gain returned
    a_bad, b_bad, _ = build((0.0, 10.0, 300.0), 2, 0, 20.0, a_star)
    bad = safe_lq(a_bad, b_bad, 1e-3, good.k, good.p)
    assert not bad.accepted
    assert bad.k is good.k
    # gain bound
    bound = safe_lq(a_good, b_good, 1e-3, good.k, good.p, gain_bound=1e-3 * np.linalg.norm(good.k))
    assert not bound.accepted and bound.reason == "gain bound exceeded"
    # Newton from a non-stabilising warm start falls back to the full solve
    newton = safe_lq(a_good, b_good, 1e-3, -good.k, good.p, method="newton")
    assert newton.accepted
    np.testing.assert_allclose(newton.k, good.k, rtol=1e-9)
    with pytest.raises(ValueError):
        safe_lq(a_good, b_good, 1e-3, good.k, good.p, method="schur")


def test_scheduler_counts_and_state_roundtrip():
    a_star = poly_power(60.0, 3)
    a_hat, b_hat, _ = build((100.0, 10.0, 300.0), 2, 0, 20.0, a_star)
    sch = LqGainScheduler(1e-3, "newton", 1, math.inf, 1e-6)
    sch.initialise(a_hat, b_hat)
    st = sch.get_state()
    a2, b2, _ = build((110.0, 11.0, 290.0), 2, 0, 20.0, a_star)
    assert sch.update(a2, b2)
    a0, b0, _ = build((0.0, 11.0, 290.0), 2, 0, 20.0, a_star)
    assert not sch.update(a0, b0)
    assert (sch.accepted, sch.rejected) == (1, 1)
    sch.set_state(st)
    assert (sch.accepted, sch.rejected) == (0, 0)
    with pytest.raises(ValueError):
        LqGainScheduler(1e-3, "are", 1, math.inf, 1e-6).initialise(a0, b0)


# -- scalar (numpy-free) LQ path for N = 3: warm-started Kleinman iterations, Routh–Hurwitz / minor guards


def _numpy_care_gain(a_hat, b_hat, lam):
    res = safe_lq(a_hat, b_hat, lam, np.zeros(3), np.zeros((3, 3)), "are")
    assert res.accepted, res.reason
    return res


def test_scalar_path_matches_care_scipy_and_control():
    """safe_lq3 from a warm start (gain of a perturbed model) = numpy care() = scipy / control.lqr to ~1e-10."""
    from trailarm.controller.lq import safe_lq3

    rng = np.random.default_rng(11)
    w0 = 6.0 * math.pi
    a_star = poly_power(60.0, 3)
    cases = [((0.5 * w0**2, 2 * 0.3 * w0, w0**2), 1e-4), ((2.9226e-3 * 42e3, 7.182, 123.74), 1e-4)]
    cases += [(tuple(_random_theta(rng, 2, 0)), float(10 ** rng.uniform(-5, 0))) for _ in range(20)]
    c = np.array([1.0, 0.0, 0.0])
    for th, lam in cases:
        a_hat, b_hat, _ = build(th, 2, 0, 20.0, a_star)
        th_warm = np.asarray(th) * (1.0 + 0.02 * rng.normal(size=3))
        a_w, b_w, _ = build(th_warm, 2, 0, 20.0, a_star)
        warm = _numpy_care_gain(a_w, b_w, lam)
        k, p, ok, reason, path = safe_lq3(a_hat.tolist(), b_hat.tolist(), lam, tuple(warm.k.tolist()), warm.p.tolist())
        assert ok and reason == "ok" and path == "scalar"
        k, p = np.array(k), np.array(p)
        resid = a_hat.T @ p + p @ a_hat - np.outer(p @ b_hat, p @ b_hat) / lam + np.outer(c, c)
        assert np.linalg.norm(resid) < 1e-8 * np.linalg.norm(p)
        ref = _numpy_care_gain(a_hat, b_hat, lam)
        np.testing.assert_allclose(k, ref.k, rtol=1e-10)
        np.testing.assert_allclose(p, ref.p, rtol=1e-10, atol=1e-13 * np.max(np.abs(ref.p)))
        p_sp = scipy.linalg.solve_continuous_are(a_hat, b_hat[:, None], np.outer(c, c), np.array([[lam]]))
        np.testing.assert_allclose(p, p_sp, rtol=1e-9, atol=1e-12 * np.max(np.abs(p_sp)))
        k_ctl, _, _ = control.lqr(a_hat, b_hat[:, None], np.outer(c, c), np.array([[lam]]))
        np.testing.assert_allclose(k, np.ravel(k_ctl), rtol=1e-9)


def test_scalar_path_fallbacks_and_guards():
    """Non-stabilising warm start / non-convergence → full CARE; failed guards keep the previous gain."""
    from trailarm.controller.lq import safe_lq3

    a_star = poly_power(60.0, 3)
    a_good, b_good, _ = build((100.0, 10.0, 300.0), 2, 0, 20.0, a_star)
    good = _numpy_care_gain(a_good, b_good, 1e-3)
    a_l, b_l = a_good.tolist(), b_good.tolist()
    k_good, p_good = tuple(good.k.tolist()), good.p.tolist()
    # warm start −K is not stabilising (Routh–Hurwitz) → the numpy care() fallback fires, same gain
    k, _, ok, _, path = safe_lq3(a_l, b_l, 1e-3, tuple(-x for x in k_good), p_good)
    assert ok and path == "care"
    np.testing.assert_allclose(k, good.k, rtol=1e-12)
    # zero warm start: A itself has an integrator pole → not Hurwitz → fallback
    assert safe_lq3(a_l, b_l, 1e-3, (0.0, 0.0, 0.0), p_good)[4] == "care"
    # Newton not converged within max_iter → fallback to the full solve
    a2, b2, _ = build((150.0, 20.0, 200.0), 2, 0, 20.0, a_star)
    k, _, ok, _, path = safe_lq3(a2.tolist(), b2.tolist(), 1e-3, k_good, p_good, max_iter=1)
    assert ok and path == "care"
    np.testing.assert_allclose(k, _numpy_care_gain(a2, b2, 1e-3).k, rtol=1e-12)
    k_it, _, ok, _, path = safe_lq3(a2.tolist(), b2.tolist(), 1e-3, k_good, p_good)
    assert ok and path == "scalar"
    np.testing.assert_allclose(k_it, k, rtol=1e-10)
    # b0 = 0: not stabilisable → rejected, previous gain object returned
    a_bad, b_bad, _ = build((0.0, 10.0, 300.0), 2, 0, 20.0, a_star)
    k, p, ok, reason, _ = safe_lq3(a_bad.tolist(), b_bad.tolist(), 1e-3, k_good, p_good)
    assert not ok and k is k_good and p is p_good and reason != "ok"
    # gain bound (scalar result fails the guard → full solve → same rejection reason as safe_lq)
    bound = 1e-3 * math.sqrt(sum(x * x for x in k_good))
    k, _, ok, reason, _ = safe_lq3(a_l, b_l, 1e-3, k_good, p_good, gain_bound=bound)
    assert not ok and reason == "gain bound exceeded" and k is k_good
    # stability margin larger than the slowest LQ pole → "closed loop not Hurwitz"
    slow = float(-np.max(np.linalg.eigvals(a_good - np.outer(b_good, good.k)).real))
    _, _, ok, reason, _ = safe_lq3(a_l, b_l, 1e-3, k_good, p_good, margin=1.01 * slow)
    assert not ok and reason == "closed loop not Hurwitz"
    assert safe_lq3(a_l, b_l, 1e-3, k_good, p_good, margin=0.99 * slow)[2]
    # one Kleinman step ("newton") = numpy kleinman_step
    from trailarm.controller.linalg import kleinman_step

    q = np.zeros((3, 3))
    q[0, 0] = 1.0
    k, _, ok, _, path = safe_lq3(a2.tolist(), b2.tolist(), 1e-3, k_good, p_good, method="newton")
    assert ok and path == "scalar"
    np.testing.assert_allclose(k, kleinman_step(a2, b2, q, 1e-3, good.k)[0], rtol=1e-10)
    with pytest.raises(ValueError):
        safe_lq3(a_l, b_l, 1e-3, k_good, p_good, method="schur")


def test_scheduler_scalar_path_agrees_with_numpy_path():
    """LqGainScheduler (N = 3 → scalar) vs safe_lq on numpy arrays along a drifting θ̂; state round trip is exact."""
    a_star = poly_power(30.0, 3)
    th0 = np.array([123.0, 7.182, 123.74])
    sch = LqGainScheduler(1e-4, "are", 10, math.inf, 1e-6)
    a0, b0, _ = build(th0, 2, 0, 5.0, a_star)
    sch.initialise(a0, b0)
    st = sch.get_state()
    rng = np.random.default_rng(5)
    th = th0.copy()
    for _ in range(30):
        th = th * (1.0 + 0.01 * rng.normal(size=3))
        a_hat, b_hat, _ = build(th, 2, 0, 5.0, a_star)
        assert sch.update(a_hat, b_hat) and sch.last_path == "scalar"
        ref = _numpy_care_gain(a_hat, b_hat, 1e-4)
        np.testing.assert_allclose(sch.k, ref.k, rtol=1e-10)
        np.testing.assert_allclose(sch.p, ref.p, rtol=1e-10, atol=1e-13 * np.max(np.abs(ref.p)))
    st2 = sch.get_state()
    sch.set_state(st)
    sch.set_state(st2)
    assert sch.k_list == st2["k_list"] and np.array_equal(sch.p, st2["p"])
