"""Reference-trajectory calculator, [JL] eq (4) (control-spec §3, §8 ``RefCalc``).

    ÿ_f,k = ÿ_f,k−1 + α (ÿ_k − ÿ_f,k−1),        α = 1 − exp(−2π f_c dt)          (first-order low-pass, step 1)
    r_Δ   = tanh(−ÿ_f / a_s) · min(r_max − r_i, r_i − r_min)                       (bounded increment, step 2)
    r     = clip(r_i + k·r_Δ, r_min, r_max)                                        (step 3, recommended form)

The clip reproduces every defined case of eq (4) and closes its gaps (control-spec §3 "Observations"). Sign convention (plant-spec §0):
the arm angle increases when the wheel moves down relative to the hull, so an upward hull acceleration lowers the reference (skyhook-like).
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
        Low-pass cut-off f_c [Hz].
    dt : float
        Sample time [s].

    Attributes
    ----------
    acc_filtered : float
        Low-pass state ÿ_f [m/s²].
    """

    def __init__(
        self, r_init: float, r_min: float, r_max: float, k_ref: float, acc_scale: float, lpf_cutoff: float, dt: float
    ) -> None:
        self.r_init = float(r_init)
        self.r_min = float(r_min)
        self.r_max = float(r_max)
        self.k_ref = float(k_ref)
        self.acc_scale = float(acc_scale)
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * lpf_cutoff * dt)
        self.span = min(self.r_max - self.r_init, self.r_init - self.r_min)
        self.acc_filtered = 0.0

    def reset(self, acc_filtered: float = 0.0) -> None:
        """Set the low-pass state (default 0: vehicle at rest)."""
        self.acc_filtered = float(acc_filtered)

    def update(self, acc: float) -> float:
        """Low-pass the measured vertical acceleration ``acc`` [m/s²] and return the reference r [rad]."""
        self.acc_filtered += self.alpha * (acc - self.acc_filtered)
        r = self.r_init + self.k_ref * math.tanh(-self.acc_filtered / self.acc_scale) * self.span
        return self.r_min if r < self.r_min else (self.r_max if r > self.r_max else r)
