"""Repeatable tuning sweep of the ALQ trailing-arm channels on the full 6-wheel vehicle (issue #5; docs/tuning.md).

Run from the repository root::

    .venv/bin/python tools/tune_vehicle.py                  # everything, ~6-8 min on 2 cores
    .venv/bin/python tools/tune_vehicle.py --skip-robustness  # selection only, ~4 min
    .venv/bin/python tools/tune_vehicle.py --workers 1 --json out/tune_vehicle.json

What it does (in-process closed loop :func:`cosim.inprocess.run_vehicle`, bit-for-bit the FMU co-simulation of
``build/ssp/vehicle.ssp``; default plant parameters; one controller parameter set for every case):

1. Passive runs of the four [JL] cases (control-spec §5.1/§6; roads in space mode, h = 0.04 m, RMS window = whole
   run: bump 8 s, ramp 9 s, sine 12 s). Passive does not depend on the controller or on tau_max (zero torque).
2. Stability limit of the eq (4) acceleration loop. The torque reacts instantly on the hull, so the measured
   acceleration closes a one-sample loop through the reference; it oscillates at the Nyquist frequency (500 Hz)
   when its gain exceeds 1 (controller/reference.py). Its gain is proportional to k_ref * alpha_LPF, i.e. to
   ``P = k_ref * lpf_cutoff`` [Hz]. The critical P_crit is found by bisection (bump, 3 s, |tau| > 100 kN m = unstable).
3. Grid over (lpf_cutoff, P) with k_ref = P / lpf_cutoff (front = middle): the four paper cases with the ideal
   actuator and the bump with tau_max = 5 kN m. Per point also two analytic figures of the reference law:
   the heave transmissibility peak of the rigid-arm model T(s) = (s + w_c) / (D s^2 + s + w_c), D = c k' w_c,
   k' = k span / a_s, c = L_a cos(a0) (hull height per rad of arm angle), and the reference shift caused by an
   accelerometer bias of 0.05 m/s^2 (= k span / a_s * 0.05, the DC gain of eq (4)).
4. Selection rule (docs/tuning.md): the largest grid P with gain margin P_crit / P >= 4 (12 dB); then the lowest
   lpf_cutoff (best-damped slow heave mode) whose k_ref keeps the bias shift <= the reference half-span
   (k_ref <= a_s / 0.05 = 30) and for which every ideal weighted-RMS reduction exceeds the paper's lower end by
   >= 10 points and every 5 kN m bump reduction is positive.
5. One-at-a-time variations around the chosen set (observer pole, LQ weight, q1, adaptation gain, HF guard,
   front/middle gain split), the four cases with both actuators.
6. Robustness of the chosen set: gain margin runs (k_ref x 2 and x 3) on all cases, plant variations (mass, pitch
   inertia, tyre stiffness, orifice damping) with the nominal theta0, larger and negative road amplitudes, other
   speeds, ISO 8608 roads, long-wave sines (0.1-0.25 Hz), flat road; each with ideal and (for the events) 5 kN m
   actuators. Reported: reductions, arm range, peak torque, torque and arm motion in the last 2 s (limit cycles).
7. The chosen set on the quarter car of plant-spec §2 (for the question whether ssp/quarter_car should carry it).

Results are printed and written to ``out/tune_vehicle.json``. The chosen set is what
ssp/vehicle/resources/controller_{front,mid}.ssv carry; the script checks that and says so.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from multiprocessing import get_context
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

V25, V70 = 25.0 / 3.6, 70.0 / 3.6
#: [JL] paper cases: name -> (road kind, speed [m/s], stop time [s]) (cosim/report.py CASES)
CASES: dict[str, tuple[str, float, float]] = {
    "bump_25": ("bump", V25, 8.0),
    "ramp_25": ("ramp", V25, 9.0),
    "sine_25": ("sine", V25, 12.0),
    "sine_70": ("sine", V70, 12.0),
}
#: lower end of the [JL] weighted-RMS reduction ranges [%] (control-spec §6)
PAPER_LOWER: dict[str, float] = {"bump_25": 46.71, "ramp_25": 39.41, "sine_25": 28.36, "sine_70": 48.57}
PAPER_UPPER: dict[str, float] = {"bump_25": 59.05, "ramp_25": 65.09, "sine_25": 54.87, "sine_70": 73.97}
#: ride signals (cosim/report.py SIGNALS): name -> (vehicle output, ISO 2631 weighting, multiplying factor)
SIGNALS: dict[str, tuple[str, str, float]] = {
    "heave": ("acc_heave", "Wk", 1.0),
    "pitch": ("acc_pitch", "We", 0.40),
    "driver": ("acc_driver", "Wk", 1.0),
}
TAU_LIMITED = 5.0e3  # N m, the "practical" actuator (plant-spec §4.2)
UNSTABLE_TAU = 1.0e5  # N m: a run with a larger torque is the 500 Hz limit cycle (nominal peaks are < 50 kN m)
TAIL = 2.0  # s, window for limit-cycle checks

# Fixed design rules of the selection (docs/tuning.md "Selection rule").
GAIN_MARGIN = 4.0  # P_crit / P
BIAS = 0.05  # m/s^2, accelerometer bias that must not move the reference by more than its half-span
MIN_EXCESS = 10.0  # percentage points above the paper's lower end, every ideal case and signal
GRID_FC = (0.5, 0.3, 0.2, 0.15, 0.1)  # Hz
GRID_P = (2.0, 3.0, 3.75, 5.0)  # Hz (k_ref * lpf_cutoff)
BASE: dict[str, Any] = {"observer_pole": 15.0}  # besides k_ref / lpf_cutoff; other AlqParams at their defaults


# --------------------------------------------------------------------------------------------------------------
# one closed-loop run (top-level: runs in worker processes)


def _road(kind: str, speed: float, kw: dict[str, Any]):
    from plant.roads import BumpRoad, FlatRoad, ISO8608Road, RampRoad, SineRoad

    if kind == "flat":
        return FlatRoad()
    if kind == "iso":
        return ISO8608Road(speed=speed, **kw)
    cls = {"bump": BumpRoad, "ramp": RampRoad, "sine": SineRoad}[kind]
    return cls(**{"h": 0.04, "mode": "space", "speed": speed, **kw})


def _vehicle_params(tau_max: float, variation: dict[str, Any]):
    """Default ``VehicleParams`` with ``tau_max`` and a variation ``{field: value | {subfield: value}}``."""
    from plant.vehicle_params import VehicleParams

    vp = VehicleParams(tau_max=tau_max)
    changes: dict[str, Any] = {}
    for name, value in variation.items():
        if isinstance(value, dict):
            changes[name] = dataclasses.replace(getattr(vp, name), **value)
        else:
            changes[name] = value
    return dataclasses.replace(vp, **changes) if changes else vp


def simulate(spec: dict[str, Any]) -> dict[str, Any]:
    """One vehicle run. ``spec``: kind, speed, T, front, mid (AlqController overrides), mode, tau_max, road, plant.

    Returns the weighted RMS and peak of each ride signal, arm range, peak torque, tail (last 2 s) torque and arm
    peak-to-peak, and the heave displacement range; ``{"error": ...}`` if the run raised.
    """
    import numpy as np

    from cosim.inprocess import CORNERS, run_vehicle, vehicle_channel_values
    from cosim.ride import ride_metrics

    try:
        tau_max = float(spec.get("tau_max", math.inf))
        values = {}
        for c in CORNERS:
            over = dict(spec.get("front" if c.startswith("F") else "mid") or {})
            if math.isfinite(tau_max):
                over["tau_max"] = tau_max
            values[c] = vehicle_channel_values(c, over)
        out = run_vehicle(_road(spec["kind"], spec["speed"], spec.get("road", {})), spec["T"], speed=spec["speed"],
                          channel_values=values, mode=spec.get("mode"),
                          vehicle_params=_vehicle_params(tau_max, spec.get("plant", {})))
    except Exception as exc:  # a plant guard (e.g. gas volume) or a controller refusal: report, do not crash
        return {"error": f"{type(exc).__name__}: {exc}"}
    r: dict[str, Any] = {}
    n_tail = int(round(TAIL * 1000))
    for sig, (name, weighting, k) in SIGNALS.items():
        m = ride_metrics(out[name], 1000.0, weighting, k=k)
        r[sig] = float(m["weighted_rms"])
        r[f"{sig}_peak"] = float(m["peak"])
    arms = [out[f"a_{c}"] for c in CORNERS]
    taus = [out[f"tau_app_{c}"] for c in CORNERS]
    r["arm_min"] = float(min(a.min() for a in arms))
    r["arm_max"] = float(max(a.max() for a in arms))
    r["tau_max"] = float(max(np.abs(t).max() for t in taus))
    r["tau_tail"] = float(max(np.abs(t[-n_tail:]).max() for t in taus))
    r["arm_tail_pp"] = float(max(np.ptp(a[-n_tail:]) for a in arms))
    r["heave_min"] = float(out["heave"].min())
    r["heave_max"] = float(out["heave"].max())
    return r


def _run(item: tuple[str, dict[str, Any]]) -> tuple[str, dict[str, Any]]:
    key, spec = item
    return key, simulate(spec)


class Runner:
    """Run keyed specs on a process pool (``workers`` processes, spawn context)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.pool = get_context("spawn").Pool(workers) if workers > 1 else None
        self.n_runs = 0

    def map(self, items: list[tuple[str, dict[str, Any]]]) -> dict[str, dict[str, Any]]:
        self.n_runs += len(items)
        if self.pool is None:
            return dict(map(_run, items))
        return dict(self.pool.imap_unordered(_run, items))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool.join()


