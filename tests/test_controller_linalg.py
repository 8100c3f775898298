"""controller.linalg against scipy (control-spec §1.7 exact discretisation and Riccati options; §7 "expm/ZOH")."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

from trailarm.controller.linalg import care, care_residual, expm, foh, kleinman_step, lyap, max_real_eig, zoh


@pytest.mark.parametrize("scale", [1e-3, 0.3, 1.0, 7.0, 60.0])
def test_expm_matches_scipy(scale):
    rng = np.random.default_rng(int(scale * 1000))
    for n in (1, 2, 3, 5, 8):
        a = rng.normal(size=(n, n)) * scale
        ref = scipy.linalg.expm(a)
        assert np.max(np.abs(expm(a) - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


def test_expm_rejects_bad_input():
    with pytest.raises(ValueError):
        expm(np.ones((2, 3)))
    with pytest.raises(ValueError):
        expm(np.array([[np.nan]]))


def test_zoh_matches_cont2discrete_including_singular_a():
    dt = 1e-3
    # observer companion (Hurwitz) and a singular matrix (integrator) as used by the channel
    a_o = np.array([[-180.0, 1.0, 0.0], [-10800.0, 0.0, 1.0], [-216000.0, 0.0, 0.0]])
    a_sing = np.array([[0.0, 1.0], [0.0, 0.0]])
    for a in (a_o, a_sing):
        n = a.shape[0]
        b = np.eye(n)
        phi, gam = zoh(a, b, dt)
        ad, bd, *_ = scipy.signal.cont2discrete((a, b, np.eye(n), np.zeros((n, n))), dt, method="zoh")
        np.testing.assert_allclose(phi, ad, rtol=0, atol=1e-12 * np.max(np.abs(ad)))
        np.testing.assert_allclose(gam, bd, rtol=0, atol=1e-12 * np.max(np.abs(bd)))
    phi, g = zoh(a_o, np.array([1.0, 2.0, 3.0]), dt)
    assert g.shape == (3,)


def test_foh_is_exact_for_linear_input():
    """x' = A x + b v(t) with v linear over the step: Φ x0 + Γ0 v0 + Γ1 v1 equals a tight ODE solution."""
    a = np.array([[-60.0, -900.0], [1.0, 0.0]])
    b = np.array([1.0, 0.0])
    dt = 1e-3
    phi, g0, g1 = foh(a, b, dt)
    x0 = np.array([0.3, -0.002])
    v0, v1 = 0.7, -1.3

    def rhs(t, x):
        return a @ x + b * (v0 + (v1 - v0) * t / dt)

    sol = scipy.integrate.solve_ivp(rhs, (0.0, dt), x0, method="DOP853", rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(phi @ x0 + g0 * v0 + g1 * v1, sol.y[:, -1], rtol=1e-10, atol=1e-14)
    # a constant input reduces FOH to ZOH
    _, gz = zoh(a, b, dt)
    np.testing.assert_allclose(g0 + g1, gz, rtol=1e-13, atol=1e-18)


def test_lyap_matches_scipy():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 4)) - 4.0 * np.eye(4)
    w = rng.normal(size=(4, 4))
    w = w @ w.T
    p = lyap(a, w)
    ref = scipy.linalg.solve_continuous_lyapunov(a.T, -w)
    np.testing.assert_allclose(p, ref, rtol=1e-10, atol=1e-12)


