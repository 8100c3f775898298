"""One adaptive-LQ trailing-arm channel: the per-sample update order of control-spec §1.7 (steps 1–11).

Signal flow per call of :meth:`AlqChannel.step` at ``t_k`` (measurements ``y_k`` = arm angle, ``ÿ_k`` = vertical
acceleration used by eq (4), and optionally the torque that the plant actually applied over ``[t_{k−1}, t_k)``):

1. finish the previous interval with the applied torque ``u_{k−1}`` (measured, else the channel's own saturated
   command): ``ū_{k−1} = u_{k−1} − q1 w_{k−1}`` (the ū consistent with the applied torque, §1.6); propagate the four
   observers with it (step 10); ``w_k = w_{k−1} + dt ū_{k−1}``; ``ξ_u`` with ``u_{k−1}`` (ZOH); then ``ξ_y`` from
   ``y_{k−1}`` to ``y_k`` (FOH, step 11);
2. ``r_k`` from eq (4) (step 1), or an externally given reference;
3. regressor, normalisation, ε and ``θ̂_{k+1}`` with projection (steps 2–4), ``(B̂, K̂o) = build(θ̂_{k+1})`` (step 5);
4. every ``gain_update_steps`` samples a guarded LQ update from ``(Â, B̂)`` (step 6);
5. mode ``"alq"``: if ``|r_k − r_{k−1}| > δ_r`` then ``ê_k = F(X_k; r_k)`` (eq (2)–(3), step 7);
6. ``ū_k = −K̂c ê_k``, ``u_cmd = ū_k + q1 w_k`` (``u = (Q1/Q_m) ū``, §1.6), clipped to ±tau_max (to 0 in passive mode)
   (step 8).

Deferring step 10 to the next call lets the observers, the integrator and the estimator use the torque the plant really
applied (anti-windup, §1.6); the result equals the order of §1.7 when the plant applies the command. Internally torque
is normalised by ``torque_scale``; all public attributes are SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .linalg import dot
from .lq import LqGainScheduler, build, e_system_vectors, poly_power
from .model import GradientEstimator, projection_bounds
from .observer import ObserverBank, steady_state_direction
from .params import AlqParams
from .reference import AnchoredReference, ReferenceCalculator
from .ride import RidePath
from .supervisor import Supervisor

__all__ = ["AlqChannel", "AlqChannelState"]


@dataclass(frozen=True)
class AlqChannelState:
    """Snapshot of an :class:`AlqChannel` (picklable; produced by ``get_state``, consumed by ``set_state``).

    Attributes
    ----------
    params : AlqParams
        Parameters of the channel the state belongs to.
    data : dict
        Deep copy of every mutable quantity.
    """

    params: AlqParams
    data: dict


def _check_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"AlqChannel: {name} must be a real number (got {value!r})") from exc
    if not math.isfinite(v):
        raise ValueError(f"AlqChannel: {name} must be finite (got {v!r})")
    return v


class AlqChannel:
    """Adaptive LQ controller for one actively torqued trailing arm (control-spec §0 item 1, §1–§3).

    Parameters
    ----------
    params : AlqParams
        Validated parameters.

    Attributes
    ----------
    tau_cmd : float
        Last (saturated) torque command [N m].
    tau_unsat : float
        Last torque command before saturation [N m].
    reference : float
        Last arm-angle reference r [rad].
    estimation_error : float
        Last normalised estimation error ε [rad].
    step_index : int
        Number of ``step`` calls since ``reset``.
    """

    def __init__(self, params: AlqParams) -> None:
        if not isinstance(params, AlqParams):
            raise ValueError(f"AlqChannel needs an AlqParams instance (got {type(params).__name__})")
        p = params
        self.params = p
        self._n = p.n
        self._m = p.m
        self._nb = p.m + 1
        self._n2m0 = p.n == 2 and p.m == 0
        self._u_scale = p.resolved_torque_scale
        th0_si = p.theta0_resolved
        self._theta0 = tuple(t * self._u_scale for t in th0_si[: self._nb]) + tuple(th0_si[self._nb :])
        self._a_star = poly_power(p.observer_pole, p.n + 1)
        self._q1 = p.q1
        self._dt = p.dt
        self._y_op = p.r_init
        self._u_op = p.tau0
        self._tau_lim = 0.0 if p.mode == "passive" else p.tau_max
        self._switching = p.mode == "alq"
        self._skyhook = p.mode == "skyhook"
        self._ride_only = p.mode == "ride"
        self._ride = (RidePath(p.ride_gain, p.ride_cutoff, p.velocity_cutoff, p.hf_cutoff, p.dt, p.arm_length,
                               p.ride_cancel, p.strut_lever, p.strut_c1, p.strut_c2_bump, p.strut_c2_reb)
                      if p.ride_active else None)
        self._anchored = p.reference_form == "anchored"
        self._aref = (AnchoredReference(p.r_min, p.r_max, p.r_init, p.velocity_gain, p.velocity_cutoff,
                                        p.anchor_cutoff, p.dt, hf_cutoff=p.hf_cutoff) if self._anchored else None)
        # issue 18: rate-aware command (window ±tau_rate_max·dt around the applied torque) and the supervisor
        self._rate = math.isfinite(p.tau_rate_max)
        self._rate_d = p.tau_rate_max * p.dt
        self._u_base = p.tau0
        self._sup = Supervisor(p) if p.supervisor and p.mode != "passive" else None
        # verify, then engage: the ride path is the supervisor's fallback (not added; the servo reads back all)
        self._verify = self._sup is not None and math.isfinite(p.supervisor_verify)
        self._governor = self._anchored and self._switching and (math.isfinite(p.tau_max) or self._rate)
        # static compliance b0/a0 of θ0 [rad/(N m)], used by the anchored form only (AlqParams refuses a0 = 0 there)
        self._compliance = th0_si[p.m] / th0_si[-1] if th0_si[-1] != 0.0 else 0.0
        lower, upper = projection_bounds(self._theta0, p.m, p.box_frac, p.b0_min_frac)
        self._est = GradientEstimator(
            p.n, p.m, self._theta0, p.filter_pole, p.dt, p.gamma, p.alpha_n, lower, upper,
            foh=p.foh, sigma0=p.sigma0, sigma_m0=p.sigma_m0, dead_zone=p.dead_zone,
        )  # fmt: skip
        self._bank = ObserverBank(self._a_star, p.dt, p.r_min, p.r_max)
        self._ref = ReferenceCalculator(
            p.r_init, p.r_min, p.r_max, p.k_ref, p.acc_scale, p.lpf_cutoff, p.dt, hf_cutoff=p.hf_cutoff
        )
        self._lq = LqGainScheduler(p.lq_weight, p.gain_update, p.gain_update_steps, p.gain_bound, p.stability_margin)
        a_hat, b_hat, _ = build(self._theta0, p.n, p.m, p.q1, self._a_star)
        self._lq.initialise(a_hat, b_hat)
        self._lq_initial = self._lq.get_state()
        self.reset(p.r_init)

    # -- lifecycle
    def reset(self, arm_angle: float, reference: float | None = None) -> None:
        """Initialise for a plant at rest at ``arm_angle`` with the static torque ``tau0`` (control-spec §2.3).

        ``θ̂ = θ0``, estimator filters at steady state, ``X_j = v(θ0)(y0 − r_j)``, ``ê = v(θ0)(y0 − r0)``, ``w =
        tau0/q1`` (ū = 0), the acceleration low-pass at 0 and the LQ gain of θ0.

        Parameters
        ----------
        arm_angle : float
            Arm angle at rest y0 [rad].
        reference : float, optional
            Initial reference r0 [rad] (default ``r_init``), clipped to ``[r_min, r_max]``.
        """
        p = self.params
        y0 = _check_finite("arm_angle", arm_angle)
        r0 = p.r_init if reference is None else self._clip_ref(_check_finite("reference", reference))
        self._est.reset(y0 - self._y_op, 0.0)
        self._lq.set_state(self._lq_initial)
        self._b_hat, self._k_o = e_system_vectors(self._theta0, p.n, p.m, p.q1, self._a_star)
        self._bank.reset(steady_state_direction(self._theta0, p.n, p.m), y0, r0)
        self._ref.reset(0.0)
        if self._aref is not None:
            self._aref.reset(y0)
        if self._ride is not None:
            self._ride.reset(y0)
        if self._sup is not None:
            self._sup.reset()
        self._u_base = p.tau0
        self._w = (p.tau0 / self._u_scale) / p.q1
        self._y_prev = y0
        self._r_prev = r0
        self._tau_prev = p.tau0
        self.tau_cmd = p.tau0
        self.tau_unsat = p.tau0
        self.reference = r0
        self.estimation_error = 0.0
        self.step_index = 0

    def _clip_ref(self, r: float) -> float:
        p = self.params
        return p.r_min if r < p.r_min else (p.r_max if r > p.r_max else r)

    # -- the per-sample update
    def step(
        self, arm_angle: float, acc_vertical: float, tau_applied: float = math.nan, reference: float | None = None,
        body_velocity: float = 0.0, arm_rate: float = 0.0,
    ) -> float:
        """One control sample at ``t_k`` (control-spec §1.7 update order): the torque command for ``[t_k, t_k+1)``.

        Parameters
        ----------
        arm_angle : float
            Measured arm angle ``y_k`` [rad] (plant-spec §0 sign).
        acc_vertical : float
            Measured vertical acceleration for eq (4) [m/s²] (gravity removed, up positive; driver or hull, control-spec
            §3).
        tau_applied : float, optional
            Torque the plant applied over ``[t_{k−1}, t_k)`` [N m] (e.g. the plant's ``tau_applied`` output at ``t_k``).
            NaN (default): use the channel's own saturated command. Used for anti-windup and estimation (§1.6).
        reference : float, optional
            Externally given reference [rad] replacing eq (4) (tests, [JL] Fig. 5/6); clipped to ``[r_min, r_max]``. The
            eq (4) low-pass still runs.
        body_velocity, arm_rate : float, optional
            Mode ``"skyhook"`` only: the hull's vertical velocity above the wheel [m/s] (ideal sensor) and the arm
            rate [rad/s] (strut-damping cancellation).

        Returns
        -------
        float
            ``tau_cmd``, saturated to ±tau_max (0 in passive mode).

        Raises
        ------
        ValueError
            If an input is NaN/inf (``tau_applied`` may be NaN, not inf).
        """
        # fast path for finite Python floats (x − x is 0.0 unless x is NaN/inf); anything else via _check_finite
        y = arm_angle
        if type(y) is not float or y - y != 0.0:
            y = _check_finite("arm_angle", arm_angle)
        acc = acc_vertical
        if type(acc) is not float or acc - acc != 0.0:
            acc = _check_finite("acc_vertical", acc_vertical)
        u_prev = self._tau_prev
        if tau_applied is not None:
            ta = float(tau_applied)
            if math.isinf(ta):
                raise ValueError(f"AlqChannel: tau_applied must be finite or NaN (got {ta!r})")
            if ta == ta:
                u_prev = ta
        r_ext = None if reference is None else _check_finite("reference", reference)
        if self._skyhook:
            return self._skyhook_step(y, body_velocity, arm_rate)
        u_app = u_prev  # the whole applied torque (the supervisor and the rate window act on the whole command)
        ride = self._ride
        if ride is not None:
            if self._ride_only:
                return self._ride_step(y, acc)
            if not self._verify:
                u_prev -= ride.torque  # the servo's read-back: the applied torque less the ride torque commanded

        q1 = self._q1
        us = self._u_scale
        est = self._est
        bank = self._bank
        # 1. finish [t_{k-1}, t_k) with the applied torque (steps 10-11 of the previous sample)
        u_bar_prev = u_prev / us - q1 * self._w
        bank.propagate(u_bar_prev, self._y_prev, self._r_prev, self._b_hat, self._k_o)
        self._w += self._dt * u_bar_prev
        est.propagate_u((u_prev - self._u_op) / us)
        y_dev = y - self._y_op
        est.propagate_y(y_dev)
        # 2. reference (step 1)
        r = self._ref.update(acc)
        if self._aref is not None:
            r = self._clip_ref(self._aref.update(y - u_prev * self._compliance, acc)[1])
        if r_ext is not None:
            r = self._clip_ref(r_ext)
        # 3. adaptive law and certainty-equivalence vectors (steps 2-5)
        eps = est.adapt(y_dev)
        theta = est.theta
        if self._n2m0:  # e_system_vectors unrolled (same operations)
            b0 = theta[0]
            a_st = self._a_star
            self._b_hat = (0.0, 0.0 + b0, 0.0 + b0 * q1)
            self._k_o = (a_st[0] - theta[1], a_st[1] - theta[2], a_st[2])
        else:
            self._b_hat, self._k_o = e_system_vectors(theta, self._n, self._m, q1, self._a_star)
        # 4. LQ gain (step 6)
        self.step_index += 1
        lq = self._lq
        if self.step_index % lq.every == 0:
            if self._n == 2:  # 3-state error system: scalar LQ path, Â as row tuples (same entries as build())
                nb = self._nb
                a_rows = ((-theta[nb], 1.0, 0.0), (-theta[nb + 1], 0.0, 1.0), (0.0, 0.0, 0.0))
                lq.update(a_rows, self._b_hat)
            else:  # general order: Â = [−θ̂1 | I; 0] as rows of plain floats (alq_channel.c a_hat_rows)
                nb = self._nb
                n = self._n
                a_gen = [[-theta[nb + i]] + [1.0 if j == i else 0.0 for j in range(n)] for i in range(n)]
                a_gen.append([0.0] * (n + 1))
                lq.update(a_gen, self._b_hat)
        # 5. reference switching (step 7)
        switched = False
        if self._switching and abs(r - self._r_prev) > self.params.ref_change_tol:
            bank.switch_reference(r)
            switched = True
        # 6. control law and saturation (step 8)
        if self._n == 2:
            k0, k1, k2 = lq.k_list
            x0, x1, x2 = bank.x_hat
            u_bar = -(0.0 + k0 * x0 + k1 * x1 + k2 * x2)  # = -dot(...) of the general branch
        elif self._n == 4:  # N = 5 unrolled (the same operations as dot())
            k0, k1, k2, k3, k4 = lq.k_list
            x0, x1, x2, x3, x4 = bank.x_hat
            u_bar = -(0.0 + k0 * x0 + k1 * x1 + k2 * x2 + k3 * x3 + k4 * x4)
        else:
            u_bar = -dot(lq.k_list, bank.x_hat)
        tau_unsat = (u_bar + q1 * self._w) * us
        self._u_base = u_prev
        if self._governor and switched and r_ext is None:
            r, u_bar, tau_unsat = self._govern(r, u_bar, tau_unsat, lq.k_list)
        fallback = 0.0
        if ride is not None:
            if self._verify:
                fallback = ride.update(y, acc)
            else:
                tau_unsat += ride.update(y, acc)
        req = tau_unsat
        if self._sup is not None:  # issue 18 item 4: fail-soft supervisor (controller/supervisor.py)
            req = self._sup.step(tau_unsat, self._tau_prev, u_app, (y - self._y_prev) / self._dt, fallback)
        if self._rate:  # issue 18 item 3: the command stays within reach of the applied torque
            lo = u_app - self._rate_d
            hi = u_app + self._rate_d
            req = lo if req < lo else (hi if req > hi else req)
        lim = self._tau_lim
        tau = lim if req > lim else (-lim if req < -lim else req)
        self._y_prev = y
        self._r_prev = r
        self._tau_prev = tau
        self.tau_cmd = tau
        self.tau_unsat = tau_unsat
        self.reference = r
        self.estimation_error = eps
        return tau

    def _govern(self, r: float, u_bar: float, tau_r: float, k: tuple[float, ...]) -> tuple[float, float, float]:
        """Saturation-aware reference: move r so that the unsaturated command stays within ±headroom·tau_max.

        ê = F(X; r) is affine in r on each interpolation segment (eq (2)), hence so is the command τ(r) =
        (−K̂c F(X; r) + q1 w)·scale.  With the slope dτ/dr from a second evaluation at r + δ, the reference
        ``r' = r + (clip(τ(r), ±h τ_max) − τ(r)) / (dτ/dr)`` asks exactly for what the headroom can deliver (to first
        order across a segment boundary); r' is clipped to [r_min, r_max].  No authority (dτ/dr ≈ 0): r is kept.
        """
        hl = self.params.headroom * self._tau_lim
        lo, hi = -hl, hl
        if self._rate:  # the torque-rate limit: aim inside ±headroom·tau_rate_max·dt of the applied torque
            hd = self.params.headroom * self._rate_d
            lo = max(lo, self._u_base - hd)
            hi = min(hi, self._u_base + hd)
            if lo > hi:  # the applied torque lies beyond the headroom: aim at the headroom edge it comes from
                lo = hi = hi if self._u_base > 0.0 else lo
        if lo <= tau_r <= hi:
            return r, u_bar, tau_r
        bank = self._bank
        us = self._u_scale
        w_term = self._q1 * self._w
        delta = 1e-3 if r + 1e-3 <= self.params.r_max else -1e-3
        x2 = bank.interpolate(r + delta)
        tau2 = (-dot(k, x2) + w_term) * us
        slope = (tau2 - tau_r) / delta
        if not abs(slope) > 1e-9 * (abs(tau_r) + 1.0):
            return r, u_bar, tau_r
        target = hi if tau_r > hi else lo
        r_new = self._clip_ref(r + (target - tau_r) / slope)
        x_new = bank.interpolate(r_new)
        bank.x_hat = x_new
        u_new = -dot(k, x_new)
        return r_new, u_new, (u_new + w_term) * us

    def _skyhook_step(self, y: float, v_body: float, arm_rate: float) -> float:
        """Mode ``"skyhook"``: τ = −c v_body L_a cos a + the strut's passive damping torque (cancellation)."""
        p = self.params
        v = _check_finite("body_velocity", v_body)
        w = _check_finite("arm_rate", arm_rate)
        tau = -p.skyhook_c * v * p.arm_length * math.cos(y)
        lever = p.strut_lever
        if lever != 0.0:
            ldot = lever * w
            c2 = p.strut_c2_reb if ldot > 0.0 else p.strut_c2_bump
            tau += (p.strut_c1 + c2 * abs(ldot)) * ldot * lever
        return self._open_loop_command(y, tau)

    def _ride_step(self, y: float, acc: float) -> float:
        """Mode ``"ride"``: the band-limited ride path alone (controller/ride.py), clipped to ±tau_max."""
        return self._open_loop_command(y, self._ride.update(y, acc) if self._ride is not None else 0.0)

    def _open_loop_command(self, y: float, tau: float) -> float:
        """The end of a step of the modes that run none of the ALQ computations: clip to ±tau_max, book-keep."""
        lim = self._tau_lim
        self.tau_unsat = tau
        tau = lim if tau > lim else (-lim if tau < -lim else tau)
        self.step_index += 1
        self._y_prev = y
        self._tau_prev = tau
        self.tau_cmd = tau
        return tau

    # -- read-outs (SI)
    @property
    def theta_hat(self) -> np.ndarray:
        """Current estimate ``θ̂ = (b_m … b_0, a_{n−1} … a_0)`` in SI units (copy)."""
        th = self._est.theta
        us = self._u_scale
        return np.array([t / us for t in th[: self._nb]] + list(th[self._nb :]))

    @property
    def lq_gain(self) -> np.ndarray:
        """Current LQ gain ``K̂c`` in SI: ``ū [N m] = −K̂c ê`` (copy)."""
        return np.asarray(self._lq.k_list) * self._u_scale

    @property
    def observer_state(self) -> np.ndarray:
        """Active observer state ê (copy)."""
        return np.asarray(self._bank.x_hat)

    @property
    def observer_bank_states(self) -> np.ndarray:
        """``[X_min, X_mid, X_max]`` as a (3, N) array (copy)."""
        return np.asarray(self._bank.x)

    @property
    def integrator_state(self) -> float:
        """Integral-action state w in SI (``u = ū + q1·w``) [N m s]."""
        return self._w * self._u_scale

    @property
    def gain_updates_accepted(self) -> int:
        """Number of accepted LQ gain updates since reset."""
        return self._lq.accepted

    @property
    def gain_updates_rejected(self) -> int:
        """Number of rejected LQ gain updates since reset (last good gain kept)."""
        return self._lq.rejected

    @property
    def last_gain_update_reason(self) -> str:
        """``"ok"`` or why the last gain update was rejected."""
        return self._lq.last_reason

    @property
    def torque_scale(self) -> float:
        """Internal torque normalisation [N m]."""
        return self._u_scale

    @property
    def supervisor_active(self) -> bool:
        """The fail-soft supervisor has tripped (fading to or held at the fallback); False when it is off."""
        return self._sup is not None and self._sup.active

    @property
    def supervisor_trips(self) -> int:
        """Number of supervisor trips since reset (0 when it is off)."""
        return 0 if self._sup is None else self._sup.trips

    @property
    def supervisor(self) -> Supervisor | None:
        """The supervisor (detectors, weight), or None when it is off."""
        return self._sup

    def model_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Â, B̂, K̂o)`` of the current estimate in normalised units (control-spec §1.5)."""
        return build(self._est.theta, self._n, self._m, self._q1, self._a_star)

    # -- state save / restore
    def get_state(self) -> AlqChannelState:
        """Snapshot of the complete internal state (deep copy, picklable).

        ``set_state`` of this snapshot followed by identical inputs replays bit for bit.
        """
        data = {
            "est": self._est.get_state(),
            "bank": self._bank.get_state(),
            "lq": self._lq.get_state(),
            "lpf": list(self._ref.stages),
            "b_hat": self._b_hat,
            "k_o": self._k_o,
            "w": self._w,
            "y_prev": self._y_prev,
            "r_prev": self._r_prev,
            "tau_prev": self._tau_prev,
            "tau_cmd": self.tau_cmd,
            "tau_unsat": self.tau_unsat,
            "reference": self.reference,
            "estimation_error": self.estimation_error,
            "step_index": self.step_index,
            "aref": None if self._aref is None else (list(self._aref.stages), self._aref.started,
                                                     self._aref.velocity),
            "ride": None if self._ride is None else (list(self._ride.stages), self._ride.started,
                                                     self._ride.velocity, self._ride.torque),
            "u_base": self._u_base,
            "sup": None if self._sup is None else self._sup.get_state(),
        }
        return AlqChannelState(self.params, data)

    def set_state(self, state: AlqChannelState) -> None:
        """Restore a snapshot from :meth:`get_state` (of a channel with equal parameters)."""
        if not isinstance(state, AlqChannelState):
            raise ValueError(f"AlqChannel.set_state needs an AlqChannelState (got {type(state).__name__})")
        if state.params != self.params:
            raise ValueError("AlqChannel.set_state: the state belongs to a channel with different AlqParams")
        d = state.data
        self._est.set_state(d["est"])
        self._bank.set_state(d["bank"])
        self._lq.set_state(d["lq"])
        self._ref.stages = [float(x) for x in d["lpf"]]
        self._b_hat = tuple(d["b_hat"])
        self._k_o = tuple(d["k_o"])
        self._w = float(d["w"])
        self._y_prev = float(d["y_prev"])
        self._r_prev = float(d["r_prev"])
        self._tau_prev = float(d["tau_prev"])
        self.tau_cmd = float(d["tau_cmd"])
        self.tau_unsat = float(d["tau_unsat"])
        self.reference = float(d["reference"])
        self.estimation_error = float(d["estimation_error"])
        self.step_index = int(d["step_index"])
        if self._aref is not None and d.get("aref") is not None:
            stages, started, vel = d["aref"]
            self._aref.stages = [float(x) for x in stages]
            self._aref.started = bool(started)
            self._aref.velocity = float(vel)
        if self._ride is not None and d.get("ride") is not None:
            stages, started, vel, torque = d["ride"]
            self._ride.stages = [float(x) for x in stages]
            self._ride.started = bool(started)
            self._ride.velocity = float(vel)
            self._ride.torque = float(torque)
        self._u_base = float(d.get("u_base", self.params.tau0))
        if self._sup is not None and d.get("sup") is not None:
            self._sup.set_state(d["sup"])
