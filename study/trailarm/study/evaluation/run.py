"""Runs of the evaluation: one (scenario, baseline, actuator) in-process (:func:`simulate`, the one closed-loop
stepper of :mod:`trailarm.study.inprocess`, same bits as the SSP run) or as SSP runs of build/ssp/vehicle.ssp
through the sweep engine (:func:`run_jobs_engine`), and the metrics of a run (:func:`run_metrics`).

The in-process loop is the SSP's Gauss-Seidel order (sample -> compute -> actuate); ``coupling = "jacobi"`` holds
every torque command one more step (exactly what a Jacobi master does); the engine runs Jacobi scenarios with the
master's ``jacobi`` algorithm (tests/test_evaluation_engine.py: same metrics, bit for bit).

Metrics per run: the ride signals of the report (heave/pitch/driver/crew, ISO 2631 weighted RMS and peaks), the
actuators (RMS of the total power sum_c tau_c adot_c [W], energy drawn int sum_c |tau_c adot_c| dt [J], max |tau|,
the RMS of the applied torque over the last :data:`TAIL_S` of the run, largest arm: a loop that does not settle
after a transient road shows here),
the suspension working space used (largest range of the active corners' deflection [m]) and the minimum tyre load
[N]; the fail-soft supervisor (issue 18, controller/supervisor.py): ``supervisor.trips`` (sum over the four channels
of their trip counts at the end of the run) and ``supervisor.active_share`` (share of channel-samples tripped).
"""

from __future__ import annotations

import math
import os
import sys
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.constants import ARM_CORNERS, BASE_STEP, UNLIMITED, V_PAPER_LOW
from trailarm.study.cases import ACTUATOR_REALISM, ACTUATORS, SIGNALS
from trailarm.study.errors import MissingInputError, UsageError
from trailarm.study.evaluation.baselines import (
    BASELINES,
    ZERO_TORQUE,
    actuator_applies,
    base_channel_values,
    baseline_setup,
    ssp_parameters,
)
from trailarm.study.evaluation.scenarios import Scenario, make_road
from trailarm.study.paths import BUILD

VEHICLE_SSP = BUILD / "ssp" / "vehicle.ssp"  # the system every baseline is a parameter set of
#: metrics stored per ride signal
RIDE_KEYS = ("weighted_rms", "peak_weighted", "peak", "vdv")
TYRES = ("FL", "FR", "ML", "MR", "RL", "RR")
RECORD = ("acc_heave", "acc_pitch", "acc_driver", "acc_crew") + tuple(f"tau_app_{c}" for c in ARM_CORNERS) + \
    tuple(f"adot_{c}" for c in ARM_CORNERS) + tuple(f"defl_{c}" for c in ARM_CORNERS) + \
    tuple(f"tyre_{c}" for c in TYRES) + ("heave",)
#: window at the end of a run for ``tail_tau_rms`` (RMS of the applied torque, largest arm) [s]
TAIL_S = 2.0
#: the controller output counting a channel's supervisor trips (issue 18 item 4): recorded when the controller has
#: it (:func:`controller_outputs`), summed over the four channels at the end of a run (``metrics["supervisor"]``)
SUPERVISOR_TRIPS = "supervisor_trips"
#: the supervisor's outputs recorded per channel when the controller has them, as ``<output>_<corner>`` columns
SUPERVISOR_OUTPUTS = (SUPERVISOR_TRIPS, "supervisor_active")
#: a job: (scenario, baseline, actuator, controller overrides, plant overrides)
Job = tuple[Scenario, str, str, Mapping[str, Any] | None, Mapping[str, Any] | None]


