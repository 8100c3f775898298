"""Reference-trajectory calculator, [JL] eq (4) (control-spec §3, §8 ``RefCalc``).

    ÿ_f,k = ÿ_f,k−1 + α (ÿ_k − ÿ_f,k−1),        α = 1 − exp(−2π f_c dt)          (first-order low-pass, step 1)
    r_Δ   = tanh(−ÿ_f / a_s) · min(r_max − r_i, r_i − r_min)                       (bounded increment, step 2)
    r     = clip(r_i + k·r_Δ, r_min, r_max)                                        (step 3, recommended form)

The clip reproduces every defined case of eq (4) and closes its gaps (control-spec §3 "Observations"). Sign convention
(plant-spec §0): the arm angle increases when the wheel moves down relative to the hull, so an upward hull acceleration
lowers the reference (skyhook-like).

High-frequency guard [A]: the measured body acceleration responds *instantly* to the actuator torque (the torque's
reaction on the hull), and in the amended ALQ the reference reaches ū through the static term ``K̂c v r`` of ``ê = F(X;
r)``. With the one-sample hold this closes a loop whose gain at the Nyquist frequency is ``(∂ÿ/∂τ)·(k·span/a_s)·(K̂c
v)·|H_LPF(z = −1)|``. With the 2 Hz first-order section alone (``|H(−1)| ≈ α/2 ≈ 0.006``) it exceeds 1 on the default
quarter car for LQ weights λ ≲ 5e-4 (observed as a 500 Hz limit cycle). An optional second first-order section at
``hf_cutoff`` (default 20 Hz, phase lag ≈ 3° at 1 Hz) divides that loop gain by ≈ 16.
"""

from __future__ import annotations

import math

__all__ = ["ReferenceCalculator"]


class ReferenceCalculator:
    """Eq (4) reference calculator with its low-pass state.

    Parameters
    ----------
    r_init, r_min, r_max : float
        Initial reference r_i and the range [rad].
    k_ref : float
        Gain k (k1 or k2 of eq (4)).
    acc_scale : float
        tanh scale a_s [m/s²] ([JL]: 1.5).
    lpf_cutoff : float
        Low-pass corner f_c [Hz].
    dt : float
        Sample time [s].
    hf_cutoff : float
        Corner of the additional high-frequency guard section [Hz]; ``inf`` disables it (control-spec §3 as written).

    Attributes
    ----------
    acc_filtered : float
        Low-pass output ÿ_f [m/s²].
    """

    def __init__(
        self,
        r_init: float,
        r_min: float,
        r_max: float,
        k_ref: float,
        acc_scale: float,
        lpf_cutoff: float,
        dt: float,
        hf_cutoff: float = math.inf,
    ) -> None:
        self.r_init = float(r_init)
        self.r_min = float(r_min)
        self.r_max = float(r_max)
        self.k_ref = float(k_ref)
        self.acc_scale = float(acc_scale)
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * lpf_cutoff * dt)
        self.span = min(self.r_max - self.r_init, self.r_init - self.r_min)
        self.alpha_hf = 1.0 - math.exp(-2.0 * math.pi * hf_cutoff * dt) if math.isfinite(hf_cutoff) else 1.0
        self.stages = [0.0, 0.0]  # [guard section, main section]

    @property
    def acc_filtered(self) -> float:
        """Low-pass output ÿ_f [m/s²]."""
        return self.stages[1]

    def reset(self, acc_filtered: float = 0.0) -> None:
        """Set the low-pass sections to ``acc_filtered`` (default 0: vehicle at rest)."""
        self.stages = [float(acc_filtered), float(acc_filtered)]

    def update(self, acc: float) -> float:
        """Low-pass the measured vertical acceleration ``acc`` [m/s²] and return the reference r [rad]."""
        st = self.stages
        g = st[0] + self.alpha_hf * (acc - st[0])
        x = st[1] + self.alpha * (g - st[1])
        st[0] = g
        st[1] = x
        r = self.r_init + self.k_ref * math.tanh(-x / self.acc_scale) * self.span
        return self.r_min if r < self.r_min else (self.r_max if r > self.r_max else r)


