"""Fail-soft supervisor of one ALQ channel (issue 18 item 4): detect that the channel is doing harm and fade to passive.

The channel calls :meth:`Supervisor.step` once per sample, between its control law and its torque clip, with the
data of the interval that has just ended, ``[t_{k−1}, t_k)``: its own command ``c_{k−1}``, the torque the plant
applied ``u_{k−1}`` (measured, else ``c_{k−1}``) and the arm rate ``ȧ_{k−1} = (y_k − y_{k−1})/dt``. Three detectors,
each a first-order mean (time constant ``supervisor_window``) of a band-limited signal:

* **arm-port power** ``P = mean(BP_4–20(u) · BP_4–20(ȧ))`` [W]: ``τ·ȧ > 0`` is power the actuator puts into the
  arm. In a damped plant a sustained or growing oscillation of the hop band (the ≈ 7–10 Hz mode that a lagging
  actuator destabilises, controller/README.md "Issue 18") needs a net power source at its frequency; a healthy
  servo holds the arm (no net work) or damps it (P < 0). Trips when ``P > supervisor_power``.
* **torque tracking error** ``E = rms(BP_5–50(c − u))`` [N·m]: the actuator does not follow the command in the
  band where the servo works (lag, rate limit, delay). Trips when ``E > supervisor_tracking``. Needs the measured
  applied torque (without it ``u = c`` and E = 0).
* **saturation duty** ``D = mean(1[the channel clipped its request])``: the share of samples the torque or rate
  limit cut the command (bang-bang). Trips when ``D > supervisor_duty``.

Band-passes are a first-order high-pass (``x − LP_fl(x)``) followed by a first-order low-pass at ``fh``, every
section ``s += α (x − s)`` with ``α = 1 − exp(−2π f dt)`` (the form of the reference filters).

State machine, with hysteresis: *engaged* → a trip (any detector above its threshold) makes it *active*
(``supervisor_active = 1``, ``supervisor_trips += 1``); the weight ``g`` of the ALQ command falls linearly to 0 in
``supervisor_fade``; the request becomes ``g·τ + (1 − g)·τ_fb`` with ``τ_fb = 0`` (passive) or, with
``supervisor_dissipative``, ``τ`` when it opposes the arm rate (``τ·ȧ < 0``) else 0. After ``supervisor_hold``
seconds, and once every detector is below ``supervisor_release`` × its threshold, it re-engages: ``g`` rises back
to 1 in ``supervisor_fade``. Every further trip multiplies the hold by ``supervisor_backoff`` (a channel that keeps
tripping stays off longer: ``hold · backoff^(trips − 1)``). The channel clips the blended request (torque and
rate limits) as it clips its own.

**Verify, then engage** (``supervisor_verify`` = ρ finite; default ``inf`` = off): the channel starts *active* on
the fallback, and the fallback is the ride-path torque (``controller/ride.py``; 0 without a ride path) instead of
zero, the ALQ servo's command not being applied until the actuator is shown to follow: a sample is a *mismatch* when
the applied torque differs from the command it answers by more than ρ times the command's last increment plus a
floor, ``|u_{k−1} − c_{k−1}| > ρ |c_{k−1} − c_{k−2}| + supervisor_verify_floor`` (an ideal or a merely saturating
actuator reads back exactly the clipped command: 0; a first-order lag T gives ≈ T/dt, docs/evaluation.md "Design
for a real actuator"). The first engagement needs ``supervisor_verify_time`` of mismatch-free samples with a moving
command (``|c_{k−1} − c_{k−2}| >`` the floor: a held command shows nothing; these alone count towards every hold
in this mode); while active any mismatch restarts that count (and the hold); engaged, a mismatch trips like a
detector (hold ``supervisor_hold · backoff^(trips − 1)``). With ``supervisor_verify`` the ride path is the fallback
only, not added to the servo, and the servo reads back the whole applied torque (as with the zero fallback).

Everything is plain float arithmetic in a fixed order, ported operation for operation to ``native/alq_supervisor.c``.
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import ParameterError
from ..validate import finite, nonnegative, positive, positive_or_inf

__all__ = ["Supervisor", "check_supervisor_params", "SUPERVISOR_BANDS"]

#: (low, high) corners [Hz] of the band-passes: arm-port power, torque tracking error
SUPERVISOR_BANDS = {"power": (4.0, 20.0), "tracking": (5.0, 50.0)}


def check_supervisor_params(p: Any) -> None:
    """Validate the ``tau_rate_max`` and ``supervisor*`` fields of an ``AlqParams`` (``ParameterError`` names one)."""
    positive_or_inf("AlqParams", "tau_rate_max", p.tau_rate_max, "N m/s", "use inf for no rate limit")
    for name in ("supervisor", "supervisor_dissipative"):
        if not isinstance(getattr(p, name), bool):
            raise ParameterError(f"AlqParams.{name} must be a bool (got {getattr(p, name)!r})")
    positive_or_inf("AlqParams", "supervisor_power", p.supervisor_power, "W", "use inf to disable this detector")
    positive_or_inf("AlqParams", "supervisor_tracking", p.supervisor_tracking, "N m",
                    "use inf to disable this detector")
    positive_or_inf("AlqParams", "supervisor_duty", p.supervisor_duty, "", "use inf to disable this detector")
    positive("AlqParams", "supervisor_window", p.supervisor_window, "s")
    positive("AlqParams", "supervisor_release", p.supervisor_release)
    if p.supervisor_release >= 1.0:
        raise ParameterError(f"AlqParams.supervisor_release must be in (0, 1): the re-engagement level as a fraction "
                             f"of each trip threshold (got {p.supervisor_release!r})")
    nonnegative("AlqParams", "supervisor_fade", p.supervisor_fade, "s")
    nonnegative("AlqParams", "supervisor_hold", p.supervisor_hold, "s")
    finite("AlqParams", "supervisor_backoff", p.supervisor_backoff)
    if p.supervisor_backoff < 1.0:
        raise ParameterError(f"AlqParams.supervisor_backoff must be >= 1 (the factor on the hold time per further "
                             f"trip; 1 = fixed hold) (got {p.supervisor_backoff!r})")
    positive_or_inf("AlqParams", "supervisor_verify", p.supervisor_verify, "",
                    "use inf for no verification (the supervisor starts engaged)")
    nonnegative("AlqParams", "supervisor_verify_floor", p.supervisor_verify_floor, "N m")
    nonnegative("AlqParams", "supervisor_verify_time", p.supervisor_verify_time, "s")
    if p.supervisor and math.isinf(p.supervisor_power) and math.isinf(p.supervisor_tracking) and \
            math.isinf(p.supervisor_duty) and math.isinf(p.supervisor_verify):
        raise ParameterError("AlqParams.supervisor is on but every detector is off (supervisor_power, "
                             "supervisor_tracking, supervisor_duty and supervisor_verify are inf); give at least one "
                             "finite threshold")


def _alpha(f: float, dt: float) -> float:
    return 1.0 - math.exp(-2.0 * math.pi * f * dt)


class Supervisor:
    """Detectors, trip / release logic and the fade of one channel (module docstring).

    Parameters
    ----------
    p : AlqParams
        The channel's parameters (``dt``, ``tau0`` and the ``supervisor_*`` fields).

    Attributes
    ----------
    power : float
        Mean band-limited arm-port power P [W].
    tracking_ms : float
        Mean square of the band-limited tracking error [(N m)²] (``tracking`` is its root).
    duty : float
        Saturation duty D (0..1).
    active : bool
        Tripped (fading to or held at the fallback).
    trips : int
        Number of trips since reset.
    weight : float
        Weight g of the ALQ command (1 = engaged, 0 = fallback).
    """

    def __init__(self, p: Any) -> None:
        dt = p.dt
        pl, ph = SUPERVISOR_BANDS["power"]
        tl, th = SUPERVISOR_BANDS["tracking"]
        self._ap_lo, self._ap_hi = _alpha(pl, dt), _alpha(ph, dt)
        self._at_lo, self._at_hi = _alpha(tl, dt), _alpha(th, dt)
        self._aw = 1.0 - math.exp(-dt / p.supervisor_window)
        self._p_on = p.supervisor_power
        self._e_on = p.supervisor_tracking * p.supervisor_tracking
        self._d_on = p.supervisor_duty
        rel = p.supervisor_release
        self._p_off = rel * p.supervisor_power
        self._e_off = (rel * p.supervisor_tracking) * (rel * p.supervisor_tracking)
        self._d_off = rel * p.supervisor_duty
        self._fstep = dt / p.supervisor_fade if p.supervisor_fade > 0.0 else 1.0
        self._hold0 = p.supervisor_hold / dt
        self._backoff = p.supervisor_backoff
        self._dissipative = p.supervisor_dissipative
        self._tau0 = p.tau0
        self._verify = math.isfinite(p.supervisor_verify)
        self._rho = p.supervisor_verify
        self._floor = p.supervisor_verify_floor
        self._verify_hold = p.supervisor_verify_time / dt
        self.reset()

    def reset(self) -> None:
        """Engaged, detectors at rest (the plant at rest with ``tau0``)."""
        t0 = self._tau0
        self.st = [t0, 0.0, 0.0, 0.0, 0.0, 0.0]  # [LP_lo(u), BP(u), LP_lo(adot), BP(adot), LP_lo(e), BP(e)]
        self.power = 0.0
        self.tracking_ms = 0.0
        self.duty = 0.0
        self.active = False
        self.trips = 0
        self.weight = 1.0
        self.held = 0
        self.hold = self._hold0
        self.request = t0
        self.cmd_pp = t0  # the command before the last one (verify)
        if self._verify:  # verify, then engage: start at the fallback
            self.active = True
            self.weight = 0.0
            self.hold = self._verify_hold

    @property
    def tracking(self) -> float:
        """RMS of the band-limited torque tracking error E [N m]."""
        return math.sqrt(self.tracking_ms)

    def step(self, tau: float, cmd_prev: float, u_prev: float, rate: float, fallback: float = 0.0) -> float:
        """Update with the interval just ended and return the request for the next one.

        Parameters
        ----------
        tau : float
            The ALQ command for ``[t_k, t_k+1)`` before the torque clip [N m].
        cmd_prev : float
            The channel's (clipped) command for ``[t_{k−1}, t_k)`` [N m].
        u_prev : float
            The torque applied over ``[t_{k−1}, t_k)`` [N m].
        rate : float
            The arm rate over ``[t_{k−1}, t_k)`` [rad/s].
        fallback : float
            Verify mode: the fallback torque (the ride path's) for ``[t_k, t_k+1)`` [N m]; ignored otherwise.
        """
        st = self.st
        a_lo, a_hi, aw = self._ap_lo, self._ap_hi, self._aw
        st[0] += a_lo * (u_prev - st[0])
        st[1] += a_hi * ((u_prev - st[0]) - st[1])
        st[2] += a_lo * (rate - st[2])
        st[3] += a_hi * ((rate - st[2]) - st[3])
        e = cmd_prev - u_prev
        st[4] += self._at_lo * (e - st[4])
        st[5] += self._at_hi * ((e - st[4]) - st[5])
        self.power += aw * (st[1] * st[3] - self.power)
        self.tracking_ms += aw * (st[5] * st[5] - self.tracking_ms)
        self.duty += aw * ((1.0 if self.request != cmd_prev else 0.0) - self.duty)
        mismatch = False
        excited = True
        if self._verify:
            step = abs(cmd_prev - self.cmd_pp)
            mismatch = abs(u_prev - cmd_prev) > self._rho * step + self._floor
            excited = step > self._floor  # a held command shows nothing: only a moving one counts as verified
            self.cmd_pp = cmd_prev
        if not self.active:
            if self.power > self._p_on or self.tracking_ms > self._e_on or self.duty > self._d_on or mismatch:
                self.active = True
                self.trips += 1
                self.held = 0
                if self.trips > 1:
                    self.hold = self.hold * self._backoff
                elif self._verify:  # the first trip after the verified start: the hold proper
                    self.hold = self._hold0
        else:
            if excited:
                self.held += 1
            if mismatch:  # not verified: the hold restarts
                self.held = 0
            if self.held >= self.hold and self.power < self._p_off and self.tracking_ms < self._e_off and \
                    self.duty < self._d_off:
                self.active = False
        g = self.weight
        fs = self._fstep
        if self.active:
            g = g - fs if g > fs else 0.0
        else:
            g = g + fs if g < 1.0 - fs else 1.0
        self.weight = g
        if g == 1.0:
            req = tau
        else:
            fb = tau if (self._dissipative and tau * rate < 0.0) else 0.0
            if self._verify:
                fb += fallback
            req = g * tau + (1.0 - g) * fb
        self.request = req
        return req

    def get_state(self) -> tuple:
        return (list(self.st), self.power, self.tracking_ms, self.duty, self.active, self.trips, self.weight,
                self.held, self.hold, self.request, self.cmd_pp)

    def set_state(self, state: tuple) -> None:
        st, self.power, self.tracking_ms, self.duty, self.active, self.trips, self.weight, self.held, \
            self.hold, self.request, self.cmd_pp = state
        self.st = [float(x) for x in st]
        self.active = bool(self.active)
        self.trips = int(self.trips)
        self.held = int(self.held)
