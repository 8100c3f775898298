"""Held-out evaluation (issue 10): scenario sets, baselines, in-process runs, summaries and plots.

Protocol (docs/evaluation.md): two scenario sets defined in the repository, ``studies/sets/tuning.toml`` (the only
scenarios any tuning may use) and ``studies/sets/heldout.toml`` (evidence only; its ``representative`` subset is
what ``trailarm report`` runs within its 10-minute budget, the full set is a sweep study).  Every scenario runs with
every baseline, on the same plant (the scenario's road and ``realism`` plant parameters, ``plant/realism.py``) and
with the same actuator limit (5 kN.m and ideal):

* ``passive``: nominal dampers, zero torque;
* ``passive_damped``: zero torque with every damper x :data:`PASSIVE_DAMPING` (best ``damping_scale`` on the
  tuning set, ``tools/tune_eval.py passive``);
* ``skyhook``: ideal body-velocity sensor above each wheel, strut-damping cancellation, c = :data:`SKYHOOK_C`
  (best on the tuning set, ``tools/tune_eval.py skyhook``);
* ``lq_fixed``: the vehicle SSP's ALQ with ``gamma = 0`` (fixed model; the SSP default since issue 10);
* ``alq``: the vehicle SSP's ALQ with adaptation, ``gamma = 1e3`` (eq. 4 reference; the default before issue 10);
* ``alq_anchored``: the ALQ with the anchored, saturation-aware reference (controller/README.md), parameters
  :data:`ANCHORED` (tuned on the tuning set, ``tools/tune_eval.py anchored``).

Each baseline is a parameter set of the same ``build/ssp/vehicle.ssp`` (controller ``mode``/parameters, Vehicle
realism parameters): :func:`ssp_parameters` gives the master overrides, and tests/test_evaluation.py checks that
the SSP run of every baseline equals the in-process loop used here bit for bit.  The in-process loop
(:func:`simulate`) is the SSP's Gauss-Seidel order (sample -> compute -> actuate); ``coupling = "jacobi"`` holds
every torque command one more step (exactly what a Jacobi master does, study/inprocess.py).  :func:`evaluate`
(``trailarm report``) runs the same jobs as SSP runs through the sweep engine (:func:`run_jobs_engine`, Jacobi
scenarios with the master's ``jacobi`` algorithm; tests/test_evaluation_engine.py: same metrics, bit for bit); the
tuning tools keep the in-process loop (:func:`run_jobs`).

Metrics per run: the ride signals of the report (heave/pitch/driver/crew, ISO 2631 weighted RMS and peaks), the
actuators (RMS of the total power sum_c tau_c adot_c [W], energy drawn int sum_c |tau_c adot_c| dt [J], max |tau|),
the suspension working space used (largest range of the active corners' deflection [m]) and the minimum tyre load
[N].  Reductions ``100 (passive - active) / passive`` against the nominal ``passive`` run of the same scenario.
"""

from __future__ import annotations

import math
import os
import time as _time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.study.cases import ACTUATORS, SIGNALS
from trailarm.study.paths import BUILD, REPO

SETS_DIR = REPO / "studies" / "sets"
TUNING_SET = SETS_DIR / "tuning.toml"
HELDOUT_SET = SETS_DIR / "heldout.toml"
VEHICLE_SSP = BUILD / "ssp" / "vehicle.ssp"  # the system every baseline is a parameter set of
CORNERS = ("FL", "FR", "ML", "MR")
#: the measured acceleration each channel reads (plant-spec §3.5, paper Fig. 8)
CHANNEL_ACC = {"FL": "acc_meas_driver", "FR": "acc_meas_driver", "ML": "acc_meas_hull_mid",
               "MR": "acc_meas_hull_mid"}
ROAD_KINDS = ("bump", "ramp", "sine", "iso8608", "flat")
COUPLINGS = ("gauss-seidel", "jacobi")

#: best ``damping_scale`` of the passive vehicle on the tuning set (tools/tune_eval.py passive; docs/evaluation.md)
PASSIVE_DAMPING = 0.7
#: sky-hook rate [N s/m] with cancellation, best on the tuning set (tools/tune_eval.py skyhook)
SKYHOOK_C = 10.0e3
#: the anchored, saturation-aware ALQ (tools/tune_eval.py anchored, tuning set only)
ANCHORED: dict[str, Any] = {"reference_form": "anchored", "velocity_gain": 1.0, "velocity_cutoff": 0.1,
                            "anchor_cutoff": 0.1, "headroom": 0.9}

BASELINES: tuple[str, ...] = ("passive", "passive_damped", "skyhook", "lq_fixed", "alq", "alq_anchored")
#: metrics stored per ride signal
RIDE_KEYS = ("weighted_rms", "peak_weighted", "peak", "vdv")