# --------------------------------------------------------------------------------------------------------------
# helpers


def controller_set(k_ref: float, lpf_cutoff: float, **extra: Any) -> dict[str, Any]:
    """AlqController parameter overrides of one set (front = middle unless the caller splits them)."""
    return {**BASE, "k_ref": round(float(k_ref), 6), "lpf_cutoff": float(lpf_cutoff), **extra}


def paper_specs(front: dict[str, Any], mid: dict[str, Any], tau_max: float = math.inf,
                cases: tuple[str, ...] = tuple(CASES)) -> dict[str, dict[str, Any]]:
    return {c: {"kind": CASES[c][0], "speed": CASES[c][1], "T": CASES[c][2], "front": front, "mid": mid,
                "tau_max": tau_max} for c in cases}


def reduction(passive: dict[str, Any], active: dict[str, Any], key: str) -> float:
    """100 (passive - active) / passive [%]; -inf if the active run failed."""
    if "error" in active or "error" in passive:
        return -math.inf
    return 100.0 * (passive[key] - active[key]) / passive[key]


def reductions(passive: dict[str, Any], active: dict[str, Any], peak: bool = False) -> list[float]:
    suffix = "_peak" if peak else ""
    return [reduction(passive, active, s + suffix) for s in SIGNALS]


def unstable(run: dict[str, Any]) -> bool:
    return "error" in run or run["tau_max"] > UNSTABLE_TAU


