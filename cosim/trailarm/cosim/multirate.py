"""Multirate Jacobi / Gauss-Seidel and Jacobi with linear input extrapolation (issue 20).

**Component steps.** Each component may take its own communication step H_c = m_c h, an integer multiple m_c >= 1
of the master's base step h: from ``Master(algorithm_options={"component_steps": {"plant": 0.005}})`` (CLI
``--component-step plant=0.005``, repeatable), else from the SSD: the project annotation element
(``org.trailarm.master``) may carry ``componentSteps="plant=0.005 controller=0.001"``. A component steps at the base
steps n with n % m_c == 0 (n counted from the start), by ``min(m_c, n_end - n) h``; the inputs it gets are those
transferred at its step start (held over its step), and its outputs are read at the end of its macro step: until
then the other components see its outputs at the macro step's start (held), never values from their future.
The order rules are those of the built-in loops: under Gauss-Seidel, in the computed order, each due component's
inputs are transferred from the current outputs; under Jacobi, from the outputs at t_n. With every m_c = 1 the loop
makes the same FMI calls with the same values as the built-in loops (bit for bit, tested).

**Extrapolation** (``extrapolate=True``, CLI ``--extrapolate``; Jacobi only): a component whose FMU declares
``canInterpolateInputs`` gets, with its Real inputs at its step start, their first derivative
``(u(t_n) - u(t_prev)) / (t_n - t_prev)`` from the previous values it received (``fmi2SetRealInputDerivatives``,
order 1; zero at the first step): the inputs are extrapolated linearly over the step instead of held, which makes
the Jacobi coupling error second order in h for smooth systems. Other FMUs keep held inputs.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .buses import Slot
from .ssp import MASTER_ANNOTATION, SspError
from .stepping import fail

Master = Any  # a trailarm.cosim.master.Master (not imported: master imports this module)

__all__ = ["check", "loop", "component_steps_from_ssd", "parse_component_steps"]


def parse_component_steps(items: list[str] | None) -> dict[str, float]:
    """``["plant=0.005", ...]`` (command line) -> ``{"plant": 0.005}``."""
    out: dict[str, float] = {}
    for item in items or []:
        if "=" not in item:
            raise SspError(f"--component-step {item!r}: expected COMPONENT=STEP in seconds, e.g. plant=0.005")
        name, value = (x.strip() for x in item.split("=", 1))
        try:
            out[name] = float(value)
        except ValueError:
            raise SspError(f"--component-step {item!r}: {value!r} is not a step in seconds") from None
    return out


def component_steps_from_ssd(system: Any) -> dict[str, float]:
    """The ``componentSteps`` attribute of the project master annotation of the system's SSD (empty if none)."""
    from lxml import etree

    root = system.package_root if system.source is not None else None
    ssd = None
    if system.source is not None and str(system.source).endswith(".ssd"):
        ssd = system.source
    elif root is not None and (root / "SystemStructure.ssd").is_file():
        ssd = root / "SystemStructure.ssd"
    if ssd is None:
        return {}
    try:
        tree = etree.parse(str(ssd))
    except (OSError, etree.XMLSyntaxError):
        return {}
    for ann in tree.iter():
        if isinstance(ann.tag, str) and ann.tag.endswith("Annotation") and ann.get("type") == MASTER_ANNOTATION:
            for child in ann:
                if isinstance(child.tag, str) and child.get("componentSteps"):
                    text = child.get("componentSteps")
                    return parse_component_steps(text.replace(",", " ").split())
    return {}


def check(master: Master) -> bool:
    """Validate the multirate/extrapolation options; True when the multirate loop must run."""
    options = master.algorithm_options
    steps = dict(component_steps_from_ssd(master.system))
    steps.update(options.get("component_steps") or {})
    extrapolate = bool(options.get("extrapolate"))
    if not steps and not extrapolate:
        return False
    if extrapolate and master.algorithm != "jacobi":
        raise SspError("--extrapolate extrapolates the inputs from the outputs at t_n, which is the Jacobi scheme; "
                       "use it with --algorithm jacobi")
    h = master.step_size
    mult = {}
    for name, step in steps.items():
        if name not in master.components:
            raise SspError(f"--component-step {name}={step!r}: no component {name!r} (components: "
                           f"{', '.join(master.components)})")
        ratio = step / h if math.isfinite(step) and step > 0 else float("nan")
        m = round(ratio) if math.isfinite(ratio) else 0
        if m < 1 or abs(ratio - m) > 1e-9 * max(1.0, ratio):
            raise SspError(f"--component-step {name}={step!r} s: a component step must be a positive integer "
                           f"multiple of the base step {h!r} s")
        mult[name] = int(m)
    master.component_multipliers = {name: mult.get(name, 1) for name in master.components}
    master.extrapolate = extrapolate
    return True


