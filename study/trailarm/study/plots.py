"""Plots of the ride report, in the form of the paper's figures (time histories, arm angle vs reference, suspension
deflection, grouped bars of weighted RMS and peaks, passive vs active). Reads the run CSVs named in the report."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trailarm.study.cases import CASES
from trailarm.study.paths import REPO

PASSIVE = dict(color="0.45", lw=1.2, label="passive")
ACTIVE = dict(color="tab:red", lw=1.2, label="ALQ")


def _load(path: str) -> dict[str, np.ndarray]:
    p = Path(path)
    if not p.is_absolute():
        p = REPO / p
    with open(p) as fh:
        names = fh.readline().strip().split(",")
    table = np.loadtxt(p, delimiter=",", skiprows=1)
    return {n: table[:, i] for i, n in enumerate(names)}


def _save(fig, path: Path, written: list[Path]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    written.append(path)


def plot_time_histories(passive: dict, active: dict, title: str, path: Path, written: list[Path]) -> None:
    """Heave, pitch and driver motion and accelerations (paper Figs. 11, 16, 21, 24)."""
    import matplotlib.pyplot as plt

    rows = [("heave", "heave [m]", "acc_heave", "heave acc. [m/s²]"),
            ("pitch", "pitch [rad] (+ nose down)", "acc_pitch", "pitch acc. [rad/s²]"),
            ("driver_z", "driver vertical [m]", "acc_driver", "driver acc. [m/s²]")]
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for i, (disp, dlabel, acc, alabel) in enumerate(rows):
        for run, style in ((passive, PASSIVE), (active, ACTIVE)):
            axes[i, 0].plot(run["time"], run[disp], **style)
            axes[i, 1].plot(run["time"], run[acc], **style)
        axes[i, 0].set_ylabel(dlabel)
        axes[i, 1].set_ylabel(alabel)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(title)
    _save(fig, path, written)
    plt.close(fig)


def plot_arm_reference(passive: dict, active: dict, title: str, path: Path, written: list[Path]) -> None:
    """Arm angle vs reference, front and middle left arms (paper Figs. 13, 14, 19, 23, 26)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax, corner, name in ((axes[0], "FL", "front left"), (axes[1], "ML", "middle left")):
        ax.plot(passive["time"], passive[f"a_{corner}"], **PASSIVE)
        ax.plot(active["time"], active[f"a_{corner}"], **ACTIVE)
        ax.plot(active["time"], active[f"ref_{corner}"], color="tab:blue", lw=1.0, ls="--", label="ALQ reference")
        ax.set_ylabel(f"arm angle {name} [rad]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    _save(fig, path, written)
    plt.close(fig)


def plot_deflection_torque(passive: dict, active: dict, title: str, path: Path, written: list[Path]) -> None:
    """Suspension deflection of the front and middle arms (paper Fig. 17) and the applied torques."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for ax, corner, name in ((axes[0], "FL", "front left"), (axes[1], "ML", "middle left")):
        ax.plot(passive["time"], passive[f"defl_{corner}"], **PASSIVE)
        ax.plot(active["time"], active[f"defl_{corner}"], **ACTIVE)
        ax.set_ylabel(f"deflection {name} [m]")
    for corner, color in (("FL", "tab:red"), ("ML", "tab:orange")):
        axes[2].plot(active["time"], active[f"tau_app_{corner}"] / 1e3, color=color, lw=1.0, label=f"τ {corner}")
    axes[2].set_ylabel("applied torque [kN·m]")
    axes[2].legend()
    axes[0].legend()
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    _save(fig, path, written)
    plt.close(fig)


def plot_bars(block: dict, title: str, path: Path, written: list[Path]) -> None:
    """Grouped bars of weighted RMS and peaks, passive vs ALQ (paper Figs. 12, 18, 22, 25)."""
    import matplotlib.pyplot as plt

    signals = list(block)
    x = np.arange(len(signals))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, metric, label in ((axes[0], "weighted_rms", "weighted RMS [m/s²]"),
                              (axes[1], "peak", "peak (unweighted) [m/s², pitch rad/s²·0.4 m]")):
        p = [block[s][metric]["passive"] for s in signals]
        a = [block[s][metric]["active"] for s in signals]
        ax.bar(x - 0.2, p, 0.4, color="0.6", label="passive")
        bars = ax.bar(x + 0.2, a, 0.4, color="tab:red", label="ALQ")
        for b, s in zip(bars, signals, strict=True):
            ax.annotate(f"{block[s][metric]['reduction_pct']:.0f}%", (b.get_x() + b.get_width() / 2, b.get_height()),
                        ha="center", va="bottom", fontsize=8)
        ax.set_xticks(x, signals)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle(title)
    _save(fig, path, written)
    plt.close(fig)


def plot_reductions(report: dict, path: Path, written: list[Path]) -> None:
    """Weighted-RMS reductions of every case beside the paper's ranges."""
    import matplotlib.pyplot as plt

    cases = list(report["cases"])
    fig, ax = plt.subplots(figsize=(11, 4.5))
    width = 0.18
    signals = ("heave", "pitch", "driver", "crew")
    colors = ("tab:blue", "tab:green", "tab:red", "tab:purple")
    actuators = list(report.get("actuators") or ("ideal", "limited_5kNm"))  # every actuator column of the report
    markers = ("o", "x", "^", "s", "v")
    floor = -150.0  # reductions below this (an unstable loop: -2000 %) are drawn on the floor, value written
    for j, actuator in enumerate(actuators):
        unstable = report.get("stability", {}).get(actuator, {}).get("settles") is False
        for i, sig in enumerate(signals):
            vals = np.array([report["cases"][c].get(actuator, {}).get(sig, {}).get("weighted_rms", {})
                             .get("reduction_pct", np.nan) for c in cases], dtype=float)
            xs = np.arange(len(cases)) + (i - 1.5) * width + (j - (len(actuators) - 1) / 2) * 0.04
            ax.scatter(xs, np.maximum(vals, floor), color=colors[i], marker=markers[j % len(markers)],
                       label=f"{sig} ({actuator.replace('_', ' ')}{', loop unstable' if unstable else ''})")
            for x, v in zip(xs, vals, strict=True):
                if v < floor:
                    ax.annotate(f"{v:.0f}", (x, floor), textcoords="offset points", xytext=(0, 6), ha="center",
                                fontsize=6, rotation=90, color=colors[i])
    ax.set_ylim(bottom=floor - 10.0)
    for k, c in enumerate(cases):
        lo, hi = report["paper"][c]["rms_reduction_pct"]
        ax.fill_between([k - 0.45, k + 0.45], lo, hi, color="0.85", zorder=0)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(cases)), cases)
    ax.set_ylabel("weighted-RMS reduction [%]  (grey: paper range)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    _save(fig, path, written)
    plt.close(fig)


def plot_report(report: dict, out_dir: Path) -> list[Path]:
    """All plots of a ride report; returns the written paths."""
    import matplotlib

    matplotlib.use("Agg")
    out_dir = Path(out_dir)
    written: list[Path] = []
    for case, by_act in report["runs"].items():
        for actuator, runs in by_act.items():
            passive, active = _load(runs["passive"]), _load(runs["alq"])
            title = f"{CASES[case].title}, {actuator.replace('_', ' ')} actuator"
            if report.get("stability", {}).get(actuator, {}).get("settles") is False:
                title += " -- loop UNSTABLE (limit cycle)"
            stem = f"{case}_{actuator}"
            plot_time_histories(passive, active, title, out_dir / f"{stem}_time.png", written)
            plot_arm_reference(passive, active, title, out_dir / f"{stem}_arm_reference.png", written)
            plot_deflection_torque(passive, active, title, out_dir / f"{stem}_deflection.png", written)
            plot_bars(report["cases"][case][actuator], title, out_dir / f"{stem}_bars.png", written)
    plot_reductions(report, out_dir / "reductions.png", written)
    return written
