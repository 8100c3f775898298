"""Stability margins of an ALQ channel's loop at the torque input, on the linearised corner (issue 18 item 1).

What is analysed is the *shipped code*, not a re-derivation of it: the channel (``controller.channel.AlqChannel``,
the same bits as the native C port) is linearised numerically about its operating point -- every state of its
observer bank, integrator, reference filters and estimator filters, and its three inputs (arm angle, acceleration,
the applied torque it reads back) are perturbed by central differences of one ``step``. With ``gamma = 0`` (the
shipped vehicle default; for γ > 0, as in quarter_car.ssp, this is the frozen-θ̂ loop at θ0) and ``tau_max = inf``
the channel is affine on its interpolation segment (eq. 2) up to the tanh of eq. 4 / the anchored velocity, so the
Jacobian is its exact discrete-time state-space model (rounding only). The reference switch is forced every
sample (in operation ``r`` moves every sample, so ``F`` fires every step; controller-review §2).

Plant: the corner's full quarter-car linearisation (``plant.quarter_car.linearize``: body and arm, tyre, the
wheel-hop mode and the arm-locked zero pair), the strut damping linearised by describing function over a range of
strut speeds (0.05-0.5 m/s) and over the held-out plant variations (payload +-25 % of the corner's body share,
gas precharge +-20 %, damping x0.5/x2/x4, tyre stiffness +-20 %), discretised exactly (ZOH) at the 1 ms step.
The outputs the channel reads at t_k are the arm angle and the body acceleration, which -- as in the plant --
carries the direct torque feed-through of the torque held over [t_{k-1}, t_k) (the reaction on the hull). The
vehicle channels read the driver-seat / mid-hull acceleration; on the corner model this is the body acceleration
above the wheel (a corner approximation of the vehicle, stated in the table header). Actuator: the plant's own
model (plant.realism.Actuator): transport delay of whole steps, first-order lag with the step-mean torque.

Loop at the torque input: broken at the command, ``L(z) = -(channel response to the plant's outputs and to the
applied torque it reads back) * actuator``; negative feedback, so the closed loop is ``1/(1 + L)``. Reported per
channel and linearisation: gain margin (smallest |dB| over every phase crossover, so a conditionally stable loop
reports its lower margin too), phase margin (smallest over every gain crossover) and the crossover frequency,
delay margin (``min PM_i/w_i``, cross-checked by the exact discrete closed loop with whole-step extra delays), the
largest first-order lag ``T_crit`` that keeps the closed loop stable (scanned 0-100 ms in 1 ms, then bisected),
the smallest torque-rate limit as the equivalent lag ``R_min = tau_ref / T_crit`` (issue 18: a rate limit R acts
like a lag of about tau_max/R) and the closed-loop poles (continuous equivalents ``ln z / dt``; the slowest-decaying
one is reported) with the ideal and the nominal real actuator (lag 15 ms, delay 1 ms).
"""

from __future__ import annotations

import copy
import json
import math
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

from trailarm.errors import TrailarmError

__all__ = [
    "TARGETS", "STRUT_SPEEDS", "PLANT_VARIATIONS", "ChannelSetting", "LoopMargins", "MarginsError",
    "channel_lti", "channel_path", "plant_lti", "vehicle_lti", "vehicle_open_loop", "vehicle_margins", "margins_of",
    "actuator_lti", "open_loop", "closed_loop_matrix", "loop_margins", "with_overrides",
    "channel_settings", "shipped_settings", "analyse", "format_table", "plot_loops",
]

