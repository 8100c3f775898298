"""Nonlinear trailing-arm quarter car, 2 DOF (y_b, a) (plant-spec §2.3-§2.5, §5).

Equations of motion (Lagrange, §2.3), with m_T = M_q + m_arm + m_w, S = m_arm r_arm + m_w L_a,
I_P = I_cg + m_arm r_arm^2 + m_w L_a^2::

    [ m_T      -S cos a ] [y_b'']   [ F_t - m_T g - S sin a a'^2                              ]
    [ -S cos a   I_P    ] [ a'' ] = [ S g cos a + F_s(l, l') l'(a) - F_t L_a cos a + tau + tau_stop ]

y_b = vertical displacement of the pivot (body) from its design position; a = arm angle (+ = rebound, §0).  Absolute
wheel-centre height ``z_W = z_P0 + y_b - L_a sin a`` with ``z_P0 = R0 - delta0 + L_a sin a0``, ``delta0 = m_T g/k_t``.
Force elements: :mod:`.elements`; kinematics: :mod:`.geometry`.  Integration: fixed-step classical RK4
with ``n_sub`` sub-steps, inputs held over the step (§5).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import replace

import numpy as np

from .elements import (
    StrutVolumeError,
    gas_potential,
    gas_state,
    saturate,
    stop_potential,
    stop_torque,
)
from .geometry import ArmGeometry, design_corner, static_strut_moment
from .params import QuarterCarParams, StrutDesign, StrutParams
from .realism import Actuator, Realism, Sensors

__all__ = [
    "QuarterCar",
    "static_equilibrium",
    "static_torque",
    "linearize",
    "transfer_function",
    "describing_function_damping",
    "resolve_corner",
]


def resolve_corner(params: QuarterCarParams) -> tuple[ArmGeometry, StrutDesign]:
    """Geometry and resolved strut of the quarter car (design mode §2.4 with F_t0 = m_T g if p_s/V_s not given).

    Parameters
    ----------
    params : QuarterCarParams
        Quarter-car parameters.

    Returns
    -------
    (ArmGeometry, StrutDesign)
    """
    return ArmGeometry(params.arm), design_corner(params.arm, params.strut, params.wheel_load, params.g)


def _make_accel(params: QuarterCarParams, geo: ArmGeometry, sd: StrutDesign):
    """Build the scalar right-hand side ``accel(y, a, yd, ad, tau, zr, zrd)`` (§2.3) with constants bound."""
    arm, tyre = params.arm, params.tyre
    m_T = params.total_mass
    S = arm.first_moment
    I_P = arm.inertia_pivot
    g = params.g
    L_a = arm.L_a
    k_t, c_t = tyre.k_t, tyre.c_t
    a_lo, a_hi, k_stop, c_stop = arm.a_stop_lo, arm.a_stop_hi, arm.k_stop, arm.c_stop
    delta0 = m_T * g / k_t
    # delta = z_r - (z_W - R0) = z_r - y + L_a sin a - z_c,   z_c = z_P0 - R0 = L_a sin a0 - delta0
    z_c = L_a * math.sin(arm.a0) - delta0
    m_T_g = m_T * g
    S_g = S * g
    mI = m_T * I_P
    cos, sin, sqrt = math.cos, math.sin, math.sqrt
    # geometry.strut_lever, elements.strut_force / gas_state / tyre_force / stop_torque are inlined below with
    # their exact operation order (same bits, no per-call overhead); a gas-volume violation is raised by gas_state
    xi_D, eta_D, x_U, z_U = geo.xi_D, geo.eta_D, geo.x_U, geo.z_U
    V_s, A_p, l_s, p_s, n_poly, p_atm = sd.V_s, sd.A_p, sd.l_s, sd.p_s, sd.n_poly, sd.p_atm
    V_min = sd.V_min_frac * sd.V_s
    c1, c2_bump, c2_reb = sd.c1, sd.c2_bump, sd.c2_reb

    def accel(y: float, a: float, yd: float, ad: float, tau: float, zr: float, zrd: float):
        ca = cos(a)
        sa = sin(a)
        xd = -xi_D * ca - eta_D * sa
        zd = -xi_D * sa + eta_D * ca
        rx = xd - x_U
        rz = zd - z_U
        ln = sqrt(rx * rx + rz * rz)
        l1 = (rz * xd - rx * zd) / ln
        V = V_s + A_p * (ln - l_s)
        if not V >= V_min:  # also catches NaN
            gas_state(ln, sd)
        p = p_s * (V_s / V) ** n_poly
        ldot = l1 * ad
        F_s = (p - p_atm) * A_p - (c1 + (c2_reb if ldot > 0.0 else c2_bump) * abs(ldot)) * ldot
        LCa = L_a * ca
        defl = zr - y + L_a * sa - z_c
        if defl <= 0.0:
            F_t = 0.0
        else:
            F_t = k_t * defl + c_t * (zrd - yd + LCa * ad)
            if not F_t > 0.0:
                F_t = 0.0
        if a < a_lo:
            tst = k_stop * (a_lo - a) - (c_stop * ad if ad < 0.0 else 0.0)
        elif a > a_hi:
            tst = -k_stop * (a - a_hi) - (c_stop * ad if ad > 0.0 else 0.0)
        else:
            tst = 0.0
        Q1 = F_t - m_T_g - S * sa * ad * ad
        Q2 = S_g * ca + F_s * l1 - F_t * LCa + tau + tst
        Sc = S * ca
        det = mI - Sc * Sc
        return (I_P * Q1 + Sc * Q2) / det, (m_T * Q2 + Sc * Q1) / det, F_t, p, ln, F_s

    return accel


class QuarterCar:
    """Nonlinear trailing-arm quarter car with actuator torque at the pivot (plant-spec §2.3, §5).

    Parameters
    ----------
    params : QuarterCarParams, optional
        Parameter set (default: §4.2 front corner).
    road : object, optional
        Road under the wheel with ``z_zdot(t, delay=0.0, side=0) -> (z_r, z_r_dot)`` (e.g. ``plant.roads``);
        ``None`` = flat road.  Evaluated analytically at the RK4 stage times.
    n_sub : int, optional
        RK4 sub-steps per :meth:`step` (1, 2, 4 ...).
    start_angle : float, optional
        Start at rest at this arm angle instead of static equilibrium (see :meth:`reset`).

    Attributes
    ----------
    arm_angle, arm_rate : float
        a [rad], a_dot [rad/s].
    acc_body : float
        y_b'' [m/s^2], kinematic vertical body acceleration (gravity removed), from the RHS at the end-of-step state.
    body_z : float
        y_b [m].
    tyre_force, strut_pressure, strut_length, strut_force : float
        F_t [N], p [Pa], l [m], F_s [N].
    tau_applied : float
        Saturated actuator torque [N m] held over the last step.
    road_z_used : float
        Road height under the wheel at the end of the step [m].
    road_zdot_used : float
        Road height rate under the wheel at the end of the step [m/s] (part of the state a face saves).
    wheel_z : float
        Absolute (world) wheel-centre displacement from its design position, ``y_b - L_a (sin a - sin a0)`` [m].
    suspension_deflection : float
        ``L_a (sin a0 - sin a)`` [m], compression positive.
    contact : bool
        True while the tyre transmits force (F_t > 0).
    """

    def __init__(
        self,
        params: QuarterCarParams | None = None,
        road=None,
        n_sub: int = 1,
        start_angle: float | None = None,
        realism: Realism | None = None,
    ) -> None:
        self.params = QuarterCarParams() if params is None else params
        if not isinstance(self.params, QuarterCarParams):
            raise ValueError(f"QuarterCar.params must be a QuarterCarParams (got {type(self.params).__name__})")
        self.realism = Realism() if realism is None else realism
        if not isinstance(self.realism, Realism):
            raise ValueError(f"QuarterCar.realism must be a plant.realism.Realism (got {realism!r})")
        self.nominal_params = self.params
        if not self.realism.nominal_plant:
            self.params = vary_quarter_car(self.params, self.realism)
        self._actuator = None if self.realism.ideal_actuator else Actuator(1, self.realism)
        self._sensors = None if self.realism.ideal_sensors else Sensors(self.realism, self.nominal_params.g)
        if isinstance(n_sub, bool) or not isinstance(n_sub, (int, np.integer)) or n_sub < 1:
            raise ValueError(f"QuarterCar.n_sub must be an integer >= 1 (got {n_sub!r})")
        if road is not None and not callable(getattr(road, "z_zdot", None)):
            raise ValueError("QuarterCar.road must provide z_zdot(t, delay=0.0, side=0) -> (z, zdot) or be None")
        self.road = road
        self.n_sub = int(n_sub)
        self.geometry, self.strut_design = resolve_corner(self.params)
        self._accel = _make_accel(self.params, self.geometry, self.strut_design)
        arm = self.params.arm
        self._L_a = arm.L_a
        self._sin_a0 = math.sin(arm.a0)
        self._tau_max = self.params.tau_max
        self._static = static_equilibrium(self.params) if not self.params.strut.design_mode else (arm.a0, 0.0)
        self.reset(start_angle)

    # ------------------------------------------------------------------ state
    def reset(self, start_angle: float | None = None, t: float = 0.0) -> None:
        """Return to the static state (plant-spec §2.4).

        Parameters
        ----------
        start_angle : float, optional
            ``None``: static equilibrium with tau = 0 (design mode: exactly (y_b, a) = (0, a0)).  Otherwise start at
            rest at this arm angle with the static tyre load (``y_b = L_a (sin a - sin a0)``): a non-equilibrium start
            that settles.  Must lie within the stops.
        t : float, optional
            Time at which the road is evaluated for the initial outputs [s].
        """
        arm = self.params.arm
        if start_angle is None:
            a, y = self._static
        else:
            if not (isinstance(start_angle, numbers.Real) and math.isfinite(start_angle)):
                raise ValueError(f"QuarterCar.reset: start_angle must be a finite angle in rad (got {start_angle!r})")
            if not (arm.a_stop_lo <= start_angle <= arm.a_stop_hi):
                raise ValueError(
                    f"QuarterCar.reset: start_angle = {start_angle} rad must lie within the stops "
                    f"[ArmParams.a_stop_lo, ArmParams.a_stop_hi] = [{arm.a_stop_lo}, {arm.a_stop_hi}]"
                )
            a = float(start_angle)
            y = self._L_a * (math.sin(a) - self._sin_a0)
        self._y, self._a, self._yd, self._ad = float(y), float(a), 0.0, 0.0
        self._cache: tuple[tuple[float, float, float], float, float] | None = None
        if self._actuator is not None:
            self._actuator.reset()
        if self._sensors is not None:
            self._sensors.reset()
        zr, zrd = self._road_at(t)
        self._outputs(0.0, zr, zrd)

    def get_state(self) -> np.ndarray:
        """Copy of the full internal state ``x = [y_b, a, y_b_dot, a_dot]`` (SI)."""
        return np.array([self._y, self._a, self._yd, self._ad], dtype=float)

    def set_state(self, x) -> None:
        """Set the state ``x = [y_b, a, y_b_dot, a_dot]``; outputs are recomputed with the last held inputs."""
        v = [float(c) for c in np.asarray(x, dtype=float).reshape(-1)]
        if len(v) != 4 or not all(math.isfinite(c) for c in v):
            raise ValueError(f"QuarterCar.set_state: x must be 4 finite numbers [y_b, a, yb_dot, a_dot] (got {x!r})")
        prev = (self._y, self._a, self._yd, self._ad)
        self._y, self._a, self._yd, self._ad = v
        self._cache = None
        try:
            self._outputs(self.tau_applied, self.road_z_used, self.road_zdot_used)
        except StrutVolumeError:
            self._y, self._a, self._yd, self._ad = prev
            raise

    # ------------------------------------------------------------------ dynamics
    def rhs(self, t: float, x, tau_applied: float, road_z: float, road_zdot: float) -> np.ndarray:
        """State derivative ``xdot = f(x)`` of §2.3 for given (already saturated) torque and road input.

        Parameters
        ----------
        t : float
            Time [s] (the model is autonomous given the inputs; kept for the usual signature).
        x : array_like
            ``[y_b, a, y_b_dot, a_dot]``.
        tau_applied : float
            Actuator torque [N m].
        road_z, road_zdot : float
            Road height [m] and rate [m/s] under the wheel.

        Returns
        -------
        numpy.ndarray
            ``[y_b_dot, a_dot, y_b'', a'']``.
        """
        y, a, yd, ad = (float(c) for c in x)
        r = self._accel(y, a, yd, ad, float(tau_applied), float(road_z), float(road_zdot))
        return np.array([yd, ad, r[0], r[1]])

    def _road_at(self, t: float) -> tuple[float, float]:
        if self.road is None:
            return 0.0, 0.0
        z, zd = self.road.z_zdot(t)
        return float(z), float(zd)

    def step(self, t: float, dt: float, tau_cmd: float, road_z: float | None = None, road_zdot: float = 0.0) -> None:
        """Advance from t to t + dt: ``n_sub`` classical RK4 sub-steps, inputs held over the step (plant-spec §5).

        Parameters
        ----------
        t : float
            Start time of the step [s] (computed by the caller as t0 + k h).
        dt : float
            Step size [s], > 0.
        tau_cmd : float
            Commanded actuator torque [N m]; saturated to +-tau_max and held (ZOH).
        road_z : float, optional
            External road height [m]; if given it overrides the road object and is held over the step (ZOH).
        road_zdot : float, optional
            External road rate [m/s], held with ``road_z``.

        Raises
        ------
        ValueError
            Bad dt, NaN command or non-finite applied torque.
        StrutVolumeError
            Strut gas volume below the guard (the state is left at the start of the step).
        RuntimeError
            Non-finite state (state left at the start of the step).
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"QuarterCar.step: dt must be a finite step > 0 s (got {dt!r})")
        tau = saturate(tau_cmd, self._tau_max)
        if not math.isfinite(tau):
            raise ValueError(
                f"QuarterCar.step: applied torque {tau!r} is not finite; pass a finite tau_cmd or set a finite "
                f"QuarterCarParams.tau_max"
            )
        if self._actuator is not None:
            tau = self._actuator.apply([tau], dt)[0]
        acc = self._accel
        road = self.road
        if road_z is not None:
            if road_zdot is None:
                raise ValueError("QuarterCar.step: road_zdot [m/s] is needed with road_z (external road)")
            zr0 = zr1 = zr2 = float(road_z)
            zd0 = zd1 = zd2 = float(road_zdot)
            if not (math.isfinite(zr0) and math.isfinite(zd0)):
                raise ValueError(f"QuarterCar.step: road_z/road_zdot must be finite (got {road_z!r}, {road_zdot!r})")
            road = None
        elif road is None:
            zr0 = zr1 = zr2 = zd0 = zd1 = zd2 = 0.0
        else:
            zr0, zd0 = road.z_zdot(t)
        y, a, yd, ad = self._y, self._a, self._yd, self._ad
        n = self.n_sub
        h = dt / n
        h2 = 0.5 * h
        h6 = h / 6.0
        cache = self._cache
        for k in range(n):
            if road is not None:
                zr1, zd1 = road.z_zdot(t + (k + 0.5) * h)
                zr2, zd2 = road.z_zdot(t + (k + 1) * h)
            if k == 0 and cache is not None and cache[0] == (tau, zr0, zd0):
                ydd1, add1 = cache[1], cache[2]
            else:
                r = acc(y, a, yd, ad, tau, zr0, zd0)
                ydd1, add1 = r[0], r[1]
            yd2 = yd + h2 * ydd1
            ad2 = ad + h2 * add1
            r = acc(y + h2 * yd, a + h2 * ad, yd2, ad2, tau, zr1, zd1)
            ydd2, add2 = r[0], r[1]
            yd3 = yd + h2 * ydd2
            ad3 = ad + h2 * add2
            r = acc(y + h2 * yd2, a + h2 * ad2, yd3, ad3, tau, zr1, zd1)
            ydd3, add3 = r[0], r[1]
            yd4 = yd + h * ydd3
            ad4 = ad + h * add3
            r = acc(y + h * yd3, a + h * ad3, yd4, ad4, tau, zr2, zd2)
            y = y + h6 * (yd + 2.0 * (yd2 + yd3) + yd4)
            a = a + h6 * (ad + 2.0 * (ad2 + ad3) + ad4)
            yd = yd + h6 * (ydd1 + 2.0 * (ydd2 + ydd3) + r[0])
            ad = ad + h6 * (add1 + 2.0 * (add2 + add3) + r[1])
            zr0, zd0 = zr2, zd2
        if not (math.isfinite(y) and math.isfinite(a) and math.isfinite(yd) and math.isfinite(ad)):
            raise RuntimeError(f"QuarterCar.step: non-finite state at t = {t + dt!r} s; reduce dt or increase n_sub")
        prev = (self._y, self._a, self._yd, self._ad)
        self._y, self._a, self._yd, self._ad = y, a, yd, ad
        try:
            self._outputs(tau, zr0, zd0)
        except StrutVolumeError:
            self._y, self._a, self._yd, self._ad = prev
            raise

    def _outputs(self, tau: float, zr: float, zrd: float) -> None:
        y, a, yd, ad = self._y, self._a, self._yd, self._ad
        ydd, add, F_t, p, ln, F_s = self._accel(y, a, yd, ad, tau, zr, zrd)
        self._cache = ((tau, zr, zrd), ydd, add)
        sa = math.sin(a)
        self.arm_angle = a
        self.arm_rate = ad
        self.arm_acc = add
        self.acc_body = ydd
        self.body_z = y
        self.body_zdot = yd
        self.tyre_force = F_t
        self.strut_pressure = p
        self.strut_length = ln
        self.strut_force = F_s
        self.tau_applied = tau
        self.road_z_used = zr
        self.road_zdot_used = zrd
        self.wheel_z = y - self._L_a * (sa - self._sin_a0)
        self.suspension_deflection = self._L_a * (self._sin_a0 - sa)
        self.contact = F_t > 0.0
        sens = self._sensors
        if sens is None:  # measured signals the controller reads (plant.realism); ideal: the true ones
            self.arm_angle_meas = a
            self.acc_body_meas = ydd
        else:
            self.arm_angle_meas = sens.angle(a)
            self.acc_body_meas = sens.accelerations([ydd])[0]

    def realism_state(self) -> tuple:
        """Snapshot of the actuator and sensor states (plant.realism) for FMI get/set state."""
        return (None if self._actuator is None else self._actuator.get_state(),
                None if self._sensors is None else self._sensors.get_state(),
                self.arm_angle_meas, self.acc_body_meas)

    def set_realism_state(self, state: tuple) -> None:
        act, sens, a_m, acc_m = state
        if self._actuator is not None and act is not None:
            self._actuator.set_state(act)
        if self._sensors is not None and sens is not None:
            self._sensors.set_state(sens)
        self.arm_angle_meas, self.acc_body_meas = a_m, acc_m

    def energy(self) -> float:
        """Total mechanical energy [J]: kinetic + gravity + tyre + gas + stop potentials (plant-spec §2.3, §6 test 5).

        Datum: y_b = 0 for gravity, the design gas volume for the gas, the undeflected tyre and stops; the tyre
        deflection uses the road height of the last output evaluation (``road_z_used``).
        """
        P = self.params
        arm, tyre = P.arm, P.tyre
        y, a, yd, ad = self._y, self._a, self._yd, self._ad
        m_T, S, I_P = P.total_mass, arm.first_moment, arm.inertia_pivot
        T = 0.5 * m_T * yd * yd - S * math.cos(a) * yd * ad + 0.5 * I_P * ad * ad
        V_grav = P.g * (m_T * y - S * math.sin(a))
        delta0 = m_T * P.g / tyre.k_t
        delta = self.road_z_used - y + arm.L_a * (math.sin(a) - self._sin_a0) + delta0
        U_t = 0.5 * tyre.k_t * delta * delta if delta > 0.0 else 0.0
        U_g = gas_potential(self.geometry.strut_lever(a)[0], self.strut_design)
        U_s = stop_potential(a, arm.a_stop_lo, arm.a_stop_hi, arm.k_stop)
        return T + V_grav + U_t + U_g + U_s


