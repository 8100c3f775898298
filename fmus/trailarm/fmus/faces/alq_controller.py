"""AlqController FMU: one SISO adaptive-LQ channel of the seed paper for one actively torqued trailing arm.

A thin face over ``controller.channel.AlqChannel`` (control-spec §1-§3): online normalised-gradient estimation of
Zp/Rp, certainty-equivalence LQ gain from the Riccati equation, observer, the reference-switching observer bank with
interpolation F (eqs. 2-3), the reference calculator of eq. 4, arm-angle range and torque limits. Inputs are the arm
angle and ONE vertical acceleration (driver seat for a front arm, hull above the middle axle for a middle arm): no
heave sensor. Units and signs follow plant-spec §0/§7.1: rad, N.m, m/s2; tau > 0 increases the arm angle.

Timing (plant-spec §7.1): the master sets the inputs sampled at t_k, calls doStep(t_k, 1 ms); the torque read after
the step is the command to hold over [t_k, t_k+1). With a Gauss-Seidel master (controller before plant) there is no
extra delay; a Jacobi master adds one 1 ms sample.

The controller runtime is numpy-only (no scipy), so the FMU also loads in C hosts (fmi-notes §1.3).
"""

from __future__ import annotations

import math
from typing import Any

from pythonfmu import DefaultExperiment

from ...constants import UNLIMITED
from ...controller.channel import AlqChannel
from ...controller.params import AlqParams
from ..exit_guard import install as install_exit_guard
from ..layer import TrailarmSlave, fmi_limit