def reference_figures(k_ref: float, lpf_cutoff: float, r_init: float = 0.45, r_min: float = 0.25,
                      r_max: float = 0.70, acc_scale: float = 1.5) -> dict[str, float]:
    """Analytic figures of the eq (4) law in its linear range (docs/tuning.md "Why the sine at 25 km/h failed").

    With the arm tracking r tightly, hull height = road + c (r - r_i), c = L_a cos(a0); r - r_i = -k' LPF(z''), so
    T(s) = z/z_road = (s + w_c) / (D s^2 + s + w_c), D = c k' w_c, k' = k span / a_s. Returns the peak |T(jw)|, its
    frequency, |T| at 0.5 Hz and 1.4 Hz (the sines at 25 and 70 km/h), the slow-mode damping ratio
    1 / (2 sqrt(D w_c)) and the reference shift of a BIAS accelerometer offset.
    """
    import numpy as np

    from plant.params import ArmParams

    arm = ArmParams()
    c = arm.L_a * math.cos(arm.a0)
    span = min(r_max - r_init, r_init - r_min)
    kp = k_ref * span / acc_scale
    wc = 2.0 * math.pi * lpf_cutoff
    d = c * kp * wc
    w = np.logspace(-2.5, 2.0, 6000)
    s = 1j * w
    mag = np.abs((s + wc) / (d * s * s + s + wc))
    i = int(np.argmax(mag))

    def at(f: float) -> float:
        z = 2j * math.pi * f
        return float(abs((z + wc) / (d * z * z + z + wc)))

    return {"peak_T": float(mag[i]), "peak_f": float(w[i] / (2.0 * math.pi)), "T_0.5Hz": at(0.5), "T_1.4Hz": at(1.4),
            "zeta": 1.0 / (2.0 * math.sqrt(d * wc)), "bias_shift_rad": kp * BIAS, "span_rad": span}


