"""The master's two fixed-step loops over its buses (fmi-notes §7, §8) and the step grid.

*Gauss-Seidel*: for each component in the computed order, transfer the connections that end at it from the current
outputs (components earlier in the order have already stepped, so the value is at t_{n+1}; later ones at t_n), set
its inputs, ``fmi2DoStep(t_n, h)``, get its outputs. *Jacobi*: transfer all connections from the outputs at t_n, set
all inputs, step all components, get all outputs: one step of delay per coupling. Time is the integer step counter
``master.n`` (``t_n = t0 + n*h``, never accumulated); after each step every observer's ``on_step(n, t, master)`` runs
and a stop request (``master.stop_requested``) ends the loop at that step boundary. (With the C step library,
Gauss-Seidel may run the steps between two observer calls as one batch in C, :class:`.native_step.Batch`: only when
every observer declares with ``next_step`` that ``on_step`` does nothing in between, and with the every-step
recorders' rows written from C, so observers and results are the same.)

Both loops resolve everything once -- FMPy's raw function pointers, the value-reference blocks into the buses, the
transfers -- into tuples of locals, and then per step only index, call and compare: no attribute look-up on an FMU
object, no allocation. They are near-copies of each other **on purpose**: a shared per-step helper or an algorithm
flag tested inside the loop would cost a Python call or a branch per component and step. Change one, change the
other.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping
from typing import Any, NoReturn, Protocol

from .buses import Slot
from .fmi import DISCARD, CosimError, status_name


class Stepped(Protocol):
    """What the loops read and advance on the master."""

    n: int
    start_time: float
    step_size: float
    stop_requested: str | None


def steps_to(start_time: float, step_size: float, stop_time: float) -> int:
    """The step n at which a run to ``stop_time`` ends: the first with t0 + n*h >= stop_time, where a stop time within
    1e-9 relative of the grid counts as on it."""
    span = (stop_time - start_time) / step_size
    n = round(span)
    if abs(span - n) > 1e-9 * max(1.0, abs(span)):
        n = math.ceil(span)
    return int(n)


def fail(slot: Slot, function: str, status: int, t: float, n: int) -> NoReturn:
    """Raise the :class:`CosimError` of a failing FMI call (with the FMU's own status after fmi2Discard)."""
    inst = slot.instance
    extra = ""
    if status == DISCARD:
        terminated, last = inst.terminated(), inst.last_successful_time()
        parts = []
        if terminated is not None:
            parts.append(f"terminated={terminated}")
        if last is not None:
            parts.append(f"lastSuccessfulTime={last!r} s")
        if parts:
            extra = "FMU status: " + ", ".join(parts)
    inst.check(status, function, t, n, extra)
    raise CosimError(f"{function} returned {status_name(status)}")  # not reached: check raises


def jacobi(master: Stepped, slots: list[Slot], buses: Mapping[str, ctypes.Array[Any]], observers: list[Any],
           n_end: int) -> None:
    """Jacobi: transfer every connection from the outputs at t_n, set all inputs, step all components, get all
    outputs; steps ``master.n`` .. ``n_end`` (fewer if a stop is requested)."""
    ob, ib = buses["out_real"], buses["in_real"]
    oi, ii = buses["out_int"], buses["in_int"]
    rid = [tr for s in slots for tr in s.transfers[0]]
    rlin = [tr for s in slots for tr in s.transfers[1]]
    iid = [tr for s in slots for tr in s.transfers[2]]
    comp = {s.name: s.instance.hot_component for s in slots}
    sets = [(s.instance.hot(f"fmi2Set{b.type}"), comp[s.name], b.vrs, ctypes.c_size_t(b.n), b.values, s,
             f"fmi2Set{b.type}") for s in slots for b in s.inputs]
    steps = [(s.instance.hot("fmi2DoStep"), comp[s.name], s) for s in slots]
    gets = [(s.instance.hot(f"fmi2Get{b.type}"), comp[s.name], b.vrs, ctypes.c_size_t(b.n), b.values, s,
             f"fmi2Get{b.type}") for s in slots for b in s.connected_outputs]
    on_step = [o.on_step for o in observers]
    t0, h = master.start_time, master.step_size
    for n in range(master.n, n_end):
        t = t0 + n * h
        for d, s in rid:
            ib[d] = ob[s]
        for d, s, g, b in rlin:
            ib[d] = g * ob[s] + b
        for d, s in iid:
            ii[d] = oi[s]
        for fn, c, vr, k, val, slot, name in sets:
            st = fn(c, vr, k, val)
            if st > 1:
                fail(slot, name, st, t, n)
        for fn, c, slot in steps:
            st = fn(c, t, h, 1)
            if st > 1:
                fail(slot, "fmi2DoStep", st, t, n)
        for fn, c, vr, k, val, slot, name in gets:
            st = fn(c, vr, k, val)
            if st > 1:
                fail(slot, name, st, t0 + (n + 1) * h, n + 1)
        master.n = n1 = n + 1
        t1 = t0 + n1 * h
        for cb in on_step:
            cb(n1, t1, master)
        if master.stop_requested is not None:
            return


def gauss_seidel(master: Stepped, slots: list[Slot], buses: Mapping[str, ctypes.Array[Any]], observers: list[Any],
                 n_end: int) -> None:
    """Gauss-Seidel: for each component in order, transfer the connections that end at it from the current outputs,
    set its inputs, step it, get its outputs; steps ``master.n`` .. ``n_end`` (fewer if a stop is requested)."""
    from .native_step import gauss_seidel_step

    native = gauss_seidel_step(slots, buses)
    if native is not None:  # the same per-step body in one C call (native_step.c): same calls, same bits
        _gauss_seidel_native(master, native, observers, n_end)
        return
    ob, ib = buses["out_real"], buses["in_real"]
    oi, ii = buses["out_int"], buses["in_int"]
    plan = []
    for one in slots:
        inst = one.instance
        sets = [(inst.hot(f"fmi2Set{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Set{b.type}")
                for b in one.inputs]
        gets = [(inst.hot(f"fmi2Get{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Get{b.type}")
                for b in one.connected_outputs]
        plan.append((one.transfers[0], one.transfers[1], one.transfers[2], inst.hot_component, sets,
                     inst.hot("fmi2DoStep"), gets, one))
    on_step = [o.on_step for o in observers]
    t0, h = master.start_time, master.step_size
    for n in range(master.n, n_end):
        t = t0 + n * h
        for rid, rlin, iid, c, sets, do_step, gets, slot in plan:
            for d, s in rid:
                ib[d] = ob[s]
            for d, s, g, b in rlin:
                ib[d] = g * ob[s] + b
            for d, s in iid:
                ii[d] = oi[s]
            for fn, vr, k, val, name in sets:
                st = fn(c, vr, k, val)
                if st > 1:
                    fail(slot, name, st, t, n)
            st = do_step(c, t, h, 1)
            if st > 1:
                fail(slot, "fmi2DoStep", st, t, n)
            for fn, vr, k, val, name in gets:
                st = fn(c, vr, k, val)
                if st > 1:
                    fail(slot, name, st, t0 + (n + 1) * h, n + 1)
        master.n = n1 = n + 1
        t1 = t0 + n1 * h
        for cb in on_step:
            cb(n1, t1, master)
        if master.stop_requested is not None:
            return


def _gauss_seidel_native(master: Stepped, native: Any, observers: list[Any], n_end: int) -> None:
    """gauss_seidel's loop with the per-step body in C (cosim/native_step.py); batches of steps in one C call when
    the observers allow it (native_step.Batch)."""
    step, ctx, ref = native.fn, native.ctx, native.ctx_ref
    on_step = [o.on_step for o in observers]
    t0, h = master.start_time, master.step_size
    ctx.h, ctx.t0 = h, t0
    batch = native.batch(observers)
    if batch is not None:
        n = master.n
        while n < n_end:
            nb = batch.end(n, n_end)
            st = batch(n, nb)
            if st:
                master.n = n = ctx.n
                slot, name, after = native.failure()
                if after:
                    fail(slot, name, st, t0 + (n + 1) * h, n + 1)
                fail(slot, name, st, t0 + n * h, n)
            master.n = n = nb
            t1 = t0 + n * h
            for cb in on_step:
                cb(n, t1, master)
            if master.stop_requested is not None:
                return
        return
    for n in range(master.n, n_end):
        t = t0 + n * h
        ctx.t = t
        st = step(ref)
        if st:
            slot, name, after = native.failure()
            if after:
                fail(slot, name, st, t0 + (n + 1) * h, n + 1)
            fail(slot, name, st, t, n)
        master.n = n1 = n + 1
        t1 = t0 + n1 * h
        for cb in on_step:
            cb(n1, t1, master)
        if master.stop_requested is not None:
            return
