"""The paper's question end to end: every road case, passive vs ALQ, through ``build/ssp/vehicle.ssp`` and our master.

Cases (control-spec §5.1, §6): bump (eq. 11) and limited ramp (eq. 12) at 25 km/h, sinusoid (eq. 13) at 25 and
70 km/h, each with an ideal actuator and with ``tau_max = 5 kN.m``. The roads are the fixed spatial profiles that
eqs. 11-13 describe at 25 km/h (``road_mode = space``; identical to the time definition at 25 km/h, and the reading
consistent with the paper's larger gains at 70 km/h, control-spec §5.1). Passive = the same SSP with every
controller in ``mode = passive`` (zero torque). One controller parameter set for every case, plant defaults unchanged.

Ride metrics (control-spec §4): heave, driver and crew vertical accelerations weighted with Wk (k = 1), pitch with We
(k = 0.40 m/rad); weighted RMS over the whole run (eq. 10), weighted and unweighted peak, VDV, MTVV; reductions
``100 (passive - active) / passive``.

Writes ``out/ride_report.json``, one CSV per run (raw, unweighted signals) in ``out/runs/`` and PNG plots in
``out/plots/``.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time as _time
from pathlib import Path

import numpy as np

from trailarm.study.cases import (  # noqa: F401
    ACTUATOR_REALISM,
    ACTUATORS,
    CASES,
    CORNERS,
    PAPER_ACTUATORS,
    SIGNALS,
    V25,
    V70,
    Case,
    run_parameters,
)
from trailarm.study.errors import MissingInputError, RunFailedError, UsageError
from trailarm.study.paths import BUILD, REPO
from trailarm.study.systems import preferred
from trailarm.version import revision

VEHICLE_SSP = preferred(BUILD / "ssp" / "vehicle.ssp")  # vehicle_all_native.ssp when built (study/systems.py)

METRICS = ("weighted_rms", "peak_weighted", "peak", "vdv", "mtvv")
MODES = ("passive", "alq")
#: the stability probe of each actuator column (issue 18): the report's ALQ on a 5 mm bump at 25 km/h (a small,
#: transient input), 8 s; the loop settles when the torque RMS over the last TAIL_S is at most PROBE_SETTLED of the
#: peak torque (stable loops: <= 2 %; a limit cycle bounded only by the actuator's limits: 60-80 %)
PROBE = Case("probe_bump_h005_v25", "bump", V25, 8.0, "stability probe: bump h = 0.005 m, 25 km/h",
             (math.nan, math.nan))
PROBE_H = 0.005
PROBE_SETTLED = 0.10
#: end window of a run for the torque that remains [s]
TAIL_S = 2.0
#: the actuators of the report's swap (the Exudyn plant costs ~1 s of CPU per simulated second; the nominal real
#: actuator on the Exudyn plant: ``python -m trailarm.study.swap --actuator nominal_real``, docs/plants.md)
SWAP_ACTUATORS = PAPER_ACTUATORS

#: recorded vehicle outputs (column name in the run CSV = the vehicle output name)
VEHICLE_COLUMNS = (
    ["acc_heave", "acc_pitch", "acc_roll", "acc_driver", "acc_crew", "acc_hull_mid", "heave", "pitch", "roll",
     "driver_z", "crew_z"]
    + [f"a_{c}" for c in CORNERS]
    + [f"tau_app_{c}" for c in CORNERS]
    + [f"defl_{c}" for c in ("FL", "FR", "ML", "MR", "RL", "RR")]
    + [f"tyre_{c}" for c in ("FL", "FR", "ML", "MR", "RL", "RR")]
    + [f"road_{c}" for c in ("FL", "ML", "RL")]
)
#: recorded controller outputs -> column name prefix (column = prefix_<corner>)
CONTROLLER_COLUMNS = {"reference": "ref", "tau_cmd": "tau_cmd", "theta_hat_b0": "theta_b0",
                      "theta_hat_a1": "theta_a1", "theta_hat_a0": "theta_a0"}


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """One header row (``time`` first), full float precision; written to a temporary file, then renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    tmp = path.with_suffix(".csv.partial")
    np.savetxt(tmp, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    os.replace(tmp, path)


def _relative(path: str) -> str:
    p = Path(path).resolve()
    try:
        return str(p.relative_to(REPO))
    except ValueError:
        return str(p)


def run_all(cases: list[str], actuators: list[str], out_dir: Path, workers: int | None = None,
            progress: bool = True, params: dict[str, object] | None = None) -> list[dict]:
    """Run every (case, actuator, mode) through the sweep engine (:class:`trailarm.study.sweep.Engine`: a Dask
    LocalCluster of one-thread workers, each with a runner process that keeps the unpacked SSP and FMUs; pythonfmu
    FMUs share one interpreter per process, fmi-notes §1.3); ``params`` (user overrides) win over the case's own."""
    from trailarm.study.sweep import Engine, file_sha256

    keys = [(c, a, m) for c in cases for a in actuators for m in MODES]
    names = [f"vehicle.{v}" for v in VEHICLE_COLUMNS] + [f"ctrl_{c}.{v}" for v in CONTROLLER_COLUMNS for c in CORNERS]
    sha = file_sha256(VEHICLE_SSP)
    jobs = [{"run_id": f"{c}-{a}-{m}", "ssp_path": str(VEHICLE_SSP), "ssp_sha": sha, "stop_time": CASES[c].stop_time,
             "params": {**run_parameters(CASES[c], a, m), **(params or {})}, "metrics": [], "record": names,
             "timeout": None} for c, a, m in keys]
    # the stability probe of every actuator column (same system, same parameters, a 5 mm bump): does the loop settle?
    keys += [(PROBE.name, a, "alq") for a in actuators]
    jobs += [{"run_id": f"{PROBE.name}-{a}-alq", "ssp_path": str(VEHICLE_SSP), "ssp_sha": sha,
              "stop_time": PROBE.stop_time,
              "params": {**run_parameters(PROBE, a, "alq"), "vehicle.road_h": PROBE_H, **(params or {})},
              "metrics": [], "record": [f"vehicle.tau_app_{c}" for c in CORNERS], "timeout": None}
             for a in actuators]
    workers = workers or min(len(jobs), os.cpu_count() or 1, 2)
    results: list[dict | None] = [None] * len(jobs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="runs", unit="run", file=sys.stderr, leave=False)

    def on_result(i: int, result: dict) -> None:
        c, a, m = keys[i]
        if result.get("status") != "completed":
            raise RunFailedError(f"run {c}/{a}/{m} {result.get('status')}: {result.get('error')}")
        results[i] = _probe_result(a, result) if c == PROBE.name else _case_result(c, a, m, out_dir, result)
        if bar is not None:
            bar.update(1)

    try:
        with Engine(workers=workers) as engine:
            engine.map(jobs, on_result)
    finally:
        if bar is not None:
            bar.close()
    return [r for r in results if r is not None]  # on_result fills every slot or raises


def _tail_rms(columns: dict, step_size: float) -> float:
    """RMS of the applied torque over the last :data:`TAIL_S` of a run, largest arm [N m]."""
    n = max(1, int(round(TAIL_S / step_size)))
    return float(max(np.sqrt(np.mean(np.asarray(columns[f"tau_app_{c}"])[-n:] ** 2)) for c in CORNERS))


def _probe_result(actuator: str, result: dict) -> dict:
    """The stability probe's verdict from its engine result (module constants :data:`PROBE`)."""
    data = result["series"]["data"]
    cols = {f"tau_app_{c}": np.asarray(data[f"vehicle.tau_app_{c}"], dtype=float) for c in CORNERS}
    tail = _tail_rms(cols, float(result["step_size"]))
    peak = float(max(np.max(np.abs(v)) for v in cols.values()))
    return {"case": PROBE.name, "actuator": actuator, "mode": "alq", "probe": {
        "settles": bool(tail <= PROBE_SETTLED * peak), "tail_tau_rms": tail, "max_abs_tau": peak,
        "road": {"kind": PROBE.road_kind, "h": PROBE_H, "speed": PROBE.speed}, "stop_time": PROBE.stop_time}}


def _case_result(case_name: str, actuator: str, mode: str, out_dir: Path, result: dict) -> dict:
    """One run's CSV, metrics and summary from an engine result (recorded series, run metadata)."""
    from trailarm.study.ride import ride_metrics

    case = CASES[case_name]
    series = result["series"]
    columns = {"time": series["time"]}
    for v in VEHICLE_COLUMNS:
        columns[v] = series["data"][f"vehicle.{v}"]
    for v, prefix in CONTROLLER_COLUMNS.items():
        for c in CORNERS:
            columns[f"{prefix}_{c}"] = series["data"][f"ctrl_{c}.{v}"]
    csv = Path(out_dir) / "runs" / f"{case_name}_{actuator}_{mode}.csv"
    write_csv(csv, columns)
    fs = 1.0 / float(result["step_size"])
    metrics = {sig: ride_metrics(columns[out], fs, w, k=k) for sig, (out, w, k) in SIGNALS.items()}
    summary = {
        "max_abs_tau_app": float(max(np.max(np.abs(columns[f"tau_app_{c}"])) for c in CORNERS)),
        "arm_min": float(min(np.min(columns[f"a_{c}"]) for c in CORNERS)),
        "arm_max": float(max(np.max(columns[f"a_{c}"]) for c in CORNERS)),
        "min_tyre_load": float(min(np.min(columns[f"tyre_{c}"]) for c in ("FL", "FR", "ML", "MR", "RL", "RR"))),
        "tail_tau_rms": _tail_rms(columns, float(result["step_size"])),
        "wall_time_s": float(result["wall_time"]),
        "real_time_factor": float(result.get("real_time_factor") or math.nan),
        "step_size": float(result["step_size"]),
        "algorithm": result.get("algorithm"),
        "stop_time": case.stop_time,
    }
    return {"case": case_name, "actuator": actuator, "mode": mode, "csv": str(csv), "metrics": metrics,
            "summary": summary}


def assemble(results: list[dict]) -> dict:
    """The ride_report.json structure (issue #5): cases -> actuator -> signal -> metric -> passive/active/%."""
    from trailarm.study.ride import reduction_pct

    probes = [r for r in results if "probe" in r]
    by_key = {(r["case"], r["actuator"], r["mode"]): r for r in results if "probe" not in r}
    acts = list(dict.fromkeys([a for _, a, _ in by_key] + [r["actuator"] for r in probes]))
    report: dict = {"revision": revision(), "cases": {}, "runs": {}, "summary": {}, "paper": {},
                    "settings": {"road_mode": "space", "road_h_m": 0.04, "rms_window": "whole run",
                                 "weightings": {s: {"weighting": w, "k": k} for s, (_, w, k) in SIGNALS.items()},
                                 "ssp": _relative(str(VEHICLE_SSP))},
                    "actuators": {a: {"tau_max": ACTUATORS[a], **ACTUATOR_REALISM[a]} for a in acts},
                    "stability": {r["actuator"]: r["probe"] for r in probes}}
    for (case, actuator, mode), r in by_key.items():
        if mode != "passive" or (case, actuator, "alq") not in by_key:
            continue
        active = by_key[(case, actuator, "alq")]
        block = report["cases"].setdefault(case, {}).setdefault(actuator, {})
        for sig in SIGNALS:
            block[sig] = {}
            for metric in METRICS:
                p, a = r["metrics"][sig][metric], active["metrics"][sig][metric]
                block[sig][metric] = {"passive": p, "active": a, "reduction_pct": reduction_pct(p, a)}
        report["runs"].setdefault(case, {})[actuator] = {"passive": _relative(r["csv"]),
                                                        "alq": _relative(active["csv"])}
        report["summary"].setdefault(case, {})[actuator] = {"passive": r["summary"], "alq": active["summary"]}
        c = CASES[case]
        report["paper"][case] = {"title": c.title, "figures": c.figure, "rms_reduction_pct": list(c.paper_rms),
                                 "peak_reduction_pct": list(c.paper_peak) if c.paper_peak else None}
    return report


def actuator_text(actuator: str) -> str:
    """``nominal real (5 kN.m, lag 15 ms, rate 200 kN.m/s, delay 1 ms)``: the name and what it sets."""
    tau = ACTUATORS[actuator]
    parts = [] if tau >= 1e29 else [f"{tau / 1e3:g} kN.m"]
    r = ACTUATOR_REALISM[actuator]
    if "actuator_lag" in r:
        parts.append(f"lag {r['actuator_lag'] * 1e3:g} ms")
    if "actuator_rate_max" in r:
        parts.append(f"rate {r['actuator_rate_max'] / 1e3:g} kN.m/s")
    if "actuator_delay" in r:
        parts.append(f"delay {r['actuator_delay'] * 1e3:g} ms")
    name = actuator.replace("_", " ")
    return f"{name} ({', '.join(parts)})" if r else name


def loop_text(report: dict, actuator: str) -> str:
    """The stability probe's verdict of an actuator column, one line ('' without a probe)."""
    p = report.get("stability", {}).get(actuator)
    if p is None:
        return ""
    if p["settles"]:
        return (f"loop: settles (probe: 5 mm bump, 25 km/h: torque RMS of the last {TAIL_S:g} s = "
                f"{p['tail_tau_rms']:.0f} N.m, {100 * p['tail_tau_rms'] / max(p['max_abs_tau'], 1e-300):.0f} % of "
                f"its peak)")
    return (f"!! loop UNSTABLE with this actuator: the torque does not settle after a 5 mm bump (limit cycle, "
            f"torque RMS of the last {TAIL_S:g} s = {p['tail_tau_rms']:.0f} N.m = "
            f"{100 * p['tail_tau_rms'] / max(p['max_abs_tau'], 1e-300):.0f} % of its peak; bounded only by the "
            f"actuator's limits)")


def format_table(report: dict, case: str, actuator: str) -> str:
    """The paper-style table of one case (Figs. 12/18/22/25): weighted RMS and peaks, passive vs ALQ."""
    block = report["cases"][case][actuator]
    c = CASES[case]
    lines = [f"{c.title} -- actuator: {actuator_text(actuator)}  ([JL] {c.figure})"]
    if loop_text(report, actuator).startswith("!!"):
        lines.append(loop_text(report, actuator))
    head = f"{'signal':8s} {'metric':14s} {'passive':>10s} {'ALQ':>10s} {'reduction':>10s}"
    lines += [head, "-" * len(head)]
    units = {"heave": "m/s2", "pitch": "m/s2*", "driver": "m/s2", "crew": "m/s2"}
    for sig in SIGNALS:
        for metric in ("weighted_rms", "peak_weighted", "peak", "vdv", "mtvv"):
            v = block[sig][metric]
            lines.append(f"{sig:8s} {metric:14s} {v['passive']:10.4f} {v['active']:10.4f} {v['reduction_pct']:9.1f}%")
    rms = [block[s]["weighted_rms"]["reduction_pct"] for s in ("heave", "pitch", "driver")]
    lines.append(f"weighted-RMS reduction heave/pitch/driver: {min(rms):.1f} % .. {max(rms):.1f} %   "
                 f"[JL]: {c.paper_rms[0]:.2f} % .. {c.paper_rms[1]:.2f} %")
    if c.paper_peak:
        pk = [block[s]["peak"]["reduction_pct"] for s in ("heave", "pitch", "driver", "crew")]
        lines.append(f"peak reduction heave/pitch/driver/crew: {min(pk):.1f} % .. {max(pk):.1f} %   "
                     f"[JL]: {c.paper_peak[0]:.2f} % .. {c.paper_peak[1]:.2f} %")
    s = report["summary"][case][actuator]["alq"]
    lines.append(f"ALQ: max |tau| {s['max_abs_tau_app'] / 1e3:.2f} kN.m, "
                 f"arm angle {s['arm_min']:.3f}..{s['arm_max']:.3f} rad, "
                 f"min tyre load {s['min_tyre_load'] / 1e3:.1f} kN, {s['real_time_factor']:.1f}x real time")
    if "tail_tau_rms" in s:
        lines.append(f"ALQ torque RMS over the last {TAIL_S:g} s: {s['tail_tau_rms']:.0f} N.m")
    lines.append(f"{units['pitch']}: pitch is We-weighted rad/s2 times k = 0.40 m/rad; RMS window = whole run "
                 f"({c.stop_time:g} s)")
    return "\n".join(lines)


def format_actuators(report: dict, signals: tuple[str, ...] = ("heave", "pitch", "driver", "crew")) -> str:
    """Every case, every actuator column side by side: the passive weighted RMS, the ALQ's and its reduction, and
    the stability probe's verdict of each column."""
    acts = list(report.get("actuators") or {a for by in report["cases"].values() for a in by})
    head = f"{'case':8s} {'signal':7s} {'passive':>8s}" + "".join(f" {a.replace('_', ' '):>21s}" for a in acts)
    lines = ["weighted RMS [m/s2; pitch: We-weighted rad/s2 x 0.40 m/rad], ALQ / reduction vs passive, per actuator",
             head, "-" * len(head)]
    for case, by_act in report["cases"].items():
        for sig in signals:
            ref = next(iter(by_act.values()))[sig]["weighted_rms"]["passive"]
            cells = []
            for a in acts:
                v = by_act.get(a, {}).get(sig, {}).get("weighted_rms")
                cells.append(f" {'-':>21s}" if v is None else f" {v['active']:9.4f} / {v['reduction_pct']:7.1f} %")
            lines.append(f"{case:8s} {sig:7s} {ref:8.4f}" + "".join(cells))
    for a in acts:
        text = loop_text(report, a)
        if text:
            lines.append(f"{actuator_text(a)}: {text.removeprefix('!! ')}")
    return "\n".join(lines)


def write_report(report: dict, out_dir: Path) -> Path:
    path = out_dir / "ride_report.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.partial")
    tmp.write_text(json.dumps(report, indent=2, sort_keys=False))
    os.replace(tmp, path)
    return path