# ------------------------------------------------------------------------------------------------ scenario sets
@dataclass(frozen=True)
class Scenario:
    name: str
    group: str
    road: dict
    stop_time: float
    realism: dict = field(default_factory=dict)
    coupling: str = "gauss-seidel"

    @property
    def speed(self) -> float:
        return float(self.road["speed_kmh"]) / 3.6

    def key(self) -> tuple:
        """Canonical configuration (road, plant realism, coupling): two scenarios with equal keys are the same run."""
        road = tuple(sorted((k, float(v) if isinstance(v, (int, float)) else v) for k, v in self.road.items()))
        realism = tuple(sorted((k, float(v)) for k, v in self.realism.items()))
        return (road, realism, self.coupling)


@dataclass(frozen=True)
class ScenarioSet:
    name: str
    path: Path
    scenarios: tuple[Scenario, ...]
    actuators: tuple[str, ...]
    representative: tuple[str, ...] = ()

    def get(self, name: str) -> Scenario:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise KeyError(f"scenario {name!r} is not in the {self.name} set ({self.path})")

    def subset(self, names) -> list[Scenario]:
        return [self.get(n) for n in names]


def load_set(path: Path | str) -> ScenarioSet:
    """Read and validate a scenario-set TOML file (docs/evaluation.md); errors name the scenario and the fix."""
    from trailarm.plant.realism import Realism

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scenario set {path} does not exist")
    with path.open("rb") as f:
        data = tomllib.load(f)
    name = data.get("name") or path.stem
    actuators = tuple(data.get("actuators", list(ACTUATORS)))
    for a in actuators:
        if a not in ACTUATORS:
            raise ValueError(f"{path}: unknown actuator {a!r}; use one of {', '.join(ACTUATORS)}")
    scenarios = []
    seen = set()
    realism_fields = set(Realism().as_dict())
    for i, raw in enumerate(data.get("scenario", [])):
        sname = raw.get("name")
        if not sname:
            raise ValueError(f"{path}: scenario #{i + 1} has no name")
        if sname in seen:
            raise ValueError(f"{path}: scenario name {sname!r} appears twice")
        seen.add(sname)
        road = dict(raw.get("road", {}))
        if road.get("kind") not in ROAD_KINDS:
            raise ValueError(f"{path}: scenario {sname!r}: road.kind must be one of {ROAD_KINDS} "
                             f"(got {road.get('kind')!r})")
        if not float(road.get("speed_kmh", 0.0)) > 0.0:
            raise ValueError(f"{path}: scenario {sname!r}: road.speed_kmh must be > 0")
        realism = dict(raw.get("realism", {}))
        unknown = sorted(set(realism) - realism_fields)
        if unknown:
            raise ValueError(f"{path}: scenario {sname!r}: unknown realism parameter(s) {unknown}; "
                             f"valid: {sorted(realism_fields)}")
        Realism(**realism)  # validates the values
        coupling = raw.get("coupling", "gauss-seidel")
        if coupling not in COUPLINGS:
            raise ValueError(f"{path}: scenario {sname!r}: coupling must be one of {COUPLINGS} (got {coupling!r})")
        stop = float(raw.get("stop_time", 6.0))
        if not stop > 0.0:
            raise ValueError(f"{path}: scenario {sname!r}: stop_time must be > 0 s")
        scenarios.append(Scenario(sname, str(raw.get("group", road["kind"])), road, stop, realism, coupling))
    rep = tuple(data.get("representative", ()))
    for r in rep:
        if r not in seen:
            raise ValueError(f"{path}: representative scenario {r!r} is not defined in the set")
    return ScenarioSet(name, path, tuple(scenarios), actuators, rep)


def make_road(scenario: Scenario):
    """The plant.roads object of a scenario (bump/ramp/sine: the spatial profiles, road_mode = space)."""
    from trailarm.plant.roads import make_road as _make

    r = scenario.road
    kind = r["kind"]
    v = scenario.speed
    if kind == "flat":
        return None
    if kind == "iso8608":
        return _make("iso8608", road_class=str(r["road_class"]), speed=v, seed=int(r.get("seed", 0)),
                     lateral=str(r.get("lateral", "identical")))
    return _make(kind, h=float(r["h"]), mode=str(r.get("mode", "space")), speed=v)


# ------------------------------------------------------------------------------------------------ baselines
@lru_cache(maxsize=1)
def _base_channel_values() -> dict[str, dict[str, Any]]:
    from trailarm.study.inprocess import vehicle_channel_values

    return {c: vehicle_channel_values(c) for c in CORNERS}


@lru_cache(maxsize=1)
def skyhook_cancellation() -> dict[str, float]:
    """Skyhook parameters from the nominal plant: arm length, strut lever dl/da at a0, strut damping coefficients."""
    from trailarm.plant.vehicle import Vehicle

    v = Vehicle()
    arm = v.params.arm
    lever = v.design.geometry.strut(arm.a0)[1]
    sd = v.design.strut_front
    return {"arm_length": arm.L_a, "strut_lever": float(lever), "strut_c1": sd.c1, "strut_c2_bump": sd.c2_bump,
            "strut_c2_reb": sd.c2_reb}


