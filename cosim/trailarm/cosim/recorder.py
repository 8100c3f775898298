"""Observers of a co-simulation run, and the :class:`Results` they produce (style.md: stepping, observing and
manipulating are separate roles, as in libcosim's observers).

An observer is any object with the three methods of :class:`Observer`; the master calls them and never the other way
round, except that an observer may read values in batches (``master.sampler(names)``) and may ask the master to stop
(``master.request_stop(reason)``).

* :class:`Recorder` -- values of chosen variables at t0 and every ``decimation``-th step into preallocated numpy
  chunks; with ``path`` the chunks are streamed to a CSV file as they fill (memory flat in simulated time);
* :class:`ProgressBar` -- a tqdm bar, only for long runs or when asked;
* :class:`StepHook` -- user code called every ``every`` steps; returning ``False`` stops the run cleanly.
"""

from __future__ import annotations

import csv
import ctypes
import io
import json
import sys
import time as _time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .output import OutputError, OutputFile, sidecar_path


class Observer(Protocol):
    """What the master calls on an observer (all three are required; see :class:`Recorder` for an example).

    Optional: ``next_step(n) -> int``, the next step counter after n at which ``on_step`` does anything. An observer
    that has it promises that ``on_step`` at the steps strictly between is a no-op, so the master may run those steps
    in one C call (cosim/native_step.py ``Batch``); it still calls ``on_step`` at the step returned (and may call it
    at others). Without it, ``on_step`` runs after every step.
    """

    def on_start(self, master: Any) -> None:
        """After initialization, before the first step (time t0, step counter n = 0)."""

    def on_step(self, n: int, t: float, master: Any) -> None:
        """After step n-1 -> n completed for every component; ``t = t0 + n*h`` (exact, never accumulated)."""

    def on_finish(self, master: Any, status: str) -> None:
        """Once, when the run ends: ``status`` is ``"completed"`` or ``"stopped"`` (failure, stop request)."""


_memmove = ctypes.memmove


def _not_started(row: np.ndarray) -> None:
    raise RuntimeError("Recorder: on_start was not called")  # the sampler is set by on_start

# ---------------------------------------------------------------------------------------------- CSV helpers
_NUMPY_TYPES = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_}


def row_format(types: list[str]) -> str:
    """The %-format of one CSV row: time, then each column by its type (exact: reads back bit for bit)."""
    # %r on Python floats is the shortest text that reads back bit-identically; integers/booleans as integers
    return ",".join(["%r"] + ["%d" if t in ("Integer", "Boolean") else "%r" for t in types]) + "\n"


def write_rows(fh: Any, fmt: str, times: np.ndarray, values: np.ndarray) -> None:
    """Write the rows (time, values) to the open text file ``fh`` in the :func:`row_format` ``fmt``."""
    if len(times) == 0:
        return
    table = np.column_stack([times, values]).tolist()  # Python floats, for %r
    fh.write("".join(fmt % tuple(row) for row in table))


