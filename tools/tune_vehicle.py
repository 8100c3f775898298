"""Repeatable tuning of the ALQ trailing-arm channels on the full 6-wheel vehicle (issue #5; docs/tuning.md).

Run from the repository root::

    .venv/bin/python tools/tune_vehicle.py            # selection + checks, 4-6 min on 2 cores (275 runs)
    .venv/bin/python tools/tune_vehicle.py --full     # + one-at-a-time table and extended robustness, 6-8 min
    .venv/bin/python tools/tune_vehicle.py --workers 1 --json out/tune_vehicle.json

Everything runs in-process (:func:`trailarm.study.inprocess.run_vehicle`, bit-for-bit the FMU co-simulation of
``build/ssp/vehicle.ssp``) with the default plant and ONE controller parameter set for every case (front and middle
channels get the same values; theta0 is the build's computed per-axle initial model).

Cases. The four [JL] cases (control-spec §5.1/§6): bump eq. 11 and limited ramp eq. 12 (h = 0.04 m) at 25 km/h,
sinusoid eq. 13 (h = 0.04 m) at 25 and 70 km/h, roads in space mode, RMS window = whole run (8/9/12/12 s), each with
the ideal actuator and with tau_max = 5 kN m. Plus three "severe" inputs beyond the paper, ideal actuator: bump
h = 0.08 m, ramp h = 0.10 m (25 km/h), ISO 8608 class D at 50 km/h (20 s). Metrics: ISO 2631 weighted RMS of heave
(Wk), pitch (We, k = 0.40 m/rad) and driver (Wk) accelerations, and their unweighted peaks; reductions
100 (passive - active) / passive.

Selection rule (docs/tuning.md "Selection rule"). A set is *feasible* when

(a) the gain margin of the 500 Hz acceleration loop is >= 4: P = k_ref * lpf_cutoff <= P_crit(lq_weight) / 4, with
    P_crit found by bisection (bump 3 s; unstable = 500 Hz limit cycle, detected from the Nyquist component of
    the torque);
(b) k_ref * span / a_s * 0.05 m/s^2 <= span (an accelerometer bias of 0.05 m/s^2 moves r by at most its half-span:
    k_ref <= 30 for a_s = 1.5 m/s^2);
(c) every ideal weighted-RMS reduction (4 cases x heave/pitch/driver) is >= the paper's lower end + 10 points;
(d) with tau_max = 5 kN m every weighted-RMS and every peak reduction of the four cases is > 0;
(e) on the severe inputs every peak reduction is >= -10 % (peaks at most 10 % above passive).

(a) and (b) are hard limits; (c)-(e) are measured by their slacks in percentage points, and the *score* of a set is
the smallest slack, min(excess - 10, worst 5 kN m RMS reduction, worst 5 kN m peak reduction, worst severe peak
reduction + 10), where excess = min over cases and signals of (ideal reduction - paper lower end). Feasible =
(a), (b) and score >= 0. Coordinate search from START, one parameter at a time, in this order: lq_weight, P
(= k_ref * f_c at fixed f_c = 0.2 Hz), observer_pole, hf_cutoff; each step keeps the value with the highest score
among those meeting (a) and (b) (within 0.5 points of the best, the current value is kept). Finally lpf_cutoff: the
lowest f_c (best-damped slow heave mode, docs/tuning.md) at the same P whose set is feasible. Then: P_crit of the
chosen set, robustness runs (gain margin, plant variations, other amplitudes and speeds, long-wave sines, flat road,
limit-cycle check) and the chosen set on the quarter car.

Results are printed and written to ``out/tune_vehicle.json``; the script says whether
ssp/vehicle/resources/controller_{front,mid}.ssv carry the chosen set.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tools.vehicle_runs import SIGNALS, Runner, case_road  # noqa: E402
from trailarm.constants import BASE_STEP, UNLIMITED, V_PAPER_HIGH, V_PAPER_LOW  # noqa: E402

V25, V70 = V_PAPER_LOW, V_PAPER_HIGH
#: [JL] paper cases: name -> (road kind, speed [m/s], stop time [s], road parameters) (cosim/report.py CASES)
CASES: dict[str, tuple[str, float, float, dict[str, Any]]] = {
    "bump_25": ("bump", V25, 8.0, {}),
    "ramp_25": ("ramp", V25, 9.0, {}),
    "sine_25": ("sine", V25, 12.0, {}),
    "sine_70": ("sine", V70, 12.0, {}),
}
#: inputs beyond the paper for constraint (e), ideal actuator
SEVERE: dict[str, tuple[str, float, float, dict[str, Any]]] = {
    "bump_h0.08": ("bump", V25, 8.0, {"h": 0.08}),
    "ramp_h0.10": ("ramp", V25, 9.0, {"h": 0.10}),
    "iso_D_50": ("iso", 50.0 / 3.6, 20.0, {"road_class": "D", "seed": 2}),
}
#: [JL] weighted-RMS reduction ranges [%] (control-spec §6)
PAPER_LOWER: dict[str, float] = {"bump_25": 46.71, "ramp_25": 39.41, "sine_25": 28.36, "sine_70": 48.57}
PAPER_UPPER: dict[str, float] = {"bump_25": 59.05, "ramp_25": 65.09, "sine_25": 54.87, "sine_70": 73.97}
TAU_LIMITED = 5.0e3  # N m, the "practical" actuator (plant-spec §4.2)
NYQUIST_UNSTABLE = 1.0e4  # N m: Nyquist-frequency torque amplitude of the 500 Hz limit cycle (nominal runs < 3e3)

# Selection rule constants (module docstring, docs/tuning.md).
GAIN_MARGIN = 4.0
BIAS = 0.05  # m/s^2
MIN_EXCESS = 10.0  # points above the paper's lower end
SEVERE_PEAK_MIN = -10.0  # %
TIE = 0.5  # points
START: dict[str, Any] = {"lq_weight": 1e-4, "P": 3.75, "observer_pole": 15.0, "hf_cutoff": 20.0, "lpf_cutoff": 0.2}
SEARCH: list[tuple[str, tuple[float, ...]]] = [
    ("lq_weight", (1e-4, 1e-3, 3e-3, 1e-2, 3e-2)),
    ("P", (2.5, 3.75, 5.0, 6.0)),
    ("observer_pole", (10.0, 15.0, 20.0, 30.0)),
    ("hf_cutoff", (20.0, 40.0)),
]
FC_CANDIDATES = (0.1, 0.15, 0.2)  # Hz, tried in this order at the chosen P (lowest feasible wins)


# --------------------------------------------------------------------------------------------------------------
# sets, evaluation, rule


def controller_set(point: dict[str, Any]) -> dict[str, Any]:
    """AlqController parameter overrides of a search point (P, lpf_cutoff -> k_ref = P / lpf_cutoff)."""
    return {"k_ref": round(point["P"] / point["lpf_cutoff"], 6), "lpf_cutoff": float(point["lpf_cutoff"]),
            "lq_weight": float(point["lq_weight"]), "observer_pole": float(point["observer_pole"]),
            "hf_cutoff": float(point["hf_cutoff"])}


def _key(point: dict[str, Any]) -> str:
    return json.dumps(controller_set(point), sort_keys=True)


def case_spec(case: tuple[str, float, float, dict[str, Any]], g: dict[str, Any] | None, tau_max: float = math.inf,
              **extra: Any) -> dict[str, Any]:
    kind, v, t_end, road = case
    spec: dict[str, Any] = {"kind": kind, "speed": v, "T": t_end, "road": road, "tau_max": tau_max, **extra}
    if g is None:
        spec["mode"] = "passive"
    else:
        spec["front"] = spec["mid"] = g
    return spec


def reduction(passive: dict[str, Any], active: dict[str, Any], key: str) -> float:
    """100 (passive - active) / passive [%]; -inf if a run failed."""
    if "error" in active or "error" in passive:
        return -math.inf
    return 100.0 * (passive[key] - active[key]) / passive[key]


def reductions(passive: dict[str, Any], active: dict[str, Any], peak: bool = False) -> list[float]:
    return [reduction(passive, active, s + ("_peak" if peak else "")) for s in SIGNALS]


def unstable(run: dict[str, Any]) -> bool:
    return "error" in run or run["tau_nyquist"] > NYQUIST_UNSTABLE


def passive_runs(runner: Runner) -> dict[str, dict[str, Any]]:
    items = [(f"passive|{n}", case_spec(c, None)) for n, c in {**CASES, **SEVERE}.items()]
    return {k.split("|")[1]: v for k, v in runner.map(items).items()}


def evaluate(runner: Runner, passive: dict[str, Any], points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Paper cases (ideal, 5 kN m) and severe inputs of each point; returns one result row per point."""
    items = []
    for pt in points:
        g, key = controller_set(pt), _key(pt)
        for n, c in CASES.items():
            items.append((f"{key}|{n}|ideal", case_spec(c, g)))
            items.append((f"{key}|{n}|5k", case_spec(c, g, TAU_LIMITED)))
        for n, c in SEVERE.items():
            items.append((f"{key}|{n}|ideal", case_spec(c, g)))
    runs = runner.map(items)
    rows = []
    for pt in points:
        key = _key(pt)
        row: dict[str, Any] = {"point": dict(pt), "set": controller_set(pt)}
        row["ideal"] = {n: reductions(passive[n], runs[f"{key}|{n}|ideal"]) for n in CASES}
        row["ideal_peak"] = {n: reductions(passive[n], runs[f"{key}|{n}|ideal"], peak=True) for n in CASES}
        row["5k"] = {n: reductions(passive[n], runs[f"{key}|{n}|5k"]) for n in CASES}
        row["5k_peak"] = {n: reductions(passive[n], runs[f"{key}|{n}|5k"], peak=True) for n in CASES}
        row["severe_peak"] = {n: reductions(passive[n], runs[f"{key}|{n}|ideal"], peak=True) for n in SEVERE}
        row["severe"] = {n: reductions(passive[n], runs[f"{key}|{n}|ideal"]) for n in SEVERE}
        row["unstable"] = any(unstable(runs[f"{key}|{n}|{a}"]) for n in CASES for a in ("ideal", "5k"))
        row["tau_max_kNm"] = max(runs[f"{key}|{n}|ideal"].get("tau_max", math.inf) for n in CASES) / 1e3
        row["excess"] = min(min(row["ideal"][n]) - PAPER_LOWER[n] for n in CASES)
        rows.append(row)
    return rows