def baseline_setup(baseline: str, overrides: dict | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """(controller parameter overrides, vehicle realism overrides) of a baseline (module docstring)."""
    ctrl: dict[str, Any]
    plant: dict[str, Any] = {}
    if baseline == "passive":
        ctrl = {"mode": "passive"}
    elif baseline == "passive_damped":
        ctrl = {"mode": "passive"}
        plant = {"damping_scale": PASSIVE_DAMPING}
    elif baseline == "skyhook":
        ctrl = {"mode": "skyhook", "skyhook_c": SKYHOOK_C, **skyhook_cancellation()}
    elif baseline == "lq_fixed":
        ctrl = {"gamma": 0.0}
    elif baseline == "alq":
        ctrl = {"gamma": 1.0e3}  # the paper's adaptive ALQ (the SSP default is the fixed model since issue 10)
    elif baseline == "alq_anchored":
        ctrl = dict(ANCHORED)
    else:
        raise ValueError(f"unknown baseline {baseline!r}; known: {', '.join(BASELINES)}")
    ctrl.update(overrides or {})
    return ctrl, plant


def scenario_parameters(scenario: Scenario) -> dict[str, Any]:
    """The vehicle overrides of a scenario alone: its road and its realism parameters."""
    r = scenario.road
    params: dict[str, Any] = {"vehicle.road_kind": r["kind"], "vehicle.road_speed": scenario.speed}
    if r["kind"] == "iso8608":
        params.update({"vehicle.road_class": r["road_class"], "vehicle.road_seed": int(r.get("seed", 0)),
                       "vehicle.road_lateral": r.get("lateral", "identical")})
    elif r["kind"] != "flat":
        params.update({"vehicle.road_h": float(r["h"]), "vehicle.road_mode": r.get("mode", "space")})
    for k, v in scenario.realism.items():
        params[f"vehicle.{k}"] = v
    return params


def baseline_parameters(baseline: str, actuator: str) -> dict[str, Any]:
    """The overrides of a (baseline, actuator) alone: torque limits, the baseline's plant and controller settings
    (a baseline's plant setting wins over a scenario's realism value of the same name)."""
    ctrl, plant = baseline_setup(baseline)
    tau = ACTUATORS[actuator]
    params: dict[str, Any] = {"vehicle.tau_max": tau}
    for k, v in plant.items():
        params[f"vehicle.{k}"] = v
    for c in CORNERS:
        params[f"ctrl_{c}.tau_max"] = tau
        for k, v in ctrl.items():
            params[f"ctrl_{c}.{k}"] = v
    return params


def ssp_parameters(scenario: Scenario, baseline: str, actuator: str) -> dict[str, Any]:
    """Master parameter overrides that run (scenario, baseline, actuator) through build/ssp/vehicle.ssp."""
    return {**scenario_parameters(scenario), **baseline_parameters(baseline, actuator)}


# ------------------------------------------------------------------------------------------------ runs
RECORD = ("acc_heave", "acc_pitch", "acc_driver", "acc_crew") + tuple(f"tau_app_{c}" for c in CORNERS) + \
    tuple(f"adot_{c}" for c in CORNERS) + tuple(f"defl_{c}" for c in CORNERS) + \
    tuple(f"tyre_{c}" for c in ("FL", "FR", "ML", "MR", "RL", "RR")) + ("heave",)


def simulate(scenario: Scenario, baseline: str, actuator: str, ctrl_overrides: dict | None = None,
             plant_overrides: dict | None = None, stop_time: float | None = None,
             h: float = 1e-3, acc_step: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
    """One in-process closed-loop run (same bits as the SSP run); returns ``time`` and the :data:`RECORD` columns.

    ``acc_step = (t_on, offset)``: an accelerometer offset that appears at ``t_on`` (a drift or a grade change after
    power-up; added to the measured accelerations the channels read), for the offset study.
    """
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.realism import Realism
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.inprocess import alq_params

    ctrl, plant = baseline_setup(baseline, ctrl_overrides)
    tau_fmi = ACTUATORS[actuator]
    tau_max = math.inf if tau_fmi >= 1e30 else float(tau_fmi)
    realism = Realism(**{**scenario.realism, **plant, **(plant_overrides or {})})
    vehicle = Vehicle(VehicleParams(tau_max=tau_max), road=make_road(scenario), speed=scenario.speed,
                      realism=realism)
    chans = []
    base = _base_channel_values()
    for c in CORNERS:
        values = {**base[c], **ctrl, "tau_max": tau_fmi}
        ch = AlqChannel(alq_params(values))
        ch.reset(vehicle.outputs[f"a_meas_{c}"])
        chans.append((ch, bool(values.get("use_measured_torque", False)), f"a_meas_{c}", CHANNEL_ACC[c],
                      f"tau_app_{c}", f"vel_body_{c}", f"adot_{c}"))
    n_steps = int(round((stop_time or scenario.stop_time) / h))
    rows = [tuple(vehicle.outputs[k] for k in RECORD)]
    jacobi = scenario.coupling == "jacobi"
    held = [ch.tau_cmd for ch, *_ in chans]
    nan = math.nan
    step_on = None if acc_step is None else int(round(acc_step[0] / h))
    for n in range(n_steps):
        o = vehicle.outputs
        if step_on is not None and n >= step_on:
            o = dict(o)
            o["acc_meas_driver"] += acc_step[1]
            o["acc_meas_hull_mid"] += acc_step[1]
        taus = [ch.step(o[a], o[acc], o[ta] if meas else nan, body_velocity=o[vb], arm_rate=o[ad])
                for ch, meas, a, acc, ta, vb, ad in chans]
        if jacobi:
            taus, held = held, taus
        vehicle.step(n * h, h, taus)
        o = vehicle.outputs
        rows.append(tuple(o[k] for k in RECORD))
    arr = np.array(rows)
    out = {k: arr[:, i] for i, k in enumerate(RECORD)}
    out["time"] = np.arange(n_steps + 1) * h
    return out


def run_metrics(cols: dict[str, np.ndarray], h: float = 1e-3) -> dict[str, dict[str, float]]:
    """Ride, actuator and suspension metrics of one run (module docstring)."""
    from trailarm.study.ride import ride_metrics

    fs = 1.0 / h
    m: dict[str, dict[str, float]] = {}
    for sig, (name, w, k) in SIGNALS.items():
        rm = ride_metrics(cols[name], fs, w, k=k)
        m[sig] = {key: float(rm[key]) for key in RIDE_KEYS}
    power = sum(cols[f"tau_app_{c}"] * cols[f"adot_{c}"] for c in CORNERS)
    absp = sum(np.abs(cols[f"tau_app_{c}"] * cols[f"adot_{c}"]) for c in CORNERS)
    m["actuator"] = {"rms_power": float(np.sqrt(np.mean(power ** 2))), "energy": float(np.sum(absp[1:]) * h),
                     "max_abs_tau": float(max(np.max(np.abs(cols[f"tau_app_{c}"])) for c in CORNERS))}
    m["suspension"] = {
        "working_space": float(max(np.ptp(cols[f"defl_{c}"]) for c in CORNERS)),
        "min_tyre_load": float(min(np.min(cols[f"tyre_{c}"]) for c in ("FL", "FR", "ML", "MR", "RL", "RR"))),
        "heave_final": float(cols["heave"][-1]),
    }
    return m


def run_one(scenario: Scenario, baseline: str, actuator: str, ctrl_overrides: dict | None = None,
            plant_overrides: dict | None = None) -> dict:
    """Metrics of one run, or the error that stopped it (picklable)."""
    t0 = _time.perf_counter()
    try:
        cols = simulate(scenario, baseline, actuator, ctrl_overrides, plant_overrides)
        metrics = run_metrics(cols)
        err = None
    except (ArithmeticError, ValueError, RuntimeError) as exc:  # StrutVolumeError is a ValueError
        metrics, err = None, f"{type(exc).__name__}: {exc}"
    return {"scenario": scenario.name, "baseline": baseline, "actuator": actuator, "metrics": metrics,
            "error": err, "wall_s": _time.perf_counter() - t0}


def _job(args):
    return run_one(*args)


def jobs_for(scenarios, baselines=BASELINES, actuators=tuple(ACTUATORS), ctrl_overrides=None, plant_overrides=None):
    """(scenario, baseline, actuator, ...) jobs; the zero-torque baselines run once (the actuator does not matter)."""
    out = []
    for s in scenarios:
        for b in baselines:
            for a in ((actuators[0],) if b in ("passive", "passive_damped") else actuators):
                out.append((s, b, a, ctrl_overrides, plant_overrides))
    return out


def run_jobs(jobs, workers: int | None = None, progress: bool = False) -> list[dict]:
    """Run jobs in at most 2 spawned worker processes (CPU budget of this machine)."""
    workers = max(1, min(workers or 2, 2, len(jobs)))
    if workers == 1:
        return [run_one(*j) for j in jobs]
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="held-out runs", unit="run", file=sys.stderr, leave=False)
    results = []
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        for r in pool.map(_job, jobs, chunksize=1):
            results.append(r)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return results


def engine_request(scenario: Scenario, baseline: str, actuator: str, ssp: Path, ssp_sha: str) -> dict[str, Any]:
    """The sweep-runner request (study/sweep_runner.py) of one (scenario, baseline, actuator) on ``ssp``: the
    :func:`ssp_parameters`, the scenario's stop time, the :data:`RECORD` columns as ``vehicle.<name>``, and the
    Jacobi coupling algorithm for ``coupling = "jacobi"`` scenarios (else the SSD's, Gauss-Seidel)."""
    req: dict[str, Any] = {
        "run_id": f"{scenario.name}-{baseline}-{actuator}", "ssp_path": str(ssp), "ssp_sha": ssp_sha,
        "params": ssp_parameters(scenario, baseline, actuator), "stop_time": scenario.stop_time, "metrics": [],
        "record": [f"vehicle.{n}" for n in RECORD], "timeout": None}
    if scenario.coupling == "jacobi":
        req["algorithm"] = "jacobi"
    return req


def engine_result(scenario: Scenario, baseline: str, actuator: str, result: dict[str, Any]) -> dict:
    """:func:`run_one`'s dict from a sweep-engine result: :func:`run_metrics` on the recorded series, or the error
    (a failed, timed-out, crashed or lost run is an error entry, never a lost evaluation)."""
    metrics, err = None, None
    status = result.get("status", "lost")
    if status != "completed":
        err = f"{status}: {result.get('error') or 'no error text'}"
    else:
        try:
            data = result["series"]["data"]
            cols = {n: np.asarray(data[f"vehicle.{n}"], dtype=np.float64) for n in RECORD}
            metrics = run_metrics(cols, h=float(result["step_size"]))
        except (KeyError, TypeError, ArithmeticError, ValueError) as exc:
            metrics, err = None, f"metrics: {type(exc).__name__}: {exc}"
    wall = result.get("wall_time")
    return {"scenario": scenario.name, "baseline": baseline, "actuator": actuator, "metrics": metrics,
            "error": err, "wall_s": float(wall) if wall is not None else math.nan, "worker": result.get("worker", "")}


def run_jobs_engine(jobs, workers: int | None = None, progress: bool = False, ssp: Path | None = None,
                    engine=None) -> list[dict]:
    """Run :func:`jobs_for` jobs as SSP runs of ``ssp`` (default build/ssp/vehicle.ssp) through the sweep engine
    (:meth:`trailarm.study.sweep.Engine.map`: a Dask LocalCluster of ``workers`` one-thread workers unless an
    ``engine`` is given); same result dicts, in job order, as :func:`run_jobs` (the in-process reference)."""
    from trailarm.study.sweep import Engine, file_sha256

    from trailarm.study.systems import preferred  # vehicle_all_native.ssp when built (issue 19)

    ssp = Path(ssp) if ssp is not None else preferred(VEHICLE_SSP)
    if not ssp.is_file():
        raise FileNotFoundError(f"{ssp} is missing: run `trailarm build` (make fmus) first")
    for j in jobs:
        if j[3] or j[4]:
            raise ValueError("run_jobs_engine: controller/plant overrides are an in-process tuning feature; "
                             "use run_jobs for them")
    sha = file_sha256(ssp)
    requests = [engine_request(s, b, a, ssp, sha) for s, b, a, *_ in jobs]
    results: list[dict | None] = [None] * len(jobs)
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="held-out runs", unit="run", file=sys.stderr, leave=False)

    def on_result(i: int, result: dict) -> None:
        s, b, a, *_ = jobs[i]
        results[i] = engine_result(s, b, a, result)
        if bar is not None:
            bar.update(1)

    try:
        if engine is not None:
            engine.map(requests, on_result)
        elif requests:
            with Engine(workers=max(1, min(workers or 2, len(requests), os.cpu_count() or 1))) as own:
                own.map(requests, on_result)
    finally:
        if bar is not None:
            bar.close()
    for i, r in enumerate(results):  # Engine.map reports every job; a gap would be a bug, still not a lost run
        if r is None:
            s, b, a, *_ = jobs[i]
            results[i] = engine_result(s, b, a, {"status": "lost", "error": "no result from the sweep engine"})
    return results


