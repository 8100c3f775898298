"""Generic fixed-step co-simulation master for SSP systems of FMI 2.0 co-simulation FMUs (fmi-notes §2.2, §7, §8).

The master moves values and calls ``fmi2DoStep``; nothing else. Recording, progress display and user code are
observers (:mod:`.recorder`); the system structure comes from :mod:`.ssp`; FMI calls go through
:mod:`trailarm.cosim.fmi`.

**Time** is an integer step counter n: ``t_n = t0 + n*h``, never accumulated (fmi-notes §7.3).

**Initialization** (FMI 2.0 §4.2.4): instantiate every component (instance name = component name; one extraction
per FMU file, shared by its instances), ``fmi2SetupExperiment``, set parameter values (bindings, then overrides)
*before* ``fmi2EnterInitializationMode``, enter initialization mode, then propagate outputs to inputs through the
connection graph, sweeping the components in the computed order (below) and repeating until the inputs stop changing
(at most #components+1 sweeps without algebraic loops; ``max_init_iterations`` with one, failing with the loop named
if it does not converge), ``fmi2ExitInitializationMode``, and the same propagation once more (outputs may be
recomputed at exit).

**Order** (:mod:`.graph`): the base order (annotation or SSD element order), adjusted so that a component with a
feedthrough output runs before the components it feeds; algebraic loops are reported (``Master.algebraic_loops``)
and iterated during initialization.

**Stepping** (:mod:`.stepping`): *Gauss-Seidel* steps the components one after the other in the computed order, each
seeing the outputs its predecessors have just produced; *Jacobi* steps all from the outputs at t_n (one step of delay
per coupling). A transfer is ``end = gain*start + bias`` (``ssc:LinearTransformation`` including unit conversion).
Value references are resolved once, values live in preallocated contiguous ctypes buses (:mod:`.buses`), and the
loops call FMPy's raw function pointers. After a step the *connected* outputs are read, together (same FMI call)
with the unconnected outputs an every-step :class:`~trailarm.cosim.recorder.Recorder` samples; an observer reads any
other variable it samples when it samples it, with one batched get per component and type (:meth:`Master.sampler`).

**Interruption** (:mod:`.signals`): :meth:`Master.interrupt` stops the loop at the next step boundary; the results
so far are kept with status ``"interrupted"``.

**Warnings.** Every fmi2Warning message an FMU logs (e.g. a plant leaving its physical envelope) is collected into
``meta["warnings"]`` (and so the sidecar) as ``"component: message"``, together with the master's own (a stop time
off the step grid).

**Failures.** Every FMI status is checked. On fmi2Discard/fmi2Error/fmi2Fatal the run stops cleanly: the failing
component, function, time and its last log messages go into a :class:`CosimError`, stored in the returned
:class:`Results` (status ``"stopped"``), whose data keep everything recorded up to the last completed step; then
every instance is freed as far as FMI allows (nothing more after fmi2Fatal, on any instance of that FMU).
"""

from __future__ import annotations

import ctypes
import difflib
import functools
import math
import signal
import time as _time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.version import revision

from . import stepping
from .buses import Buses, Slot, bus_type
from .fmi import CosimError, FmuArchive, Instance, LogRecord, Variable, close_all
from .graph import algebraic_loops, connected_inputs, feedthrough_edges, gauss_seidel_order, loop_text
from .recorder import Recorder, Results
from .signals import Interrupted, StopOnSignals
from .ssp import (
    ALGORITHMS,
    SspError,
    System,
    as_parameter_value,
    check_order,
    coerce,
    load_system,
    settable,
    validate_system,
)
from .stepping import steps_to

__all__ = ["Master", "CosimError", "Results", "simulate", "gauss_seidel_order", "algebraic_loops",
           "feedthrough_edges", "StopOnSignals", "Interrupted", "MAX_STEPS"]

#: the most steps one run may take (a stop time of 1e12 s at 1 ms is refused up front, not run for millennia)
MAX_STEPS = 10**10