TUNING = {
    "r_min": ("rad", "lower arm-angle reference limit (also the r_min observer of eq. 2)"),
    "r_max": ("rad", "upper arm-angle reference limit (also the r_max observer of eq. 2)"),
    "r_init": ("rad", "initial reference r_i of eq. 4 (static arm angle at nominal load)"),
    "k_ref": ("1", "gain k of eq. 4 (reaction of the reference to the filtered acceleration)"),
    "acc_scale": ("m/s2", "tanh scale of eq. 4 (paper: 1.5 m/s2)"),
    "lpf_cutoff": ("Hz", "cut-off of the first-order low-pass on the acceleration (eq. 4)"),
    "hf_cutoff": ("Hz", "cut-off of the extra high-frequency stage on the acceleration (1e30 = off, spec filter)"),
    "tau0": ("N.m", "static torque at the operating point"),
    "lq_weight": ("1", "LQ control weight lambda (normalised torque units)"),
    "q1": ("1/s", "integral action Q1(s) = s + q1"),
    "observer_pole": ("1/s", "observer polynomial (s + observer_pole)^N"),
    "filter_pole": ("1/s", "estimator filter Lambda(s) = (s + filter_pole)^n"),
    "gamma": ("1", "adaptation gain: Gamma = gamma diag(theta0^2); 0 freezes the model"),
    "alpha_n": ("1", "static normalisation weight of the gradient law"),
    "b0_min_frac": ("1", "projection: sign(b0) b0_hat >= b0_min_frac |b0(theta0)|"),
    "box_frac": ("1", "projection box |theta_hat - theta0| <= box_frac |theta0|"),
    "sigma0": ("1/s", "switching-sigma leakage rate towards theta0 (0 = off)"),
    "sigma_m0": ("1", "leakage threshold on the relative parameter deviation"),
    "dead_zone": ("rad", "dead zone on the normalised estimation error (0 = off)"),
    "stability_margin": ("1/s", "reject LQ gains whose closed loop is not this far left of the imaginary axis"),
    "ref_change_tol": ("rad", "observer reset (eq. 3) when the reference moves more than this"),
    "velocity_gain": ("rad.s/m", "anchored reference: gain K_v of the band-limited body velocity"),
    "velocity_cutoff": ("Hz", "anchored reference: high-pass corner of the body-velocity estimate"),
    "headroom": ("1", "anchored reference governor: keep the unsaturated torque within headroom * tau_max"),
    "skyhook_c": ("N.s/m", "mode skyhook: sky-hook damping rate c (tau = -c v_body L_a cos a + cancellation)"),
    "arm_length": ("m", "mode skyhook: trailing arm length L_a (force at the wheel -> arm torque)"),
    "strut_lever": ("m/rad", "mode skyhook: strut lever dl/da at the design angle for the damping cancellation "
                    "(0 = none)"),
    "strut_c1": ("N.s/m", "mode skyhook: strut bleed damping to cancel"),
    "strut_c2_bump": ("N.s2/m2", "mode skyhook: strut orifice damping (compression) to cancel"),
    "strut_c2_reb": ("N.s2/m2", "mode skyhook: strut orifice damping (extension) to cancel"),
}
MODEL = {  # controller model n = 2, m = 0 (the default): a/tau = b0 / (s^2 + a1 s + a0)
    "b0": ("rad/(N.m.s2)", "initial model numerator b0 of b0/(s^2+a1 s+a0), from the plant linearisation "
           "(general model_n: b0 of (b_m s^m+..+b0)/(s^n+..+a0), unit rad/(N.m.s^n))"),
    "a1": ("1/s", "initial model denominator coefficient a1 of b0/(s^2+a1 s+a0) (general model_n: a1 of "
           "s^n+..+a1 s+a0, unit 1/s^(n-1); 0 if model_n = 1)"),
    "a0": ("1/s2", "initial model denominator coefficient a0 of b0/(s^2+a1 s+a0) (general model_n: unit 1/s^n)"),
}
#: issue 18 items 3-4 (controller/supervisor.py): Real parameters, registered after every older variable (their
#: value references stay); ``inf`` defaults are published as UNLIMITED
SUPERVISOR = {
    "tau_rate_max": ("N.m/s", "torque-rate limit known to the law: the command stays within tau_rate_max * 1 ms of "
                     "the applied torque, the anchored governor aims inside it; 1e30 = off"),
    "supervisor_power": ("W", "supervisor trip: mean 4-20 Hz arm-port power tau * arm rate (> 0 = the actuator "
                         "injects energy); 1e30 = detector off"),
    "supervisor_tracking": ("N.m", "supervisor trip: RMS of the 5-50 Hz torque tracking error (command - applied); "
                            "1e30 = detector off"),
    "supervisor_duty": ("1", "supervisor trip: share of samples the torque or rate limit cut the command; 1e30 = "
                        "detector off"),
    "supervisor_window": ("s", "supervisor: averaging time constant of the detectors"),
    "supervisor_release": ("1", "supervisor: re-engage when every detector is below this fraction of its threshold"),
    "supervisor_fade": ("s", "supervisor: fade time between the ALQ command and the fallback (0 = switch)"),
    "supervisor_hold": ("s", "supervisor: minimum time at the fallback after the first trip"),
    "supervisor_backoff": ("1", "supervisor: factor (>= 1) on the hold time for every further trip"),
}
#: issue 18: the band-limited ride path (controller/ride.py): Real parameters (unit, description, declared max),
#: registered after every older variable (their value references stay); min 0
RIDE = {
    "ride_gain": ("N.s/m", "ride path: sky-hook rate c on the channel's own body-velocity estimate s/(s+w_v)^2 of "
                  "acc_vertical (w_v from velocity_cutoff); added to the ALQ command (the servo's read-back excludes "
                  "it), alone in mode ride; 0 with ride_cancel = 0 = no ride path", None),
    "ride_cutoff": ("Hz", "ride path: corner of its 2nd-order torque roll-off and of its arm-rate filter", None),
    "ride_cancel": ("1", "ride path: fraction (0..1) of the strut's passive damping torque (strut_lever, strut_c1, "
                    "strut_c2_bump, strut_c2_reb) added back below ride_cutoff", 1.0),
}
#: issue 18: "verify, then engage" (controller/supervisor.py), registered after the ride path; inf published as
#: UNLIMITED
VERIFY = {
    "supervisor_verify": ("1", "supervisor verify-then-engage: relative tolerance rho of the read-back check "
                          "|tau_applied - previous command| <= rho |its increment| + supervisor_verify_floor; the "
                          "supervisor starts at the ride-path torque and engages the servo once verified; 1e30 = off"),
    "supervisor_verify_floor": ("N.m", "supervisor verify-then-engage: absolute floor of the read-back check"),
    "supervisor_verify_time": ("s", "supervisor verify-then-engage: passing time before the first engagement"),
}
#: the general model (issue 18): (b_m s^m + .. + b_0)/(s^n + a_(n-1) s^(n-1) + .. + a_0), n = model_n <= N_MAX,
#: m = model_m <= n - 1. Units: b_i [rad/(N.m.s^(n-i))], a_j [1/s^(n-j)] (for n = 2 those of MODEL); the entries a
#: model does not use must be 0. Registered after the outputs of the n = 2 interface (its value references stay).
N_MAX = 4
MODEL_EXTRA = {
    "b1": ("1", "initial model numerator coefficient b1 of (b_m s^m+..+b0)/(s^n+..+a0), model_m >= 1 "
           "[rad/(N.m.s^(n-1))]; 0 if unused"),
    "b2": ("1", "initial model numerator coefficient b2, model_m >= 2 [rad/(N.m.s^(n-2))]; 0 if unused"),
    "b3": ("1", "initial model numerator coefficient b3, model_m = 3 [rad/(N.m.s^(n-3))]; 0 if unused"),
    "a2": ("1", "initial model denominator coefficient a2, model_n >= 3 [1/s^(n-2)]; 0 if unused"),
    "a3": ("1", "initial model denominator coefficient a3, model_n = 4 [1/s^(n-3)]; 0 if unused"),
}
#: theta0 / theta_hat entry names, b_0..b_3 and a_0..a_3
B_NAMES = ("b0", "b1", "b2", "b3")
A_NAMES = ("a0", "a1", "a2", "a3")


