"""Issue 18 items 5/6: the ONE held-out look for the final design candidate (docs/evaluation.md "Design for a real
actuator"): the actuator group and the representative subset of studies/sets/heldout.toml, in-process, passive and
the candidate (controller overrides of tools/design_eval.py), both actuators.  Not a tuning tool: run once, at the end.

    .venv/bin/python tools/design_heldout.py NAME
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "tools")]


def main(name: str) -> int:
    from design_eval import candidates, parse  # type: ignore[import-not-found]

    from trailarm.study.evaluation import HELDOUT_SET, assemble_heldout, jobs_for, load_set, run_jobs

    ctrl = candidates().get(name) or parse(name)
    if not ctrl:
        raise SystemExit(f"unknown candidate {name!r}")
    sset = load_set(HELDOUT_SET)
    act_group = [s for s in sset.scenarios if s.group == "actuator"]
    rep = sset.subset(sset.representative)
    scen = act_group + [s for s in rep if s not in act_group]
    acts = sset.actuators
    res = run_jobs(jobs_for(scen, ("passive",), acts[:1])) + run_jobs(jobs_for(scen, ("lq_fixed",), acts, ctrl, None))
    table = assemble_heldout(res, scen, acts, ("passive", "lq_fixed"))
    out: dict = {"set": str(HELDOUT_SET.relative_to(REPO)), "candidate": name, "ctrl": ctrl, "groups": {}}
    for gname, group in (("actuator group", act_group), ("representative", rep)):
        for a in acts:
            rows: list[dict[str, float] | None] = []
            for s in group:
                b = table[f"{s.name}/{a}"].get("lq_fixed")
                if b is None or "error" in b:
                    rows.append(None)
                    continue
                rows.append({k: b[k]["weighted_rms"]["reduction_pct"] for k in ("driver", "heave", "pitch")}
                            | {"peak+": max(-b[k]["peak_weighted"]["reduction_pct"] for k in ("driver", "heave"))})
            ok = [r for r in rows if r]
            if not ok:  # e.g. nominal_real on the actuator group: the scenarios set their own actuator (N/A)
                print(f"{gname:16s} {a:13s} not applicable (no run)", flush=True)
                continue
            d = [r["driver"] for r in ok]
            h = [r["heave"] for r in ok]
            summ = {"n": len(rows), "failed": len(rows) - len(ok), "driver_median": statistics.median(d),
                    "driver_worst": min(d), "heave_median": statistics.median(h), "heave_worst": min(h),
                    "worse": sum(1 for r in ok if min(r["driver"], r["heave"]) < 0),
                    "peak_max": max(r["peak+"] for r in ok)}
            named = dict(zip([s.name for s in group], rows, strict=True))
            out["groups"][f"{gname}/{a}"] = {"summary": summ, "rows": named}
            print(f"{gname:16s} {a:13s} " + " ".join(f"{k}={v:.1f}" if isinstance(v, float) else f"{k}={v}"
                                                     for k, v in summ.items()), flush=True)
    path = REPO / "out" / "design" / f"heldout_{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