class AnchoredReference:
    """Reference anchored to the torque-free arm angle, with a band-limited skyhook increment (issue 10).

    The anchor is the *torque-free* arm angle ``y − u·b0/a0`` (the measured angle minus the static deflection that the
    applied torque u causes through θ0's static compliance b0/a0), itself (``anchor_cutoff = inf``) or low-passed at
    ``anchor_cutoff``.  Anchoring to the plain arm angle would be neutrally stable under the servo's integral action
    (any angle the servo holds becomes the anchor, with the torque that holds it); anchoring to the torque-free angle
    makes the static torque zero and the static height the passive one.  The increment is a skyhook-like demand from
    an inertial body-velocity estimate that has zero DC gain::

        a_bar = LP_fa(y − u b0/a0)                             anchor: the law asks for no static torque
        v_hat = s / (s + w_v)^2 * LP_hf(acc)                    band-limited velocity, w_v = 2 pi velocity_cutoff
        r     = clip(a_bar - span tanh(K_v v_hat / span), r_min, r_max)

    With ``a_bar = y`` the arm-angle error the ALQ regulates is ``y - r = span tanh(K_v v_hat / span)``: outside the
    velocity band (at DC and above the ``hf_cutoff`` guard) the servo asks for nothing and the passive suspension
    works; in the body-mode band it asks for a skyhook-like arm motion.  ``v_hat`` is the body velocity for
    ``w_v << w << w_hf``; a constant accelerometer offset b gives ``v_hat -> 0`` (peak ``b/(e w_v)`` after a step
    of b).  The filters start at rest on the first sample (the first reading is taken as the offset).  Exact ZOH
    discretisation of every first-order stage.  The channel limits the increment to the torque headroom
    (``AlqChannel._govern``).

    Parameters
    ----------
    r_min, r_max, r_init : float
        Reference range and the nominal angle [rad] (span = min(r_max - r_init, r_init - r_min)).
    velocity_gain : float
        K_v [rad/(m/s)].
    velocity_cutoff : float
        High-pass corner f_v of the velocity estimate [Hz].
    anchor_cutoff : float
        Low-pass corner of the anchor [Hz]; ``inf`` = the measured arm angle itself.
    dt : float
        Sample time [s].
    hf_cutoff : float
        Low-pass on the acceleration [Hz] (``inf`` = off), as the guard of eq (4).
    """

    def __init__(self, r_min: float, r_max: float, r_init: float, velocity_gain: float, velocity_cutoff: float,
                 anchor_cutoff: float, dt: float, hf_cutoff: float = math.inf) -> None:
        self.r_min = float(r_min)
        self.r_max = float(r_max)
        self.span = min(self.r_max - r_init, r_init - self.r_min)
        self.k_v = float(velocity_gain)
        w = 2.0 * math.pi * velocity_cutoff
        self.w = w
        self.e = math.exp(-w * dt)
        self.e_anchor = math.exp(-2.0 * math.pi * anchor_cutoff * dt) if math.isfinite(anchor_cutoff) else 0.0
        self.alpha_hf = 1.0 - math.exp(-2.0 * math.pi * hf_cutoff * dt) if math.isfinite(hf_cutoff) else 1.0
        self.stages = [0.0, 0.0, 0.0, 0.0]  # [guard LP of acc, leaky integral, its LP, anchor]
        self.started = False
        self.velocity = 0.0

    def reset(self, y0: float) -> None:
        self.stages = [0.0, 0.0, 0.0, float(y0)]
        self.started = False
        self.velocity = 0.0

    def update(self, y: float, acc: float) -> tuple[float, float]:
        """Filter one sample; returns ``(anchor a_bar, unclipped reference a_bar + increment)``.

        ``y`` is the anchor input: the channel passes the torque-free arm-angle estimate ``y − u·b0/a0`` (θ0's static
        compliance times the applied torque), so the anchor settles where the static torque is zero.
        """
        st = self.stages
        e = self.e
        if not self.started:  # at rest: the first reading is the offset
            p = acc / self.w
            st[0], st[1], st[2] = acc, p, p
            self.started = True
        g = st[0] + self.alpha_hf * (acc - st[0])
        p = e * st[1] + (1.0 - e) / self.w * g
        lp = e * st[2] + (1.0 - e) * p
        ea = self.e_anchor
        a_bar = y if ea == 0.0 else ea * st[3] + (1.0 - ea) * y
        st[0], st[1], st[2], st[3] = g, p, lp, a_bar
        v = p - lp
        self.velocity = v
        span = self.span
        return a_bar, a_bar - span * math.tanh(self.k_v * v / span)