def reference_figures(k_ref: float, lpf_cutoff: float, r_init: float = 0.45, r_min: float = 0.25,
                      r_max: float = 0.70, acc_scale: float = 1.5) -> dict[str, float]:
    """Analytic figures of the eq (4) law in its linear range with the arm tracking r tightly (docs/tuning.md).

    Hull height = road + c (r - r_i), c = L_a cos(a0) (hull height per rad of arm angle); r - r_i = -k' LPF(z''),
    k' = k span / a_s, so T(s) = z/z_road = (s + w_c) / (D s^2 + s + w_c), D = c k' w_c. Returns the peak |T(jw)|
    and its frequency, |T| at 0.5 Hz and 1.4 Hz (the sines at 25 and 70 km/h), the slow-mode damping ratio
    1 / (2 sqrt(D w_c)), the reference shift of a BIAS accelerometer offset (= k' BIAS) and the half-span.
    """
    import numpy as np

    from trailarm.plant.params import ArmParams

    arm = ArmParams()
    c = arm.L_a * math.cos(arm.a0)
    span = min(r_max - r_init, r_init - r_min)
    kp = k_ref * span / acc_scale
    wc = 2.0 * math.pi * lpf_cutoff
    d = c * kp * wc

    def mag(w):
        s = 1j * w
        return np.abs((s + wc) / (d * s * s + s + wc))

    w = np.logspace(-2.5, 2.0, 6000)
    m = mag(w)
    i = int(np.argmax(m))
    return {"peak_T": float(m[i]), "peak_f": float(w[i] / (2.0 * math.pi)),
            "T_0.5Hz": float(mag(np.array(math.pi))), "T_1.4Hz": float(mag(np.array(2.8 * math.pi))),
            "zeta": 1.0 / (2.0 * math.sqrt(d * wc)), "bias_shift_rad": kp * BIAS, "span_rad": span}