def fmt(vals: list[float]) -> str:
    return "/".join(f"{v:5.1f}" for v in vals)


def log(msg: str = "") -> None:
    print(msg, flush=True)


# --------------------------------------------------------------------------------------------------------------
# stages


def stage_passive(runner: Runner) -> dict[str, dict[str, Any]]:
    specs = paper_specs({}, {})
    for s in specs.values():
        s["mode"] = "passive"
    return runner.map(list(specs.items()))


def critical_p(runner: Runner, variants: dict[str, dict[str, Any]], fc: float = 0.15,
               lo: float = 2.0, hi: float = 200.0, tol: float = 1.04) -> dict[str, float]:
    """Bisection of the critical P = k_ref * lpf_cutoff of each variant (all four channels scaled together)."""
    bounds = {name: [lo, hi] for name in variants}
    while any(b[1] / b[0] > tol for b in bounds.values()):
        items = []
        for name, extra in variants.items():
            b = bounds[name]
            if b[1] / b[0] > tol:
                p = math.sqrt(b[0] * b[1])
                g = controller_set(p / fc, fc, **extra)
                items.append((f"{name}|{p!r}", {"kind": "bump", "speed": V25, "T": 3.0, "front": g, "mid": g}))
        for key, run in runner.map(items).items():
            name, p = key.split("|")
            bounds[name][1 if unstable(run) else 0] = float(p)
    return {name: math.sqrt(b[0] * b[1]) for name, b in bounds.items()}


def stage_grid(runner: Runner, passive: dict[str, Any]) -> list[dict[str, Any]]:
    items = []
    for fc in GRID_FC:
        for p in GRID_P:
            g = controller_set(p / fc, fc)
            for case, spec in paper_specs(g, g).items():
                items.append((f"{fc}|{p}|{case}", spec))
            items.append((f"{fc}|{p}|bump_25_5k", paper_specs(g, g, TAU_LIMITED, ("bump_25",))["bump_25"]))
    runs = runner.map(items)
    rows = []
    for fc in GRID_FC:
        for p in GRID_P:
            row: dict[str, Any] = {"lpf_cutoff": fc, "P": p, "k_ref": p / fc, **reference_figures(p / fc, fc)}
            row["ideal"] = {c: reductions(passive[c], runs[f"{fc}|{p}|{c}"]) for c in CASES}
            row["bump_5k"] = reductions(passive["bump_25"], runs[f"{fc}|{p}|bump_25_5k"])
            row["excess"] = min(min(row["ideal"][c]) - PAPER_LOWER[c] for c in CASES)
            row["unstable"] = any(unstable(runs[f"{fc}|{p}|{c}"]) for c in CASES)
            row["ramp_heave_max_mm"] = 1e3 * runs[f"{fc}|{p}|ramp_25"].get("heave_max", math.nan)
            rows.append(row)
    return rows


