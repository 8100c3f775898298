"""Parameters of one ALQ trailing-arm channel (control-spec §1, §2, §3; defaults and reasons in controller/README.md).

All values SI. Torques inside the controller are normalised by ``torque_scale`` (control-spec §1.7 "Scaling");
``lq_weight`` is the LQ weight λ in those normalised units, i.e. the cost is ``∫ e1² + λ (ū/torque_scale)² dt`` with e1
in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..validate import finite, nonnegative, positive, positive_or_inf
from .supervisor import check_supervisor_params

__all__ = ["AlqParams", "DEFAULT_THETA0", "MODES", "GAIN_UPDATES", "REFERENCE_FORMS"]

MODES = ("alq", "ordinary_alq", "passive", "skyhook", "ride")
REFERENCE_FORMS = ("eq4", "anchored")
GAIN_UPDATES = ("are", "newton")

# Initial model of the default quarter car (plant-spec §2.5/§4.2 front corner at a0 = 0.45 rad, tau0 = 0):
# controller.design.theta0_from_quarter_car() with the default reduction "eqerr" (white-torque equation-error fit, Λ_id
# = (s + 60)², 0–50 Hz, describing-function strut damping at 0.15 m/s; see controller/design.py and README).
# tests/test_controller_design.py recomputes it from the plant's transfer_function, so this literal cannot drift
# from the plant. Order: (b0 [rad/(N m s²)], a1 [1/s], a0 [1/s²]) of b0/(s² + a1 s + a0): 1.77 Hz, ζ = 0.32.
DEFAULT_THETA0: tuple[float, ...] = (0.0029226441165525517, 7.182116235129779, 123.73765395545448)


@dataclass(frozen=True)
class AlqParams:
    """Parameters of :class:`controller.channel.AlqChannel` (validated at construction, ``ValueError`` names the field).

    Attributes
    ----------
    dt : float
        Sample time [s] (control-spec §1.7: 1 kHz).
    mode : str
        ``"alq"`` (amended ALQ with the reference-switching observer bank, eqs (2)–(3), control-spec §2),
        ``"ordinary_alq"`` (single observer, no switching fix, [JL] Fig. 5) or ``"passive"`` (zero torque; all other
        computations unchanged).
    r_min, r_max, r_init : float
        Arm-angle reference range and the initial reference r_i [rad] (eq (4), control-spec §3). Also the observer grid
        of eq (2).
    k_ref : float
        Gain k of eq (4) (≥ 0).
    acc_scale : float
        tanh scale a_s of eq (4) [m/s²] ([JL]: 1.5).
    lpf_cutoff : float
        Cut-off of the first-order acceleration low-pass [Hz] (control-spec §3 step 1).
    hf_cutoff : float
        Corner of an extra first-order guard section on the acceleration [Hz] (``inf`` disables; see
        controller/reference.py).
    tau_max : float
        Torque limit [N m] (``inf`` = ideal actuator). Commands are clipped to ±tau_max (control-spec §1.6).
    theta0 : tuple of float or None
        Initial model ``(b_m … b_0, a_{n−1} … a_0)`` in SI units (rad, N m, s); default n = 2, m = 0: ``(b0, a1, a0)``
        of ``b0/(s² + a1 s + a0)``. ``None`` selects :data:`DEFAULT_THETA0` (computed from the default quarter car, see
        README).
    tau0 : float
        Static torque at the operating point [N m]; the plant is assumed at rest with this torque at ``reset``
        (control-spec §2.3).
    n, m : int
        Controller model orders: deg R̂p = n ≥ 1, deg Ẑp = m, 0 ≤ m ≤ n − 1 (control-spec §1.1, default 2 and 0).
    lq_weight : float
        LQ weight λ > 0 in normalised torque units (control-spec §1.3).
    q1 : float
        ``Q1(s) = s + q1`` [1/s] (integral-action zero, control-spec §1.2).
    observer_pole : float
        ``A_o*(s) = (s + observer_pole)^N`` [rad/s] (control-spec §1.3).
    filter_pole : float
        ``Λ(s) = (s + filter_pole)^n`` [rad/s] (control-spec §1.4).
    gamma : float
        Adaptation gain γ ≥ 0 in ``Γ = γ·diag(θ0²)`` (control-spec §1.7); 0 freezes θ̂.
    alpha_n : float
        Static normalisation weight α_n in ``m² = 1 + α_n φᵀφ + dt φᵀΓφ`` (control-spec §1.7).
    b0_min_frac : float
        Projection lower bound ``sgn(b0)·b̂0 ≥ b0_min_frac·|b0(θ0)|`` (control-spec §1.4), in (0, 1].
    box_frac : float
        Box bounds ``|θ̂_i − θ0_i| ≤ box_frac·|θ0_i|`` (control-spec §1.4) (≥ 0).
    sigma0 : float
        Switching-σ leakage rate σ0 [1/s] towards θ0 (control-spec §1.8), 0 disables.
    sigma_m0 : float
        Leakage threshold M0 on ``max_i |θ̂_i − θ0_i|/|θ0_i|`` (> 0).
    dead_zone : float
        Dead-zone width g0 on the normalised estimation error ``ε m`` [rad] (control-spec §1.8), 0 disables.
    gain_update_steps : int
        Gain update period in samples (control-spec §1.7 step 6).
    gain_update : str
        ``"are"`` (full CARE solve per update) or ``"newton"`` (one warm-started Kleinman step per update).
    gain_bound : float
        Reject LQ gains with ``‖K̂c‖₂`` above this (normalised units; ``inf`` disables).
    stability_margin : float
        Reject LQ gains with ``max Re eig(Â − B̂K̂c) ≥ −stability_margin`` [1/s].
    foh : bool
        Drive the 1/Λ filter of y with a first-order hold (True) or a zero-order hold (False, biased; control-spec
        §1.7).
    torque_scale : float or None
        Torque normalisation [N m]; ``None`` = static torque per radian of θ0 (``a0/b0``).
    ref_change_tol : float
        δ_r of control-spec §1.7 step 7: the observer reset (eq (3)) fires when ``|r_k − r_{k−1}| > ref_change_tol``
        [rad].
    reference_form : str
        ``"eq4"`` (the paper's eq (4), default) or ``"anchored"`` (:class:`controller.reference.AnchoredReference`:
        anchored to the low-passed arm angle, band-limited velocity increment, saturation-aware governor).
    velocity_gain : float
        K_v of the anchored reference [rad/(m/s)].
    velocity_cutoff : float
        High-pass corner of the anchored reference's body-velocity estimate [Hz] (offset rejection).
    anchor_cutoff : float
        Low-pass corner of the anchored reference's anchor (the measured arm angle) [Hz]; ``inf`` = unfiltered.
    headroom : float
        Reference governor (anchored form, finite tau_max): the reference increment is cut so that the unsaturated
        command stays within ``headroom · tau_max``, in (0, 1].
    skyhook_c : float
        Mode ``"skyhook"``: sky-hook damping rate c [N s/m]; ``τ = −c v_body L_a cos a + cancellation``.
    arm_length : float
        L_a [m] (skyhook force -> arm torque).
    strut_lever, strut_c1, strut_c2_bump, strut_c2_reb : float
        Strut-damping cancellation of the skyhook mode: lever ``dl/da`` [m/rad] at the design angle and the strut's
        bleed [N s/m] and orifice [N s²/m²] coefficients; the passive damping torque ``(c1 + c2|l̇|) l̇ · l'`` with
        ``l̇ = l' ȧ`` is added back (0 = no cancellation).
    ride_gain : float
        Band-limited ride path (:class:`controller.ride.RidePath`, issue 18): sky-hook rate c [N s/m] on the channel's
        own body-velocity estimate (the anchored form's ``s/(s + w_v)^2`` of the acceleration, ``velocity_cutoff``).
        0 (default) with ``ride_cancel = 0``: no ride path (bit for bit the channel without it). In the ALQ modes the
        ride torque is added to the servo's command (the servo's read-back excludes it); ``mode = "ride"``: the ride
        path alone (no servo).
    ride_cutoff : float
        Corner of the ride path's 2nd-order roll-off (two first-order sections) and of its arm-rate filter [Hz].
    ride_cancel : float
        Fraction in [0, 1] of the strut's passive damping torque (``strut_lever``, ``strut_c1``, ``strut_c2_*``) that
        the ride path adds back, through the same roll-off (cancellation below the ride band only).
    tau_rate_max : float
        Torque-rate limit known to the law [N m/s] (``inf`` = off, issue 18 item 3): the command stays within
        ``±tau_rate_max·dt`` of the torque applied over the last interval (the measured one, else the last command),
        and the reference governor (anchored form) aims inside that window.
    supervisor : bool
        Fail-soft supervisor on (``controller.supervisor``, issue 18 item 4; default off).
    supervisor_power, supervisor_tracking, supervisor_duty : float
        Trip thresholds: mean 4–20 Hz arm-port power τ·ȧ [W], RMS 5–50 Hz torque tracking error (command − applied)
        [N m], saturation/rate-limit duty [1]; ``inf`` disables a detector.
    supervisor_window : float
        Averaging time constant of the detectors [s].
    supervisor_release : float
        Re-engagement when every detector is below this fraction of its threshold, in (0, 1).
    supervisor_fade : float
        Fade time between the ALQ command and the fallback [s] (0 = switch).
    supervisor_hold : float
        Minimum time at the fallback after the first trip [s].
    supervisor_backoff : float
        Factor (>= 1) on the hold time for every further trip.
    supervisor_dissipative : bool
        Fallback keeps the torque that opposes the arm rate (τ·ȧ < 0) instead of zero torque.
    supervisor_verify : float
        "Verify, then engage" (``inf`` = off, the default): relative tolerance ρ of the read-back check
        ``|u_{k−1} − c_{k−1}| ≤ ρ |c_{k−1} − c_{k−2}| + supervisor_verify_floor``. The supervisor starts tripped on
        the ride-path torque (the fallback), engages the servo after ``supervisor_verify_time`` of passing samples and
        drops back on the first failing one (controller/supervisor.py).
    supervisor_verify_floor : float
        Absolute floor of the read-back check [N m] (>= 0).
    supervisor_verify_time : float
        Passing samples needed for the first engagement [s] (>= 0).
    """

    dt: float = 1e-3
    mode: str = "alq"
    r_min: float = 0.25
    r_max: float = 0.70
    r_init: float = 0.45
    k_ref: float = 1.0
    acc_scale: float = 1.5
    lpf_cutoff: float = 2.0
    hf_cutoff: float = 20.0
    tau_max: float = math.inf
    theta0: tuple[float, ...] | None = None
    tau0: float = 0.0
    n: int = 2
    m: int = 0
    lq_weight: float = 1e-4
    q1: float = 5.0
    observer_pole: float = 30.0
    filter_pole: float = 60.0
    gamma: float = 1e3
    alpha_n: float = 1.0
    b0_min_frac: float = 0.2
    box_frac: float = 0.9
    sigma0: float = 0.0
    sigma_m0: float = 0.5
    dead_zone: float = 0.0
    gain_update_steps: int = 10
    gain_update: str = "are"
    gain_bound: float = math.inf
    stability_margin: float = 1e-6
    foh: bool = True
    torque_scale: float | None = None
    ref_change_tol: float = 0.0
    reference_form: str = "eq4"
    velocity_gain: float = 1.0
    velocity_cutoff: float = 0.1
    anchor_cutoff: float = 0.1
    headroom: float = 0.9
    skyhook_c: float = 0.0
    arm_length: float = 0.5
    strut_lever: float = 0.0
    strut_c1: float = 0.0
    strut_c2_bump: float = 0.0
    strut_c2_reb: float = 0.0
    ride_gain: float = 0.0
    ride_cutoff: float = 2.0
    ride_cancel: float = 0.0

    @property
    def ride_active(self) -> bool:
        """The ride path runs (``mode = "ride"``, or a non-zero ``ride_gain`` / ``ride_cancel``)."""
        return self.mode == "ride" or self.ride_gain != 0.0 or self.ride_cancel != 0.0
    # issue 18 items 3-4: constraint handling and the fail-soft supervisor (controller/supervisor.py)
    tau_rate_max: float = math.inf
    supervisor: bool = False
    supervisor_power: float = math.inf
    supervisor_tracking: float = 1.5e3
    supervisor_duty: float = math.inf
    supervisor_window: float = 0.05
    supervisor_release: float = 0.25
    supervisor_fade: float = 0.05
    supervisor_hold: float = 2.0
    supervisor_backoff: float = 2.0
    supervisor_dissipative: bool = False
    supervisor_verify: float = math.inf
    supervisor_verify_floor: float = 0.0
    supervisor_verify_time: float = 0.01

    def __post_init__(self) -> None:
        if self.reference_form not in REFERENCE_FORMS:
            raise ParameterError(f"AlqParams.reference_form must be one of {REFERENCE_FORMS} "
                                 f"(got {self.reference_form!r})")
        nonnegative("AlqParams", "velocity_gain", self.velocity_gain)
        positive("AlqParams", "velocity_cutoff", self.velocity_cutoff, "Hz")
        positive_or_inf("AlqParams", "anchor_cutoff", self.anchor_cutoff, "Hz", "use inf for the unfiltered arm angle")
        positive("AlqParams", "headroom", self.headroom)
        if self.headroom > 1.0:
            raise ParameterError(f"AlqParams.headroom must be in (0, 1] (got {self.headroom})")
        for name in ("skyhook_c", "strut_c1", "strut_c2_bump", "strut_c2_reb"):
            nonnegative("AlqParams", name, getattr(self, name))
        positive("AlqParams", "arm_length", self.arm_length, "m")
        finite("AlqParams", "strut_lever", self.strut_lever)
        nonnegative("AlqParams", "ride_gain", self.ride_gain)
        positive("AlqParams", "ride_cutoff", self.ride_cutoff, "Hz")
        nonnegative("AlqParams", "ride_cancel", self.ride_cancel)
        if self.ride_cancel > 1.0:
            raise ParameterError(f"AlqParams.ride_cancel must be in [0, 1] (a fraction of the strut's passive damping; "
                                 f"got {self.ride_cancel})")
        if self.mode not in MODES:
            raise ParameterError(f"AlqParams.mode must be one of {MODES} (got {self.mode!r})")
        if self.gain_update not in GAIN_UPDATES:
            raise ParameterError(f"AlqParams.gain_update must be one of {GAIN_UPDATES} (got {self.gain_update!r})")
        for name in ("n", "m", "gain_update_steps"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool):
                raise ParameterError(f"AlqParams.{name} must be an int (got {v!r})")
        if self.n < 1:
            raise ParameterError(f"AlqParams.n must be >= 1 (got {self.n})")
        if not 0 <= self.m <= self.n - 1:
            raise ParameterError(f"AlqParams.m must satisfy 0 <= m <= n-1 = {self.n - 1} (got {self.m})")
        if self.gain_update_steps < 1:
            raise ParameterError(f"AlqParams.gain_update_steps must be >= 1 (got {self.gain_update_steps})")
        if not isinstance(self.foh, bool):
            raise ParameterError(f"AlqParams.foh must be a bool (got {self.foh!r})")
        positive("AlqParams", "dt", self.dt, "s")
        for name in ("r_min", "r_max", "r_init", "tau0"):
            finite("AlqParams", name, getattr(self, name))
        if self.r_min >= self.r_max:
            raise ParameterError(f"AlqParams.r_min must be < r_max (got r_min={self.r_min}, r_max={self.r_max})")
        if not self.r_min <= self.r_init <= self.r_max:
            raise ParameterError(
                f"AlqParams.r_init must lie in [r_min, r_max] = [{self.r_min}, {self.r_max}] rad (got {self.r_init})"
            )
        nonnegative("AlqParams", "k_ref", self.k_ref)
        positive("AlqParams", "acc_scale", self.acc_scale, "m/s^2")
        positive("AlqParams", "lpf_cutoff", self.lpf_cutoff, "Hz")
        positive_or_inf("AlqParams", "hf_cutoff", self.hf_cutoff, "Hz", "use inf to disable")
        positive_or_inf("AlqParams", "tau_max", self.tau_max, "N m", "use inf for no limit")
        for name in ("lq_weight", "q1", "observer_pole", "filter_pole", "alpha_n", "sigma_m0"):
            positive("AlqParams", name, getattr(self, name))
        for name in ("gamma", "box_frac", "sigma0", "dead_zone", "stability_margin", "ref_change_tol"):
            nonnegative("AlqParams", name, getattr(self, name))
        positive("AlqParams", "b0_min_frac", self.b0_min_frac)
        if self.b0_min_frac > 1.0:
            raise ParameterError(f"AlqParams.b0_min_frac must be <= 1 (got {self.b0_min_frac})")
        positive_or_inf("AlqParams", "gain_bound", self.gain_bound, "", "use inf for no bound")
        theta0 = self.theta0_resolved
        n_theta = self.m + 1 + self.n
        if len(theta0) != n_theta:
            raise ParameterError(
                f"AlqParams.theta0 must have m+1+n = {n_theta} entries (b_m..b_0, a_(n-1)..a_0) (got {len(theta0)})"
            )
        for i, v in enumerate(theta0):
            finite("AlqParams", f"theta0[{i}]", v)
        if theta0[self.m] == 0.0:
            raise ParameterError(
                "AlqParams.theta0: b0 (entry m) must be non-zero (static gain torque -> angle, control-spec §1.1)"
            )
        if self.reference_form == "anchored" and theta0[-1] == 0.0:
            raise ParameterError(
                "AlqParams.theta0: a0 (last entry) must be non-zero with reference_form = 'anchored' (its anchor "
                "removes the static deflection b0/a0 per N m of torque); give a model with a0 != 0 or use 'eq4'"
            )
        if self.torque_scale is not None:
            positive("AlqParams", "torque_scale", self.torque_scale, "N m")
        if self.resolved_torque_scale <= 0.0 or not math.isfinite(self.resolved_torque_scale):
            raise ParameterError(
                "AlqParams.torque_scale could not be derived as |a0/b0| from theta0 (a0 = 0?); "
                "give torque_scale explicitly"
            )
        check_supervisor_params(self)  # issue 18: tau_rate_max and the supervisor fields

    @property
    def theta0_resolved(self) -> tuple[float, ...]:
        """``theta0`` or :data:`DEFAULT_THETA0` when ``theta0`` is None."""
        raw = DEFAULT_THETA0 if self.theta0 is None else self.theta0
        try:
            return tuple(float(x) for x in raw)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"AlqParams.theta0 must be a sequence of numbers (got {raw!r})") from exc

    @property
    def resolved_torque_scale(self) -> float:
        """``torque_scale`` or ``|a0/b0|`` of θ0 [N m] (static torque per radian)."""
        if self.torque_scale is not None:
            return float(self.torque_scale)
        th = self.theta0_resolved
        b0 = th[self.m]
        a0 = th[-1]
        return abs(a0 / b0) if b0 != 0.0 else math.nan

    @property
    def r_mid(self) -> float:
        """``(r_min + r_max)/2`` [rad] (control-spec §2.2)."""
        return 0.5 * (self.r_min + self.r_max)
