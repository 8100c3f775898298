"""The swap (issue 14): the ALQ controller as tuned on our plant, unchanged, on the vehicle rebuilt in Exudyn.

``build/ssp/vehicle_exudyn.ssp`` is ``build/ssp/vehicle.ssp`` with the plant FMU replaced by ``VehicleExudyn.fmu``
and nothing else changed (the same four AlqController channels, parameter sets, connections, step).  Every case is
run passive and with ALQ, with the ideal and the 5 kN.m actuator, through our master on both SSPs, with the report's
run parameters (:func:`trailarm.study.cases.run_parameters`: roads in space mode, h = 0.04 m) and ride metrics
(ISO 2631-1 weighted RMS over the whole run).

Scenario sets: the paper's four road cases (``study.cases.CASES``) -- the cases the controller was *tuned* on (on our
plant) -- and the scenarios of the evaluation's representative held-out subset that the Exudyn plant can run
(:func:`held_out_cases`: ``studies/sets/heldout.toml``; road scenarios and, since issue 18, the actuator scenarios --
VehicleExudyn has the actuator realism parameters of Vehicle, the same ``plant.realism.Actuator``; the scenarios with
plant or sensor realism and the Jacobi one are left out), labelled "held-out" in the table; and the held-out
actuator group (:func:`actuator_cases`: every lag, rate-limit and delay scenario of the set, "held-out (actuator)"),
which ``--actuator-scenarios`` runs. More cases: ``extra_cases={name: SwapCase(...)}`` for :func:`swap_results`.

Entry points: :func:`swap_report` (run, write ``out/swap.json``, return the markdown tables -- what ``trailarm
report`` can call), :func:`swap_results` (run and collect), :func:`format_swap_table`,
``python -m trailarm.study.swap [--case ...] [--actuator-scenarios] [--out out/swap.json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time as _time
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

from trailarm.study.cases import ACTUATOR_REALISM, ACTUATORS, CASES, CORNERS, PAPER_ACTUATORS, SIGNALS, Case
from trailarm.study.errors import MissingInputError, UsageError
from trailarm.study.paths import BUILD, OUT
from trailarm.study.systems import preferred

__all__ = ["SwapCase", "PLANTS", "swap_results", "swap_report", "format_swap_table", "format_passive_alq_table",
           "held_out_cases", "actuator_cases", "run_one", "tabulate", "main"]

#: the realism parameters VehicleExudyn has (the actuator's; fmus/faces/vehicle_exudyn.py ACTUATOR_REALISM)
EXUDYN_REALISM = frozenset({"actuator_lag", "actuator_rate_max", "actuator_delay"})

#: plant label -> packed SSP (the swap changes the plant FMU only); ours: the all-native twin of vehicle.ssp when it
#: is built (study/systems.py: the same system, bit for bit on deterministic roads, within 1e-12 on ISO 8608 roads;
#: TRAILARM_PYTHON_FMUS=1: vehicle.ssp), as the report's own columns
PLANTS: dict[str, Path] = {"ours": preferred(BUILD / "ssp" / "vehicle.ssp"),
                           "exudyn": BUILD / "ssp" / "vehicle_exudyn.ssp"}
MODES = ("passive", "alq")


@dataclass(frozen=True)
class SwapCase:
    """A road case for the swap: a ``study.cases.Case`` plus extra master parameters and its scenario set."""

    case: Case
    params: dict = field(default_factory=dict)
    scenario_set: str = "held-out"


def held_out_cases(representative: bool = True, only_actuator: bool = False,
                   label: str = "held-out") -> dict[str, SwapCase]:
    """The evaluation's held-out scenarios (``studies/sets/heldout.toml``; its representative subset by default) that
    the Exudyn plant can run: road and actuator scenarios (realism parameters of :data:`EXUDYN_REALISM` only) under
    Gauss-Seidel coupling. Scenarios with plant or sensor realism are left out (VehicleExudyn does not model them),
    as is the Jacobi one (the swap runs the SSD's algorithm). ``only_actuator``: the actuator scenarios alone."""
    import math

    from trailarm.study.evaluation import HELDOUT_SET, load_set, scenario_parameters

    held = load_set(HELDOUT_SET)
    names = held.representative if representative else [s.name for s in held.scenarios]
    out = {}
    for name in names:
        s = held.get(name)
        if not set(s.realism) <= EXUDYN_REALISM or s.coupling != "gauss-seidel":
            continue
        if only_actuator and not s.realism:
            continue
        case = Case(name, s.road["kind"], s.speed, s.stop_time, f"held-out {name}", (math.nan, math.nan))
        out[name] = SwapCase(case, scenario_parameters(s), scenario_set=label)
    return out


def actuator_cases() -> dict[str, SwapCase]:
    """Every actuator scenario of the held-out set (lag 5/15/30 ms, rate 50/200 kN.m/s, delay 1/5 ms on the 50 km/h
    bump and the class D road), labelled "held-out (actuator)"."""
    return held_out_cases(representative=False, only_actuator=True, label="held-out (actuator)")


def run_one(plant: str, swap_case: SwapCase, actuator: str, mode: str) -> dict:
    """One run through our master; ride metrics and a summary (picklable)."""
    import numpy as np

    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.cases import run_parameters
    from trailarm.study.ride import ride_metrics

    ssp = PLANTS[plant]
    if not ssp.is_file():
        raise MissingInputError(f"{ssp} is missing; build it first (trailarm build)")
    case = swap_case.case
    params = run_parameters(case, actuator, mode)
    params.update(swap_case.params)
    # the actuator's own realism parameters win over a scenario's (as in study.evaluation.baseline_parameters)
    params.update({f"vehicle.{k}": v for k, v in ACTUATOR_REALISM[actuator].items()})
    names = [f"vehicle.{out}" for out, _, _ in SIGNALS.values()]
    names += [f"vehicle.tau_app_{c}" for c in CORNERS] + [f"vehicle.a_{c}" for c in CORNERS]
    names += [f"vehicle.tyre_{c}" for c in ("FL", "FR", "ML", "MR", "RL", "RR")]
    rec = Recorder(names)
    t0 = _time.perf_counter()
    with Master(str(ssp), params=params, observers=[rec]) as master:
        res = master.run(case.stop_time)
    wall = _time.perf_counter() - t0
    if res.status != "completed":  # a diverging loop or a failing engine is a result, not a lost swap
        return {"plant": plant, "case": case.name, "actuator": actuator, "mode": mode, "set": swap_case.scenario_set,
                "error": f"swap run {plant}/{case.name}/{actuator}/{mode} stopped: {res.error}", "wall_s": wall}
    fs = 1.0 / float(res.meta["step_size"])
    metrics = {sig: ride_metrics(res[f"vehicle.{out}"], fs, w, k=k) for sig, (out, w, k) in SIGNALS.items()}
    return {
        "plant": plant, "case": case.name, "actuator": actuator, "mode": mode, "set": swap_case.scenario_set,
        "rms": {s: float(m["weighted_rms"]) for s, m in metrics.items()},
        "peak": {s: float(m["peak"]) for s, m in metrics.items()},
        "max_abs_tau_app": float(max(np.max(np.abs(res[f"vehicle.tau_app_{c}"])) for c in CORNERS)),
        "arm_range": [float(min(np.min(res[f"vehicle.a_{c}"]) for c in CORNERS)),
                      float(max(np.max(res[f"vehicle.a_{c}"]) for c in CORNERS))],
        "min_tyre_load": float(min(np.min(res[f"vehicle.tyre_{c}"]) for c in ("FL", "FR", "ML", "MR", "RL", "RR"))),
        # the applied torque left over the last 2 s (largest arm): a loop that does not settle shows here
        "tail_tau_rms": float(max(np.sqrt(np.mean(np.asarray(res[f"vehicle.tau_app_{c}"])[-2000:] ** 2))
                                  for c in CORNERS)),
        "wall_s": wall, "real_time_factor": float(res.meta.get("real_time_factor", float("nan"))),
    }


def _worker_init() -> None:
    import atexit

    atexit.register(os._exit, 0)  # pythonfmu 0.7.0 can corrupt the heap at interpreter exit (docs/performance.md)


def _star(args):
    return run_one(*args)


def swap_results(cases: list[str] | None = None, actuators: list[str] | None = None,
                 plants: tuple[str, ...] = ("ours", "exudyn"), extra_cases: Mapping[str, SwapCase] | None = None,
                 include_held_out: bool = True, workers: int | None = None, progress: bool = False) -> dict:
    """Run the swap: every case x actuator x (passive, ALQ) on every plant, in fresh worker processes.

    Parameters
    ----------
    cases : list of str, optional
        Paper cases (keys of ``study.cases.CASES``); default (None) all four, ``[]`` none.
    actuators : list of str, optional
        Keys of ``study.cases.ACTUATORS`` (``ideal``, ``limited_5kNm``, ``nominal_real``); default the first two.
    plants : tuple of str
        Keys of :data:`PLANTS`.
    extra_cases : mapping, optional
        More cases (e.g. the held-out set): name -> :class:`SwapCase`.
    include_held_out : bool
        Also run :func:`held_out_cases`.

    Returns
    -------
    dict
        ``{"runs": [...], "table": {set: {case: {actuator: {plant: {signal: {passive, alq, reduction_pct}}}}}}}``.
    """
    chosen: dict[str, SwapCase] = {n: SwapCase(CASES[n], scenario_set="paper (tuning)")
                                   for n in (CASES if cases is None else cases)}
    if include_held_out:
        chosen.update(held_out_cases())
    chosen.update(extra_cases or {})
    acts = actuators or list(PAPER_ACTUATORS)
    # no run where the actuator sets what the scenario varies (study.evaluation.actuator_applies)
    jobs = [(p, sc, a, m) for sc in chosen.values() for a in acts for m in MODES for p in plants
            if not any(f"vehicle.{k}" in sc.params for k in ACTUATOR_REALISM[a])]
    workers = workers or min(len(jobs), os.cpu_count() or 1, 2)
    runs = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="swap runs", unit="run", file=sys.stderr, leave=False)
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init) as pool:
        for r in pool.map(_star, jobs):
            runs.append(r)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return {"runs": runs, "table": tabulate(runs)}


