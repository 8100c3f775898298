"""Optional C step for the Gauss-Seidel loop (native_step.c): with all-native FMUs the Python loop's own cost (three
ctypes crossings per component and step, the transfers) dominates; this does the whole per-step body of
:func:`trailarm.cosim.stepping.gauss_seidel` -- transfers, fmi2Set*, fmi2DoStep, fmi2Get*, in the same order, with the
same values and the same status checks -- in one call. Observers and stop requests still run per step in Python,
unless every observer says when it next needs a call (``next_step``) and every recorder records through the buses
(:meth:`~trailarm.cosim.recorder.Recorder.raw_plan`): then :class:`Batch` runs the steps up to the next such call in
one C call (``tl_gauss_seidel_run``), writing the recorders' rows from C, and the observers run in Python at the
batch's last step -- same steps, same rows, same observer calls where they do something (issue 19).

The library is compiled by ``trailarm build`` (:func:`compile_library`) into ``build/lib``; the master uses it when
it is found (``$TRAILARM_STEP_LIB``, else ``build/lib`` of the source tree this package lives in) and
``$TRAILARM_PYTHON_LOOP`` is not ``1``, and falls back to the Python loop otherwise. Nothing is compiled at run time.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path
from typing import Any

SOURCE = Path(__file__).resolve().parent / "native_step.c"
LIB_NAME = "trailarm_step.dll" if sys.platform == "win32" else "libtrailarm_step.so"
ENV_LIB = "TRAILARM_STEP_LIB"
ENV_OFF = "TRAILARM_PYTHON_LOOP"


class _Pair(ctypes.Structure):
    _fields_ = [("d", ctypes.c_int), ("s", ctypes.c_int)]


class _Lin(ctypes.Structure):
    _fields_ = [("d", ctypes.c_int), ("s", ctypes.c_int), ("g", ctypes.c_double), ("b", ctypes.c_double)]


class _Call(ctypes.Structure):
    _fields_ = [("fn", ctypes.c_void_p), ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p)]


class _SlotPlan(ctypes.Structure):
    _fields_ = [("c", ctypes.c_void_p), ("n_rid", ctypes.c_int), ("n_rlin", ctypes.c_int), ("n_iid", ctypes.c_int),
                ("n_sets", ctypes.c_int), ("n_gets", ctypes.c_int), ("rid", ctypes.POINTER(_Pair)),
                ("rlin", ctypes.POINTER(_Lin)), ("iid", ctypes.POINTER(_Pair)), ("sets", ctypes.POINTER(_Call)),
                ("step", ctypes.c_void_p), ("gets", ctypes.POINTER(_Call))]


class _Ctx(ctypes.Structure):
    _fields_ = [("plan", ctypes.c_void_p), ("n_slots", ctypes.c_int), ("ob", ctypes.c_void_p), ("ib", ctypes.c_void_p),
                ("oi", ctypes.c_void_p), ("ii", ctypes.c_void_p), ("t", ctypes.c_double), ("h", ctypes.c_double),
                ("fail", ctypes.c_int * 2), ("n", ctypes.c_longlong), ("t0", ctypes.c_double)]


class _Seg(ctypes.Structure):
    _fields_ = [("offset", ctypes.c_size_t), ("src", ctypes.c_void_p), ("nbytes", ctypes.c_size_t)]


class _Rec(ctypes.Structure):
    _fields_ = [("rows", ctypes.c_void_p), ("stride", ctypes.c_size_t), ("steps", ctypes.c_void_p),
                ("segs", ctypes.POINTER(_Seg)), ("n_segs", ctypes.c_int), ("decimation", ctypes.c_longlong),
                ("row", ctypes.c_longlong)]


#: one pointer argument, GIL held (as fmi.Instance.hot: a pythonfmu FMU re-enters the interpreter at once)
_PROTO = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p)
_RUN_PROTO = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p, ctypes.c_int)
#: most steps in one C call: a signal's stop request is seen at the next batch boundary (a few ms)
MAX_BATCH = 4096


def default_library() -> Path:
    """``build/lib/<lib>`` of the source tree (editable install: cosim/trailarm/cosim -> repository root)."""
    return Path(__file__).resolve().parents[3] / "build" / "lib" / LIB_NAME


def compile_library(out_dir: Path, cc: str = "cc") -> Path:
    """Compile native_step.c into ``out_dir`` (raises ``RuntimeError`` with the compiler's log)."""
    import subprocess

    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / LIB_NAME
    cmd = [cc, "-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-shared", "-fPIC", str(SOURCE), "-o",
           str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {out.name} failed ({' '.join(cmd)}):\n{proc.stderr[-2000:]}")
    return out


_LIB: Any = None


def _function() -> Any:
    global _LIB
    if os.environ.get(ENV_OFF) == "1":
        return None
    if _LIB is None:
        path = Path(os.environ.get(ENV_LIB) or default_library())
        _LIB = False
        if path.is_file():
            try:
                lib = ctypes.PyDLL(str(path))
                address = ctypes.cast(lib.tl_gauss_seidel_step, ctypes.c_void_p).value
                try:  # (a library built before the batched loop has the single step only)
                    run = ctypes.cast(lib.tl_gauss_seidel_run, ctypes.c_void_p).value
                except AttributeError:
                    run = None
                _LIB = (lib, _PROTO(address), _RUN_PROTO(run) if run else None) if address else False
            except (OSError, AttributeError):
                _LIB = False
    return _LIB[1] if _LIB else None


def _run_function() -> Any:
    return _LIB[2] if _LIB else None


def _address(fn: Any) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value or 0


class GaussSeidelStep:
    """The per-step body of stepping.gauss_seidel for ``slots`` over ``buses`` as one C call (keeps its arrays)."""

    def __init__(self, fn: Any, slots: list[Any], buses: Any) -> None:
        self.fn = fn
        self.slots = slots
        self._keep: list[Any] = []
        plans = (_SlotPlan * max(1, len(slots)))()
        self.names: list[tuple[list[str], list[str]]] = []
        for k, one in enumerate(slots):
            inst = one.instance
            rid, rlin, iid = one.transfers
            p = plans[k]
            p.c = inst.component
            p.n_rid, p.n_rlin, p.n_iid = len(rid), len(rlin), len(iid)
            p.rid = self._array(_Pair, [(d, s) for d, s in rid])
            p.rlin = self._array(_Lin, [(d, s, g, b) for d, s, g, b in rlin])
            p.iid = self._array(_Pair, [(d, s) for d, s in iid])
            sets = [(_address(inst.hot(f"fmi2Set{b.type}")), ctypes.addressof(b.vrs), b.n,
                     ctypes.addressof(b.values)) for b in one.inputs]
            gets = [(_address(inst.hot(f"fmi2Get{b.type}")), ctypes.addressof(b.vrs), b.n,
                     ctypes.addressof(b.values)) for b in one.connected_outputs]
            self._keep += [inst.hot(f"fmi2Set{b.type}") for b in one.inputs]
            p.n_sets, p.n_gets = len(sets), len(gets)
            p.sets = self._array(_Call, sets)
            p.gets = self._array(_Call, gets)
            p.step = _address(inst.hot("fmi2DoStep"))
            self.names.append(([f"fmi2Set{b.type}" for b in one.inputs],
                               [f"fmi2Get{b.type}" for b in one.connected_outputs]))
        self.plans = plans
        ob, ib, oi, ii = (ctypes.addressof(buses[k]) for k in ("out_real", "in_real", "out_int", "in_int"))
        self.ctx = _Ctx(ctypes.addressof(plans), len(slots), ob, ib, oi, ii, 0.0, 0.0)
        self.ctx_ref = ctypes.c_void_p(ctypes.addressof(self.ctx))
        self.run = _run_function()

    def batch(self, observers: list[Any]) -> Batch | None:
        """The batched loop for ``observers`` if it applies (see the module text), else None."""
        if self.run is None:
            return None
        from .recorder import Recorder

        recorders, schedule = [], []
        for obs in observers:
            plan = obs.raw_plan() if isinstance(obs, Recorder) else None
            if plan is not None:
                recorders.append(obs)
                continue
            nxt = getattr(obs, "next_step", None)
            if nxt is None:  # an observer that wants every step: nothing to batch
                return None
            schedule.append(nxt)
        return Batch(self, recorders, schedule)

    def _array(self, typ: Any, rows: list[tuple]) -> Any:
        arr = (typ * max(1, len(rows)))(*[typ(*r) for r in rows])
        self._keep.append(arr)
        return ctypes.cast(arr, ctypes.POINTER(typ))

    def failure(self) -> tuple[Any, str, bool]:
        """(slot, FMI function name, after the step?) of the last failing call."""
        k, j = self.ctx.fail[0], self.ctx.fail[1]
        sets, gets = self.names[k]
        if j == -1:
            return self.slots[k], "fmi2DoStep", False
        if j >= 1000:
            return self.slots[k], gets[j - 1000], True
        return self.slots[k], sets[j], False


class Batch:
    """Runs of steps in one C call for a :class:`GaussSeidelStep` whose observers are raw-snapshot ``recorders`` and
    observers with a ``next_step`` (``schedule``)."""

    def __init__(self, step: GaussSeidelStep, recorders: list[Any], schedule: list[Any]) -> None:
        self.step = step
        self.recorders = recorders
        self.schedule = schedule
        self.recs = (_Rec * max(1, len(recorders)))()
        self._keep: list[Any] = []
        for i, obs in enumerate(recorders):
            rec = self.recs[i]
            rows, stride, segments, steps = obs.raw_plan()
            segs = (_Seg * max(1, len(segments)))(*[_Seg(off, src, nbytes) for off, src, nbytes in segments])
            self._keep.append(segs)
            rec.rows, rec.stride, rec.steps = rows, stride, steps
            rec.segs, rec.n_segs = ctypes.cast(segs, ctypes.POINTER(_Seg)), len(segments)
            rec.decimation = obs.decimation
        self.recs_ref = ctypes.c_void_p(ctypes.addressof(self.recs))

    def end(self, n: int, n_end: int) -> int:
        """The last step counter of the batch from ``n``: the next observer call, or where a recorder's chunk is
        full (its rows of the steps strictly inside the batch must fit), at most :data:`MAX_BATCH` steps."""
        nb = min(n_end, n + MAX_BATCH)
        for nxt in self.schedule:
            nb = min(nb, nxt(n))
        for obs in self.recorders:
            d = obs.decimation
            nb = min(nb, (n // d + 1) * d + obs.rows_free() * d)
        return max(nb, n + 1)

    def __call__(self, n: int, nb: int) -> int:
        """Steps n .. nb - 1 (C); the recorders' rows of the steps before nb. Returns the status (0 = all
        completed; else ``step.ctx.n`` is the failing step, ``step.failure()`` names the call)."""
        recs = self.recs
        for i, obs in enumerate(self.recorders):
            recs[i].row = obs.rows_filled()
        self.step.ctx.n = n
        st = self.step.run(self.step.ctx_ref, nb, self.recs_ref, len(self.recorders))
        for i, obs in enumerate(self.recorders):
            obs.add_rows(recs[i].row - obs.rows_filled())
        return int(st)


def gauss_seidel_step(slots: list[Any], buses: Any) -> GaussSeidelStep | None:
    """The C step for ``slots`` if the library is available (and not switched off), else None."""
    fn = _function()
    if fn is None:
        return None
    return GaussSeidelStep(fn, slots, buses)


__all__ = ["Batch", "GaussSeidelStep", "compile_library", "default_library", "gauss_seidel_step"]
