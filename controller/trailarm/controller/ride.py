"""Band-limited ride path: a sky-hook torque from the channel's own sensors, rolled off below the ride band (issue 18).

The arm-angle servo of the ALQ needs a crossover near the wheel-hop band to isolate the body; with a real actuator
(lag, rate limit, delay) such a servo either loses its margins or, made soft, amplifies in 4-8 Hz (the band ISO 2631
weights most; docs/evaluation.md "Design for a real actuator").  This path does the opposite: it acts on the body
mode only and is small in 4-8 Hz by construction::

    v_hat  = s / (s + w_v)^2 LP_hf(acc)                     body velocity, zero DC gain (offsets vanish)
    a_dot  = LP_r((y_k - y_{k-1}) / dt)                     arm rate, band-limited
    tau_0  = -c v_hat L_a cos y + k_c (c1 + c2 |l_dot|) l_dot l'     l_dot = l' a_dot
    tau    = LP_r LP_r (tau_0)                                 2nd-order roll-off at ride_cutoff

``c`` = ``ride_gain`` (sky-hook rate), ``k_c`` = ``ride_cancel`` (fraction of the strut's passive damping torque added
back, with ``strut_lever`` l', ``strut_c1``, ``strut_c2_bump/reb``: only below ``ride_cutoff``).  The loop it
closes through the torque's direct reaction on the body has the gain ``≈ c / (M_body ω)`` (the sky-hook damping
rate over the body mass), i.e. a crossover near 0.5 Hz for the tuned c, far below the band where an actuator lag
turns phase; the roll-off takes the remaining gain out of 4-8 Hz.  Every first-order stage is discretised by exact
ZOH; the filters start at rest on the first sample (the first acceleration reading is taken as the offset).
"""

from __future__ import annotations

import math

__all__ = ["RidePath"]


class RidePath:
    """State and update of the ride path (module docstring).

    Parameters
    ----------
    gain : float
        Sky-hook rate c [N s/m] (>= 0).
    cutoff : float
        Roll-off corner f_r of the two first-order sections on the torque (and of the arm-rate filter) [Hz].
    velocity_cutoff : float
        High-pass corner f_v of the velocity estimate [Hz].
    hf_cutoff : float
        Guard low-pass on the acceleration [Hz] (``inf`` = off).
    dt : float
        Sample time [s].
    arm_length : float
        L_a [m].
    cancel : float
        Fraction k_c of the strut's passive damping torque added back (0 = none).
    strut_lever, strut_c1, strut_c2_bump, strut_c2_reb : float
        l' [m/rad] and the strut damping coefficients (as ``AlqParams``).
    """

    def __init__(self, gain: float, cutoff: float, velocity_cutoff: float, hf_cutoff: float, dt: float,
                 arm_length: float, cancel: float = 0.0, strut_lever: float = 0.0, strut_c1: float = 0.0,
                 strut_c2_bump: float = 0.0, strut_c2_reb: float = 0.0) -> None:
        self.gain = float(gain)
        self.cancel = float(cancel)
        self.arm_length = float(arm_length)
        self.lever = float(strut_lever)
        self.c1, self.c2_bump, self.c2_reb = float(strut_c1), float(strut_c2_bump), float(strut_c2_reb)
        self.dt = float(dt)
        w = 2.0 * math.pi * velocity_cutoff
        self.w = w
        self.e_v = math.exp(-w * dt)
        self.e_r = math.exp(-2.0 * math.pi * cutoff * dt)
        self.alpha_hf = 1.0 - math.exp(-2.0 * math.pi * hf_cutoff * dt) if math.isfinite(hf_cutoff) else 1.0
        # [guard LP of acc, leaky integral, its LP, filtered arm rate, torque section 1, torque section 2, y_prev]
        self.stages = [0.0] * 7
        self.started = False
        self.velocity = 0.0
        self.torque = 0.0

    def reset(self, y0: float) -> None:
        """At rest at arm angle ``y0``: zero rate, zero torque; the next acceleration reading is the offset."""
        self.stages = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(y0)]
        self.started = False
        self.velocity = 0.0
        self.torque = 0.0

    def update(self, y: float, acc: float) -> float:
        """One sample: the arm angle ``y`` [rad] and the vertical acceleration ``acc`` [m/s²]; returns the ride
        torque [N m] for the coming step."""
        st = self.stages
        if not self.started:
            p0 = acc / self.w
            st[0], st[1], st[2] = acc, p0, p0
            self.started = True
        ev, er = self.e_v, self.e_r
        g = st[0] + self.alpha_hf * (acc - st[0])
        p = ev * st[1] + (1.0 - ev) / self.w * g
        lp = ev * st[2] + (1.0 - ev) * p
        v = p - lp
        rate = er * st[3] + (1.0 - er) * (y - st[6]) / self.dt
        tau0 = -self.gain * v * self.arm_length * math.cos(y)
        if self.cancel != 0.0 and self.lever != 0.0:
            ldot = self.lever * rate
            c2 = self.c2_reb if ldot > 0.0 else self.c2_bump
            tau0 += self.cancel * (self.c1 + c2 * abs(ldot)) * ldot * self.lever
        s1 = er * st[4] + (1.0 - er) * tau0
        s2 = er * st[5] + (1.0 - er) * s1
        st[0], st[1], st[2], st[3], st[4], st[5], st[6] = g, p, lp, rate, s1, s2, y
        self.velocity = v
        self.torque = s2
        return s2
