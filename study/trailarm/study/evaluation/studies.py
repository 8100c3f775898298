"""The evaluation's studies: the held-out evaluation itself (:func:`evaluate`, and the ``trailarm report`` hook),
the accelerometer-offset study, the coupling (Jacobi) study and the adaptation study of issue 10
(docs/evaluation.md). Every run is an in-process run of :mod:`trailarm.study.evaluation.run` or an SSP run through
the sweep engine (same bits).
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.constants import ARM_CORNERS, BASE_STEP
from trailarm.study.cases import ACTUATOR_REALISM, PAPER_ACTUATORS, SIGNALS
from trailarm.study.evaluation.baselines import BASELINES, ZERO_TORQUE
from trailarm.study.evaluation.run import Job, jobs_for, quarter_car_case, run_jobs, run_jobs_engine, simulate
from trailarm.study.evaluation.scenarios import HELDOUT_SET, TUNING_SET, Scenario, load_set
from trailarm.study.evaluation.summary import (
    assemble_heldout,
    format_scenarios,
    format_summary,
    plot_heldout,
    summarise,
)
from trailarm.study.paths import REPO

#: the stability probe (not a set scenario: it measures no ride, only whether the loop settles): a 5 mm bump at
#: 25 km/h on the nominal plant, 8 s; the loop "settles" when the torque RMS over the last TAIL_S (2 s) is below
#: PROBE_SETTLED of the peak torque (a stable loop: <= 2 %; a limit cycle bounded by the actuator's limits: 60-80 %)
PROBE = Scenario("probe_bump_h005_v25", "probe", {"kind": "bump", "h": 0.005, "speed_kmh": 25.0}, 8.0)
PROBE_SETTLED = 0.10


def probe_jobs(baselines: Sequence[str], actuators: Sequence[str]) -> list[Job]:
    """The :data:`PROBE` jobs of every (torque-applying baseline, actuator): there is no loop without torque."""
    return [(PROBE, b, a, None, None) for a in actuators for b in baselines if b not in ZERO_TORQUE]


def probe_verdicts(results: Sequence[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """``{actuator: {baseline: {settles, tail_tau_rms, max_abs_tau, error}}}`` of the probe runs' results."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for r in results:
        entry: dict[str, Any] = {"settles": None, "tail_tau_rms": None, "max_abs_tau": None, "error": r["error"]}
        if r["metrics"] is not None:
            act = r["metrics"]["actuator"]
            entry.update(tail_tau_rms=act["tail_tau_rms"], max_abs_tau=act["max_abs_tau"],
                         settles=bool(act["tail_tau_rms"] <= PROBE_SETTLED * act["max_abs_tau"]))
        out.setdefault(r["actuator"], {})[r["baseline"]] = entry
    return out


def stability_probe(baselines: Sequence[str], actuators: Sequence[str], workers: int | None = None,
                    inprocess: bool = False, engine: Any = None) -> dict[str, dict[str, dict[str, Any]]]:
    """Does each (baseline, actuator) loop settle? :data:`PROBE` run through the same machinery as the evaluation
    (SSP runs through the sweep engine, or the in-process loop); :func:`probe_verdicts`."""
    jobs = probe_jobs(baselines, actuators)
    results = run_jobs(jobs, workers=workers) if inprocess else run_jobs_engine(jobs, workers=workers, engine=engine)
    return probe_verdicts(results)


def evaluate(set_path: Path = HELDOUT_SET, names: Sequence[str] | None = None, representative: bool = True,
             baselines: Sequence[str] = BASELINES, workers: int | None = None, progress: bool = False,
             actuators: Sequence[str] | None = None, inprocess: bool = False, engine: Any = None) -> dict[str, Any]:
    """Run (the representative subset of) a scenario set with every baseline; returns the report block.

    The runs are SSP runs of build/ssp/vehicle.ssp through the sweep engine (:func:`run_jobs_engine`; ``engine``:
    an open :class:`trailarm.study.sweep.Engine` to use); ``inprocess=True`` runs the in-process reference loop
    (:func:`run_jobs`, same bits) instead."""
    sset = load_set(set_path)
    acts = tuple(actuators) if actuators else sset.actuators
    if names:
        scenarios = sset.subset(names)
    elif representative and sset.representative:
        scenarios = sset.subset(sset.representative)
    else:
        scenarios = list(sset.scenarios)
    t0 = _time.perf_counter()
    jobs = jobs_for(scenarios, baselines, acts)
    probes = probe_jobs(baselines, acts)  # run with the scenarios: one engine, one pass
    if inprocess:
        everything = run_jobs(jobs + probes, workers=workers, progress=progress)
    else:
        everything = run_jobs_engine(jobs + probes, workers=workers, progress=progress, engine=engine)
    results, stability = everything[:len(jobs)], probe_verdicts(everything[len(jobs):])
    heldout = assemble_heldout(results, scenarios, acts, baselines)
    return {"set": sset.name, "file": str(sset.path.relative_to(REPO)) if sset.path.is_relative_to(REPO)
            else str(sset.path), "scenarios": [s.name for s in scenarios],
            "subset": "representative" if (representative and not names and sset.representative) else
            ("named" if names else "full"), "heldout": heldout,
            "summary": summarise(heldout, acts, baselines, stability), "actuators": list(acts),
            "stability": stability,
            "failures": [{k: r[k] for k in ("scenario", "baseline", "actuator", "error")} for r in results
                         if r["error"]],
            "runner": "in-process reference loop" if inprocess else "sweep engine (Dask), build/ssp/vehicle.ssp",
            "wall_time_s": _time.perf_counter() - t0}


