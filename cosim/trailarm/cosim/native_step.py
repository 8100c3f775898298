"""Optional C step for the Gauss-Seidel loop (native_step.c): with all-native FMUs the Python loop's own cost (three
ctypes crossings per component and step, the transfers) dominates; this does the whole per-step body of
:func:`trailarm.cosim.stepping.gauss_seidel` -- transfers, fmi2Set*, fmi2DoStep, fmi2Get*, in the same order, with the
same values and the same status checks -- in one call. Observers and stop requests still run per step in Python.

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
                ("fail", ctypes.c_int * 2)]


#: one pointer argument, GIL held (as fmi.Instance.hot: a pythonfmu FMU re-enters the interpreter at once)
_PROTO = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p)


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
                _LIB = (lib, _PROTO(address)) if address else False
            except (OSError, AttributeError):
                _LIB = False
    return _LIB[1] if _LIB else None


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


def gauss_seidel_step(slots: list[Any], buses: Any) -> GaussSeidelStep | None:
    """The C step for ``slots`` if the library is available (and not switched off), else None."""
    fn = _function()
    if fn is None:
        return None
    return GaussSeidelStep(fn, slots, buses)


__all__ = ["GaussSeidelStep", "compile_library", "default_library", "gauss_seidel_step"]