def score(row: dict[str, Any]) -> float:
    """Smallest slack of constraints (c)-(e) in percentage points (module docstring)."""
    return min(row["excess"] - MIN_EXCESS,
               min(min(v) for v in row["5k"].values()),
               min(min(v) for v in row["5k_peak"].values()),
               min(min(v) for v in row["severe_peak"].values()) - SEVERE_PEAK_MIN)


def hard_limits(row: dict[str, Any], p_crit: float) -> list[str]:
    """Violated hard limits (a) gain margin / stability and (b) bias sensitivity (empty = both met)."""
    pt = row["point"]
    bad = []
    if p_crit / pt["P"] < GAIN_MARGIN or row["unstable"]:
        bad.append("a")
    fig = reference_figures(row["set"]["k_ref"], pt["lpf_cutoff"])
    if fig["bias_shift_rad"] > fig["span_rad"] + 1e-12:
        bad.append("b")
    return bad


def feasibility(row: dict[str, Any], p_crit: float) -> list[str]:
    """Violated constraints (a)-(e) of the selection rule (empty = feasible)."""
    bad = hard_limits(row, p_crit)
    if row["excess"] < MIN_EXCESS:
        bad.append("c")
    if min(min(v) for v in row["5k"].values()) <= 0.0 or min(min(v) for v in row["5k_peak"].values()) <= 0.0:
        bad.append("d")
    if min(min(v) for v in row["severe_peak"].values()) < SEVERE_PEAK_MIN:
        bad.append("e")
    return bad