def loop(master: Master, slots: list[Slot], buses: Mapping[str, ctypes.Array[Any]], observers: list[Any],
         n_end: int) -> None:
    """Step ``master`` to ``n_end`` with per-component steps (see the module docstring); the arguments are those of
    the built-in loops (:mod:`.stepping`)."""
    from .iterative import can_interpolate_inputs

    ob, ib = buses["out_real"], buses["in_real"]
    oi, ii = buses["out_int"], buses["in_int"]
    jacobi = master.algorithm == "jacobi"
    plan = []
    for s in slots:
        name = s.name
        inst = s.instance
        sets = [(inst.hot(f"fmi2Set{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Set{b.type}")
                for b in s.inputs]
        gets = [(inst.hot(f"fmi2Get{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Get{b.type}")
                for b in s.connected_outputs]
        ders = []
        if master.extrapolate and can_interpolate_inputs(inst.model):
            for b in s.inputs:
                if b.type != "Real" or not b.n:
                    continue
                orders = (ctypes.c_int * b.n)(*([1] * b.n))
                values = (ctypes.c_double * b.n)()
                ders.append((inst.functions["fmi2SetRealInputDerivatives"], b.vrs, b.n, orders, values,
                             np.ctypeslib.as_array(values), np.ctypeslib.as_array(b.values)[:b.n], [None, None]))
        plan.append((s.transfers[0], s.transfers[1], s.transfers[2], inst.hot_component, sets,
                     inst.hot("fmi2DoStep"), gets, s, master.component_multipliers[name], ders, inst))
    master.algorithm_stats = stats = {
        "algorithm": f"multirate {master.algorithm}", "component_steps": {
            name: m * master.step_size for name, m in master.component_multipliers.items()},
        "extrapolated_inputs": sorted(p[7].name for p in plan if p[9]), "do_steps": 0}
    on_step = [o.on_step for o in observers]
    t0, h = master.start_time, master.step_size
    do_steps = 0

    def transfer(rid, rlin, iid):
        for d, so in rid:
            ib[d] = ob[so]
        for d, so, g, b in rlin:
            ib[d] = g * ob[so] + b
        for d, so in iid:
            ii[d] = oi[so]

    def set_inputs(c, sets, ders, inst, slot, t, n):
        for fn, vr, k, val, name in sets:
            st = fn(c, vr, k, val)
            if st > 1:
                fail(slot, name, st, t, n)
        for fn, vr, k, orders, values, view, inputs, last in ders:
            if last[0] is not None and t > last[1]:
                view[:] = (inputs - last[0]) / (t - last[1])
            else:
                view[:] = 0.0
            last[0], last[1] = inputs.copy(), t
            st = fn(inst.component, vr, k, orders, values)
            if st > 1:
                fail(slot, "fmi2SetRealInputDerivatives", st, t, n)

    try:
        for n in range(master.n, n_end):
            t = t0 + n * h
            if jacobi:
                due = [p for p in plan if n % p[8] == 0]
                for rid, rlin, iid, *_ in due:
                    transfer(rid, rlin, iid)
                for _r, _l, _i, c, sets, _d, _g, slot, _m, ders, inst in due:
                    set_inputs(c, sets, ders, inst, slot, t, n)
                for _r, _l, _i, c, _s, do_step, _g, slot, m, _ders, _in in due:
                    st = do_step(c, t, min(m, n_end - n) * h if m > 1 else h, 1)
                    if st > 1:
                        fail(slot, "fmi2DoStep", st, t, n)
                for _r, _l, _i, c, _s, _d, gets, slot, m, _e, _in in plan:
                    if (n + 1) % m and n + 1 != n_end:  # mid macro step: its outputs stay those at its start
                        continue
                    n1 = n + 1
                    for fn, vr, k, val, name in gets:
                        st = fn(c, vr, k, val)
                        if st > 1:
                            fail(slot, name, st, t0 + n1 * h, n1)
                do_steps += len(due)
            else:
                for rid, rlin, iid, c, sets, do_step, gets, slot, m, ders, inst in plan:
                    if n % m == 0:
                        transfer(rid, rlin, iid)
                        set_inputs(c, sets, ders, inst, slot, t, n)
                        st = do_step(c, t, min(m, n_end - n) * h if m > 1 else h, 1)
                        if st > 1:
                            fail(slot, "fmi2DoStep", st, t, n)
                        do_steps += 1
                    if (n + 1) % m and n + 1 != n_end:  # mid macro step: its outputs stay those at its start
                        continue
                    n1 = n + 1
                    for fn, vr, k, val, name in gets:
                        st = fn(c, vr, k, val)
                        if st > 1:
                            fail(slot, name, st, t0 + n1 * h, n1)
            master.n = n1 = n + 1
            t1 = t0 + n1 * h
            for cb in on_step:
                cb(n1, t1, master)
            if master.stop_requested is not None:
                return
    finally:
        stats["do_steps"] = do_steps