def report_hook(rep: dict[str, Any], out_dir: Path, plots: bool = True, workers: int | None = None) -> None:
    """``trailarm report``: add the held-out evaluation (representative subset) to the report dict, print, plot."""
    block = evaluate(HELDOUT_SET, representative=True, workers=workers, progress=True)
    rep["sets"] = {"tuning": str(TUNING_SET.relative_to(REPO)), "heldout": str(HELDOUT_SET.relative_to(REPO))}
    rep["heldout"] = block["heldout"]
    rep["heldout_summary"] = block["summary"]
    rep["heldout_stability"] = block["stability"]
    rep["heldout_meta"] = {k: block[k] for k in ("set", "file", "scenarios", "subset", "failures", "runner",
                                                  "wall_time_s")}
    print(format_summary(block["summary"], f"held-out set ({block['subset']} subset, {len(block['scenarios'])} "
                                           f"scenarios of {block['file']})"))
    print()
    for a in block["actuators"]:
        if ACTUATOR_REALISM[a]:  # the actuators with dynamics: where a loop can lose its stability
            print(format_scenarios(block["heldout"], a, block["scenarios"], block["stability"]))
            print()
    if plots:
        written = plot_heldout(block["heldout"], block["actuators"], Path(out_dir) / "plots")
        print(f"wrote {len(written)} held-out plots in {Path(out_dir) / 'plots'}")


# ------------------------------------------------------------------------------------------------ studies
def offset_study(baselines: Sequence[str] = ("alq", "alq_anchored"), offsets: Sequence[float] = (-0.5, 0.5),
                 stop_time: float = 25.0, actuator: str = "limited_5kNm") -> dict[str, Any]:
    """Accelerometer offset target (issue 10): flat road, the offset present from power-up and appearing at 2 s;
    static hull height change (mean heave over the last 2 s minus the offset-free run) and static torque (mean
    |tau| of the four arms over the last 2 s)."""
    flat = Scenario("flat", "offset", {"kind": "flat", "speed_kmh": 30.0}, stop_time)
    out: dict[str, Any] = {}
    tail = int(2.0 / BASE_STEP)
    for b in baselines:
        ref = simulate(flat, b, actuator)
        z0 = float(np.mean(ref["heave"][-tail:]))
        out[b] = {}
        for off in offsets:
            for how in ("power_up", "step_2s"):
                if how == "power_up":
                    cols = simulate(flat, b, actuator, plant_overrides={"acc_bias": off})
                else:
                    cols = simulate(flat, b, actuator, acc_step=(2.0, off))
                dz = float(np.mean(cols["heave"][-tail:])) - z0
                tau = float(np.mean([np.mean(np.abs(cols[f"tau_app_{c}"][-tail:])) for c in ARM_CORNERS]))
                peak = float(np.max(np.abs(cols["heave"] - z0)))
                out[b][f"{off:+.2f}/{how}"] = {"static_height_change_mm": 1e3 * dz, "static_torque_Nm": tau,
                                               "static_torque_pct_of_tau_max": 100.0 * tau / 5000.0,
                                               "peak_height_change_mm": 1e3 * peak}
    return out


def coupling_study(baselines: Sequence[str] = ("skyhook", "lq_fixed", "alq", "alq_anchored"),
                   actuators: Sequence[str] = PAPER_ACTUATORS,
                   roads: Sequence[tuple[str, dict[str, Any]]] | None = None) -> dict[str, Any]:
    """Jacobi target (issue 10): the change of the weighted-RMS reductions (points) when every torque reaches the
    plant one step later (a Jacobi master), on the vehicle (held-out roads) and on the quarter car."""
    roads = roads or [("bump_h040_v50", {"kind": "bump", "h": 0.04, "speed_kmh": 50.0}),
                      ("bump_h060_v30", {"kind": "bump", "h": 0.06, "speed_kmh": 30.0}),
                      ("iso_D_v45_s7", {"kind": "iso8608", "road_class": "D", "speed_kmh": 45.0, "seed": 7})]
    jobs: list[Job] = []
    meta: list[tuple[str, str, str]] = []
    for name, road in roads:
        gs = Scenario(name, "coupling", road, 6.0)
        jc = Scenario(name + "_jacobi", "coupling", road, 6.0, coupling="jacobi")
        jobs.append((gs, "passive", actuators[0], None, None))
        for b in baselines:
            for a in actuators:
                jobs.append((gs, b, a, None, None))
                jobs.append((jc, b, a, None, None))
                meta.append((name, b, a))
    res = {(r["scenario"], r["baseline"], r["actuator"]): r for r in run_jobs(jobs)}
    vehicle: dict[str, Any] = {}
    for name, b, a in meta:
        p = res[(name, "passive", actuators[0])]["metrics"]
        g = res[(name, b, a)]["metrics"]
        j = res[(name + "_jacobi", b, a)]["metrics"]
        row: dict[str, Any] = {}
        for sig in SIGNALS:
            if g is None or j is None:
                row[sig] = None
                continue
            rg = 100.0 * (p[sig]["weighted_rms"] - g[sig]["weighted_rms"]) / p[sig]["weighted_rms"]
            rj = 100.0 * (p[sig]["weighted_rms"] - j[sig]["weighted_rms"]) / p[sig]["weighted_rms"]
            row[sig] = {"gauss_seidel": rg, "jacobi": rj, "change_points": rj - rg}
        vehicle.setdefault(f"{name}/{a}", {})[b] = row
    qc = coupling_study_quarter_car()
    return {"vehicle": vehicle, "quarter_car": qc}


