"""Trailing-arm kinematics and the strut design step (plant-spec §2.1, §2.4).

Corner plane x-z of the hull frame (x forward, z up), origin at the arm pivot P.  An arm-fixed point with arm
coordinates (xi along P->W, eta perpendicular, + towards up at a = 0) is at

    x_Q = -xi cos a - eta sin a        z_Q = -xi sin a + eta cos a                     (§2.1)

The wheel centre is (xi, eta) = (L_a, 0), the arm CG (r_arm, 0), the lower strut mount D (xi_D, eta_D); the upper strut
mount U is hull-fixed, ``U = D(a0) + l0 (cos beta0, sin beta0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .elements import gas_state
from .params import ArmParams, StrutDesign, StrutParams

__all__ = ["ArmGeometry", "design_corner", "static_strut_moment"]


@dataclass(frozen=True, slots=True)
class ArmGeometry:
    """Closed-form arm and strut kinematics of one trailing-arm corner (plant-spec §2.1).

    Parameters
    ----------
    arm : ArmParams
        Arm parameters; the derived fields (mount coordinates) are computed from it.

    Attributes
    ----------
    L_a, r_arm : float
        Pivot -> wheel centre, pivot -> arm CG [m].
    xi_D, eta_D : float
        Arm coordinates of the lower strut mount D [m].
    x_U, z_U : float
        Hull-fixed upper strut mount U relative to the pivot [m].
    """

    arm: ArmParams
    L_a: float = field(init=False)
    r_arm: float = field(init=False)
    xi_D: float = field(init=False)
    eta_D: float = field(init=False)
    x_U: float = field(init=False)
    z_U: float = field(init=False)

    def __post_init__(self) -> None:
        arm = self.arm
        if not isinstance(arm, ArmParams):
            raise ValueError(f"ArmGeometry.arm must be an ArmParams (got {arm!r})")
        xi, eta = arm.mount_D
        x_u, z_u = arm.mount_U
        object.__setattr__(self, "L_a", float(arm.L_a))
        object.__setattr__(self, "r_arm", float(arm.r_arm))
        object.__setattr__(self, "xi_D", float(xi))
        object.__setattr__(self, "eta_D", float(eta))
        object.__setattr__(self, "x_U", float(x_u))
        object.__setattr__(self, "z_U", float(z_u))

    @classmethod
    def from_params(cls, arm: ArmParams) -> ArmGeometry:
        """Build the geometry of ``arm`` (same as ``ArmGeometry(arm)``)."""
        return cls(arm)

    @staticmethod
    def point(a: float, xi: float, eta: float) -> tuple[float, float, float, float, float, float]:
        """Position and a-derivatives of the arm-fixed point (xi, eta) (plant-spec §2.1).

        Parameters
        ----------
        a : float
            Arm angle [rad].
        xi, eta : float
            Arm coordinates [m].

        Returns
        -------
        tuple
            ``(x, z, dx/da, dz/da, d2x/da2, d2z/da2)`` relative to the pivot [m, m/rad, m/rad^2].
        """
        ca, sa = math.cos(a), math.sin(a)
        x = -xi * ca - eta * sa
        z = -xi * sa + eta * ca
        # x' = -z, z' = x, x'' = -x, z'' = -z (rigid rotation about P)
        return x, z, -z, x, -x, -z

    def wheel(self, a: float) -> tuple[float, float, float, float, float, float]:
        """Wheel centre W: ``point(a, L_a, 0)``."""
        return self.point(a, self.L_a, 0.0)

    def arm_cg(self, a: float) -> tuple[float, float, float, float, float, float]:
        """Arm CG: ``point(a, r_arm, 0)``."""
        return self.point(a, self.r_arm, 0.0)

    def lower_mount(self, a: float) -> tuple[float, float, float, float, float, float]:
        """Lower strut mount D: ``point(a, xi_D, eta_D)``."""
        return self.point(a, self.xi_D, self.eta_D)

    def strut(self, a: float) -> tuple[float, float, float, float]:
        """Strut length, its a-derivatives and inclination (plant-spec §2.1).

        ``r = D(a) - U``, ``l = |r|``, ``l' = r.D'/l``, ``l'' = (|D'|^2 + r.D'' - l'^2)/l``,
        ``beta = atan2(z_U - z_D, x_U - x_D)``.

        Parameters
        ----------
        a : float
            Arm angle [rad].

        Returns
        -------
        tuple
            ``(l, dl/da, d2l/da2, beta)`` [m, m/rad, m/rad^2, rad].
        """
        ca, sa = math.cos(a), math.sin(a)
        xi, eta = self.xi_D, self.eta_D
        xd = -xi * ca - eta * sa
        zd = -xi * sa + eta * ca
        rx = xd - self.x_U
        rz = zd - self.z_U
        ln = math.sqrt(rx * rx + rz * rz)
        # D' = (-zd, xd), D'' = (-xd, -zd)
        l1 = (-rx * zd + rz * xd) / ln
        l2 = (xd * xd + zd * zd - rx * xd - rz * zd - l1 * l1) / ln
        return ln, l1, l2, math.atan2(-rz, -rx)

    def strut_lever(self, a: float) -> tuple[float, float]:
        """Strut length and lever ``(l, dl/da)`` only (fast path of :meth:`strut` for right-hand sides)."""
        ca, sa = math.cos(a), math.sin(a)
        xd = -self.xi_D * ca - self.eta_D * sa
        zd = -self.xi_D * sa + self.eta_D * ca
        rx = xd - self.x_U
        rz = zd - self.z_U
        ln = math.sqrt(rx * rx + rz * rz)
        return ln, (rz * xd - rx * zd) / ln

    def strut_dbeta_da(self, a: float) -> float:
        """d(beta)/da of the strut axis [rad/rad] (plant-spec §2.1; for strut-mass refinements / outputs)."""
        ca, sa = math.cos(a), math.sin(a)
        xi, eta = self.xi_D, self.eta_D
        xd = -xi * ca - eta * sa
        zd = -xi * sa + eta * ca
        dzu = self.z_U - zd
        dxu = self.x_U - xd
        return (dzu * (-zd) - dxu * xd) / (dxu * dxu + dzu * dzu)

    def motion_ratio(self, a: float) -> float:
        """MR = l'(a) / (L_a cos a): strut stroke per wheel travel [-] (plant-spec §2.1)."""
        return self.strut(a)[1] / (self.L_a * math.cos(a))


