"""The loop's parts as discrete-time state-space models: the channel linearised from its code, the corner plant,
the actuator, the whole vehicle (see :mod:`trailarm.study.margins`)."""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any

import numpy as np
import scipy.linalg as sla

from trailarm.constants import ARM_CORNERS, BASE_STEP
from trailarm.errors import TrailarmError

#: the channel's sample time [s]
DT = BASE_STEP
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
_STATE_KEYS = ("bank", "lpf", "w", "y_prev", "r_prev", "aref", "ride", "est")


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


def _state_paths(data: dict, ride_only: bool = False) -> list[tuple]:
    paths = []
    for key in (("ride",) if ride_only else _STATE_KEYS):  # mode "ride" carries nothing else between steps
        if key not in data or data[key] is None:
            continue
        for p in _leaves(data[key], (key,)):
            if key == "est" and p[1] in ("theta", "eps"):
                continue  # θ̂ is a parameter here (γ = 0); eps is an output
            if key in ("aref", "ride") and p[1] == 1:
                continue  # the 'started' flag
            if key == "ride" and p[1] == 2:
                continue  # the velocity read-out (a copy of stages[1] - stages[2])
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
    paths = _state_paths(base.data, ride_only=p.mode == "ride")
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


def max_abs_eig(ol) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(ol)))))


def slowest_pole(ol, dt: float = DT) -> complex:
    z = np.linalg.eigvals(closed_loop_matrix(ol))
    z = z[np.abs(z) > 1e-12]
    s = np.log(z.astype(complex)) / dt
    return complex(s[np.argmax(s.real)])


VEHICLE_CORNERS = ARM_CORNERS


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