def vary_quarter_car(params: QuarterCarParams, r: Realism) -> QuarterCarParams:
    """The quarter car with the plant variations of ``r`` (plant.realism), hardware of the nominal design kept.

    The strut keeps the nominal design (explicit p_s x ``gas_precharge_scale``, V_s), so the varied corner settles to
    its own static equilibrium; ``payload_mass`` is added to the body share M_q (``payload_x`` does not apply);
    dampers x ``damping_scale``; k_t x ``tyre_stiffness_scale``; gravity normal to a grade ``g cos(road_grade)``.
    """
    sd = resolve_corner(params)[1]
    ds = r.damping_scale
    strut = StrutParams(A_p=sd.A_p, n_poly=sd.n_poly, p_atm=sd.p_atm, k_w_target=params.strut.k_w_target,
                        c1=sd.c1 * ds, c2_bump=sd.c2_bump * ds, c2_reb=sd.c2_reb * ds,
                        p_s=sd.p_s * r.gas_precharge_scale, V_s=sd.V_s, V_min_frac=sd.V_min_frac)
    return replace(params, M_q=params.M_q + r.payload_mass, strut=strut,
                   tyre=replace(params.tyre, k_t=params.tyre.k_t * r.tyre_stiffness_scale),
                   g=params.g * math.cos(r.road_grade) if r.road_grade else params.g)


