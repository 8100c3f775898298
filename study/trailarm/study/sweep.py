"""``trailarm sweep``: parameter studies and Monte Carlo on Dask (docs/sweeps.md).

* :class:`Engine` -- a Dask cluster to run on: a ``dask.distributed.LocalCluster`` of N worker processes with one
  thread each (pythonfmu FMUs share one interpreter per process), or an existing cluster by address. Each task runs
  on the worker's runner process (:mod:`trailarm.study.sweep_runner`), which keeps the unpacked SSP and FMUs.
  :meth:`Engine.map` is the one way this application runs batches (the sweep and ``trailarm report``).
* :func:`run_sweep` -- a spec (:mod:`trailarm.study.sweep_spec`) to ``DIR/results.parquet``, ``DIR/results.csv``,
  ``DIR/pairs.*`` (when pairing), ``DIR/runs/<id>.csv`` (when recording) and ``DIR/sweep.json``.

**Resumable.** Each run is keyed by a SHA-256 over (SSP bytes, parameters, stop time, code revision, what is
measured and recorded); its id is the first 16 hex digits. A finished run is appended to ``DIR/journal.jsonl`` (one
JSON line, flushed and fsync'ed) the moment its result arrives; results tables are rewritten from the journal
(atomically: temporary file, then rename) every few seconds and at the end. Running the same spec again skips runs
whose latest row is ``completed`` or ``failed`` (same inputs, same bits); ``timeout``, ``crashed`` and ``lost``
runs are run again; ``--force`` runs everything again. A killed sweep keeps every row it journaled.

**Fault tolerant.** A failed run is a row (status and error text), never a lost sweep. A Dask worker that dies
mid-run is restarted by its nanny and the scheduler reruns its task elsewhere (Dask's ``allowed-failures``, 3 by
default; beyond that the run is a ``lost`` row). A run that hangs past ``timeout`` is killed in its runner process
and recorded as ``timeout``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import subprocess
import sys
import time as _time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from trailarm.study.errors import RunFailedError, UsageError
from trailarm.study.ride import RIDE_METRIC_KEYS
from trailarm.study.sweep_plots import iter_rows, plot_sweep, read_table  # noqa: F401 (public here too)
from trailarm.study.sweep_spec import Run, Spec, SpecError, check_against, expand, load_spec

#: no dashboard, and the scheduler's HTTP routes on a free port (not 8787, which another cluster may hold)
LOCAL_SCHEDULER = {"dashboard": False, "dashboard_address": ":0"}
FINISHED = ("completed", "failed")  # statuses a rerun skips (deterministic outcomes)
RESULTS_EVERY_S = 5.0


# ---------------------------------------------------------------------------------------------- revision / keys
_REV: dict[str, str] = {}


def code_revision() -> str:
    """Package version + git revision; a tree with local changes adds a hash of ``git diff HEAD`` (so editing the
    code invalidates finished runs). ``unknown`` revision outside a checkout (an installed wheel: version only)."""
    if "rev" in _REV:
        return _REV["rev"]
    import trailarm.version

    here = Path(trailarm.version.__file__).resolve().parent
    rev = f"{trailarm.version.__version__}+{trailarm.version.revision()}"
    if rev.endswith("+dirty"):
        try:
            diff = subprocess.run(["git", "diff", "HEAD"], cwd=here, capture_output=True, timeout=20).stdout
            rev += "-" + hashlib.sha256(diff).hexdigest()[:12]
        except (OSError, subprocess.SubprocessError):
            pass
    _REV["rev"] = rev
    return rev


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _canonical(value: Any) -> Any:
    if isinstance(value, float):
        return {"float": value.hex()}  # exact, and 1 vs 1.0 vs True stay distinct
    return value


def run_key(ssp_sha: str, params: dict[str, Any], stop_time: float, revision: str, measured: Any = None,
            algorithm: str | None = None) -> str:
    """The content hash that identifies a run (hex SHA-256). ``algorithm``: a coupling algorithm that overrides
    the SSD's (part of the key only when given, so the keys of runs without one are unchanged)."""
    doc = {"ssp": ssp_sha, "params": sorted((k, _canonical(v)) for k, v in params.items()),
           "stop_time": float(stop_time).hex(), "revision": revision, "measured": measured}
    if algorithm is not None:
        doc["algorithm"] = algorithm
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------- engine
class Engine:
    """A Dask cluster for runs: ``Engine(workers=2)`` (LocalCluster) or ``Engine(scheduler="tcp://host:8786")``.

    Use as a context manager; a LocalCluster it started is shut down on exit (an external cluster is left alone).
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, client: Any = None) -> None:
        self.workers = workers
        self.scheduler = scheduler
        self.client = client
        self.cluster: Any = None
        self._own = client is None
        self.started_s = 0.0

    def __enter__(self) -> Engine:
        if self.client is None:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        import logging

        from distributed import Client, LocalCluster

        t0 = _time.perf_counter()
        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise RunFailedError(f"cannot reach the Dask scheduler {self.scheduler}: {exc}; start one with "
                                   f"`dask scheduler` and workers with `dask worker {self.scheduler} --nthreads 1` "
                                   f"(docs/sweeps.md)") from None
        else:
            n = int(self.workers or os.cpu_count() or 1)
            if n < 1:
                raise UsageError(f"--workers must be >= 1 (got {n})")
            # one thread per worker process: pythonfmu FMUs share one interpreter per process (fmi-notes §1.3)
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                        silence_logs=logging.ERROR, scheduler_kwargs=LOCAL_SCHEDULER)
            self.client = Client(self.cluster)
        self.warm()
        self.started_s = _time.perf_counter() - t0

    def warm(self) -> None:
        """Start every worker's runner process (interpreter, imports) before the first run; a worker that joins
        later starts its runner with its first run."""
        from distributed import wait

        from trailarm.study.sweep_runner import warm_task

        workers = list(self.client.scheduler_info().get("workers", {}))
        futures = [self.client.submit(warm_task, workers=[w], allow_other_workers=False, pure=False,
                                      key=f"trailarm-warm-{i}-{_time.time_ns()}") for i, w in enumerate(workers)]
        wait(futures, timeout=600)
        for f in futures:
            f.release()

    def close(self) -> None:
        if not self._own:
            return
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def describe(self) -> dict[str, Any]:
        """Cluster facts for ``sweep.json``: kind, scheduler address, workers, threads, versions."""
        import dask
        import distributed

        info = self.client.scheduler_info() if self.client is not None else {}
        workers = info.get("workers", {})
        return {"kind": "external" if self.scheduler else ("local" if self._own else "given"),
                "scheduler": info.get("address"), "workers": len(workers),
                "threads": sorted({w.get("nthreads") for w in workers.values()}),
                "dask": dask.__version__, "distributed": distributed.__version__,
                "startup_s": self.started_s}

    def map(self, jobs: list[dict[str, Any]], on_result: Callable[[int, dict[str, Any]], None],
            should_stop: Callable[[], bool] = lambda: False) -> None:
        """Run ``jobs`` (request dicts of :mod:`.sweep_runner`, each with ``ssp_path``) and call
        ``on_result(i, result)`` as each finishes, in completion order. A task Dask gives up on becomes a ``lost``
        result; nothing here raises for a single run."""
        from distributed import as_completed

        from trailarm.study.sweep_runner import run_task

        client = self.client
        shipped: dict[str, Any] = {}
        futures = {}
        nonce = f"{os.getpid()}-{_time.time_ns()}"
        for i, job in enumerate(jobs):
            sha = job["ssp_sha"]
            if sha not in shipped:  # the SSP bytes go to every worker once (they may not see the client's disk)
                data = Path(job["ssp_path"]).read_bytes()
                shipped[sha] = client.scatter(data, broadcast=True, hash=False)
            fut = client.submit(run_task, job, shipped[sha], key=f"trailarm-run-{job.get('run_id', i)}-{nonce}",
                                pure=False)
            futures[fut] = i
        try:
            for fut in as_completed(list(futures)):
                i = futures.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # KilledWorker, a broken worker environment, ...
                    result = {"status": "lost", "error": f"{type(exc).__name__}: {exc}", "wall_time": math.nan,
                              "worker": ""}
                on_result(i, result)
                fut.release()
                if should_stop():
                    break
        finally:
            if futures:
                client.cancel(list(futures))
            for f in shipped.values():
                f.release()


# ---------------------------------------------------------------------------------------------- journal / tables
def read_journal(path: Path) -> dict[str, dict[str, Any]]:
    """key -> latest row; a torn last line (a sweep killed while writing) is ignored."""
    rows: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return rows
    with open(path) as fh:
        for line in fh:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "key" in row:
                rows[row["key"]] = row
    return rows


def _append(path: Path, row: dict[str, Any]) -> None:
    with open(path, "a") as fh:
        fh.write(json.dumps(row, sort_keys=True) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _csv_text(columns: list[str], rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        out = []
        for c in columns:
            v = row.get(c)
            out.append("" if v is None else repr(v) if isinstance(v, float) else v)
        w.writerow(out)
    return buf.getvalue()


def write_table(base: Path, columns: list[str], rows: list[dict[str, Any]]) -> None:
    """``base.parquet`` (pyarrow) and ``base.csv`` (floats as shortest round-trip text), each written atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    for c in columns:
        values = [row.get(c) for row in rows]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[c] = pa.array([None if v is None else str(v) for v in values])
    table = pa.table(arrays) if columns else pa.table({})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    base.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(base.with_suffix(".parquet"), sink.getvalue().to_pybytes())
    _atomic_write(base.with_suffix(".csv"), _csv_text(columns, rows).encode())