DT = 1e-3
#: issue 18 targets: gain margin [dB], phase margin [deg], delay margin [s], first-order lag that must be tolerated [s]
TARGETS = {"gain_margin_db": 6.0, "phase_margin_deg": 35.0, "delay_margin_s": 0.020, "lag_s": 0.100}
#: strut-speed amplitudes of the describing-function damping [m/s]
STRUT_SPEEDS = (0.05, 0.1, 0.15, 0.25, 0.5)
#: the held-out set's plant variations, as plant.realism.Realism fields (payload: fraction of the body share M_q)
PLANT_VARIATIONS: dict[str, dict[str, float]] = {
    "nominal": {},
    "payload +25%": {"payload_frac": 0.25}, "payload -25%": {"payload_frac": -0.25},
    "precharge x0.8": {"gas_precharge_scale": 0.8}, "precharge x1.2": {"gas_precharge_scale": 1.2},
    "damping x0.5": {"damping_scale": 0.5}, "damping x2": {"damping_scale": 2.0}, "damping x4": {"damping_scale": 4.0},
    "tyre x0.8": {"tyre_stiffness_scale": 0.8}, "tyre x1.2": {"tyre_stiffness_scale": 1.2},
}
#: nominal real actuator of issue 18 item 7 (5 kN m, lag 15 ms, rate 200 kN m/s, delay 1 ms)
NOMINAL_ACTUATOR: tuple[float, int] = (0.015, 1)  # (lag [s], delay [steps])
TAU_REF = 5000.0  # [N m] torque limit that turns a rate limit into an equivalent lag tau/R


class MarginsError(TrailarmError, ValueError):
    """Bad input to the margin analysis (names the thing and the fix)."""


# ------------------------------------------------------------------------------------------ the channel, linearised
_STATE_KEYS = ("bank", "lpf", "w", "y_prev", "r_prev", "aref", "est")