def critical_p(runner: Runner, points: dict[str, dict[str, Any]], lo: float = 1.0, hi: float = 1000.0,
               tol: float = 1.05) -> dict[str, float]:
    """Bisection (geometric) of the critical P = k_ref * lpf_cutoff of each point (bump 3 s, all channels)."""
    bounds = {name: [lo, hi] for name in points}
    while any(b[1] / b[0] > tol for b in bounds.values()):
        items = []
        for name, pt in points.items():
            b = bounds[name]
            if b[1] / b[0] > tol:
                p = math.sqrt(b[0] * b[1])
                items.append((f"pcrit|{name}|{p!r}", case_spec(("bump", V25, 3.0, {}), controller_set({**pt, "P": p}))))
        for key, run in runner.map(items).items():
            _, name, p_text = key.split("|")
            bounds[name][1 if unstable(run) else 0] = float(p_text)
    return {name: math.sqrt(b[0] * b[1]) for name, b in bounds.items()}


def fmt(vals: list[float]) -> str:
    return "/".join(f"{v:4.0f}" for v in vals)


def log(msg: str = "") -> None:
    print(msg, flush=True)


def log_row(row: dict[str, Any], p_crit: float, tag: str = "") -> None:
    pt = row["point"]
    bad = feasibility(row, p_crit)
    log(f"   {tag:>6s} lam {pt['lq_weight']:<6g} P {pt['P']:<4g} obs {pt['observer_pole']:<4g} "
        f"hf {pt['hf_cutoff']:<4g} fc {pt['lpf_cutoff']:<4g} k {row['set']['k_ref']:<6.4g}| "
        + " ".join(fmt(row["ideal"][n]) for n in CASES)
        + " | 5k " + " ".join(f"{min(row['5k'][n]):3.0f}" for n in CASES)
        + " pk " + " ".join(f"{min(row['5k_peak'][n]):3.0f}" for n in CASES)
        + " | sev pk " + " ".join(f"{min(row['severe_peak'][n]):4.0f}" for n in SEVERE)
        + f" | excess {row['excess']:5.1f} score {score(row):6.1f} " + ("ok" if not bad else "fails " + ",".join(bad)))


# --------------------------------------------------------------------------------------------------------------
# stages


