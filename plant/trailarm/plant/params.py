"""Parameter sets of the trailing-arm corner (plant-spec §2, §4.2).

All values SI (m, kg, s, N, Pa, rad).  Every dataclass is frozen and validated at construction; an invalid value raises
``ParameterError`` (a ``ValueError``) naming ``Class.field``, the value and what is expected, e.g.
``ArmParams.m_w must be > 0 kg (got -1.0)``.

Defaults are the default set of plant-spec §4.2 (front corner of the 6x6 vehicle, interpretation A of eq. (1)).
``StrutDesign`` is the *resolved* strut (precharge known), produced by :func:`plant.geometry.design_corner`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ParameterError
from ..validate import finite, nonnegative, positive, positive_or_inf

__all__ = ["ArmParams", "StrutParams", "TyreParams", "QuarterCarParams", "StrutDesign"]


@dataclass(frozen=True, slots=True)
class ArmParams:
    """Trailing-arm geometry, masses and end stops of one corner (plant-spec §2.1, §2.2, §4.2).

    Angles are arm angles ``a`` (pivot->wheel-centre line below the hull x-y plane, + = rebound, §0).
    The lower strut mount D is arm-fixed at arm coordinates (xi_D, eta_D); ``None`` selects interpretation A of
    eq. (1): ``xi_D = L_a + lever_l_d cos(lever_bend)``, ``eta_D = lever_l_d sin(lever_bend)``.  The hull mount U is
    ``D(a0) + strut_l0 (cos strut_beta0, sin strut_beta0)``.
    """

    L_a: float = 0.60  # [m] pivot -> wheel centre
    r_arm: float = 0.30  # [m] pivot -> arm CG (along the arm)
    m_arm: float = 120.0  # [kg] arm incl. lower strut part
    I_arm_cg: float = 3.6  # [kg m^2] arm inertia about its CG
    m_w: float = 300.0  # [kg] wheel (tyre + rim + hub) at the wheel centre
    lever_l_d: float = 0.20  # [m] wheel centre -> lower strut mount D
    lever_bend: float = 0.715585  # [rad] lever bend (41 deg of eq. (1))
    a0: float = 0.45  # [rad] design (static) arm angle
    strut_beta0: float = 1.308997  # [rad] strut inclination to the hull horizontal at a0 (75 deg)
    strut_l0: float = 0.55  # [m] strut length at a0
    a_stop_lo: float = 0.18  # [rad] bump stop
    a_stop_hi: float = 0.88  # [rad] rebound stop
    k_stop: float = 5.0e5  # [N m/rad] stop stiffness
    c_stop: float = 5.0e3  # [N m s/rad] stop damping
    xi_D: float | None = None  # [m] lower mount, along P->W (None: interpretation A)
    eta_D: float | None = None  # [m] lower mount, perpendicular, + towards up at a = 0 (None: interpretation A)

    def __post_init__(self) -> None:
        c = "ArmParams"
        positive(c, "L_a", self.L_a, "m")
        nonnegative(c, "r_arm", self.r_arm, "m")
        positive(c, "m_arm", self.m_arm, "kg")
        nonnegative(c, "I_arm_cg", self.I_arm_cg, "kg m^2")
        positive(c, "m_w", self.m_w, "kg")
        nonnegative(c, "lever_l_d", self.lever_l_d, "m")
        finite(c, "lever_bend", self.lever_bend, "rad")
        finite(c, "a0", self.a0, "rad")
        finite(c, "strut_beta0", self.strut_beta0, "rad")
        positive(c, "strut_l0", self.strut_l0, "m")
        finite(c, "a_stop_lo", self.a_stop_lo, "rad")
        finite(c, "a_stop_hi", self.a_stop_hi, "rad")
        nonnegative(c, "k_stop", self.k_stop, "N m/rad")
        nonnegative(c, "c_stop", self.c_stop, "N m s/rad")
        if (self.xi_D is None) != (self.eta_D is None):
            raise ParameterError(
                f"ArmParams.xi_D and ArmParams.eta_D must both be None (interpretation A) or both be given "
                f"(got xi_D={self.xi_D!r}, eta_D={self.eta_D!r})"
            )
        if self.xi_D is not None:
            finite(c, "xi_D", self.xi_D, "m")
            finite(c, "eta_D", self.eta_D, "m")
        half_pi = 0.5 * math.pi
        if not (-half_pi < self.a_stop_lo < self.a_stop_hi < half_pi):
            raise ParameterError(
                f"ArmParams.a_stop_lo < ArmParams.a_stop_hi required, both inside (-pi/2, pi/2) so the tyre has a "
                f"lever (got a_stop_lo={self.a_stop_lo!r}, a_stop_hi={self.a_stop_hi!r}); correct the stop angles"
            )
        if not (self.a_stop_lo <= self.a0 <= self.a_stop_hi):
            raise ParameterError(
                f"ArmParams.a0 must lie within the stops [{self.a_stop_lo}, {self.a_stop_hi}] rad (got {self.a0!r})"
            )
        xi, eta = self.mount_D
        xu, zu = self.mount_U
        # impossible geometry: the strut length |D(a) - U| must stay clearly > 0 over the stop range.  D moves on a
        # circle about the pivot; D.U = A cos a + B sin a is largest at a* = atan2(B, A), so the shortest strut is at
        # a*, a stop or (for safety) a0.
        A = eta * zu - xi * xu
        B = -(eta * xu + xi * zu)
        a_star = math.atan2(B, A)
        cands = [self.a_stop_lo, self.a_stop_hi, self.a0]
        for k in (-1, 0, 1):
            ak = a_star + 2.0 * math.pi * k
            if self.a_stop_lo < ak < self.a_stop_hi:
                cands.append(ak)
        lmin = math.inf
        for a in cands:
            xd = -xi * math.cos(a) - eta * math.sin(a)
            zd = -xi * math.sin(a) + eta * math.cos(a)
            lmin = min(lmin, math.hypot(xd - xu, zd - zu))
        if lmin < 1.0e-3:
            raise ParameterError(
                f"ArmParams geometry is impossible: the strut length falls to {lmin:.3g} m within the stop range "
                f"[{self.a_stop_lo}, {self.a_stop_hi}] rad; change strut_l0/strut_beta0 (hull mount) or xi_D/eta_D"
            )

    @property
    def mount_D(self) -> tuple[float, float]:
        """Arm coordinates (xi_D, eta_D) of the lower strut mount D [m] (§2.1; interpretation A if not given)."""
        if self.xi_D is None or self.eta_D is None:  # both or neither (checked at construction)
            return (
                self.L_a + self.lever_l_d * math.cos(self.lever_bend),
                self.lever_l_d * math.sin(self.lever_bend),
            )
        return (float(self.xi_D), float(self.eta_D))

    @property
    def mount_U(self) -> tuple[float, float]:
        """Hull-fixed upper strut mount U relative to the pivot, ``D(a0) + strut_l0 (cos beta0, sin beta0)`` [m]."""
        xi, eta = self.mount_D
        ca, sa = math.cos(self.a0), math.sin(self.a0)
        return (
            -xi * ca - eta * sa + self.strut_l0 * math.cos(self.strut_beta0),
            -xi * sa + eta * ca + self.strut_l0 * math.sin(self.strut_beta0),
        )

    @property
    def first_moment(self) -> float:
        """S = m_arm r_arm + m_w L_a, first moment of arm + wheel about the pivot [kg m] (§2.3)."""
        return self.m_arm * self.r_arm + self.m_w * self.L_a

    @property
    def inertia_pivot(self) -> float:
        """I_P = I_cg + m_arm r_arm^2 + m_w L_a^2, inertia of arm + wheel about the pivot [kg m^2] (§2.3)."""
        return self.I_arm_cg + self.m_arm * self.r_arm**2 + self.m_w * self.L_a**2

    @property
    def unsprung_mass(self) -> float:
        """m_arm + m_w [kg]."""
        return self.m_arm + self.m_w


@dataclass(frozen=True, slots=True)
class StrutParams:
    """Hydropneumatic strut (single gas chamber, polytropic gas, bleed + quadratic orifice), plant-spec §2.2, §4.2.

    ``p_s`` / ``V_s`` = static gas pressure / volume at the design point; ``None`` (both) selects the design mode of
    §2.4 (computed from the static load and ``k_w_target``).
    """

    A_p: float = 1.9635e-3  # [m^2] piston area (50 mm)
    n_poly: float = 1.35  # [-] polytropic index
    p_atm: float = 1.0e5  # [Pa] ambient pressure
    k_w_target: float = 125.0e3  # [N/m] static wheel rate used by design mode
    c1: float = 2.0e3  # [N s/m] linear bleed damping (strut axis)
    c2_bump: float = 1.5e4  # [N s^2/m^2] quadratic orifice, compression (strut shortening)
    c2_reb: float = 3.5e4  # [N s^2/m^2] quadratic orifice, extension
    p_s: float | None = None  # [Pa] static gas pressure (None: design mode)
    V_s: float | None = None  # [m^3] static gas volume (None: design mode)
    V_min_frac: float = 0.05  # [-] guard: gas volume below V_min_frac*V_s stops the model

    def __post_init__(self) -> None:
        c = "StrutParams"
        positive(c, "A_p", self.A_p, "m^2")
        finite(c, "n_poly", self.n_poly)
        if self.n_poly < 1.0:
            raise ParameterError(
                f"StrutParams.n_poly must be >= 1 (1 isothermal ... 1.4 adiabatic N2) (got {self.n_poly!r})"
            )
        nonnegative(c, "p_atm", self.p_atm, "Pa")
        positive(c, "k_w_target", self.k_w_target, "N/m")
        nonnegative(c, "c1", self.c1, "N s/m")
        nonnegative(c, "c2_bump", self.c2_bump, "N s^2/m^2")
        nonnegative(c, "c2_reb", self.c2_reb, "N s^2/m^2")
        finite(c, "V_min_frac", self.V_min_frac)
        if not (0.0 < self.V_min_frac < 1.0):
            raise ParameterError(f"StrutParams.V_min_frac must be in (0, 1) (got {self.V_min_frac!r})")
        if (self.p_s is None) != (self.V_s is None):
            raise ParameterError(
                f"StrutParams.p_s and StrutParams.V_s must both be None (design mode, §2.4) or both be given "
                f"(got p_s={self.p_s!r}, V_s={self.V_s!r})"
            )
        if self.p_s is not None:
            positive(c, "V_s", self.V_s, "m^3")
            finite(c, "p_s", self.p_s, "Pa")
            if self.p_s <= self.p_atm:
                raise ParameterError(
                    f"StrutParams.p_s must exceed p_atm = {self.p_atm} Pa for a supporting strut (got {self.p_s!r})"
                )

    @property
    def design_mode(self) -> bool:
        """True if p_s, V_s are to be computed by the design step of §2.4."""
        return self.p_s is None


@dataclass(frozen=True, slots=True)
class TyreParams:
    """Point-contact radial tyre spring-damper without tension (plant-spec §2.2, §4.2)."""

    R0: float = 0.62  # [m] unloaded radius
    k_t: float = 7.0e5  # [N/m] vertical stiffness
    c_t: float = 1.0e3  # [N s/m] vertical damping

    def __post_init__(self) -> None:
        c = "TyreParams"
        positive(c, "R0", self.R0, "m")
        positive(c, "k_t", self.k_t, "N/m")
        nonnegative(c, "c_t", self.c_t, "N s/m")


@dataclass(frozen=True, slots=True)
class QuarterCarParams:
    """Quarter car of the front corner: body share + arm + wheel + strut + tyre (plant-spec §2.3, §4.2).

    ``M_q`` is the body share carried by the corner (M_s/6 with M_s = 13 560 kg; the upper strut part is lumped in it).
    ``tau_max`` is the actuator torque limit (> 0; ``inf`` = ideal actuator of the paper).
    """

    M_q: float = 2260.0  # [kg] body share
    arm: ArmParams = field(default_factory=ArmParams)
    strut: StrutParams = field(default_factory=StrutParams)
    tyre: TyreParams = field(default_factory=TyreParams)
    tau_max: float = math.inf  # [N m] actuator limit
    g: float = 9.81  # [m/s^2]

    def __post_init__(self) -> None:
        c = "QuarterCarParams"
        positive(c, "M_q", self.M_q, "kg")
        for name, typ in (("arm", ArmParams), ("strut", StrutParams), ("tyre", TyreParams)):
            if not isinstance(getattr(self, name), typ):
                raise ParameterError(f"QuarterCarParams.{name} must be a {typ.__name__} "
                                     f"(got {getattr(self, name)!r})")
        positive_or_inf("QuarterCarParams", "tau_max", self.tau_max, "N m", "inf allowed")
        positive(c, "g", self.g, "m/s^2")
        delta0 = self.total_mass * self.g / self.tyre.k_t
        if delta0 >= self.tyre.R0:
            raise ParameterError(
                f"QuarterCarParams: static tyre deflection {delta0:.3g} m >= TyreParams.R0 = {self.tyre.R0} m; "
                f"increase TyreParams.k_t or reduce M_q"
            )

    @property
    def total_mass(self) -> float:
        """m_T = M_q + m_arm + m_w [kg] (§2.3, the paper's M_tot)."""
        return self.M_q + self.arm.m_arm + self.arm.m_w

    @property
    def wheel_load(self) -> float:
        """Static tyre load F_t0 = m_T g [N] (§2.4 (i))."""
        return self.total_mass * self.g


@dataclass(frozen=True, slots=True)
class StrutDesign:
    """Resolved hydropneumatic strut: precharge known (output of the design step, plant-spec §2.2, §2.4).

    ``V(l) = V_s + A_p (l - l_s)``, ``p = p_s (V_s/V)^n``, ``F_gas = (p - p_atm) A_p``.
    """

    A_p: float  # [m^2]
    n_poly: float  # [-]
    p_atm: float  # [Pa]
    p_s: float  # [Pa] static gas pressure
    V_s: float  # [m^3] static gas volume
    l_s: float  # [m] strut length at the static design point
    c1: float  # [N s/m]
    c2_bump: float  # [N s^2/m^2]
    c2_reb: float  # [N s^2/m^2]
    V_min_frac: float = 0.05  # [-]

    def __post_init__(self) -> None:
        c = "StrutDesign"
        positive(c, "A_p", self.A_p, "m^2")
        finite(c, "n_poly", self.n_poly)
        if self.n_poly < 1.0:
            raise ParameterError(f"StrutDesign.n_poly must be >= 1 (got {self.n_poly!r})")
        nonnegative(c, "p_atm", self.p_atm, "Pa")
        positive(c, "p_s", self.p_s, "Pa")
        positive(c, "V_s", self.V_s, "m^3")
        positive(c, "l_s", self.l_s, "m")
        nonnegative(c, "c1", self.c1, "N s/m")
        nonnegative(c, "c2_bump", self.c2_bump, "N s^2/m^2")
        nonnegative(c, "c2_reb", self.c2_reb, "N s^2/m^2")
        finite(c, "V_min_frac", self.V_min_frac)
        if not (0.0 < self.V_min_frac < 1.0):
            raise ParameterError(f"StrutDesign.V_min_frac must be in (0, 1) (got {self.V_min_frac!r})")

    @property
    def k_gas(self) -> float:
        """Axial gas stiffness at the design point, n p_s A_p^2 / V_s [N/m] (§2.4)."""
        return self.n_poly * self.p_s * self.A_p**2 / self.V_s

    @property
    def F_s0(self) -> float:
        """Static gas force at the design point, (p_s - p_atm) A_p [N]."""
        return (self.p_s - self.p_atm) * self.A_p