# ------------------------------------------------------------------------------------------------ summaries
def _lookup(results: list[dict]) -> dict:
    idx = {}
    for r in results:
        idx[(r["scenario"], r["baseline"], r["actuator"])] = r
    return idx


def assemble_heldout(results: list[dict], scenarios, actuators, baselines=BASELINES) -> dict:
    """``{"<scenario>/<actuator>": {baseline: {signal: {metric: {passive, active, reduction_pct}}}}}``.

    "passive" is the nominal passive run of the same scenario; a failed run is ``{"error": ...}``.
    """
    from trailarm.study.ride import reduction_pct

    idx = _lookup(results)
    first = actuators[0]
    out: dict = {}
    for s in scenarios:
        ref = idx.get((s.name, "passive", first))
        for a in actuators:
            block = {}
            for b in baselines:
                if b == "passive":
                    continue
                r = idx.get((s.name, b, first if b == "passive_damped" else a))
                if r is None:
                    continue
                if ref is None or ref["metrics"] is None or r["metrics"] is None:
                    block[b] = {"error": (r["error"] if r["metrics"] is None else ref and ref["error"])}
                    continue
                sig_block = {}
                for sig, metrics in r["metrics"].items():
                    sig_block[sig] = {}
                    for key, val in metrics.items():
                        p = ref["metrics"][sig][key]
                        red = reduction_pct(p, val) if p != 0.0 else math.nan
                        sig_block[sig][key] = {"passive": p, "active": val, "reduction_pct": red}
                block[b] = sig_block
            out[f"{s.name}/{a}"] = block
    return out