def search(runner: Runner, passive: dict[str, Any]
           ) -> tuple[dict[str, Any], list[dict[str, Any]], dict[float, float]]:
    """The coordinate search of the module docstring; returns the chosen row, all rows and P_crit per lq_weight."""
    lams = SEARCH[0][1]
    pc_points = {f"{lam:g}": {**START, "lq_weight": lam} for lam in lams}
    p_crit = {float(k): v for k, v in critical_p(runner, pc_points).items()}
    for lam, val in p_crit.items():
        log(f"   P_crit(lq_weight = {lam:g}) = {val:.1f} Hz (observer_pole 15, hf_cutoff 20)")
    current = dict(START)
    all_rows: list[dict[str, Any]] = []
    best_row: dict[str, Any] | None = None
    for name, values in SEARCH:
        log(f"   -- {name}")
        pts = [{**current, name: v} for v in values]
        rows = evaluate(runner, passive, pts)
        all_rows += rows
        for r in rows:
            log_row(r, _pc(p_crit, r["point"]), "*" if r["point"] == current else "")
        allowed = [r for r in rows if not hard_limits(r, _pc(p_crit, r["point"]))]
        if not allowed:
            log(f"   no {name} meets (a) and (b): keep {current[name]}")
            best_row = next(r for r in rows if r["point"] == current)
            continue
        top = max(score(r) for r in allowed)
        cur = next((r for r in allowed if r["point"] == current), None)
        best_row = cur if cur is not None and score(cur) >= top - TIE else max(allowed, key=score)
        current = dict(best_row["point"])
        log(f"   -> {name} = {current[name]:g}")
    log("   -- lpf_cutoff (lowest feasible at the chosen P)")
    rows = evaluate(runner, passive, [{**current, "lpf_cutoff": fc} for fc in FC_CANDIDATES])
    all_rows += rows
    for r in rows:
        log_row(r, _pc(p_crit, r["point"]))
    feasible = [r for r in rows if not feasibility(r, _pc(p_crit, r["point"]))]
    if feasible:
        best_row = min(feasible, key=lambda r: r["point"]["lpf_cutoff"])
    if best_row is None:
        raise SystemExit("the search evaluated no point")
    log(f"   -> lpf_cutoff = {best_row['point']['lpf_cutoff']:g}")
    return best_row, all_rows, p_crit


def _pc(p_crit: dict[float, float], pt: dict[str, Any]) -> float:
    """P_crit of a point: bisected per lq_weight at hf_cutoff 20; scaled by the guard's Nyquist gain otherwise."""
    base = p_crit.get(float(pt["lq_weight"]))
    if base is None:
        return math.inf
    a20 = 1.0 - math.exp(-2.0 * math.pi * 20.0e-3)
    hf = float(pt["hf_cutoff"])
    a = 1.0 - math.exp(-2.0 * math.pi * hf * BASE_STEP) if math.isfinite(hf) and hf < UNLIMITED else 1.0
    return base * (a20 / (2.0 - a20)) / (a / (2.0 - a))  # |H_guard(z = -1)| = a / (2 - a)


