"""``make bench``: the project's performance figures, measured in one run on one machine.

Writes ``out/bench.json`` (every key with median, min, max and the individual runs) and rewrites the table between
the ``bench:begin``/``bench:end`` markers of ``docs/performance.md`` (the rest of that file -- machine notes,
profiles, analysis -- is left alone).

Every FMU-loading measurement runs in a fresh interpreter (pythonfmu FMUs share one interpreter and ``sys.modules``
per process, fmi-notes §1.3), and so does every in-process one, so each starts from the same state. Repeated runs
are interleaved (co-simulation, in-process, libcosim, co-simulation, ...) and every ratio is taken pair by pair
within one repeat; the JSON keeps each figure's median, min, max and runs.

Usage::

    .venv/bin/python bench/run.py                 # full run (about 15-25 min on a 2-core machine)
    .venv/bin/python bench/run.py --quick         # seconds-scale smoke run (what tests/test_bench.py checks)
    .venv/bin/python bench/run.py --repeats 5 --only controller,quarter_car
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
QC_SSP = REPO / "build" / "ssp" / "quarter_car.ssp"
VEH_SSP = REPO / "build" / "ssp" / "vehicle.ssp"
VEH_NATIVE_SSP = REPO / "build" / "ssp" / "vehicle_native.ssp"
NATIVE_FMU = REPO / "build" / "fmus" / "AlqControllerNative.fmu"
VEH_EXUDYN_SSP = REPO / "build" / "ssp" / "vehicle_exudyn.ssp"  # issue 14: the plant rebuilt in Exudyn
DOC = REPO / "docs" / "performance.md"
OUT = REPO / "out" / "bench.json"
BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"
CORNERS = ("FL", "FR", "ML", "MR")
CHANNEL_ACC = {"FL": "acc_driver", "FR": "acc_driver", "ML": "acc_hull_mid", "MR": "acc_hull_mid"}

#: recorded every step, identically by the co-simulation and the in-process loop (the ratios compare like with like)
QC_RECORD = ["plant.arm_angle", "plant.acc_body", "plant.tau_applied", "plant.body_z", "controller.tau_cmd"]
VEH_RECORD = ([f"vehicle.{n}" for n in ("acc_heave", "acc_pitch", "acc_driver", "acc_crew", "heave", "pitch")]
              + [f"vehicle.a_{c}" for c in CORNERS] + [f"vehicle.tau_app_{c}" for c in CORNERS]
              + [f"ctrl_{c}.tau_cmd" for c in CORNERS])

#: key -> (unit, what, target as (op, value) or None)
KEYS: dict[str, tuple[str, str, tuple[str, float] | None]] = {
    "controller_step_us": ("us", "median us per ALQ channel step, in-process (quarter car on the bump, closed loop)",
                           ("<=", 25.0)),
    "controller_fmu_step_us": ("us", "the same through AlqController.fmu via FMPy (setReal 3, doStep, getReal 1)",
                               None),
    "quarter_car_rtf": ("x", "simulated s / wall s, build/ssp/quarter_car.ssp, our master, Gauss-Seidel",
                        (">=", 30.0)),
    "vehicle_rtf": ("x", "simulated s / wall s, build/ssp/vehicle.ssp (Vehicle + 4 controllers), our master, "
                    "Gauss-Seidel", (">=", 5.0)),
    "vehicle_inprocess_rtf": ("x", "the same models stepped in-process, no FMI", None),
    "fmi_overhead_ratio": ("x", "vehicle co-simulation wall / in-process wall (pair by pair)", ("<=", 1.3)),
    "libcosim_speedup": ("x", "libcosim wall / our master's wall on vehicle.ssp (pair by pair)", (">=", 5.0)),
    "rss_growth_ratio": ("x", "peak RSS of a 600 s vehicle run / of a 60 s run, all outputs recorded (streamed CSV)",
                         ("<=", 1.2)),
    "report_wall_s": ("s", "wall time of the whole `trailarm report` (all paper cases, plots)", None),
    "quarter_car_master_us_per_step": ("us", "us per 1 kHz step of quarter_car.ssp through our master", None),
    "quarter_car_inprocess_us_per_step": ("us", "the same plant + controller objects stepped in-process, no FMI",
                                          None),
    "quarter_car_libcosim_us_per_step": ("us", "the same SSP through libcosim", None),
    "quarter_car_master_overhead_ratio": ("x", "quarter car: master wall / in-process wall (pair by pair)",
                                          ("<=", 1.3)),
    "quarter_car_libcosim_speedup": ("x", "quarter car: libcosim wall / master wall (pair by pair)", (">=", 5.0)),
    "libcosim_overhead_ratio": ("x", "vehicle: co-simulation overhead only, (libcosim - in-process) / (master - "
                                "in-process), CPU seconds of the same-length runs (pair by pair)", None),
    "quarter_car_libcosim_overhead_ratio": ("x", "quarter car: the same overhead-only ratio", None),
    "native_channel_step_us": ("us", "C channel step alone (controller/native), timed in C over a recorded 100 s "
                               "closed-loop input (quarter car, bump), median of passes", ("<=", 0.5)),
    "native_controller_fmu_step_us": ("us", "AlqControllerNative.fmu via FMPy raw calls (setReal 3, doStep, getReal "
                                      "1), ctypes crossings included, same inputs", ("<=", 2.0)),
    "vehicle_native_rtf": ("x", "simulated s / wall s, build/ssp/vehicle_native.ssp (Vehicle + 4 native "
                           "controllers), our master, Gauss-Seidel", None),
    "vehicle_native_rtf_ratio": ("x", "vehicle_native_rtf / vehicle_rtf, pair by pair in the same run",
                                 (">=", 1.4)),
    "vehicle_exudyn_rtf": ("x", "simulated s / wall s, build/ssp/vehicle_exudyn.ssp (VehicleExudyn + 4 controllers, "
                           "the swap), our master, Gauss-Seidel", (">=", 1.0)),
    "sweep_speedup_2w": ("x", "`trailarm sweep` of 8 vehicle runs (bump, 4 speeds x passive/ALQ): wall of the runs "
                         "with 1 worker / with 2 workers (LocalCluster and runner start-up excluded)",
                         (">=", 1.8)),
    "sweep_overhead_ratio": ("x", "the same sweep on 1 worker: wall per run / a plain in-process Master run of the "
                             "same case (system loaded once, same recorded outputs)", ("<=", 1.05)),
}

FULL = {
    "repeats": 3,
    "controller_steps": 12_000, "controller_warmup": 1_000,
    "qc_stop": 8.0, "veh_stop": 8.0, "qc_libcosim_stop": 2.0, "veh_libcosim_stop": 1.0,
    "rss_short": 60.0, "rss_long": 600.0, "rss_repeats": 1,
    "report": {"cases": None, "plots": True},
    "native_record_stop": 100.0, "native_fmu_steps": 20_000,
    "sweep_stop": 8.0,
}
QUICK = {
    "repeats": 1,
    "controller_steps": 2_000, "controller_warmup": 200,
    "qc_stop": 0.5, "veh_stop": 0.3, "qc_libcosim_stop": 0.1, "veh_libcosim_stop": 0.05,
    "rss_short": 0.2, "rss_long": 1.0, "rss_repeats": 1,
    "report": {"cases": ["bump_25"], "actuators": ["ideal"], "plots": False},
    "native_record_stop": 100.0, "native_fmu_steps": 5_000,
    "sweep_stop": 1.0, "native_plant_steps": 2_000,
}


# ================================================================================================ workers
# Each worker runs in its own interpreter (``bench/run.py --worker NAME ARGS_JSON``) and prints one JSON line.

def _road_from(values: dict[str, Any]):
    """The road a plant FMU builds from its road parameters (fmus/plant_vars.make_road_from, mirrored)."""
    from trailarm.plant.roads import make_road

    kind = str(values.get("road_kind", "bump")).lower()
    if kind in ("flat", "external"):
        return None
    sides = {"both": (True, True), "left": (True, False), "right": (False, True)}[
        str(values.get("road_sides", "both")).lower()]
    if float(values.get("road_t0", 0.0)) != 0.0:
        raise NotImplementedError("bench: road_t0 != 0 is not mirrored")
    if kind == "iso8608":
        return make_road("iso8608", road_class=str(values.get("road_class", "C")), speed=float(values["road_speed"]),
                         seed=int(values.get("road_seed", 0)), lateral=str(values.get("road_lateral", "identical")))
    return make_road(kind, h=float(values.get("road_h", 0.04)), mode=str(values.get("road_mode", "time")),
                     speed=float(values.get("road_speed", 25 / 3.6)), sides=sides)


def _ssp_parameters(path: Path) -> dict[str, dict[str, Any]]:
    from trailarm.cosim.ssp import load_system

    system = load_system(path)
    try:
        return {c: dict(v) for c, v in system.parameters.items()}
    finally:
        system.close()


def _save(arrays: dict[str, Any], path: str | None) -> None:
    if path:
        import numpy as np

        np.savez(path, **{k: np.asarray(v) for k, v in arrays.items()})


def w_controller(args: dict) -> dict:
    """ALQ channel per-step cost in-process: the quarter car of quarter_car.ssp in closed loop, only ch.step timed."""
    import numpy as np

    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.study.inprocess import alq_params

    params = _ssp_parameters(QC_SSP)
    qc = QuarterCar(QuarterCarParams(tau_max=math.inf), road=_road_from(params["plant"]))
    ch = AlqChannel(alq_params(params["controller"]))
    ch.reset(qc.arm_angle)
    measured = bool(params["controller"].get("use_measured_torque", False))
    n = int(args["steps"])
    pc = time.perf_counter_ns
    dts = np.empty(n)
    inputs = np.empty((n, 3))
    taus = np.empty(n)
    for k in range(n):
        y, acc, ta = qc.arm_angle, qc.acc_body, (qc.tau_applied if measured else math.nan)
        t0 = pc()
        tau = ch.step(y, acc, ta)
        dts[k] = pc() - t0
        inputs[k] = (y, acc, ta)
        taus[k] = tau
        qc.step(k * 1e-3, 1e-3, tau)
    us = dts[int(args["warmup"]):] / 1e3
    every = ch.params.gain_update_steps
    idx = np.arange(int(args["warmup"]), n) + 1  # step_index after the call
    lq = us[idx % every == 0]
    plain = us[idx % every != 0]
    _save({"inputs": inputs, "tau": taus}, args.get("save"))
    return {"median_us": float(np.median(us)), "mean_us": float(np.mean(us)), "p90_us": float(np.percentile(us, 90)),
            "p99_us": float(np.percentile(us, 99)), "lq_step_median_us": float(np.median(lq)) if lq.size else None,
            "plain_step_median_us": float(np.median(plain)), "gain_update_steps": every, "steps": int(us.size)}


def w_controller_fmu(args: dict) -> dict:
    """The same inputs replayed through AlqController.fmu (raw FMPy function pointers, preallocated ctypes arrays;
    also FMPy's FMU2Slave list API), the command checked bit for bit against the in-process channel."""
    import numpy as np

    from trailarm.cosim.fmi import FmuArchive, Instance, ValueBlock, read_model
    from trailarm.cosim.ssp import load_system

    system = load_system(QC_SSP)
    try:
        comp = system.components["controller"]
        values = dict(system.parameters["controller"])
        rec = np.load(args["inputs"])
        inputs, tau_ref = rec["inputs"], rec["tau"]
        model = read_model(comp.path)
        out = {}
        for api in ("raw", "fmpy"):
            archive = FmuArchive(model)
            inst = Instance(archive, "controller")
            inst.instantiate(logging_on=False)
            inst.check(inst.setup_experiment(0.0, None), "fmi2SetupExperiment")
            variables = [model.variables[k] for k in values]
            inst.check(inst.set_values(variables, list(values.values())), "parameters")
            ins = ValueBlock("Real", [model.variables[k] for k in ("arm_angle", "acc_vertical", "tau_applied")])
            outs = ValueBlock("Real", [model.variables["tau_cmd"]])
            for j in range(3):
                ins.values[j] = float(inputs[0, j])
            inst.check(inst.set(ins), "set inputs")
            inst.check(inst.enter_initialization_mode(), "enter")
            inst.check(inst.exit_initialization_mode(), "exit")
            n = len(inputs)
            dts = np.empty(n)
            taus = np.empty(n)
            pc = time.perf_counter_ns
            rows = inputs.tolist()
            if api == "raw":
                f = inst.functions
                set_real, do_step, get_real = f["fmi2SetReal"], f["fmi2DoStep"], f["fmi2GetReal"]
                c, ivr, iv, ovr, ov = inst.component, ins.vrs, ins.values, outs.vrs, outs.values
                for k in range(n):
                    y, acc, ta = rows[k]
                    t0 = pc()
                    iv[0] = y
                    iv[1] = acc
                    iv[2] = ta
                    s1 = set_real(c, ivr, 3, iv)
                    s2 = do_step(c, k * 1e-3, 1e-3, 1)
                    s3 = get_real(c, ovr, 1, ov)
                    tau = ov[0]
                    dts[k] = pc() - t0
                    if s1 | s2 | s3:
                        raise RuntimeError(f"FMU status {s1}/{s2}/{s3} at step {k}")
                    taus[k] = tau
            else:
                slave = inst.slave
                slave.component = inst.component
                vrs_in = [v.vr for v in (model.variables[k] for k in ("arm_angle", "acc_vertical", "tau_applied"))]
                vrs_out = [model.variables["tau_cmd"].vr]
                for k in range(n):
                    row = rows[k]
                    t0 = pc()
                    slave.setReal(vrs_in, row)
                    slave.doStep(k * 1e-3, 1e-3)
                    tau = slave.getReal(vrs_out)[0]
                    dts[k] = pc() - t0
                    taus[k] = tau
            inst.close()
            archive.cleanup()
            us = dts[int(args["warmup"]):] / 1e3
            out[api] = {"median_us": float(np.median(us)), "mean_us": float(np.mean(us)),
                        "p99_us": float(np.percentile(us, 99)),
                        "bitwise_equal_to_inprocess": bool(np.array_equal(taus, tau_ref))}
        return out
    finally:
        system.close()


def w_native_record(args: dict) -> dict:
    """Record the controller inputs of a closed-loop quarter-car run on the bump (in-process Python loop) as raw
    doubles for bench/native_bench.c, and the Python channel's final torque over them."""
    import numpy as np

    from trailarm.study.inprocess import run_quarter_car

    out = run_quarter_car(float(args["stop"]))
    rows = np.column_stack([out["arm_angle"][:-1], out["acc_body"][:-1], out["tau_applied"][:-1]])
    rows.astype("<f8").tofile(args["path"])
    np.save(args["path"] + ".tau.npy", out["tau_cmd"][1:])
    return {"steps": int(len(rows)), "final_tau": float(out["tau_cmd"][-1])}


def w_native_fmu(args: dict) -> dict:
    """AlqControllerNative.fmu through FMPy's raw function pointers on recorded inputs (like w_controller_fmu)."""
    import numpy as np

    from trailarm.cosim.fmi import FmuArchive, Instance, ValueBlock, read_model

    rows = np.fromfile(args["path"], dtype="<f8").reshape(-1, 3)[: int(args["steps"])]
    tau_ref = np.load(args["path"] + ".tau.npy")[: len(rows)]
    model = read_model(NATIVE_FMU)
    archive = FmuArchive(model)
    inst = Instance(archive, "controller")
    inst.instantiate(logging_on=False)
    inst.check(inst.setup_experiment(0.0, None), "fmi2SetupExperiment")
    ins = ValueBlock("Real", [model.variables[k] for k in ("arm_angle", "acc_vertical", "tau_applied")])
    outs = ValueBlock("Real", [model.variables["tau_cmd"]])
    for j in range(3):
        ins.values[j] = float(rows[0, j])
    inst.check(inst.set(ins), "set inputs")
    inst.check(inst.enter_initialization_mode(), "enter")
    inst.check(inst.exit_initialization_mode(), "exit")
    f = inst.functions
    set_real, do_step, get_real = f["fmi2SetReal"], f["fmi2DoStep"], f["fmi2GetReal"]
    c, ivr, iv, ovr, ov = inst.component, ins.vrs, ins.values, outs.vrs, outs.values
    n = len(rows)
    dts, taus = np.empty(n), np.empty(n)
    pc = time.perf_counter_ns
    data = rows.tolist()
    for k in range(n):
        y, acc, ta = data[k]
        t0 = pc()
        iv[0] = y
        iv[1] = acc
        iv[2] = ta
        s1 = set_real(c, ivr, 3, iv)
        s2 = do_step(c, k * 1e-3, 1e-3, 1)
        s3 = get_real(c, ovr, 1, ov)
        tau = ov[0]
        dts[k] = pc() - t0
        if s1 | s2 | s3:
            raise RuntimeError(f"FMU status {s1}/{s2}/{s3} at step {k}")
        taus[k] = tau
    floor = np.empty(n)  # the same three ctypes crossings doing nothing (nvr = 0): the host-side floor
    for k in range(n):
        t0 = pc()
        set_real(c, ivr, 0, iv)
        get_real(c, ovr, 0, ov)
        get_real(c, ovr, 0, ov)
        floor[k] = pc() - t0
    inst.close()
    archive.cleanup()
    us = dts[int(args["warmup"]):] / 1e3
    peak = float(np.max(np.abs(tau_ref)))
    return {"median_us": float(np.median(us)), "mean_us": float(np.mean(us)), "p99_us": float(np.percentile(us, 99)),
            "ctypes_floor_median_us": float(np.median(floor[int(args["warmup"]):] / 1e3)),
            "max_rel_error_vs_python": float(np.max(np.abs(taus - tau_ref)) / peak)}


def w_cosim(args: dict) -> dict:
    """One run of an SSP through our master (recording ``names`` every step); loop wall = the stepping only."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder

    t0 = time.perf_counter()
    rec = Recorder(args["names"], path=args.get("csv"))
    with Master(args["ssp"], algorithm=args.get("algorithm", "gauss-seidel"), observers=[rec]) as master:
        res = master.run(float(args["stop"]))
    total = time.perf_counter() - t0
    if res.status != "completed":
        raise RuntimeError(f"run stopped: {res.error}")
    meta = res.meta
    if args.get("save"):
        _save({n: res[n] for n in args["names"]}, args["save"])
    return {"wall_s": meta["wall_time"], "cpu_s": meta["cpu_time"], "total_s": total, "init_s": meta["init_time"],
            "steps": meta["n_steps"],
            "sim_s": meta["n_steps"] * meta["step_size"],
            "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}


def w_inprocess(args: dict) -> dict:
    """The same plant and controller objects the FMUs wrap, stepped in-process in the SSP's Gauss-Seidel order,
    recording the same signals every step."""
    import numpy as np

    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    system, stop, h = args["system"], float(args["stop"]), 1e-3
    names = args["names"]
    n_steps = int(round(stop / h))
    buf = np.empty((n_steps + 1, len(names)))
    if system == "quarter_car":
        from trailarm.plant.params import QuarterCarParams
        from trailarm.plant.quarter_car import QuarterCar

        params = _ssp_parameters(QC_SSP)
        qc = QuarterCar(QuarterCarParams(tau_max=math.inf), road=_road_from(params["plant"]))
        ch = AlqChannel(alq_params(params["controller"]))
        ch.reset(qc.arm_angle)
        measured = bool(params["controller"].get("use_measured_torque", False))
        getters = [(lambda a: (lambda: getattr(qc, a)))(n.split(".", 1)[1]) if n.startswith("plant.")
                   else (lambda a: (lambda: getattr(ch, a)))(n.split(".", 1)[1]) for n in names]
        t0, c0 = time.perf_counter(), time.process_time()
        buf[0] = [g() for g in getters]
        for n in range(n_steps):
            tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied if measured else math.nan)
            qc.step(n * h, h, tau)
            buf[n + 1] = [g() for g in getters]
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    else:
        from trailarm.plant.vehicle import Vehicle
        from trailarm.plant.vehicle_params import VehicleParams

        params = _ssp_parameters(VEH_SSP)
        vp = params["vehicle"]
        veh = Vehicle(VehicleParams(tau_max=math.inf), road=_road_from(vp), speed=float(vp.get("road_speed", 25 / 3.6)))
        chans = []
        for c in CORNERS:
            values = dict(params[f"ctrl_{c}"])
            ch = AlqChannel(alq_params(values))
            ch.reset(veh.outputs[f"a_{c}"])
            chans.append((ch.step, f"a_{c}", CHANNEL_ACC[c], f"tau_app_{c}" if values.get("use_measured_torque")
                          else None, ch))
        veh_cols = [n.split(".", 1)[1] for n in names if n.startswith("vehicle.")]
        ctl = {c: ch for c, (_, _, _, _, ch) in zip(CORNERS, chans, strict=True)}
        ctl_cols = [(ctl[n.split(".")[0][5:]], n.split(".", 1)[1]) for n in names if n.startswith("ctrl_")]
        if [n for n in names if n.startswith("vehicle.")] + [n for n in names if n.startswith("ctrl_")] != names:
            raise ValueError("bench: vehicle names must come before controller names")
        taus = [0.0, 0.0, 0.0, 0.0]
        step = veh.step

        def row() -> list[float]:
            o = veh.outputs
            return [o[k] for k in veh_cols] + [getattr(ch, a) for ch, a in ctl_cols]

        t0, c0 = time.perf_counter(), time.process_time()
        buf[0] = row()
        for n in range(n_steps):
            o = veh.outputs
            for i, (chstep, a, acc, tap, _) in enumerate(chans):
                taus[i] = chstep(o[a], o[acc], o[tap] if tap else math.nan)
            step(n * h, h, taus)
            buf[n + 1] = row()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if args.get("save"):
        _save({n: buf[:, i] for i, n in enumerate(names)}, args["save"])
    return {"wall_s": wall, "cpu_s": cpu, "steps": n_steps, "sim_s": n_steps * h}


def w_libcosim(args: dict) -> dict:
    """The SSP through libcosim (fmi-notes §3.1 recipe), with a last-value observer; wall = simulate_until only."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    t0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(args["ssp"]), step_size=int(1e6))
    if args.get("observer", True):
        ex.add_observer(CosimObserver.create_last_value())
    stop_ns = int(round(float(args["stop"]) * 1e9))
    t1, c1 = time.perf_counter(), time.process_time()
    ok = ex.simulate_until(stop_ns)
    wall, cpu = time.perf_counter() - t1, time.process_time() - c1
    if not ok:
        raise RuntimeError("libcosim simulate_until failed")
    steps = int(round(float(args["stop"]) / 1e-3))
    return {"wall_s": wall, "cpu_s": cpu, "total_s": time.perf_counter() - t0, "steps": steps, "sim_s": steps * 1e-3}


def w_rss(args: dict) -> dict:
    """Peak RSS of a vehicle.ssp run recording *all* outputs every step, streamed to a CSV (deleted afterwards)."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder

    csv = Path(args["csv"])
    rec = Recorder(None, path=csv)
    with Master(VEH_SSP, observers=[rec]) as master:
        res = master.run(float(args["stop"]))
    if res.status != "completed":
        raise RuntimeError(f"run stopped: {res.error}")
    size = csv.stat().st_size
    columns = len(rec.names)
    csv.unlink()
    Path(f"{csv}.json").unlink(missing_ok=True)
    return {"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "wall_s": res.meta["wall_time"],
            "steps": res.meta["n_steps"], "csv_bytes": size, "columns": columns}


SWEEP_SPEEDS = (10.0 / 3.6, 25.0 / 3.6, 40.0 / 3.6, 55.0 / 3.6)
SWEEP_OUTPUTS = ("acc_heave", "acc_pitch", "acc_driver", "acc_crew")  # the report's ride set (sweep default)


def w_sweep_plain(args: dict) -> dict:
    """The sweep's 8 runs as plain in-process Master runs (system loaded once, the same recorded outputs), each timed
    from Master() to close."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.cosim.ssp import load_system

    system = load_system(args["ssp"])
    walls, cpus = [], []
    try:
        for params in args["runs"]:
            t0, c0 = time.perf_counter(), time.process_time()
            with Master(system, params=params, observers=[Recorder([f"vehicle.{o}" for o in SWEEP_OUTPUTS])]) as m:
                res = m.run(float(args["stop"]))
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            if res.status != "completed":
                raise RuntimeError(f"run stopped: {res.error}")
    finally:
        system.close()
    return {"walls_s": walls, "cpus_s": cpus}


WORKERS = {"controller": w_controller, "controller_fmu": w_controller_fmu, "cosim": w_cosim,
           "inprocess": w_inprocess, "libcosim": w_libcosim, "rss": w_rss, "native_record": w_native_record,
           "native_fmu": w_native_fmu, "sweep_plain": w_sweep_plain}


def run_worker(name: str, args: dict, timeout: float = 3600.0) -> dict:
    """Run one worker in a fresh interpreter and return its JSON result."""
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", name, json.dumps(args)],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)
    if proc.returncode != 0:
        raise RuntimeError(f"bench worker {name} failed (rc {proc.returncode}):\n{proc.stdout[-3000:]}\n"
                           f"{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ================================================================================================ driver
def _stat(values: list[float]) -> dict[str, Any]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "runs": list(values)}


def _equal(a: str, b: str, names: list[str]) -> bool:
    import numpy as np

    with np.load(a) as x, np.load(b) as y:
        return all(np.array_equal(x[n], y[n]) for n in names)


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import fmpy
    import numpy
    import pythonfmu

    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = round(int(line.split()[1]) / 1024 / 1024, 1)
    except OSError:
        pass
    try:
        from importlib.metadata import version

        libcosim = version("libcosimpy")
    except Exception:
        libcosim = None
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": mem, "os": f"{platform.system()} {platform.release()}",
            "python": platform.python_version(), "implementation": platform.python_implementation(),
            "numpy": numpy.__version__, "fmpy": fmpy.__version__, "pythonfmu": pythonfmu.__version__,
            "libcosimpy": libcosim, "load_average_start": list(os.getloadavg())}


