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
    ap.add_argument("--actuator", action="append", choices=("limited_5kNm", "ideal"),
                    help="heldout: restrict to these actuators (default: the set's)")
    args = ap.parse_args(argv)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if args.study == "heldout":
        block = ev.evaluate(ev.HELDOUT_SET, representative=False, progress=True, actuators=args.actuator)
        print(ev.format_summary(block["summary"], f"held-out set (full, {len(block['scenarios'])} scenarios)"))
        ev.plot_heldout(block["heldout"], list(ev.load_set(ev.HELDOUT_SET).actuators), out_dir / "plots")
        result = block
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
