"""9-DOF full-vehicle plant: 6x6 hull with four actively torqued trailing arms and two passive rear corners.

Spec: plant-spec §3 (layout, kinematics, equations, road input, static design, outputs), §2.2 (force elements),
§4.2 (parameters), §5 (integration), §6 (acceptance tests).  Conventions of §0: hull frame x forward, y left, z up,
origin at the hull CG; pitch theta > 0 nose down, roll phi > 0 left side up; arm angle a below the hull x-y plane,
+ = rebound; tau > 0 increases a.

Coordinates (§3.2)::

    q = [z, theta, phi, a1, a2, a3, a4, s5, s6]        corners 1..6 = FL, FR, ML, MR, RL, RR
    x = [q, q_dot]                                       (18 states)

Every lumped mass k (arm CG and wheel of corners 1-4, wheel of 5-6) sits at hull-frame (x_k, y_k, z_k) (a function of
its own a_i or s_j only) and at the small-angle, energy-consistent world position

    Z_k = z + z_k - x_k theta + y_k phi,   X_k = x_k + z_k theta,   Y_k = y_k - z_k phi.

With the velocity Jacobians J and velocity-product terms kappa of §3.2 (acceleration = J q_ddot + kappa), Kane's form

    M(q) q_ddot = Q(t, q, q_dot, tau) - sum_k m_k (J_Z^T kappa_Z + J_X^T kappa_X + J_Y^T kappa_Y)
    M = diag(M_s, I_yy, I_xx, 0...) + sum_k m_k (J_Z^T J_Z + J_X^T J_X + J_Y^T J_Y) + sum_arms I_cg J_w^T J_w

is exact for this velocity field (energy-conserving).  Because both arm masses lie on the arm line (eta = 0), their
sums are written with the arm's mass moments m0 = m_arm + m_w, m1 = S = m_arm r_arm + m_w L_a,
m2 = m_arm r_arm^2 + m_w L_a^2.  M is arrowhead (each suspension DOF couples only to the hull); it is solved by the
Schur complement of §3.2, a hand-written 3x3 symmetric (Cramer) hull solve and scalar back-substitution.

Integration (§5): fixed-step classical RK4, ``n_sub`` sub-steps per ``step``, inputs held; outputs (including the
accelerations) are evaluated from the right-hand side at the end-of-step state with the held input.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..constants import ARM_CORNERS, CORNERS
from .elements import gas_potential, gas_state, saturate, stop_potential, stop_torque, tyre_force
from .realism import Actuator, Realism, Sensors
from .roads import FlatRoad, axle_delays
from .vehicle_params import VehicleDesign, VehicleParams, design_vehicle

__all__ = ["Vehicle", "CORNERS", "ARM_CORNERS", "OUTPUT_NAMES", "OUTPUT_UNITS", "STATE_NAMES"]

# CORNERS: corner names in the order of the suspension coordinates (a1..a4, s5, s6); ARM_CORNERS: the four actively
# torqued trailing-arm corners (order of ``tau_cmd``). Both defined once, in trailarm.constants.
#: Names of the 18 states of ``x = [q, q_dot]``.
STATE_NAMES: tuple[str, ...] = (
    ("z", "theta", "phi", "a_FL", "a_FR", "a_ML", "a_MR", "s_RL", "s_RR")
    + ("z_dot", "theta_dot", "phi_dot", "adot_FL", "adot_FR", "adot_ML", "adot_MR", "sdot_RL", "sdot_RR")
)


def _output_units() -> dict[str, str]:
    u: dict[str, str] = {}
    for c in ARM_CORNERS:
        u[f"a_{c}"] = "rad"
    for c in ARM_CORNERS:
        u[f"adot_{c}"] = "rad/s"
    for name in ("acc_driver", "acc_driver_full", "acc_hull_mid", "acc_heave", "acc_crew"):
        u[name] = "m/s2"
    u["acc_pitch"] = "rad/s2"
    u["acc_roll"] = "rad/s2"
    u["heave"] = "m"
    u["pitch"] = "rad"
    u["roll"] = "rad"
    for c in CORNERS:
        u[f"defl_{c}"] = "m"
    for c in CORNERS:
        u[f"tyre_{c}"] = "N"
    for c in CORNERS:
        u[f"contact_{c}"] = "1"
    for c in ARM_CORNERS:
        u[f"p_{c}"] = "Pa"
    for c in ARM_CORNERS:
        u[f"stroke_{c}"] = "m"
    for c in ARM_CORNERS:
        u[f"tau_app_{c}"] = "N.m"
    for c in ARM_CORNERS:
        u[f"power_{c}"] = "W"
    for c in CORNERS:
        u[f"road_{c}"] = "m"
    u["driver_z"] = "m"
    u["crew_z"] = "m"
    # realism (issue 10): true hull velocity above each active wheel, and the measured signals controllers read
    for c in ARM_CORNERS:
        u[f"vel_body_{c}"] = "m/s"
    for c in ARM_CORNERS:
        u[f"a_meas_{c}"] = "rad"
    u["acc_meas_driver"] = "m/s2"
    u["acc_meas_hull_mid"] = "m/s2"
    return u


#: Output name -> unit (plant-spec §3.5).  ``contact_*`` is 1.0 while the tyre carries load (F_t > 0), else 0.0.
OUTPUT_UNITS: dict[str, str] = _output_units()
#: Output names in a fixed order (the keys of :attr:`Vehicle.outputs`).
OUTPUT_NAMES: tuple[str, ...] = tuple(OUTPUT_UNITS)


class Vehicle:
    """9-DOF full vehicle (plant-spec §3) with fixed-step RK4 stepping for a 1 kHz co-simulation (§5).

    Parameters
    ----------
    params : VehicleParams, optional
        Vehicle parameters (default: the §4.2 set).
    road : Road, optional
        Object with ``z_zdot(t, delay, side) -> (z, z_dot)`` (:mod:`.roads`); ``None`` = flat road.  Wheel i
        sees the road with the axle delay ``(x_W1 - x_Wi)/V`` (§3.3) and its side (0 left, 1 right).
    n_sub : int, optional
        RK4 sub-steps per :meth:`step` (1, 2, 4 ...; §5).
    speed : float, optional
        Vehicle speed V [m/s] for the axle delays; default ``road.speed``.

    Attributes
    ----------
    params : VehicleParams
    design : VehicleDesign
        Static design (wheel loads, strut precharges, static heights, pivots).
    q0 : numpy.ndarray
        Static design coordinates (9,).
    t : float
        Time at the current state [s] (end of the last step; set by :meth:`reset`).
    outputs : dict
        Output name -> value at the current state (see :data:`OUTPUT_NAMES`); the dict is replaced, not mutated, by
        each step.  Outputs are also readable as attributes (``vehicle.a_FL``).

    Notes
    -----
    After construction the vehicle is at the static design state (:meth:`reset`).  With strut precharges from the
    design mode (default) that state is the equilibrium on a flat road with tau = 0 (§3.4).

    Cost (CPython 3.11, 2-core machine): one right-hand side ~12-14 us, one RK4 step ~57-64 us, one :meth:`step`
    with the end-of-step output evaluation ~80-90 us (flat road / bump road), i.e. > 10x real time at 1 kHz.
    """

    _x: list[float]  # the state [q, q_dot] (18)

    def __init__(
        self,
        params: VehicleParams | None = None,
        road: Any = None,
        n_sub: int = 1,
        speed: float | None = None,
        realism: Realism | None = None,
    ) -> None:
        if realism is None:
            realism = Realism()
        if not isinstance(realism, Realism):
            raise ValueError(f"Vehicle.realism must be a plant.realism.Realism (got {realism!r})")
        if params is None:
            params = VehicleParams()
        if not isinstance(params, VehicleParams):
            raise ValueError(f"Vehicle.params must be a VehicleParams (got {params!r})")
        if isinstance(n_sub, bool) or not isinstance(n_sub, int) or n_sub < 1:
            raise ValueError(f"Vehicle.n_sub must be an integer >= 1 (got {n_sub!r})")
        if road is not None and not callable(getattr(road, "z_zdot", None)):
            raise ValueError(f"Vehicle.road must have a z_zdot(t, delay, side) method or be None (got {road!r})")
        self.params = params
        self.n_sub = n_sub
        self.road = road
        self._road = None if isinstance(road, FlatRoad) else road  # None: flat-road fast path
        if speed is None:
            speed = getattr(road, "speed", None)
            if speed is None and self._road is not None:
                raise ValueError(
                    "Vehicle.speed is needed for the axle delays: give speed= or use a road with a .speed attribute"
                )
        if speed is not None and not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"Vehicle.speed must be a finite speed > 0 m/s (got {speed!r})")
        self.speed = None if speed is None else float(speed)
        self.realism = realism
        self.nominal_params = params
        self.design: VehicleDesign = design_vehicle(params)
        if not realism.nominal_plant:
            self.params, self.design = _vary(params, self.design, realism)
        self._actuator = None if realism.ideal_actuator else Actuator(4, realism)
        self._sensors = None if realism.ideal_sensors else Sensors(realism, params.g)
        self._setup_constants()
        if not realism.nominal_plant:
            self._q0 = self._static_equilibrium()
        self.reset()

    # ------------------------------------------------------------------------------------------------ setup
    def _setup_constants(self) -> None:
        p, d = self.params, self.design
        arm, tyre, rear = p.arm, p.tyre, p.rear
        geo = d.geometry
        g = p.g
        grade = self.realism.road_grade
        if grade != 0.0:  # normal gravity on the grade; the longitudinal part as a load-transfer pitch moment
            g = p.g * math.cos(grade)
        self._g = g
        self._Ms = p.M_s
        self._Iyy = p.I_yy
        self._Ixx = p.I_xx
        self._tau_max = p.tau_max
        self._hcg_R0 = p.h_cg - tyre.R0  # absolute wheel height minus R0: Z_W + h_cg - R0
        self._kt = tyre.k_t
        self._ct = tyre.c_t
        xs = p.x_axles
        yt = p.half_track
        delays = (0.0, 0.0, 0.0) if self.speed is None else axle_delays(xs, self.speed)
        self.delays = tuple(delays)
        self._wheel_delay = (delays[0], delays[0], delays[1], delays[1], delays[2], delays[2])
        m0 = arm.m_arm + arm.m_w
        m1 = arm.first_moment
        m2 = arm.m_arm * arm.r_arm**2 + arm.m_w * arm.L_a**2
        self._arm_design = (d.strut_front, d.strut_front, d.strut_mid, d.strut_mid)
        arm_c = []
        for i in range(4):
            axle = i // 2
            side = i % 2
            y = yt if side == 0 else -yt
            xP, zP = d.pivots[axle]
            sd = self._arm_design[i]
            arm_c.append((
                xP, zP, y, m0, m1, m2, arm.I_arm_cg, arm.L_a,
                geo.xi_D, geo.eta_D, geo.x_U, geo.z_U, sd,
                arm.a_stop_lo, arm.a_stop_hi, arm.k_stop, arm.c_stop,
                delays[axle], side,
                # derived products (hot-path constants)
                m0 * xP, m1 * xP, m1 * zP, m0 * (xP * xP + zP * zP) + m2 + arm.I_arm_cg, m0 * (y * y + zP * zP),
                m0 * y, m0 * g, g * m1, m2 + arm.I_arm_cg,
                # the strut (plant.elements.gas_state / strut_force, inlined in _partial)
                sd.V_s, sd.A_p, sd.l_s, sd.V_min_frac * sd.V_s, sd.p_s, sd.n_poly, sd.p_atm, sd.c1, sd.c2_bump,
                sd.c2_reb,
            ))
        self._arm_c = tuple(arm_c)
        rear_c = []
        for j in range(2):
            y = yt if j == 0 else -yt
            rear_c.append((
                xs[2], y, d.z_wheel0[2], rear.m_r, d.rear_preload, rear.k_r, rear.c_r_bump, rear.c_r_reb,
                rear.s_lo, rear.s_hi, rear.k_rstop, delays[2], j,
            ))
        self._rear_c = tuple(rear_c)
        self._q0 = [0.0, 0.0, 0.0, arm.a0, arm.a0, arm.a0, arm.a0, 0.0, 0.0]
        self._out_c = (p.driver_seat[0], p.driver_seat[1], p.crew_seat[0], p.crew_seat[1], xs[1], arm.L_a,
                       math.sin(arm.a0))
        self._l_s = tuple(sd.l_s for sd in self._arm_design)
        # realism: hull point above each active wheel (x, y) for vel_body_*, and the grade pitch moment [N m]
        self._vel_c = tuple((xs[i // 2], yt if i % 2 == 0 else -yt) for i in range(4))
        self._m_grade = 0.0
        if grade != 0.0:
            zw = d.z_wheel0
            lever = (p.M_s * p.h_cg + 2.0 * m0 * ((p.h_cg + zw[0]) + (p.h_cg + zw[1]))
                     + 2.0 * rear.m_r * (p.h_cg + zw[2]))
            self._m_grade = -p.g * math.sin(grade) * lever
        # (axle delay, side) of the six wheels FL FR ML MR RL RR, and the one-entry road cache of _road_values
        self._wheels = tuple((c[17], c[18]) for c in self._arm_c) + tuple((c[11], c[12]) for c in self._rear_c)
        self._road_t: float | None = None
        self._road_vals: list[tuple[float, float]] | None = None
        # the last end-of-step evaluation (state list, road values, _partial result): the next step's first stage
        self._part: tuple | None = None

    @property
    def q0(self) -> np.ndarray:
        """Static design coordinates ``[0, 0, 0, a0 x4, 0, 0]`` (9,)."""
        return np.array(self._q0)

    @property
    def x(self) -> np.ndarray:
        """Current state ``[q, q_dot]`` (18,) as a new array."""
        return np.array(self._x)

    # ------------------------------------------------------------------------------------------------ RHS
    def _road_values(self, t: float) -> list[tuple[float, float]] | None:
        """Road ``(z, z_dot)`` under the six wheels at time t (FL FR ML MR RL RR), evaluated once per distinct t.

        The roads are pure functions of (t, delay, side), so the RK4 stages at the same time (2 and 3; 4 and the
        end-of-step outputs) share one evaluation.  None on the flat-road fast path.
        """
        road = self._road
        if road is None:
            return None
        if t == self._road_t:
            return self._road_vals
        zz = road.z_zdot
        vals = [zz(t, delay, side) for delay, side in self._wheels]
        self._road_t = t
        self._road_vals = vals
        return vals

    def _partial(self, x: Sequence[float], rv: list[tuple[float, float]] | None) -> tuple:
        """The torque-independent part of the right-hand side at state x (18 floats) and road values rv.

        Plant-spec §3.2: everything of the arrowhead system except the applied torques, which enter each arm's
        generalised force Q_a linearly; :meth:`_finish` adds them and solves.  Splitting there (and not earlier)
        keeps every floating-point operation of the one-piece evaluation in its order, so the result is bit-for-bit
        the same; the end-of-step output evaluation is then reused as the first RK4 stage of the next step.

        Returns ``(arms, rear, C00, C01, C02, C11, C12, C22, idet, r0, records)`` where ``records = (F_t (6),
        z_r (6), p (4), l (4))`` are the tyre forces, road heights, gas pressures and strut lengths of this state.
        """
        cos = math.cos
        sin = math.sin
        sqrt = math.sqrt
        g = self._g
        z = x[0]
        th = x[1]
        ph = x[2]
        zd = x[9]
        thd = x[10]
        phd = x[11]
        hcg_R0 = self._hcg_R0
        kt = self._kt
        ct = self._ct
        rec_Ft = [0.0] * 6
        rec_zr = [0.0] * 6
        rec_p = [0.0] * 4
        rec_len = [0.0] * 4
        th2p1 = 1.0 + th * th
        # reduced hull system A qh_ddot = r, starting with the hull's own inertia and weight
        Ms = self._Ms
        A00 = Ms
        A11 = self._Iyy
        A22 = self._Ixx
        A01 = 0.0
        A02 = 0.0
        A12 = 0.0
        arms = []  # per arm: Q_z, Q_theta, Q_phi, the parts of Q_a without tau, b, 1/m_ii, b/m_ii
        i = 0
        for (xP, zP, y, m0, m1, m2, Icg, L, xiD, etD, xU, zU, sd, alo, ahi, kst, cst, _delay, _side,
             m0xP, m1xP, m1zP, Htt0, Hpp0, m0y, m0g, gm1, m2I,
             V_s, A_p, l_s, V_min, p_s, n_poly, p_atm, c1, c2_bump, c2_reb) in self._arm_c:
            a = x[3 + i]
            ad = x[12 + i]
            c = cos(a)
            s = sin(a)
            cs = c + s * th  # -(z_k' - x_k' theta)/xi
            sc = s - c * th  # (x_k' + z_k' theta)/xi
            Sx = m0xP - m1 * c  # sum m_k x_k
            m1zP_m2s = m1zP - m2 * s
            # hull block of M (arm CG + wheel + arm rotation): theta-theta and phi-phi entries
            Htt = Htt0 - 2.0 * (m1xP * c + m1zP * s)
            Hpp = Hpp0 - (m1zP + m1zP_m2s) * s
            # coupling column b_i and diagonal m_ii
            bz = -m1 * cs
            bt = m1xP * cs + m1zP * sc - m2I
            bp = y * bz - ph * c * m1zP_m2s
            mii = m2 * (th2p1 + c * c * ph * ph) + Icg
            # velocity-product terms, kappa_* = xi * K_*
            ad2 = ad * ad
            KZ = sc * ad2 - 2.0 * s * ad * thd
            KX = cs * ad2 - 2.0 * c * ad * thd
            KY = 2.0 * c * ad * phd - s * ph * ad2
            # tyre (wheel centre xi = L_a): elements.tyre_force, inlined
            xW = xP - L * c
            ZW = z + zP - L * s - xW * th + y * ph
            ZWd = zd - L * cs * ad - xW * thd + y * phd
            if rv is None:
                zr = 0.0
                zrd = 0.0
            else:
                zr, zrd = rv[i]
            defl = zr - (ZW + hcg_R0)
            if defl <= 0.0:
                Ft = 0.0
            else:
                Ft = kt * defl + ct * (zrd - ZWd)
                if not Ft > 0.0:
                    Ft = 0.0
            # strut: lower mount D relative to the pivot, U hull-fixed; elements.strut_force/gas_state, inlined
            xD = -xiD * c - etD * s
            zD = -xiD * s + etD * c
            rx = xD - xU
            rz = zD - zU
            ln = sqrt(rx * rx + rz * rz)
            lp = (rz * xD - rx * zD) / ln  # D' = (-z_D, x_D)
            V = V_s + A_p * (ln - l_s)
            if not V >= V_min:  # also catches NaN: let gas_state raise its StrutVolumeError
                gas_state(ln, sd)
            pg = p_s * (V_s / V) ** n_poly
            ldot = lp * ad
            Fs = (pg - p_atm) * A_p - (c1 + (c2_reb if ldot > 0.0 else c2_bump) * abs(ldot)) * ldot
            # end stops: elements.stop_torque, inlined
            if a < alo:
                tst = kst * (alo - a) - (cst * ad if ad < 0.0 else 0.0)
            elif a > ahi:
                tst = -kst * (a - ahi) - (cst * ad if ad > 0.0 else 0.0)
            else:
                tst = 0.0
            # generalised forces minus velocity-product terms (Q_a = Qa0 + tau + tst - Qa2, see _finish)
            Qz = Ft - m0g - m1 * KZ
            Qt = g * Sx - Ft * xW - (m1zP * KX - m1xP * KZ + m2 * (c * KZ - s * KX))
            Qp = Qz * y + m1zP_m2s * KY
            Qa0 = (gm1 - Ft * L) * cs + Fs * lp
            Qa2 = m2 * (sc * KX - cs * KZ + c * ph * KY)
            inv = 1.0 / mii
            bzi = bz * inv
            bti = bt * inv
            bpi = bp * inv
            A00 += m0 - bz * bzi
            A01 += -Sx - bz * bti
            A02 += m0y - bz * bpi
            A11 += Htt - bt * bti
            A12 += -y * Sx - bt * bpi
            A22 += Hpp - bp * bpi
            arms.append((Qz, Qt, Qp, Qa0, tst, Qa2, bz, bt, bp, inv, bzi, bti, bpi))
            rec_Ft[i] = Ft
            rec_zr[i] = zr
            rec_p[i] = pg
            rec_len[i] = ln
            i += 1
        rear = []  # per rear corner: its (tau-free) contributions to r and its back-substitution entry
        j = 4
        for (xW, y, zW0, m, Fr0, kr, crb, crr, slo, shi, krs, _delay, _side) in self._rear_c:
            sj = x[3 + j]
            sdj = x[12 + j]
            zk = zW0 - sj
            bz = -m
            bt = m * (xW - zk * th)
            bp = -m * (y + zk * ph)
            mss = m * (th2p1 + ph * ph)
            kX = -2.0 * sdj * thd
            kY = 2.0 * sdj * phd
            ZW = z + zk - xW * th + y * ph
            ZWd = zd - sdj - xW * thd + y * phd
            if rv is None:
                zr = 0.0
                zrd = 0.0
            else:
                zr, zrd = rv[j]
            Ft = tyre_force(zr - (ZW + hcg_R0), zrd - ZWd, kt, ct)
            # passive spring/damper with one-sided stops (the stop law of the arms, on s, without damping)
            Fr = Fr0 - kr * sj - (crr if sdj > 0.0 else crb) * sdj + stop_torque(sj, sdj, slo, shi, krs, 0.0)
            mg = m * g
            Qz = Ft - mg
            Qt = mg * xW - Ft * xW - m * zk * kX
            Qp = (Ft - mg) * y + m * zk * kY
            Qs = mg - Ft + Fr - m * (ph * kY - th * kX)
            inv = 1.0 / mss
            bzi = bz * inv
            bti = bt * inv
            bpi = bp * inv
            A00 += m - bz * bzi
            A01 += -m * xW - bz * bti
            A02 += m * y - bz * bpi
            A11 += m * (xW * xW + zk * zk) - bt * bti
            A12 += -m * xW * y - bt * bpi
            A22 += m * (y * y + zk * zk) - bp * bpi
            rear.append((Qz - bz * Qs * inv, Qt - bt * Qs * inv, Qp - bp * Qs * inv, (bzi, bti, bpi, Qs * inv)))
            rec_Ft[j] = Ft
            rec_zr[j] = zr
            j += 1
        # symmetric 3x3 hull solve (Cramer / adjugate)
        C00 = A11 * A22 - A12 * A12
        C01 = A02 * A12 - A01 * A22
        C02 = A01 * A12 - A02 * A11
        C11 = A00 * A22 - A02 * A02
        C12 = A01 * A02 - A00 * A12
        C22 = A00 * A11 - A01 * A01
        idet = 1.0 / (A00 * C00 + A01 * C01 + A02 * C02)
        return (arms, rear, C00, C01, C02, C11, C12, C22, idet, -Ms * g, (rec_Ft, rec_zr, rec_p, rec_len),
                self._m_grade)

    @staticmethod
    def _finish(part: tuple, tau: Sequence[float]) -> list[float]:
        """Generalised accelerations q_ddot (9) from a :meth:`_partial` evaluation and applied torques tau (4).

        Unrolled over the four arms and two rear corners, in the accumulation order of the one-piece solve.
        """
        (a1, a2, a3, a4), (e1, e2), C00, C01, C02, C11, C12, C22, idet, r0, _, m_grade = part
        Qz, Qt, Qp, Qa0, tst, Qa2, bz, bt, bp, inv, z1, t1, p1 = a1
        Qa = Qa0 + tau[0] + tst - Qa2
        r0 += Qz - bz * Qa * inv
        r1 = m_grade + (Qt - bt * Qa * inv)  # m_grade = 0.0 unless a road grade is set
        r2 = 0.0 + (Qp - bp * Qa * inv)
        q1 = Qa * inv
        Qz, Qt, Qp, Qa0, tst, Qa2, bz, bt, bp, inv, z2, t2, p2 = a2
        Qa = Qa0 + tau[1] + tst - Qa2
        r0 += Qz - bz * Qa * inv
        r1 += Qt - bt * Qa * inv
        r2 += Qp - bp * Qa * inv
        q2 = Qa * inv
        Qz, Qt, Qp, Qa0, tst, Qa2, bz, bt, bp, inv, z3, t3, p3 = a3
        Qa = Qa0 + tau[2] + tst - Qa2
        r0 += Qz - bz * Qa * inv
        r1 += Qt - bt * Qa * inv
        r2 += Qp - bp * Qa * inv
        q3 = Qa * inv
        Qz, Qt, Qp, Qa0, tst, Qa2, bz, bt, bp, inv, z4, t4, p4 = a4
        Qa = Qa0 + tau[3] + tst - Qa2
        r0 += Qz - bz * Qa * inv
        r1 += Qt - bt * Qa * inv
        r2 += Qp - bp * Qa * inv
        q4 = Qa * inv
        d0, d1, d2, (z5, t5, p5, q5) = e1
        r0 += d0
        r1 += d1
        r2 += d2
        d0, d1, d2, (z6, t6, p6, q6) = e2
        r0 += d0
        r1 += d1
        r2 += d2
        zdd = (C00 * r0 + C01 * r1 + C02 * r2) * idet
        thdd = (C01 * r0 + C11 * r1 + C12 * r2) * idet
        phdd = (C02 * r0 + C12 * r1 + C22 * r2) * idet
        return [zdd, thdd, phdd,
                q1 - (z1 * zdd + t1 * thdd + p1 * phdd), q2 - (z2 * zdd + t2 * thdd + p2 * phdd),
                q3 - (z3 * zdd + t3 * thdd + p3 * phdd), q4 - (z4 * zdd + t4 * thdd + p4 * phdd),
                q5 - (z5 * zdd + t5 * thdd + p5 * phdd), q6 - (z6 * zdd + t6 * thdd + p6 * phdd)]

    def _accel(self, t: float, x: Sequence[float], tau: Sequence[float]) -> list[float]:
        """Generalised accelerations q_ddot (9) at state x (18 floats) with applied torques tau (4, saturated).

        Plant-spec §3.2, arrowhead Schur-complement solve (:meth:`_partial` + :meth:`_finish`).
        """
        return self._finish(self._partial(x, self._road_values(t)), tau)

    def rhs(self, t: float, x: Sequence[float], tau: Sequence[float]) -> np.ndarray:
        """State derivative ``dx/dt = [q_dot, q_ddot]`` (plant-spec §3.2).

        Parameters
        ----------
        t : float
            Time [s] (road input).
        x : array_like
            State ``[q, q_dot]`` (18,).
        tau : array_like
            Commanded arm torques (FL, FR, ML, MR) [N m]; saturated to ``+-tau_max`` as in :meth:`step`.

        Returns
        -------
        numpy.ndarray
            (18,) derivative.
        """
        xs = [float(v) for v in x]
        if len(xs) != 18:
            raise ValueError(f"Vehicle.rhs: x must have 18 entries (got {len(xs)})")
        tau_app = self._saturate(tau)
        return np.array(xs[9:] + self._accel(float(t), xs, tau_app))

    # ------------------------------------------------------------------------------------------------ stepping
    def _saturate(self, tau_cmd: Sequence[float]) -> list[float]:
        if len(tau_cmd) != 4:
            raise ValueError(f"tau_cmd must hold 4 torques (FL, FR, ML, MR) [N m] (got {len(tau_cmd)})")
        tm = self._tau_max
        a, b, c, d = float(tau_cmd[0]), float(tau_cmd[1]), float(tau_cmd[2]), float(tau_cmd[3])
        if -tm <= a <= tm and -tm <= b <= tm and -tm <= c <= tm and -tm <= d <= tm:  # within the limit (no NaN)
            return [a, b, c, d]
        return [saturate(a, tm), saturate(b, tm), saturate(c, tm), saturate(d, tm)]

    def _rk4(self, t: float, h: float, x: list[float], tau: list[float]) -> list[float]:
        partial = self._partial
        finish = self._finish
        roads = self._road_values
        hh = 0.5 * h
        rv = roads(t)
        part = self._part
        if part is not None and part[0] is x and part[1] == rv:  # the end-of-step evaluation of the last step
            p1 = part[2]
        else:
            p1 = partial(x, rv)
        d1 = x[9:] + finish(p1, tau)
        x2 = [xi + hh * di for xi, di in zip(x, d1)]  # noqa: B905 - 18 and 18
        rv = roads(t + hh)
        d2 = x2[9:] + finish(partial(x2, rv), tau)
        x3 = [xi + hh * di for xi, di in zip(x, d2)]  # noqa: B905
        d3 = x3[9:] + finish(partial(x3, rv), tau)
        x4 = [xi + h * di for xi, di in zip(x, d3)]  # noqa: B905
        d4 = x4[9:] + finish(partial(x4, roads(t + h)), tau)
        h6 = h / 6.0
        return [xi + h6 * (k1 + 2.0 * (k2 + k3) + k4)
                for xi, k1, k2, k3, k4 in zip(x, d1, d2, d3, d4)]  # noqa: B905

    def step(self, t: float, dt: float, tau_cmd: Sequence[float]) -> None:
        """Advance the state from ``t`` to ``t + dt`` with the torque commands held (plant-spec §5).

        ``n_sub`` classical RK4 steps of ``dt / n_sub``; afterwards the outputs are evaluated at the end-of-step state
        with the held input.

        Parameters
        ----------
        t : float
            Time at the current state [s] (the caller's ``t0 + k h``).
        dt : float
            Step size [s], > 0.
        tau_cmd : sequence of float
            Torque commands (FL, FR, ML, MR) [N m], + increases a; saturated to ``+-tau_max``.

        Raises
        ------
        ValueError
            If dt <= 0, or tau_cmd is not 4 numbers or contains NaN.
        StrutVolumeError
            If a strut's gas volume falls below the guard.
        FloatingPointError
            If the state becomes non-finite.
        """
        t = float(t)
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"Vehicle.step: dt must be a finite step > 0 s (got {dt!r})")
        tau = self._saturate(tau_cmd)
        if self._actuator is not None:
            tau = self._actuator.apply(tau, dt)
        x = self._x
        n = self.n_sub
        if n == 1:
            x = self._rk4(t, dt, x, tau)
        else:
            h = dt / n
            for k in range(n):
                x = self._rk4(t + k * h, h, x, tau)
        if not all(map(math.isfinite, x)):
            raise FloatingPointError(f"Vehicle.step: the state became non-finite at t = {t + dt!r} s")
        self._x = x
        self.t = t + dt
        self._tau = tau
        self._update_outputs()

    def reset(self, t: float = 0.0) -> None:
        """Return to the static design state (q = q0, q_dot = 0) with tau = 0 and re-evaluate the outputs (§3.4).

        Parameters
        ----------
        t : float, optional
            Time of the reset state [s].
        """
        self._x = list(self._q0) + [0.0] * 9
        self.t = float(t)
        self._tau = [0.0, 0.0, 0.0, 0.0]
        if self._actuator is not None:
            self._actuator.reset()
        if self._sensors is not None:
            self._sensors.reset()
        self._update_outputs()

    def get_state(self) -> tuple:
        """Opaque snapshot of the complete model state (state vector, time, held input, outputs, accelerations).

        :meth:`set_state` restores it bit-for-bit, so a replay from a snapshot reproduces the same bits (FMI
        get/setFMUstate).

        Returns
        -------
        tuple
            Immutable snapshot; pass it to :meth:`set_state` unchanged.
        """
        extra = (None if self._actuator is None else self._actuator.get_state(),
                 None if self._sensors is None else self._sensors.get_state())
        return (tuple(self._x), self.t, tuple(self._tau), dict(self._outputs), tuple(self._acc), extra)

    def set_state(self, state: tuple) -> None:
        """Restore a snapshot taken by :meth:`get_state`.

        Parameters
        ----------
        state : tuple
            Snapshot from :meth:`get_state` (of a vehicle with the same parameters and road).
        """
        try:
            x, t, tau, outputs, acc, (act, sens) = state
        except (TypeError, ValueError):
            raise ValueError("Vehicle.set_state: expected a snapshot returned by Vehicle.get_state()") from None
        if len(x) != 18 or len(tau) != 4 or len(acc) != 9 or not isinstance(outputs, dict):
            raise ValueError("Vehicle.set_state: expected a snapshot returned by Vehicle.get_state()")
        self._x = [float(v) for v in x]
        self.t = float(t)
        self._tau = [float(v) for v in tau]
        self._outputs = dict(outputs)
        self._acc = [float(v) for v in acc]
        if self._actuator is not None and act is not None:
            self._actuator.set_state(act)
        if self._sensors is not None and sens is not None:
            self._sensors.set_state(sens)

    def set_x(self, x: Sequence[float], t: float | None = None) -> None:
        """Set the state vector directly (initial conditions, tests); outputs are re-evaluated with the held input.

        Parameters
        ----------
        x : array_like
            State ``[q, q_dot]`` (18,), see :data:`STATE_NAMES`.
        t : float, optional
            New current time [s]; default: unchanged.
        """
        xs = [float(v) for v in x]
        if len(xs) != 18 or not all(map(math.isfinite, xs)):
            raise ValueError(f"Vehicle.set_x: x must hold 18 finite numbers (got {x!r})")
        self._x = xs
        if t is not None:
            self.t = float(t)
        self._update_outputs()

    # ------------------------------------------------------------------------------------------------ outputs
    def _update_outputs(self) -> None:
        x = self._x
        tau = self._tau
        rv = self._road_values(self.t)
        part = self._partial(x, rv)
        self._part = (x, rv, part)  # reused as the first RK4 stage of the next step (same state and road values)
        acc = self._finish(part, tau)
        if not all(map(math.isfinite, acc)):  # a finite but runaway state (e.g. |a| ~ 1e58 rad): no output is a number
            raise FloatingPointError(f"Vehicle: the accelerations became non-finite at t = {self.t!r} s; the state "
                                     "has left the model's range (an unstable loop or an unlimited torque)")
        zdd, thdd, phdd = acc[0], acc[1], acc[2]
        z, th, ph = x[0], x[1], x[2]
        aFL, aFR, aML, aMR = x[3], x[4], x[5], x[6]
        wFL, wFR, wML, wMR = x[12], x[13], x[14], x[15]
        xd, yd, xc, yc, x_mid, L, s0 = self._out_c
        Ft, zr, pg, ln = part[10]
        ls = self._l_s
        sin = math.sin
        zd, thd, phd = x[9], x[10], x[11]
        (xv1, yv1), (xv2, yv2), (xv3, yv3), (xv4, yv4) = self._vel_c
        acc_d = zdd - xd * thdd
        acc_m = zdd - x_mid * thdd
        sens = self._sensors
        if sens is None:
            meas = (aFL, aFR, aML, aMR, acc_d, acc_m)
        else:
            ad_m, am_m = sens.accelerations([acc_d, acc_m], th)
            meas = (sens.angle(aFL), sens.angle(aFR), sens.angle(aML), sens.angle(aMR), ad_m, am_m)
        self._outputs = {
            "a_FL": aFL, "a_FR": aFR, "a_ML": aML, "a_MR": aMR,
            "adot_FL": wFL, "adot_FR": wFR, "adot_ML": wML, "adot_MR": wMR,
            "acc_driver": acc_d,
            "acc_driver_full": zdd - xd * thdd + yd * phdd,
            "acc_hull_mid": acc_m,
            "acc_heave": zdd,
            "acc_crew": zdd - xc * thdd + yc * phdd,
            "acc_pitch": thdd, "acc_roll": phdd,
            "heave": z, "pitch": th, "roll": ph,
            "defl_FL": L * (s0 - sin(aFL)), "defl_FR": L * (s0 - sin(aFR)),
            "defl_ML": L * (s0 - sin(aML)), "defl_MR": L * (s0 - sin(aMR)),
            "defl_RL": -x[7], "defl_RR": -x[8],
            "tyre_FL": Ft[0], "tyre_FR": Ft[1], "tyre_ML": Ft[2], "tyre_MR": Ft[3], "tyre_RL": Ft[4], "tyre_RR": Ft[5],
            "contact_FL": 1.0 if Ft[0] > 0.0 else 0.0, "contact_FR": 1.0 if Ft[1] > 0.0 else 0.0,
            "contact_ML": 1.0 if Ft[2] > 0.0 else 0.0, "contact_MR": 1.0 if Ft[3] > 0.0 else 0.0,
            "contact_RL": 1.0 if Ft[4] > 0.0 else 0.0, "contact_RR": 1.0 if Ft[5] > 0.0 else 0.0,
            "p_FL": pg[0], "p_FR": pg[1], "p_ML": pg[2], "p_MR": pg[3],
            "stroke_FL": ls[0] - ln[0], "stroke_FR": ls[1] - ln[1],
            "stroke_ML": ls[2] - ln[2], "stroke_MR": ls[3] - ln[3],
            "tau_app_FL": tau[0], "tau_app_FR": tau[1], "tau_app_ML": tau[2], "tau_app_MR": tau[3],
            "power_FL": tau[0] * wFL, "power_FR": tau[1] * wFR, "power_ML": tau[2] * wML, "power_MR": tau[3] * wMR,
            "road_FL": zr[0], "road_FR": zr[1], "road_ML": zr[2], "road_MR": zr[3], "road_RL": zr[4], "road_RR": zr[5],
            "driver_z": z - xd * th + yd * ph,
            "crew_z": z - xc * th + yc * ph,
            "vel_body_FL": zd - xv1 * thd + yv1 * phd, "vel_body_FR": zd - xv2 * thd + yv2 * phd,
            "vel_body_ML": zd - xv3 * thd + yv3 * phd, "vel_body_MR": zd - xv4 * thd + yv4 * phd,
            "a_meas_FL": meas[0], "a_meas_FR": meas[1], "a_meas_ML": meas[2], "a_meas_MR": meas[3],
            "acc_meas_driver": meas[4], "acc_meas_hull_mid": meas[5],
        }
        self._acc = acc

    @property
    def outputs(self) -> dict[str, float]:
        """Outputs at the current state (plant-spec §3.5), name -> value; see :data:`OUTPUT_UNITS`."""
        return self._outputs

    @property
    def qdd(self) -> np.ndarray:
        """Generalised accelerations q_ddot (9,) at the current state with the held input."""
        return np.array(self._acc)

    def __getattr__(self, name: str) -> float:
        # outputs as attributes (only reached when normal lookup fails)
        outputs = self.__dict__.get("_outputs")
        if outputs is not None and name in outputs:
            return outputs[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ------------------------------------------------------------------------------------------------ energy
    def energy(self, x: Sequence[float] | None = None, t: float | None = None) -> float:
        """Total mechanical energy [J]: kinetic + gravity + tyre + gas + rear springs + stops (plant-spec §5, §6).

        Computed independently of the mass-matrix assembly, from the point velocities of the §3.2 position field
        (``Z_k = z + z_k - x_k theta + y_k phi`` etc.).  Gravity is referred to the static design state; the tyre
        deflection uses the road at time ``t``.

        Parameters
        ----------
        x : array_like, optional
            State (18,); default the current state.
        t : float, optional
            Time [s] for the road height; default the current time.

        Returns
        -------
        float
            Energy [J].
        """
        xs = list(self._x) if x is None else [float(v) for v in x]
        t = self.t if t is None else float(t)
        p, d = self.params, self.design
        arm, tyre, rear = p.arm, p.tyre, p.rear
        geo = d.geometry
        g = p.g
        z, th, ph = xs[0], xs[1], xs[2]
        zd, thd, phd = xs[9], xs[10], xs[11]
        E = 0.5 * (p.M_s * zd * zd + p.I_yy * thd * thd + p.I_xx * phd * phd) + p.M_s * g * z

        def point_energy(m: float, xk: float, yk: float, zk: float, dxk: float, dzk: float, rate: float) -> float:
            Zd = zd + dzk * rate - dxk * rate * th - xk * thd + yk * phd
            Xd = dxk * rate + dzk * rate * th + zk * thd
            Yd = -dzk * rate * ph - zk * phd
            Zk = z + zk - xk * th + yk * ph
            return 0.5 * m * (Zd * Zd + Xd * Xd + Yd * Yd) + m * g * Zk

        def tyre_energy(Z_wheel: float, corner: int) -> float:
            if self._road is None:
                zr = 0.0
            else:
                zr = self._road.z_zdot(t, self._wheel_delay[corner], corner % 2)[0]
            dl = zr - (Z_wheel + p.h_cg - tyre.R0)
            return 0.5 * tyre.k_t * dl * dl if dl > 0.0 else 0.0

        for i, cst in enumerate(self._arm_c):
            xP, zP, y = cst[0], cst[1], cst[2]
            a, ad = xs[3 + i], xs[12 + i]
            for m, xi in ((arm.m_arm, arm.r_arm), (arm.m_w, arm.L_a)):
                xk, zk, dxk, dzk, _, _ = geo.point(a, xi, 0.0)
                E += point_energy(m, xP + xk, y, zP + zk, dxk, dzk, ad)
            w = ad - thd
            E += 0.5 * arm.I_arm_cg * w * w
            xw, zw, _, _, _, _ = geo.wheel(a)
            E += tyre_energy(z + zP + zw - (xP + xw) * th + y * ph, i)
            E += gas_potential(geo.strut(a)[0], self._arm_design[i])
            E += stop_potential(a, arm.a_stop_lo, arm.a_stop_hi, arm.k_stop)
        for j, rear_c in enumerate(self._rear_c):
            xW, y, zW0 = rear_c[0], rear_c[1], rear_c[2]
            sj, sdj = xs[7 + j], xs[16 + j]
            zk = zW0 - sj
            E += point_energy(rear.m_r, xW, y, zk, 0.0, -1.0, sdj)
            E += tyre_energy(z + zk - xW * th + y * ph, 4 + j)
            E += -d.rear_preload * sj + 0.5 * rear.k_r * sj * sj
            E += stop_potential(sj, rear.s_lo, rear.s_hi, rear.k_rstop)
        # refer gravity to the static design state (constant offset)
        return E - self._E_ref_gravity()

    def _E_ref_gravity(self) -> float:
        ref = self.__dict__.get("_e_ref")
        if ref is None:
            p, d = self.params, self.design
            arm = p.arm
            geo = d.geometry
            ref = 0.0
            for cst in self._arm_c:
                for m, xi in ((arm.m_arm, arm.r_arm), (arm.m_w, arm.L_a)):
                    ref += m * p.g * (cst[1] + geo.point(arm.a0, xi, 0.0)[1])
            for rear_c in self._rear_c:
                ref += p.rear.m_r * p.g * rear_c[2]
            self._e_ref = ref
        return ref

    # ------------------------------------------------------------------------------------------------ helpers
    def _static_equilibrium(self) -> list[float]:
        """Static equilibrium coordinates (9) of a varied plant on a flat road with tau = 0 (Newton, FD Jacobian)."""
        zero = [0.0] * 9
        tau0 = [0.0, 0.0, 0.0, 0.0]

        def f(q: np.ndarray) -> np.ndarray:
            return np.array(self._finish(self._partial(list(q) + zero, None), tau0))

        q = np.array(self._q0, dtype=float)
        r = f(q)
        for _ in range(50):
            if np.max(np.abs(r)) < 1e-10:
                break
            jac = np.empty((9, 9))
            for k in range(9):
                dq = np.zeros(9)
                dq[k] = 1e-7
                jac[:, k] = (f(q + dq) - f(q - dq)) / 2e-7
            q = q - np.linalg.solve(jac, r)
            r = f(q)
        else:
            raise ValueError(f"Vehicle: no static equilibrium found for the varied plant {self.realism!r} "
                             f"(residual {np.max(np.abs(r)):.3g})")
        return [float(v) for v in q]

    def static_residual(self) -> float:
        """Static residual ``||q_ddot||_inf`` at the current state with the held input (plant-spec §6 test 1).

        Returns
        -------
        float
            Largest |generalised acceleration| [m/s^2 or rad/s^2].
        """
        return max(abs(v) for v in self._accel(self.t, self._x, self._tau))


def _vary(params: VehicleParams, design: VehicleDesign, r: Realism) -> tuple[VehicleParams, VehicleDesign]:
    """Parameters and design of the varied plant (plant.realism): payload, precharge, damping, tyre stiffness.

    The hardware of the nominal design is kept (strut precharge x ``gas_precharge_scale``, mounts, rear preload,
    static wheel heights); a payload moves the hull CG to ``x_c = m_p x_p / (M_s + m_p)``, so every hull-frame x is
    re-expressed from the new CG, and I_yy gains the parallel-axis terms of hull and payload.
    """
    mp = float(r.payload_mass)
    ms = params.M_s
    xc = mp * r.payload_x / (ms + mp) if mp else 0.0
    i_yy = params.I_yy + ms * xc * xc + mp * (r.payload_x - xc) ** 2 if mp else params.I_yy
    ds, gs = r.damping_scale, r.gas_precharge_scale

    def shift(t: tuple[float, float, float]) -> tuple[float, float, float]:
        return (t[0] - xc, t[1], t[2])

    p2 = replace(params, m_total=params.m_total + mp, I_yy=i_yy, x_axles=shift(params.x_axles),
                 driver_seat=shift(params.driver_seat), crew_seat=shift(params.crew_seat),
                 tyre=replace(params.tyre, k_t=params.tyre.k_t * r.tyre_stiffness_scale),
                 rear=replace(params.rear, c_r_bump=params.rear.c_r_bump * ds, c_r_reb=params.rear.c_r_reb * ds))

    def strut(sd):
        return replace(sd, p_s=sd.p_s * gs, c1=sd.c1 * ds, c2_bump=sd.c2_bump * ds, c2_reb=sd.c2_reb * ds)

    d2 = replace(design, strut_front=strut(design.strut_front), strut_mid=strut(design.strut_mid),
                 pivots=((design.pivots[0][0] - xc, design.pivots[0][1]),
                         (design.pivots[1][0] - xc, design.pivots[1][1])))
    return p2, d2