def _stats(values: list[float]) -> dict[str, float]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)])
    if v.size == 0:
        return {"median": math.nan, "p10": math.nan, "worst": math.nan, "n": 0}
    return {"median": float(np.median(v)), "p10": float(np.percentile(v, 10)), "worst": float(np.min(v)),
            "n": int(v.size)}


def summarise(heldout: dict, actuators, baselines=BASELINES) -> dict:
    """Distribution per actuator and baseline: weighted-RMS reductions of driver/heave/pitch/crew (median, 10th
    percentile, worst), the largest weighted-peak increase, actuator RMS power and energy (median, max), working
    space (max) and minimum tyre load (min), number of failed runs."""
    out: dict = {}
    for a in actuators:
        out[a] = {}
        for b in baselines:
            if b == "passive":
                continue
            blocks = [blk[b] for key, blk in heldout.items() if key.endswith("/" + a) and b in blk]
            ok = [x for x in blocks if "error" not in x]
            entry: dict[str, Any] = {"n_scenarios": len(blocks), "n_failed": len(blocks) - len(ok)}
            for sig in SIGNALS:
                entry[f"{sig}_rms_reduction_pct"] = _stats([x[sig]["weighted_rms"]["reduction_pct"] for x in ok])
            peaks = [-x[sig]["peak_weighted"]["reduction_pct"] for x in ok for sig in SIGNALS]
            entry["max_weighted_peak_increase_pct"] = float(max(peaks)) if peaks else math.nan
            for key in ("rms_power", "energy", "max_abs_tau"):
                vals = [x["actuator"][key]["active"] for x in ok]
                entry[f"actuator_{key}"] = {"median": float(np.median(vals)) if vals else math.nan,
                                            "max": float(max(vals)) if vals else math.nan}
            ws = [x["suspension"]["working_space"]["active"] for x in ok]
            tl = [x["suspension"]["min_tyre_load"]["active"] for x in ok]
            entry["working_space_max_m"] = float(max(ws)) if ws else math.nan
            entry["min_tyre_load_N"] = float(min(tl)) if tl else math.nan
            out[a][b] = entry
    return out