def tabulate(runs: list[dict]) -> dict:
    """Nest the runs: set -> case -> actuator -> plant -> signal -> {passive, alq, reduction_pct}."""
    from trailarm.study.ride import reduction_pct

    by = {(r["set"], r["case"], r["actuator"], r["plant"], r["mode"]): r for r in runs}
    table: dict = {}
    for (sset, case, act, plant, mode), r in by.items():
        if mode != "passive" or (sset, case, act, plant, "alq") not in by:
            continue
        a = by[(sset, case, act, plant, "alq")]
        block = table.setdefault(sset, {}).setdefault(case, {}).setdefault(act, {}).setdefault(plant, {})
        if "error" in r or "error" in a:
            block["error"] = r.get("error") or a.get("error")
            continue
        for sig in r["rms"]:
            block[sig] = {"passive": r["rms"][sig], "alq": a["rms"][sig],
                          "reduction_pct": reduction_pct(r["rms"][sig], a["rms"][sig])}
        block["max_abs_tau_app"] = a["max_abs_tau_app"]
        block["arm_range_alq"] = a["arm_range"]
        block["tail_tau_rms_alq"] = a.get("tail_tau_rms")
    return table


def format_swap_table(results: dict, signals: tuple[str, ...] = ("heave", "pitch", "driver", "crew")) -> str:
    """Markdown table: weighted-RMS reductions of ALQ over passive, our plant beside the Exudyn plant."""
    lines = ["| set | case | actuator | " + " | ".join(f"{s} ours | {s} Exudyn" for s in signals) + " |",
             "|---" * (3 + 2 * len(signals)) + "|"]
    for sset, cases in results["table"].items():
        for case, acts in cases.items():
            for act, plants in acts.items():
                cells = []
                for s in signals:
                    for p in ("ours", "exudyn"):
                        v = plants.get(p, {}).get(s)
                        cells.append(("failed" if "error" in plants.get(p, {}) else "–") if v is None
                                     else f"{v['reduction_pct']:.1f} %")
                lines.append(f"| {sset} | {case} | {act.replace('_', ' ')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def format_passive_alq_table(results: dict, signals: tuple[str, ...] = ("heave", "driver")) -> str:
    """Markdown table of the weighted RMS themselves (passive and ALQ) on both plants [m/s2]."""
    lines = ["| case | actuator | signal | passive ours | passive Exudyn | ALQ ours | ALQ Exudyn |",
             "|---|---|---|---|---|---|---|"]
    for _sset, cases in results["table"].items():
        for case, acts in cases.items():
            for act, plants in acts.items():
                for s in signals:
                    o, e = plants.get("ours", {}).get(s), plants.get("exudyn", {}).get(s)
                    if o is None or e is None:
                        continue
                    lines.append(f"| {case} | {act.replace('_', ' ')} | {s} | {o['passive']:.4f} | {e['passive']:.4f} "
                                 f"| {o['alq']:.4f} | {e['alq']:.4f} |")
    return "\n".join(lines)


def swap_report(out: Path = OUT / "swap.json", cases: list[str] | None = None, actuators: list[str] | None = None,
                workers: int | None = None, progress: bool = False, actuator_scenarios: bool = False,
                scenarios: list[str] | None = None) -> str:
    """Run the swap, write the JSON ``out`` atomically and return the markdown tables (for ``trailarm report``).

    ``actuator_scenarios``: run the held-out actuator group (:func:`actuator_cases`; ``scenarios``: only those
    names) instead of the representative held-out subset. Skips cleanly (returns a one-line note) when ``exudyn``
    is not installed or ``vehicle_exudyn.ssp`` is missing.
    """
    try:
        import exudyn  # noqa: F401
    except ImportError:
        return "(swap skipped: exudyn is not installed -- pip install 'trailarm[exudyn]')"
    if not PLANTS["exudyn"].is_file():
        return f"(swap skipped: {PLANTS['exudyn']} is missing -- run trailarm build)"
    if actuator_scenarios:
        extra = actuator_cases()
        if scenarios:
            unknown = sorted(set(scenarios) - set(extra))
            if unknown:
                raise UsageError(f"unknown actuator scenario(s) {unknown}; known: {', '.join(extra)}")
            extra = {n: extra[n] for n in scenarios}
        res = swap_results(cases, actuators, extra_cases=extra, include_held_out=False, workers=workers,
                           progress=progress)
    else:
        res = swap_results(cases, actuators, workers=workers, progress=progress)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.partial")
    tmp.write_text(json.dumps(res, indent=1))
    os.replace(tmp, out)
    return format_swap_table(res) + "\n\n" + format_passive_alq_table(res)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="the swap: the controller tuned on our plant, on the Exudyn plant")
    p.add_argument("--case", action="append", choices=sorted(CASES), help="paper case (repeatable; default all)")
    p.add_argument("--actuator", action="append", choices=sorted(ACTUATORS),
                   help="actuator (repeatable; default ideal and limited_5kNm)")
    p.add_argument("--actuator-scenarios", action="store_true",
                   help="run the held-out actuator group (lag, rate limit, delay: 14 scenarios) instead of the "
                   "representative held-out subset; with --no-paper, only them")
    p.add_argument("--no-paper", action="store_true", help="leave the paper cases out")
    p.add_argument("--scenario", action="append", default=None, metavar="NAME",
                   help="with --actuator-scenarios: only these held-out scenarios (repeatable)")
    p.add_argument("--out", type=Path, default=OUT / "swap.json", help="JSON result (default out/swap.json)")
    p.add_argument("--workers", type=int, default=None)
    args = p.parse_args(argv)
    cases = [] if args.no_paper else args.case
    print(swap_report(args.out, cases, args.actuator, workers=args.workers, progress=True,
                      actuator_scenarios=args.actuator_scenarios, scenarios=args.scenario))
    return 0


if __name__ == "__main__":
    rc = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
