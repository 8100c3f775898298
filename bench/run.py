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
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # run as a script (bench/run.py): the bench modules import as bench.*
    sys.path.insert(0, str(REPO))

from bench.groups import GROUPS, log  # noqa: E402
from bench.native_plants import KEYS as NATIVE_PLANT_KEYS  # noqa: E402
from bench.workers import QC_SSP, VEH_EXUDYN_SSP, VEH_NATIVE_SSP, VEH_SSP, WORKERS  # noqa: E402
from trailarm.version import revision  # noqa: E402

DOC = REPO / "docs" / "performance.md"
OUT = REPO / "out" / "bench.json"
BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"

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
KEYS.update(NATIVE_PLANT_KEYS)  # issue 19: bench/native_plants.py

FULL: dict[str, Any] = {
    "repeats": 3,
    "controller_steps": 12_000, "controller_warmup": 1_000,
    "qc_stop": 8.0, "veh_stop": 8.0, "qc_libcosim_stop": 2.0, "veh_libcosim_stop": 1.0,
    "rss_short": 60.0, "rss_long": 600.0, "rss_repeats": 1,
    "report": {"cases": None, "plots": True},
    "native_record_stop": 100.0, "native_fmu_steps": 20_000,
    "sweep_stop": 8.0,
}
QUICK: dict[str, Any] = {
    "repeats": 1,
    "controller_steps": 2_000, "controller_warmup": 200,
    "qc_stop": 0.5, "veh_stop": 0.3, "qc_libcosim_stop": 0.1, "veh_libcosim_stop": 0.05,
    "rss_short": 0.2, "rss_long": 1.0, "rss_repeats": 1,
    "report": {"cases": ["bump_25"], "actuators": ["ideal"], "plots": False},
    "native_record_stop": 100.0, "native_fmu_steps": 5_000,
    "sweep_stop": 1.0, "native_plant_steps": 2_000,
}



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




def _met(key: str, value: float) -> bool | None:
    target = KEYS[key][2]
    if target is None:
        return None
    op, limit = target
    return value <= limit if op == "<=" else value >= limit


def _fmt(v: float) -> str:
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def table(bench: dict[str, Any]) -> str:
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
        "git_revision": revision(), "machine": info, "settings": cfg,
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