def theta_names(n: int, m: int) -> tuple[str, ...]:
    """FMU names of the entries of theta = (b_m .. b_0, a_(n-1) .. a_0) for model orders n, m (AlqParams order)."""
    return tuple(B_NAMES[i] for i in range(m, -1, -1)) + tuple(A_NAMES[j] for j in range(n - 1, -1, -1))
MODES = ("alq", "ordinary_alq", "passive", "skyhook", "ride")
GAIN_UPDATES = ("are", "newton")


def model_theta0(values: dict[str, Any], n: int, m: int) -> tuple[float, ...]:
    """AlqParams.theta0 from the FMU's theta0_b0..b3, theta0_a0..a3 values (missing names = 0) for orders n, m.

    Raises ValueError naming the parameter when an entry the model does not use is non-zero (a theta0 filled for
    another model order) or the orders are out of range."""
    if not 1 <= n <= N_MAX:
        raise ValueError(f"model_n = {n} is outside its declared range [1, {N_MAX}]")
    if not 0 <= m <= n - 1:
        raise ValueError(f"model_m = {m} must satisfy 0 <= model_m <= model_n - 1 = {n - 1}")
    used = theta_names(n, m)
    for name in B_NAMES + A_NAMES:
        v = float(values.get(name, 0.0))
        if name not in used and v != 0.0:
            raise ValueError(f"theta0_{name} = {v!r} is not used by the model (model_n = {n}, model_m = {m} uses "
                             f"{', '.join('theta0_' + u for u in used)}); set it to 0 or raise model_n / model_m")
    return tuple(float(values.get(name, 0.0)) for name in used)