def _leaves(obj: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every float leaf of a nested dict/list/tuple."""
    if isinstance(obj, dict):
        return [p for k in obj for p in _leaves(obj[k], path + (k,))]
    if isinstance(obj, (list, tuple)):
        return [p for i, v in enumerate(obj) for p in _leaves(v, path + (i,))]
    if isinstance(obj, float):
        return [path]
    return []


def _get(obj: Any, path: tuple) -> float:
    for k in path:
        obj = obj[k]
    return float(obj)


def _set(obj: Any, path: tuple, value: float) -> Any:
    """Copy of ``obj`` with the leaf at ``path`` replaced (tuples rebuilt)."""
    if not path:
        return value
    k, rest = path[0], path[1:]
    if isinstance(obj, tuple):
        items = list(obj)
        items[k] = _set(items[k], rest, value)
        return tuple(items)
    obj[k] = _set(obj[k], rest, value)
    return obj


def _state_paths(data: dict) -> list[tuple]:
    paths = []
    for key in _STATE_KEYS:
        if key not in data or data[key] is None:
            continue
        for p in _leaves(data[key], (key,)):
            if key == "est" and p[1] in ("theta", "eps"):
                continue  # θ̂ is a parameter here (γ = 0); eps is an output
            if key == "aref" and p[1] == 1:
                continue  # the 'started' flag
            paths.append(p)
    return paths


def channel_lti(params, arm_angle: float, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                      np.ndarray]:
    """Discrete state-space ``(A, B, C, D)`` of one channel step: inputs (arm angle, acceleration, applied torque
    over the previous step), output the torque command, states every float the channel carries between steps.

    ``params`` is an ``AlqParams``; the analysis replaces ``tau_max`` by inf and ``gamma`` by 0 (the linear loop),
    and forces the reference switch every sample.
    """
    from trailarm.controller.channel import AlqChannel

    if params.mode == "passive":
        raise MarginsError("margins: a passive channel has no loop (mode = 'passive'); pick an ALQ parameter set")
    if params.mode == "skyhook":
        raise MarginsError("margins: mode = 'skyhook' is not analysed (it is a baseline, not an ALQ channel)")
    p = replace(params, tau_max=math.inf, gamma=0.0)
    p_forced = copy.copy(p)
    object.__setattr__(p_forced, "ref_change_tol", -1.0)  # |Δr| > -1 always: the switch fires every sample
    ch = AlqChannel(p)
    ch.reset(arm_angle)
    ch.params = p_forced
    for _ in range(3):  # past the first sample (the anchored filters take their first reading as the offset)
        ch.step(arm_angle, 0.0, p.tau0)
    base = ch.get_state()
    base = type(base)(p_forced, copy.deepcopy(base.data))
    paths = _state_paths(base.data)
    u0 = np.array([arm_angle, 0.0, p.tau0])

    def run(data: dict, u: np.ndarray) -> tuple[np.ndarray, float]:
        ch.set_state(type(base)(p_forced, copy.deepcopy(data)))
        tau = ch.step(float(u[0]), float(u[1]), float(u[2]))
        new = ch.get_state().data
        return np.array([_get(new, q) for q in paths]), tau

    nx, nu = len(paths), 3
    a = np.zeros((nx, nx))
    b = np.zeros((nx, nu))
    c = np.zeros((1, nx))
    d = np.zeros((1, nu))
    for j, q in enumerate(paths):
        x0 = _get(base.data, q)
        hp = _set(copy.deepcopy(base.data), q, x0 + eps)
        hm = _set(copy.deepcopy(base.data), q, x0 - eps)
        (xp, tp), (xm, tm) = run(hp, u0), run(hm, u0)
        a[:, j] = (xp - xm) / (2 * eps)
        c[0, j] = (tp - tm) / (2 * eps)
    scales = (eps, 1e-4, 1.0)  # rad, m/s², N m
    for j in range(nu):
        du = np.zeros(nu)
        du[j] = scales[j]
        (xp, tp), (xm, tm) = run(base.data, u0 + du), run(base.data, u0 - du)
        b[:, j] = (xp - xm) / (2 * scales[j])
        d[0, j] = (tp - tm) / (2 * scales[j])
    return a, b, c, d


def channel_path(ctrl, keep: str):
    """The channel model with one measurement path only: ``keep = "arm"`` (arm angle + read-back torque; the
    acceleration input cut) or ``"acc"`` (acceleration + read-back torque; the arm angle cut). For the
    decomposition of a loop (e.g. the arm-path-only screening of tools/servo_screen)."""
    a, b, c, d = ctrl
    cut = {"arm": 1, "acc": 0}[keep]
    b, d = b.copy(), d.copy()
    b[:, cut] = 0.0
    d[:, cut] = 0.0
    return a, b, c, d


# ------------------------------------------------------------------------------------------ plant and actuator
def plant_lti(qc_params, v_hat: float | None, dt: float = DT) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete model of the linearised quarter car, input the torque held over the step, outputs at t_k (arm angle,
    body acceleration).

    States ``(y_b, a, y_b', a', u_prev)``: ``u_prev`` is the torque held over [t_{k-1}, t_k), which the body
    acceleration at t_k feels directly (as the plant's output does) and which the channel reads back as
    ``tau_applied``. Returns ``(A, B, C, D)`` with C of 3 rows: arm angle, body acceleration, u_prev.
    ``v_hat = None``: the strict linearisation (bleed damping c1 only).
    """
    from trailarm.plant.quarter_car import linearize

    m, cm, k = linearize(qc_params, v_hat=v_hat)
    mi = np.linalg.inv(m)
    ac = np.zeros((4, 4))
    ac[:2, 2:] = np.eye(2)
    ac[2:, :2] = -mi @ k
    ac[2:, 2:] = -mi @ cm
    bc = np.zeros((4, 1))
    bc[2:, 0] = mi @ np.array([0.0, 1.0])
    em = sla.expm(np.block([[ac, bc], [np.zeros((1, 5))]]) * dt)
    phi, gam = em[:4, :4], em[:4, 4:]
    a = np.zeros((5, 5))
    a[:4, :4] = phi
    b = np.zeros((5, 1))
    b[:4] = gam
    b[4, 0] = 1.0
    c = np.zeros((3, 5))
    c[0, 1] = 1.0
    c[1, :4] = ac[2, :]
    c[1, 4] = bc[2, 0]
    c[2, 4] = 1.0
    return a, b, c, np.zeros((3, 1))


def actuator_lti(lag: float = 0.0, delay_steps: int = 0, dt: float = DT) -> tuple[np.ndarray, np.ndarray,
                                                                                np.ndarray, np.ndarray]:
    """plant.realism.Actuator without its rate limit: ``delay_steps`` whole-step delay, then the first-order lag
    whose step mean the plant applies. Input the command, output the applied torque."""
    if lag < 0.0 or not math.isfinite(lag):
        raise MarginsError(f"margins: actuator lag must be finite and >= 0 s (got {lag!r})")
    if delay_steps < 0:
        raise MarginsError(f"margins: actuator delay must be >= 0 steps (got {delay_steps!r})")
    nd = int(delay_steps)
    nl = 1 if lag > 0.0 else 0
    n = nd + nl
    a = np.zeros((n, n))
    b = np.zeros((n, 1))
    c = np.zeros((1, n))
    d = np.zeros((1, 1))
    # delay line: s_0 <- u, s_i <- s_{i-1}; delayed command = s_{nd-1}
    if nd:
        b[0, 0] = 1.0
        for i in range(1, nd):
            a[i, i - 1] = 1.0
    if nl:
        e = math.exp(-dt / lag)
        mw = (lag / dt) * (1.0 - e)
        il = nd
        a[il, il] = e
        if nd:
            a[il, nd - 1] = 1.0 - e
            c[0, nd - 1] = 1.0 - mw
        else:
            b[il, 0] = 1.0 - e
            d[0, 0] = 1.0 - mw
        c[0, il] = mw
    elif nd:
        c[0, nd - 1] = 1.0
    else:
        d[0, 0] = 1.0
    return a, b, c, d


def open_loop(ctrl, plant, act) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``L`` from the command ``u`` (loop broken at the torque input) to ``-`` the channel's command: states
    (actuator, plant, channel)."""
    ac_, bc_, cc_, dc_ = ctrl
    ap, bp, cp, _ = plant
    aa, ba, ca, da = act
    na, np_, nc = aa.shape[0], ap.shape[0], ac_.shape[0]
    n = na + np_ + nc
    a = np.zeros((n, n))
    b = np.zeros((n, 1))
    ia, ip, ic = slice(0, na), slice(na, na + np_), slice(na + np_, n)
    a[ia, ia] = aa
    b[ia] = ba
    # plant input = applied torque = ca xa + da u
    a[ip, ia] = bp @ ca
    a[ip, ip] = ap
    b[ip] = bp @ da
    # channel inputs = cp xp (no feed-through: outputs at t_k depend on states only)
    a[ic, ip] = bc_ @ cp
    a[ic, ic] = ac_
    c = np.zeros((1, n))
    c[0, ip] = -(dc_ @ cp)[0]
    c[0, ic] = -cc_[0]
    return a, b, c, np.zeros((1, 1))


def closed_loop_matrix(ol) -> np.ndarray:
    """State matrix of the closed loop ``u = -L u`` (negative feedback, no feed-through)."""
    a, b, c, _ = ol
    return a - b @ c


def _max_abs_eig(ol) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(ol)))))


def _slowest_pole(ol, dt: float = DT) -> complex:
    z = np.linalg.eigvals(closed_loop_matrix(ol))
    z = z[np.abs(z) > 1e-12]
    s = np.log(z.astype(complex)) / dt
    return complex(s[np.argmax(s.real)])


VEHICLE_CORNERS = ("FL", "FR", "ML", "MR")


def vehicle_lti(v_hat: float | None = None, vehicle_params=None, eps: float = 1e-7):
    """Discrete model of the whole 9-DOF vehicle (plant.vehicle.Vehicle, ideal actuator) about its static state, by
    central differences of one 1 ms ``step``: inputs the four torques (FL, FR, ML, MR), states the vehicle's 18
    plus the 12 outputs the channels read at t_k (``a_c``, the channel's acceleration -- driver for the front,
    mid hull for the middle -- and ``tau_app_c`` per corner), which the step computes from (x_k, u_k). Strut damping:
    ``v_hat`` None = bleed c1 only; else every strut's orifice damping replaced by its describing-function value
    ``c1 + 8/(3 pi) (c2_bump + c2_reb)/2 v_hat``. Returns ``(A, B, C, D, arm_angles)``; C selects the 12 outputs."""
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.inprocess import CHANNEL_ACC

    vp = VehicleParams() if vehicle_params is None else vehicle_params
    if v_hat is not None:
        st = vp.strut
        c_eq = st.c1 + 8.0 / (3.0 * math.pi) * 0.5 * (st.c2_bump + st.c2_reb) * v_hat
        vp = replace(vp, strut=replace(st, c1=c_eq, c2_bump=0.0, c2_reb=0.0))
    veh = Vehicle(vp)
    base = veh.get_state()
    names = [n for c in VEHICLE_CORNERS for n in (f"a_{c}", CHANNEL_ACC[c], f"tau_app_{c}")]
    x0 = np.array(base[0])
    nx, ny, nu = x0.size, len(names), 4

    def run(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        veh.set_state((tuple(float(v) for v in x),) + tuple(base[1:]))
        veh.step(0.0, DT, [float(v) for v in u])
        st = veh.get_state()
        return np.r_[np.array(st[0]), [st[3][n] for n in names]]

    a = np.zeros((nx + ny, nx + ny))
    b = np.zeros((nx + ny, nu))
    u0 = np.zeros(nu)
    for j in range(nx):
        dx = np.zeros(nx)
        dx[j] = eps * max(1.0, abs(x0[j]))
        a[:, j] = (run(x0 + dx, u0) - run(x0 - dx, u0)) / (2 * dx[j])
    for j in range(nu):
        du = np.zeros(nu)
        du[j] = 1.0
        b[:, j] = (run(x0, u0 + du) - run(x0, u0 - du)) / 2.0
    c = np.zeros((ny, nx + ny))
    c[:, nx:] = np.eye(ny)
    angles = {cn: float(base[3][f"a_{cn}"]) for cn in VEHICLE_CORNERS}
    return a, b, c, np.zeros((ny, nu)), angles


def vehicle_open_loop(ctrls: dict[str, tuple], plant, act, broken: str = "FL"):
    """The vehicle with its four channels, broken at the torque command of corner ``broken`` (the other three
    closed); actuator ``act`` on every corner. Same sign convention as :func:`open_loop`."""
    ap, bp, cp, _ = plant[:4]
    aa, ba, ca, da = act
    na, npl = aa.shape[0], ap.shape[0]
    ncs = [ctrls[c][0].shape[0] for c in VEHICLE_CORNERS]
    n = 4 * na + npl + sum(ncs)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C = np.zeros((1, n))
    ip = slice(4 * na, 4 * na + npl)
    offs, o = [], 4 * na + npl
    for k in ncs:
        offs.append(slice(o, o + k))
        o += k
    for i, cn in enumerate(VEHICLE_CORNERS):
        ia = slice(i * na, (i + 1) * na)
        ac_, bc_, cc_, dc_ = ctrls[cn]
        ic = offs[i]
        rows = cp[3 * i:3 * i + 3, :]  # this corner's (arm angle, acceleration, applied torque)
        A[ia, ia] = aa
        # applied torque of corner i = ca xa + da u_i -> plant input column i
        A[ip, ia] += np.outer(bp[:, i], ca[0])
        A[ic, ip] = bc_ @ rows
        A[ic, ic] = ac_
        cmd = np.zeros(n)  # channel i's command as a row over the state
        cmd[ip] = (dc_ @ rows)[0]
        cmd[ic] = cc_[0]
        if cn == broken:
            B[ia, 0] = ba[:, 0]
            B[ip, 0] += bp[:, i] * da[0, 0]
            C[0] = -cmd
        else:
            A[ia, :] += np.outer(ba[:, 0], cmd)
            A[ip, :] += np.outer(bp[:, i] * da[0, 0], cmd)
    A[ip, ip] += ap
    return A, B, C, np.zeros((1, 1))


def vehicle_margins(front_params, mid_params, v_hat: float | None = 0.15, broken: str = "FL",
                    lag_grid: np.ndarray | None = None) -> LoopMargins:
    """Margins at the torque input of corner ``broken`` on the linearised whole vehicle, the other three channels
    closed (front channels ``front_params``, middle ``mid_params``)."""
    plant = vehicle_lti(v_hat)
    angles = plant[4]
    ctrls = {c: channel_lti(front_params if c.startswith("F") else mid_params, angles[c]) for c in VEHICLE_CORNERS}
    return margins_of(lambda lag, d: vehicle_open_loop(ctrls, plant, actuator_lti(lag, d), broken),
                      lag_grid=lag_grid)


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


def _freq_response(ol, w: np.ndarray, dt: float = DT) -> np.ndarray:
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
    stable = _max_abs_eig(ol0) < 1.0
    w = 2 * math.pi * np.logspace(-2, math.log10(0.499 / dt), 6000 if ol0[0].shape[0] <= 60 else 2000)
    g = _freq_response(ol0, w, dt)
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
            if _max_abs_eig(make_ol(0.0, d)) >= 1.0:
                break
            dsteps = d
    # lags
    if lag_grid is None:
        lag_grid = np.arange(1, 101) * 1e-3
    unstable = [float(t) for t in lag_grid if _max_abs_eig(make_ol(float(t), 0)) >= 1.0]
    if not stable:
        t_crit = 0.0
    elif not unstable:
        t_crit = math.inf
    else:
        hi = min(unstable)
        lo = max([0.0] + [t for t in lag_grid if t < hi])
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if _max_abs_eig(make_ol(mid, 0)) < 1.0:
                lo = mid
            else:
                hi = mid
        t_crit = lo
    rate_min = TAU_REF / t_crit if t_crit > 0 else math.inf
    oln = make_ol(*NOMINAL_ACTUATOR)
    return LoopMargins(stable, gm, pm, wc / (2 * math.pi), dm, dsteps, t_crit, rate_min, _slowest_pole(ol0, dt),
                       _slowest_pole(oln, dt), _max_abs_eig(oln) < 1.0, unstable)


# ------------------------------------------------------------------------------------------ settings
@dataclass(frozen=True)
class ChannelSetting:
    """A shipped channel parameter set and the corner quarter car it runs on."""

    name: str
    params: Any  # AlqParams
    plant: Any  # QuarterCarParams
    acc_note: str


def _vary(qc, variation: dict[str, float]):
    from trailarm.plant.quarter_car import vary_quarter_car
    from trailarm.plant.realism import Realism

    v: dict[str, Any] = dict(variation)
    frac = v.pop("payload_frac", 0.0)
    if frac:
        v["payload_mass"] = frac * qc.M_q
    return vary_quarter_car(qc, Realism(**v)) if v else qc


#: controller component of an SSP -> (label, which corner quarter car); FR/MR are the mirror images of FL/ML
_CHANNELS = {"controller": ("quarter car", "quarter_car"), "ctrl_FL": ("vehicle front", "front"),
             "ctrl_ML": ("vehicle middle", "mid")}


def _corner(which: str):
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.vehicle_params import VehicleParams, static_wheel_loads
    from trailarm.study.project import corner_quarter_car

    if which == "quarter_car":
        return QuarterCarParams()
    front, mid, _ = static_wheel_loads(VehicleParams())
    return corner_quarter_car(front if which == "front" else mid)


def _ssp_values(path: Path) -> dict[str, dict[str, Any]]:
    """Controller component -> its bound parameter values, read by the master's SSP reader (no FMU opened)."""
    from trailarm.cosim.ssp import load_system

    if not path.is_file():
        raise MarginsError(f"margins: {path} is not a file; build the SSP packages with `trailarm build` "
                           "(build/ssp/vehicle.ssp, quarter_car.ssp, vehicle_native.ssp)")
    if not zipfile.is_zipfile(path):
        raise MarginsError(f"margins: {path} is not an SSP archive (zip); pass a build/ssp/*.ssp file")
    try:
        loaded = load_system(path, validate=False)
    except Exception as exc:  # the reader's own error names the problem
        raise MarginsError(f"margins: {path}: cannot read the SSP ({exc})") from exc
    try:
        return {name: {p: pv.value for b in comp.bindings for p, pv in b.values.items()}
                for name, comp in loaded.components.items() if name in _CHANNELS}
    finally:
        loaded.close()


def channel_settings(ssp: Path | str) -> list[ChannelSetting]:
    """The channel settings an SSP package ships (its controller parameter bindings, with the build's computed θ0)
    and their corners; ``"defaults"``: the AlqController(Native) FMU's own defaults on the default quarter car."""
    from trailarm.controller.params import AlqParams
    from trailarm.study.inprocess import alq_params

    if str(ssp) == "defaults":
        return [ChannelSetting("FMU defaults", AlqParams(), _corner("quarter_car"), "body acceleration")]
    found = _ssp_values(Path(ssp))
    if not found:
        raise MarginsError(f"margins: {ssp} has no ALQ controller component ({', '.join(_CHANNELS)}); pass a "
                           "build/ssp/*.ssp file made by `trailarm build`")
    out = []
    for comp, values in found.items():
        label, which = _CHANNELS[comp]
        try:
            params = alq_params(values)
        except (TypeError, ValueError) as exc:
            raise MarginsError(f"margins: {ssp}:{comp}: invalid controller parameters ({exc})") from exc
        out.append(ChannelSetting(label, params, _corner(which), "body acceleration"))
    return sorted(out, key=lambda s: s.name)


def shipped_settings() -> list[ChannelSetting]:
    """Every channel setting the project ships, from the SSP sources and the build's computed θ0 (no build
    needed): quarter car, vehicle front and middle (also those of vehicle_native.ssp) and the FMU defaults."""
    from trailarm.study.inprocess import alq_params, quarter_car_values, vehicle_channel_values

    return [ChannelSetting("quarter car", alq_params(quarter_car_values()[1]), _corner("quarter_car"),
                           "body acceleration"),
            ChannelSetting("vehicle front", alq_params(vehicle_channel_values("FL")), _corner("front"),
                           "driver acceleration ~ corner body acceleration"),
            ChannelSetting("vehicle middle", alq_params(vehicle_channel_values("ML")), _corner("mid"),
                           "mid-hull acceleration ~ corner body acceleration")] + channel_settings("defaults")


def analyse(setting: ChannelSetting, strut_speeds=STRUT_SPEEDS, variations: dict | None = None) -> list[dict]:
    """Margins of ``setting`` on every (strut speed, plant variation) linearisation: one row each."""
    from trailarm.plant.quarter_car import static_equilibrium

    variations = {"nominal": {}} if variations is None else variations
    rows = []
    for vname, var in variations.items():
        qc = _vary(setting.plant, var)
        a_static = static_equilibrium(qc, 0.0)[0]
        ctrl = channel_lti(setting.params, a_static)
        for v in strut_speeds:
            m = loop_margins(ctrl, plant_lti(qc, v))
            rows.append({"channel": setting.name, "variation": vname, "v_hat": v, **m.as_dict(),
                         "misses": m.meets()})
    return rows


def format_table(rows: list[dict]) -> str:
    """Plain-text table of :func:`analyse` rows."""
    head = (f"{'channel':<15} {'plant':<15} {'v_hat':>5} {'GM dB':>6} {'PM deg':>6} {'f_c Hz':>6} {'DM ms':>6} "
            f"{'DM st':>5} {'T_crit ms':>9} {'R_min kN.m/s':>12} {'pole ideal':>17} {'pole 15ms+1':>17}  targets")
    lines = [head, "-" * len(head)]

    def pole(p):
        return f"{p[0]:+7.2f}@{p[1]:5.2f}Hz"

    for r in rows:
        t = "inf" if math.isinf(r["lag_crit_s"]) else f"{1e3 * r['lag_crit_s']:.1f}"
        rm = "<=50" if math.isinf(r["lag_crit_s"]) else ("inf" if math.isinf(r["rate_min"])
                                                         else f"{r['rate_min'] / 1e3:.0f}")
        ok = "met" if not r["misses"] else "MISSED: " + "; ".join(r["misses"])
        lines.append(f"{r['channel']:<15} {r['variation']:<15} {r['v_hat']:5.2f} {r['gain_margin_db']:6.1f} "
                     f"{r['phase_margin_deg']:6.1f} {r['crossover_hz']:6.2f} {1e3 * r['delay_margin_s']:6.1f} "
                     f"{r['delay_margin_steps']:5d} {t:>9} {rm:>12} {pole(r['pole_ideal']):>17} "
                     f"{pole(r['pole_nominal']):>17}  {ok}")
    return "\n".join(lines)


def plot_loops(settings: list[ChannelSetting], out_dir: Path, v_hats=(0.05, 0.15, 0.5)) -> list[Path]:
    """One Bode + Nyquist PNG per channel (ideal actuator, nominal plant, several strut speeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from trailarm.plant.quarter_car import static_equilibrium

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    w = 2 * math.pi * np.logspace(-2, math.log10(499.0), 3000)
    for s in settings:
        ctrl = channel_lti(s.params, static_equilibrium(s.plant, 0.0)[0])
        fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
        for v in v_hats:
            g = _freq_response(open_loop(ctrl, plant_lti(s.plant, v), actuator_lti()), w)
            f = w / (2 * math.pi)
            ax[0].semilogx(f, 20 * np.log10(np.abs(g)), label=f"v_hat {v:g} m/s")
            ax[1].semilogx(f, np.degrees(np.unwrap(np.angle(g))))
            ax[2].plot(g.real, g.imag)
        ax[0].axhline(0, color="k", lw=0.5)
        ax[0].set(xlabel="f [Hz]", ylabel="|L| [dB]", title=f"{s.name}: loop at the torque input")
        ax[0].legend()
        ax[1].set(xlabel="f [Hz]", ylabel="arg L [deg]")
        ax[2].plot([-1], [0], "r+", ms=12)
        ax[2].set(xlim=(-3, 1), ylim=(-2, 2), xlabel="Re L", ylabel="Im L", title="Nyquist (zoom at -1)")
        fig.tight_layout()
        p = out_dir / f"margins_{s.name.replace(' ', '_')}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    return paths


def with_overrides(settings: list[ChannelSetting], overrides: dict[str, str] | None) -> list[ChannelSetting]:
    """The settings with controller parameters replaced (``name -> value`` text, typed like the AlqParams field)."""
    if not overrides:
        return settings
    from dataclasses import fields

    out = []
    for s in settings:
        types = {f.name: type(getattr(s.params, f.name)) for f in fields(s.params)}
        kw: dict[str, Any] = {}
        for name, text in overrides.items():
            if name not in types:
                raise MarginsError(f"margins: --param {name}: not a controller parameter (AlqParams field); "
                                   f"e.g. lq_weight, observer_pole, reference_form")
            kind = types[name]
            try:
                kw[name] = text if kind is str else (int(text) if kind is int else float(text))
            except ValueError as exc:
                raise MarginsError(f"margins: --param {name}={text!r}: not a {kind.__name__}") from exc
        try:
            out.append(replace(s, params=replace(s.params, **kw)))
        except (TypeError, ValueError) as exc:
            raise MarginsError(f"margins: --param: invalid controller parameters for {s.name} ({exc})") from exc
    return out


def main(ssp: str, plot_dir: str | None = None, as_json: str | None = None, variations: bool = True,
         overrides: dict[str, str] | None = None, vehicle: bool = False) -> int:
    """``trailarm margins SSP``: the table (+ plots, + JSON); exit 1 when a setting misses a target."""
    settings = with_overrides(channel_settings(ssp), overrides)
    rows = []
    for s in settings:
        rows += analyse(s, variations=PLANT_VARIATIONS if variations else None)
    print(f"loop at the torque input, linearised corner quarter car, 1 ms step; channel = {ssp}"
          + (f" with {overrides}" if overrides else ""))
    print(f"targets: GM >= {TARGETS['gain_margin_db']:g} dB, PM >= {TARGETS['phase_margin_deg']:g} deg, "
          f"DM >= {1e3 * TARGETS['delay_margin_s']:g} ms, stable for lags 0-{1e3 * TARGETS['lag_s']:g} ms")
    print(format_table(rows))
    if vehicle:
        byname = {s.name: s for s in settings}
        if not {"vehicle front", "vehicle middle"} <= set(byname):
            raise MarginsError(f"margins --vehicle: {ssp} has no vehicle front and middle channels (a vehicle SSP)")
        vrows = []
        for corner in ("FL", "ML"):
            for v in STRUT_SPEEDS[::2]:
                m = vehicle_margins(byname["vehicle front"].params, byname["vehicle middle"].params, v, corner)
                vrows.append({"channel": f"vehicle {corner}", "variation": "whole vehicle", "v_hat": v,
                              **m.as_dict(), "misses": m.meets()})
        print("\nwhole linearised vehicle (9 DOF), loop at one corner's torque input with the other three closed; "
              "the lag acts on all four actuators:")
        print(format_table(vrows))
        rows += vrows
    if plot_dir:
        for p in plot_loops(settings, Path(plot_dir)):
            print(f"wrote {p}")
    if as_json:
        Path(as_json).parent.mkdir(parents=True, exist_ok=True)
        Path(as_json).write_text(json.dumps(rows, indent=1, default=str))
        print(f"wrote {as_json}")
    return 1 if any(r["misses"] for r in rows) else 0
