"""The bench's workers: each runs in its own interpreter (``bench/run.py --worker NAME ARGS_JSON``) and returns one
JSON-able dict (pythonfmu FMUs share one interpreter and ``sys.modules`` per process, fmi-notes §1.3).

The in-process figures step the project's own closed loops (:mod:`trailarm.study.inprocess`, the loops the
co-simulation is checked against bit for bit) with the SSP's parameter values and roads; only the timing is added
here.
"""

from __future__ import annotations

import math
import resource
import time
from pathlib import Path
from typing import Any

from trailarm.constants import ARM_CORNERS, BASE_STEP, V_PAPER_LOW

REPO = Path(__file__).resolve().parent.parent
QC_SSP = REPO / "build" / "ssp" / "quarter_car.ssp"
VEH_SSP = REPO / "build" / "ssp" / "vehicle.ssp"
VEH_NATIVE_SSP = REPO / "build" / "ssp" / "vehicle_native.ssp"
NATIVE_FMU = REPO / "build" / "fmus" / "AlqControllerNative.fmu"
VEH_EXUDYN_SSP = REPO / "build" / "ssp" / "vehicle_exudyn.ssp"  # issue 14: the plant rebuilt in Exudyn

#: recorded every step, identically by the co-simulation and the in-process loop (the ratios compare like with like)
QC_RECORD = ["plant.arm_angle", "plant.acc_body", "plant.tau_applied", "plant.body_z", "controller.tau_cmd"]
VEH_RECORD = ([f"vehicle.{n}" for n in ("acc_heave", "acc_pitch", "acc_driver", "acc_crew", "heave", "pitch")]
              + [f"vehicle.a_{c}" for c in ARM_CORNERS] + [f"vehicle.tau_app_{c}" for c in ARM_CORNERS]
              + [f"ctrl_{c}.tau_cmd" for c in ARM_CORNERS])
SWEEP_SPEEDS = (10.0 / 3.6, V_PAPER_LOW, 40.0 / 3.6, 55.0 / 3.6)
SWEEP_OUTPUTS = ("acc_heave", "acc_pitch", "acc_driver", "acc_crew")  # the report's ride set (sweep default)
#: the controller FMU's inputs and output, in the order the bench feeds them
FMU_INPUTS = ("arm_angle", "acc_vertical", "tau_applied")


def ssp_parameters(path: Path) -> dict[str, dict[str, Any]]:
    """Component -> parameter values of a built SSP (the master's SSP reader)."""
    from trailarm.cosim.ssp import load_system

    system = load_system(path)
    try:
        return {c: dict(v) for c, v in system.parameters.items()}
    finally:
        system.close()


def save(arrays: dict[str, Any], path: str | None) -> None:
    if path:
        import numpy as np

        data: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}  # names are array names only
        np.savez(path, **data)


class TimedChannel:
    """An ALQ channel whose ``step`` calls are timed one by one (only the call), with their inputs and commands
    kept; the closed loop steps it like the channel itself."""

    def __init__(self, channel: Any, n: int) -> None:
        import numpy as np

        self.channel, self._step = channel, channel.step
        self.dts, self.inputs, self.taus = np.empty(n), np.empty((n, 3)), np.empty(n)
        self.k = 0

    def reset(self, arm_angle: float) -> None:
        self.channel.reset(arm_angle)

    @property
    def tau_cmd(self) -> float:
        return float(self.channel.tau_cmd)

    def step(self, y: float, acc: float, ta: float) -> float:
        step, pc = self._step, time.perf_counter_ns
        t0 = pc()
        tau = step(y, acc, ta)
        dt = pc() - t0
        k = self.k
        self.dts[k] = dt
        self.inputs[k] = (y, acc, ta)
        self.taus[k] = tau
        self.k = k + 1
        return float(tau)