def format_summary(summary: dict, title: str) -> str:
    lines = [title]
    head = (f"{'actuator':13s} {'baseline':15s} {'driver med/p10/worst':>22s} {'heave med/p10/worst':>22s} "
            f"{'pitch med':>9s} {'crew med':>9s} {'peak+max':>8s} {'P_rms kW':>8s} {'E kJ':>6s} {'fail':>4s}")
    lines += [head, "-" * len(head)]
    for a, by_b in summary.items():
        for b, e in by_b.items():
            d, hv = e["driver_rms_reduction_pct"], e["heave_rms_reduction_pct"]
            lines.append(
                f"{a:13s} {b:15s} {d['median']:7.1f}/{d['p10']:6.1f}/{d['worst']:7.1f} "
                f"{hv['median']:7.1f}/{hv['p10']:6.1f}/{hv['worst']:7.1f} "
                f"{e['pitch_rms_reduction_pct']['median']:9.1f} {e['crew_rms_reduction_pct']['median']:9.1f} "
                f"{e['max_weighted_peak_increase_pct']:8.1f} {e['actuator_rms_power']['median'] / 1e3:8.2f} "
                f"{e['actuator_energy']['median'] / 1e3:6.1f} {e['n_failed']:4d}")
    lines.append("reductions in % vs the nominal passive of each scenario (weighted RMS); peak+max = largest weighted-"
                 "peak increase over signals and scenarios; P_rms/E = medians")
    return "\n".join(lines)