def _git_revision() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=5)
        rev = out.stdout.strip() or None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return f"{rev}{'+dirty' if dirty else ''}" if rev else None
    except (OSError, subprocess.SubprocessError):
        return None


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def bench_controller(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    runs, fmu_raw, fmu_api, detail = [], [], [], []
    for r in range(cfg["repeats"]):
        save = str(tmp / f"ctrl_inputs_{r}.npz")
        d = run_worker("controller", {"steps": cfg["controller_steps"], "warmup": cfg["controller_warmup"],
                                      "save": save})
        f = run_worker("controller_fmu", {"inputs": save, "warmup": cfg["controller_warmup"]})
        runs.append(d["median_us"])
        fmu_raw.append(f["raw"]["median_us"])
        fmu_api.append(f["fmpy"]["median_us"])
        detail.append({"inprocess": d, "fmu": f})
        log(f"  controller: in-process {d['median_us']:.1f} us (mean {d['mean_us']:.1f}), FMU "
            f"{f['raw']['median_us']:.1f} us raw / {f['fmpy']['median_us']:.1f} us FMU2Slave")
    results["controller_step_us"] = _stat(runs)
    results["controller_fmu_step_us"] = _stat(fmu_raw)
    extra["controller"] = {
        "fmu_fmpy_fmu2slave_median_us": _stat(fmu_api),
        "mean_us": _stat([d["inprocess"]["mean_us"] for d in detail]),
        "p99_us": _stat([d["inprocess"]["p99_us"] for d in detail]),
        "lq_step_median_us": _stat([d["inprocess"]["lq_step_median_us"] for d in detail]),
        "plain_step_median_us": _stat([d["inprocess"]["plain_step_median_us"] for d in detail]),
        "fmu_mean_us": _stat([d["fmu"]["raw"]["mean_us"] for d in detail]),
        "fmu_bitwise_equal_to_inprocess": all(d["fmu"][a]["bitwise_equal_to_inprocess"]
                                              for d in detail for a in ("raw", "fmpy")),
        "steps_per_run": detail[0]["inprocess"]["steps"],
        "gain_update_steps": detail[0]["inprocess"]["gain_update_steps"],
    }


def bench_system(system: str, cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    ssp, names = (QC_SSP, QC_RECORD) if system == "quarter_car" else (VEH_SSP, VEH_RECORD)
    stop = cfg["qc_stop"] if system == "quarter_car" else cfg["veh_stop"]
    lstop = cfg["qc_libcosim_stop"] if system == "quarter_car" else cfg["veh_libcosim_stop"]
    master_us, inproc_us, lib_us, ratio, speed, equal, rtf, rtf_in, over = [], [], [], [], [], [], [], [], []
    cpu_m, cpu_i = [], []
    for r in range(cfg["repeats"]):
        a, b = str(tmp / f"{system}_cosim_{r}.npz"), str(tmp / f"{system}_inproc_{r}.npz")
        m = run_worker("cosim", {"ssp": str(ssp), "stop": stop, "names": names, "save": a})
        i = run_worker("inprocess", {"system": system, "stop": stop, "names": names, "save": b})
        m2 = run_worker("cosim", {"ssp": str(ssp), "stop": lstop, "names": names})
        lc = run_worker("libcosim", {"ssp": str(ssp), "stop": lstop})
        i2 = run_worker("inprocess", {"system": system, "stop": lstop, "names": names})
        equal.append(_equal(a, b, names))
        # CPU seconds (all threads): robust to a loaded machine; undefined if the master shows no overhead at all
        denominator = m2["cpu_s"] - i2["cpu_s"]
        if denominator > 0.0:
            over.append((lc["cpu_s"] - i2["cpu_s"]) / denominator)
        master_us.append(m["wall_s"] / m["steps"] * 1e6)
        cpu_m.append(m["cpu_s"] / m["steps"] * 1e6)
        cpu_i.append(i["cpu_s"] / i["steps"] * 1e6)
        inproc_us.append(i["wall_s"] / i["steps"] * 1e6)
        lib_us.append(lc["wall_s"] / lc["steps"] * 1e6)
        rtf.append(m["sim_s"] / m["wall_s"])
        rtf_in.append(i["sim_s"] / i["wall_s"])
        ratio.append(m["wall_s"] / i["wall_s"])
        speed.append(lc["wall_s"] / m2["wall_s"])
        log(f"  {system}: master {master_us[-1]:.1f} us/step (RTF {rtf[-1]:.2f}), in-process {inproc_us[-1]:.1f}, "
            f"libcosim {lib_us[-1]:.1f}; ratio {ratio[-1]:.3f}, libcosim/master {speed[-1]:.1f} (overhead only "
            f"{over[-1] if over else math.nan:.1f}), bitwise equal {equal[-1]}")
    if system == "quarter_car":
        results["quarter_car_rtf"] = _stat(rtf)
        results["quarter_car_master_us_per_step"] = _stat(master_us)
        results["quarter_car_inprocess_us_per_step"] = _stat(inproc_us)
        results["quarter_car_libcosim_us_per_step"] = _stat(lib_us)
        results["quarter_car_master_overhead_ratio"] = _stat(ratio)
        results["quarter_car_libcosim_speedup"] = _stat(speed)
        if over:
            results["quarter_car_libcosim_overhead_ratio"] = _stat(over)
    else:
        results["vehicle_rtf"] = _stat(rtf)
        results["vehicle_inprocess_rtf"] = _stat(rtf_in)
        results["fmi_overhead_ratio"] = _stat(ratio)
        results["libcosim_speedup"] = _stat(speed)
        if over:
            results["libcosim_overhead_ratio"] = _stat(over)
    extra[system] = {"master_us_per_step": _stat(master_us), "inprocess_us_per_step": _stat(inproc_us),
                     "master_cpu_us_per_step": _stat(cpu_m), "inprocess_cpu_us_per_step": _stat(cpu_i),
                     "cpu_overhead_ratio": _stat([a / b for a, b in zip(cpu_m, cpu_i, strict=True)]),
                     "libcosim_us_per_step": _stat(lib_us), "cosim_equals_inprocess_bitwise": all(equal),
                     "stop_time_s": stop, "libcosim_stop_time_s": lstop, "recorded": names}


def bench_native(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    """The native controller (issue 12): C step, FMU step through FMPy, and the vehicle with native controllers."""
    from trailarm.fmus.native_build import CFLAGS, controller_sources

    rec = str(tmp / "native_inputs.bin")
    r0 = run_worker("native_record", {"stop": cfg["native_record_stop"], "path": rec})
    exe = tmp / "native_bench"
    src = controller_sources()
    subprocess.run(["cc", *CFLAGS, f"-I{src}", str(REPO / "bench" / "native_bench.c"), *map(str, sorted(src.glob(
        "*.c"))), "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    c_us, fmu_us, ratio, rtf_n, rtf_p, err, floor_us = [], [], [], [], [], [], []
    for _ in range(cfg["repeats"]):
        proc = subprocess.run([str(exe), rec, "5"], check=True, capture_output=True, text=True)
        d = json.loads(proc.stdout)
        c_us.append(d["median_us"])
        f = run_worker("native_fmu", {"path": rec, "steps": cfg["native_fmu_steps"], "warmup": 1000})
        fmu_us.append(f["median_us"])
        floor_us.append(f["ctypes_floor_median_us"])
        err.append(f["max_rel_error_vs_python"])
        p = run_worker("cosim", {"ssp": str(VEH_SSP), "stop": cfg["veh_stop"], "names": VEH_RECORD})
        nat = run_worker("cosim", {"ssp": str(VEH_NATIVE_SSP), "stop": cfg["veh_stop"], "names": VEH_RECORD})
        rtf_p.append(p["sim_s"] / p["wall_s"])
        rtf_n.append(nat["sim_s"] / nat["wall_s"])
        ratio.append(rtf_n[-1] / rtf_p[-1])
        log(f"  native: C step {c_us[-1]:.3f} us, FMU {fmu_us[-1]:.2f} us (3 empty ctypes calls "
            f"{floor_us[-1]:.2f} us; max rel. error vs Python "
            f"{err[-1]:.2g}), vehicle_native RTF {rtf_n[-1]:.2f} vs vehicle {rtf_p[-1]:.2f} (x{ratio[-1]:.2f})")
    results["native_channel_step_us"] = _stat(c_us)
    results["native_controller_fmu_step_us"] = _stat(fmu_us)
    results["vehicle_native_rtf"] = _stat(rtf_n)
    results["vehicle_native_rtf_ratio"] = _stat(ratio)
    extra["native"] = {"recorded_steps": r0["steps"], "c_final_tau_vs_python": [d["final_tau"], r0["final_tau"]],
                       "fmu_max_rel_error_vs_python": max(err), "vehicle_rtf_same_run": _stat(rtf_p),
                       "fmu_ctypes_floor_us": _stat(floor_us)}


def bench_rss(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    ratios, short, long_ = [], [], []
    for r in range(cfg["rss_repeats"]):
        s = run_worker("rss", {"stop": cfg["rss_short"], "csv": str(tmp / f"rss_short_{r}.csv")})
        g = run_worker("rss", {"stop": cfg["rss_long"], "csv": str(tmp / f"rss_long_{r}.csv")})
        short.append(s)
        long_.append(g)
        ratios.append(g["maxrss_kb"] / s["maxrss_kb"])
        log(f"  rss: {cfg['rss_short']:g} s run {s['maxrss_kb'] / 1024:.1f} MiB, {cfg['rss_long']:g} s run "
            f"{g['maxrss_kb'] / 1024:.1f} MiB ({g['csv_bytes'] / 1e6:.0f} MB CSV, {g['columns']} columns, "
            f"{g['wall_s']:.0f} s wall): ratio {ratios[-1]:.3f}")
    results["rss_growth_ratio"] = _stat(ratios)
    extra["rss"] = {"short_s": cfg["rss_short"], "long_s": cfg["rss_long"],
                    "short_maxrss_mib": _stat([s["maxrss_kb"] / 1024 for s in short]),
                    "long_maxrss_mib": _stat([g["maxrss_kb"] / 1024 for g in long_]),
                    "long_csv_mb": long_[0]["csv_bytes"] / 1e6, "columns": long_[0]["columns"],
                    "long_wall_s": _stat([g["wall_s"] for g in long_])}


def bench_report(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    walls = []
    rc = cfg["report"]
    for r in range(cfg["repeats"]):
        out = tmp / f"report_{r}"
        cmd = [sys.executable, "-m", "trailarm", "report", "--out", str(out)]
        for c in rc.get("cases") or []:
            cmd += ["--case", c]
        for a in rc.get("actuators") or []:
            cmd += ["--actuator", a]
        if not rc.get("plots", True):
            cmd.append("--no-plots")
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=7200)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"trailarm report failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        walls.append(wall)
        shutil.rmtree(out, ignore_errors=True)
        log(f"  report: {wall:.1f} s")
    results["report_wall_s"] = _stat(walls)
    extra["report"] = {"cases": rc.get("cases") or "all", "actuators": rc.get("actuators") or "all",
                       "plots": rc.get("plots", True)}


def bench_exudyn(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    """vehicle_exudyn.ssp through our master (issue 14), recording what vehicle.ssp records."""
    try:
        import exudyn  # noqa: F401
    except ImportError:
        log("  vehicle_exudyn: exudyn is not installed (pip install 'trailarm[exudyn]'): skipped")
        return
    rtf, us, cpu_rtf = [], [], []
    for _ in range(cfg["repeats"]):
        m = run_worker("cosim", {"ssp": str(VEH_EXUDYN_SSP), "stop": cfg["veh_stop"], "names": VEH_RECORD})
        rtf.append(m["sim_s"] / m["wall_s"])
        cpu_rtf.append(m["sim_s"] / m["cpu_s"])  # what one free core would give (robust to a loaded machine)
        us.append(m["wall_s"] / m["steps"] * 1e6)
        log(f"  vehicle_exudyn: master {us[-1]:.0f} us/step (RTF {rtf[-1]:.2f}, per CPU second {cpu_rtf[-1]:.2f}), "
            f"init {m['init_s']:.2f} s")
    results["vehicle_exudyn_rtf"] = _stat(rtf)
    extra["vehicle_exudyn"] = {"master_us_per_step": _stat(us), "cpu_rtf": _stat(cpu_rtf),
                               "stop_time_s": cfg["veh_stop"]}


def bench_sweep(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    """``trailarm sweep`` on 1 and 2 workers (interleaved) and the same runs as plain Master runs."""
    stop = cfg["sweep_stop"]
    spec = tmp / "sweep_bench.toml"
    spec.write_text(f'system = "{VEH_SSP}"\nstop_time = {stop!r}\npair = "ctrl_*.mode"\n[params]\n'
                    f'"vehicle.road_kind" = "bump"\n"vehicle.road_mode" = "space"\n[grid]\n'
                    f'"vehicle.road_speed" = [{", ".join(repr(v) for v in SWEEP_SPEEDS)}]\n'
                    f'"ctrl_*.mode" = ["passive", "alq"]\n')
    runs = [{"vehicle.road_kind": "bump", "vehicle.road_mode": "space", "vehicle.road_speed": v,
             **{f"ctrl_{c}.mode": m for c in CORNERS}} for v in SWEEP_SPEEDS for m in ("passive", "alq")]
    speedups, overheads, walls1, walls2, plain_runs, totals1, totals2, starts, per_run = [], [], [], [], [], [], [], \
        [], []
    runner_cpu, cpu_ratios = [], []
    for r in range(cfg["repeats"]):
        docs = {}
        for workers in (1, 2):
            out = tmp / f"sweep_{r}_{workers}"
            proc = subprocess.run([sys.executable, "-m", "trailarm", "sweep", str(spec), "--out", str(out),
                                   "--workers", str(workers), "--quiet"], capture_output=True, text=True, cwd=REPO,
                                  timeout=3600)
            if proc.returncode != 0:
                raise RuntimeError(f"trailarm sweep failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
            docs[workers] = json.loads((out / "sweep.json").read_text())
            if docs[workers]["counts"] != {"completed": 8}:
                raise RuntimeError(f"sweep runs did not all complete: {docs[workers]['counts']}")
            rows = [json.loads(x) for x in (out / "journal.jsonl").read_text().splitlines()]
            if workers == 1:
                per_run.append(statistics.median(x["wall_time"] for x in rows))
                runner_cpu.append(sum(x["cpu_time"] for x in rows))
            shutil.rmtree(out, ignore_errors=True)
        plain_doc = run_worker("sweep_plain", {"ssp": str(VEH_SSP), "stop": stop, "runs": runs})
        plain = plain_doc["walls_s"]
        cpu_ratios.append(runner_cpu[-1] / sum(plain_doc["cpus_s"]))
        w1, w2 = docs[1]["timings"]["runs_s"], docs[2]["timings"]["runs_s"]
        walls1.append(w1)
        walls2.append(w2)
        totals1.append(docs[1]["timings"]["total_s"])
        totals2.append(docs[2]["timings"]["total_s"])
        starts.append(docs[2]["cluster"]["startup_s"])
        plain_runs.append(statistics.median(plain))
        speedups.append(w1 / w2)
        overheads.append((w1 / len(runs)) / statistics.median(plain))
        log(f"  sweep: 8 runs of {stop:g} s: 1 worker {w1:.2f} s, 2 workers {w2:.2f} s (speed-up {speedups[-1]:.2f}); "
            f"plain Master run {plain_runs[-1]:.3f} s, sweep per run {w1 / len(runs):.3f} s (ratio "
            f"{overheads[-1]:.3f}); LocalCluster start {starts[-1]:.1f} s")
    results["sweep_speedup_2w"] = _stat(speedups)
    results["sweep_overhead_ratio"] = _stat(overheads)
    extra["sweep"] = {"runs": len(runs), "stop_time_s": stop, "runs_1w_s": _stat(walls1), "runs_2w_s": _stat(walls2),
                      "total_1w_s": _stat(totals1), "total_2w_s": _stat(totals2),
                      "cluster_start_2w_s": _stat(starts), "plain_run_s": _stat(plain_runs),
                      "runner_run_wall_s": _stat(per_run), "runner_cpu_ratio": _stat(cpu_ratios)}


def bench_native_plants(cfg: dict, tmp: Path, results: dict, extra: dict) -> None:
    """The native plants and the all-native systems (issue 19, bench/native_plants.py)."""
    from bench import native_plants
    from trailarm.fmus.native_build import CFLAGS

    native_plants.bench(cfg, tmp, results, extra, repo=REPO, run_worker=run_worker, stat=_stat, log=log,
                        cflags=CFLAGS, veh_ssp=VEH_SSP, veh_record=VEH_RECORD, qc_record=QC_RECORD)


def _native_plant_keys() -> dict:
    sys.path.insert(0, str(REPO))
    from bench.native_plants import KEYS as native_plant_keys

    return native_plant_keys


KEYS.update(_native_plant_keys())

GROUPS = {"controller": bench_controller, "quarter_car": lambda c, t, r, e: bench_system("quarter_car", c, t, r, e),
          "vehicle": lambda c, t, r, e: bench_system("vehicle", c, t, r, e), "rss": bench_rss,
          "report": bench_report, "native": bench_native, "vehicle_exudyn": bench_exudyn,
          "sweep": bench_sweep}
GROUPS["native_plants"] = bench_native_plants  # issue 19 (bench/native_plants.py)


def _met(key: str, value: float) -> bool | None:
    target = KEYS[key][2]
    if target is None:
        return None
    op, limit = target
    return value <= limit if op == "<=" else value >= limit


def _fmt(v: float) -> str:
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def table(bench: dict) -> str:
    """The markdown table of ``bench`` (docs/performance.md)."""
    m = bench["machine"]
    lines = [f"Measured {bench['created']} ({'quick' if bench['quick'] else 'full'} run, revision "
             f"`{bench['git_revision']}`) on {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, {m['os']}, "
             f"{m['implementation']} {m['python']}, numpy {m['numpy']}, FMPy {m['fmpy']}, pythonfmu {m['pythonfmu']}, "
             f"libcosimpy {m['libcosimpy']}; load average {', '.join(f'{x:.2f}' for x in m['load_average_start'])} "
             f"at the start, {', '.join(f'{x:.2f}' for x in m.get('load_average_end', []))} at the end. Median over "
             f"{bench['settings']['repeats']} repeats (min .. max).", "",
             "| key | what | target | median | min .. max | met |", "|---|---|---|---|---|---|"]
    for key, (unit, what, target) in KEYS.items():
        r = bench.get(key)
        if r is None:
            continue
        tgt = f"{target[0].replace('<=', '≤').replace('>=', '≥')} {target[1]:g}" if target else "report"
        met = {True: "yes", False: "**no**", None: "–"}[r.get("met")]
        lines.append(f"| `{key}` | {what} | {tgt} | {_fmt(r['median'])} {unit} | {_fmt(r['min'])} .. "
                     f"{_fmt(r['max'])} | {met} |")
    ex = bench.get("extra", {})
    if "controller" in ex:
        c = ex["controller"]
        lines += ["", f"Controller: mean {c['mean_us']['median']:.1f} us, p99 {c['p99_us']['median']:.1f} us; steps "
                  f"with an LQ update (every {c['gain_update_steps']}th) {c['lq_step_median_us']['median']:.1f} us, "
                  f"others {c['plain_step_median_us']['median']:.1f} us; through FMPy's FMU2Slave list API "
                  f"{c['fmu_fmpy_fmu2slave_median_us']['median']:.1f} us; FMU output equal to in-process bit for bit: "
                  f"{c['fmu_bitwise_equal_to_inprocess']}."]
    for system in ("quarter_car", "vehicle"):
        if system in ex:
            s = ex[system]
            cpu = ""
            if "cpu_overhead_ratio" in s:
                cpu = (f"; CPU time of the loops: master {s['master_cpu_us_per_step']['median']:.1f}, in-process "
                       f"{s['inprocess_cpu_us_per_step']['median']:.1f} us/step, ratio "
                       f"{s['cpu_overhead_ratio']['median']:.2f}")
            lines.append(f"{system}.ssp: co-simulation equals the in-process loop bit for bit: "
                         f"{s['cosim_equals_inprocess_bitwise']}; master {s['master_us_per_step']['median']:.1f} "
                         f"us/step, in-process {s['inprocess_us_per_step']['median']:.1f}, libcosim "
                         f"{s['libcosim_us_per_step']['median']:.0f} ({s['stop_time_s']:g} s runs, libcosim pairs "
                         f"{s['libcosim_stop_time_s']:g} s){cpu}.")
    if "vehicle_exudyn" in ex:
        e = ex["vehicle_exudyn"]
        lines.append(f"vehicle_exudyn.ssp: master {e['master_us_per_step']['median']:.0f} us/step wall; simulated s "
                     f"per CPU s {e['cpu_rtf']['median']:.2f} ({e['stop_time_s']:g} s runs).")
    if "rss" in ex:
        r = ex["rss"]
        lines.append(f"RSS: {r['short_s']:g} s run {r['short_maxrss_mib']['median']:.0f} MiB, {r['long_s']:g} s run "
                     f"{r['long_maxrss_mib']['median']:.0f} MiB ({r['columns']} columns every step, "
                     f"{r['long_csv_mb']:.0f} MB CSV).")
    if "sweep" in ex:
        w = ex["sweep"]
        lines.append(f"Sweep: {w['runs']} runs of {w['stop_time_s']:g} s; runs stage 1 worker "
                     f"{w['runs_1w_s']['median']:.1f} s, 2 workers {w['runs_2w_s']['median']:.1f} s; whole command "
                     f"(spec check, LocalCluster start {w['cluster_start_2w_s']['median']:.1f} s, tables) "
                     f"{w['total_1w_s']['median']:.1f} s / {w['total_2w_s']['median']:.1f} s; plain Master run "
                     f"{w['plain_run_s']['median']:.3f} s, the same run inside the runner process "
                     f"{w['runner_run_wall_s']['median']:.3f} s; CPU seconds of the 8 runs in the runner (metrics "
                     f"included) / of the plain runs {w['runner_cpu_ratio']['median']:.3f}.")
    return "\n".join(lines)


def write_doc(text: str, path: Path = DOC) -> None:
    """Replace the table between the markers of docs/performance.md (create the file if missing)."""
    block = f"{BEGIN}\n{text}\n{END}"
    if path.is_file():
        doc = path.read_text()
        if BEGIN in doc and END in doc:
            head, rest = doc.split(BEGIN, 1)
            doc = head + block + rest.split(END, 1)[1]
        else:
            doc = doc.rstrip("\n") + "\n\n" + block + "\n"
    else:
        doc = f"# Performance\n\nLatest `make bench` table (written by bench/run.py):\n\n{block}\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(doc)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="seconds-scale smoke run (short runs, one repeat)")
    p.add_argument("--repeats", type=int, help="repeats per figure (default 3, quick 1)")
    p.add_argument("--only", help=f"comma-separated groups: {', '.join(GROUPS)}")
    p.add_argument("--out", type=Path, default=OUT, help="JSON output (default out/bench.json)")
    p.add_argument("--doc", type=Path, default=DOC, help="markdown file whose table is rewritten")
    p.add_argument("--no-doc", action="store_true", help="do not touch the markdown file")
    p.add_argument("--table-only", action="store_true", help="rewrite the table from the JSON; measure nothing")
    p.add_argument("--worker", nargs=2, metavar=("NAME", "ARGS"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.table_only:
        text = table(json.loads(args.out.read_text()))
        print(text)
        if not args.no_doc:
            write_doc(text, args.doc)
        return 0
    if args.worker:
        sys.path.insert(0, str(REPO))
        name, wargs = args.worker
        print(json.dumps(WORKERS[name](json.loads(wargs))), flush=True)
        sys.stderr.flush()
        # Skip the interpreter's exit handlers: pythonfmu 0.7.0's library destructor (finalizePythonInterpreter)
        # touches its PyState after the C++ static destructors freed it (use-after-free, seen with valgrind), which
        # sometimes aborts the process at exit ("corrupted double-linked list") -- after the result was written.
        os._exit(0)

    cfg = dict(QUICK if args.quick else FULL)
    if args.repeats:
        cfg["repeats"] = args.repeats
        cfg["rss_repeats"] = min(cfg["rss_repeats"], args.repeats) if not args.quick else 1
    groups = args.only.split(",") if args.only else list(GROUPS)
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        p.error(f"unknown group(s) {unknown}; known: {', '.join(GROUPS)}")
    for ssp in (QC_SSP, VEH_SSP, VEH_NATIVE_SSP, VEH_EXUDYN_SSP):
        if not ssp.is_file():
            log(f"{ssp.relative_to(REPO)} missing: building (trailarm build)")
            subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)

    started = time.perf_counter()
    results: dict[str, dict] = {}
    extra: dict[str, Any] = {}
    info = machine()
    with tempfile.TemporaryDirectory(prefix="trailarm-bench-") as tmp:
        for g in groups:
            log(f"[{g}]")
            GROUPS[g](cfg, Path(tmp), results, extra)
    info["load_average_end"] = list(os.getloadavg())
    bench: dict[str, Any] = {
        "schema": 1, "created": datetime.now(UTC).isoformat(timespec="seconds"), "quick": args.quick,
        "git_revision": _git_revision(), "machine": info, "settings": cfg,
        "bench_wall_s": None,
    }
    for key in KEYS:
        if key in results:
            r = results[key]
            unit, what, target = KEYS[key]
            bench[key] = {**r, "unit": unit, "what": what,
                          "target": f"{target[0]} {target[1]:g}" if target else None, "met": _met(key, r["median"])}
    bench["extra"] = extra
    bench["bench_wall_s"] = time.perf_counter() - started
    if args.only and args.out.is_file():  # partial run: keep the other keys of the previous file
        try:
            old = json.loads(args.out.read_text())
            for key in KEYS:
                if key not in bench and key in old:
                    bench[key] = old[key]
            bench["extra"] = {**old.get("extra", {}), **extra}
        except (ValueError, OSError):
            pass
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(bench, indent=2) + "\n")
    text = table(bench)
    print(text)
    if not args.no_doc:
        write_doc(text, args.doc)
    log(f"wrote {args.out} in {bench['bench_wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