def simulate(scenario: Scenario, baseline: str, actuator: str, ctrl_overrides: Mapping[str, Any] | None = None,
             plant_overrides: Mapping[str, Any] | None = None, stop_time: float | None = None,
             h: float = BASE_STEP, acc_step: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
    """One in-process closed-loop run (same bits as the SSP run); returns ``time`` and the :data:`RECORD` columns.

    ``acc_step = (t_on, offset)``: an accelerometer offset that appears at ``t_on`` (a drift or a grade change after
    power-up; added to the measured accelerations the channels read), for the offset study.
    """
    from trailarm.plant.realism import Realism
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.inprocess import n_steps_of, vehicle_loop

    ctrl, plant = baseline_setup(baseline, ctrl_overrides)
    tau_fmi = ACTUATORS[actuator]
    tau_max = math.inf if tau_fmi >= UNLIMITED else float(tau_fmi)
    realism = Realism(**{**scenario.realism, **ACTUATOR_REALISM[actuator], **plant, **(plant_overrides or {})})
    base = base_channel_values()
    values = {c: {**base[c], **ctrl, "tau_max": tau_fmi} for c in ARM_CORNERS}
    loop = vehicle_loop(make_road(scenario), VehicleParams(tau_max=tau_max), values, speed=scenario.speed,
                        realism=realism)
    n_steps = n_steps_of(stop_time or scenario.stop_time, h)
    offset = None if acc_step is None else (n_steps_of(acc_step[0], h), acc_step[1])
    sup = [f"ctrl_{c}.{var}" for c in ARM_CORNERS for var in SUPERVISOR_OUTPUTS
           if hasattr(loop.channels[c][0], var)]
    out = loop.run(n_steps, h, RECORD + tuple(sup), jacobi=scenario.coupling == "jacobi", acc_offset=offset)
    for name in sup:  # ctrl_<c>.supervisor_trips -> supervisor_trips_<c>, as engine_result names them
        c, var = name[5:].split(".", 1)
        out[f"{var}_{c}"] = out.pop(name)
    out["time"] = np.arange(n_steps + 1) * h
    return out


def quarter_car_case(mode: str, delay: int, road: Any, stop_time: float, gamma: float | None = None,
                     realism: Any = None, ctrl: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Quarter car + the quarter_car.ssp ALQ channel, in-process, reading the measured outputs; ``delay`` = extra
    steps between command and plant (1 = Jacobi); ``road`` None = the paper bump (25 km/h, time mode). Returns the
    acc_body, arm_angle and tau (applied torque, 0 at t_0) columns and the channel's final ``theta_hat``."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.plant.roads import make_road as plant_road
    from trailarm.study.inprocess import QuarterCarLoop, alq_params, n_steps_of, quarter_car_values

    _, cv = quarter_car_values()
    cv = {**cv, "mode": mode, **(ctrl or {})}
    if gamma is not None:
        cv["gamma"] = gamma
    if road is None:
        road = plant_road("bump", h=0.04, mode="time", speed=V_PAPER_LOW)
    ch = AlqChannel(alq_params(cv))
    loop = QuarterCarLoop(QuarterCar(QuarterCarParams(), road=road, realism=realism), ch,
                          bool(cv.get("use_measured_torque", False)))
    cols = loop.run(n_steps_of(stop_time), BASE_STEP, ["plant.acc_body", "plant.arm_angle", "plant.tau_applied"],
                    actuation_delay=delay)
    tau = cols["plant.tau_applied"].copy()
    tau[0] = 0.0
    return {"acc_body": cols["plant.acc_body"], "arm_angle": cols["plant.arm_angle"], "tau": tau,
            "theta_hat_end": np.array(ch.theta_hat, dtype=float)}


def run_metrics(cols: Mapping[str, np.ndarray], h: float = BASE_STEP) -> dict[str, dict[str, float]]:
    """Ride, actuator and suspension metrics of one run (module docstring)."""
    from trailarm.study.ride import ride_metrics

    fs = 1.0 / h
    m: dict[str, dict[str, float]] = {}
    for sig, (name, w, k) in SIGNALS.items():
        rm = ride_metrics(cols[name], fs, w, k=k)
        m[sig] = {key: float(rm[key]) for key in RIDE_KEYS}
    power: np.ndarray = sum((cols[f"tau_app_{c}"] * cols[f"adot_{c}"] for c in ARM_CORNERS), np.zeros(1))
    absp: np.ndarray = sum((np.abs(cols[f"tau_app_{c}"] * cols[f"adot_{c}"]) for c in ARM_CORNERS), np.zeros(1))
    tail = max(1, int(round(TAIL_S / h)))
    m["actuator"] = {"rms_power": float(np.sqrt(np.mean(power ** 2))), "energy": float(np.sum(absp[1:]) * h),
                     "max_abs_tau": float(max(np.max(np.abs(cols[f"tau_app_{c}"])) for c in ARM_CORNERS)),
                     "tail_tau_rms": float(max(np.sqrt(np.mean(cols[f"tau_app_{c}"][-tail:] ** 2))
                                               for c in ARM_CORNERS))}
    m["suspension"] = {
        "working_space": float(max(np.ptp(cols[f"defl_{c}"]) for c in ARM_CORNERS)),
        "min_tyre_load": float(min(np.min(cols[f"tyre_{c}"]) for c in TYRES)),
        "heave_final": float(cols["heave"][-1]),
    }
    trips = [cols[f"{SUPERVISOR_TRIPS}_{c}"] for c in ARM_CORNERS if f"{SUPERVISOR_TRIPS}_{c}" in cols]
    if trips:  # only when the controller reports its supervisor (issue 18 item 4)
        m["supervisor"] = {"trips": float(sum(float(t[-1]) for t in trips))}
        active = [cols[f"supervisor_active_{c}"] for c in ARM_CORNERS if f"supervisor_active_{c}" in cols]
        if active:  # share of channel-samples tripped
            m["supervisor"]["active_share"] = float(np.mean([np.mean(a[1:]) for a in active]))
    return m


def run_one(scenario: Scenario, baseline: str, actuator: str, ctrl_overrides: Mapping[str, Any] | None = None,
            plant_overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Metrics of one run, or the error that stopped it (picklable)."""
    t0 = _time.perf_counter()
    metrics: dict[str, dict[str, float]] | None
    try:
        cols = simulate(scenario, baseline, actuator, ctrl_overrides, plant_overrides)
        metrics = run_metrics(cols)
        err = None
    except (ArithmeticError, ValueError, RuntimeError) as exc:  # StrutVolumeError is a ValueError
        metrics, err = None, f"{type(exc).__name__}: {exc}"
    return {"scenario": scenario.name, "baseline": baseline, "actuator": actuator, "metrics": metrics,
            "error": err, "wall_s": _time.perf_counter() - t0}


def run_job(job: Job) -> dict[str, Any]:
    """:func:`run_one` of one job tuple (a picklable top-level function for the process pool)."""
    return run_one(*job)


def jobs_for(scenarios: Iterable[Scenario], baselines: Sequence[str] = BASELINES,
             actuators: Sequence[str] = tuple(ACTUATORS), ctrl_overrides: Mapping[str, Any] | None = None,
             plant_overrides: Mapping[str, Any] | None = None) -> list[Job]:
    """(scenario, baseline, actuator, ...) jobs; the zero-torque baselines run once (the actuator does not matter);
    no job where the actuator does not apply to the scenario (:func:`~.baselines.actuator_applies`)."""
    out: list[Job] = []
    for s in scenarios:
        for b in baselines:
            for a in ((actuators[0],) if b in ZERO_TORQUE else actuators):
                if b in ZERO_TORQUE or actuator_applies(s, a):
                    out.append((s, b, a, ctrl_overrides, plant_overrides))
    return out


def progress_bar(total: int, enabled: bool) -> Any:
    """A tqdm bar on stderr for ``total`` held-out runs, or None."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="held-out runs", unit="run", file=sys.stderr, leave=False)


def run_jobs(jobs: Sequence[Job], workers: int | None = None, progress: bool = False) -> list[dict[str, Any]]:
    """Run jobs in at most 2 spawned worker processes (CPU budget of this machine)."""
    workers = max(1, min(workers or 2, 2, len(jobs)))
    if workers == 1:
        return [run_one(*j) for j in jobs]
    bar = progress_bar(len(jobs), progress)
    results = []
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        for r in pool.map(run_job, jobs, chunksize=1):
            results.append(r)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return results


def controller_outputs(ssp: Path) -> set[str]:
    """Output names of the FMUs packed in ``ssp`` other than the plant's (read from their modelDescription.xml; the
    four channels share one controller FMU): tells whether the controller reports :data:`SUPERVISOR_TRIPS`."""
    import io
    import xml.etree.ElementTree as ET
    import zipfile

    names: set[str] = set()
    with zipfile.ZipFile(ssp) as z:
        for member in z.namelist():
            if not member.endswith(".fmu") or Path(member).stem.startswith("Vehicle"):
                continue
            with zipfile.ZipFile(io.BytesIO(z.read(member))) as fmu:
                root = ET.fromstring(fmu.read("modelDescription.xml"))
            names |= {v.get("name", "") for v in root.iter("ScalarVariable") if v.get("causality") == "output"}
    return names


def engine_request(scenario: Scenario, baseline: str, actuator: str, ssp: Path, ssp_sha: str,
                   trips: bool = False) -> dict[str, Any]:
    """The sweep-runner request (study/sweep_runner.py) of one (scenario, baseline, actuator) on ``ssp``: the
    :func:`ssp_parameters`, the scenario's stop time, the :data:`RECORD` columns as ``vehicle.<name>`` (and
    ``ctrl_<c>.supervisor_trips`` when ``trips``), and the Jacobi coupling algorithm for ``coupling = "jacobi"``
    scenarios (else the SSD's, Gauss-Seidel)."""
    record = [f"vehicle.{n}" for n in RECORD]
    if trips:
        record += [f"ctrl_{c}.{var}" for c in ARM_CORNERS for var in SUPERVISOR_OUTPUTS]
    req: dict[str, Any] = {
        "run_id": f"{scenario.name}-{baseline}-{actuator}", "ssp_path": str(ssp), "ssp_sha": ssp_sha,
        "params": ssp_parameters(scenario, baseline, actuator), "stop_time": scenario.stop_time, "metrics": [],
        "record": record, "timeout": None}
    if scenario.coupling == "jacobi":
        req["algorithm"] = "jacobi"
    return req


def engine_result(scenario: Scenario, baseline: str, actuator: str, result: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`run_one`'s dict from a sweep-engine result: :func:`run_metrics` on the recorded series, or the error
    (a failed, timed-out, crashed or lost run is an error entry, never a lost evaluation)."""
    metrics: dict[str, dict[str, float]] | None = None
    err = None
    status = result.get("status", "lost")
    if status != "completed":
        err = f"{status}: {result.get('error') or 'no error text'}"
    else:
        try:
            data = result["series"]["data"]
            cols = {n: np.asarray(data[f"vehicle.{n}"], dtype=np.float64) for n in RECORD}
            for c in ARM_CORNERS:
                for var in SUPERVISOR_OUTPUTS:
                    if f"ctrl_{c}.{var}" in data:
                        cols[f"{var}_{c}"] = np.asarray(data[f"ctrl_{c}.{var}"], dtype=np.float64)
            metrics = run_metrics(cols, h=float(result["step_size"]))
        except (KeyError, TypeError, ArithmeticError, ValueError) as exc:
            metrics, err = None, f"metrics: {type(exc).__name__}: {exc}"
    wall = result.get("wall_time")
    return {"scenario": scenario.name, "baseline": baseline, "actuator": actuator, "metrics": metrics,
            "error": err, "wall_s": float(wall) if wall is not None else math.nan, "worker": result.get("worker", "")}


def run_jobs_engine(jobs: Sequence[Job], workers: int | None = None, progress: bool = False,
                    ssp: Path | None = None, engine: Any = None) -> list[dict[str, Any]]:
    """Run :func:`jobs_for` jobs as SSP runs of ``ssp`` (default build/ssp/vehicle.ssp) through the sweep engine
    (:meth:`trailarm.study.sweep.Engine.map`: a Dask LocalCluster of ``workers`` one-thread workers unless an
    ``engine`` is given); same result dicts, in job order, as :func:`run_jobs` (the in-process reference)."""
    from trailarm.study.sweep import Engine, file_sha256
    from trailarm.study.systems import preferred  # vehicle_all_native.ssp when built (issue 19)

    ssp = Path(ssp) if ssp is not None else preferred(VEHICLE_SSP)
    if not ssp.is_file():
        raise MissingInputError(f"{ssp} is missing: run `trailarm build` (make fmus) first")
    for j in jobs:
        if j[3] or j[4]:
            raise UsageError("run_jobs_engine: controller/plant overrides are an in-process tuning feature; "
                             "use run_jobs for them")
    sha = file_sha256(ssp)
    trips = SUPERVISOR_TRIPS in controller_outputs(ssp)
    requests = [engine_request(s, b, a, ssp, sha, trips) for s, b, a, *_ in jobs]
    results: list[dict[str, Any] | None] = [None] * len(jobs)
    bar = progress_bar(len(jobs), progress)

    def on_result(i: int, result: dict[str, Any]) -> None:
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
    done: list[dict[str, Any]] = []
    for i, r in enumerate(results):  # Engine.map reports every job; a gap would be a bug, still not a lost run
        if r is None:
            s, b, a, *_ = jobs[i]
            r = engine_result(s, b, a, {"status": "lost", "error": "no result from the sweep engine"})
        done.append(r)
    return done