class AlqController(TrailarmSlave):
    """Adaptive LQ trailing-arm channel with reference switching (Jung & Lee), SISO: arm angle -> torque."""

    description = ("Adaptive LQ trailing-arm controller channel (Jung & Lee): gradient estimator, LQ from the Riccati "
                   "equation, reference-switching observer bank, eq. 4 reference, torque and range limits")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)
    #: array-valued read-outs (numpy copies in the channel): computed only when an importer reads them
    lazy_outputs = frozenset(("theta_hat_b0", "theta_hat_a1", "theta_hat_a0", "lq_gain_1", "lq_gain_2", "lq_gain_3",
                              "theta_hat_b1", "theta_hat_b2", "theta_hat_b3", "theta_hat_a2", "theta_hat_a3",
                              "lq_gain_4", "lq_gain_5"))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        install_exit_guard(kwargs.get("resources"), "AlqController")  # pythonfmu 0.7.0 exit-path fix (exit_guard.py)
        defaults = AlqParams()
        self.add_string("mode", "alq (amended, reference switching) | ordinary_alq (single observer, paper Fig. 5) | "
                        "passive (zero torque) | skyhook (ideal body-velocity skyhook with strut-damping "
                        "cancellation; baseline) | ride (the band-limited ride path alone: sky-hook on the "
                        "channel's own body-velocity estimate, ride_gain / ride_cutoff / ride_cancel)",
                        start=defaults.mode)
        self.add_string("reference_form", "eq4 (the paper's eq. 4) | anchored (anchored to the arm angle at low "
                        "frequency, band-limited velocity increment, saturation-aware governor; controller/README)",
                        start=defaults.reference_form)
        self.add_string("gain_update", "LQ gain update: are (Riccati solve every gain_update_steps) | newton (one "
                        "warm-started Kleinman step)", start=defaults.gain_update)
        self.add_parameter_table(defaults, TUNING)
        theta0 = defaults.theta0_resolved
        for (name, (unit, text)), value in zip(MODEL.items(), theta0, strict=True):
            self.add_real(f"theta0_{name}", "parameter", unit, text, start=value)
        self.add_real("anchor_cutoff", "parameter", "Hz", f"anchored reference: low-pass corner of the torque-free "
                      f"arm-angle anchor; {UNLIMITED:g} = unfiltered", start=defaults.anchor_cutoff,
                      min=0.0)
        self.add_real("torque_scale", "parameter", "N.m", "torque normalisation; 0 = static torque per rad of theta0",
                      start=0.0, min=0.0)
        self.add_real("tau_max", "parameter", "N.m",
                      f"torque limit +-tau_max; {UNLIMITED:g} = ideal actuator", start=UNLIMITED, min=0.0)
        self.add_integer("gain_update_steps", "parameter", "LQ gain update period in 1 ms samples",
                         start=defaults.gain_update_steps, min=1, max=2 ** 31 - 1)
        self.add_boolean("foh", "parameter", "first-order hold of the arm angle in the estimator filters",
                         start=defaults.foh)
        self.add_boolean("use_measured_torque", "parameter", "true: input tau_applied is the measured applied torque "
                         "(anti-windup, estimation); false: use the controller's own saturated command", start=False)

        self.add_real("arm_angle", "input", "rad", "measured arm angle a (absolute, + = rebound)",
                      start=defaults.r_init)
        self.add_real("acc_vertical", "input", "m/s2", "measured vertical acceleration, kinematic, up positive "
                      "(driver seat for a front arm, hull above the middle axle for a middle arm)")
        self.add_real("tau_applied", "input", "N.m", "measured applied torque (used if use_measured_torque)")
        self.add_real("body_velocity", "input", "m/s", "mode skyhook: hull vertical velocity above the wheel (ideal "
                      "sensor)")
        self.add_real("arm_rate", "input", "rad/s", "mode skyhook: arm angular rate (strut-damping cancellation)")

        self.add_real("tau_cmd", "output", "N.m", "torque command to hold over the next step, + increases the arm "
                      "angle", depends_on=[])
        self.add_real("reference", "output", "rad", "arm-angle reference r of eq. 4", depends_on=[])
        for name in MODEL:
            self.add_real(f"theta_hat_{name}", "output", MODEL[name][0], f"estimated model coefficient {name}",
                          depends_on=[])
        for i in range(3):
            self.add_real(f"lq_gain_{i + 1}", "output", "1", f"LQ gain Kc[{i}] (normalised torque per observer state)",
                          depends_on=[])
        self.add_real("estimation_error", "output", "rad", "normalised estimation error epsilon of the gradient law",
                      depends_on=[])
        # issue 18: the general design model (after the n = 2 interface, whose value references are unchanged)
        self.add_integer("model_n", "parameter", f"controller model order n = deg Rp (1..{N_MAX}; 2: "
                         "b0/(s^2+a1 s+a0), 4: the hop-mode model, controller/README); error system N = n + 1",
                         start=defaults.n, min=1, max=N_MAX)
        self.add_integer("model_m", "parameter", "controller model numerator degree m = deg Zp (0..model_n-1)",
                         start=defaults.m, min=0, max=N_MAX - 1)
        for name, (unit, text) in MODEL_EXTRA.items():
            self.add_real(f"theta0_{name}", "parameter", unit, text, start=0.0)
        for name in MODEL_EXTRA:
            self.add_real(f"theta_hat_{name}", "output", "1", f"estimated model coefficient {name} (0 if the model "
                          "does not use it)", depends_on=[])
        for i in range(3, N_MAX + 1):
            self.add_real(f"lq_gain_{i + 1}", "output", "1", f"LQ gain Kc[{i}] (normalised torque per observer state; "
                          f"0 if N = model_n + 1 <= {i})", depends_on=[])
        # issue 18 items 3-4: rate-aware command and the fail-soft supervisor (controller/supervisor.py)
        for name, (unit, text) in SUPERVISOR.items():
            value = float(getattr(defaults, name))
            self.add_real(name, "parameter", unit, text, start=UNLIMITED if math.isinf(value) else value)
        self.add_boolean("supervisor", "parameter", "fail-soft supervisor on: fades to the fallback when a detector "
                         "trips (controller/README, issue 18)", start=defaults.supervisor)
        self.add_boolean("supervisor_dissipative", "parameter", "supervisor fallback: keep the torque that opposes "
                         "the arm rate (false: zero torque)", start=defaults.supervisor_dissipative)
        self.add_real("supervisor_active", "output", "1", "1 while the supervisor has tripped (fading to or held at "
                      "the fallback), else 0", depends_on=[])
        self.add_real("supervisor_trips", "output", "1", "number of supervisor trips since initialization",
                      depends_on=[])
        # issue 18: the band-limited ride path (controller/ride.py), after every older variable
        for name, (unit, text, hi) in RIDE.items():
            self.add_real(name, "parameter", unit, text, start=float(getattr(defaults, name)), min=0.0, max=hi)
        for name, (unit, text) in VERIFY.items():
            value = float(getattr(defaults, name))
            self.add_real(name, "parameter", unit, text, start=UNLIMITED if math.isinf(value) else value)
        self.channel = None

    def _params(self) -> AlqParams:
        values: dict[str, Any] = self.read_parameter_table(TUNING)
        n, m = int(self.model_n), int(self.model_m)
        theta0 = model_theta0({name: getattr(self, f"theta0_{name}") for name in B_NAMES + A_NAMES}, n, m)
        tau_max = fmi_limit(self.tau_max)
        values["anchor_cutoff"] = fmi_limit(self.anchor_cutoff)
        for name in (*SUPERVISOR, *VERIFY):
            values[name] = fmi_limit(getattr(self, name))
        for name in RIDE:
            values[name] = float(getattr(self, name))
        return AlqParams(mode=str(self.mode), gain_update=str(self.gain_update), theta0=theta0, tau_max=tau_max,
                         reference_form=str(self.reference_form), n=n, m=m,
                         gain_update_steps=int(self.gain_update_steps), foh=bool(self.foh),
                         torque_scale=float(self.torque_scale) or None, supervisor=bool(self.supervisor),
                         supervisor_dissipative=bool(self.supervisor_dissipative), **values)

    def build_model(self) -> None:
        self.channel = AlqChannel(self._params())
        self.channel.reset(float(self.arm_angle))
        self._publish()

    def _publish(self) -> None:
        ch = self.channel
        d = self.__dict__
        d["tau_cmd"] = float(ch.tau_cmd)
        d["reference"] = float(ch.reference)
        d["estimation_error"] = float(ch.estimation_error)
        d["supervisor_active"] = 1.0 if ch.supervisor_active else 0.0
        d["supervisor_trips"] = float(ch.supervisor_trips)
        self.mark_stale()

    def refresh_outputs(self) -> None:
        ch = self.channel
        p = ch.params
        th = dict(zip(theta_names(p.n, p.m), (float(x) for x in ch.theta_hat), strict=True))
        for name in B_NAMES + A_NAMES:
            setattr(self, f"theta_hat_{name}", th.get(name, 0.0))
        k = [float(x) for x in ch.lq_gain]
        for i in range(N_MAX + 1):
            setattr(self, f"lq_gain_{i + 1}", k[i] if i < len(k) else 0.0)

    def advance(self, t: float, h: float) -> None:
        d = self.__dict__
        measured = float(d["tau_applied"]) if d["use_measured_torque"] else math.nan
        self.channel.step(float(d["arm_angle"]), float(d["acc_vertical"]), measured,
                          body_velocity=float(d["body_velocity"]), arm_rate=float(d["arm_rate"]))
        self._publish()

    def model_state(self):
        return self.channel.get_state()

    def set_model_state(self, state) -> None:
        self.channel.set_state(state)
        self._publish()