# ---------------------------------------------------------------------- analysis (§2.4, §2.5)
def _residual(params: QuarterCarParams, geo: ArmGeometry, sd: StrutDesign, a: float, tau0: float) -> float:
    """Static torque balance (ii) of §2.4 incl. the stop spring: > 0 drives a up."""
    arm = params.arm
    try:
        r = static_strut_moment(geo, sd, a, params.wheel_load, arm.first_moment, params.g)
    except StrutVolumeError:
        return math.inf  # gas column exhausted: the strut pushes the arm out of bump
    return r + tau0 + stop_torque(a, 0.0, arm.a_stop_lo, arm.a_stop_hi, arm.k_stop, 0.0)


def static_torque(params: QuarterCarParams, a: float) -> float:
    """Static actuator torque tau0 that holds the arm at angle ``a`` (plant-spec §2.4 (ii), §2.5 table) [N m].

    Parameters
    ----------
    params : QuarterCarParams
        Parameters.
    a : float
        Arm angle [rad] within the stops.

    Returns
    -------
    float
        ``tau0 = -[S g cos a + F_gas(l(a)) l'(a) - m_T g L_a cos a]``.
    """
    geo, sd = resolve_corner(params)
    return -_residual(params, geo, sd, a, 0.0)


def static_equilibrium(params: QuarterCarParams, tau0: float = 0.0) -> tuple[float, float]:
    """Static equilibrium, analysis mode of plant-spec §2.4 (flat road, zero velocity, constant torque tau0).

    Solves (ii) ``S g cos a + F_gas(l(a)) l'(a) - m_T g L_a cos a + tau0 (+ stop spring) = 0`` for a by a bracketing
    bisection (scan of [a_lo - 0.1, a_hi + 0.1], stable roots only, the one nearest a0); y_b follows from (i),
    ``F_t = m_T g``: ``y_b = L_a (sin a - sin a0)``.

    Parameters
    ----------
    params : QuarterCarParams
        Parameters.
    tau0 : float, optional
        Constant actuator torque [N m] (applied as is, not saturated).

    Returns
    -------
    (a, y_b) : tuple of float
        Arm angle [rad], body displacement [m].

    Raises
    ------
    ValueError
        If no stable equilibrium exists in the scanned range.
    """
    if not math.isfinite(tau0):
        raise ValueError(f"static_equilibrium: tau0 must be finite (got {tau0!r})")
    geo, sd = resolve_corner(params)
    arm = params.arm
    lo = max(arm.a_stop_lo - 0.1, -0.5 * math.pi + 0.05)
    hi = min(arm.a_stop_hi + 0.1, 0.5 * math.pi - 0.05)
    n = 400
    grid = [lo + (hi - lo) * k / n for k in range(n + 1)]
    res = [_residual(params, geo, sd, a, tau0) for a in grid]
    brackets = []
    for k in range(n):
        if res[k] == 0.0 and (k == 0 or res[k - 1] > 0.0):
            brackets.append((grid[k], grid[k]))
        elif res[k] > 0.0 and res[k + 1] < 0.0:  # stable: torque decreases with a
            brackets.append((grid[k], grid[k + 1]))
    if not brackets:
        raise ValueError(
            f"static_equilibrium: no stable static arm angle in [{lo:.3f}, {hi:.3f}] rad for tau0 = {tau0} N m"
        )
    x0, x1 = min(brackets, key=lambda b: abs(0.5 * (b[0] + b[1]) - arm.a0))
    f0 = _residual(params, geo, sd, x0, tau0)
    for _ in range(200):
        xm = 0.5 * (x0 + x1)
        if xm <= x0 or xm >= x1:
            break
        fm = _residual(params, geo, sd, xm, tau0)
        if fm == 0.0:
            x0 = x1 = xm
            break
        if (fm > 0.0) == (f0 > 0.0):
            x0, f0 = xm, fm
        else:
            x1 = xm
    f1 = _residual(params, geo, sd, x1, tau0)
    a = x0 if abs(f0) <= abs(f1) else x1
    return a, arm.L_a * (math.sin(a) - math.sin(arm.a0))


