"""Bench group ``native_plants`` (issue 19): the native plant FMUs and the all-native systems.

* ``native_vehicle_plant_step_us`` / ``native_quarter_car_step_us``: one 1 ms step of VehicleNative.fmu /
  QuarterCarNative.fmu in a plain C host (bench/native_plant_bench.c: setReal of the torques, doStep, getReal of one
  output; the paper's bump), median over passes;
* ``vehicle_all_native_rtf`` / ``quarter_car_all_native_rtf``: build/ssp/*_all_native.ssp through our master
  (Gauss-Seidel, the bench's usual recorded signals), and ``vehicle_all_native_rtf_ratio`` against vehicle.ssp pair
  by pair in the same run;
* ``vehicle_all_native_master_us``: the master's own cost per 1 ms step of the 5-FMU all-native vehicle: master wall
  per step minus the wall per step of the same five FMUs driven by the plain C host tests/c_host/vehicle_host.c
  (same wiring and order, one system; the difference of two run lengths removes the host's start-up).

Absolute times depend on the machine's speed of the day: ``extra.native_plants.cpu_probe_s`` is the wall time of a
pure-Python loop of 10^7 additions measured in the same run (the issue's targets are meant at 0.6 s).
"""

from __future__ import annotations

import json
import re
import subprocess
import time
import zipfile
from pathlib import Path

KEYS: dict[str, tuple[str, str, tuple[str, float] | None]] = {
    "native_vehicle_plant_step_us": ("us", "one 1 ms step of VehicleNative.fmu in a C host (setReal 4, doStep, "
                                     "getReal 1), bump", ("<=", 5.0)),
    "native_quarter_car_step_us": ("us", "one 1 ms step of QuarterCarNative.fmu in a C host (setReal 1, doStep, "
                                   "getReal 1), bump", ("<=", 2.0)),
    "vehicle_all_native_rtf": ("x", "simulated s / wall s, build/ssp/vehicle_all_native.ssp (no Python FMU), our "
                               "master, Gauss-Seidel", (">=", 100.0)),
    "vehicle_all_native_rtf_ratio": ("x", "vehicle_all_native_rtf / vehicle_rtf, pair by pair in the same run",
                                     (">=", 10.0)),
    "quarter_car_all_native_rtf": ("x", "simulated s / wall s, build/ssp/quarter_car_all_native.ssp, our master",
                                   (">=", 300.0)),
    "vehicle_all_native_master_us": ("us", "master cost per 1 ms step of vehicle_all_native.ssp: master wall per "
                                     "step minus the same 5 FMUs in the C host tests/c_host/vehicle_host.c",
                                     ("<=", 15.0)),
}


def cpu_probe() -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(10**7):
        s += i
    return time.perf_counter() - t0


def _unpack(fmu: Path, dest: Path) -> tuple[Path, str, dict[str, int]]:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    md = (dest / "modelDescription.xml").read_text()
    found = re.search(r'guid="([^"]+)"', md)
    if found is None:
        raise RuntimeError(f"{fmu}: modelDescription.xml has no guid")
    guid = found.group(1)
    vrs = {m.group(1): int(m.group(2)) for m in re.finditer(r'name="(\w+)"\s+valueReference="(\d+)"', md)}
    name = fmu.stem
    return dest / "binaries" / "linux64" / f"{name}.so", guid, vrs


