"""Held-out evaluation studies of issue 10 (docs/evaluation.md): the full held-out set, the accelerometer-offset
target, the Jacobi-coupling target and the adaptation study.  Writes ``out/evaluation/<study>.json``.

    .venv/bin/python tools/eval_studies.py heldout      # the FULL held-out set, every baseline (~20 min, 2 workers)
    .venv/bin/python tools/eval_studies.py offset       # +-0.5 m/s2 accelerometer offset, flat road
    .venv/bin/python tools/eval_studies.py coupling     # one step of coupling delay (Jacobi), vehicle + quarter car
    .venv/bin/python tools/eval_studies.py adaptation   # gamma = 0 vs > 0 on varied quarter cars (ISO C road)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from trailarm.study import evaluation as ev  # noqa: E402
from trailarm.study.cases import ACTUATORS  # noqa: E402


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study", choices=("heldout", "offset", "coupling", "adaptation"))
    ap.add_argument("--out", default=str(REPO / "out" / "evaluation"))
    ap.add_argument("--actuator", action="append", choices=tuple(ACTUATORS),
                    help="heldout: restrict to these actuators (default: the set's)")
    ap.add_argument("--fresh", action="store_true", help="heldout: rerun groups already saved")
    args = ap.parse_args(argv)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if args.study == "heldout":
        # group by group, each saved as it completes (out/evaluation/heldout_<group>.json), then merged
        sset = ev.load_set(ev.HELDOUT_SET)
        order = ["bump", "iso8608", "pothole", "ramp", "plant", "sensor", "actuator", "coupling", "sine"]
        groups = sorted({s.group for s in sset.scenarios}, key=lambda g: order.index(g) if g in order else 99)
        merged: dict = {"heldout": {}, "scenarios": [], "failures": [], "wall_time_s": 0.0}
        for g in groups:
            part_path = out_dir / f"heldout_{g}.json"
            if part_path.is_file() and not args.fresh:
                block = json.loads(part_path.read_text())
            else:
                names = [s.name for s in sset.scenarios if s.group == g]
                block = ev.evaluate(ev.HELDOUT_SET, names=names, progress=True, actuators=args.actuator)
                part_path.write_text(json.dumps(_clean(block), indent=1))
            merged["heldout"].update(block["heldout"])
            merged["scenarios"] += block["scenarios"]
            merged["failures"] += block["failures"]
            merged["wall_time_s"] += block["wall_time_s"]
            merged["actuators"] = block["actuators"]
            merged["stability"] = block.get("stability")  # the probe: the same for every group
            print(f"group {g}: {len(block['scenarios'])} scenarios done", flush=True)
        merged["summary"] = ev.summarise(merged["heldout"], merged["actuators"], stability=merged["stability"])
        merged["set"], merged["file"], merged["subset"] = sset.name, str(sset.path.relative_to(REPO)), "full"
        print(ev.format_summary(merged["summary"], f"held-out set (full, {len(merged['scenarios'])} scenarios)"))
        ev.plot_heldout(merged["heldout"], merged["actuators"], out_dir / "plots")
        result = merged
    elif args.study == "offset":
        result = ev.offset_study()
    elif args.study == "coupling":
        result = ev.coupling_study()
    else:
        result = ev.adaptation_study()
    path = out_dir / f"{args.study}.json"
    path.write_text(json.dumps(_clean(result), indent=1))
    if args.study != "heldout":
        print(json.dumps(_clean(result), indent=1)[:6000])
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