def select(rows: list[dict[str, Any]], p_crit: float) -> dict[str, Any]:
    """The selection rule of docs/tuning.md (see the module docstring, step 4)."""
    p_allowed = [p for p in GRID_P if p_crit / p >= GAIN_MARGIN]
    if not p_allowed:
        raise RuntimeError(f"no grid P has a gain margin >= {GAIN_MARGIN} (P_crit = {p_crit:.2f})")
    for p in sorted(p_allowed, reverse=True):
        ok = [r for r in rows if r["P"] == p and not r["unstable"] and r["bias_shift_rad"] <= r["span_rad"]
              and r["excess"] >= MIN_EXCESS and min(r["bump_5k"]) > 0.0]
        if ok:
            return min(ok, key=lambda r: r["lpf_cutoff"])
    raise RuntimeError("no grid point satisfies the selection rule")


def stage_variations(runner: Runner, passive: dict[str, Any], chosen: dict[str, Any]) -> list[dict[str, Any]]:
    k, fc = chosen["k_ref"], chosen["lpf_cutoff"]
    g = controller_set(k, fc)
    variants: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {"chosen": (g, g)}
    for name, extra in (("observer_pole=10", {"observer_pole": 10.0}), ("observer_pole=20", {"observer_pole": 20.0}),
                        ("observer_pole=30 (default)", {"observer_pole": 30.0}), ("lq_weight=3e-5", {"lq_weight": 3e-5}),
                        ("lq_weight=3e-4", {"lq_weight": 3e-4}), ("q1=20", {"q1": 20.0}), ("gamma=0 (frozen)", {"gamma": 0.0}),
                        ("gamma=1e4", {"gamma": 1e4}), ("hf_cutoff=10", {"hf_cutoff": 10.0})):
        variants[name] = ({**g, **extra}, {**g, **extra})
    variants["k_mid x2"] = (g, {**g, "k_ref": 2 * k})
    variants["k_front x0.5"] = ({**g, "k_ref": 0.5 * k}, g)
    variants["k_mid x0.5"] = (g, {**g, "k_ref": 0.5 * k})
    variants["lpf 2 Hz, k 1 (old default)"] = (controller_set(1.0, 2.0, observer_pole=30.0),
                                               controller_set(1.0, 2.0, observer_pole=30.0))
    items = []
    for name, (fr, mi) in variants.items():
        for case, spec in paper_specs(fr, mi).items():
            items.append((f"{name}|{case}|ideal", spec))
        for case, spec in paper_specs(fr, mi, TAU_LIMITED).items():
            items.append((f"{name}|{case}|5k", spec))
    runs = runner.map(items)
    rows = []
    for name in variants:
        row: dict[str, Any] = {"variant": name}
        for act in ("ideal", "5k"):
            row[act] = {c: reductions(passive[c], runs[f"{name}|{c}|{act}"]) for c in CASES}
        row["tau_max_kNm"] = max(runs[f"{name}|{c}|ideal"].get("tau_max", math.inf) for c in CASES) / 1e3
        rows.append(row)
    return rows