def bench(cfg: dict, tmp: Path, results: dict, extra: dict, *, repo: Path, run_worker, stat, log, cflags,
          veh_ssp: Path, veh_record: list[str], qc_record: list[str]) -> None:
    fmus = repo / "build" / "fmus"
    veh_all = repo / "build" / "ssp" / "vehicle_all_native.ssp"
    qc_all = repo / "build" / "ssp" / "quarter_car_all_native.ssp"
    exe = tmp / "native_plant_bench"
    subprocess.run(["cc", *cflags, "-D_POSIX_C_SOURCE=200809L", str(repo / "bench" / "native_plant_bench.c"),
                    "-o", str(exe), "-ldl", "-lm"], check=True, capture_output=True, text=True)
    host = tmp / "vehicle_host"
    subprocess.run(["cc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L",
                    str(repo / "tests" / "c_host" / "vehicle_host.c"), "-o", str(host), "-ldl"],
                   check=True, capture_output=True, text=True)
    vso, vguid, vvr = _unpack(fmus / "VehicleNative.fmu", tmp / "veh")
    qso, qguid, qvr = _unpack(fmus / "QuarterCarNative.fmu", tmp / "qc")
    cso, cguid, cvr = _unpack(fmus / "AlqControllerNative.fmu", tmp / "ctrl")
    host_args = _host_args(veh_all, tmp, vso, vguid, cso, cguid, vvr, cvr)
    steps = int(cfg.get("native_plant_steps", 20_000))
    veh_us, qc_us, rtf_v, rtf_q, rtf_p, ratio, master_us, host_us, probes = [], [], [], [], [], [], [], [], []
    for _ in range(cfg["repeats"]):
        probes.append(cpu_probe())
        corners = ("FL", "FR", "ML", "MR")
        d = json.loads(subprocess.run([str(exe), str(vso), vguid, str(steps), "5", str(vvr["acc_driver"]),
                                       *[str(vvr[f"tau_{c}"]) for c in corners]],
                                      check=True, capture_output=True, text=True).stdout)
        veh_us.append(d["median_us"])
        d = json.loads(subprocess.run([str(exe), str(qso), qguid, str(steps), "5", str(qvr["acc_body"]),
                                       str(qvr["tau_cmd"])], check=True, capture_output=True, text=True).stdout)
        qc_us.append(d["median_us"])
        v = run_worker("cosim", {"ssp": str(veh_all), "stop": cfg["veh_stop"] * 4, "names": veh_record})
        q = run_worker("cosim", {"ssp": str(qc_all), "stop": cfg["qc_stop"] * 4, "names": qc_record})
        p = run_worker("cosim", {"ssp": str(veh_ssp), "stop": cfg["veh_stop"], "names": veh_record})
        rtf_v.append(v["sim_s"] / v["wall_s"])
        rtf_q.append(q["sim_s"] / q["wall_s"])
        rtf_p.append(p["sim_s"] / p["wall_s"])
        ratio.append(rtf_v[-1] / rtf_p[-1])
        n1, n2 = max(200, steps // 10), max(400, steps)
        walls = []
        for n in (n1, n2):
            t0 = time.perf_counter()
            subprocess.run([str(host), *host_args(n)], check=True, capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
        host_us.append((walls[1] - walls[0]) / (n2 - n1) * 1e6)
        master_us.append(v["wall_s"] / v["steps"] * 1e6 - host_us[-1])
        log(f"  native plants: vehicle step {veh_us[-1]:.2f} us, quarter car {qc_us[-1]:.2f} us; RTF all-native "
            f"vehicle {rtf_v[-1]:.1f} (x{ratio[-1]:.1f} vehicle.ssp {rtf_p[-1]:.2f}), quarter car {rtf_q[-1]:.1f}; "
            f"master {master_us[-1]:.1f} us/step over the C host's {host_us[-1]:.2f}; CPU probe {probes[-1]:.2f} s")
    results["native_vehicle_plant_step_us"] = stat(veh_us)
    results["native_quarter_car_step_us"] = stat(qc_us)
    results["vehicle_all_native_rtf"] = stat(rtf_v)
    results["vehicle_all_native_rtf_ratio"] = stat(ratio)
    results["quarter_car_all_native_rtf"] = stat(rtf_q)
    results["vehicle_all_native_master_us"] = stat(master_us)
    extra["native_plants"] = {"cpu_probe_s": stat(probes), "c_host_system_step_us": stat(host_us),
                              "vehicle_rtf_same_run": stat(rtf_p)}


def _host_args(ssp: Path, tmp: Path, vso: Path, vguid: str, cso: Path, cguid: str, vvr: dict[str, int],
               cvr: dict[str, int]):
    """Command-line of tests/c_host/vehicle_host.c for one system of ``ssp`` (its parameter bindings)."""
    from trailarm.cosim.ssp import load_system

    system = load_system(ssp)
    lines: list[str] = []
    for comp, values in system.parameters.items():
        model = system.components[comp].model
        assert model is not None, comp
        for name, value in values.items():
            var = model.variables[name]
            kind = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s"}[var.type]
            lines.append(f"{comp} {kind} {var.vr} {float(value).hex() if kind == 'r' else value}")
    params = tmp / "host_params.txt"
    params.write_text("\n".join(lines) + "\n")
    corners = ("FL", "FR", "ML", "MR")
    wiring = ([vvr[f"a_meas_{c}"] for c in corners] + [vvr["acc_meas_driver"], vvr["acc_meas_hull_mid"]]
              + [vvr[f"tau_app_{c}"] for c in corners] + [vvr[f"vel_body_{c}"] for c in corners]
              + [vvr[f"adot_{c}"] for c in corners] + [vvr[f"tau_{c}"] for c in corners]
              + [cvr[n] for n in ("arm_angle", "acc_vertical", "tau_applied", "body_velocity", "arm_rate", "tau_cmd")]
              + [vvr["acc_driver"]])

    def args(steps: int) -> list[str]:
        return [str(vso), vguid, str(cso), cguid, str(params), str(steps), "1", str(tmp / "host_out.txt"),
                *map(str, wiring)]

    return args


__all__ = ["KEYS", "bench", "cpu_probe"]