def metric_columns(spec: Spec) -> list[str]:
    return [f"{m.name}.{k}" for m in spec.metric_list() for k in RIDE_METRIC_KEYS]


def _value(v: Any) -> Any:
    return None if isinstance(v, float) and math.isnan(v) else v


def result_rows(spec: Spec, runs: list[Run], keys: list[str], journal: dict[str, dict]) -> tuple[list[str], list[dict]]:
    """The results table: one row per run of the spec (runs not finished yet are ``pending``)."""
    varied = list(dict.fromkeys(c for r in runs for c in r.varied))
    mcols = metric_columns(spec)
    columns = ["run_id", "index", *varied, "status", "error", "wall_time", "worker", *mcols]
    rows = []
    for run, key in zip(runs, keys, strict=True):
        j = journal.get(key)
        row: dict[str, Any] = {"run_id": key[:16], "index": run.index, **run.varied}
        if j is None:
            row.update(status="pending", error="", wall_time=None, worker="")
        else:
            row.update(status=j["status"], error=j.get("error", ""), wall_time=_value(j.get("wall_time")),
                       worker=j.get("worker", ""))
            for c in mcols:
                row[c] = _value(j.get("metrics", {}).get(c))
        rows.append(row)
    return columns, rows


def pair_rows(spec: Spec, runs: list[Run], rows: list[dict]) -> tuple[list[str], list[dict]]:
    """Reductions ``100 (baseline - other) / baseline`` of every metric between runs that differ only in the pair
    key; the baseline is the pair key's first grid value."""
    from trailarm.study.ride import reduction_pct

    pair = spec.pair
    if pair is None:
        return [], []
    base_value = spec.grid[pair][0]
    pair_cols = set(runs[0].pair_columns) if runs else set()
    varied = [c for c in dict.fromkeys(c for r in runs for c in r.varied) if c not in pair_cols]
    mcols = metric_columns(spec)
    columns = [*varied, "baseline", "compared", "status", "baseline_run", "compared_run",
               *[f"{c}.reduction_pct" for c in mcols]]
    by_group: dict[tuple, dict[str, dict]] = {}
    for run, row in zip(runs, rows, strict=True):
        by_group.setdefault(run.group or (), {})[repr(run.pair_value)] = row
    out = []
    for run, _row in zip(runs, rows, strict=True):
        if run.pair_value != base_value:
            continue
        group = by_group[run.group or ()]
        base = group[repr(base_value)]
        for value in spec.grid[pair][1:]:
            other = group.get(repr(value))
            entry = {c: run.varied[c] for c in varied}
            entry.update(baseline=str(base_value), compared=str(value), baseline_run=base["run_id"],
                         compared_run=other["run_id"] if other else "")
            ok = other is not None and base["status"] == "completed" and other["status"] == "completed"
            entry["status"] = "completed" if ok else "incomplete"
            for c in mcols:
                both = ok and other is not None and base[c] is not None and other[c] is not None
                entry[f"{c}.reduction_pct"] = _value(reduction_pct(base[c], other[c])) if both and other else None
            out.append(entry)
    return columns, out