def stage_robustness(runner: Runner, chosen: dict[str, Any]) -> list[dict[str, Any]]:
    k, fc = chosen["k_ref"], chosen["lpf_cutoff"]
    g = controller_set(k, fc)
    tests: list[tuple[str, dict[str, Any], bool]] = []  # (name, spec without controller, also with 5 kN m)
    for mult in (2.0, 3.0):
        for case in CASES:
            gm = controller_set(mult * k, fc)
            spec = paper_specs(gm, gm, cases=(case,))[case]
            tests.append((f"gain k x{mult:g} {case}", spec, False))
    plants = {"m_total -20 %": {"m_total": 12800.0}, "m_total +20 %": {"m_total": 19200.0},
              "I_yy -30 %": {"I_yy": 4.2e4}, "I_yy +30 %": {"I_yy": 7.8e4},
              "k_t -30 %": {"tyre": {"k_t": 4.9e5}}, "k_t +30 %": {"tyre": {"k_t": 9.1e5}},
              "orifice x0.5": {"strut": {"c2_bump": 7.5e3, "c2_reb": 1.75e4}},
              "orifice x2": {"strut": {"c2_bump": 3.0e4, "c2_reb": 7.0e4}}}
    for pname, plant in plants.items():
        for case in ("bump_25", "sine_25", "sine_70"):
            spec = paper_specs(g, g, cases=(case,))[case]
            tests.append((f"{pname} {case}", {**spec, "plant": plant}, case == "bump_25"))
    roads = {
        "bump h=0.08": ("bump", V25, 8.0, {"h": 0.08}), "bump h=0.12": ("bump", V25, 8.0, {"h": 0.12}),
        "dip h=-0.08": ("bump", V25, 8.0, {"h": -0.08}), "ramp h=0.10": ("ramp", V25, 9.0, {"h": 0.10}),
        "ramp down h=-0.04": ("ramp", V25, 9.0, {"h": -0.04}), "sine h=0.10 25 km/h": ("sine", V25, 12.0, {"h": 0.10}),
        "bump 50 km/h": ("bump", 50 / 3.6, 8.0, {}), "bump 70 km/h": ("bump", V70, 8.0, {}),
        "sine 40 km/h": ("sine", 40 / 3.6, 12.0, {}), "sine 50 km/h": ("sine", 50 / 3.6, 12.0, {}),
        "sine 0.25 Hz (25 km/h)": ("sine", V25, 20.0, {"period": 4.0}),
        "sine 0.15 Hz (25 km/h)": ("sine", V25, 27.0, {"period": 20.0 / 3.0}),
        "sine 0.10 Hz (25 km/h)": ("sine", V25, 30.0, {"period": 10.0}),
        "ISO 8608 C 25 km/h": ("iso", V25, 20.0, {"road_class": "C", "seed": 1}),
        "ISO 8608 D 50 km/h": ("iso", 50 / 3.6, 20.0, {"road_class": "D", "seed": 2}),
        "flat road 20 s": ("flat", V25, 20.0, {}),
    }
    for rname, (kind, v, t_end, kw) in roads.items():
        spec = {"kind": kind, "speed": v, "T": t_end, "road": kw, "front": g, "mid": g}
        tests.append((rname, spec, kind in ("bump", "ramp", "sine")))
    items = []
    for name, spec, limited in tests:
        items.append((f"{name}|passive", {**spec, "mode": "passive"}))
        items.append((f"{name}|ideal", spec))
        if limited:
            items.append((f"{name}|5k", {**spec, "tau_max": TAU_LIMITED}))
    runs = runner.map(items)
    rows = []
    for name, _spec, limited in tests:
        p = runs[f"{name}|passive"]
        for act in ("ideal", "5k") if limited else ("ideal",):
            a = runs[f"{name}|{act}"]
            row = {"test": name, "actuator": act, "error": a.get("error") or p.get("error")}
            if not row["error"]:
                row.update({"rms_red": reductions(p, a), "arm": (a["arm_min"], a["arm_max"]),
                            "arm_passive": (p["arm_min"], p["arm_max"]), "tau_max_kNm": a["tau_max"] / 1e3,
                            "tau_tail_kNm": a["tau_tail"] / 1e3, "arm_tail_pp": a["arm_tail_pp"],
                            "arm_tail_pp_passive": p["arm_tail_pp"],
                            "heave_mm": (1e3 * a["heave_min"], 1e3 * a["heave_max"]),
                            "heave_passive_mm": (1e3 * p["heave_min"], 1e3 * p["heave_max"]),
                            "unstable": unstable(a)})
            rows.append(row)
    return rows