def robustness(runner: Runner, chosen: dict[str, Any], full: bool) -> list[dict[str, Any]]:
    """Robustness runs of the chosen point: (name, case, with 5 kN m too) -> reductions, arm, torque, tails."""
    pt = chosen["point"]
    g = controller_set(pt)
    tests: list[tuple[str, tuple[str, float, float, dict[str, Any]], dict[str, Any], dict[str, Any], bool]] = []
    for mult in (2.0, 4.0):
        gm = {**g, "k_ref": mult * g["k_ref"]}
        for n in (("bump_25", "sine_25", "sine_70", "ramp_25") if full else ("bump_25", "sine_25")):
            tests.append((f"k_ref x{mult:g} {n}", CASES[n], gm, {}, False))
    plants = {"m_total -20 %": {"m_total": 12800.0}, "m_total +20 %": {"m_total": 19200.0},
              "I_yy -30 %": {"I_yy": 4.2e4}, "I_yy +30 %": {"I_yy": 7.8e4},
              "k_t -30 %": {"tyre": {"k_t": 4.9e5}}, "k_t +30 %": {"tyre": {"k_t": 9.1e5}},
              "orifice x0.5": {"strut": {"c2_bump": 7.5e3, "c2_reb": 1.75e4}},
              "orifice x2": {"strut": {"c2_bump": 3.0e4, "c2_reb": 7.0e4}}}
    for pname, plant in plants.items():
        for n in ("bump_25", "sine_25", "sine_70") if full else ("bump_25",):
            tests.append((f"{pname} {n}", CASES[n], g, {"plant": plant}, n == "bump_25"))
    roads: dict[str, tuple[str, float, float, dict[str, Any]]] = {
        "bump h=0.12": ("bump", V25, 8.0, {"h": 0.12}), "dip h=-0.08": ("bump", V25, 8.0, {"h": -0.08}),
        "ramp down h=-0.04": ("ramp", V25, 12.0, {"h": -0.04}), "ramp h=0.04 20 s": ("ramp", V25, 20.0, {}),
        "sine h=0.10 25 km/h": ("sine", V25, 12.0, {"h": 0.10}),
        "bump 50 km/h": ("bump", 50 / 3.6, 8.0, {}), "bump 70 km/h": ("bump", V70, 8.0, {}),
        "sine 40 km/h": ("sine", 40 / 3.6, 12.0, {}),
        "sine 0.25 Hz 25 km/h": ("sine", V25, 20.0, {"period": 4.0}),
        "sine 0.1 Hz 25 km/h": ("sine", V25, 30.0, {"period": 10.0}),
        "ISO 8608 C 25 km/h": ("iso", V25, 20.0, {"road_class": "C", "seed": 1}),
        "flat road 20 s": ("flat", V25, 20.0, {}),
    }
    if full:
        roads.update({"bump h=0.08 50 km/h": ("bump", 50 / 3.6, 8.0, {"h": 0.08}),
                      "sine 50 km/h": ("sine", 50 / 3.6, 12.0, {}),
                      "sine 0.15 Hz 25 km/h": ("sine", V25, 27.0, {"period": 20.0 / 3.0}),
                      "ISO 8608 D 25 km/h": ("iso", V25, 20.0, {"road_class": "D", "seed": 3}),
                      "ISO 8608 C 70 km/h": ("iso", V70, 20.0, {"road_class": "C", "seed": 4})})
    for rname, case in roads.items():
        tests.append((rname, case, g, {}, case[0] in ("bump", "ramp", "sine")))
    items = []
    for name, case, gg, extra, limited in tests:
        items.append((f"rob|{name}|passive", case_spec(case, None, **extra)))
        items.append((f"rob|{name}|ideal", case_spec(case, gg, **extra)))
        if limited:
            items.append((f"rob|{name}|5k", case_spec(case, gg, TAU_LIMITED, **extra)))
    runs = runner.map(items)
    rows = []
    for name, _case, _g, _extra, limited in tests:
        p = runs[f"rob|{name}|passive"]
        for act in ("ideal", "5k") if limited else ("ideal",):
            a = runs[f"rob|{name}|{act}"]
            row: dict[str, Any] = {"test": name, "actuator": act, "error": a.get("error") or p.get("error")}
            if not row["error"]:
                flat = p["heave"] < 1e-9  # flat road: both runs stay at rest
                row.update({"rms_red": None if flat else reductions(p, a), "rms": [a[s] for s in SIGNALS],
                            "peak_red": None if flat else reductions(p, a, peak=True),
                            "arm": (a["arm_min"], a["arm_max"]), "arm_passive": (p["arm_min"], p["arm_max"]),
                            "tau_max_kNm": a["tau_max"] / 1e3, "tau_nyquist": a["tau_nyquist"],
                            "tau_tail_kNm": a["tau_tail"] / 1e3, "arm_tail_pp": a["arm_tail_pp"],
                            "arm_tail_pp_passive": p["arm_tail_pp"],
                            "heave_mm": (1e3 * a["heave_min"], 1e3 * a["heave_max"]),
                            "heave_passive_mm": (1e3 * p["heave_min"], 1e3 * p["heave_max"]), "unstable": unstable(a)})
            rows.append(row)
    return rows