def plot_heldout(heldout: dict, actuators, out_dir: Path, baselines=BASELINES) -> list[Path]:
    """One strip/box plot per metric: reduction per scenario by baseline, one panel per actuator."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    names = [b for b in baselines if b != "passive"]
    metrics = [(f"{sig}_weighted_rms", sig, "weighted_rms", "reduction_pct", "weighted-RMS reduction [%]")
               for sig in SIGNALS]
    metrics += [(f"{sig}_peak_weighted", sig, "peak_weighted", "reduction_pct", "weighted-peak reduction [%]")
                for sig in ("driver", "heave")]
    metrics += [("actuator_rms_power", "actuator", "rms_power", "active", "actuator RMS power [W]"),
                ("actuator_energy", "actuator", "energy", "active", "actuator energy [J]"),
                ("working_space", "suspension", "working_space", "active", "suspension working space [m]"),
                ("min_tyre_load", "suspension", "min_tyre_load", "active", "minimum tyre load [N]")]
    written = []
    for fname, sig, key, field_, label in metrics:
        fig, axes = plt.subplots(1, len(actuators), figsize=(5.5 * len(actuators), 4.0), squeeze=False)
        for ax, a in zip(axes[0], actuators, strict=True):
            data = []
            for b in names:
                vals = [blk[b][sig][key][field_] for k, blk in heldout.items()
                        if k.endswith("/" + a) and b in blk and "error" not in blk[b]]
                data.append([v for v in vals if math.isfinite(v)])
            ax.boxplot([d if d else [math.nan] for d in data], showfliers=False)
            for i, d in enumerate(data, start=1):
                ax.plot(np.full(len(d), i) + np.linspace(-0.15, 0.15, len(d)) if d else [], d, ".", alpha=0.6)
            ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
            ax.set_title(f"{a}", fontsize=9)
            ax.set_ylabel(label)
            if field_ == "reduction_pct":
                ax.axhline(0.0, color="k", lw=0.8)
            ax.grid(alpha=0.3)
        fig.suptitle(f"held-out set: {label} by baseline", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"heldout_{fname}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def evaluate(set_path: Path = HELDOUT_SET, names: list[str] | None = None, representative: bool = True,
             baselines=BASELINES, workers: int | None = None, progress: bool = False,
             actuators: list[str] | None = None, inprocess: bool = False, engine=None) -> dict:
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
    if inprocess:
        results = run_jobs(jobs, workers=workers, progress=progress)
    else:
        results = run_jobs_engine(jobs, workers=workers, progress=progress, engine=engine)
    heldout = assemble_heldout(results, scenarios, acts, baselines)
    return {"set": sset.name, "file": str(sset.path.relative_to(REPO)) if sset.path.is_relative_to(REPO)
            else str(sset.path), "scenarios": [s.name for s in scenarios],
            "subset": "representative" if (representative and not names and sset.representative) else
            ("named" if names else "full"), "heldout": heldout,
            "summary": summarise(heldout, acts, baselines), "actuators": list(acts),
            "failures": [{k: r[k] for k in ("scenario", "baseline", "actuator", "error")} for r in results
                         if r["error"]],
            "runner": "in-process reference loop" if inprocess else "sweep engine (Dask), build/ssp/vehicle.ssp",
            "wall_time_s": _time.perf_counter() - t0}


def report_hook(rep: dict, out_dir: Path, plots: bool = True, workers: int | None = None) -> None:
    """``trailarm report``: add the held-out evaluation (representative subset) to the report dict, print, plot."""
    block = evaluate(HELDOUT_SET, representative=True, workers=workers, progress=True)
    rep["sets"] = {"tuning": str(TUNING_SET.relative_to(REPO)), "heldout": str(HELDOUT_SET.relative_to(REPO))}
    rep["heldout"] = block["heldout"]
    rep["heldout_summary"] = block["summary"]
    rep["heldout_meta"] = {k: block[k] for k in ("set", "file", "scenarios", "subset", "failures", "runner",
                                                  "wall_time_s")}
    print(format_summary(block["summary"], f"held-out set ({block['subset']} subset, {len(block['scenarios'])} "
                                           f"scenarios of {block['file']})"))
    print()
    if plots:
        written = plot_heldout(block["heldout"], block["actuators"], Path(out_dir) / "plots")
        print(f"wrote {len(written)} held-out plots in {Path(out_dir) / 'plots'}")


# ------------------------------------------------------------------------------------------------ studies
def offset_study(baselines=("alq", "alq_anchored"), offsets=(-0.5, 0.5), stop_time: float = 25.0,
                 actuator: str = "limited_5kNm") -> dict:
    """Accelerometer offset target (issue 10): flat road, the offset present from power-up and appearing at 2 s;
    static hull height change (mean heave over the last 2 s minus the offset-free run) and static torque (mean
    |tau| of the four arms over the last 2 s)."""
    flat = Scenario("flat", "offset", {"kind": "flat", "speed_kmh": 30.0}, stop_time)
    out: dict = {}
    tail = int(2.0 / 1e-3)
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
                tau = float(np.mean([np.mean(np.abs(cols[f"tau_app_{c}"][-tail:])) for c in CORNERS]))
                peak = float(np.max(np.abs(cols["heave"] - z0)))
                out[b][f"{off:+.2f}/{how}"] = {"static_height_change_mm": 1e3 * dz, "static_torque_Nm": tau,
                                               "static_torque_pct_of_tau_max": 100.0 * tau / 5000.0,
                                               "peak_height_change_mm": 1e3 * peak}
    return out


def coupling_study(baselines=("skyhook", "lq_fixed", "alq", "alq_anchored"), actuators=tuple(ACTUATORS),
                   roads=None) -> dict:
    """Jacobi target (issue 10): the change of the weighted-RMS reductions (points) when every torque reaches the
    plant one step later (a Jacobi master), on the vehicle (held-out roads) and on the quarter car."""
    roads = roads or [("bump_h040_v50", {"kind": "bump", "h": 0.04, "speed_kmh": 50.0}),
                      ("bump_h060_v30", {"kind": "bump", "h": 0.06, "speed_kmh": 30.0}),
                      ("iso_D_v45_s7", {"kind": "iso8608", "road_class": "D", "speed_kmh": 45.0, "seed": 7})]
    jobs, meta = [], []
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
    vehicle: dict = {}
    for name, b, a in meta:
        p = res[(name, "passive", actuators[0])]["metrics"]
        g = res[(name, b, a)]["metrics"]
        j = res[(name + "_jacobi", b, a)]["metrics"]
        row = {}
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


def coupling_study_quarter_car() -> dict:
    """The quarter car + the quarter_car.ssp ALQ, Gauss-Seidel vs one step of coupling delay (Jacobi), on the
    paper bump (25 km/h, time mode) and an ISO 8608 class C road (45 km/h, seed 8): body-acceleration reduction."""
    from trailarm.plant.roads import make_road as _mk
    from trailarm.study.ride import ride_metrics

    qc: dict = {}
    for road_name, road_obj in (("bump_h040_v25", None),
                                ("iso_C_v45_s8", _mk("iso8608", road_class="C", speed=12.5, seed=8))):
        runs = {}
        for label, mode, delay in (("passive", "passive", 0), ("gauss_seidel", "alq", 0), ("jacobi", "alq", 1)):
            cols = _run_qc(mode, delay, road_obj, 8.0)
            runs[label] = ride_metrics(cols["acc_body"], 1000.0, "Wk")["weighted_rms"]
            if label != "passive":
                runs[label + "_max_abs_tau"] = float(np.max(np.abs(cols["tau"])))
        rg = 100.0 * (runs["passive"] - runs["gauss_seidel"]) / runs["passive"]
        rj = 100.0 * (runs["passive"] - runs["jacobi"]) / runs["passive"]
        qc[road_name] = {"gauss_seidel": rg, "jacobi": rj, "change_points": rj - rg,
                         "max_abs_tau_gauss_seidel": runs["gauss_seidel_max_abs_tau"],
                         "max_abs_tau_jacobi": runs["jacobi_max_abs_tau"]}
    return qc


def _run_qc(mode: str, delay: int, road, stop_time: float, gamma: float | None = None, realism=None,
            ctrl: dict | None = None):
    """Quarter car + the quarter_car.ssp ALQ channel, in-process, reading the measured outputs; ``delay`` = extra
    steps between command and plant (1 = Jacobi); returns acc_body, arm_angle, tau and theta_hat columns."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.plant.roads import make_road as _mk
    from trailarm.study.inprocess import alq_params, quarter_car_values

    _, cv = quarter_car_values()
    cv = {**cv, "mode": mode, **(ctrl or {})}
    if gamma is not None:
        cv["gamma"] = gamma
    if road is None:
        road = _mk("bump", h=0.04, mode="time", speed=25 / 3.6)
    qc = QuarterCar(QuarterCarParams(), road=road, realism=realism)
    ch = AlqChannel(alq_params(cv))
    ch.reset(qc.arm_angle_meas)
    measured = bool(cv.get("use_measured_torque", False))
    n = int(round(stop_time / 1e-3))
    acc = np.empty(n + 1)
    arm = np.empty(n + 1)
    taus = np.zeros(n + 1)
    theta = np.empty((n + 1, 3))
    acc[0], arm[0], theta[0] = qc.acc_body, qc.arm_angle, ch.theta_hat
    pending = [ch.tau_cmd] * delay
    for k in range(n):
        tau = ch.step(qc.arm_angle_meas, qc.acc_body_meas, qc.tau_applied if measured else math.nan)
        if delay:
            pending.append(tau)
            tau = pending.pop(0)
        qc.step(k * 1e-3, 1e-3, tau)
        acc[k + 1], arm[k + 1], taus[k + 1] = qc.acc_body, qc.arm_angle, qc.tau_applied
        if k % 100 == 99 or k == n - 1:
            theta[k + 1] = ch.theta_hat
        else:
            theta[k + 1] = theta[k]
    return {"acc_body": acc, "arm_angle": arm, "theta_hat": theta, "tau": taus}