@functools.cache
def _revision() -> str:
    """The source revision for the sidecar, asked of git once per process (a sweep runs many masters)."""
    return revision()


class Master:
    """Fixed-step Jacobi / Gauss-Seidel master for a :class:`~cosim.ssp.System`.

    Parameters
    ----------
    system : a loaded system, or a path for :func:`~cosim.ssp.load_system`.
    algorithm : ``"gauss-seidel"`` | ``"jacobi"``; default: the system's annotation, else Gauss-Seidel.
    step_size : communication step h [s]; default: the system's annotation. Required one way or the other.
    params : ``"component.variable"`` -> value overrides, applied after every binding (highest precedence); a value
        may be a string (e.g. from a command line), parsed as the variable's type. Unknown names are an error.
    observers : :class:`~cosim.recorder.Observer` objects; if none is a :class:`~cosim.recorder.Recorder`, a default
        ``Recorder()`` (all outputs, every step) is added. The first Recorder produces the :class:`Results`.
    log : callable receiving master messages (reordering notes, algebraic loops, FMU warnings); default silent.
    max_init_iterations : initialization sweeps allowed for an algebraic loop to converge.
    init_tolerance : relative convergence tolerance of those sweeps.
    keep_temp : keep the FMUs' extraction folders after the run (for debugging; their paths are logged).
    archives : FMU extractions owned by the caller, FMU file path -> :class:`~cosim.fmi.FmuArchive`: the master
        uses (and adds to) them and never removes them, so that a process running many systems of the same FMUs
        extracts each FMU once (the caller calls ``FmuArchive.cleanup``). Default: the master's own extractions,
        removed when it closes.

    Use as a context manager, or call :meth:`close`; :meth:`run` closes the instances itself when it returns.
    """

    def __init__(self, system: System | str | Path, algorithm: str | None = None, step_size: float | None = None,
                 params: dict[str, object] | None = None, observers: Iterable[Any] | None = None,
                 log: Callable[[str], None] | None = None, max_init_iterations: int = 100,
                 init_tolerance: float = 1e-12, keep_temp: bool = False,
                 archives: dict[Path, FmuArchive] | None = None) -> None:
        self._own_system = not isinstance(system, System)
        if not isinstance(system, System):
            system = load_system(system)
        elif any(c.model is None for c in system.components.values()):
            validate_system(system)
        self.system = system
        #: the validated components (their FMU file and model description), in SSD element order
        self.components = system.bound()
        self.log = log or (lambda message: None)
        self.algorithm = algorithm or system.algorithm or "gauss-seidel"
        if self.algorithm not in ALGORITHMS:
            raise SspError(f"algorithm {self.algorithm!r} is not one of {', '.join(ALGORITHMS)}")
        h = step_size if step_size is not None else system.step_size
        if h is None:
            raise SspError(f"{system.source or system.name}: no step size: add the OSP annotation (ssc:Annotation "
                           f"type=\"com.opensimulationplatform\" / osp:FixedStepAlgorithm baseStepSize=\"0.001\") or "
                           f"the org.trailarm.master annotation stepSize, or pass step_size")
        try:
            h = float(h)
        except (TypeError, ValueError):
            raise SspError(f"step size {h!r} is not a number") from None
        if not (math.isfinite(h) and h > 0):
            raise SspError(f"step size {h!r} s is invalid: it must be a finite number > 0 s")
        self.step_size = h
        self.start_time = float(system.start_time)
        self.max_init_iterations = int(max_init_iterations)
        self.init_tolerance = float(init_tolerance)

        self.parameters: dict[str, dict[str, Any]] = {c: dict(v) for c, v in system.parameters.items()}
        self.parameter_origins = dict(system.parameter_origins)
        for qualified, value in (params or {}).items():
            self._override(qualified, value)

        self.base_order = check_order(system, system.order or list(system.components), "order")
        self.order, self.order_notes = gauss_seidel_order(system, self.base_order)
        self.algebraic_loops = algebraic_loops(system)

        self.observers = list(observers or [])
        recorders = [o for o in self.observers if isinstance(o, Recorder)]
        if not recorders:
            self.observers.insert(0, Recorder())
            recorders = [self.observers[0]]
        self.recorder: Recorder = recorders[0]

        self.n = 0
        self.n_end = 0
        self.status = "created"
        self.stop_reason: str | None = None
        self.error: CosimError | None = None
        self.stop_requested: str | None = None
        self._stop_status = "stopped"
        self.keep_temp = bool(keep_temp)
        self.warnings: list[str] = []
        self._archives: dict[Path, FmuArchive] = {}
        self._shared_archives = archives  # caller-owned extractions (see ``archives``), never cleaned up here
        self._slots: dict[str, Slot] = {}
        self._instances: list[Instance] = []
        self._bus = Buses()
        self._init_time = 0.0
        self._wall_time = 0.0
        self._cpu_time = 0.0
        self._init_sweeps: list[int] = []

    # ------------------------------------------------------------------------------------------ parameters
    def _override(self, qualified: str, value: Any) -> None:
        where = f"parameter override {qualified!r}"
        try:
            cname, var_name = self.system.component_of(qualified)
        except SspError as exc:
            raise SspError(f"{where}: {exc}") from None
        model = self.components[cname].model
        var = model.variables.get(var_name)
        if var is None:
            raise SspError(f"{where}: FMU {model.model_name} of component '{cname}' has no variable "
                           f"{var_name!r}{_hint(cname, var_name, model.variables)}")
        if not settable(var):
            raise SspError(f"{where}: '{qualified}' (causality {var.causality}) cannot be set before initialization")
        pv = as_parameter_value(var, value, where)
        self.parameters.setdefault(cname, {})[var_name] = coerce(var, pv, where)
        self.parameter_origins[qualified] = "override"

    # ------------------------------------------------------------------------------------------ context
    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def time(self) -> float:
        """Current communication point t0 + n*h [s]."""
        return self.start_time + self.n * self.step_size

    # ------------------------------------------------------------------------------------------ initialization
    def initialize(self, stop_time: float | None = None) -> None:
        """Instantiate, set parameters, initialize and propagate initial values (see module docstring).

        ``stop_time`` is passed to ``fmi2SetupExperiment`` (default: the system's stopTime; an FMU may refuse to step
        beyond it). :meth:`run` calls this with its own stop time when the master is not initialized yet.
        """
        if self.status != "created":
            raise CosimError(f"initialize() called on a master in state {self.status!r}")
        started = _time.perf_counter()
        self.status = "initializing"
        try:
            for obs in self.observers:  # e.g. a Recorder checks and locks its output before any FMU is loaded
                prepare = getattr(obs, "on_prepare", None)
                if prepare is not None:
                    prepare(self)
            self._instantiate()
            self._layout()
            stop = stop_time if stop_time is not None else self.system.stop_time
            for slot in self._slots.values():
                inst = slot.instance
                inst.check(inst.setup_experiment(self.start_time, stop), "fmi2SetupExperiment", self.start_time, 0)
                values = self.parameters.get(slot.name, {})
                if values:
                    variables = [inst.model.variables[v] for v in values]
                    inst.check(inst.set_values(variables, list(values.values())),
                               f"fmi2Set* of parameters {', '.join(values)}", self.start_time, 0)
            for name in self.order:
                inst = self._slots[name].instance
                inst.check(inst.enter_initialization_mode(), "fmi2EnterInitializationMode", self.start_time, 0)
            Buses.start_inputs(self._slots, self.parameters)
            self._propagate("initialization mode")
            for name in self.order:
                inst = self._slots[name].instance
                inst.check(inst.exit_initialization_mode(), "fmi2ExitInitializationMode", self.start_time, 0)
            self._propagate("after fmi2ExitInitializationMode")
        except BaseException as exc:
            self.status = "failed"
            if isinstance(exc, CosimError):
                self.error = exc
            self._free()
            raise
        for note in self.order_notes:
            self.log(f"order: {note}")
        self.status = "initialized"
        self._init_time = _time.perf_counter() - started

    def _instantiate(self) -> None:
        for i, (name, comp) in enumerate(self.components.items()):
            shared = self._shared_archives
            archive = self._archives.get(comp.path) or (shared.get(comp.path) if shared is not None else None)
            if archive is None:
                archive = FmuArchive(comp.model)
                if shared is not None:
                    shared[comp.path] = archive
                else:
                    self._archives[comp.path] = archive
            inst = Instance(archive, name)
            self._instances.append(inst)
            inst.instantiate(logging_on=True)
            self._slots[name] = Slot(name, i, inst)

    def _prefetch(self) -> set[str]:
        """Unconnected outputs read after every step together with the connected ones (one FMI get per component
        and type instead of two): those a :class:`Recorder` with ``decimation == 1`` samples."""
        wanted: set[str] = set()
        for obs in self.observers:
            if not isinstance(obs, Recorder) or obs.decimation != 1:
                continue
            if obs.variables is None:
                wanted.update(self.output_names())
                continue
            for name in obs.variables:
                try:
                    cname, var = self.variable(name)
                except KeyError:  # reported by the Recorder's on_start
                    continue
                if var.causality == "output" and bus_type(var) is not None:
                    wanted.add(f"{cname}.{var.name}")
        return wanted

    def _layout(self) -> None:
        """Resolve value references once and lay out the contiguous output/input buses (:mod:`.buses`)."""
        system = self.system
        self._bus.layout(self._slots, self.components, system.connections, connected_inputs(system), self._prefetch())

    def _propagate(self, phase: str) -> None:
        # the first transfer must see the FMUs' outputs, not an empty bus
        self._bus.read_outputs(list(self._slots.values()), self.start_time, self.n)
        ib, ii = self._bus.arrays["in_real"], self._bus.arrays["in_int"]
        in_real = self._bus.input_reals()
        in_order = [self._slots[name] for name in self.order]
        max_sweeps = self.max_init_iterations if self.algebraic_loops else len(self._slots) + 1
        before_r, before_i = bytes(ib), bytes(ii)
        change = 0.0
        for sweep in range(1, max_sweeps + 1):
            previous = in_real.copy()
            self._bus.sweep(in_order, self.start_time, self.n)
            after_r, after_i = bytes(ib), bytes(ii)
            if after_r == before_r and after_i == before_i:
                self._init_sweeps.append(sweep)
                if self.algebraic_loops:
                    self.log(f"initialization ({phase}): algebraic loop(s) "
                             f"{'; '.join(loop_text(lp) for lp in self.algebraic_loops)} converged in {sweep} sweeps")
                return
            with np.errstate(invalid="ignore"):
                change = float(np.max(np.abs(in_real - previous) / (1.0 + np.abs(previous)))) if in_real.size else 0.0
            if after_i == before_i and self.algebraic_loops and change <= self.init_tolerance:
                self._init_sweeps.append(sweep)
                self.log(f"initialization ({phase}): algebraic loop(s) converged to {change:.1e} in {sweep} sweeps")
                return
            before_r, before_i = after_r, after_i
        loops = "; ".join(loop_text(lp) for lp in self.algebraic_loops)
        what = f"algebraic loop {loops}" if loops else "the initial values"
        raise CosimError(f"initialization ({phase}): {what} did not converge in {max_sweeps} sweeps (last relative "
                         f"change {change:.3g}); break the loop, e.g. with an output that does not depend instantly "
                         f"on its inputs (ModelStructure dependencies), or give consistent start values",
                         time=self.start_time, step=0)

    # ------------------------------------------------------------------------------------------ observers' API
    def output_names(self) -> list[str]:
        """Every Real/Integer/Boolean output as ``component.variable``, in component then FMU order."""
        names = []
        for cname, comp in self.components.items():
            names += [f"{cname}.{v.name}" for v in comp.model.outputs if bus_type(v) is not None]
        return names

    def variable(self, qualified: str) -> tuple[str, Variable]:
        """(component, Variable) for ``"component.variable"``; KeyError with suggestions if unknown."""
        try:
            cname, var_name = self.system.component_of(qualified)
        except SspError as exc:
            raise KeyError(str(exc)) from None
        model = self.components[cname].model
        if var_name not in model.variables:
            raise KeyError(f"component '{cname}' ({model.model_name}) has no variable {var_name!r}"
                           f"{_hint(cname, var_name, model.variables)}")
        return cname, model.variables[var_name]

    def variable_info(self, names: Iterable[str]) -> dict[str, tuple[str, str | None]]:
        """``name -> (type, unit)``; the unit is the connector unit if declared, else the FMU's."""
        out = {}
        for name in names:
            cname, var = self.variable(name)
            con = self.components[cname].connectors.get(var.name)
            out[name] = (var.type if var.type != "Enumeration" else "Integer",
                         (con.unit if con is not None and con.unit else var.unit))
        return out

    def sampler(self, names: list[str]) -> Callable[[np.ndarray], None]:
        """A function filling a float64 row with the current values of ``names`` (batched reads).

        Connected outputs and connected inputs are copied from the buses with one numpy take per bus; other variables
        (unconnected outputs included) are read when sampled, with one FMI get per component and type (status
        checked). String variables cannot be sampled.
        """
        return self._bus.sampler(names, self.variable, self._slots, lambda: (self.time, self.n))

    def bus_rows(self, names: list[str]) -> tuple[list[tuple[int, ctypes.Array[Any], int]], int, np.ndarray] | None:
        """Raw-snapshot recording plan, when every one of ``names`` is a Real kept fresh in a bus (connected or
        prefetched output, connected input); else None (use :meth:`sampler`).

        Returns ``(segments, width, columns)``: copying each bus ``ctypes.memmove(row + offset, bus, nbytes)`` for
        ``(offset, bus, nbytes)`` in ``segments`` fills a float64 row of ``width`` values, and ``row[columns]`` are
        the values of ``names`` -- one memmove per bus and step, the column selection once per chunk.
        """
        return self._bus.bus_rows(names, self.variable)

    def get(self, name: str) -> Any:
        """Current value of ``"component.variable"`` (from the buses, or one FMI get)."""
        cname, var = self.variable(name)
        qualified = f"{cname}.{var.name}"
        found, value = self._bus.value(qualified, var, self.status != "running" or qualified in self._bus.fresh)
        if found:
            return value
        inst = self._slots[cname].instance
        status, values = inst.get_values([var])
        inst.check(status, f"fmi2Get{var.type} of {var.name}", self.time, self.n)
        return values[0]

    def set(self, name: str, value: Any) -> None:
        """Set an unconnected input or a tunable parameter between steps (a manipulator's job; status checked)."""
        cname, var = self.variable(name)
        qualified = f"{cname}.{var.name}"
        if qualified in self._bus.in_index:
            raise CosimError(f"'{qualified}' is fed by a connection; setting it would be overwritten at the next "
                             f"transfer")
        if not (var.causality == "input" or (var.causality == "parameter" and var.variability == "tunable")):
            raise CosimError(f"'{qualified}' (causality {var.causality}, variability {var.variability}) cannot be set "
                             f"during a run; only unconnected inputs and tunable parameters can")
        inst = self._slots[cname].instance
        inst.check(inst.set_values([var], [value]), f"fmi2Set{var.type} of {var.name}", self.time, self.n)

    def fmu_messages(self, component: str) -> list[LogRecord]:
        """Every log message the component's FMU instance sent (oldest first, last 200), as LogRecords."""
        if component not in self._slots:
            raise KeyError(f"no instantiated component {component!r} (components: {', '.join(self.system.components)})")
        return list(self._slots[component].instance.messages)

    def request_stop(self, reason: str) -> None:
        """Ask the master to stop after the current step (status ``"stopped"``, results kept)."""
        self.stop_requested = reason

    def interrupt(self, signum: int | None = None) -> None:
        """Ask the master to stop at the next step boundary with status ``"interrupted"`` (safe to call from a
        signal handler: it only sets a flag)."""
        name = signal.Signals(signum).name if signum is not None else "a request"
        if self.stop_requested is None:
            self.stop_requested = f"interrupted by {name}"
        self._stop_status = "interrupted"

    # ------------------------------------------------------------------------------------------ run
    def run(self, stop_time: float | None = None) -> Results:
        """Initialize (if needed), step to ``stop_time`` (default: the system's stopTime) and close.

        The run ends at the first step n with t0 + n*h >= stop_time (stop_time itself when it is on the grid).
        Returns the :class:`Results` of the first Recorder; on an FMU failure their status is ``"stopped"`` and
        ``results.error``/``results.exception`` tell why (initialization failures raise :class:`CosimError`).
        """
        if self.status in ("running", "finished", "closed", "failed"):
            raise CosimError(f"run() called on a master in state {self.status!r}; create a new Master to run again")
        stop = stop_time if stop_time is not None else self.system.stop_time
        if stop is None:
            raise SspError(f"{self.system.source or self.system.name}: no stop time: set ssd:DefaultExperiment "
                           f"stopTime or pass stop_time")
        try:
            stop = float(stop)
        except (TypeError, ValueError):
            raise SspError(f"stop time {stop!r} is not a number") from None
        if not math.isfinite(stop):
            raise SspError(f"stop time {stop!r} s is not finite; give a finite --stop-time in seconds")
        if not stop > self.start_time:
            raise SspError(f"stop time {stop!r} s must be greater than the start time {self.start_time!r} s")
        span = (stop - self.start_time) / self.step_size
        if span > MAX_STEPS:
            raise SspError(f"stop time {stop!r} s is {span:.3g} steps of {self.step_size!r} s, more than the "
                           f"{MAX_STEPS:.0e} one run may take; give a smaller --stop-time")
        self.n_end = steps_to(self.start_time, self.step_size, stop)
        end = self.start_time + self.n_end * self.step_size
        if end != stop and abs(end - stop) > 1e-9 * max(1.0, abs(stop)):
            self._note(f"stop time {stop!r} s is not on the step grid of {self.step_size!r} s: the run ends at the "
                       f"next communication point, t = {end!r} s")
        if self.status == "created":
            self.initialize(self.start_time + self.n_end * self.step_size)
        self.status = "running"
        status = "completed"
        started = False
        try:
            for obs in self.observers:
                obs.on_start(self)
            started = True
            t_loop, c_loop = _time.perf_counter(), _time.process_time()
            try:
                if self.stop_requested is not None:  # interrupted during initialization
                    pass
                else:
                    step = stepping.jacobi if self.algorithm == "jacobi" else stepping.gauss_seidel
                    step(self, [self._slots[name] for name in self.order], self._bus.arrays, self.observers,
                         self.n_end)
            finally:
                self._wall_time = _time.perf_counter() - t_loop
                self._cpu_time = _time.process_time() - c_loop
            if self.stop_requested is not None:
                status, self.stop_reason = self._stop_status, self.stop_requested
                if status == "interrupted":
                    self.stop_reason += f" at t={self.time!r} s"
            else:
                self.stop_reason = f"reached stop time {self.time!r} s"
        except CosimError as exc:
            status, self.error, self.stop_reason = "stopped", exc, f"failure: {exc}"
            self.log(f"run stopped: {exc}")
        except KeyboardInterrupt:
            status, self.stop_reason = "interrupted", f"interrupted at t={self.time!r} s"
        except BaseException:  # e.g. an observer's output failed (disk full): drop the temporary result files
            for obs in self.observers:
                abort = getattr(obs, "abort", None)
                if abort is not None:
                    abort()
            raise
        finally:
            self.status = "finished"
            self._collect_warnings()
            meta = self.meta(status)
            if started:
                for obs in self.observers:
                    try:
                        obs.on_finish(self, status)
                    except Exception as exc:  # an observer's failure must not lose the other results
                        self.log(f"observer {type(obs).__name__}.on_finish failed: {exc}")
            self._free()
        return self.recorder.results(meta, status, str(self.error) if self.error else None, self.error)

    def _note(self, text: str) -> None:
        """A master-level warning: logged and kept for ``meta["warnings"]``."""
        self.warnings.append(f"master: {text}")
        self.log(text)

    def _collect_warnings(self) -> None:
        """Append every fmi2Warning message the instances logged (once per component and text)."""
        seen = set(self.warnings)
        for slot in self._slots.values():
            for record in slot.instance.warnings:
                text = f"{slot.name}: {' '.join(record.message.split())}"
                if text not in seen:
                    seen.add(text)
                    self.warnings.append(text)

    # ------------------------------------------------------------------------------------------ metadata / close
    def meta(self, status: str | None = None) -> dict[str, Any]:
        """Run metadata (also written to the results' JSON sidecar)."""
        sim_time = self.n * self.step_size
        wall = self._wall_time
        params = {f"{c}.{v}": value for c, values in self.parameters.items() for v, value in values.items()}
        return {
            "system": self.system.name,
            "source": str(self.system.source) if self.system.source else None,
            "fmus": {name: str(comp.source) for name, comp in self.system.components.items()},
            "algorithm": self.algorithm,
            "order": list(self.order),
            "order_notes": list(self.order_notes),
            "algebraic_loops": [loop_text(lp) for lp in self.algebraic_loops],
            "step_size": self.step_size,
            "start_time": self.start_time,
            "stop_time": self.start_time + self.n_end * self.step_size,
            "end_time": self.time,
            "n_steps": self.n,
            "init_time": self._init_time,
            "init_sweeps": list(self._init_sweeps),
            "wall_time": wall,
            "cpu_time": self._cpu_time,
            "us_per_step": (wall / self.n * 1e6) if self.n else None,
            "real_time_factor": (sim_time / wall) if wall > 0 else None,
            "git_revision": _revision(),
            "parameters": params,
            "parameter_origins": dict(self.parameter_origins),
            "status": status or self.status,
            "stop_reason": self.stop_reason,
            "warnings": list(self.warnings),
            "error": str(self.error) if self.error else None,
        }

    def _free(self) -> None:
        close_all(self._instances)
        for archive in self._archives.values():
            # also after fmi2Fatal: the still-mapped library survives the removal of its file (POSIX)
            if self.keep_temp:
                self.log(f"kept the extraction of {archive.model.path.name} in {archive.directory}")
            else:
                archive.cleanup()

    def close(self) -> None:
        """Terminate and free every instance (as FMI allows) and remove the extraction folders. Idempotent."""
        if self.status == "closed":
            return
        self._free()
        self._instances = []
        self._archives = {}
        if self._own_system:  # loaded from a path by this master: remove its unpacked archive
            self.system.close(keep_temp=self.keep_temp)
        self.status = "closed"


def simulate(system_or_path: System | str | Path, stop_time: float | None = None, **kw: Any) -> Results:
    """Load (if a path), run and close: ``simulate("ssp/x.ssp", 2.0, algorithm="jacobi")``.

    Keyword arguments are those of :class:`Master`.
    """
    with Master(system_or_path, **kw) as master:
        return master.run(stop_time)


def _hint(cname: str, var_name: str, names: Iterable[str]) -> str:
    """``"; did you mean 'c.x'?"`` for the variables of component ``cname`` close to ``var_name``."""
    close = difflib.get_close_matches(var_name, list(names), n=3, cutoff=0.6)
    return f"; did you mean {' or '.join(repr(f'{cname}.{c}') for c in close)}?" if close else ""
