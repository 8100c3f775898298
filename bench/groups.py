"""The bench's measurement groups (``bench/run.py --only GROUP``): each runs its workers (:mod:`bench.workers`)
in fresh interpreters, interleaved, and stores its figures (median, min, max, runs) in ``results``/``extra``."""

from __future__ import annotations

import json
import math
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench.workers import (
    QC_RECORD,
    QC_SSP,
    REPO,
    SWEEP_SPEEDS,
    VEH_EXUDYN_SSP,
    VEH_NATIVE_SSP,
    VEH_RECORD,
    VEH_SSP,
)
from trailarm.constants import ARM_CORNERS

RUN_SCRIPT = REPO / "bench" / "run.py"


def run_worker(name: str, args: dict[str, Any], timeout: float = 3600.0) -> dict[str, Any]:
    """Run one worker in a fresh interpreter and return its JSON result."""
    proc = subprocess.run([sys.executable, str(RUN_SCRIPT), "--worker", name, json.dumps(args)],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)
    if proc.returncode != 0:
        raise RuntimeError(f"bench worker {name} failed (rc {proc.returncode}):\n{proc.stdout[-3000:]}\n"
                           f"{proc.stderr[-3000:]}")
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def stat(values: list[float]) -> dict[str, Any]:
    """Median, min, max and the runs of a figure."""
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "runs": list(values)}