def write_results(out: Path, spec: Spec, runs: list[Run], keys: list[str], journal: dict[str, dict]) -> dict:
    columns, rows = result_rows(spec, runs, keys, journal)
    write_table(out / "results", columns, rows)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    if spec.pair is not None:
        pcols, prows = pair_rows(spec, runs, rows)
        write_table(out / "pairs", pcols, prows)
    return counts


def _write_series(path: Path, series: dict[str, Any]) -> None:
    """A recorded run as the master's CSV format (``time``, then ``component.variable``; exact text)."""
    import numpy as np

    from trailarm.cosim.recorder import row_format, write_rows

    names = series["names"]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    values = np.column_stack([np.asarray(series["data"][n], dtype=np.float64) for n in names]) if names else \
        np.zeros((len(series["time"]), 0))
    with open(tmp, "w", newline="") as fh:
        fh.write(",".join(["time", *names]) + "\n")
        write_rows(fh, row_format([series["types"].get(n, "Real") for n in names]), series["time"], values)
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------- the sweep
def prepare(spec_or_path: Spec | str | Path) -> tuple[Spec, list[Run], str, list[str]]:
    """Load and check the spec against its system; the runs, the SSP hash and each run's key."""
    from trailarm.cosim.ssp import SspError, load_system

    spec = spec_or_path if isinstance(spec_or_path, Spec) else load_spec(spec_or_path)
    if not spec.system.is_file():
        raise SpecError(f"{spec.path or 'spec'}: system {str(spec.system)!r} is not a file (build it with "
                        f"`trailarm build`, or fix the path; a relative path is relative to the spec file)")
    try:
        system = load_system(spec.system)
    except SspError as exc:
        raise SpecError(f"{spec.path or 'spec'}: system: {exc}") from None
    try:
        check_against(spec, system)
        runs = expand(spec, system)
    finally:
        system.close()
    sha = file_sha256(spec.system)
    rev = code_revision()
    measured = {"metrics": [[m.name, m.output, m.weighting, m.k] for m in spec.metric_list()], "record": spec.record}
    keys = [run_key(sha, r.params, r.stop_time or spec.stop_time, rev, measured, r.algorithm) for r in runs]
    return spec, runs, sha, keys


