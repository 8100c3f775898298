"""Summaries of the evaluation: the held-out block (reductions against the nominal passive run of each scenario),
its distribution per actuator and baseline (median, 10th percentile, worst), the printed table and the plots.

Reductions are ``100 (passive - active) / passive`` against the nominal ``passive`` run of the same scenario.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.study.cases import SIGNALS
from trailarm.study.evaluation.baselines import BASELINES
from trailarm.study.evaluation.scenarios import Scenario


def _lookup(results: Sequence[dict[str, Any]]) -> dict[tuple[str, str, str], dict[str, Any]]:
    idx = {}
    for r in results:
        idx[(r["scenario"], r["baseline"], r["actuator"])] = r
    return idx


def assemble_heldout(results: Sequence[dict[str, Any]], scenarios: Iterable[Scenario], actuators: Sequence[str],
                     baselines: Sequence[str] = BASELINES) -> dict[str, Any]:
    """``{"<scenario>/<actuator>": {baseline: {signal: {metric: {passive, active, reduction_pct}}}}}``.

    "passive" is the nominal passive run of the same scenario; a failed run is ``{"error": ...}``.
    """
    from trailarm.study.ride import reduction_pct

    idx = _lookup(results)
    first = actuators[0]
    out: dict[str, Any] = {}
    for s in scenarios:
        ref = idx.get((s.name, "passive", first))
        for a in actuators:
            block: dict[str, Any] = {}
            for b in baselines:
                if b == "passive":
                    continue
                r = idx.get((s.name, b, first if b == "passive_damped" else a))
                if r is None:
                    continue
                if ref is None or ref["metrics"] is None or r["metrics"] is None:
                    block[b] = {"error": (r["error"] if r["metrics"] is None else ref and ref["error"])}
                    continue
                sig_block: dict[str, Any] = {}
                for sig, metrics in r["metrics"].items():
                    sig_block[sig] = {}
                    for key, val in metrics.items():
                        p = ref["metrics"].get(sig, {}).get(key, math.nan)
                        red = reduction_pct(p, val) if p != 0.0 and math.isfinite(p) else math.nan
                        sig_block[sig][key] = {"passive": p, "active": val, "reduction_pct": red}
                block[b] = sig_block
            out[f"{s.name}/{a}"] = block
    return out


def _stats(values: Sequence[float | None]) -> dict[str, float]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)])
    if v.size == 0:
        return {"median": math.nan, "p10": math.nan, "worst": math.nan, "n": 0}
    return {"median": float(np.median(v)), "p10": float(np.percentile(v, 10)), "worst": float(np.min(v)),
            "n": int(v.size)}


def summarise(heldout: dict[str, Any], actuators: Sequence[str], baselines: Sequence[str] = BASELINES
              ) -> dict[str, Any]:
    """Distribution per actuator and baseline: weighted-RMS reductions of driver/heave/pitch/crew (median, 10th
    percentile, worst), the largest weighted-peak increase, actuator RMS power and energy (median, max), working
    space (max) and minimum tyre load (min), number of failed runs."""
    out: dict[str, Any] = {}
    for a in actuators:
        out[a] = {}
        for b in baselines:
            if b == "passive":
                continue
            blocks = [blk[b] for key, blk in heldout.items() if key.endswith("/" + a) and b in blk]
            ok = [x for x in blocks if "error" not in x]
            entry: dict[str, Any] = {"n_scenarios": len(blocks), "n_failed": len(blocks) - len(ok)}
            for sig in SIGNALS:
                entry[f"{sig}_rms_reduction_pct"] = _stats([x[sig]["weighted_rms"]["reduction_pct"] for x in ok])
            peaks = [-x[sig]["peak_weighted"]["reduction_pct"] for x in ok for sig in SIGNALS]
            entry["max_weighted_peak_increase_pct"] = float(max(peaks)) if peaks else math.nan
            for key in ("rms_power", "energy", "max_abs_tau"):
                vals = [x["actuator"][key]["active"] for x in ok]
                entry[f"actuator_{key}"] = {"median": float(np.median(vals)) if vals else math.nan,
                                            "max": float(max(vals)) if vals else math.nan}
            ws = [x["suspension"]["working_space"]["active"] for x in ok]
            tl = [x["suspension"]["min_tyre_load"]["active"] for x in ok]
            entry["working_space_max_m"] = float(max(ws)) if ws else math.nan
            trips = [x["supervisor"]["trips"]["active"] for x in ok if "supervisor" in x]
            entry["supervisor_trips"] = {"total": float(sum(trips)), "max": float(max(trips)) if trips else math.nan,
                                         "runs_tripped": int(sum(1 for t in trips if t > 0)), "n": len(trips)}
            entry["min_tyre_load_N"] = float(min(tl)) if tl else math.nan
            out[a][b] = entry
    return out


def format_summary(summary: dict[str, Any], title: str) -> str:
    """The summary table as text (one row per actuator and baseline)."""
    lines = [title]
    head = (f"{'actuator':13s} {'baseline':15s} {'driver med/p10/worst':>22s} {'heave med/p10/worst':>22s} "
            f"{'pitch med':>9s} {'crew med':>9s} {'peak+max':>8s} {'P_rms kW':>8s} {'E kJ':>6s} {'fail':>4s}")
    lines += [head, "-" * len(head)]
    for a, by_b in summary.items():
        for b, e in by_b.items():
            d, hv = e["driver_rms_reduction_pct"], e["heave_rms_reduction_pct"]
            lines.append(
                f"{a:13s} {b:15s} {d['median']:7.1f}/{d['p10']:6.1f}/{d['worst']:7.1f} "
                f"{hv['median']:7.1f}/{hv['p10']:6.1f}/{hv['worst']:7.1f} "
                f"{e['pitch_rms_reduction_pct']['median']:9.1f} {e['crew_rms_reduction_pct']['median']:9.1f} "
                f"{e['max_weighted_peak_increase_pct']:8.1f} {e['actuator_rms_power']['median'] / 1e3:8.2f} "
                f"{e['actuator_energy']['median'] / 1e3:6.1f} {e['n_failed']:4d}")
    lines.append("reductions in % vs the nominal passive of each scenario (weighted RMS); peak+max = largest weighted-"
                 "peak increase over signals and scenarios; P_rms/E = medians")
    return "\n".join(lines)


def plot_heldout(heldout: dict[str, Any], actuators: Sequence[str], out_dir: Path,
                 baselines: Sequence[str] = BASELINES) -> list[Path]:
    """One strip/box plot per metric: reduction per scenario by baseline, one panel per actuator."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    names = [b for b in baselines if b != "passive"]
    metrics = [(f"{sig}_weighted_rms", sig, "weighted_rms", "reduction_pct", "weighted-RMS reduction [%]")
               for sig in SIGNALS]
    metrics += [(f"{sig}_peak_weighted", sig, "peak_weighted", "reduction_pct", "weighted-peak reduction [%]")
                for sig in ("driver", "heave")]
    metrics += [("actuator_rms_power", "actuator", "rms_power", "active", "actuator RMS power [W]"),
                ("actuator_energy", "actuator", "energy", "active", "actuator energy [J]"),
                ("working_space", "suspension", "working_space", "active", "suspension working space [m]"),
                ("min_tyre_load", "suspension", "min_tyre_load", "active", "minimum tyre load [N]")]
    written = []
    for fname, sig, key, field_, label in metrics:
        fig, axes = plt.subplots(1, len(actuators), figsize=(5.5 * len(actuators), 4.0), squeeze=False)
        for ax, a in zip(axes[0], actuators, strict=True):
            data = []
            for b in names:
                vals = [blk[b][sig][key][field_] for k, blk in heldout.items()
                        if k.endswith("/" + a) and b in blk and "error" not in blk[b]]
                data.append([v for v in vals if math.isfinite(v)])
            ax.boxplot([d if d else [math.nan] for d in data], showfliers=False)
            for i, d in enumerate(data, start=1):
                ax.plot(np.full(len(d), i) + np.linspace(-0.15, 0.15, len(d)) if d else [], d, ".", alpha=0.6)
            ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
            ax.set_title(f"{a}", fontsize=9)
            ax.set_ylabel(label)
            if field_ == "reduction_pct":
                ax.axhline(0.0, color="k", lw=0.8)
            ax.grid(alpha=0.3)
        fig.suptitle(f"held-out set: {label} by baseline", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"heldout_{fname}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written
