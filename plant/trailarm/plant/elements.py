"""Force elements of a trailing-arm corner (plant-spec §2.2): gas spring, strut damper, tyre, end stops, actuator limit.

Pure scalar functions on Python floats (``math`` only, no numpy per call); shared by the quarter car
(:mod:`.quarter_car`) and the full vehicle.  Sign conventions (§0): strut force F_s > 0 compressive (pushes the
mounts apart, i.e. towards larger strut length and larger arm angle a); tyre force F_t >= 0 upward on the wheel;
stop torque and actuator torque > 0 increase a.
"""

from __future__ import annotations

import math

from ..errors import TrailarmError
from .params import StrutDesign

__all__ = [
    "StrutDesign",
    "StrutVolumeError",
    "gas_state",
    "strut_force",
    "gas_potential",
    "tyre_force",
    "stop_torque",
    "stop_potential",
    "saturate",
]


class StrutVolumeError(TrailarmError, RuntimeError):
    """Gas volume of a strut fell below the guard ``V_min_frac * V_s`` (plant-spec §2.2, §5 item 5).

    Models turn this into an error status (FMU: ``fmi2Error``) instead of clamping silently.
    """


def gas_state(length: float, strut_design: StrutDesign) -> tuple[float, float, float]:
    """Polytropic gas spring at strut length ``length`` (plant-spec §2.2).

    ``V = V_s + A_p (l - l_s)``, ``p = p_s (V_s / V)^n``, ``F_gas = (p - p_atm) A_p``.

    Parameters
    ----------
    length : float
        Strut length l [m].
    strut_design : StrutDesign
        Resolved strut (precharge known).

    Returns
    -------
    F_gas : float
        Gas force [N], > 0 compressive (pushes the mounts apart).
    pressure : float
        Absolute gas pressure p [Pa].
    volume : float
        Gas volume V [m^3].

    Raises
    ------
    StrutVolumeError
        If ``V < V_min_frac * V_s`` (or is not finite).
    """
    sd = strut_design
    V = sd.V_s + sd.A_p * (length - sd.l_s)
    if not V >= sd.V_min_frac * sd.V_s:  # also catches NaN
        raise StrutVolumeError(
            f"strut gas volume {V!r} m^3 at strut length {length!r} m is below the guard "
            f"V_min_frac*V_s = {sd.V_min_frac * sd.V_s:.4g} m^3 (StrutDesign.V_min_frac); the strut is bottoming out"
        )
    p = sd.p_s * (sd.V_s / V) ** sd.n_poly
    return (p - sd.p_atm) * sd.A_p, p, V


def strut_force(length: float, length_rate: float, strut_design: StrutDesign) -> tuple[float, float]:
    """Total strut force: gas spring + bleed + quadratic orifice (plant-spec §2.2).

    ``F_s = F_gas - [c1 l_dot + c2 l_dot |l_dot|]`` with ``c2 = c2_bump`` for ``l_dot < 0`` (strut shortening, bump)
    and ``c2_reb`` for ``l_dot > 0``.

    Parameters
    ----------
    length : float
        Strut length l [m].
    length_rate : float
        dl/dt [m/s].
    strut_design : StrutDesign
        Resolved strut.

    Returns
    -------
    F_s : float
        Strut force [N], > 0 compressive.
    pressure : float
        Gas pressure [Pa].
    """
    F_gas, p, _ = gas_state(length, strut_design)
    sd = strut_design
    c2 = sd.c2_reb if length_rate > 0.0 else sd.c2_bump
    return F_gas - (sd.c1 + c2 * abs(length_rate)) * length_rate, p


def gas_potential(length: float, strut_design: StrutDesign) -> float:
    """Gas potential energy relative to the design point (plant-spec §2.2), such that ``F_gas = -dU/dl``.

    ``U = p_s V_s/(n-1) [(V_s/V)^(n-1) - 1] + p_atm (V - V_s)`` (``p_s V_s ln(V_s/V) + p_atm (V - V_s)`` for n = 1).

    Parameters
    ----------
    length : float
        Strut length l [m].
    strut_design : StrutDesign
        Resolved strut.

    Returns
    -------
    float
        Potential energy [J].
    """
    sd = strut_design
    _, _, V = gas_state(length, sd)
    n1 = sd.n_poly - 1.0
    if n1 == 0.0:
        u = sd.p_s * sd.V_s * math.log(sd.V_s / V)
    else:
        u = sd.p_s * sd.V_s / n1 * ((sd.V_s / V) ** n1 - 1.0)
    return u + sd.p_atm * (V - sd.V_s)


def tyre_force(deflection: float, deflection_rate: float, k_t: float, c_t: float) -> float:
    """Point-contact tyre force, no tension (plant-spec §2.2).

    ``F_t = 0`` if ``delta <= 0``, else ``max(0, k_t delta + c_t delta_dot)`` (the clamp keeps the damper from pulling).

    Parameters
    ----------
    deflection : float
        delta = z_r - (z_W - R0) [m], > 0 in contact.
    deflection_rate : float
        d(delta)/dt = z_r_dot - z_W_dot [m/s].
    k_t, c_t : float
        Tyre stiffness [N/m] and damping [N s/m].

    Returns
    -------
    float
        Vertical tyre force F_t >= 0 [N], upward on the wheel.
    """
    if deflection <= 0.0:
        return 0.0
    f = k_t * deflection + c_t * deflection_rate
    return f if f > 0.0 else 0.0


def stop_torque(a: float, a_rate: float, a_lo: float, a_hi: float, k_stop: float, c_stop: float) -> float:
    """One-sided penalty torque of the arm end stops (plant-spec §2.2).

    ``+k (a_lo - a) - c min(a_dot, 0)`` below the bump stop, ``-k (a - a_hi) - c max(a_dot, 0)`` above the rebound
    stop, 0 in between.

    Parameters
    ----------
    a, a_rate : float
        Arm angle [rad] and rate [rad/s].
    a_lo, a_hi : float
        Bump / rebound stop angles [rad].
    k_stop, c_stop : float
        Stop stiffness [N m/rad] and damping [N m s/rad].

    Returns
    -------
    float
        Torque on the arm [N m], > 0 increases a.
    """
    if a < a_lo:
        return k_stop * (a_lo - a) - (c_stop * a_rate if a_rate < 0.0 else 0.0)
    if a > a_hi:
        return -k_stop * (a - a_hi) - (c_stop * a_rate if a_rate > 0.0 else 0.0)
    return 0.0


def stop_potential(a: float, a_lo: float, a_hi: float, k_stop: float) -> float:
    """Potential energy stored in the end stops, ½ k_stop (penetration)² [J] (energy checks, §6 test 5)."""
    if a < a_lo:
        return 0.5 * k_stop * (a_lo - a) ** 2
    if a > a_hi:
        return 0.5 * k_stop * (a - a_hi) ** 2
    return 0.0


def saturate(tau_cmd: float, tau_max: float) -> float:
    """Actuator torque limit ``sat(tau_cmd, +-tau_max)`` (plant-spec §2.2).

    Parameters
    ----------
    tau_cmd : float
        Commanded torque [N m] (may be +-inf).
    tau_max : float
        Limit [N m], > 0 (``inf`` = ideal actuator).

    Returns
    -------
    float
        Applied torque [N m].

    Raises
    ------
    ValueError
        If ``tau_cmd`` is NaN.
    """
    if tau_cmd != tau_cmd:
        raise ValueError("tau_cmd is NaN; the actuator torque command must be a number")
    if tau_cmd > tau_max:
        return float(tau_max)
    if tau_cmd < -tau_max:
        return -float(tau_max)
    return float(tau_cmd)
