"""One closed-loop vehicle run of the tuning tool (``tools/tune_vehicle.py``) and the process pool that runs them.

Top level (not in the script) so the spawned worker processes import it by name; every run is the project's one
in-process loop (:func:`trailarm.study.inprocess.run_vehicle`, bit for bit the co-simulation of vehicle.ssp).
"""

from __future__ import annotations

import dataclasses
import math
from multiprocessing import get_context
from typing import Any

from trailarm.constants import ARM_CORNERS

#: ride signals (cosim/report.py SIGNALS): name -> (vehicle output, ISO 2631 weighting, multiplying factor)
SIGNALS: dict[str, tuple[str, str, float]] = {
    "heave": ("acc_heave", "Wk", 1.0),
    "pitch": ("acc_pitch", "We", 0.40),
    "driver": ("acc_driver", "Wk", 1.0),
}
TAIL = 2.0  # s, window for the limit-cycle check


def case_road(kind: str, speed: float, kw: dict[str, Any]):
    from trailarm.plant.roads import BumpRoad, FlatRoad, ISO8608Road, RampRoad, SineRoad

    if kind == "flat":
        return FlatRoad()
    if kind == "iso":
        return ISO8608Road(speed=speed, **kw)
    cls = {"bump": BumpRoad, "ramp": RampRoad, "sine": SineRoad}[kind]
    return cls(**{"h": 0.04, "mode": "space", "speed": speed, **kw})


def vehicle_params(tau_max: float, variation: dict[str, Any]):
    """Default ``VehicleParams`` with ``tau_max`` and a variation ``{field: value | {subfield: value}}``."""
    from trailarm.plant.vehicle_params import VehicleParams

    vp = VehicleParams(tau_max=tau_max)
    changes = {name: dataclasses.replace(getattr(vp, name), **value) if isinstance(value, dict) else value
               for name, value in variation.items()}
    return dataclasses.replace(vp, **changes) if changes else vp


def nyquist_amplitude(tau, window: int = 20) -> float:
    """Largest amplitude of the 500 Hz (Nyquist) component of a 1 kHz torque signal over ``window``-sample windows.

    The alternating mean of the second difference: ``|mean((-1)^k (tau_k - 2 tau_{k-1} + tau_{k-2}))| / 4`` equals
    A for ``A (-1)^k`` and is ~ tau''' dt^3 / 8 for a smooth signal (a few N m even for 100 kN m torque pulses).
    """
    import numpy as np

    d2 = tau[2:] - 2.0 * tau[1:-1] + tau[:-2]
    alt = d2 * np.where(np.arange(d2.size) % 2 == 0, 1.0, -1.0)
    if alt.size < window:
        return 0.0
    return float(np.abs(np.convolve(alt, np.full(window, 1.0 / window), mode="valid")).max() / 4.0)


def simulate(spec: dict[str, Any]) -> dict[str, Any]:
    """One vehicle run. ``spec``: kind, speed, T, road (kwargs), front/mid (AlqController overrides), mode,
    tau_max, plant (VehicleParams variation).

    Returns the weighted RMS and peak of each ride signal, arm range, peak torque, the 500 Hz torque amplitude,
    tail (last 2 s) torque and arm peak-to-peak, and the heave displacement range; ``{"error": ...}`` if it raised.
    """
    import numpy as np

    from trailarm.study.inprocess import run_vehicle, vehicle_channel_values
    from trailarm.study.ride import ride_metrics

    try:
        tau_max = float(spec.get("tau_max", math.inf))
        values = {}
        for c in ARM_CORNERS:
            over = dict(spec.get("front" if c.startswith("F") else "mid") or {})
            if math.isfinite(tau_max):
                over["tau_max"] = tau_max
            values[c] = vehicle_channel_values(c, over)
        out = run_vehicle(case_road(spec["kind"], spec["speed"], spec.get("road", {})), spec["T"], speed=spec["speed"],
                          channel_values=values, mode=spec.get("mode"),
                          vehicle_params=vehicle_params(tau_max, spec.get("plant", {})))
    except Exception as exc:  # a plant guard or a controller refusal: report it, do not stop the sweep
        return {"error": f"{type(exc).__name__}: {exc}"}
    r: dict[str, Any] = {}
    n_tail = int(round(TAIL * 1000))
    for sig, (name, weighting, k) in SIGNALS.items():
        m = ride_metrics(out[name], 1000.0, weighting, k=k)
        r[sig] = float(m["weighted_rms"])
        r[f"{sig}_peak"] = float(m["peak"])
    arms = [out[f"a_{c}"] for c in ARM_CORNERS]
    taus = [out[f"tau_app_{c}"] for c in ARM_CORNERS]
    r["arm_min"] = float(min(a.min() for a in arms))
    r["arm_max"] = float(max(a.max() for a in arms))
    r["tau_max"] = float(max(np.abs(t).max() for t in taus))
    r["tau_nyquist"] = float(max(nyquist_amplitude(t) for t in taus))
    r["tau_tail"] = float(max(np.abs(t[-n_tail:]).max() for t in taus))
    r["arm_tail_pp"] = float(max(np.ptp(a[-n_tail:]) for a in arms))
    r["heave_min"] = float(out["heave"].min())
    r["heave_max"] = float(out["heave"].max())
    return r


def run_item(item: tuple[str, dict[str, Any]]) -> tuple[str, dict[str, Any]]:
    key, spec = item
    return key, simulate(spec)


class Runner:
    """Run keyed specs on a process pool (``workers`` spawned processes); results are cached by key."""

    def __init__(self, workers: int) -> None:
        self.pool = get_context("spawn").Pool(workers) if workers > 1 else None
        self.cache: dict[str, dict[str, Any]] = {}
        self.n_runs = 0

    def map(self, items: list[tuple[str, dict[str, Any]]]) -> dict[str, dict[str, Any]]:
        todo = [(k, s) for k, s in dict(items).items() if k not in self.cache]
        self.n_runs += len(todo)
        if todo:
            done = map(run_item, todo) if self.pool is None else self.pool.imap_unordered(run_item, todo)
            self.cache.update(done)
        return {k: self.cache[k] for k, _ in items}

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool.join()
