"""Issue 18 items 3-4 on the TUNING set only: torque-command chatter and the fail-soft supervisor's trips.

    .venv/bin/python tools/supervisor_eval.py chatter      # 10-500 Hz content of the torque, today vs tau_rate_max
    .venv/bin/python tools/supervisor_eval.py trips [--tracking 1500] [--window 0.05] ...   # trips and ride

Settings: ``shipped`` (the vehicle SSP's channel, eq. 4, lq_fixed), ``anch_1e-2`` and ``anch_1`` (reference_form
anchored with lq_weight 1e-2 / 1). Reads only ``studies/sets/tuning.toml``; writes ``out/tuning/supervisor_*.json``.
Ride: driver / heave weighted-RMS reduction against the nominal passive run of the same scenario (docs/evaluation.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

SETTINGS: dict[str, tuple[str, dict[str, Any]]] = {
    "shipped": ("lq_fixed", {}),
    "anch_1e-2": ("alq_anchored", {"lq_weight": 1e-2}),
    "anch_1": ("alq_anchored", {"lq_weight": 1.0}),
}
#: the torque-command band whose content measures chatter [Hz]
CHATTER_BAND = (10.0, 500.0)


def band_rms(x: Any, fs: float, band: tuple[float, float]) -> float:
    """RMS of the content of ``x`` (mean removed) in ``band`` [Hz] (Parseval on the FFT)."""
    import numpy as np

    x = np.asarray(x, dtype=float) - float(np.mean(x))
    n = len(x)
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    sel = (f >= band[0]) & (f <= band[1])
    w = np.where((f == 0) | (f == fs / 2), 1.0, 2.0)
    return float(math.sqrt(np.sum(w[sel] * np.abs(spec[sel]) ** 2) / n ** 2))


def _chatter_job(job: tuple[str, str, str, dict[str, Any]]) -> dict[str, Any]:
    from trailarm.study.evaluation import TUNING_SET, load_set, run_metrics, simulate

    scen, setting, actuator, extra = job
    baseline, ctrl = SETTINGS[setting]
    sc = load_set(TUNING_SET).get(scen)
    cols = simulate(sc, baseline, actuator, {**ctrl, **extra})
    m = run_metrics(cols)
    return {"scenario": scen, "setting": setting, "actuator": actuator, "extra": extra,
            "chatter_FL": band_rms(cols["tau_app_FL"], 1000.0, CHATTER_BAND),
            "chatter_ML": band_rms(cols["tau_app_ML"], 1000.0, CHATTER_BAND),
            "driver": m["driver"]["weighted_rms"], "heave": m["heave"]["weighted_rms"]}


def _pool_map(fn, jobs):
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        return list(pool.map(fn, jobs, chunksize=1))


def _passive(scenarios) -> dict[str, dict[str, float]]:
    from trailarm.study.evaluation import jobs_for, run_jobs

    res = run_jobs(jobs_for(scenarios, ("passive",), ("ideal",)))
    return {r["scenario"]: {"driver": r["metrics"]["driver"]["weighted_rms"],
                            "heave": r["metrics"]["heave"]["weighted_rms"]} for r in res}


def chatter(args) -> dict[str, Any]:
    """Torque chatter (10-500 Hz RMS of the applied = commanded torque; the scenarios have no actuator dynamics)."""
    from trailarm.study.evaluation import TUNING_SET, load_set

    sset = load_set(TUNING_SET)
    names = ["paper_bump_25", "bump_h030_v40", "bump_h050_v60", "iso_D_v40_s101"]
    variants = [{}, {"tau_rate_max": 200e3}, {"tau_rate_max": 50e3}]
    jobs = [(n, st, "limited_5kNm", v) for st in SETTINGS for n in names for v in variants]
    passive = _passive([sset.get(n) for n in names])
    rows = _pool_map(_chatter_job, jobs)
    for r in rows:
        p = passive[r["scenario"]]
        r["driver_red"] = 100.0 * (p["driver"] - r["driver"]) / p["driver"]
        r["heave_red"] = 100.0 * (p["heave"] - r["heave"]) / p["heave"]
        print(f"{r['setting']:10s} {r['scenario']:18s} {str(r['extra']):28s} FL {r['chatter_FL']:8.1f} N.m  "
              f"ML {r['chatter_ML']:8.1f} N.m  driver {r['driver_red']:6.1f} %  heave {r['heave_red']:6.1f} %",
              flush=True)
    return {"band_hz": CHATTER_BAND, "actuator": "limited_5kNm", "rows": rows}


def trips(args) -> dict[str, Any]:
    from trailarm.study.evaluation import TUNING_SET, assemble_heldout, jobs_for, load_set, run_jobs

    sset = load_set(TUNING_SET)
    scenarios = list(sset.scenarios)
    sup = {"supervisor": True, "supervisor_tracking": args.tracking, "supervisor_power": args.power,
           "supervisor_duty": args.duty, "supervisor_window": args.window, "supervisor_fade": args.fade,
           "supervisor_hold": args.hold, "supervisor_backoff": args.backoff,
           "supervisor_dissipative": args.dissipative}
    if args.rate:
        sup["tau_rate_max"] = args.rate
    passive = run_jobs(jobs_for(scenarios, ("passive",), sset.actuators))
    out: dict[str, Any] = {"set": str(TUNING_SET.relative_to(REPO)), "supervisor": sup, "settings": {}}
    for setting in args.settings.split(","):
        baseline, ctrl = SETTINGS[setting]
        per: dict[str, Any] = {}
        for label, extra in ((("off", {}),) if not args.skip_off else ()) + (("on", sup),):
            res = run_jobs(jobs_for(scenarios, (baseline,), sset.actuators, {**ctrl, **extra}))
            table = assemble_heldout(res + passive, scenarios, sset.actuators, ("passive", baseline))
            for key, blk in table.items():
                b = blk[baseline]
                row = per.setdefault(key, {})
                if "error" in b:
                    row[label] = "failed"
                    continue
                row[label] = {"driver": round(b["driver"]["weighted_rms"]["reduction_pct"], 1),
                              "heave": round(b["heave"]["weighted_rms"]["reduction_pct"], 1),
                              "trips": int(b["supervisor"]["trips"]["active"]),
                              "active": round(b["supervisor"]["active_share"]["active"], 3)}
        group = {s.name: s.group for s in scenarios}
        false_trips = sum(r["on"]["trips"] for k, r in per.items()
                          if group[k.split("/")[0]] != "actuator" and isinstance(r["on"], dict))
        act_trips = sum(r["on"]["trips"] for k, r in per.items()
                        if group[k.split("/")[0]] == "actuator" and isinstance(r["on"], dict))
        print(f"== {setting}: trips without actuator dynamics (false trips) {false_trips}, "
              f"with actuator dynamics {act_trips}")
        for k, r in per.items():
            print(f"  {k:46s} off {r.get('off')}  on {r['on']}")
        out["settings"][setting] = {"false_trips": false_trips, "actuator_trips": act_trips, "rows": per}
    return out


def main(argv=None) -> int:
    from trailarm.controller.params import AlqParams

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("chatter", "trips"))
    ap.add_argument("--tracking", type=float, default=None, help="supervisor_tracking [N m]")
    ap.add_argument("--power", type=float, default=None, help="supervisor_power [W]")
    ap.add_argument("--duty", type=float, default=None, help="supervisor_duty")
    ap.add_argument("--rate", type=float, default=0.0, help="tau_rate_max [N m/s] (0 = off)")
    ap.add_argument("--window", type=float, default=None, help="supervisor_window [s]")
    ap.add_argument("--fade", type=float, default=None, help="supervisor_fade [s]")
    ap.add_argument("--hold", type=float, default=None, help="supervisor_hold [s]")
    ap.add_argument("--backoff", type=float, default=None, help="supervisor_backoff")
    ap.add_argument("--dissipative", action="store_true", help="dissipative-only fallback")
    ap.add_argument("--settings", default=",".join(SETTINGS), help="comma-separated settings")
    ap.add_argument("--skip-off", action="store_true", help="run the supervisor-on rows only")
    ap.add_argument("--tag", default="", help="suffix of the output file")
    args = ap.parse_args(argv)
    for name in ("tracking", "power", "duty", "window", "fade", "hold", "backoff"):  # default: AlqParams' own
        if getattr(args, name) is None:
            setattr(args, name, float(getattr(AlqParams(), f"supervisor_{name}")))
    out = chatter(args) if args.what == "chatter" else trips(args)
    path = REPO / "out" / "tuning" / f"supervisor_{args.what}{args.tag}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1, default=str))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