def static_strut_moment(
    geometry: ArmGeometry, strut_design: StrutDesign, a: float, wheel_load_N: float, first_moment: float, g: float
) -> float:
    """Static generalised torque on the arm with the tyre carrying ``wheel_load_N`` (plant-spec §2.4 (ii), tau0 = 0).

    ``R(a) = S g cos a + F_gas(l(a)) l'(a) - F_t0 L_a cos a``; the static torque that holds angle a is ``-R(a)``.

    Parameters
    ----------
    geometry : ArmGeometry
        Arm kinematics.
    strut_design : StrutDesign
        Resolved strut.
    a : float
        Arm angle [rad].
    wheel_load_N : float
        Static tyre load F_t0 [N].
    first_moment : float
        S [kg m] of the masses rotating with the arm.
    g : float
        Gravity [m/s^2].

    Returns
    -------
    float
        R(a) [N m] (> 0 drives a up).
    """
    ln, l1, _, _ = geometry.strut(a)
    F_gas = gas_state(ln, strut_design)[0]
    return (first_moment * g - wheel_load_N * geometry.L_a) * math.cos(a) + F_gas * l1


def design_corner(
    arm: ArmParams,
    strut: StrutParams,
    wheel_load_N: float,
    g: float = 9.81,
    first_moment: float | None = None,
    tau0: float = 0.0,
) -> StrutDesign:
    """Design mode of plant-spec §2.4: strut precharge from the static wheel load at the design angle a0.

    ``F_s0 = [(F_t0 L_a - S g) cos a0 - tau0] / l'(a0)``, ``p_s = F_s0/A_p + p_atm``,
    ``k_gas = (k_w (L_a cos a0)^2 + F_s0 l''(a0)) / l'(a0)^2``, ``V_s = n p_s A_p^2 / k_gas``.
    If ``strut.p_s`` / ``strut.V_s`` are given they are used unchanged (then a0 is generally not the equilibrium).

    Parameters
    ----------
    arm : ArmParams
        Arm geometry, masses, design angle a0.
    strut : StrutParams
        Strut parameters (k_w_target for design mode).
    wheel_load_N : float
        Static tyre load F_t0 [N] of this corner (quarter car: m_T g).
    g : float, optional
        Gravity [m/s^2].
    first_moment : float, optional
        S [kg m] of the masses rotating with the arm; default ``arm.first_moment`` = m_arm r_arm + m_w L_a.
    tau0 : float, optional
        Static actuator torque at the design point [N m] (default 0, as in the spec).

    Returns
    -------
    StrutDesign
        Resolved strut with ``l_s = l(a0)``.

    Raises
    ------
    ValueError
        If the design is impossible (no supporting strut force, non-positive gas stiffness, or the gas volume
        reaching the guard inside the stop range).
    """
    if not (math.isfinite(wheel_load_N) and wheel_load_N > 0.0):
        raise ValueError(f"design_corner: wheel_load_N must be a finite load > 0 N (got {wheel_load_N!r})")
    geo = ArmGeometry(arm)
    S = arm.first_moment if first_moment is None else float(first_moment)
    a0 = arm.a0
    ln0, l1, l2, _ = geo.strut(a0)
    if strut.p_s is not None and strut.V_s is not None:  # both or neither (StrutParams checks)
        p_s, V_s = float(strut.p_s), float(strut.V_s)
    else:
        LC = arm.L_a * math.cos(a0)
        if l1 <= 1.0e-6:
            raise ValueError(
                f"ArmParams geometry: strut lever l'(a0) = {l1:.4g} m/rad must be > 0 (the strut must extend when "
                f"the wheel drops); move the hull mount (strut_beta0/strut_l0) or the lower mount (xi_D/eta_D)"
            )
        F_s0 = ((wheel_load_N * arm.L_a - S * g) * math.cos(a0) - tau0) / l1
        if F_s0 <= 0.0:
            raise ValueError(
                f"design_corner: the static strut force at a0 = {a0} rad would be {F_s0:.4g} N (<= 0); "
                f"check wheel_load_N, the masses or tau0"
            )
        p_s = F_s0 / strut.A_p + strut.p_atm
        k_gas = (strut.k_w_target * LC * LC + F_s0 * l2) / (l1 * l1)
        if k_gas <= 0.0:
            raise ValueError(
                f"StrutParams.k_w_target = {strut.k_w_target} N/m is too low for this geometry (gas stiffness would be "
                f"{k_gas:.4g} N/m <= 0); raise k_w_target"
            )
        V_s = strut.n_poly * p_s * strut.A_p**2 / k_gas
    design = StrutDesign(
        A_p=strut.A_p,
        n_poly=strut.n_poly,
        p_atm=strut.p_atm,
        p_s=p_s,
        V_s=V_s,
        l_s=ln0,
        c1=strut.c1,
        c2_bump=strut.c2_bump,
        c2_reb=strut.c2_reb,
        V_min_frac=strut.V_min_frac,
    )
    # the gas column must not reach the guard within the stop range
    n = 64
    for k in range(n + 1):
        a = arm.a_stop_lo + (arm.a_stop_hi - arm.a_stop_lo) * k / n
        V = design.V_s + design.A_p * (geo.strut(a)[0] - design.l_s)
        if V < 2.0 * design.V_min_frac * design.V_s:
            raise ValueError(
                f"strut gas volume falls to {V:.4g} m^3 (< 2*V_min_frac*V_s) at a = {a:.4f} rad inside the stop range; "
                f"the strut would bottom out before the bump stop: enlarge the gas volume (lower "
                f"StrutParams.k_w_target or raise StrutParams.V_s) or raise ArmParams.a_stop_lo"
            )
    return design
