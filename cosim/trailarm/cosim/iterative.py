"""``--algorithm iterative``: fixed-point iteration of the coupled inputs per communication step, with rollback.

Per communication step [t_n, t_n+1] (docs/master-algorithms.md):

1. every FMU's state is saved (``fmi2GetFMUstate``, into one state object per instance that is reused; an FMU that
   allocates a new one anyway -- pythonfmu 0.7 -- gets the previous one freed);
2. a guess of the coupled Real inputs at t_n+1 is made: the linear extrapolation ``2 u_n - u_n-1`` (``u_0`` at the
   first step);
3. iteration k: (after the first: every FMU rolled back with ``fmi2SetFMUstate``) the inputs are set -- on an FMU that
   declares ``canInterpolateInputs``, as the value at t_n plus the slope ``(u^k - u_n) / h``
   (``fmi2SetRealInputDerivatives``, order 1), so the FMU sees the linear interpolant between the converged start
   value and the guess; on any other, held at the guess ``u^k`` -- every FMU is stepped (``fmi2DoStep`` with
   ``noSetFMUStatePriorToCurrentPoint = false``), the connected outputs are read and transferred: ``G(u^k)``;
4. convergence: the WRMS norm of the residual ``r = G(u^k) - u^k`` with weights ``1 / (atol + rtol |G(u^k)|)`` is at
   most 1: the step is accepted with ``u_n+1 = G(u^k)``; otherwise ``u^k+1 = u^k + w_k r`` with ``w_k = 1`` (plain
   fixed point) or Aitken's dynamic relaxation (Irons-Tuck, vector form of Kuettler & Wall 2008:
   ``w_k = -w_k-1 (r_k-1 . (r_k - r_k-1)) / |r_k - r_k-1|^2``, ``w_0 = 1`` each step);
5. no convergence within ``max_iterations``: the run stops with a :class:`~cosim.fmi.CosimError` that gives the time,
   the residual and what to change.

Integer and Boolean connections are transferred once per step from the outputs at t_n (Jacobi) and set again at
every iteration (a rollback restores the inputs too). Since every iteration steps every FMU from the same state, the
converged result does not depend on the component order. An SSP with an algebraic loop runs: the loop is solved at
every communication point. With interpolated inputs the coupling is the trapezoidal-like linear interpolation of the
converged values (second order in h for smooth systems); with held inputs it is the implicit hold (first order).

Every FMU must declare ``canGetAndSetFMUstate``; otherwise :func:`check` raises an :class:`SspError` naming the
component, the FMU and the capability.
"""

from __future__ import annotations

import ctypes
import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .buses import Slot
from .fmi import CosimError
from .ssp import SspError
from .stepping import fail

Master = Any  # a trailarm.cosim.master.Master (not imported: master imports this module)

__all__ = ["IterativeOptions", "check", "loop", "can_interpolate_inputs", "RELAXATIONS"]

RELAXATIONS = ("none", "aitken")
SWEEPS = ("gauss-seidel", "jacobi")

_INTERP_CACHE: dict[str, bool] = {}


def can_interpolate_inputs(model: Any) -> bool:
    """``CoSimulation@canInterpolateInputs`` of an FMU (:class:`~cosim.fmi.ModelInfo`), read once per file."""
    key = str(model.path)
    if key not in _INTERP_CACHE:
        from fmpy import read_model_description

        md = read_model_description(key, validate=False)
        _INTERP_CACHE[key] = bool(md.coSimulation is not None and md.coSimulation.canInterpolateInputs)
    return _INTERP_CACHE[key]


@dataclass
class IterativeOptions:
    """Settings of the iterative algorithm (``Master(algorithm_options=...)``, CLI ``--rtol --atol
    --max-iterations --relaxation --no-interpolation``)."""

    rtol: float = 1e-8
    atol: float = 1e-10
    max_iterations: int = 50
    relaxation: str = "none"
    interpolate: bool = True
    sweep: str = "gauss-seidel"

    @classmethod
    def from_mapping(cls, options: dict[str, Any] | None) -> IterativeOptions:
        opts = dict(options or {})
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(opts) - known - {"component_steps", "extrapolate"})
        if unknown:
            raise SspError(f"unknown option(s) {', '.join(unknown)} of the iterative algorithm (known: "
                           f"{', '.join(sorted(known))})")
        self = cls(**{k: v for k, v in opts.items() if k in known and v is not None})
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise SspError(f"--{name} {value!r}: must be a finite number >= 0")
        if self.rtol == 0 and self.atol == 0:
            raise SspError("--rtol and --atol are both 0: the iteration could never converge; give --atol > 0")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise SspError(f"--max-iterations {self.max_iterations!r}: must be an integer >= 1")
        if self.sweep not in SWEEPS:
            raise SspError(f"sweep {self.sweep!r} of the iterative algorithm is not one of {', '.join(SWEEPS)}")
        if self.relaxation not in RELAXATIONS:
            raise SspError(f"--relaxation {self.relaxation!r} is not one of {', '.join(RELAXATIONS)}")
        return self