def coupling_study_quarter_car() -> dict[str, Any]:
    """The quarter car + the quarter_car.ssp ALQ, Gauss-Seidel vs one step of coupling delay (Jacobi), on the
    paper bump (25 km/h, time mode) and an ISO 8608 class C road (45 km/h, seed 8): body-acceleration reduction."""
    from trailarm.plant.roads import make_road as _mk
    from trailarm.study.ride import ride_metrics

    qc: dict[str, Any] = {}
    for road_name, road_obj in (("bump_h040_v25", None),
                                ("iso_C_v45_s8", _mk("iso8608", road_class="C", speed=12.5, seed=8))):
        runs: dict[str, float] = {}
        for label, mode, delay in (("passive", "passive", 0), ("gauss_seidel", "alq", 0), ("jacobi", "alq", 1)):
            cols = quarter_car_case(mode, delay, road_obj, 8.0)
            runs[label] = ride_metrics(cols["acc_body"], 1000.0, "Wk")["weighted_rms"]
            if label != "passive":
                runs[label + "_max_abs_tau"] = float(np.max(np.abs(cols["tau"])))
        rg = 100.0 * (runs["passive"] - runs["gauss_seidel"]) / runs["passive"]
        rj = 100.0 * (runs["passive"] - runs["jacobi"]) / runs["passive"]
        qc[road_name] = {"gauss_seidel": rg, "jacobi": rj, "change_points": rj - rg,
                         "max_abs_tau_gauss_seidel": runs["gauss_seidel_max_abs_tau"],
                         "max_abs_tau_jacobi": runs["jacobi_max_abs_tau"]}
    return qc


def adaptation_study(gammas: Sequence[float] = (0.0, 1e3, 1e4, 1e5), stop_time: float = 30.0) -> dict[str, Any]:
    """Adaptation target (issue 10): the quarter car on an ISO 8608 class C road (45 km/h, seed 9) with plant
    variations; for each gamma the weighted-RMS reduction of the body acceleration and where theta_hat ends,
    against the linearisation of the *changed* plant (controller.design.theta0_from_quarter_car)."""
    from trailarm.controller.design import theta0_from_quarter_car
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import vary_quarter_car
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import make_road as _mk
    from trailarm.study.ride import ride_metrics

    variations: dict[str, dict[str, Any]] = {"nominal": {}, "precharge_m20": {"gas_precharge_scale": 0.8},
                  "payload_p25": {"payload_mass": 565.0}, "damping_x2": {"damping_scale": 2.0},
                  "tyre_m20": {"tyre_stiffness_scale": 0.8}}
    road = _mk("iso8608", road_class="C", speed=12.5, seed=9)
    out: dict[str, Any] = {}
    theta_nom = theta0_from_quarter_car(QuarterCarParams())
    for tag, rl in variations.items():
        realism = Realism(**rl)
        true = theta0_from_quarter_car(vary_quarter_car(QuarterCarParams(), realism)) if rl else theta_nom
        p = ride_metrics(quarter_car_case("passive", 0, road, stop_time, realism=realism)["acc_body"], 1000.0, "Wk")
        entry: dict[str, Any] = {"theta_true": list(true), "theta0": list(theta_nom), "gammas": {}}
        for g in gammas:
            cols = quarter_car_case("alq", 0, road, stop_time, gamma=g, realism=realism)
            a = ride_metrics(cols["acc_body"], 1000.0, "Wk")
            th = cols["theta_hat_end"]
            dist0 = [abs(t0 - tt) / abs(tt) for t0, tt in zip(theta_nom, true, strict=True)]
            dist = [abs(x - tt) / abs(tt) for x, tt in zip(th, true, strict=True)]
            entry["gammas"][f"{g:g}"] = {
                "rms_reduction_pct": 100.0 * (p["weighted_rms"] - a["weighted_rms"]) / p["weighted_rms"],
                "theta_hat_end": [float(x) for x in th],
                "rel_error_to_true_start": dist0, "rel_error_to_true_end": dist}
        out[tag] = entry
    return out