def stage_quarter_car(chosen: dict[str, Any]) -> list[dict[str, Any]]:
    """The chosen set and the AlqParams defaults on the nonlinear quarter car (body acceleration, Wk RMS)."""
    import numpy as np

    from controller.channel import AlqChannel
    from controller.params import AlqParams
    from cosim.ride import ride_metrics
    from plant.params import QuarterCarParams
    from plant.quarter_car import QuarterCar

    def loop(road, t_end: float, tau_max: float, mode: str, **kw: Any) -> tuple[Any, Any]:
        qc = QuarterCar(QuarterCarParams(tau_max=tau_max), road=road, n_sub=1)
        ch = AlqChannel(AlqParams(mode=mode, tau_max=tau_max, **kw))
        ch.reset(qc.arm_angle)
        n = int(round(t_end * 1000))
        acc, arm = np.empty(n), np.empty(n)
        for i in range(n):
            tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied)
            acc[i], arm[i] = qc.acc_body, qc.arm_angle
            qc.step(i * 1e-3, 1e-3, tau)
        return acc, arm

    sets = {"AlqParams defaults": {}, "vehicle set": {k: v for k, v in controller_set(chosen["k_ref"],
                                                                                       chosen["lpf_cutoff"]).items()}}
    rows = []
    for case, (kind, v, t_end) in CASES.items():
        road = _road(kind, v, {})
        p, _ = loop(road, t_end, math.inf, "passive")
        wp = ride_metrics(p, 1000.0, "Wk")["weighted_rms"]
        for tau_max in (math.inf, TAU_LIMITED):
            for name, kw in sets.items():
                a, arm = loop(road, t_end, tau_max, "alq", **kw)
                wa = ride_metrics(a, 1000.0, "Wk")["weighted_rms"]
                rows.append({"case": case, "tau_max": tau_max, "set": name, "wk_red": 100 * (wp - wa) / wp,
                             "rms_red": 100 * (1 - float(np.sqrt(np.mean(a * a)) / np.sqrt(np.mean(p * p)))),
                             "arm": (float(arm.min()), float(arm.max()))})
    return rows


def ssv_set() -> dict[str, dict[str, Any]]:
    """The tuning the vehicle SSP sources carry (front, mid)."""
    from cosim.inprocess import read_ssv

    res = REPO / "ssp" / "vehicle" / "resources"
    return {"front": read_ssv(res / "controller_front.ssv"), "mid": read_ssv(res / "controller_mid.ssv")}


