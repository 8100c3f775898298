"""Work-precision study of the master's algorithms on the test systems (``trailarm master-bench``, issue 20).

Algorithms x communication steps x systems (:mod:`trailarm.study.testsystems`, exact solutions known), plus libcosim
(an independent C++ master: fixed-step Jacobi) on the same SSPs when ``libcosimpy`` is installed:

* ``jacobi``, ``gauss-seidel`` -- the built-in fixed-step loops (held inputs);
* ``jacobi-extrapolated`` -- Jacobi with linear input extrapolation (``--extrapolate``; the test FMUs declare
  ``canInterpolateInputs``);
* ``iterative`` -- fixed-point iteration per step with rollback, Gauss-Seidel sweep, Aitken relaxation, rtol 1e-10,
  atol 1e-12, inputs interpolated linearly;
* ``libcosim`` -- libcosim's fixed-step algorithm on the same SSP (subprocess).

Per run: the error against the exact solution (max over the system's signals of the max abs error normalised by
the signal's range), the doStep calls, rollbacks, iterations per step, and the wall time of the stepping loop. The
observed order per algorithm and system is the least-squares slope of log(error) against log(h); on the two-mass
oscillators it is checked against theory (Jacobi and Gauss-Seidel: 1; extrapolated Jacobi and iterative with
interpolated inputs: 2; +-0.2): the exit code is 1 when a check fails.

Writes ``master_bench.csv`` (one row per run), ``master_bench.json`` (rows, orders, checks, settings) and
``master_bench.png`` (error vs h and error vs doStep calls, log-log) into ``--out``.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.study.console import say
from trailarm.study.errors import UsageError
from trailarm.study.testsystems import NAMES, SYSTEMS, exact, write_test_ssp

ALGORITHMS: dict[str, tuple[str, dict[str, Any]]] = {
    "jacobi": ("jacobi", {}),
    "gauss-seidel": ("gauss-seidel", {}),
    "jacobi-extrapolated": ("jacobi", {"extrapolate": True}),
    "iterative": ("iterative", {"relaxation": "aitken", "rtol": 1e-10, "atol": 1e-12, "max_iterations": 100}),
}
#: theoretical order of the coupling error on the two-mass oscillators
THEORY = {"jacobi": 1.0, "gauss-seidel": 1.0, "jacobi-extrapolated": 2.0, "iterative": 2.0, "libcosim": 1.0}
ORDER_TOL = 0.2
#: errors above this (range-normalised) are divergence: listed, not plotted, no order fitted
MAX_PLOTTED = 10.0
FULL: dict[str, Any] = {"steps": (0.001, 0.002, 0.005, 0.01, 0.02), "stop_time": 5.0}
QUICK: dict[str, Any] = {"steps": (0.005, 0.01, 0.02), "stop_time": 2.0}

_LIBCOSIM = """
import json, sys, time
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
path, steps, wanted = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
ex = CosimExecution.from_ssp_file(path)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
index = {s.name.decode(): s.index for s in ex.slave_infos()}
rows = []
t0 = time.perf_counter()
for _ in range(steps):
    assert ex.step()
    rows.append([obs.last_real_values(index[c], [vr])[0] for c, vr in wanted])
