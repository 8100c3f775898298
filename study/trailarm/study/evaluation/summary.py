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

from trailarm.study.cases import ACTUATOR_REALISM, SIGNALS
from trailarm.study.evaluation.baselines import BASELINES, actuator_applies
from trailarm.study.evaluation.scenarios import Scenario

#: key of a held-out block whose (scenario, actuator) is not a run of its own (baselines.actuator_applies)
NOT_APPLICABLE = "not_applicable"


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
            if not actuator_applies(s, a):
                out[f"{s.name}/{a}"] = {NOT_APPLICABLE: f"the scenario varies {sorted(s.realism)} itself; actuator "
                                                        f"{a!r} sets {sorted(ACTUATOR_REALISM[a])} (no run)"}
                continue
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


def summarise(heldout: dict[str, Any], actuators: Sequence[str], baselines: Sequence[str] = BASELINES,
              stability: dict[str, dict[str, dict[str, Any]]] | None = None) -> dict[str, Any]:
    """Distribution per actuator and baseline: weighted-RMS reductions of driver/heave/pitch/crew (median, 10th
    percentile, worst), the largest weighted-peak increase, actuator RMS power and energy (median, max), working
    space (max) and minimum tyre load (min), number of failed runs, the number of scenarios worse than passive in
    driver or heave; with ``stability`` (studies.stability_probe) whether the loop settles; the supervisor trips
    (total and scenarios with a trip) when the controller reports them."""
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
            entry["min_tyre_load_N"] = float(min(tl)) if tl else math.nan
            entry["n_worse_than_passive"] = sum(
                1 for x in ok if min(x["driver"]["weighted_rms"]["reduction_pct"],
                                     x["heave"]["weighted_rms"]["reduction_pct"]) < 0.0)
            probe = (stability or {}).get(a, {}).get(b)
            if probe is not None:
                entry["loop_settles"] = probe["settles"]
            trips = [x["supervisor"]["trips"]["active"] for x in ok if "supervisor" in x]
            if trips:
                entry["supervisor_trips"] = {"total": float(sum(trips)), "max": float(max(trips)),
                                             "runs_tripped": int(sum(1 for t in trips if t > 0)), "n": len(trips)}
            out[a][b] = entry
    return out


def format_summary(summary: dict[str, Any], title: str) -> str:
    """The summary table as text (one row per actuator and baseline)."""
    lines = [title]
    trips = any("supervisor_trips" in e for by_b in summary.values() for e in by_b.values())
    head = (f"{'actuator':13s} {'baseline':15s} {'driver med/p10/worst':>22s} {'heave med/p10/worst':>22s} "
            f"{'pitch med':>9s} {'crew med':>9s} {'peak+max':>8s} {'P_rms kW':>8s} {'E kJ':>6s} {'fail':>4s} "
            f"{'worse':>7s} {'loop':>11s}" + (f" {'trips':>9s}" if trips else ""))
    lines += [head, "-" * len(head)]
    for a, by_b in summary.items():
        for b, e in by_b.items():
            d, hv = e["driver_rms_reduction_pct"], e["heave_rms_reduction_pct"]
            n_ok = e["n_scenarios"] - e["n_failed"]
            worse = f"{e['n_worse_than_passive']}/{n_ok}" if "n_worse_than_passive" in e else "-"
            line = (f"{a:13s} {b:15s} {d['median']:7.1f}/{d['p10']:6.1f}/{d['worst']:7.1f} "
                    f"{hv['median']:7.1f}/{hv['p10']:6.1f}/{hv['worst']:7.1f} "
                    f"{e['pitch_rms_reduction_pct']['median']:9.1f} {e['crew_rms_reduction_pct']['median']:9.1f} "
                    f"{e['max_weighted_peak_increase_pct']:8.1f} {e['actuator_rms_power']['median'] / 1e3:8.2f} "
                    f"{e['actuator_energy']['median'] / 1e3:6.1f} {e['n_failed']:4d} {worse:>7s} "
                    f"{_loop_text(e.get('loop_settles', 'n/a')):>11s}")
            if trips:
                t = e.get("supervisor_trips")
                line += f" {t['total']:5.0f}/{t['runs_tripped']:<3d}" if t else f" {'-':>9s}"
            lines.append(line)
    lines.append("reductions in % vs the nominal passive of each scenario (weighted RMS); peak+max = largest weighted-"
                 "peak increase over signals and scenarios; P_rms/E = medians; worse = scenarios worse than passive in "
                 "driver or heave; loop = the stability probe (5 mm bump, 25 km/h: does the torque settle?), "
                 "LIMIT CYCLE = unstable loop, bounded only by the actuator's limits"
                 + ("; trips = supervisor trips, total/scenarios with a trip" if trips else ""))
    return "\n".join(lines)


def _loop_text(settles: Any) -> str:
    if settles is True:
        return "settles"
    if settles is False:
        return "LIMIT CYCLE"
    return "-" if settles is None else str(settles)


def format_scenarios(heldout: dict[str, Any], actuator: str, scenarios: Sequence[str],
                     stability: dict[str, dict[str, dict[str, Any]]] | None = None,
                     baselines: Sequence[str] = ("skyhook", "lq_fixed", "alq_anchored")) -> str:
    """Per scenario, one actuator: driver / heave weighted-RMS reduction of each baseline, the torque RMS over the
    last 2 s as % of its peak (a loop that does not settle after a transient road: high), and the supervisor trips
    (when the controller reports them; else ``-``)."""
    probe = (stability or {}).get(actuator, {})
    head = f"{'scenario':28s}" + "".join(f" {b + ' drv/hv':>20s} {'tail':>5s} {'trips':>5s}" for b in baselines)
    lines = [f"held-out scenarios, actuator {actuator} (" + ", ".join(
        f"{b}: {_loop_text(probe[b]['settles'])}" for b in baselines if b in probe) + ")", head, "-" * len(head)]
    for name in scenarios:
        blk = heldout.get(f"{name}/{actuator}", {})
        if NOT_APPLICABLE in blk:
            lines.append(f"{name:28s} (not applicable: the scenario sets the actuator itself)")
            continue
        line = f"{name:28s}"
        for b in baselines:
            x = blk.get(b)
            if x is None or "error" in x:
                line += f" {'failed' if x else '-':>20s} {'':>5s} {'':>5s}"
                continue
            d, hv = x["driver"]["weighted_rms"]["reduction_pct"], x["heave"]["weighted_rms"]["reduction_pct"]
            act = x["actuator"]
            tail = 100.0 * act["tail_tau_rms"]["active"] / act["max_abs_tau"]["active"] \
                if act["max_abs_tau"]["active"] > 0.0 else 0.0
            trips = f"{x['supervisor']['trips']['active']:5.0f}" if "supervisor" in x else f"{'-':>5s}"
            line += f" {d:9.1f}/{hv:9.1f} {tail:4.0f}% {trips}"
        lines.append(line)
    lines.append("drv/hv = driver / heave weighted-RMS reduction vs the nominal passive [%]; tail = torque RMS over "
                 "the last 2 s in % of the run's peak torque; trips = supervisor trips (- = not reported)")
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
