"""Issue 18 items 5/6: score a controller candidate on the TUNING set and screen its margins (docs/evaluation.md
"Design for a real actuator").

    .venv/bin/python tools/design_eval.py NAME [--margins] [--tune] [--quick]

Candidates are named controller overrides (CANDIDATES below) on top of the vehicle SSP's channel values.  ``--tune``
runs every scenario of ``studies/sets/tuning.toml`` with both actuators (in-process, same bits as the SSP runs) and
prints the score of tools/tune_eval.py with its breakdown; ``--margins`` runs the margin analysis of
``trailarm margins`` (vehicle front and middle, 10 plant variations x 5 strut speeds; ``--quick``: nominal and the
payload -25 % corner only).  Results go to ``out/design/<name>.json``.  Never reads the held-out set.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def _sky() -> dict[str, float]:
    from trailarm.study.evaluation.baselines import skyhook_cancellation

    return dict(skyhook_cancellation())


ANCH = {"reference_form": "anchored", "velocity_gain": 1.0, "velocity_cutoff": 0.1, "anchor_cutoff": 0.1,
        "headroom": 0.9, "gamma": 0.0}


def candidates() -> dict[str, dict[str, Any]]:
    sky = _sky()
    c: dict[str, dict[str, Any]] = {
        "shipped": {"gamma": 0.0},
        "anch_l1": {**ANCH, "lq_weight": 1.0, "observer_pole": 15.0},
    }
    c["sky_ideal"] = {"mode": "skyhook", "skyhook_c": 10e3, **sky}
    # verify, then engage (controller/supervisor.py): the shipped eq. 4 servo engaged only on a verified read-back,
    # the final ride path (c 10 kN s/m, 1.5 Hz, full cancellation) otherwise; rho 0.1 (a lag of 0.1 ms fails)
    ride = {"ride_gain": 10e3, "ride_cutoff": 1.5, "ride_cancel": 1.0, **sky}
    c["verify"] = {"gamma": 0.0, "supervisor": True, "supervisor_verify": 0.1, **ride}
    return c


def parse(name: str) -> dict[str, Any] | None:
    """``ride_c<kN s/m>k_f<Hz>_k<cancel>[_v<velocity_cutoff>]``: the ride path alone (mode "ride")."""
    if not name.startswith("ride_"):
        return None
    kw: dict[str, Any] = {"mode": "ride", **_sky()}
    for part in name.split("_")[1:]:
        tag, val = part[0], part[1:]
        if tag == "c":
            kw["ride_gain"] = float(val.rstrip("k")) * 1e3
        elif tag == "f":
            kw["ride_cutoff"] = float(val)
        elif tag == "k":
            kw["ride_cancel"] = float(val)
        elif tag == "v":
            kw["velocity_cutoff"] = float(val)
    return kw


def tune(ctrl: dict[str, Any], quick: bool = False) -> dict[str, Any]:
    from tune_eval import score_block  # type: ignore[import-not-found]

    from trailarm.study.evaluation import TUNING_SET, assemble_heldout, jobs_for, load_set, run_jobs

    sset = load_set(TUNING_SET)
    assert sset.name == "tuning"
    scen = list(sset.scenarios)
    acts = sset.actuators
    import pickle

    cache = REPO / "out" / "design" / "passive_tuning.pkl"
    if cache.is_file():
        passive = pickle.loads(cache.read_bytes())
    else:
        passive = run_jobs(jobs_for(scen, ("passive",), acts[:1]))
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_bytes(pickle.dumps(passive))
    res = run_jobs(jobs_for(scen, ("lq_fixed",), acts, ctrl, None))
    table = assemble_heldout(res + passive, scen, acts, ("passive", "lq_fixed"))
    rows: dict[str, Any] = {}
    scores: list[float] = []
    for key, blk in table.items():
        b = blk.get("lq_fixed")
        if b is None or "error" in b:
            scores.append(-200.0)
            rows[key] = "failed"
            continue
        scores.append(score_block(b))
        rows[key] = {s: round(b[s]["weighted_rms"]["reduction_pct"], 1) for s in ("driver", "heave", "pitch")}
        rows[key]["peak+"] = round(max(-b[s]["peak_weighted"]["reduction_pct"] for s in ("driver", "heave")), 1)
        rows[key]["score"] = round(scores[-1], 1)
    groups = {x.name: x.group for x in scen}
    out: dict[str, Any] = {"set": "studies/sets/tuning.toml", "score": sum(scores) / len(scores), "rows": rows}
    for act in acts:
        for grp in ("actuator", "nonactuator", "paper"):
            sel = [v for k, v in rows.items() if k.endswith(act) and isinstance(v, dict)
                   and ((groups[_scen_of(k, act)] == grp) if grp != "nonactuator"
                        else groups[_scen_of(k, act)] != "actuator")]
            if not sel:
                continue
            d = [v["driver"] for v in sel]
            h = [v["heave"] for v in sel]
            out[f"{grp}/{act}"] = {"n": len(sel), "driver_median": statistics.median(d), "driver_worst": min(d),
                                   "heave_median": statistics.median(h), "heave_worst": min(h),
                                   "worse": sum(1 for v in sel if min(v["driver"], v["heave"]) < 0),
                                   "peak_max": max(v["peak+"] for v in sel)}
    return out


def _scen_of(key: str, act: str) -> str:
    return key[: -len(act) - 1].rstrip("/ |:")


def _margin_one(args: tuple) -> list[dict]:
    from trailarm.study.margins.lti import PLANT_VARIATIONS
    from trailarm.study.margins.settings import analyse, shipped_settings

    name, ctrl, vnames = args
    settings = [s for s in shipped_settings() if s.name == name]
    s = settings[0]
    from dataclasses import replace

    s = replace(s, params=replace(s.params, **ctrl))
    return analyse(s, variations={v: PLANT_VARIATIONS[v] for v in vnames})


def margins(ctrl: dict[str, Any], quick: bool = False) -> dict[str, Any]:
    from trailarm.study.margins.lti import PLANT_VARIATIONS

    vn = ["nominal", "payload -25%"] if quick else list(PLANT_VARIATIONS)
    jobs = [(ch, ctrl, [v]) for ch in ("vehicle front", "vehicle middle") for v in vn]
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        rows = [r for rs in pool.map(_margin_one, jobs) for r in rs]
    worst = {"gain_margin_db": min(r["gain_margin_db"] for r in rows),
             "phase_margin_deg": min(r["phase_margin_deg"] for r in rows),
             "delay_margin_s": min(r["delay_margin_s"] for r in rows),
             "lag_crit_s": min(r["lag_crit_s"] for r in rows),
             "crossover_hz_max": max(r["crossover_hz"] for r in rows),
             "stable_all": all(r["stable"] for r in rows),
             "missing": sum(1 for r in rows if r["misses"]), "n": len(rows),
             "worst_pole_nominal": max(r["pole_nominal"][0] for r in rows)}
    miss = [(r["channel"], r["variation"], r["v_hat"], r["misses"]) for r in rows if r["misses"]]
    return {"worst": worst, "misses": miss[:20], "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="+")
    ap.add_argument("--margins", action="store_true")
    ap.add_argument("--tune", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--set", action="append", default=[], help="extra override k=v (float)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO / "tools"))
    cands = candidates()
    for name in args.names:
        ctrl = dict(cands[name]) if name in cands else (parse(name) or {})
        for kv in args.set:
            k, v = kv.split("=", 1)
            try:
                ctrl[k] = float(v)
            except ValueError:
                ctrl[k] = v
        label = name + "".join(f"+{kv}" for kv in args.set)
        path = REPO / "out" / "design" / f"{label}.json"
        out: dict[str, Any] = json.loads(path.read_text()) if path.is_file() else {}
        out["ctrl"] = ctrl
        if args.margins:
            out["margins" + ("_quick" if args.quick else "")] = m = margins(ctrl, args.quick)
            w = m["worst"]
            print(f"{label}: margins worst GM {w['gain_margin_db']:.1f} dB PM {w['phase_margin_deg']:.1f} deg "
                  f"DM {1e3 * w['delay_margin_s']:.1f} ms Tcrit {1e3 * w['lag_crit_s']:.1f} ms "
                  f"fc<= {w['crossover_hz_max']:.2f} Hz missing {w['missing']}/{w['n']} "
                  f"pole15ms {w['worst_pole_nominal']:+.2f}", flush=True)
            for mm in m["misses"][:6]:
                print("   ", mm)
        if args.tune:
            out["tune"] = t = tune(ctrl)
            print(f"{label}: tuning score {t['score']:.1f}", flush=True)
            for k, v in t.items():
                if isinstance(v, dict) and "n" in v:
                    print(f"   {k:28s} " + " ".join(f"{a}={b:.1f}" if isinstance(b, float) else f"{a}={b}"
                                                   for a, b in v.items()))
            for k, v in t["rows"].items():
                if "paper" in k and k.endswith("ideal"):
                    print(f"   {k:40s} {v}")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out, indent=1, default=lambda x: None if isinstance(x, float) and math.isnan(x)
                                   else str(x)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