def report(out_dir: Path, cases: list[str] | None = None, actuators: list[str] | None = None,
           plots: bool = True, workers: int | None = None, params: dict[str, object] | None = None,
           heldout: bool | None = None, swap: bool | None = None) -> int:
    """``trailarm report``: run the cases, print the tables, write the JSON, CSVs and plots.

    ``params``: user overrides (``component.variable`` -> value) applied to every run after the case's own.
    ``heldout``: add the held-out evaluation (issue 10); default: with the full report (no case/actuator selection).
    ``swap``: add the swap (issue 14: the same cases, passive vs ALQ, on the Exudyn plant beside ours,
    ``swap.json``); default: with the full report and no user overrides (it skips with a note without exudyn).
    """
    if heldout is None:
        heldout = cases is None and actuators is None
    if swap is None:
        swap = cases is None and actuators is None and not params
    cases = cases or list(CASES)
    actuators = actuators or list(ACTUATORS)
    for name in cases:
        if name not in CASES:
            raise UsageError(f"unknown case {name!r}; known: {', '.join(CASES)}")
    for name in actuators:
        if name not in ACTUATORS:
            raise UsageError(f"unknown actuator {name!r}; known: {', '.join(ACTUATORS)}")
    if not VEHICLE_SSP.is_file():
        raise MissingInputError(f"{VEHICLE_SSP} is missing: run `trailarm build` (make fmus) first")
    if params:  # refuse an unknown name or a bad value now, not after minutes of simulation
        from trailarm.cosim.master import Master
        from trailarm.cosim.ssp import load_system

        system = load_system(VEHICLE_SSP)
        try:  # the unpacked package is removed whether the check passes or not (no TMPDIR leftover)
            Master(system, params=params)
        finally:
            system.close()
    out_dir = Path(out_dir)
    t0 = _time.perf_counter()
    results = run_all(cases, actuators, out_dir, workers=workers, params=params)
    rep = assemble(results)
    if params:
        rep["settings"]["overrides"] = {k: str(v) for k, v in params.items()}
    rep["wall_time_s"] = _time.perf_counter() - t0
    for case in cases:
        for actuator in actuators:
            print(format_table(rep, case, actuator))
            print()
    print(format_actuators(rep))
    print()
    if heldout:
        # issue 10: held-out evaluation (representative subset) with the baselines; study/evaluation.py
        from trailarm.study.evaluation import report_hook

        report_hook(rep, out_dir, plots=plots, workers=workers)
        rep["wall_time_s"] = _time.perf_counter() - t0
    if swap:
        # issue 14: the controller tuned on our plant, unchanged, on the Exudyn plant (study/swap.py)
        from trailarm.study.swap import swap_report

        print("the swap: weighted-RMS reduction of ALQ over passive, our plant / the Exudyn plant")
        swap_acts = [a for a in actuators if a in SWAP_ACTUATORS] or actuators
        print(swap_report(out_dir / "swap.json", cases, swap_acts, workers=workers))
        print()
        rep["swap"] = "swap.json" if (out_dir / "swap.json").is_file() else None
        rep["wall_time_s"] = _time.perf_counter() - t0
    path = write_report(rep, out_dir)
    n_csv = sum(1 for r in results if "csv" in r)
    print(f"wrote {_relative(str(path))} and {n_csv} run CSVs in {_relative(str(out_dir / 'runs'))}")
    if plots:
        from trailarm.study.plots import plot_report

        written = plot_report(rep, out_dir / "plots")
        print(f"wrote {len(written)} plots in {_relative(str(out_dir / 'plots'))}")
    print(f"report wall time {rep['wall_time_s']:.1f} s")
    return 0


def demo(out_dir: Path) -> int:
    """``make demo``: the full vehicle on the paper's bump at 25 km/h, ideal actuator, passive vs ALQ."""
    return report(out_dir, cases=["bump_25"], actuators=["ideal"], plots=True, heldout=False)