def variations(runner: Runner, passive: dict[str, Any], chosen: dict[str, Any]) -> list[dict[str, Any]]:
    """One-at-a-time table around the chosen point (incl. the old defaults k 1 / 2 Hz / lambda 1e-4 / obs 30)."""
    pt = chosen["point"]
    pts = {"chosen": pt}
    for name, vals in (("lq_weight", (3e-3, 3e-2)), ("P", (4.25, 6.0)), ("observer_pole", (10.0, 20.0, 30.0)),
                       ("hf_cutoff", (40.0,)), ("lpf_cutoff", (0.3, 0.5))):
        for v in vals:
            pts[f"{name}={v:g}"] = {**pt, name: v}
    pts["old defaults (k 1, 2 Hz)"] = {"lq_weight": 1e-4, "P": 2.0, "observer_pole": 30.0, "hf_cutoff": 20.0,
                                       "lpf_cutoff": 2.0}
    rows = evaluate(runner, passive, list(pts.values()))
    for name, r in zip(pts, rows, strict=True):
        r["variant"] = name
    return rows


def quarter_car(chosen: dict[str, Any]) -> list[dict[str, Any]]:
    """The chosen set and the AlqParams defaults on the nonlinear quarter car (body acceleration, Wk RMS)."""
    import numpy as np

    from trailarm.controller.channel import AlqChannel
    from trailarm.controller.params import AlqParams
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.study.inprocess import QuarterCarLoop, n_steps_of
    from trailarm.study.ride import ride_metrics

    def loop(road: Any, t_end: float, tau_max: float, mode: str, **kw: Any) -> tuple[Any, Any]:
        """The closed loop with the measured torque; the samples before each step (t_0 .. t_N-1)."""
        qc = QuarterCar(QuarterCarParams(tau_max=tau_max), road=road, n_sub=1)
        ch = AlqChannel(AlqParams(mode=mode, tau_max=tau_max, **kw))
        cols = QuarterCarLoop(qc, ch, measured=True).run(n_steps_of(t_end), BASE_STEP,
                                                          ["plant.acc_body", "plant.arm_angle"])
        return cols["plant.acc_body"][:-1], cols["plant.arm_angle"][:-1]

    sets = {"AlqParams defaults": {}, "vehicle set": controller_set(chosen["point"])}
    rows = []
    for n, (kind, v, t_end, road_kw) in CASES.items():
        road = case_road(kind, v, road_kw)
        p, _ = loop(road, t_end, math.inf, "passive")
        wp = ride_metrics(p, 1000.0, "Wk")["weighted_rms"]
        for tau_max in (math.inf, TAU_LIMITED):
            for name, kw in sets.items():
                a, arm = loop(road, t_end, tau_max, "alq", **kw)
                wa = ride_metrics(a, 1000.0, "Wk")["weighted_rms"]
                rows.append({"case": n, "tau_max": tau_max, "set": name, "wk_red": 100.0 * (wp - wa) / wp,
                             "peak_red": 100.0 * (1.0 - float(np.abs(a).max() / np.abs(p).max())),
                             "arm": (float(arm.min()), float(arm.max()))})
    return rows


def ssv_matches(g: dict[str, Any]) -> bool:
    """Whether ssp/vehicle/resources/controller_{front,mid}.ssv carry the set ``g``."""
    from trailarm.study.inprocess import source_values

    sets = [source_values("vehicle", comp) for comp in ("ctrl_FL", "ctrl_ML")]  # controller_front/mid.ssv
    return all(abs(float(values[name]) - float(v)) <= 1e-9 * max(1.0, abs(v)) if name in values else False
               for values in sets for name, v in g.items())


