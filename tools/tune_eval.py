"""Tune the evaluation baselines and the anchored ALQ on the TUNING set only (issue 10, docs/evaluation.md).

    .venv/bin/python tools/tune_eval.py passive              # best damping_scale of the passive vehicle
    .venv/bin/python tools/tune_eval.py skyhook              # best sky-hook rate c (with cancellation)
    .venv/bin/python tools/tune_eval.py anchored [--quick]   # grid over the anchored reference + LQ weight

Reads only ``studies/sets/tuning.toml`` (never the held-out set: the script refuses any other file).  Scores
(higher is better), per scenario and actuator, against the nominal passive run:
``mean(driver, heave weighted-RMS reduction) - 2 * sum(max(0, -reduction)) - sum(max(0, peak increase - 10))``,
averaged over the set.  Results go to ``out/tuning/<what>.json``; the chosen values are then typed into
``study/evaluation.py`` (PASSIVE_DAMPING, SKYHOOK_C, ANCHORED) with the table in docs/evaluation.md.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from trailarm.study.evaluation import (  # noqa: E402
    TUNING_SET,
    assemble_heldout,
    jobs_for,
    load_set,
    run_jobs,
)


def score_block(block: dict) -> float:
    red = [block[s]["weighted_rms"]["reduction_pct"] for s in ("driver", "heave")]
    peaks = [-block[s]["peak_weighted"]["reduction_pct"] for s in ("driver", "heave", "pitch", "crew")]
    return (sum(red) / 2.0 - 2.0 * sum(max(0.0, -r) for r in red) - sum(max(0.0, p - 10.0) for p in peaks))


def evaluate(scenarios, actuators, baseline: str, ctrl=None, plant=None, passive_results=None):
    jobs = jobs_for(scenarios, (baseline,), actuators, ctrl, plant)
    results = run_jobs(jobs) + (passive_results or [])
    table = assemble_heldout(results, scenarios, actuators, ("passive", baseline))
    scores: list[float] = []
    rows: dict[str, Any] = {}
    for key, blk in table.items():
        b = blk.get(baseline)
        if b is None or "error" in b:
            scores.append(-200.0)
            rows[key] = "failed"
            continue
        scores.append(score_block(b))
        rows[key] = {s: round(b[s]["weighted_rms"]["reduction_pct"], 1) for s in ("driver", "heave", "pitch")}
        rows[key]["peak+"] = round(max(-b[s]["peak_weighted"]["reduction_pct"] for s in ("driver", "heave")), 1)
    return sum(scores) / len(scores), rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("passive", "skyhook", "anchored"))
    ap.add_argument("--quick", action="store_true", help="a smaller grid")
    args = ap.parse_args(argv)
    sset = load_set(TUNING_SET)
    assert sset.path.resolve() == TUNING_SET.resolve() and sset.name == "tuning"
    scenarios = list(sset.scenarios)
    actuators = sset.actuators
    passive = run_jobs(jobs_for(scenarios, ("passive",), actuators))
    out: dict = {"set": str(TUNING_SET.relative_to(REPO)), "what": args.what, "candidates": []}
    cands: list[tuple[str, dict[str, Any] | None, dict[str, Any] | None]]
    if args.what == "passive":
        grid = [{"damping_scale": s} for s in (0.35, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0)]
        cands = [("passive_damped", None, g) for g in grid]
    elif args.what == "skyhook":
        cands = [("skyhook", {"skyhook_c": c}, None) for c in (10e3, 20e3, 40e3, 80e3, 160e3)]
    else:
        kv = (0.5, 1.0, 2.0) if args.quick else (0.5, 1.0, 2.0, 4.0)
        fv = (0.1, 0.3)
        lq = (1e-2, 1e-1)
        fa = (0.1,) if args.quick else (0.1, 0.3)
        cands = [("alq_anchored", {"reference_form": "anchored", "velocity_gain": a, "velocity_cutoff": b,
                                   "lq_weight": c, "anchor_cutoff": d, "headroom": 0.9}, None)
                 for a, b, c, d in itertools.product(kv, fv, lq, fa)]
    best: dict[str, Any] | None = None
    for baseline, ctrl, plant in cands:
        if baseline == "passive_damped":  # damping is a plant parameter of the zero-torque vehicle
            score, rows = evaluate(scenarios, actuators[:1], baseline, None, plant, passive)
        else:
            score, rows = evaluate(scenarios, actuators, baseline, ctrl, None, passive)
        entry = {"ctrl": ctrl, "plant": plant, "score": score, "rows": rows}
        out["candidates"].append(entry)
        print(f"{score:8.2f}  {ctrl or plant}", flush=True)
        if best is None or score > best["score"]:
            best = entry
    if best is None:
        raise SystemExit("no candidate was evaluated")
    out["best"] = best
    print("best:", best["score"], best["ctrl"] or best["plant"])
    for k, v in best["rows"].items():
        print(f"  {k:40s} {v}")
    path = REPO / "out" / "tuning" / f"{args.what}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1, default=lambda x: None if isinstance(x, float) and math.isnan(x)
                               else x))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
