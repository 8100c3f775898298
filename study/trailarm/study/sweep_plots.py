"""Plots and tables of a finished sweep (``trailarm sweep --plot DIR``, docs/sweeps.md): the reduction against each
varied parameter (paired studies), metric or reduction distributions (random studies)."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from trailarm.study.errors import MissingInputError


def read_table(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """(column names, rows as dicts) of a parquet table."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    return table.column_names, table.to_pylist()


def plot_sweep(out: str | Path) -> list[Path]:
    """``trailarm sweep --plot DIR``: reduction against each varied parameter (paired studies), metric or reduction
    distributions (random studies); PNGs in ``DIR/plots``."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    if not (out / "results.parquet").is_file() or not (out / "sweep.json").is_file():
        raise MissingInputError(f"{out} holds no sweep results (results.parquet, sweep.json); run `trailarm sweep "
                                f"SPEC.toml --out {out}` first")
    doc = json.loads((out / "sweep.json").read_text())
    spec_raw = doc.get("spec", {})
    random_study = bool(spec_raw.get("random"))
    paired = (out / "pairs.parquet").is_file() and spec_raw.get("pair")
    cols, rows = read_table(out / ("pairs.parquet" if paired else "results.parquet"))
    rows = [r for r in rows if r.get("status") == "completed"]
    suffix = ".weighted_rms.reduction_pct" if paired else ".weighted_rms"
    ycols = [c for c in cols if c.endswith(suffix)]
    fixed = {"run_id", "index", "status", "error", "wall_time", "worker", "baseline", "compared", "baseline_run",
             "compared_run"}
    params = [c for c in cols if c not in fixed and not c.startswith(tuple(y.split(".")[0] + "." for y in ycols))]
    written: list[Path] = []
    (out / "plots").mkdir(parents=True, exist_ok=True)
    label = "reduction of weighted RMS [%]" if paired else "weighted RMS"
    distinct: dict[tuple, str] = {}  # one column per glob: the expanded names hold the same values
    for p in params:
        distinct.setdefault(tuple(r.get(p) for r in rows), p)
    params = list(distinct.values())
    numeric = [p for p in params if rows and all(isinstance(r.get(p), int | float) and not isinstance(r.get(p), bool)
                                                 for r in rows)]
    for p in numeric:
        fig, ax = plt.subplots(figsize=(7, 4))
        others = [q for q in params if q != p]
        groups: dict[tuple, list[dict]] = {}
        for r in rows:
            groups.setdefault(tuple(f"{q}={r[q]:g}" if isinstance(r[q], float) else f"{q}={r[q]}" for q in others
                                    if not random_study), []).append(r)
        for y in ycols:
            for g, members in groups.items():
                members = sorted(members, key=lambda r: r[p])
                name = y.removesuffix(suffix) + (f" ({', '.join(g)})" if g and len(groups) > 1 else "")
                style = "o" if random_study else "o-"
                ax.plot([r[p] for r in members], [r[y] for r in members], style, ms=3, label=name)
        ax.set_xlabel(p)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / "plots" / f"vs_{p.replace('*', 'x')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    if random_study and ycols:
        fig, ax = plt.subplots(figsize=(7, 4))
        every = [r[y] for y in ycols for r in rows if r[y] is not None]
        bins: int | list[float] = np.linspace(min(every), max(every), 31).tolist() if every else 10
        for y in ycols:
            ax.hist([r[y] for r in rows if r[y] is not None], bins=bins, alpha=0.5, label=y.removesuffix(suffix))
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.set_title(f"{len(rows)} completed {'pairs' if paired else 'runs'}")
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / "plots" / "distribution.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def iter_rows(out: str | Path) -> Iterable[dict[str, Any]]:
    """The rows of ``DIR/results.parquet`` as dicts."""
    return read_table(Path(out) / "results.parquet")[1]