def test_care_matches_scipy_and_kleinman_converges():
    rng = np.random.default_rng(11)
    for _ in range(20):
        n = int(rng.integers(2, 6))
        a = rng.normal(size=(n, n)) * 3.0
        b = rng.normal(size=n)
        q = np.zeros((n, n))
        q[0, 0] = 1.0
        q += 1e-3 * np.eye(n)
        r = float(10.0 ** rng.uniform(-4, 1))
        p = care(a, b, q, r)
        ref = scipy.linalg.solve_continuous_are(a, b[:, None], q, np.array([[r]]))
        np.testing.assert_allclose(p, ref, rtol=1e-8, atol=1e-10 * np.max(np.abs(ref)))
        assert np.linalg.norm(care_residual(a, b, q, r, p)) < 1e-8 * np.linalg.norm(p)
        # Newton from a perturbed stabilising gain converges quadratically to the same gain
        k_opt = b @ p / r
        k = 1.2 * k_opt
        if max_real_eig(a - np.outer(b, k)) < 0:
            errs = []
            for _ in range(6):
                k, _p = kleinman_step(a, b, q, r, k)
                errs.append(np.linalg.norm(k - k_opt) / np.linalg.norm(k_opt))
            assert errs[-1] < 1e-9


def test_care_raises_for_unstabilisable_pair():
    a = np.array([[1.0, 0.0], [0.0, -1.0]])
    b = np.array([0.0, 1.0])  # unstable mode uncontrollable
    q = np.eye(2)
    with pytest.raises(np.linalg.LinAlgError):
        care(a, b, q, 1.0)


# -- scalar 3×3 kernels (the per-update LQ path of the default n = 2 error system)


def test_lyap3_matches_scipy_and_detects_singular():
    from trailarm.controller.linalg import lyap3

    rng = np.random.default_rng(33)
    for _ in range(50):
        m = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-1, 3)
        w = rng.normal(size=(3, 3))
        w = w + w.T
        p = lyap3(m.tolist(), w.tolist())
        ref = scipy.linalg.solve_continuous_lyapunov(m.T, -w)
        assert np.max(np.abs(np.array(p) - ref)) <= 1e-9 * np.max(np.abs(ref))
    # M with eigenvalues ±1 (M and −M share an eigenvalue): singular system
    assert lyap3(((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -2.0)), np.eye(3).tolist()) is None
    assert lyap3(np.zeros((3, 3)).tolist(), np.eye(3).tolist()) is None


def test_hurwitz3_and_pd3_against_eigenvalues():
    from trailarm.controller.linalg import hurwitz3, pd3

    rng = np.random.default_rng(34)
    for i in range(400):
        m = rng.normal(size=(3, 3)) * 5.0 - rng.uniform(0.0, 6.0) * np.eye(3)
        margin = 0.0 if i % 2 else float(rng.uniform(0.0, 2.0))
        re = np.max(np.linalg.eigvals(m).real)
        if abs(re + margin) > 1e-9:
            assert hurwitz3(m.tolist(), margin) == (re < -margin)
        s = rng.normal(size=(3, 3))
        s = s + s.T + rng.uniform(-2.0, 4.0) * np.eye(3)
        lo = np.min(np.linalg.eigvalsh(s))
        if abs(lo) > 1e-9:
            assert pd3(s.tolist()) == (lo > 0.0)
    nan = float("nan")
    assert not hurwitz3(((nan, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)))
    assert not pd3(((nan, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))


def test_kleinman3_equals_kleinman_step():
    from trailarm.controller.linalg import kleinman3

    rng = np.random.default_rng(35)
    q = np.zeros((3, 3))
    q[0, 0] = 1.0
    for _ in range(20):
        a = rng.normal(size=(3, 3)) - 4.0 * np.eye(3)
        b = rng.normal(size=3)
        k = 0.1 * rng.normal(size=3)
        r = float(10 ** rng.uniform(-4, 0))
        k_ref, p_ref = kleinman_step(a, b, q, r, k)
        k3, p3 = kleinman3(a.tolist(), b.tolist(), 1.0, r, k.tolist())
        np.testing.assert_allclose(np.array(p3), p_ref, rtol=1e-10, atol=1e-12 * np.max(np.abs(p_ref)))
        np.testing.assert_allclose(k3, k_ref, rtol=1e-9, atol=1e-11 * np.max(np.abs(k_ref)))