def adaptation_study(gammas=(0.0, 1e3, 1e4, 1e5), stop_time: float = 30.0) -> dict:
    """Adaptation target (issue 10): the quarter car on an ISO 8608 class C road (45 km/h, seed 9) with plant
    variations; for each gamma the weighted-RMS reduction of the body acceleration and where theta_hat ends,
    against the linearisation of the *changed* plant (controller.design.theta0_from_quarter_car)."""
    from trailarm.controller.design import theta0_from_quarter_car
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import vary_quarter_car
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import make_road as _mk
    from trailarm.study.ride import ride_metrics

    variations = {"nominal": {}, "precharge_m20": {"gas_precharge_scale": 0.8},
                  "payload_p25": {"payload_mass": 565.0}, "damping_x2": {"damping_scale": 2.0},
                  "tyre_m20": {"tyre_stiffness_scale": 0.8}}
    road = _mk("iso8608", road_class="C", speed=12.5, seed=9)
    out: dict = {}
    theta_nom = theta0_from_quarter_car(QuarterCarParams())
    for tag, rl in variations.items():
        realism = Realism(**rl)
        true = theta0_from_quarter_car(vary_quarter_car(QuarterCarParams(), realism)) if rl else theta_nom
        p = ride_metrics(_run_qc("passive", 0, road, stop_time, realism=realism)["acc_body"], 1000.0, "Wk")
        entry = {"theta_true": list(true), "theta0": list(theta_nom), "gammas": {}}
        for g in gammas:
            cols = _run_qc("alq", 0, road, stop_time, gamma=g, realism=realism)
            a = ride_metrics(cols["acc_body"], 1000.0, "Wk")
            th = cols["theta_hat"][-1]
            dist0 = [abs(t0 - tt) / abs(tt) for t0, tt in zip(theta_nom, true, strict=True)]
            dist = [abs(x - tt) / abs(tt) for x, tt in zip(th, true, strict=True)]
            entry["gammas"][f"{g:g}"] = {
                "rms_reduction_pct": 100.0 * (p["weighted_rms"] - a["weighted_rms"]) / p["weighted_rms"],
                "theta_hat_end": [float(x) for x in th],
                "rel_error_to_true_start": dist0, "rel_error_to_true_end": dist}
        out[tag] = entry
    return out
