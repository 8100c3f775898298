"""Nonlinear trailing-arm quarter car: plant-spec §2 numbers and the quarter-car acceptance tests of §6.

Independent references: the [D] numbers printed in plant-spec §2.5 / §4.2, analytic identities (energy, static
balance), finite differences and scipy (fsolve).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from trailarm.plant.elements import (
    StrutVolumeError,
    gas_potential,
    gas_state,
    saturate,
    stop_torque,
    strut_force,
    tyre_force,
)
from trailarm.plant.geometry import ArmGeometry, design_corner
from trailarm.plant.params import QuarterCarParams
from trailarm.plant.quarter_car import (
    QuarterCar,
    describing_function_damping,
    linearize,
    static_equilibrium,
    static_torque,
    transfer_function,
)

H = 1.0e-3
P0 = QuarterCarParams()


class Bump:
    """Local stand-in for eq. (11): z = h/2 (1 - cos(2 pi t/T)) for 0 <= t <= T (T = 0.25 s: 1 - cos 8 pi t)."""

    def __init__(self, h: float = 0.04, duration: float = 0.25) -> None:
        self.h, self.T, self.w = h, duration, 2.0 * math.pi / duration

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0) -> tuple[float, float]:
        tt = t - delay
        if tt < 0.0 or tt > self.T:
            return 0.0, 0.0
        return 0.5 * self.h * (1.0 - math.cos(self.w * tt)), 0.5 * self.h * self.w * math.sin(self.w * tt)


def run(qc: QuarterCar, t_end: float, h: float = H, tau=lambda t: 0.0, record=None):
    n = int(round(t_end / h))
    for k in range(n):
        t = k * h
        qc.step(t, h, tau(t))
        if record is not None:
            record(qc)
    return qc


def undamped(p: QuarterCarParams = P0) -> QuarterCarParams:
    return dataclasses.replace(
        p,
        strut=dataclasses.replace(p.strut, c1=0.0, c2_bump=0.0, c2_reb=0.0),
        tyre=dataclasses.replace(p.tyre, c_t=0.0),
        arm=dataclasses.replace(p.arm, c_stop=0.0),
    )


# ---------------------------------------------------------------- design numbers (§2.5, §4.2)
def test_design_numbers_front_corner():
    arm = P0.arm
    geo = ArmGeometry(arm)
    sd = design_corner(arm, P0.strut, P0.wheel_load, P0.g)
    assert P0.total_mass == pytest.approx(2680.0)
    assert arm.first_moment == pytest.approx(216.0)
    assert arm.inertia_pivot == pytest.approx(122.4)
    assert arm.L_a * math.cos(arm.a0) == pytest.approx(0.540, abs=5e-4)
    ln, l1, l2, beta = geo.strut(arm.a0)
    assert ln == pytest.approx(0.550, abs=5e-4)
    assert l1 == pytest.approx(0.654, abs=5e-4)
    assert l2 == pytest.approx(-0.113, abs=5e-4)
    assert geo.motion_ratio(arm.a0) == pytest.approx(1.21, abs=5e-3)
    assert math.degrees(beta) == pytest.approx(75.0, abs=1e-3)
    assert (geo.x_U, geo.z_U) == pytest.approx((-0.591, 0.323), abs=5e-4)
    assert geo.lower_mount(arm.a0)[:2] == pytest.approx((-0.733, -0.208), abs=5e-4)
    assert sd.F_s0 == pytest.approx(18.8e3, abs=50.0)
    assert sd.p_s == pytest.approx(9.67e6, abs=5e3)
    assert sd.V_s == pytest.approx(0.627e-3, abs=5e-7)
    assert sd.k_gas == pytest.approx(80.3e3, abs=50.0)
    # isothermal precharge at the rebound stop p_s V_s / V_ext (§4.2)
    V_ext = gas_state(geo.strut(arm.a_stop_hi)[0], sd)[2]
    assert V_ext == pytest.approx(1.153e-3, abs=5e-7)
    assert sd.p_s * sd.V_s / V_ext == pytest.approx(5.26e6, abs=5e3)
    # the design reproduces the target wheel rate: k_w (L_a cos a0)^2 = k_gas l'^2 - F_s0 l''
    LC = arm.L_a * math.cos(arm.a0)
    assert (sd.k_gas * l1**2 - sd.F_s0 * l2) / LC**2 == pytest.approx(P0.strut.k_w_target, rel=1e-12)


@pytest.mark.parametrize(
    ("a", "wheel_x_or_z", "length", "volume_L", "p_MPa", "F_kN"),
    [
        (0.18, -0.107, 0.370, 0.274, 29.6, 57.9),
        (0.25, -0.148, 0.417, 0.366, 20.0, 39.0),
        (0.45, -0.261, 0.550, 0.627, 9.67, 18.8),
        (0.70, -0.387, 0.709, 0.940, 5.60, 10.80),
        (0.80, -0.430, 0.771, 1.060, 4.76, 9.15),
        (0.88, -0.462, 0.818, 1.153, 4.25, 8.15),
    ],
)
def test_static_strut_table(a, wheel_x_or_z, length, volume_L, p_MPa, F_kN):
    geo = ArmGeometry(P0.arm)
    sd = design_corner(P0.arm, P0.strut, P0.wheel_load, P0.g)
    assert geo.wheel(a)[1] == pytest.approx(wheel_x_or_z, abs=6e-4)  # "wheel rel. pivot" = vertical offset
    ln = geo.strut(a)[0]
    F, p, V = gas_state(ln, sd)
    assert ln == pytest.approx(length, abs=6e-4)
    assert V * 1e3 == pytest.approx(volume_L, abs=6e-4)
    assert p / 1e6 == pytest.approx(p_MPa, rel=3e-3)
    assert F / 1e3 == pytest.approx(F_kN, rel=3e-3)


def test_geometry_derivatives_match_finite_differences():
    geo = ArmGeometry(P0.arm)
    for a in (0.2, 0.45, 0.8):
        e = 1e-5
        lp, lm = geo.strut(a + e), geo.strut(a - e)
        l0 = geo.strut(a)
        assert l0[1] == pytest.approx((lp[0] - lm[0]) / (2 * e), rel=1e-8)
        assert l0[2] == pytest.approx((lp[1] - lm[1]) / (2 * e), rel=1e-6)
        assert geo.strut_dbeta_da(a) == pytest.approx((lp[3] - lm[3]) / (2 * e), rel=1e-7)
        assert geo.strut_lever(a) == pytest.approx(l0[:2], rel=1e-14)
        x, z, dx, dz, ddx, ddz = geo.wheel(a)
        xp, zp = geo.wheel(a + e)[:2]
        xm, zm = geo.wheel(a - e)[:2]
        assert (dx, dz) == pytest.approx(((xp - xm) / (2 * e), (zp - zm) / (2 * e)), rel=1e-8)
        assert (ddx, ddz) == pytest.approx(((xp - 2 * x + xm) / e**2, (zp - 2 * z + zm) / e**2), rel=1e-4)


# ---------------------------------------------------------------- elements (§2.2)
def test_elements():
    sd = design_corner(P0.arm, P0.strut, P0.wheel_load, P0.g)
    for ln in (0.40, 0.55, 0.80):
        e = 1e-6
        dU = (gas_potential(ln + e, sd) - gas_potential(ln - e, sd)) / (2 * e)
        assert -dU == pytest.approx(gas_state(ln, sd)[0], rel=1e-7)
    iso = dataclasses.replace(sd, n_poly=1.0)
    dU = (gas_potential(0.5 + 1e-6, iso) - gas_potential(0.5 - 1e-6, iso)) / 2e-6
    assert -dU == pytest.approx(gas_state(0.5, iso)[0], rel=1e-7)
    assert gas_potential(sd.l_s, sd) == 0.0
    # damper: bleed + quadratic orifice with separate bump/rebound coefficients; F_s > 0 compressive
    F0 = gas_state(0.55, sd)[0]
    assert strut_force(0.55, 0.1, sd)[0] == pytest.approx(F0 - (2e3 * 0.1 + 3.5e4 * 0.01))
    assert strut_force(0.55, -0.1, sd)[0] == pytest.approx(F0 + (2e3 * 0.1 + 1.5e4 * 0.01))
    # tyre: no tension, damper clamped
    assert tyre_force(-0.01, 5.0, 7e5, 1e3) == 0.0
    assert tyre_force(0.01, -100.0, 7e5, 1e3) == 0.0
    assert tyre_force(0.01, 1.0, 7e5, 1e3) == pytest.approx(7e3 + 1e3)
    # stops: restoring, damper only while penetrating further
    assert stop_torque(0.17, -1.0, 0.18, 0.88, 5e5, 5e3) == pytest.approx(5e5 * 0.01 + 5e3)
    assert stop_torque(0.17, +1.0, 0.18, 0.88, 5e5, 5e3) == pytest.approx(5e5 * 0.01)
    assert stop_torque(0.89, +1.0, 0.18, 0.88, 5e5, 5e3) == pytest.approx(-5e5 * 0.01 - 5e3)
    assert stop_torque(0.5, 9.0, 0.18, 0.88, 5e5, 5e3) == 0.0
    assert saturate(3e4, 1e4) == 1e4 and saturate(-math.inf, 1e4) == -1e4 and saturate(7.0, math.inf) == 7.0
    with pytest.raises(StrutVolumeError, match="strut gas volume"):
        gas_state(0.55 - 0.96 * sd.V_s / sd.A_p - 1e-3, sd)
    assert issubclass(StrutVolumeError, RuntimeError)


# ---------------------------------------------------------------- static state (§6 tests 1, 2)
def test_static_residual_at_design_state():
    qc = QuarterCar()
    x = qc.get_state()
    assert x == pytest.approx([0.0, 0.45, 0.0, 0.0], abs=0.0)
    xdot = qc.rhs(0.0, x, 0.0, 0.0, 0.0)
    assert np.max(np.abs(xdot)) < 1e-9
    assert qc.tyre_force == pytest.approx(P0.wheel_load, rel=1e-14)
    assert qc.strut_pressure == pytest.approx(9.67e6, abs=5e3)
    assert qc.contact and qc.suspension_deflection == 0.0 and qc.wheel_z == 0.0


def test_perturbed_equilibrium_solve_returns_design_state():
    from scipy.optimize import fsolve

    qc = QuarterCar()

    def qdd(q):
        return qc.rhs(0.0, [q[0], q[1], 0.0, 0.0], 0.0, 0.0, 0.0)[2:]

    q = fsolve(qdd, [0.004, 0.43], xtol=1e-14)
    assert q == pytest.approx([0.0, 0.45], abs=1e-10)
    a, y = static_equilibrium(P0)
    assert a == pytest.approx(0.45, abs=1e-13) and y == pytest.approx(0.0, abs=1e-13)


def test_explicit_precharge_analysis_mode():
    # strut with given p_s, V_s (+5 % gas mass): equilibrium moves to rebound, RHS zero there
    sd = design_corner(P0.arm, P0.strut, P0.wheel_load, P0.g)
    p = dataclasses.replace(P0, strut=dataclasses.replace(P0.strut, p_s=sd.p_s * 1.05, V_s=sd.V_s))
    qc = QuarterCar(p)
    assert qc.arm_angle > 0.45
    assert np.max(np.abs(qc.rhs(0.0, qc.get_state(), 0.0, 0.0, 0.0))) < 1e-8
    assert qc.body_z == pytest.approx(0.6 * (math.sin(qc.arm_angle) - math.sin(0.45)), rel=1e-12)


# ---------------------------------------------------------------- linearisation (§2.5, §6 tests 3, 15)
def test_linear_matrices():
    M, C, K = linearize(P0, c_s=5.2e3)
    assert M == pytest.approx(np.array([[2680.0, -194.5], [-194.5, 122.4]]), abs=0.05)
    assert K / 1e5 == pytest.approx(np.array([[7.00, -3.782], [-3.782, 2.349]]), abs=5e-4)
    assert C == pytest.approx(np.array([[1000.0, -540.3], [-540.3, 2518.0]]), abs=0.5)
    assert describing_function_damping(P0, 0.15) == pytest.approx(5.2e3, rel=0.01)


def test_analytic_A_matrix_vs_finite_difference_jacobian():
    for a0, c_s in ((None, None), (0.30, None), (0.65, None)):
        M, C, K = linearize(P0, a0=a0, c_s=c_s)
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
        qc = QuarterCar()
        if a0 is None:
            x0, tau0 = qc.get_state(), 0.0
        else:
            x0 = np.array([0.6 * (math.sin(a0) - math.sin(0.45)), a0, 0.0, 0.0])
            tau0 = static_torque(P0, a0)
        assert np.max(np.abs(qc.rhs(0.0, x0, tau0, 0.0, 0.0))) < 1e-8
        Afd = np.zeros((4, 4))
        for j, e in enumerate((1e-7, 1e-7, 1e-6, 1e-6)):
            xp, xm = x0.copy(), x0.copy()
            xp[j] += e
            xm[j] -= e
            Afd[:, j] = (qc.rhs(0.0, xp, tau0, 0.0, 0.0) - qc.rhs(0.0, xm, tau0, 0.0, 0.0)) / (2 * e)
        for i in (2, 3):
            np.testing.assert_allclose(Afd[i], A[i], rtol=1e-4, atol=1e-6 * np.abs(A[i]).max())


def _rel(x, ref):
    return abs(x - ref) / abs(ref)


def test_transfer_function_strict_and_describing_function():
    num, den = transfer_function(P0)  # c_s = c1 = 2 kN s/m
    for x, ref in zip(num, (0.0092349, 0.0034459, 2.4121), strict=True):
        assert _rel(x, ref) < 0.01
    assert den[0] == 1.0
    for x, ref in zip(den[1:], (10.301, 1960.3, 2170.6, 73681.0), strict=True):
        assert _rel(x, ref) < 0.01
    poles = np.roots(den)
    wn = np.sort(np.unique(np.round(np.abs(poles), 9)))
    zeta = [-np.real(p) / abs(p) for p in sorted(poles, key=abs)[::2]]
    assert wn / (2 * math.pi) == pytest.approx([0.988, 6.96], abs=0.005)
    assert zeta == pytest.approx([0.076, 0.107], abs=0.002)
    zeros = np.roots(num)
    assert np.abs(zeros[0]) / (2 * math.pi) == pytest.approx(2.572, abs=0.001)
    assert np.all(np.real(zeros) < 0.0)  # minimum phase
    assert num[-1] / den[-1] == pytest.approx(3.27e-5, abs=5e-8)
    for kw in ({"c_s": 5.2e3}, {"v_hat": 0.15}):
        num2, den2 = transfer_function(P0, **kw)
        assert num2 == pytest.approx(num, rel=1e-14)
        for x, ref in zip(den2[1:], (22.952, 1965.0, 5475.2, 73681.0), strict=True):
            assert _rel(x, ref) < 0.01


@pytest.mark.parametrize(
    ("a0", "tau0_kNm", "Fs0_kN", "b", "a", "dc"),
    [
        (0.25, -12.95, 39.0, (0.00943, 0.00352, 2.463), (24.84, 3131, 6211, 310886), 7.9e-6),
        (0.35, -4.28, 25.8, (0.00934, 0.00349, 2.440), (24.03, 2373, 5803, 142749), 1.7e-5),
        (0.45, 0.0, 18.8, (0.00923, 0.00345, 2.412), (22.95, 1965, 5475, 73681), 3.3e-5),
        (0.60, 2.96, 13.1, (0.00905, 0.00338, 2.363), (20.99, 1537, 4990, 27347), 8.6e-5),
        (0.70, 3.76, 10.8, (0.00891, 0.00333, 2.328), (19.54, 1296, 4656, 11341), 2.1e-4),
    ],
)
def test_transfer_function_over_arm_range(a0, tau0_kNm, Fs0_kN, b, a, dc):
    tau0 = static_torque(P0, a0)
    assert tau0 / 1e3 == pytest.approx(tau0_kNm, abs=0.006)
    geo = ArmGeometry(P0.arm)
    sd = design_corner(P0.arm, P0.strut, P0.wheel_load, P0.g)
    assert gas_state(geo.strut(a0)[0], sd)[0] / 1e3 == pytest.approx(Fs0_kN, abs=0.06)
    num, den = transfer_function(P0, a0=a0, c_s=5.2e3)
    for x, ref in zip(num, b, strict=True):
        assert _rel(x, ref) < 0.01
    for x, ref in zip(den[1:], a, strict=True):
        assert _rel(x, ref) < 0.01
    assert _rel(num[-1] / den[-1], dc) < 0.05
    # the same state is reached through the analysis mode with that torque
    if a0 != 0.45:
        a_eq, y_eq = static_equilibrium(P0, tau0)
        assert a_eq == pytest.approx(a0, abs=1e-9)
        num2, den2 = transfer_function(P0, tau0=tau0, c_s=5.2e3)
        np.testing.assert_allclose(den2, den, rtol=1e-6)


# ---------------------------------------------------------------- integration (§5, §6 tests 5, 6, 7, 14)
def test_undamped_energy_drift():
    p = undamped()
    qc = QuarterCar(p, start_angle=0.35)
    E_static = QuarterCar(p).energy()
    E0 = qc.energy()
    drift = []
    run(qc, 3.0, record=lambda q: drift.append(q.energy() - E0))
    swing = E0 - E_static  # energy of the oscillation
    assert swing > 100.0
    assert np.max(np.abs(drift)) / abs(E0) < 1e-6
    assert np.max(np.abs(drift)) / swing < 1e-6


def test_damped_energy_monotone_flat_road():
    qc = QuarterCar(start_angle=0.30)
    E = [qc.energy()]
    run(qc, 3.0, record=lambda q: E.append(q.energy()))
    dE = np.diff(E)
    assert np.all(dE <= 0.0)
    assert E[0] - E[-1] > 100.0


def test_step_halving_on_bump_11():
    a = run(QuarterCar(road=Bump()), 3.0, h=1e-3).get_state()
    b = run(QuarterCar(road=Bump()), 3.0, h=0.25e-3).get_state()
    c = run(QuarterCar(road=Bump(), n_sub=4), 3.0, h=1e-3).get_state()
    assert np.max(np.abs(a - b)) < 1e-6
    assert np.max(np.abs(b - c)) < 1e-12  # sub-stepping == smaller steps


def test_passive_return_after_bump_and_roads_module():
    qc = QuarterCar(road=Bump())
    peak = []
    run(qc, 12.0, record=lambda q: peak.append(abs(q.arm_angle - 0.45)))
    assert max(peak) > 0.02  # the bump does move the arm
    x = qc.get_state()
    assert np.max(np.abs(x[:2] - [0.0, 0.45])) < 1e-4
    try:
        from trailarm.plant.roads import BumpRoad
    except Exception:  # written concurrently by another helper
        pytest.skip("plant.roads not available")
    q1 = run(QuarterCar(road=BumpRoad()), 1.0).get_state()
    q2 = run(QuarterCar(road=Bump()), 1.0).get_state()
    np.testing.assert_allclose(q1, q2, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- saturation, lift-off, signs (§6 tests 11-13)
def test_saturation_and_static_stop_penetration():
    tau_max = 10.0e3
    p = dataclasses.replace(P0, tau_max=tau_max)
    qc = QuarterCar(p)
    for cmd in (-math.inf, -1e12, -2e4, -1e4, -3.0, 0.0, 5e3, 1e4 + 1e-9, 1e30, math.inf):
        qc.step(0.0, H, cmd)
        assert qc.tau_applied == min(max(cmd, -tau_max), tau_max)
        qc.reset()
    a_st, _ = static_equilibrium(p, tau_max)
    assert a_st > p.arm.a_stop_hi
    assert a_st - p.arm.a_stop_hi <= tau_max / p.arm.k_stop
    assert a_st - p.arm.a_stop_hi == pytest.approx(0.0122, abs=5e-4)
    angles = []
    run(qc, 20.0, tau=lambda t: 1e9, record=lambda q: angles.append(q.arm_angle))
    settled = np.mean(angles[-2000:])
    assert settled == pytest.approx(a_st, abs=2e-4)
    assert settled - p.arm.a_stop_hi <= tau_max / p.arm.k_stop


def test_lift_off_big_bump_no_nan_returns_to_static():
    speed = 40.0 / 3.6
    qc = QuarterCar(road=Bump(h=0.15, duration=1.736 / speed))  # 1.74 m long, 0.15 m high, at 40 km/h
    airborne = []
    run(qc, 15.0, record=lambda q: airborne.append((not q.contact, q.tyre_force)))
    n_air = sum(1 for air, _ in airborne if air)
    assert n_air > 10
    assert all(f == 0.0 for air, f in airborne if air)
    x = qc.get_state()
    assert np.all(np.isfinite(x))
    assert np.max(np.abs(x[:2] - [0.0, 0.45])) < 5e-5


def test_sign_conventions():
    a_up, y_up = static_equilibrium(P0, +1000.0)
    assert a_up > 0.45 and y_up > 0.0  # +tau increases a and lifts the body statically
    a_dn, y_dn = static_equilibrium(P0, -1000.0)
    assert a_dn < 0.45 and y_dn < 0.0
    qc = QuarterCar()
    qc.step(0.0, H, 1000.0)
    assert qc.arm_rate > 0.0 and qc.arm_acc > 0.0 and qc.acc_body > 0.0
    # bump pushes the wheel up: a decreases (compression), deflection positive, strut shortens
    qc = QuarterCar(road=Bump())
    run(qc, 0.1)
    assert qc.arm_angle < 0.45 and qc.suspension_deflection > 0.0 and qc.strut_length < 0.55


# ---------------------------------------------------------------- outputs, state, determinism
def test_outputs_are_end_of_step_rhs():
    qc = QuarterCar(road=Bump())
    run(qc, 0.1, tau=lambda t: 500.0 * math.sin(10.0 * t))
    t_end = 0.1
    x = qc.get_state()
    z, zd = Bump().z_zdot(t_end)
    assert qc.road_z_used == z
    xdot = qc.rhs(t_end, x, qc.tau_applied, z, zd)
    assert qc.acc_body == xdot[2] and qc.arm_acc == xdot[3]
    assert qc.body_z == x[0] and qc.arm_angle == x[1] and qc.arm_rate == x[3]
    assert qc.suspension_deflection == pytest.approx(0.6 * (math.sin(0.45) - math.sin(x[1])), rel=1e-14)
    assert qc.wheel_z == pytest.approx(x[0] - 0.6 * (math.sin(x[1]) - math.sin(0.45)), rel=1e-14)
    assert qc.strut_length == pytest.approx(ArmGeometry(P0.arm).strut(x[1])[0], rel=1e-14)


def test_external_road_overrides_road_object():
    class Const:
        def z_zdot(self, t, delay=0.0, side=0):
            return 0.01, 0.0

    a = QuarterCar(road=Bump())
    b = QuarterCar(road=Const())
    for k in range(50):
        a.step(k * H, H, 0.0, road_z=0.01, road_zdot=0.0)
        b.step(k * H, H, 0.0)
    assert np.array_equal(a.get_state(), b.get_state())
    assert a.road_z_used == 0.01


def test_determinism_and_state_roundtrip():
    def traj():
        qc = QuarterCar(road=Bump())
        out = []
        run(qc, 1.0, tau=lambda t: 2e3 * math.sin(7.0 * t), record=lambda q: out.append(q.get_state()))
        return np.array(out), qc

    x1, qc1 = traj()
    x2, _ = traj()
    assert np.array_equal(x1, x2)  # same bits
    # get_state/set_state reproduces the continuation bit for bit
    qc = QuarterCar(road=Bump())
    run(qc, 0.2)
    snap = qc.get_state()
    qc.step(0.2, H, 100.0)
    ref = qc.get_state()
    qc.set_state(snap)
    qc.step(0.2, H, 100.0)
    assert np.array_equal(qc.get_state(), ref)
    with pytest.raises(ValueError, match="set_state"):
        qc.set_state([0.0, math.nan, 0.0, 0.0])


def test_gas_guard_raises_and_keeps_state():
    qc = QuarterCar()
    good = qc.get_state()
    with pytest.raises(StrutVolumeError):
        qc.set_state([0.0, -0.5, 0.0, 0.0])
    assert np.array_equal(qc.get_state(), good)


def test_reset_start_angle_non_equilibrium_settles():
    qc = QuarterCar(start_angle=0.6)
    assert qc.arm_angle == 0.6 and qc.arm_rate == 0.0
    assert qc.tyre_force == pytest.approx(P0.wheel_load, rel=1e-12)  # tyre load static
    assert qc.arm_acc < 0.0  # not an equilibrium: the arm is pulled back towards a0
    run(qc, 15.0)
    assert np.max(np.abs(qc.get_state()[:2] - [0.0, 0.45])) < 1e-4
    qc.reset()
    assert np.array_equal(qc.get_state(), [0.0, 0.45, 0.0, 0.0])
    with pytest.raises(ValueError, match="start_angle"):
        qc.reset(start_angle=0.1)