# --------------------------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--json", type=Path, default=REPO / "out" / "tune_vehicle.json", help="result file")
    ap.add_argument("--full", action="store_true", help="add the one-at-a-time table and extended robustness")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    runner = Runner(args.workers)
    result: dict[str, Any] = {"rules": {"gain_margin": GAIN_MARGIN, "bias_m_s2": BIAS, "min_excess_pts": MIN_EXCESS,
                                        "severe_peak_min_pct": SEVERE_PEAK_MIN, "start": START,
                                        "search": SEARCH, "fc_candidates": FC_CANDIDATES}}
    try:
        log("1. passive runs: weighted RMS heave / pitch / driver")
        passive = passive_runs(runner)
        for n, p in passive.items():
            log(f"   {n:11s} {p['heave']:.4f} / {p['pitch']:.4f} / {p['driver']:.4f}")
        result["passive"] = passive

        log("2. coordinate search (ideal reductions heave/pitch/driver per case | 5 kN m worst RMS, worst peak | "
            "severe worst peak)")
        chosen, rows, p_crit = search(runner, passive)
        result["search_rows"] = rows
        result["P_crit_by_lq_weight"] = p_crit
        g = controller_set(chosen["point"])
        pc = critical_p(runner, {"chosen": chosen["point"]})["chosen"]
        fig = reference_figures(g["k_ref"], g["lpf_cutoff"])
        log(f"   chosen: {g}")
        log(f"   P = {chosen['point']['P']:g} Hz, P_crit = {pc:.1f} Hz (gain margin {pc / chosen['point']['P']:.1f}); "
            f"slow heave mode zeta = {fig['zeta']:.2f}, peak |T| = {fig['peak_T']:.2f} at {fig['peak_f']:.2f} Hz; "
            f"bias shift {fig['bias_shift_rad']:.3f} rad")
        result["chosen"] = {"set": g, "point": chosen["point"], "P_crit": pc, "figures": fig, "row": chosen}

        log("3. robustness of the chosen set: RMS reductions h/p/d, peak reductions h/p/d, arm range (passive), "
            "max |tau|, 500 Hz torque, last 2 s: max |tau|, arm p-p (passive)")
        rob = robustness(runner, chosen, args.full)
        for r in rob:
            if r["error"]:
                log(f"   {r['test']:26s} {r['actuator']:5s} ERROR {r['error']}")
                continue
            red = "RMS " + ("/".join(f"{x:.4f}" for x in r["rms"]) if r["rms_red"] is None else fmt(r["rms_red"]))
            pk = "" if r["peak_red"] is None else " pk " + fmt(r["peak_red"])
            log(f"   {r['test']:26s} {r['actuator']:5s} {red}{pk}  arm [{r['arm'][0]:.3f},{r['arm'][1]:.3f}] "
                f"([{r['arm_passive'][0]:.3f},{r['arm_passive'][1]:.3f}]) tau {r['tau_max_kNm']:5.1f} "
                f"nyq {r['tau_nyquist']:6.0f} tail {r['tau_tail_kNm']:5.2f} kN m {r['arm_tail_pp']:.4f} "
                f"({r['arm_tail_pp_passive']:.4f}) rad" + ("  UNSTABLE" if r["unstable"] else ""))
        result["robustness"] = rob

        if args.full:
            log("4. one-at-a-time variations around the chosen set")
            var = variations(runner, passive, chosen)
            for r in var:
                log_row(r, _pc(p_crit, r["point"]), r["variant"][:6])
                log(f"          {r['variant']}")
            result["variations"] = var

        log("5. quarter car (plant-spec §2): Wk body-acceleration RMS reduction, peak reduction [%]")
        qc = quarter_car(chosen)
        for r in qc:
            log(f"   {r['case']:8s} tau_max {r['tau_max']:>6g} {r['set']:18s} {r['wk_red']:6.1f} {r['peak_red']:6.1f}  "
                f"arm [{r['arm'][0]:.3f}, {r['arm'][1]:.3f}]")
        result["quarter_car"] = qc
    finally:
        runner.close()
    match = ssv_matches(g)
    log(f"ssp/vehicle/resources/controller_{{front,mid}}.ssv carry the chosen set: {'yes' if match else 'NO'}")
    result["ssv_matches"] = match
    result["wall_time_s"] = time.perf_counter() - t0
    result["runs"] = runner.n_runs
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1, default=float))
    where = args.json.relative_to(REPO) if args.json.is_relative_to(REPO) else args.json
    log(f"{runner.n_runs} runs in {result['wall_time_s']:.0f} s; wrote {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
