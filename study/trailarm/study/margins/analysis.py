"""Gain, phase and delay margins, critical lag and closed-loop poles of a broken loop."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from trailarm.study.margins.lti import (
    DT,
    NOMINAL_ACTUATOR,
    TARGETS,
    TAU_REF,
    VEHICLE_CORNERS,
    actuator_lti,
    channel_lti,
    max_abs_eig,
    open_loop,
    slowest_pole,
    vehicle_lti,
    vehicle_open_loop,
)


# ------------------------------------------------------------------------------------------ margins
@dataclass
class LoopMargins:
    """Margins of one loop (one channel setting on one plant linearisation); angles in degrees, times in s."""

    stable: bool
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float
    delay_margin_s: float
    delay_margin_steps: int
    lag_crit_s: float
    rate_min: float
    pole_ideal: complex
    pole_nominal: complex
    stable_nominal: bool
    lags_unstable: list[float] = field(default_factory=list)

    def meets(self, targets: dict[str, float] = TARGETS) -> list[str]:
        """The targets this loop misses (empty list: all met)."""
        miss = []
        if not self.stable:
            return ["unstable with the ideal actuator"]
        if self.gain_margin_db < targets["gain_margin_db"]:
            miss.append(f"gain margin {self.gain_margin_db:.1f} dB < {targets['gain_margin_db']:g}")
        if self.phase_margin_deg < targets["phase_margin_deg"]:
            miss.append(f"phase margin {self.phase_margin_deg:.1f} deg < {targets['phase_margin_deg']:g}")
        if self.delay_margin_s < targets["delay_margin_s"]:
            miss.append(f"delay margin {1e3 * self.delay_margin_s:.1f} ms < {1e3 * targets['delay_margin_s']:g}")
        if self.lags_unstable and min(self.lags_unstable) <= targets["lag_s"]:
            miss.append(f"unstable for first-order lags in {_ranges(self.lags_unstable)} ms")
        return miss

    def as_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        for k in ("pole_ideal", "pole_nominal"):
            d[k] = [d[k].real, d[k].imag / (2 * math.pi)]
        return d


def _ranges(lags: list[float]) -> str:
    ms = sorted(round(1e3 * x) for x in lags)
    out, start, prev = [], ms[0], ms[0]
    for v in ms[1:] + [None]:
        if v is not None and v == prev + 1:
            prev = v
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if v is not None:
            start = prev = v
    return ", ".join(out)


def freq_response(ol, w: np.ndarray, dt: float = DT) -> np.ndarray:
    import control

    a, b, c, d = ol
    sys = control.ss(a, b, c, d, dt)
    resp = control.frequency_response(sys, w)
    return np.asarray(resp.complex).reshape(-1)


def _gain_margin_db(ol, k_max: float = 1e3) -> float:
    a, b, c, _ = ol

    def unstable(k: float) -> bool:
        return float(np.max(np.abs(np.linalg.eigvals(a - k * (b @ c))))) >= 1.0

    best = math.inf
    for lo, hi in ((1.0, k_max), (1.0, 1.0 / k_max)):
        grid = np.geomspace(lo, hi, 61)[1:]
        bad = next((float(k) for k in grid if unstable(float(k))), None)
        if bad is None:
            continue
        good = lo
        for _ in range(40):
            mid = math.sqrt(good * bad)
            if unstable(mid):
                bad = mid
            else:
                good = mid
        best = min(best, abs(20 * math.log10(good)))
    return best


def loop_margins(ctrl, plant, dt: float = DT, lag_grid: np.ndarray | None = None,
                 max_delay_steps: int = 60) -> LoopMargins:
    """Margins of the loop ``ctrl`` x ``plant`` (module docstring)."""
    return margins_of(lambda lag, d: open_loop(ctrl, plant, actuator_lti(lag, d)), dt, lag_grid, max_delay_steps)


def margins_of(make_ol, dt: float = DT, lag_grid: np.ndarray | None = None,
               max_delay_steps: int = 60) -> LoopMargins:
    """Margins of the loop ``make_ol(lag, delay_steps)`` (the open loop with that actuator; module docstring)."""
    ol0 = make_ol(0.0, 0)
    stable = max_abs_eig(ol0) < 1.0
    w = 2 * math.pi * np.logspace(-2, math.log10(0.499 / dt), 6000 if ol0[0].shape[0] <= 60 else 2000)
    g = freq_response(ol0, w, dt)
    mag = np.abs(g)
    ph = np.unwrap(np.angle(g))
    # gain crossovers (|L| = 1) -> phase margins; phase crossovers (angle = -180 mod 360) -> gain margins
    pms, wcs = [], []
    for i in np.nonzero(np.diff(np.sign(mag - 1.0)))[0]:
        f = (1.0 - mag[i]) / (mag[i + 1] - mag[i])
        wc = w[i] + f * (w[i + 1] - w[i])
        phc = ph[i] + f * (ph[i + 1] - ph[i])
        pm = (math.degrees(phc) + 180.0) % 360.0
        pm = pm - 360.0 if pm > 180.0 else pm
        pms.append(pm)
        wcs.append(wc)
    # gain margin, exact: the smallest factor k (above or below 1) that makes the closed loop unstable
    gm = _gain_margin_db(ol0) if stable else 0.0
    if pms:
        # the phase rotation that puts a crossover onto -1 (either direction; valid for open-loop unstable L too)
        k = int(np.argmin(np.abs(pms)))
        pm, wc = abs(pms[k]), wcs[k]
        # a delay rotates every crossover clockwise by w*T: the first one that reaches -1
        dm = min(math.radians(p % 360.0) / x for p, x in zip(pms, wcs, strict=True))
    else:
        pm, wc, dm = math.inf, 0.0, math.inf
    # exact: whole extra steps of delay
    dsteps = 0
    if stable:
        for d in range(1, max_delay_steps + 1):
            if max_abs_eig(make_ol(0.0, d)) >= 1.0:
                break
            dsteps = d
    # lags
    if lag_grid is None:
        lag_grid = np.arange(1, 101) * 1e-3
    unstable = [float(t) for t in lag_grid if max_abs_eig(make_ol(float(t), 0)) >= 1.0]
    if not stable:
        t_crit = 0.0
    elif not unstable:
        t_crit = math.inf
    else:
        hi = min(unstable)
        lo = max([0.0] + [t for t in lag_grid if t < hi])
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if max_abs_eig(make_ol(mid, 0)) < 1.0:
                lo = mid
            else:
                hi = mid
        t_crit = lo
    rate_min = TAU_REF / t_crit if t_crit > 0 else math.inf
    oln = make_ol(*NOMINAL_ACTUATOR)
    return LoopMargins(stable, gm, pm, wc / (2 * math.pi), dm, dsteps, t_crit, rate_min, slowest_pole(ol0, dt),
                       slowest_pole(oln, dt), max_abs_eig(oln) < 1.0, unstable)


def vehicle_margins(front_params, mid_params, v_hat: float | None = 0.15, broken: str = "FL",
                    lag_grid: np.ndarray | None = None) -> LoopMargins:
    """Margins at the torque input of corner ``broken`` on the linearised whole vehicle, the other three channels
    closed (front channels ``front_params``, middle ``mid_params``)."""
    plant = vehicle_lti(v_hat)
    angles = plant[4]
    ctrls = {c: channel_lti(front_params if c.startswith("F") else mid_params, angles[c]) for c in VEHICLE_CORNERS}
    return margins_of(lambda lag, d: vehicle_open_loop(ctrls, plant, actuator_lti(lag, d), broken),
                      lag_grid=lag_grid)


