"""Observer bank, eq (2)–(3) interpolation and the reference calculator (control-spec §2, §3, §7 items 4–5)."""

import math

import numpy as np
import pytest
import scipy.linalg

from trailarm.controller.lq import e_system_vectors, poly_power
from trailarm.controller.observer import ObserverBank, steady_state_direction
from trailarm.controller.reference import ReferenceCalculator

DT = 1e-3
R_MIN, R_MAX = 0.2, 0.8
R_MID = 0.5 * (R_MIN + R_MAX)


def _independent_discretisation(a_star):
    """Φ_o, Γ_o from scipy (independent of controller.linalg)."""
    n = len(a_star)
    a_o = np.zeros((n, n))
    a_o[:, 0] = -np.asarray(a_star)
    a_o[: n - 1, 1:] = np.eye(n - 1)
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = a_o * DT
    m[:n, n:] = np.eye(n) * DT
    e = scipy.linalg.expm(m)
    return a_o, e[:n, :n], e[:n, n:]


def test_observer_matrix_is_constant_companion_of_a_star():
    a_star = poly_power(60.0, 3)
    bank = ObserverBank(a_star, DT, R_MIN, R_MAX)
    np.testing.assert_allclose(np.poly(bank.a_o), np.r_[1.0, a_star], rtol=1e-12)
    _, phi, gam = _independent_discretisation(a_star)
    np.testing.assert_allclose(bank.phi_o, phi, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(bank.gamma_o, gam, rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("r_star", [R_MIN, 0.3 * R_MIN + 0.7 * R_MID, R_MID, R_MAX, 0.71])
def test_interpolation_equals_dedicated_observer(r_star):
    """§7 item 4: F(X; r*) = observer run with constant r* (< 1e-12), random ū, y and time-varying θ̂, zero initial
    states."""
    rng = np.random.default_rng(42)
    a_star = poly_power(60.0, 3)
    bank = ObserverBank(a_star, DT, R_MIN, R_MAX)
    _, phi, gam = _independent_discretisation(a_star)
    x_ref = np.zeros(3)
    for _ in range(3000):
        theta = (rng.uniform(50, 200), rng.uniform(1, 30), rng.uniform(100, 2000))
        b_hat, k_o = e_system_vectors(theta, 2, 0, 20.0, a_star)
        u_bar, y = rng.normal(), rng.uniform(0.0, 1.0)
        bank.propagate(u_bar, y, 0.5, b_hat, k_o)
        x_ref = phi @ x_ref + gam @ (np.asarray(b_hat) * u_bar + np.asarray(k_o) * (y - r_star))
    f = np.asarray(bank.interpolate(r_star))
    assert np.max(np.abs(f - x_ref)) < 1e-12 * max(1.0, np.max(np.abs(x_ref)))


def test_interpolation_branches_and_clamp():
    bank = ObserverBank(poly_power(60.0, 3), DT, R_MIN, R_MAX)
    bank.x = [[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [-1.0, -4.0, 5.0]]
    np.testing.assert_allclose(bank.interpolate(R_MIN), bank.x[0])
    np.testing.assert_allclose(bank.interpolate(R_MID), bank.x[1])
    np.testing.assert_allclose(bank.interpolate(R_MAX), bank.x[2])
    np.testing.assert_allclose(bank.interpolate(-5.0), bank.x[0])  # clamped
    np.testing.assert_allclose(bank.interpolate(9.0), bank.x[2])
    np.testing.assert_allclose(bank.interpolate(0.35), 0.5 * np.asarray(bank.x[0]))  # x1 (r_mid − r)/(r_mid − r_min)
    bank.switch_reference(0.65)
    np.testing.assert_allclose(bank.x_hat, 0.5 * np.asarray(bank.x[2]))


def test_steady_offset_equals_v_times_range():
    """§7 item 5: constant θ̂ ⇒ X_min − X_max → v(θ̂)(r_max − r_min), v = [1, a1, a0] (§2.3 Corollary 3)."""
    rng = np.random.default_rng(5)
    a_star = poly_power(60.0, 3)
    theta = (150.0, 11.3, 1421.0)
    b_hat, k_o = e_system_vectors(theta, 2, 0, 20.0, a_star)
    bank = ObserverBank(a_star, DT, R_MIN, R_MAX)
    for _ in range(2000):
        bank.propagate(rng.normal(), rng.uniform(0, 1), 0.4, b_hat, k_o)
    diff = np.asarray(bank.x[0]) - np.asarray(bank.x[2])
    v = np.asarray(steady_state_direction(theta, 2, 0))
    np.testing.assert_allclose(diff, v * (R_MAX - R_MIN), rtol=1e-9)


def test_reset_is_a_steady_state_for_a_plant_at_rest():
    """§2.3: X_j(0) = v(y0 − r_j) with ū = 0 and y ≡ y0 stays put (A_o v = −K̂o)."""
    a_star = poly_power(30.0, 3)
    theta = (123.7, 7.18, 123.7)
    b_hat, k_o = e_system_vectors(theta, 2, 0, 5.0, a_star)
    bank = ObserverBank(a_star, DT, R_MIN, R_MAX)
    v = steady_state_direction(theta, 2, 0)
    bank.reset(v, 0.45, 0.6)
    x0 = [list(x) for x in bank.x]
    xh0 = list(bank.x_hat)
    for _ in range(500):
        bank.propagate(0.0, 0.45, 0.6, b_hat, k_o)
    np.testing.assert_allclose(bank.x, x0, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bank.x_hat, xh0, rtol=1e-9, atol=1e-12)


def test_reference_calculator_eq4():
    """§3: LPF α = 1 − exp(−2π f_c dt), r = clip(r_i + k tanh(−ÿ_f/a_s) min(r_max − r_i, r_i − r_min))."""
    rc = ReferenceCalculator(0.45, 0.25, 0.70, 1.0, 1.5, 2.0, DT)
    alpha = 1.0 - math.exp(-2.0 * math.pi * 2.0 * DT)
    assert rc.alpha == pytest.approx(alpha, rel=1e-15)
    acc_f = 0.0
    rng = np.random.default_rng(0)
    for _ in range(200):
        acc = rng.normal() * 3.0
        acc_f += alpha * (acc - acc_f)
        r = rc.update(acc)
        assert r == pytest.approx(0.45 + math.tanh(-acc_f / 1.5) * 0.20, abs=1e-15)
    # upward acceleration lowers the reference (skyhook-like sign, §3)
    rc.reset()
    for _ in range(5000):
        r = rc.update(+3.0)
    assert r < 0.45 - 0.15
    # k > 1 saturates at the range limits (the clip reproduces eq (4) cases 2 and 3)
    rc2 = ReferenceCalculator(0.45, 0.25, 0.70, 3.0, 1.5, 2.0, DT)
    for _ in range(5000):
        r = rc2.update(-20.0)
    assert r == 0.70
    # the high-frequency guard section leaves the DC gain at 1
    rc3 = ReferenceCalculator(0.45, 0.25, 0.70, 1.0, 1.5, 2.0, DT, hf_cutoff=20.0)
    for _ in range(10000):
        rc3.update(0.7)
    assert rc3.acc_filtered == pytest.approx(0.7, rel=1e-9)


def test_unrolled_n3_bank_equals_general_code_bitwise():
    """The N = 3 unrolled propagate/interpolate perform the general code's operations in the same order."""
    a_star = poly_power(30.0, 3)
    fast = ObserverBank(a_star, DT, R_MIN, R_MAX)
    slow = ObserverBank(a_star, DT, R_MIN, R_MAX)
    slow.big_n = -1  # forces the general (sum/map) branches; their arithmetic does not use big_n
    v = steady_state_direction((2.0, 7.0, 120.0), 2, 0)
    fast.reset(v, 0.47, 0.45)
    slow.reset(v, 0.47, 0.45)
    rng = np.random.default_rng(9)
    for _ in range(300):
        th = (2.0, 7.0, 120.0) * (1.0 + 0.1 * rng.normal(size=3))
        b_hat, k_o = e_system_vectors(tuple(th), 2, 0, 5.0, a_star)
        u, y, r = rng.normal(), 0.45 + 0.05 * rng.normal(), float(rng.uniform(0.1, 0.9))
        fast.propagate(u, y, r, b_hat, k_o)
        slow.propagate(u, y, r, b_hat, k_o)
        assert fast.x == slow.x and fast.x_hat == slow.x_hat
        assert fast.interpolate(r) == slow.interpolate(r)