def quarter_car_loop(params: dict[str, dict[str, Any]], timed: int = 0) -> Any:
    """The in-process loop of quarter_car.ssp with its parameter values (``timed`` > 0: a :class:`TimedChannel`
    for that many steps)."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.study.inprocess import QuarterCarLoop, alq_params, road_from_values

    qc = QuarterCar(QuarterCarParams(tau_max=math.inf), road=road_from_values(params["plant"]))
    ch: Any = AlqChannel(alq_params(params["controller"]))
    if timed:
        ch = TimedChannel(ch, timed)
    return QuarterCarLoop(qc, ch, bool(params["controller"].get("use_measured_torque", False)))


def w_controller(args: dict[str, Any]) -> dict[str, Any]:
    """ALQ channel per-step cost in-process: the quarter car of quarter_car.ssp in closed loop, only ch.step timed."""
    import numpy as np

    n = int(args["steps"])
    loop = quarter_car_loop(ssp_parameters(QC_SSP), timed=n)
    loop.run(n, BASE_STEP)
    timed = loop.channel
    us = timed.dts[int(args["warmup"]):] / 1e3
    every = timed.channel.params.gain_update_steps
    idx = np.arange(int(args["warmup"]), n) + 1  # step_index after the call
    lq = us[idx % every == 0]
    plain = us[idx % every != 0]
    save({"inputs": timed.inputs, "tau": timed.taus}, args.get("save"))
    return {"median_us": float(np.median(us)), "mean_us": float(np.mean(us)), "p90_us": float(np.percentile(us, 90)),
            "p99_us": float(np.percentile(us, 99)), "lq_step_median_us": float(np.median(lq)) if lq.size else None,
            "plain_step_median_us": float(np.median(plain)), "gain_update_steps": every, "steps": int(us.size)}


def open_controller(model: Any, values: dict[str, Any], first: Any) -> tuple[Any, Any, Any, Any]:
    """Instantiate and initialise a controller FMU with parameter ``values`` and the first input row: (archive,
    instance, input block, output block)."""
    from trailarm.cosim.fmi import FmuArchive, Instance, ValueBlock

    archive = FmuArchive(model)
    inst = Instance(archive, "controller")
    inst.instantiate(logging_on=False)
    inst.check(inst.setup_experiment(0.0, None), "fmi2SetupExperiment")
    if values:
        inst.check(inst.set_values([model.variables[k] for k in values], list(values.values())), "parameters")
    ins = ValueBlock("Real", [model.variables[k] for k in FMU_INPUTS])
    outs = ValueBlock("Real", [model.variables["tau_cmd"]])
    for j in range(3):
        ins.values[j] = float(first[j])
    inst.check(inst.set(ins), "set inputs")
    inst.check(inst.enter_initialization_mode(), "enter")
    inst.check(inst.exit_initialization_mode(), "exit")
    return archive, inst, ins, outs


def raw_fmu_steps(inst: Any, ins: Any, outs: Any, rows: list[list[float]]) -> tuple[Any, Any]:
    """Replay ``rows`` (arm angle, acceleration, applied torque) through FMPy's raw function pointers (setReal 3,
    doStep, getReal 1; preallocated ctypes arrays): (per-step ns, commands)."""
    import numpy as np

    f = inst.functions
    set_real, do_step, get_real = f["fmi2SetReal"], f["fmi2DoStep"], f["fmi2GetReal"]
    c, ivr, iv, ovr, ov = inst.component, ins.vrs, ins.values, outs.vrs, outs.values
    n = len(rows)
    dts, taus = np.empty(n), np.empty(n)
    pc = time.perf_counter_ns
    h = BASE_STEP
    for k in range(n):
        y, acc, ta = rows[k]
        t0 = pc()
        iv[0] = y
        iv[1] = acc
        iv[2] = ta
        s1 = set_real(c, ivr, 3, iv)
        s2 = do_step(c, k * h, h, 1)
        s3 = get_real(c, ovr, 1, ov)
        tau = ov[0]
        dts[k] = pc() - t0
        if s1 | s2 | s3:
            raise RuntimeError(f"FMU status {s1}/{s2}/{s3} at step {k}")
        taus[k] = tau
    return dts, taus


def w_controller_fmu(args: dict[str, Any]) -> dict[str, Any]:
    """The same inputs replayed through AlqController.fmu (raw FMPy function pointers, preallocated ctypes arrays;
    also FMPy's FMU2Slave list API), the command checked bit for bit against the in-process channel."""
    import numpy as np

    from trailarm.cosim.fmi import read_model
    from trailarm.cosim.ssp import load_system

    system = load_system(QC_SSP)
    try:
        comp = system.components["controller"]
        values = dict(system.parameters["controller"])
        rec = np.load(args["inputs"])
        inputs, tau_ref = rec["inputs"], rec["tau"]
        if comp.path is None:
            raise RuntimeError(f"{QC_SSP}: the controller component has no FMU file")
        model = read_model(comp.path)
        out = {}
        for api in ("raw", "fmpy"):
            archive, inst, ins, outs = open_controller(model, values, inputs[0])
            rows = inputs.tolist()
            if api == "raw":
                dts, taus = raw_fmu_steps(inst, ins, outs, rows)
            else:
                n = len(rows)
                dts, taus = np.empty(n), np.empty(n)
                pc = time.perf_counter_ns
                slave = inst.slave
                slave.component = inst.component
                vrs_in = [model.variables[k].vr for k in FMU_INPUTS]
                vrs_out = [model.variables["tau_cmd"].vr]
                for k in range(n):
                    row = rows[k]
                    t0 = pc()
                    slave.setReal(vrs_in, row)
                    slave.doStep(k * BASE_STEP, BASE_STEP)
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


def w_native_record(args: dict[str, Any]) -> dict[str, Any]:
    """Record the controller inputs of a closed-loop quarter-car run on the bump (in-process Python loop) as raw
    doubles for bench/native_bench.c, and the Python channel's final torque over them."""
    import numpy as np

    from trailarm.study.inprocess import run_quarter_car

    out = run_quarter_car(float(args["stop"]))
    rows = np.column_stack([out["arm_angle"][:-1], out["acc_body"][:-1], out["tau_applied"][:-1]])
    rows.astype("<f8").tofile(args["path"])
    np.save(args["path"] + ".tau.npy", out["tau_cmd"][1:])
    return {"steps": int(len(rows)), "final_tau": float(out["tau_cmd"][-1])}


def w_native_fmu(args: dict[str, Any]) -> dict[str, Any]:
    """AlqControllerNative.fmu through FMPy's raw function pointers on recorded inputs (like w_controller_fmu)."""
    import numpy as np

    from trailarm.cosim.fmi import read_model

    rows = np.fromfile(args["path"], dtype="<f8").reshape(-1, 3)[: int(args["steps"])]
    tau_ref = np.load(args["path"] + ".tau.npy")[: len(rows)]
    model = read_model(NATIVE_FMU)
    archive, inst, ins, outs = open_controller(model, {}, rows[0])
    dts, taus = raw_fmu_steps(inst, ins, outs, rows.tolist())
    f = inst.functions
    set_real, get_real = f["fmi2SetReal"], f["fmi2GetReal"]
    c, ivr, iv, ovr, ov = inst.component, ins.vrs, ins.values, outs.vrs, outs.values
    n = len(rows)
    pc = time.perf_counter_ns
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


def w_cosim(args: dict[str, Any]) -> dict[str, Any]:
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
        save({n: res[n] for n in args["names"]}, args["save"])
    return {"wall_s": meta["wall_time"], "cpu_s": meta["cpu_time"], "total_s": total, "init_s": meta["init_time"],
            "steps": meta["n_steps"],
            "sim_s": meta["n_steps"] * meta["step_size"],
            "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}


def w_inprocess(args: dict[str, Any]) -> dict[str, Any]:
    """The same plant and controller objects the FMUs wrap, stepped in-process in the SSP's Gauss-Seidel order by the
    project's closed loop (:mod:`trailarm.study.inprocess`), recording the same signals every step."""
    from trailarm.study.inprocess import road_from_values, vehicle_loop

    system, stop, h = args["system"], float(args["stop"]), BASE_STEP
    names = list(args["names"])
    n_steps = int(round(stop / h))
    loop: Any
    if system == "quarter_car":
        loop = quarter_car_loop(ssp_parameters(QC_SSP))
        record = names
    else:
        from trailarm.plant.vehicle_params import VehicleParams

        params = ssp_parameters(VEH_SSP)
        vp = params["vehicle"]
        loop = vehicle_loop(road_from_values(vp, vehicle=True), VehicleParams(tau_max=math.inf),
                            {c: params[f"ctrl_{c}"] for c in ARM_CORNERS},
                            speed=float(vp.get("road_speed", V_PAPER_LOW)))
        record = [n.split(".", 1)[1] if n.startswith("vehicle.") else n for n in names]
    t0, c0 = time.perf_counter(), time.process_time()
    cols = loop.run(n_steps, h, record)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if args.get("save"):
        save({n: cols[r] for n, r in zip(names, record, strict=True)}, args["save"])
    return {"wall_s": wall, "cpu_s": cpu, "steps": n_steps, "sim_s": n_steps * h}


def w_libcosim(args: dict[str, Any]) -> dict[str, Any]:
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
    steps = int(round(float(args["stop"]) / BASE_STEP))
    return {"wall_s": wall, "cpu_s": cpu, "total_s": time.perf_counter() - t0, "steps": steps,
            "sim_s": steps * BASE_STEP}


def w_rss(args: dict[str, Any]) -> dict[str, Any]:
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




def w_sweep_plain(args: dict[str, Any]) -> dict[str, Any]:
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

