"""Error of a co-simulation result against a reference (``trailarm compare``, issue 20).

Per signal present in both files (or those of ``--signals``): on the result's time points, the reference linearly
interpolated when the grids differ (exact samples when the result's times are reference times, to 1e-9 s),

* ``rms`` and ``max`` of ``result - reference``,
* the same normalised by the reference's range ``max - min`` (``nrms``, ``nmax``; by ``max |ref|`` when the range is
  0, by 1 when the reference is identically 0),
* ``t_max``: the time of the worst error.

The verdict compares every ``nmax`` with ``--tol``: the exit code is 1 when one exceeds it (0 otherwise; 2 for bad
input). Output: a table on stdout, and JSON (``--json FILE``, or ``--json -`` for stdout).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.study.console import say
from trailarm.study.errors import MissingInputError, UsageError


def _load(path: str | Path, what: str):
    from trailarm.cosim.recorder import Results

    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"{what} {path} does not exist; give a results CSV written by trailarm "
                                f"simulate/reference")
    res = Results.from_csv(path)
    try:
        res.time  # noqa: B018 (loads the CSV)
    except Exception as exc:
        raise UsageError(f"{what} {path} is not a results CSV (time column, then component.variable columns): "
                         f"{exc}") from None
    return res


def compare_results(result: Any, reference: Any, signals: list[str] | None = None) -> dict[str, Any]:
    """The error table of ``result`` against ``reference`` (objects with ``time``, ``names``, ``[name]``)."""
    names = list(signals) if signals else [n for n in result.names if n in set(reference.names)]
    if not names:
        raise UsageError(f"no common signals: the result has {', '.join(result.names[:8]) or 'none'}, the reference "
                         f"{', '.join(reference.names[:8]) or 'none'}; pass --signals")
    for n in names:
        for res, what in ((result, "result"), (reference, "reference")):
            if n not in res.names:
                raise UsageError(f"--signals {n}: not in the {what} (it has {', '.join(res.names[:12])})")
    t, tr = np.asarray(result.time, float), np.asarray(reference.time, float)
    if t[0] < tr[0] - 1e-9 or t[-1] > tr[-1] + 1e-9:
        raise UsageError(f"the result spans [{t[0]:g}, {t[-1]:g}] s, beyond the reference's [{tr[0]:g}, "
                         f"{tr[-1]:g}] s; make the reference at least as long")
    idx = np.searchsorted(tr, t - 1e-9)
    idx = np.clip(idx, 0, len(tr) - 1)
    exact = bool(np.all(np.abs(tr[idx] - t) <= 1e-9))
    out: dict[str, Any] = {"samples": int(len(t)), "interpolated": not exact, "signals": {}}
    for n in names:
        ref = np.asarray(reference[n], float)
        r = ref[idx] if exact else np.interp(t, tr, ref)
        e = np.asarray(result[n], float) - r
        scale = float(np.max(ref) - np.min(ref))
        if scale == 0.0:
            scale = float(np.max(np.abs(ref))) or 1.0
        k = int(np.argmax(np.abs(e)))
        rms, mx = float(np.sqrt(np.mean(e * e))), float(np.abs(e[k]))
        out["signals"][n] = {"rms": rms, "max": mx, "nrms": rms / scale, "nmax": mx / scale, "t_max": float(t[k]),
                             "scale": scale, "bitwise_equal": bool(np.array_equal(np.asarray(result[n], float), r))}
    out["worst"] = max(out["signals"], key=lambda s: out["signals"][s]["nmax"])
    out["nmax"] = out["signals"][out["worst"]]["nmax"]
    return out


def table(report: dict[str, Any]) -> str:
    rows = [f"{'signal':<28} {'rms':>10} {'max':>10} {'rms/range':>10} {'max/range':>10} {'t_max [s]':>10}"]
    for n, s in report["signals"].items():
        rows.append(f"{n:<28} {s['rms']:10.3e} {s['max']:10.3e} {s['nrms']:10.3e} {s['nmax']:10.3e} "
                    f"{s['t_max']:10.4g}" + ("  (bit for bit)" if s["bitwise_equal"] else ""))
    return "\n".join(rows)


def compare_main(result: str, reference: str, signals: list[str] | None, tol: float | None,
                 json_out: str | None) -> int:
    if tol is not None and not (math.isfinite(tol) and tol >= 0):
        raise UsageError(f"--tol {tol!r}: give a finite tolerance >= 0 on the range-normalised max error")
    report = compare_results(_load(result, "RESULT"), _load(reference, "REF"), signals)
    report.update(result=str(result), reference=str(reference), tol=tol)
    passed = tol is None or report["nmax"] <= tol
    report["passed"] = passed
    text = json.dumps(report, indent=2, sort_keys=True)
    if json_out == "-":
        say(text)
    else:
        say(table(report))
        if report["interpolated"]:
            say("note: the time grids differ: the reference was interpolated linearly")
        if json_out:
            Path(json_out).write_text(text + "\n")
            say(f"wrote {json_out}")
    if tol is not None:
        verdict = "within" if passed else "OVER"
        say(f"worst: {report['worst']} max/range {report['nmax']:.3e} {verdict} --tol {tol:g}", err=not passed)
    return 0 if passed else 1


__all__ = ["compare_main", "compare_results", "table"]