# --------------------------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--json", type=Path, default=REPO / "out" / "tune_vehicle.json", help="result file")
    ap.add_argument("--skip-robustness", action="store_true", help="stop after the selection and the variations")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    runner = Runner(args.workers)
    result: dict[str, Any] = {"rules": {"gain_margin": GAIN_MARGIN, "bias_m_s2": BIAS, "min_excess_pts": MIN_EXCESS,
                                        "grid_fc": GRID_FC, "grid_P": GRID_P, "base": BASE}}
    try:
        log("1. passive runs of the paper cases (weighted RMS heave/pitch/driver)")
        passive = stage_passive(runner)
        for c in CASES:
            log(f"   {c}: {passive[c]['heave']:.4f} / {passive[c]['pitch']:.4f} / {passive[c]['driver']:.4f}")
        result["passive"] = passive

        log("2. stability limit P_crit = k_ref * lpf_cutoff of the 500 Hz acceleration loop (bump, f_c = 0.15 Hz)")
        pc = critical_p(runner, {"observer_pole=15": {}, "observer_pole=30": {"observer_pole": 30.0}})
        p_crit = pc["observer_pole=15"]
        for name, val in pc.items():
            log(f"   {name}: P_crit = {val:.2f} Hz")
        result["P_crit"] = pc

        log("3. grid (front = middle, observer_pole 15): weighted-RMS reductions heave/pitch/driver [%]")
        rows = stage_grid(runner, passive)
        log(f"   {'f_c':>5s} {'P':>5s} {'k':>6s} {'margin':>6s} | " + " | ".join(f"{c:^17s}" for c in CASES)
            + f" | {'bump 5 kN m':^17s} | excess | peak|T| @Hz  zeta | bias shift | ramp max")
        for r in rows:
            log(f"   {r['lpf_cutoff']:5.2f} {r['P']:5.2f} {r['k_ref']:6.2f} {p_crit / r['P']:6.2f} | "
                + " | ".join(fmt(r["ideal"][c]) for c in CASES) + f" | {fmt(r['bump_5k'])} | {r['excess']:6.1f} | "
                f"{r['peak_T']:5.2f} @{r['peak_f']:.2f} {r['zeta']:5.2f} | {r['bias_shift_rad']:6.3f} rad | "
                f"{r['ramp_heave_max_mm']:4.0f} mm" + ("  UNSTABLE" if r["unstable"] else ""))
        result["grid"] = rows
        chosen = select(rows, p_crit)
        log(f"   chosen: k_ref = {chosen['k_ref']:g}, lpf_cutoff = {chosen['lpf_cutoff']:g} Hz (P = {chosen['P']:g} Hz, "
            f"gain margin {p_crit / chosen['P']:.2f}), {BASE}")
        result["chosen"] = {"k_ref": chosen["k_ref"], "lpf_cutoff": chosen["lpf_cutoff"], **BASE,
                            "gain_margin": p_crit / chosen["P"]}

        log("4. one-at-a-time variations around the chosen set (ideal | 5 kN m), reductions heave/pitch/driver [%]")
        var = stage_variations(runner, passive, chosen)
        for r in var:
            log(f"   {r['variant']:28s} " + " ".join(fmt(r["ideal"][c]) for c in CASES) + " | "
                + " ".join(fmt(r["5k"][c]) for c in CASES) + f" | max tau {r['tau_max_kNm']:.0f} kN m")
        result["variations"] = var

        if not args.skip_robustness:
            log("5. robustness of the chosen set: reductions h/p/d [%], arm range [rad] (passive), max |tau|, "
                "last 2 s: max |tau| and arm p-p (passive)")
            rob = stage_robustness(runner, chosen)
            for r in rob:
                if r["error"]:
                    log(f"   {r['test']:30s} {r['actuator']:5s} ERROR {r['error']}")
                    continue
                log(f"   {r['test']:30s} {r['actuator']:5s} {fmt(r['rms_red'])}  arm [{r['arm'][0]:.3f}, {r['arm'][1]:.3f}]"
                    f" ([{r['arm_passive'][0]:.3f}, {r['arm_passive'][1]:.3f}])  tau {r['tau_max_kNm']:6.1f}  tail "
                    f"{r['tau_tail_kNm']:5.2f} kN m, {r['arm_tail_pp']:.4f} ({r['arm_tail_pp_passive']:.4f}) rad  heave "
                    f"[{r['heave_mm'][0]:.0f}, {r['heave_mm'][1]:.0f}] ([{r['heave_passive_mm'][0]:.0f}, "
                    f"{r['heave_passive_mm'][1]:.0f}]) mm" + ("  UNSTABLE" if r["unstable"] else ""))
            result["robustness"] = rob

            log("6. quarter car (plant-spec §2): Wk-weighted body-acceleration RMS reduction [%]")
            qc = stage_quarter_car(chosen)
            for r in qc:
                log(f"   {r['case']:8s} tau_max {r['tau_max']:>6g}  {r['set']:18s} {r['wk_red']:6.1f}  "
                    f"arm [{r['arm'][0]:.3f}, {r['arm'][1]:.3f}]")
            result["quarter_car"] = qc
    finally:
        runner.close()

    ssv = ssv_set()
    match = all(abs(float(ssv[ax].get(name, math.nan)) - float(value)) < 1e-9
                for ax in ("front", "mid") for name, value in controller_set(chosen["k_ref"], chosen["lpf_cutoff"]).items())
    log(f"ssp/vehicle/resources/controller_{{front,mid}}.ssv carry the chosen set: {'yes' if match else 'NO'}")
    result["ssv_matches"] = match
    result["wall_time_s"] = time.perf_counter() - t0
    result["runs"] = runner.n_runs
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1, default=float))
    log(f"{runner.n_runs} runs in {result['wall_time_s']:.0f} s; wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