def arrays_equal(a: str, b: str, names: list[str]) -> bool:
    import numpy as np

    with np.load(a) as x, np.load(b) as y:
        return all(np.array_equal(x[n], y[n]) for n in names)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def bench_controller(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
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
    results["controller_step_us"] = stat(runs)
    results["controller_fmu_step_us"] = stat(fmu_raw)
    extra["controller"] = {
        "fmu_fmpy_fmu2slave_median_us": stat(fmu_api),
        "mean_us": stat([d["inprocess"]["mean_us"] for d in detail]),
        "p99_us": stat([d["inprocess"]["p99_us"] for d in detail]),
        "lq_step_median_us": stat([d["inprocess"]["lq_step_median_us"] for d in detail]),
        "plain_step_median_us": stat([d["inprocess"]["plain_step_median_us"] for d in detail]),
        "fmu_mean_us": stat([d["fmu"]["raw"]["mean_us"] for d in detail]),
        "fmu_bitwise_equal_to_inprocess": all(d["fmu"][a]["bitwise_equal_to_inprocess"]
                                              for d in detail for a in ("raw", "fmpy")),
        "steps_per_run": detail[0]["inprocess"]["steps"],
        "gain_update_steps": detail[0]["inprocess"]["gain_update_steps"],
    }


#: bench_system figure -> result key, per system
SYSTEM_KEYS = {
    "quarter_car": {"rtf": "quarter_car_rtf", "master_us": "quarter_car_master_us_per_step",
                    "inproc_us": "quarter_car_inprocess_us_per_step", "lib_us": "quarter_car_libcosim_us_per_step",
                    "ratio": "quarter_car_master_overhead_ratio", "speed": "quarter_car_libcosim_speedup",
                    "over": "quarter_car_libcosim_overhead_ratio"},
    "vehicle": {"rtf": "vehicle_rtf", "rtf_in": "vehicle_inprocess_rtf", "ratio": "fmi_overhead_ratio",
                "speed": "libcosim_speedup", "over": "libcosim_overhead_ratio"},
}


def bench_system(system: str, cfg: dict[str, Any], tmp: Path, results: dict[str, Any],
                 extra: dict[str, Any]) -> None:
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
        equal.append(arrays_equal(a, b, names))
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
    figures = {"rtf": rtf, "rtf_in": rtf_in, "master_us": master_us, "inproc_us": inproc_us, "lib_us": lib_us,
               "ratio": ratio, "speed": speed, "over": over}
    for figure, key in SYSTEM_KEYS[system].items():
        if figures[figure]:  # "over" is undefined when a run shows no co-simulation overhead at all
            results[key] = stat(figures[figure])
    extra[system] = {"master_us_per_step": stat(master_us), "inprocess_us_per_step": stat(inproc_us),
                     "master_cpu_us_per_step": stat(cpu_m), "inprocess_cpu_us_per_step": stat(cpu_i),
                     "cpu_overhead_ratio": stat([a / b for a, b in zip(cpu_m, cpu_i, strict=True)]),
                     "libcosim_us_per_step": stat(lib_us), "cosim_equals_inprocess_bitwise": all(equal),
                     "stop_time_s": stop, "libcosim_stop_time_s": lstop, "recorded": names}


def bench_native(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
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
    results["native_channel_step_us"] = stat(c_us)
    results["native_controller_fmu_step_us"] = stat(fmu_us)
    results["vehicle_native_rtf"] = stat(rtf_n)
    results["vehicle_native_rtf_ratio"] = stat(ratio)
    extra["native"] = {"recorded_steps": r0["steps"], "c_final_tau_vs_python": [d["final_tau"], r0["final_tau"]],
                       "fmu_max_rel_error_vs_python": max(err), "vehicle_rtf_same_run": stat(rtf_p),
                       "fmu_ctypes_floor_us": stat(floor_us)}


def bench_rss(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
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
    results["rss_growth_ratio"] = stat(ratios)
    extra["rss"] = {"short_s": cfg["rss_short"], "long_s": cfg["rss_long"],
                    "short_maxrss_mib": stat([s["maxrss_kb"] / 1024 for s in short]),
                    "long_maxrss_mib": stat([g["maxrss_kb"] / 1024 for g in long_]),
                    "long_csv_mb": long_[0]["csv_bytes"] / 1e6, "columns": long_[0]["columns"],
                    "long_wall_s": stat([g["wall_s"] for g in long_])}


def bench_report(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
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
    results["report_wall_s"] = stat(walls)
    extra["report"] = {"cases": rc.get("cases") or "all", "actuators": rc.get("actuators") or "all",
                       "plots": rc.get("plots", True)}


def bench_exudyn(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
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
    results["vehicle_exudyn_rtf"] = stat(rtf)
    extra["vehicle_exudyn"] = {"master_us_per_step": stat(us), "cpu_rtf": stat(cpu_rtf),
                               "stop_time_s": cfg["veh_stop"]}


def bench_sweep(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
    """``trailarm sweep`` on 1 and 2 workers (interleaved) and the same runs as plain Master runs."""
    stop = cfg["sweep_stop"]
    spec = tmp / "sweep_bench.toml"
    spec.write_text(f'system = "{VEH_SSP}"\nstop_time = {stop!r}\npair = "ctrl_*.mode"\n[params]\n'
                    f'"vehicle.road_kind" = "bump"\n"vehicle.road_mode" = "space"\n[grid]\n'
                    f'"vehicle.road_speed" = [{", ".join(repr(v) for v in SWEEP_SPEEDS)}]\n'
                    f'"ctrl_*.mode" = ["passive", "alq"]\n')
    runs = [{"vehicle.road_kind": "bump", "vehicle.road_mode": "space", "vehicle.road_speed": v,
             **{f"ctrl_{c}.mode": m for c in ARM_CORNERS}} for v in SWEEP_SPEEDS for m in ("passive", "alq")]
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
    results["sweep_speedup_2w"] = stat(speedups)
    results["sweep_overhead_ratio"] = stat(overheads)
    extra["sweep"] = {"runs": len(runs), "stop_time_s": stop, "runs_1w_s": stat(walls1), "runs_2w_s": stat(walls2),
                      "total_1w_s": stat(totals1), "total_2w_s": stat(totals2),
                      "cluster_start_2w_s": stat(starts), "plain_run_s": stat(plain_runs),
                      "runner_run_wall_s": stat(per_run), "runner_cpu_ratio": stat(cpu_ratios)}


#: group name -> function(cfg, tmp, results, extra)
Group = Callable[[dict[str, Any], Path, dict[str, Any], dict[str, Any]], None]
GROUPS: dict[str, Group] = {
    "controller": bench_controller, "quarter_car": lambda c, t, r, e: bench_system("quarter_car", c, t, r, e),
    "vehicle": lambda c, t, r, e: bench_system("vehicle", c, t, r, e), "rss": bench_rss, "report": bench_report,
    "native": bench_native, "vehicle_exudyn": bench_exudyn, "sweep": bench_sweep}


def bench_native_plants(cfg: dict[str, Any], tmp: Path, results: dict[str, Any], extra: dict[str, Any]) -> None:
    """The native plants and the all-native systems (issue 19, bench/native_plants.py)."""
    from bench import native_plants
    from trailarm.fmus.native_build import CFLAGS

    native_plants.bench(cfg, tmp, results, extra, repo=REPO, run_worker=run_worker, stat=stat, log=log,
                        cflags=list(CFLAGS), veh_ssp=VEH_SSP, veh_record=VEH_RECORD, qc_record=QC_RECORD)


GROUPS["native_plants"] = bench_native_plants