def header_line(names: list[str]) -> str:
    """The CSV header row ``time,<names>``, each name quoted as RFC 4180 requires (comma, quote, line break)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(["time", *names])
    return buf.getvalue()


def read_header(path: str | Path) -> list[str]:
    """The column names of a results CSV (RFC 4180 quoting), ``time`` first."""
    with open(path, newline="") as fh:
        return next(csv.reader(fh), [])


def check_column(name: str) -> None:
    """Refuse a variable name that cannot be a CSV column of this format (a control character, e.g. a line break,
    breaks row-per-line readers such as numpy.loadtxt even when quoted)."""
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise OutputError(f"variable {name!r} contains a control character (line break, tab, ...) and cannot be a CSV "
                          f"column; record other variables or rename it")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    return str(value)


# ---------------------------------------------------------------------------------------------- results
class Results:
    """Recorded signals of one run.

    Attributes
    ----------
    time : recorded times [s], ``t0 + n*h`` for the recorded step counters ``steps``.
    data : ``"component.variable"`` -> values (float64 for Real, int64 for Integer, bool for Boolean).
    units : ``"component.variable"`` -> unit (None if unknown / dimensionless without a unit).
    meta : step size, algorithm, order, wall time, real-time factor, git revision, parameters, stop reason, ...
    status : ``"completed"`` or ``"stopped"``.
    error : the error text when stopped by a failure, else None; ``exception`` the :class:`CosimError` itself.

    ``results["plant.arm_angle"]`` is ``results.data["plant.arm_angle"]``.
    """

    def __init__(self, time: np.ndarray | None, data: dict[str, np.ndarray] | None, units: dict[str, str | None],
                 meta: dict[str, Any], status: str = "completed", error: str | None = None,
                 exception: BaseException | None = None, steps: np.ndarray | None = None,
                 types: dict[str, str] | None = None, csv_path: Path | None = None,
                 names: list[str] | None = None) -> None:
        self._names = list(names) if names is not None else None
        self._time = time
        self._data = data
        self._steps = steps
        self.units = dict(units)
        self.meta = dict(meta)
        self.status = status
        self.error = error
        self.exception = exception
        self.types = dict(types or {})
        self.csv_path = csv_path

    # -------------------------------------------------------------- lazy loading of streamed results
    def _load(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(time, data), read from the streamed CSV on first use."""
        if self._time is not None and self._data is not None:
            return self._time, self._data
        assert self.csv_path is not None, "Results hold either their data or the CSV that has them"
        header = read_header(self.csv_path)
        table = np.loadtxt(self.csv_path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
        if table.size == 0:
            table = np.zeros((0, len(header)))
        time = table[:, 0].copy()
        data: dict[str, np.ndarray] = {}
        for i, name in enumerate(header[1:], 1):
            data[name] = table[:, i].astype(_NUMPY_TYPES.get(self.types.get(name, "Real"), np.float64))
        self._time, self._data = time, data
        return time, data

    @property
    def time(self) -> np.ndarray:
        return self._load()[0]

    @property
    def data(self) -> dict[str, np.ndarray]:
        return self._load()[1]

    @property
    def steps(self) -> np.ndarray:
        """Recorded step counters n (t = t0 + n*h)."""
        if self._steps is None:
            h, t0 = self.meta.get("step_size"), self.meta.get("start_time", 0.0)
            self._steps = np.rint((self.time - t0) / h).astype(np.int64) if h else np.arange(len(self.time))
        return self._steps

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[name]
        except KeyError:
            import difflib

            close = difflib.get_close_matches(name, list(self.data), n=3)
            hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
            raise KeyError(f"{name!r} was not recorded{hint}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.data

    @property
    def names(self) -> list[str]:
        """Recorded variable names, in column order (for streamed results: from the CSV header, without loading)."""
        if self._names is not None:
            return list(self._names)
        if self._data is None and self.csv_path is not None:
            return read_header(self.csv_path)[1:]
        return list(self.data)

    def raise_for_status(self) -> Results:
        """Raise the stored :class:`CosimError` if the run was stopped by a failure; return self otherwise."""
        if self.exception is not None:
            raise self.exception
        return self

    def __repr__(self) -> str:
        n = len(self.time)
        span = f"{float(self.time[0])!r}..{float(self.time[-1])!r} s" if n else "empty"
        return f"<Results {self.status}: {n} rows, {len(self.data)} signals, {span}>"

    # -------------------------------------------------------------- export
    def metadata(self) -> dict[str, Any]:
        """The JSON sidecar content: units, types, status, error and every meta entry."""
        return _jsonable({**self.meta, "status": self.status, "error": self.error, "units": self.units,
                          "types": self.types, "columns": ["time", *self.names]})

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV with one header row (``time``, then ``component.variable``) and a JSON sidecar
        ``<path>.json`` (units, parameters, git revision, step size, algorithm, wall time, real-time factor,
        status). Returns the CSV path."""
        path = Path(path)
        names = self.names
        for name in names:
            check_column(name)
        types = [self.types.get(n, "Real") for n in names]
        values = np.column_stack([self.data[n].astype(np.float64) for n in names]) if names else \
            np.zeros((len(self.time), 0))
        out = OutputFile(path)
        try:
            out.write(header_line(names))
            write_rows(out, row_format(types), self.time, values)
            out.commit(_jsonable(self.metadata()))
        finally:
            out.abort()
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> Results:
        """Read results written by :meth:`to_csv` or a streaming :class:`Recorder` (uses the sidecar if present)."""
        path = Path(path)
        meta: dict[str, Any] = {}
        if sidecar_path(path).is_file():
            meta = json.loads(sidecar_path(path).read_text())
        units = meta.pop("units", {}) or {}
        types = meta.pop("types", {}) or {}
        status = meta.pop("status", "completed")
        error = meta.pop("error", None)
        meta.pop("columns", None)
        return cls(None, None, units, meta, status=status, error=error, types=types, csv_path=path)


def write_sidecar(path: Path, metadata: dict[str, Any]) -> Path:
    """Write the JSON metadata next to a results CSV (temporary file, then rename)."""
    import os

    side = sidecar_path(path)
    tmp = side.with_name(f".{side.name}.{os.getpid()}.partial")
    tmp.write_text(json.dumps(_jsonable(metadata), indent=2, sort_keys=True) + "\n")
    os.replace(tmp, side)
    return side


# ---------------------------------------------------------------------------------------------- recorder
class Recorder:
    """Record variables at t0 and every ``decimation``-th step.

    Parameters
    ----------
    variables : ``"component.variable"`` names (any readable variable: outputs and connected inputs are read from
        the master's buffers, anything else with one batched FMI get per component and type); None = every output
        of every component (String outputs excluded). An input is recorded as the value the master last set, i.e.
        the value held over the step that ends at the row's time.
    decimation : record every ``decimation``-th step (1 = every step).
    path : stream the rows to this CSV (plus the JSON sidecar ``<path>.json`` at the end) in chunks, so memory stays
        flat in simulated time; the :class:`Results` then read the CSV lazily. The rows go to a temporary file in
        the same folder under a lock, and the CSV and its sidecar are renamed into place together at the end (also
        after a failure or an interruption, with that status in the sidecar): see :mod:`cosim.output`. The output
        is checked and locked by :meth:`open_output` -- called by the master before it loads any FMU, or earlier
        by the caller.
    chunk : rows per preallocated chunk.
    """

    def __init__(self, variables: Iterable[str] | None = None, decimation: int = 1, path: str | Path | None = None,
                 chunk: int = 4096) -> None:
        if int(decimation) != decimation or decimation < 1:
            raise ValueError(f"Recorder.decimation must be an integer >= 1 (got {decimation!r})")
        if chunk < 1:
            raise ValueError(f"Recorder.chunk must be >= 1 (got {chunk!r})")
        self.variables = None if variables is None else list(variables)
        self.decimation = int(decimation)
        self.path = Path(path) if path is not None else None
        self.chunk = int(chunk)
        self.names: list[str] = []
        self.types: dict[str, str] = {}
        self.units: dict[str, str | None] = {}
        self._fh: OutputFile | None = None
        self._out: OutputFile | None = None
        self._chunks: list[tuple[np.ndarray, np.ndarray]] = []
        self._buf = np.empty((0, 0), dtype=np.float64)  # (chunk, len(names)) from on_start
        self._steps = np.empty(0, dtype=np.int64)
        self._rows = 0
        self._fill: Callable[[np.ndarray], None] = _not_started
        self._t0 = 0.0
        self._h = 1.0
        self._fmt = ""
        self._last_recorded = -1
        # raw-snapshot path (Master.bus_rows): one memmove per bus and step, columns selected per chunk
        self._raw: np.ndarray | None = None
        self._raw_base = 0
        self._raw_stride = 0
        self._segments: list[tuple[int, Any, int]] = []
        self._columns: np.ndarray | None = None

    # -------------------------------------------------------------- output file
    def open_output(self, protect: Iterable[str | Path | None] = ()) -> None:
        """Check and lock the output CSV and create its temporary file (no-op without ``path`` or if done)."""
        if self.path is not None and self._out is None:
            self._out = OutputFile(self.path, protect)

    def on_prepare(self, master: Any) -> None:
        """Before the master loads any FMU: check and lock the output (it must not be the input or lie inside it)."""
        names = self.variables or []
        for name in names:
            try:
                master.variable(name)
            except KeyError as exc:
                raise KeyError(f"cannot record {name!r}: {exc.args[0]}") from None
        system = master.system
        protect = [system.source, getattr(system, "workdir", None)]
        root = getattr(system, "package_root", None)
        if system.source is not None and Path(system.source).is_dir():  # an unpacked SSP folder: all of it
            protect.append(system.source)
        for comp in system.components.values():  # (for an .ssd input: the SSD itself and the files it uses)
            protect.append(comp.path)
            for binding in [*comp.bindings, *system.bindings]:
                if binding.source and root is not None:
                    protect.append(Path(root) / binding.source)
        self.open_output(protect)

    def abort(self) -> None:
        """Drop the temporary output file and the lock (a run that never finished); idempotent."""
        if self._out is not None:
            self._out.abort()
        self._fh = None

    # -------------------------------------------------------------- observer protocol
    def on_start(self, master: Any) -> None:
        self.names = list(self.variables) if self.variables is not None else master.output_names()
        info = master.variable_info(self.names)
        self.types = {n: info[n][0] for n in self.names}
        self.units = {n: info[n][1] for n in self.names}
        self._fill = master.sampler(self.names)
        self._t0, self._h = master.start_time, master.step_size
        self._buf = np.empty((self.chunk, len(self.names)), dtype=np.float64)
        self._steps = np.empty(self.chunk, dtype=np.int64)
        plan = master.bus_rows(self.names) if hasattr(master, "bus_rows") and self.names else None
        if plan is not None:
            self._segments, width, self._columns = plan
            self._raw = np.empty((self.chunk, width), dtype=np.float64)
            self._raw_base = self._raw.ctypes.data
            self._raw_stride = self._raw.strides[0]
        else:
            self._raw = None
        self._rows = 0
        self._chunks = []
        self._fmt = row_format([self.types[n] for n in self.names])
        if self.path is not None:
            for name in self.names:
                check_column(name)
            self._fh = self._out if self._out is not None else OutputFile(self.path)
            self._out = self._fh
            self._fh.write(header_line(self.names))
        self._record(master.n)

    def on_step(self, n: int, t: float, master: Any) -> None:
        if n % self.decimation == 0:
            self._record(n)

    def next_step(self, n: int) -> int:
        return (n // self.decimation + 1) * self.decimation

    def on_finish(self, master: Any, status: str) -> None:
        self._flush()

    # -------------------------------------------------------------- rows written by the master's C loop
    def raw_plan(self) -> tuple[int, int, list[tuple[int, int, int]], int] | None:
        """For a master that writes this recorder's rows itself (cosim/native_step.py Batch), after ``on_start``:
        ``(address of row 0, bytes per row, [(offset in the row, source address, bytes)], address of the int64
        step counters)`` -- the copies :meth:`_record` makes -- or None when the recorder samples through
        ``master.sampler`` instead. The writer fills rows ``rows_filled()`` .. (at most ``rows_free()`` of them)
        and then calls :meth:`add_rows`."""
        if self._raw is None:
            return None
        segments = [(offset, ctypes.addressof(bus), nbytes) for offset, bus, nbytes in self._segments]
        return self._raw_base, self._raw_stride, segments, self._steps.ctypes.data

    def rows_filled(self) -> int:
        return self._rows

    def rows_free(self) -> int:
        return self.chunk - self._rows

    def add_rows(self, k: int) -> None:
        """``k`` rows were written after the filled ones (raw_plan)."""
        if k:
            self._rows += k
            self._last_recorded = int(self._steps[self._rows - 1])

    # -------------------------------------------------------------- internals
    def _record(self, n: int) -> None:
        if self._rows == self.chunk:
            self._flush()
        if self._raw is not None:
            row = self._raw_base + self._rows * self._raw_stride
            for offset, bus, nbytes in self._segments:
                _memmove(row + offset, bus, nbytes)
        else:
            self._fill(self._buf[self._rows])
        self._steps[self._rows] = n
        self._rows += 1
        self._last_recorded = n

    def _flush(self) -> None:
        if self._rows == 0:  # (also before on_start)
            return
        if self._raw is not None:
            self._buf[:self._rows] = self._raw[:self._rows, self._columns]
        steps, values = self._steps[:self._rows], self._buf[:self._rows]
        if self._fh is not None:
            write_rows(self._fh, self._fmt, self._t0 + steps * self._h, values)
            self._fh.flush()
        else:
            self._chunks.append((steps.copy(), values.copy()))
        self._rows = 0

    def results(self, meta: dict[str, Any], status: str, error: str | None = None,
                exception: BaseException | None = None) -> Results:
        """The :class:`Results` of this recorder (after ``on_finish``); when streaming, renames the CSV and its
        sidecar into place."""
        if self._rows:
            self.on_finish(None, status)
        if self.path is not None:
            res = Results(None, None, self.units, meta, status, error, exception, types=self.types,
                          csv_path=self.path, names=self.names)
            if self._fh is None:  # the run never started (no header written): nothing to commit
                self.abort()
                raise OutputError(f"no results for {self.path}: the run did not start")
            self._fh.commit(res.metadata())
            self._fh = None
            return res
        if self._chunks:
            steps = np.concatenate([c[0] for c in self._chunks])
            values = np.concatenate([c[1] for c in self._chunks])
        else:
            steps, values = np.zeros(0, np.int64), np.zeros((0, len(self.names)))
        time = self._t0 + steps * self._h
        data: dict[str, np.ndarray] = {name: values[:, i].astype(_NUMPY_TYPES.get(self.types[name], np.float64))
                for i, name in enumerate(self.names)}
        return Results(time, data, self.units, meta, status, error, exception, steps=steps, types=self.types)


# ---------------------------------------------------------------------------------------------- progress bar
class ProgressBar:
    """A tqdm progress bar over the steps of a run.

    Parameters
    ----------
    enabled : True = always (``--progress``), False = never, None = on a terminal, for any run still going after
        ``after`` seconds of wall time (the bar then appears at the step reached, with the true total).
    after : the "long run" threshold for ``enabled=None`` [s of wall time].
    min_steps : deprecated alias kept for callers of the step-count threshold (ignored).
    """

    def __init__(self, enabled: bool | None = None, after: float = 2.0, file=None,
                 min_steps: int | None = None) -> None:
        self.enabled = enabled
        self.after = float(after)
        self.file = file
        self._bar = None
        self._done = 0
        self._every = 1
        self._watch = False
        self._t_start = 0.0
        self._total = 0
        self._desc = ""

    def on_start(self, master: Any) -> None:
        self._total = master.n_end - master.n
        self._desc = f"{master.system.name} ({master.algorithm})"
        self._done = master.n
        self._every = 1 << 62  # disabled unless set below
        stream = self.file or sys.stderr
        if self.enabled is True:
            self._open(master.n)
        elif self.enabled is None:
            try:
                tty = stream.isatty()
            except (AttributeError, ValueError):
                tty = False
            self._watch = tty
            self._t_start = _time.perf_counter()
            self._every = 256  # check the clock every 256 steps (~0.1 us per step)

    def _open(self, n: int) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=self._total, initial=n, unit="step", file=self.file or sys.stderr, mininterval=0.5,
                         dynamic_ncols=True, desc=self._desc)
        self._every = max(1, self._total // 500)  # a bar update costs microseconds: update in ~500 increments
        self._done = n
        self._watch = False

    def next_step(self, n: int) -> int:
        return max(n + 1, self._done + self._every)

    def on_step(self, n: int, t: float, master: Any) -> None:
        if n - self._done < self._every:
            return
        if self._bar is not None:
            self._bar.update(n - self._done)
            self._done = n
        elif self._watch:
            self._done = n
            if _time.perf_counter() - self._t_start >= self.after:
                self._open(n)

    def on_finish(self, master: Any, status: str) -> None:
        if self._bar is not None:
            self._bar.update(master.n - self._done)
            if status != "completed":
                self._bar.set_postfix_str(status)
            self._bar.close()
            self._bar = None


# ---------------------------------------------------------------------------------------------- user hook
class StepHook:
    """Call user code during a run.

    Parameters
    ----------
    on_step : ``f(n, t, master)``, called after every ``every``-th step; returning ``False`` stops the run cleanly
        (status ``"stopped"``, results kept).
    every : call period in steps.
    on_start : optional ``f(master)`` after initialization.
    on_finish : optional ``f(master, status)`` at the end.
    """

    def __init__(self, on_step: Callable[[int, float, Any], bool | None] | None = None, every: int = 1,
                 on_start: Callable[[Any], None] | None = None,
                 on_finish: Callable[[Any, str], None] | None = None) -> None:
        if int(every) != every or every < 1:
            raise ValueError(f"StepHook.every must be an integer >= 1 (got {every!r})")
        self._on_step = on_step
        self.every = int(every)
        self._on_start = on_start
        self._on_finish = on_finish

    def on_start(self, master: Any) -> None:
        if self._on_start is not None:
            self._on_start(master)

    def next_step(self, n: int) -> int:
        return (n // self.every + 1) * self.every if self._on_step is not None else 1 << 62

    def on_step(self, n: int, t: float, master: Any) -> None:
        if self._on_step is not None and n % self.every == 0 and self._on_step(n, t, master) is False:
            master.request_stop(f"stopped by step hook {getattr(self._on_step, '__name__', 'callable')} at t={t!r} s")

    def on_finish(self, master: Any, status: str) -> None:
        if self._on_finish is not None:
            self._on_finish(master, status)
