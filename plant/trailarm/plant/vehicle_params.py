"""Parameters and static design of the 9-DOF full vehicle (plant-spec §3.1, §3.4, §4.2).

All values SI (m, kg, s, N, Pa, rad).  The dataclasses are frozen and validated at construction; an invalid value
raises ``ValueError`` naming ``Class.field``, the value and what is expected, e.g.
``VehicleParams.I_yy must be > 0 kg m^2 (got -1.0)``.

The corner parameters are the shared ones of :mod:`.params` (one arm / strut / tyre set for the four trailing-arm
corners); the static design (load distribution of §3.4 and one :func:`plant.geometry.design_corner` per axle) is
:func:`design_vehicle`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError
from ..validate import finite, nonnegative, positive
from .geometry import ArmGeometry, design_corner
from .params import ArmParams, StrutDesign, StrutParams, TyreParams

__all__ = ["RearCornerParams", "VehicleParams", "VehicleDesign", "design_vehicle", "static_wheel_loads"]


def _triple(cls: str, name: str, value: Any, unit: str) -> tuple[float, float, float]:
    try:
        items = tuple(value)
    except TypeError:
        raise ParameterError(f"{cls}.{name} must be a sequence of 3 numbers in {unit} (got {value!r})") from None
    if len(items) != 3:
        raise ParameterError(f"{cls}.{name} must hold exactly 3 numbers in {unit} (got {value!r})")
    for k, v in enumerate(items):
        finite(cls, f"{name}[{k}]", v, unit)
    return (float(items[0]), float(items[1]), float(items[2]))


@dataclass(frozen=True, slots=True)
class RearCornerParams:
    """Passive rear corner (double A-arm as a vertical slider with wheel rates), plant-spec §3.2, §4.2.

    ``F_r = F_r0 - k_r s - c_r(s_dot) s_dot + stops``; ``s`` = wheel travel (+ = extension), ``c_r = c_r_bump``
    for ``s_dot < 0`` and ``c_r_reb`` for ``s_dot > 0``; bump / rebound stops (stiffness ``k_rstop``) at ``s_lo`` /
    ``s_hi``.
    The preload ``F_r0`` follows from the static wheel load (§3.4).
    """

    m_r: float = 380.0  # [kg] unsprung mass
    k_r: float = 125.0e3  # [N/m] wheel rate
    c_r_bump: float = 6.0e3  # [N s/m] damping at the wheel, bump (s_dot < 0)
    c_r_reb: float = 14.0e3  # [N s/m] damping at the wheel, rebound (s_dot > 0)
    s_lo: float = -0.14  # [m] bump stop (travel, + = extension)
    s_hi: float = 0.17  # [m] rebound stop
    k_rstop: float = 2.0e6  # [N/m] stop stiffness

    def __post_init__(self) -> None:
        c = "RearCornerParams"
        positive(c, "m_r", self.m_r, "kg")
        nonnegative(c, "k_r", self.k_r, "N/m")
        nonnegative(c, "c_r_bump", self.c_r_bump, "N s/m")
        nonnegative(c, "c_r_reb", self.c_r_reb, "N s/m")
        finite(c, "s_lo", self.s_lo, "m")
        finite(c, "s_hi", self.s_hi, "m")
        nonnegative(c, "k_rstop", self.k_rstop, "N/m")
        if not (self.s_lo < 0.0 < self.s_hi):
            raise ParameterError(
                f"RearCornerParams.s_lo < 0 < RearCornerParams.s_hi required: the static point s = 0 must lie between "
                f"the stops (got s_lo={self.s_lo!r}, s_hi={self.s_hi!r})"
            )


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """6x6 vehicle: hull, axle layout, occupants, corners, actuator limit (plant-spec §3.1, §4.2).

    Hull frame ISO 8855 (x forward, y left, z up), origin at the hull (sprung-mass) CG.  Corners 1-4 (FL, FR, ML, MR)
    are identical trailing arms (``arm``, ``strut``, ``tyre``); corners 5-6 (RL, RR) are passive (``rear``).  With
    ``strut`` in design mode (``p_s = V_s = None``) each axle gets its own precharge from its static wheel load
    (§3.4); with ``p_s``/``V_s`` given, all four struts use them and the design state is in general not the
    equilibrium.

    ``M_s`` (sprung mass) is derived: ``m_total - 4 (m_arm + m_w) - 2 m_r``.
    ``tau_max`` is the actuator torque limit of the four active arms (> 0, ``inf`` = the paper's ideal actuator).
    """

    m_total: float = 16000.0  # [kg] total vehicle mass
    I_yy: float = 6.0e4  # [kg m^2] hull pitch inertia about its CG
    I_xx: float = 2.0e4  # [kg m^2] hull roll inertia about its CG
    h_cg: float = 1.25  # [m] hull CG height above flat ground at the static state
    x_axles: tuple[float, float, float] = (2.20, -0.40, -1.80)  # [m] static wheel-centre x: front, middle, rear
    half_track: float = 1.15  # [m] wheel-centre |y|
    driver_seat: tuple[float, float, float] = (2.55, 0.55, 0.30)  # [m] (x, y, z) in the hull frame
    crew_seat: tuple[float, float, float] = (-1.60, -0.55, 0.20)  # [m] (x, y, z) in the hull frame
    arm: ArmParams = field(default_factory=ArmParams)
    strut: StrutParams = field(default_factory=StrutParams)
    tyre: TyreParams = field(default_factory=TyreParams)
    rear: RearCornerParams = field(default_factory=RearCornerParams)
    tau_max: float = 5.0e3  # [N m] actuator limit (plant-spec §4.2 "practical" value; inf allowed)
    g: float = 9.81  # [m/s^2]

    def __post_init__(self) -> None:
        c = "VehicleParams"
        positive(c, "m_total", self.m_total, "kg")
        positive(c, "I_yy", self.I_yy, "kg m^2")
        positive(c, "I_xx", self.I_xx, "kg m^2")
        positive(c, "h_cg", self.h_cg, "m")
        object.__setattr__(self, "x_axles", _triple(c, "x_axles", self.x_axles, "m"))
        xf, xm, xr = self.x_axles
        if not (xf > xm > xr):
            raise ParameterError(
                f"VehicleParams.x_axles must be ordered front > middle > rear (x forward) (got {self.x_axles!r})"
            )
        positive(c, "half_track", self.half_track, "m")
        object.__setattr__(self, "driver_seat", _triple(c, "driver_seat", self.driver_seat, "m"))
        object.__setattr__(self, "crew_seat", _triple(c, "crew_seat", self.crew_seat, "m"))
        for name, typ in (("arm", ArmParams), ("strut", StrutParams), ("tyre", TyreParams),
                          ("rear", RearCornerParams)):
            if not isinstance(getattr(self, name), typ):
                raise ParameterError(f"VehicleParams.{name} must be a {typ.__name__} (got {getattr(self, name)!r})")
        if isinstance(self.tau_max, bool) or not isinstance(self.tau_max, numbers.Real) or math.isnan(self.tau_max):
            raise ParameterError(f"VehicleParams.tau_max must be a number > 0 N m (inf allowed) (got {self.tau_max!r})")
        if self.tau_max <= 0.0:
            raise ParameterError(f"VehicleParams.tau_max must be > 0 N m (inf allowed) (got {self.tau_max!r})")
        positive(c, "g", self.g, "m/s^2")
        if self.M_s <= 0.0:
            raise ParameterError(
                f"VehicleParams.m_total = {self.m_total} kg leaves no sprung mass (M_s = {self.M_s:.6g} kg <= 0) "
                f"after 4 (m_arm + m_w) + 2 m_r; raise m_total or lower the unsprung masses"
            )
        loads = static_wheel_loads(self)
        for name, F in zip(("front", "middle", "rear"), loads, strict=True):
            if F <= 0.0:
                raise ParameterError(
                    f"VehicleParams: the static {name} wheel load would be {F:.6g} N (<= 0) with "
                    f"x_axles={self.x_axles}; move the axles or the unsprung masses"
                )
            if F / self.tyre.k_t >= self.tyre.R0:
                raise ParameterError(
                    f"VehicleParams: static {name} tyre deflection {F / self.tyre.k_t:.4g} m >= TyreParams.R0 = "
                    f"{self.tyre.R0} m; increase TyreParams.k_t"
                )

    @property
    def M_s(self) -> float:
        """Sprung (hull) mass ``m_total - 4 (m_arm + m_w) - 2 m_r`` [kg] (§4.2: 13 560 kg)."""
        return self.m_total - 4.0 * (self.arm.m_arm + self.arm.m_w) - 2.0 * self.rear.m_r


def static_wheel_loads(params: VehicleParams) -> tuple[float, float, float]:
    """Static tyre loads per wheel of the front, middle and rear axle [N] (plant-spec §3.4 default rule).

    Per side ``F_t0(x) = alpha + lambda x`` (linear in the static wheel-centre x), with
    ``sum F_t0 = m_total g`` and ``sum F_t0 x_W = sum_unsprung m_k g x_k`` (hull CG at x = 0; the unsprung masses are
    the arm CGs at ``x_W + (L_a - r_arm) cos a0``, the wheels at ``x_W`` and the rear wheels), left = right.

    Parameters
    ----------
    params : VehicleParams
        Vehicle.

    Returns
    -------
    tuple of float
        ``(F_front, F_middle, F_rear)`` per wheel [N] (default 26.52 / 26.09 / 25.87 kN).
    """
    arm, g = params.arm, params.g
    xs = params.x_axles
    dx_cg = (arm.L_a - arm.r_arm) * math.cos(arm.a0)  # arm CG ahead of the wheel centre
    moment = 0.0  # per side, sum m_k x_k of the unsprung masses
    for x in xs[:2]:
        moment += arm.m_w * x + arm.m_arm * (x + dx_cg)
    moment += params.rear.m_r * xs[2]
    x_mean = sum(xs) / 3.0
    sxx = sum((x - x_mean) ** 2 for x in xs)
    per_side = 0.5 * params.m_total * g
    # F(x) = alpha + lam x: 3 alpha + lam sum x = W/2, alpha sum x + lam sum x^2 = g*moment
    lam = (g * moment - per_side * x_mean) / sxx
    alpha = per_side / 3.0 - lam * x_mean
    return (alpha + lam * xs[0], alpha + lam * xs[1], alpha + lam * xs[2])


@dataclass(frozen=True, slots=True)
class VehicleDesign:
    """Static design state of the vehicle (plant-spec §3.1, §3.4), produced by :func:`design_vehicle`.

    Attributes
    ----------
    wheel_loads : tuple of float
        Static tyre load per wheel of the front, middle, rear axle [N].
    strut_front, strut_mid : StrutDesign
        Resolved struts of the front and middle trailing-arm corners.
    rear_preload : float
        ``F_r0 = F_t0,rear - m_r g`` [N].
    z_wheel0 : tuple of float
        Static wheel-centre z relative to the hull CG, ``R0 - F_t0/k_t - h_cg``, per axle [m].
    pivots : tuple of tuple
        Hull-frame (x_P, z_P) of the arm pivots of the front and middle axle [m],
        ``x_P = x_W + L_a cos a0``, ``z_P = z_W0 + L_a sin a0``.
    geometry : ArmGeometry
        Arm / strut kinematics relative to a pivot (shared by the four arm corners).
    """

    wheel_loads: tuple[float, float, float]
    strut_front: StrutDesign
    strut_mid: StrutDesign
    rear_preload: float
    z_wheel0: tuple[float, float, float]
    pivots: tuple[tuple[float, float], tuple[float, float]]
    geometry: ArmGeometry


def design_vehicle(params: VehicleParams) -> VehicleDesign:
    """Static design of the full vehicle (plant-spec §3.4): wheel loads, per-axle strut precharge, static heights.

    Each active axle is designed with :func:`plant.geometry.design_corner` (design mode of §2.4, tau0 = 0) at its own
    static wheel load; the default gives p_s 9.77 / 9.59 MPa and V_s 0.634 / 0.621 L (front / middle).

    Parameters
    ----------
    params : VehicleParams
        Vehicle.

    Returns
    -------
    VehicleDesign
        The static design.
    """
    loads = static_wheel_loads(params)
    arm, tyre = params.arm, params.tyre
    sd_front = design_corner(arm, params.strut, loads[0], g=params.g)
    sd_mid = design_corner(arm, params.strut, loads[1], g=params.g)
    z_w0 = tuple(tyre.R0 - F / tyre.k_t - params.h_cg for F in loads)
    ca, sa = math.cos(arm.a0), math.sin(arm.a0)
    pivots = tuple((params.x_axles[k] + arm.L_a * ca, z_w0[k] + arm.L_a * sa) for k in range(2))
    return VehicleDesign(
        wheel_loads=loads,
        strut_front=sd_front,
        strut_mid=sd_mid,
        rear_preload=loads[2] - params.rear.m_r * params.g,
        z_wheel0=z_w0,  # type: ignore[arg-type]
        pivots=pivots,  # type: ignore[arg-type]
        geometry=ArmGeometry(arm),
    )