def _job(spec: Spec, run: Run, sha: str, key: str) -> dict[str, Any]:
    return {"run_id": key[:16], "key": key, "ssp_path": str(spec.system), "ssp_sha": sha, "params": run.params,
            "stop_time": run.stop_time or spec.stop_time, "algorithm": run.algorithm, "timeout": spec.timeout,
            "metrics": [(m.name, m.output, m.weighting, m.k) for m in spec.metric_list()],
            "record": "all" if spec.record is True else (spec.record or False)}


def run_sweep(spec_or_path: Spec | str | Path, out: str | Path, workers: int | None = None,
              scheduler: str | None = None, force: bool = False, progress: bool = True, client: Any = None,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run a study; returns the ``sweep.json`` document. See the module docstring."""
    t_start = _time.perf_counter()
    spec, runs, sha, keys = prepare(spec_or_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    journal_path = out / "journal.jsonl"
    journal = read_journal(journal_path)
    todo, queued = [], set()
    for i, key in enumerate(keys):
        if key in queued:  # the same run twice in one study (e.g. repeated random choices): run it once
            continue
        row = journal.get(key)
        done = row is not None and row["status"] in FINISHED and not force
        if done and row is not None and spec.record and row["status"] == "completed":
            done = (out / "runs" / f"{key[:16]}.csv").is_file()  # a recorded run whose CSV is gone runs again
        if not done:
            todo.append(i)
            queued.add(key)
    doc: dict[str, Any] = {
        "spec": spec.raw, "spec_path": str(spec.path) if spec.path else None, "system": str(spec.system),
        "system_sha256": sha, "revision": code_revision(), "runs": len(runs), "to_run": len(todo),
        "skipped": len(set(keys)) - len(todo), "force": bool(force), "started": datetime.now(UTC).isoformat(),
        "status": "running", "cluster": None, "timings": {}}
    _atomic_write(out / "sweep.json", json.dumps(doc, indent=2, default=str).encode())
    log(f"sweep: {len(runs)} runs, {doc['skipped']} already finished, {len(todo)} to run -> {out}")
    counts = write_results(out, spec, runs, keys, journal)
    t_runs = _time.perf_counter()
    walls: list[float] = []
    interrupted = False
    if todo:
        jobs = [_job(spec, runs[i], sha, keys[i]) for i in todo]
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(jobs), desc="sweep", unit="run", file=sys.stderr, dynamic_ncols=True)
        failed = 0
        last_write = [_time.perf_counter()]

        def on_result(j: int, result: dict[str, Any]) -> None:
            nonlocal failed
            i = todo[j]
            key = keys[i]
            series = result.pop("series", None)
            if series is not None:
                _write_series(out / "runs" / f"{key[:16]}.csv", series)
            row = {"key": key, "run_id": key[:16], "index": i, "params": runs[i].varied,
                   "status": result.get("status", "lost"), "error": result.get("error", ""),
                   "wall_time": result.get("wall_time"), "cpu_time": result.get("cpu_time"),
                   "worker": result.get("worker", ""),
                   "metrics": result.get("metrics", {}), "revision": doc["revision"],
                   "finished": datetime.now(UTC).isoformat()}
            _append(journal_path, row)
            journal[key] = row
            if row["status"] == "completed" and row["wall_time"] is not None:
                walls.append(float(row["wall_time"]))
            else:
                failed += 1
            if bar is not None:
                bar.set_postfix_str(f"failed {failed}", refresh=False)
                bar.update(1)
            if _time.perf_counter() - last_write[0] > RESULTS_EVERY_S:
                write_results(out, spec, runs, keys, journal)
                last_write[0] = _time.perf_counter()

        try:
            with Engine(workers=min(workers or os.cpu_count() or 1, len(jobs)) if not scheduler else None,
                        scheduler=scheduler, client=client) as engine:
                doc["cluster"] = engine.describe()
                t_runs = _time.perf_counter()
                engine.map(jobs, on_result)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if bar is not None:
                bar.close()
    t_end = _time.perf_counter()
    counts = write_results(out, spec, runs, keys, journal)
    doc.update(status="interrupted" if interrupted else "finished", finished=datetime.now(UTC).isoformat(),
               counts=counts)
    doc["timings"] = {"total_s": t_end - t_start, "runs_s": t_end - t_runs,
                      "setup_s": t_runs - t_start,
                      "run_wall_median_s": sorted(walls)[len(walls) // 2] if walls else None,
                      "run_wall_sum_s": sum(walls)}
    _atomic_write(out / "sweep.json", json.dumps(doc, indent=2, default=str).encode())
    summary = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
    log(f"sweep {doc['status']}: {summary}; wall {t_end - t_start:.1f} s; wrote {out / 'results.parquet'}, "
        f"{out / 'results.csv'}" + (f", {out / 'pairs.csv'}" if spec.pair else ""))
    if interrupted:
        raise KeyboardInterrupt
    return doc


def sweep_main(spec: str | None, out: str | None, workers: int | None, scheduler: str | None, force: bool,
               plot: str | None, quiet: bool = False) -> int:
    """The ``trailarm sweep`` command."""
    if plot:
        written = plot_sweep(plot)
        print(f"wrote {len(written)} plots in {Path(plot) / 'plots'}")
        return 0
    if not spec or not out:
        raise UsageError("give SPEC.toml and --out DIR (or --plot DIR)")
    if workers is not None and workers < 1:
        raise UsageError(f"--workers must be >= 1 (got {workers})")
    doc = run_sweep(spec, out, workers=workers, scheduler=scheduler, force=force, progress=not quiet)
    bad = {k: v for k, v in doc.get("counts", {}).items() if k != "completed"}
    return 1 if bad else 0