def check(master: Master) -> None:
    """Refuse, before any FMU is loaded, a system with an FMU that cannot roll back; parse the options."""
    master.iterative_options = IterativeOptions.from_mapping(getattr(master, "algorithm_options", None))
    for name, comp in master.components.items():
        if not comp.model.can_get_and_set_state:
            raise SspError(f"--algorithm iterative rolls every FMU back with fmi2GetFMUstate/fmi2SetFMUstate at "
                           f"each iteration, but component '{name}' (FMU {comp.model.model_name}, {comp.path.name}) "
                           f"declares canGetAndSetFMUstate=\"false\"; use --algorithm gauss-seidel or jacobi, or "
                           f"an FMU that can save and restore its state")


def loop(master: Master, slots: list[Slot], buses: Mapping[str, ctypes.Array[Any]], observers: list[Any],
         n_end: int) -> None:
    """Step ``master`` from its step n to ``n_end`` with the iterative algorithm (see the module docstring); the
    arguments are those of the built-in loops (:mod:`.stepping`): the slots in order, the value buses, observers.

    The coupled vectors are short (a few to a few hundred values): the loop works on the ctypes buses and plain
    Python floats, which costs less per iteration than numpy calls on tiny arrays.
    """
    opts: IterativeOptions = master.iterative_options
    ob, ib = buses["out_real"], buses["in_real"]
    oi, ii = buses["out_int"], buses["in_int"]
    n_in = sum(b.n for s in slots for b in s.inputs if b.type == "Real")
    all_id: list[tuple[int, int]] = []
    all_lin: list[tuple[int, int, float, float]] = []
    iid: list[tuple[int, int]] = []
    for s in slots:
        rid, rlin, ints = s.transfers
        all_id += rid
        all_lin += rlin
        iid += ints

    plan = []
    stepped_outputs: set[int] = set()
    interpolated = []
    for s in slots:
        inst = s.instance
        comp = inst.hot_component
        interp = opts.interpolate and can_interpolate_inputs(inst.model)
        sets, ders, held = [], [], []
        for b in s.inputs:
            sets.append((inst.hot(f"fmi2Set{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Set{b.type}"))
            if b.type != "Real":
                continue
            idx = list(range(_first(b, ib), _first(b, ib) + b.n))
            if interp:
                orders = (ctypes.c_int * b.n)(*([1] * b.n))
                values = (ctypes.c_double * b.n)()
                ders.append((inst.functions["fmi2SetRealInputDerivatives"], b.vrs, b.n, orders, values,
                             list(enumerate(idx))))
            else:
                held += idx
        if ders:
            interpolated.append(s.name)
        gets = [(inst.hot(f"fmi2Get{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Get{b.type}")
                for b in s.connected_outputs]
        fresh_id: list[tuple[int, int]] = []
        fresh_lin: list[tuple[int, int, float, float]] = []
        if opts.sweep == "gauss-seidel":  # inputs fed by components stepped before this one in this iteration
            fresh_id = [(d, so) for d, so in s.transfers[0] if so in stepped_outputs]
            fresh_lin = [r for r in s.transfers[1] if r[1] in stepped_outputs]
        plan.append((s, inst, comp, sets, ders, held, inst.hot("fmi2DoStep"), gets, ctypes.c_void_p(),
                     fresh_id, fresh_lin, inst.functions["fmi2GetFMUstate"], inst.functions["fmi2SetFMUstate"]))
        stepped_outputs.update(_real_output_indices(ob, s))

    stats = master.algorithm_stats = {
        "algorithm": "iterative", "rtol": opts.rtol, "atol": opts.atol, "max_iterations": opts.max_iterations,
        "relaxation": opts.relaxation, "sweep": opts.sweep, "interpolated_inputs": interpolated,
        "iterations": 0, "iterations_max": 0, "iterations_mean": None, "steps": 0, "do_steps": 0,
        "rollbacks": 0, "state_saves": 0, "state_time": 0.0, "residual_max": 0.0,
    }
    on_step = [o.on_step for o in observers]
    t0, h = master.start_time, master.step_size
    rtol, atol, aitken, max_it = opts.rtol, opts.atol, opts.relaxation == "aitken", opts.max_iterations
    rng = range(n_in)
    u_now = [ib[d] for d in rng]
    u_prev = list(u_now)
    guess = list(u_now)
    target = [0.0] * n_in
    r = [0.0] * n_in
    r_old = [0.0] * n_in
    perf = _time.perf_counter
    sqrt = math.sqrt
    iterations = rollbacks = saves = do_steps = it_max = 0
    state_time = 0.0
    resid_max = 0.0
    first_step = master.n
    wrms = 0.0
    n_plan = len(plan)
    try:
        for n in range(master.n, n_end):
            t = t0 + n * h
            for d, so in iid:
                ii[d] = oi[so]
            ts = perf()
            for slot, inst, _c, _s, _d, _h, _st, _g, state, _fi, _fl, get_state, _ss in plan:
                old = state.value
                st = get_state(inst.component, ctypes.byref(state))
                if st > 1:
                    fail(slot, "fmi2GetFMUstate", st, t, n)
                if old and state.value != old:  # the FMU ignored the state to overwrite (pythonfmu 0.7): free it
                    inst.functions["fmi2FreeFMUstate"](inst.component, ctypes.byref(ctypes.c_void_p(old)))
            state_time += perf() - ts
            saves += n_plan
            if n > first_step:
                for d in rng:
                    guess[d] = 2.0 * u_now[d] - u_prev[d]
            else:
                guess[:] = u_now
            omega = 1.0
            have_old = False
            for k in range(1, max_it + 1):
                if k > 1:
                    ts = perf()
                    for slot, inst, _c, _s, _d, _h, _st, _g, state, _fi, _fl, _gs, set_state in plan:
                        st = set_state(inst.component, state)
                        if st > 1:
                            fail(slot, "fmi2SetFMUstate", st, t, n)
                    state_time += perf() - ts
                    rollbacks += 1
                for slot, inst, comp, sets, ders, held, do_step, gets, _sv, fresh_id, fresh_lin, _g, _t in plan:
                    for d, so in fresh_id:
                        guess[d] = ob[so]
                    for d, so, gain, bias in fresh_lin:
                        guess[d] = gain * ob[so] + bias
                    for d in held:
                        ib[d] = guess[d]
                    for _f, _v, _n, _o, values, pos in ders:
                        for j, d in pos:
                            ib[d] = u_now[d]
                            values[j] = (guess[d] - u_now[d]) / h
                    for fn, vr, nv, val, name in sets:
                        st = fn(comp, vr, nv, val)
                        if st > 1:
                            fail(slot, name, st, t, n)
                    for dfn, dvr, dn, orders, values, _p in ders:
                        st = dfn(inst.component, dvr, dn, orders, values)
                        if st > 1:
                            fail(slot, "fmi2SetRealInputDerivatives", st, t, n)
                    st = do_step(comp, t, h, 0)
                    if st > 1:
                        fail(slot, "fmi2DoStep", st, t, n)
                    for fn, vr, nv, val, name in gets:
                        st = fn(comp, vr, nv, val)
                        if st > 1:
                            fail(slot, name, st, t0 + (n + 1) * h, n + 1)
                do_steps += n_plan
                for d, so in all_id:
                    target[d] = ob[so]
                for d, so, gain, bias in all_lin:
                    target[d] = gain * ob[so] + bias
                acc = 0.0
                for d in rng:
                    rd = target[d] - guess[d]
                    r[d] = rd
                    w = rd / (atol + rtol * abs(target[d]))
                    acc += w * w
                wrms = sqrt(acc / n_in) if n_in else 0.0
                if wrms <= 1.0:
                    resid = sqrt(sum(x * x for x in r) / n_in) if n_in else 0.0
                    if resid > resid_max:
                        resid_max = resid
                    break
                if not math.isfinite(wrms):
                    raise CosimError(f"iterative step at t={t!r} s: the coupled inputs became non-finite at "
                                     f"iteration {k}; the fixed-point iteration diverges (try --relaxation aitken or "
                                     f"a smaller step)", time=t, step=n)
                if aitken and have_old:
                    num = den = 0.0
                    for d in rng:
                        dr = r[d] - r_old[d]
                        num += r_old[d] * dr
                        den += dr * dr
                    if den > 0.0:
                        omega = -omega * num / den
                r_old[:] = r
                have_old = True
                for d in rng:
                    guess[d] += omega * r[d]
            else:
                raise CosimError(f"iterative step at t={t!r} s did not converge in {max_it} iterations "
                                 f"(WRMS residual {wrms:.3g} with rtol={rtol:g}, atol={atol:g}); raise "
                                 f"--max-iterations, loosen --rtol/--atol, use --relaxation aitken, or a smaller "
                                 f"step", time=t, step=n)
            iterations += k
            if k > it_max:
                it_max = k
            u_prev[:] = u_now
            u_now[:] = target
            for d in rng:
                ib[d] = target[d]
            master.n = n1 = n + 1
            t1 = t0 + n1 * h
            for cb in on_step:
                cb(n1, t1, master)
            if master.stop_requested is not None:
                return
    finally:
        steps = master.n - first_step
        stats.update(iterations=iterations, iterations_max=it_max, steps=steps,
                     iterations_mean=(iterations / steps) if steps else None, do_steps=do_steps,
                     rollbacks=rollbacks, state_saves=saves, state_time=state_time, residual_max=resid_max)
        for _slot, inst, _c, _s, _d, _h, _st, _g, state, *_rest in plan:
            if state.value and inst.state not in ("fatal", "freed", "error"):
                inst.functions["fmi2FreeFMUstate"](inst.component, ctypes.byref(state))


def _first(block: Any, bus: ctypes.Array[Any]) -> int:
    """Index of a value block's first element in the bus it is a view of."""
    return (ctypes.addressof(block.values) - ctypes.addressof(bus)) // ctypes.sizeof(ctypes.c_double)


def _real_output_indices(ob: ctypes.Array[Any], slot: Slot) -> set[int]:
    return {i for b in slot.connected_outputs if b.type == "Real"
            for i in range(_first(b, ob), _first(b, ob) + b.n)}