def describing_function_damping(params: QuarterCarParams, v_hat: float) -> float:
    """Describing-function strut damping ``c_s,eq = c1 + (8/(3 pi)) c2_mean v_hat`` [N s/m] (plant-spec §2.5).

    ``c2_mean = (c2_bump + c2_reb)/2``; ``v_hat`` = strut velocity amplitude [m/s] (0.15 m/s gives 5.2 kN s/m).
    """
    st = params.strut
    return st.c1 + 8.0 / (3.0 * math.pi) * 0.5 * (st.c2_bump + st.c2_reb) * v_hat


def linearize(
    params: QuarterCarParams,
    a0: float | None = None,
    tau0: float = 0.0,
    c_s: float | None = None,
    v_hat: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Analytic linearisation ``M q'' + C q' + K q = [0; 1] dtau + ...`` about a static state (plant-spec §2.5).

    Parameters
    ----------
    params : QuarterCarParams
        Parameters.
    a0 : float, optional
        Static arm angle to linearise about, held by the static torque :func:`static_torque` (§2.5 table);
        ``None``: the equilibrium for ``tau0`` (:func:`static_equilibrium`; design mode and tau0 = 0: arm.a0).
    tau0 : float, optional
        Static torque [N m], used only if ``a0`` is None.
    c_s : float, optional
        Linear(ised) strut damping [N s/m]; default ``c1`` (strict linearisation).
    v_hat : float, optional
        If given (and ``c_s`` is None), ``c_s`` = describing-function value of :func:`describing_function_damping`.

    Returns
    -------
    (M, C, K) : tuple of numpy.ndarray, each 2x2, in q = (y_b, a).
    """
    geo, sd = resolve_corner(params)
    arm, tyre = params.arm, params.tyre
    if a0 is None:
        if params.strut.design_mode and tau0 == 0.0:
            a0 = arm.a0
        else:
            a0 = static_equilibrium(params, tau0)[0]
    if c_s is None:
        c_s = params.strut.c1 if v_hat is None else describing_function_damping(params, v_hat)
    m_T, S, I_P, g = params.total_mass, arm.first_moment, arm.inertia_pivot, params.g
    ca, sa = math.cos(a0), math.sin(a0)
    LC = arm.L_a * ca
    ln, l1, l2, _ = geo.strut(a0)
    F_s0, p, V = gas_state(ln, sd)
    k_gas = sd.n_poly * p * sd.A_p**2 / V
    k_t, c_t = tyre.k_t, tyre.c_t
    K22 = k_gas * l1 * l1 - F_s0 * l2 + k_t * LC * LC - g * sa * (m_T * arm.L_a - S)
    C22 = c_s * l1 * l1 + c_t * LC * LC
    if a0 < arm.a_stop_lo or a0 > arm.a_stop_hi:
        K22 += arm.k_stop
        C22 += arm.c_stop
    M = np.array([[m_T, -S * ca], [-S * ca, I_P]])
    K = np.array([[k_t, -k_t * LC], [-k_t * LC, K22]])
    C = np.array([[c_t, -c_t * LC], [-c_t * LC, C22]])
    return M, C, K


def transfer_function(
    params: QuarterCarParams,
    a0: float | None = None,
    tau0: float = 0.0,
    c_s: float | None = None,
    v_hat: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Transfer function a/tau of the linearised quarter car (plant-spec §2.5), monic denominator.

    ``G(s) = (m_T s^2 + c_t s + k_t) / det(M s^2 + C s + K)``, both divided by ``det M``.
    Arguments as :func:`linearize`.

    Returns
    -------
    num : numpy.ndarray
        ``[b2, b1, b0]`` [rad/(N m)], descending powers of s.
    den : numpy.ndarray
        ``[1, a3, a2, a1, a0]``, descending powers of s.
    """
    M, C, K = linearize(params, a0=a0, tau0=tau0, c_s=c_s, v_hat=v_hat)
    p11 = np.array([M[0, 0], C[0, 0], K[0, 0]])
    p22 = np.array([M[1, 1], C[1, 1], K[1, 1]])
    p12 = np.array([M[0, 1], C[0, 1], K[0, 1]])
    den: np.ndarray = np.polysub(np.polymul(p11, p22), np.polymul(p12, p12))
    lead = den[0]
    return p11 / lead, den / lead