print(json.dumps({"rows": rows, "wall": time.perf_counter() - t0}))
sys.stdout.flush()
import os
os._exit(0)
"""


def _error(name: str, t: np.ndarray, data: dict[str, np.ndarray]) -> tuple[float, str]:
    ref = exact(name, t)
    worst, which = 0.0, ""
    for sig in SYSTEMS[name].signals:
        r = ref[sig]
        scale = float(np.max(r) - np.min(r)) or 1.0
        e = float(np.max(np.abs(np.asarray(data[sig]) - r))) / scale
        if not math.isfinite(e):
            e = math.inf
        if e >= worst:
            worst, which = e, sig
    return worst, which


def _run_ours(ssp: Path, name: str, algo: str, h: float, stop: float) -> dict[str, Any]:
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder

    algorithm, opts = ALGORITHMS[algo]
    row: dict[str, Any] = {"system": name, "algorithm": algo, "step": h}
    with Master(ssp, algorithm=algorithm, step_size=h, algorithm_options=dict(opts),
                observers=[Recorder(SYSTEMS[name].signals)]) as master:
        res = master.run(stop)
    stats = res.meta.get("algorithm_stats") or {}
    n = int(res.meta["n_steps"])
    row.update(status=res.status, n_steps=n, wall_time=res.meta["wall_time"],
               do_steps=stats.get("do_steps", n * len(res.meta["order"])), rollbacks=stats.get("rollbacks", 0),
               iterations_mean=stats.get("iterations_mean"), iterations_max=stats.get("iterations_max"),
               state_time=stats.get("state_time"))
    if res.status == "completed":
        row["error"], row["worst_signal"] = _error(name, res.time, res.data)
    else:
        row["error"], row["worst_signal"] = math.inf, str(res.error)
    return row


def _run_libcosim(ssp: Path, name: str, h: float, stop: float) -> dict[str, Any] | None:
    from trailarm.cosim.ssp import load_system

    system = load_system(ssp)
    try:
        sigs = SYSTEMS[name].signals
        models = {c: comp.model for c, comp in system.components.items() if comp.model is not None}
        wanted = [(s.split(".")[0], models[s.split(".")[0]].variables[s.split(".")[1]].vr) for s in sigs]
        n_comp = len(system.components)
    finally:
        system.close()
    steps = int(round(stop / h))
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(_LIBCOSIM), str(ssp), str(steps),
                           json.dumps(wanted)], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        return None
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    rows = np.array(out["rows"])
    t = np.arange(1, steps + 1) * h
    err, which = _error(name, t, {s: rows[:, i] for i, s in enumerate(sigs)})
    return {"system": name, "algorithm": "libcosim", "step": h, "status": "completed", "n_steps": steps,
            "wall_time": out["wall"], "do_steps": steps * n_comp, "rollbacks": 0,
            "iterations_mean": None, "iterations_max": None, "state_time": None, "error": err,
            "worst_signal": which}


def libcosim_available() -> bool:
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return False
    return True


def observed_orders(rows: list[dict[str, Any]]) -> dict[str, dict[str, float | None]]:
    """system -> algorithm -> least-squares slope of log(error) vs log(h).

    None without two errors in (1e-11, MAX_PLOTTED]: below, the error is the iteration tolerance (not a coupling
    error); above, the run diverged."""
    out: dict[str, dict[str, float | None]] = {}
    for r in rows:
        out.setdefault(r["system"], {}).setdefault(r["algorithm"], None)
    for system, algos in out.items():
        for algo in algos:
            pts = [(r["step"], r["error"]) for r in rows if r["system"] == system and r["algorithm"] == algo
                   and 1e-11 < r["error"] <= MAX_PLOTTED]
            if len(pts) >= 2:
                x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
                algos[algo] = float(np.polyfit(x, y, 1)[0])
    return out


def run_bench(out_dir: Path, quick: bool = False, systems: list[str] | None = None,
              algorithms: list[str] | None = None, libcosim: bool | None = None, log=say) -> dict[str, Any]:
    """Run the study into ``out_dir``; returns the JSON summary (``checks_passed`` tells the verdict)."""
    from trailarm.fmus.testsys_build import build_test_fmus

    settings = QUICK if quick else FULL
    systems = list(systems or NAMES)
    algorithms = list(algorithms or ALGORITHMS)
    for s in systems:
        if s not in NAMES:
            raise UsageError(f"--systems {s}: not a test system ({', '.join(NAMES)})")
    for a in algorithms:
        if a not in ALGORITHMS:
            raise UsageError(f"--algorithms {a}: not one of {', '.join(ALGORITHMS)}")
    use_libcosim = libcosim_available() if libcosim is None else libcosim
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="trailarm-master-bench-") as tmp:
        fmus = build_test_fmus(Path(tmp) / "fmus")
        for name in systems:
            for h in settings["steps"]:
                ssp = write_test_ssp(name, fmus, Path(tmp) / f"{name}_{round(h * 1e6)}us.ssp", step=h)
                for algo in algorithms:
                    row = _run_ours(ssp, name, algo, h, settings["stop_time"])
                    rows.append(row)
                    log(f"{name:15s} {algo:20s} h={h * 1e3:5.1f} ms  error {row['error']:.3e}  "
                        f"doSteps {row['do_steps']:6d}  wall {row['wall_time']:.3f} s")
                if use_libcosim:
                    lrow = _run_libcosim(ssp, name, h, settings["stop_time"])
                    if lrow is None:
                        log(f"{name:15s} libcosim: the run failed; skipped")
                    else:
                        rows.append(lrow)
                        log(f"{name:15s} {'libcosim':20s} h={h * 1e3:5.1f} ms  error {lrow['error']:.3e}  "
                            f"wall {lrow['wall_time']:.3f} s")
    orders = observed_orders(rows)
    checks = []
    for system in ("twomass_fd", "twomass_dd"):
        for algo, slope in orders.get(system, {}).items():
            ok = slope is not None and abs(slope - THEORY[algo]) <= ORDER_TOL
            checks.append({"system": system, "algorithm": algo, "observed": slope, "theory": THEORY[algo],
                           "passed": bool(ok)})
    cost = []  # the iterative algorithm's cost per iteration, state save/restore excluded, vs one GS step
    for r in rows:
        if r["algorithm"] != "iterative" or not r.get("iterations_mean"):
            continue
        gs = [g for g in rows if g["algorithm"] == "gauss-seidel" and g["system"] == r["system"]
              and g["step"] == r["step"]]
        if gs and gs[0]["wall_time"] > 0:
            per_iter = (r["wall_time"] - (r["state_time"] or 0.0)) / (r["iterations_mean"] * r["n_steps"])
            per_gs = gs[0]["wall_time"] / gs[0]["n_steps"]
            cost.append({"system": r["system"], "step": r["step"], "us_per_iteration": per_iter * 1e6,
                         "us_per_gs_step": per_gs * 1e6, "ratio": per_iter / per_gs,
                         "us_state_per_step": (r["state_time"] or 0.0) / r["n_steps"] * 1e6})
    summary = {"cost": cost, "settings": {**settings, "quick": quick, "systems": systems, "algorithms": algorithms,
                            "libcosim": use_libcosim, "order_tolerance": ORDER_TOL},
               "rows": rows, "orders": orders, "checks": checks,
               "checks_passed": all(c["passed"] for c in checks), "elapsed": time.perf_counter() - started}
    _write_csv(out_dir / "master_bench.csv", rows)
    (out_dir / "master_bench.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    _plot(out_dir / "master_bench.png", rows, systems)
    log("observed orders (slope of log error vs log h):")
    for system, algos in orders.items():
        log(f"  {system:15s} " + "  ".join(f"{a} {'n/a' if s is None else f'{s:.2f}'}" for a, s in algos.items()))
    for c in cost:
        log(f"  cost {c['system']:15s} h={c['step'] * 1e3:4.1f} ms: {c['us_per_iteration']:.1f} us per iteration "
            f"(state save/restore excluded: {c['us_state_per_step']:.1f} us per step) = {c['ratio']:.2f} x one "
            f"Gauss-Seidel step ({c['us_per_gs_step']:.1f} us)")
    for c in checks:
        if not c["passed"]:
            log(f"CHECK FAILED: {c['system']} {c['algorithm']}: observed order {c['observed']}, theory "
                f"{c['theory']} +- {ORDER_TOL}")
    log(f"wrote {out_dir / 'master_bench.csv'}, master_bench.json, master_bench.png")
    return summary


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    cols = ["system", "algorithm", "step", "status", "error", "worst_signal", "n_steps", "do_steps", "rollbacks",
            "iterations_mean", "iterations_max", "wall_time", "state_time"]
    lines = [",".join(cols)]
    for r in rows:
        lines.append(",".join("" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else
                                                           str(r[c]).replace(",", ";")) for c in cols))
    path.write_text("\n".join(lines) + "\n")


def _plot(path: Path, rows: list[dict[str, Any]], systems: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(systems), figsize=(4.2 * len(systems), 7.0), squeeze=False)
    algos = list(dict.fromkeys(r["algorithm"] for r in rows))
    colors = {a: f"C{i}" for i, a in enumerate([*ALGORITHMS, "libcosim"])}
    for j, system in enumerate(systems):
        for algo in algos:
            pts = sorted((r["step"], r["error"], r["do_steps"]) for r in rows
                         if r["system"] == system and r["algorithm"] == algo and 0 < r["error"] <= MAX_PLOTTED)
            if not pts:
                continue
            h, e, d = zip(*pts, strict=True)
            axes[0][j].loglog(h, e, "o-", label=algo, color=colors.get(algo))
            axes[1][j].loglog(d, e, "o-", label=algo, color=colors.get(algo))
        axes[0][j].set_title(SYSTEMS[system].description, fontsize=9)
        axes[0][j].set_xlabel("communication step h [s]")
        axes[1][j].set_xlabel("doStep calls")
        for i in (0, 1):
            axes[i][j].set_ylabel("max error / signal range")
            axes[i][j].grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def master_bench_main(out: str, quick: bool, systems: list[str] | None, algorithms: list[str] | None,
                      libcosim: bool | None) -> int:
    summary = run_bench(Path(out), quick=quick, systems=systems, algorithms=algorithms, libcosim=libcosim)
    return 0 if summary["checks_passed"] else 1


__all__ = ["ALGORITHMS", "THEORY", "master_bench_main", "observed_orders", "run_bench"]
