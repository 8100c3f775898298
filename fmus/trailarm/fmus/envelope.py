"""Physical-envelope watch of a plant FMU: warn once when the model leaves the range it is meant for.

A 1 m bump throws the hull 7.7 m at 18 g and the run still "completes": numbers that no vehicle produces, with no
sign that they are meaningless. Each plant FMU face checks its outputs after every step against three configurable
limits (FMU parameters, ``UNLIMITED`` = off):

* ``env_acc_max`` [m/s2] -- the largest |vertical acceleration| of the hull's reference points;
* ``env_disp_max`` [m] -- the largest |vertical displacement| of the hull from its static position;
* ``env_stop_time`` [s] -- the longest time an arm may stay at (or in) an end stop without leaving it.

The first violation of each limit logs one fmi2Warning naming the signal, the value, the limit and the time (the
master collects FMU warnings into the run's sidecar ``warnings``); non-finite outputs are reported the same way.
Bundled into each plant FMU as ``<Model>_impl.fmus.envelope``: no project imports.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

#: default limits: far outside any ride the paper's cases or an ISO 8608 class D road at 50 km/h produce, well below
#: what a model that lost its validity shows (the 1 m bump: 18 g, 7.7 m)
DEFAULT_ACC_MAX = 3.0 * 9.80665  # [m/s2]
DEFAULT_DISP_MAX = 0.5  # [m]
DEFAULT_STOP_TIME = 0.5  # [s]

PARAMETERS = {
    "env_acc_max": ("m/s2", "envelope: largest |vertical acceleration| of the hull reference points before a "
                            "warning is logged (once); 1e30 = no check", DEFAULT_ACC_MAX),
    "env_disp_max": ("m", "envelope: largest |vertical displacement| of the hull from its static position before a "
                          "warning is logged (once); 1e30 = no check", DEFAULT_DISP_MAX),
    "env_stop_time": ("s", "envelope: longest time an arm may stay at an end stop before a warning is logged "
                           "(once); 1e30 = no check", DEFAULT_STOP_TIME),
}


def add_envelope_parameters(slave) -> None:
    """Register the three envelope limits on a plant FMU slave (fixed parameters)."""
    for name, (unit, text, start) in PARAMETERS.items():
        slave.add_real(name, "parameter", unit, text, start=start)


class Envelope:
    """Checks outputs after each step; calls ``warn(text)`` once per limit (and once for non-finite values).

    Parameters
    ----------
    warn : receives the warning text (the FMU face logs it as fmi2Warning).
    acc_max, disp_max, stop_time : the limits (>= 1e29 disables a check).
    acc_names, disp_names : output names checked against ``acc_max`` / ``disp_max``.
    arm_names : arm-angle output names; an arm is at a stop when its angle is <= ``a_lo`` or >= ``a_hi``.
    """

    def __init__(self, warn: Callable[[str], None], acc_max: float, disp_max: float, stop_time: float,
                 acc_names: Sequence[str], disp_names: Sequence[str], arm_names: Sequence[str],
                 a_lo: float, a_hi: float) -> None:
        self.warn = warn
        off = 1e29
        self.acc_names = tuple(acc_names) if acc_max < off else ()
        self.disp_names = tuple(disp_names) if disp_max < off else ()
        self.arm_names = tuple(arm_names) if stop_time < off else ()
        self.acc_max, self.disp_max, self.stop_time = float(acc_max), float(disp_max), float(stop_time)
        self.a_lo, self.a_hi = float(a_lo), float(a_hi)
        self.watched = tuple(dict.fromkeys((*acc_names, *disp_names, *arm_names)))
        self._since: dict[str, float] = {}
        self.warned: set[str] = set()

    def _once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.warn(f"{text} (reported once)")

    def _not_finite(self, t: float, name: str, v: float) -> bool:
        if math.isfinite(v):
            return False
        self._once("finite", f"envelope: output {name} is not finite ({v!r}) at t = {t:.6g} s")
        return True

    def check(self, t: float, values: Mapping[str, float]) -> None:
        """Check the outputs at time ``t`` (end of the step just taken): plain loops with chained comparisons, which
        are also false for NaN, so one comparison per signal covers the limit and finiteness."""
        amax = self.acc_max
        for name in self.acc_names:
            v = values[name]
            if not -amax <= v <= amax:
                if not self._not_finite(t, name, v):
                    self._once("acc", f"envelope: hull acceleration {name} = {v:.4g} m/s2 exceeds env_acc_max = "
                                      f"{amax:.4g} m/s2 at t = {t:.6g} s; the model is outside its physical range, "
                                      f"results past this point are not a vehicle's")
                self.acc_names = ()
                break
        dmax = self.disp_max
        for name in self.disp_names:
            v = values[name]
            if not -dmax <= v <= dmax:
                if not self._not_finite(t, name, v):
                    self._once("disp", f"envelope: hull displacement {name} = {v:.4g} m exceeds env_disp_max = "
                                       f"{dmax:.4g} m at t = {t:.6g} s; the model is outside its physical range, "
                                       f"results past this point are not a vehicle's")
                self.disp_names = ()
                break
        lo, hi = self.a_lo, self.a_hi
        for name in self.arm_names:
            a = values[name]
            if not lo < a < hi:
                if self._not_finite(t, name, a):
                    self.arm_names = ()
                    break
                since = self._since.setdefault(name, t)
                if t - since > self.stop_time:
                    self._once("stop", f"envelope: arm {name} = {a:.4g} rad has been at its end stop "
                                       f"({'bump' if a <= lo else 'rebound'}) since t = {since:.6g} s, longer than "
                                       f"env_stop_time = {self.stop_time:.4g} s (t = {t:.6g} s)")
                    self.arm_names = ()
                    break
            elif self._since:
                self._since.pop(name, None)
