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

**Order.** The base order is the annotation's ``order`` or the SSD element order. A connection whose source output
depends *instantly* on a connected input of its component (``ModelStructure/Outputs/Unknown@dependencies``; a
missing attribute = all inputs) is a *feedthrough edge*; the computed order is the base order, topologically
adjusted (stable, smallest base index first) so that a component with a feedthrough output runs before the
components it feeds. A cycle of feedthrough edges is broken at its first component in the base order. Variable-level
cycles through feedthrough outputs are *algebraic loops*; they are reported (``Master.algebraic_loops``) and iterated
during initialization; during stepping they see one step of delay on the edge that runs against the order.

**Stepping.** *Gauss-Seidel*: for each component in the computed order, transfer the connections that end at it
from the current outputs (components earlier in the order have already stepped, so the value is at t_{n+1}; later
ones at t_n), set its inputs, ``fmi2DoStep(t_n, h)``, get its outputs. *Jacobi*: transfer all connections from the
outputs at t_n, set all inputs, step all components, get all outputs: one step of delay per coupling. A transfer is
``end = gain*start + bias`` (``ssc:LinearTransformation`` including unit conversion). Value references are resolved
once, values live in preallocated contiguous ctypes buses, and the loop calls FMPy's raw function pointers. After a
step the *connected* outputs are read, together (same FMI call) with the unconnected outputs an every-step
:class:`~cosim.recorder.Recorder` samples; an observer reads any other variable it samples when it samples it, with
one batched get per component and type (:meth:`Master.sampler`).

**Interruption.** :meth:`Master.interrupt` (what :class:`StopOnSignals` calls on SIGINT/SIGTERM) asks the loop to
stop at the next step boundary: no exception is raised inside an FMU's code, the instances are freed, and the
results recorded so far are kept with status ``"interrupted"``.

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
import math
import signal
import subprocess
import time as _time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .fmi import (
    CTYPES,
    DISCARD,
    WARNING,
    CosimError,
    FmuArchive,
    Instance,
    ValueBlock,
    Variable,
    close_all,
    status_name,
)
from .recorder import Recorder, Results
from .ssp import (
    ALGORITHMS,
    ParameterValue,
    SspError,
    System,
    _ssv_type,
    check_order,
    coerce,
    load_system,
    settable,
)
from .typecheck import ParameterValueError, parse_text

__all__ = ["Master", "CosimError", "Results", "simulate", "gauss_seidel_order", "algebraic_loops",
           "feedthrough_edges", "StopOnSignals", "Interrupted", "MAX_STEPS"]

#: the most steps one run may take (a stop time of 1e12 s at 1 ms is refused up front, not run for millennia)
MAX_STEPS = 10**10

_BUS = {"Real": "real", "Integer": "int", "Boolean": "int"}  # Integer and Boolean share one c_int bus


# ---------------------------------------------------------------------------------------------- topology
def _connected_inputs(system: System) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {name: set() for name in system.components}
    for conn in system.connections:
        out[conn.end_element].add(conn.end_connector)
    return out


def feedthrough_edges(system: System) -> list[tuple[str, str, str]]:
    """Connections whose source output depends instantly on a connected input of its component.

    Returns (start component, end component, connection text) triples, in connection order.
    """
    connected = _connected_inputs(system)
    edges = []
    for conn in system.connections:
        model = system.components[conn.start_element].model
        deps = model.feedthrough.get(conn.start_connector, ())
        if any(d in connected[conn.start_element] for d in deps):
            edges.append((conn.start_element, conn.end_element, str(conn)))
    return edges


def gauss_seidel_order(system: System, base_order: list[str]) -> tuple[list[str], list[str]]:
    """Topologically adjust ``base_order`` so feedthrough producers run before their consumers.

    Returns (order, notes): notes explain every reordering and every broken feedthrough cycle.
    """
    preds: dict[str, set[str]] = {name: set() for name in base_order}
    for a, b, _ in feedthrough_edges(system):
        if a != b:
            preds[b].add(a)
    order: list[str] = []
    notes: list[str] = []
    remaining = list(base_order)
    while remaining:
        left = set(remaining)
        ready = [n for n in remaining if not (preds[n] & left)]
        if ready:
            pick = ready[0]
        else:
            pick = remaining[0]
            cycle = [n for n in remaining if preds[n] & left]
            notes.append(f"feedthrough cycle among {', '.join(cycle)}: '{pick}' runs first and sees the outputs of "
                         f"{', '.join(sorted(preds[pick] & left))} one step late")
        if pick != remaining[0] and ready:
            notes.append(f"'{pick}' runs before '{remaining[0]}' because it feeds "
                         f"{', '.join(sorted(n for n in remaining if pick in preds[n]))} through a feedthrough output")
        order.append(pick)
        remaining.remove(pick)
    return order, notes


def algebraic_loops(system: System) -> list[list[str]]:
    """Cycles of direct-feedthrough dependencies at variable level (``comp.var`` names, each cycle once).

    Graph: connection ``start -> end``; inside a component, input ``u -> output y`` when y depends on u instantly.
    Each strongly connected component with a cycle yields one representative cycle.
    """
    graph: dict[str, list[str]] = {}
    for conn in system.connections:
        graph.setdefault(conn.start, []).append(conn.end)
    connected = _connected_inputs(system)
    for cname, comp in system.components.items():
        for out, deps in comp.model.feedthrough.items():
            for u in deps:
                if u in connected[cname]:
                    graph.setdefault(f"{cname}.{u}", []).append(f"{cname}.{out}")
    # Tarjan's strongly connected components (iterative)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    sccs: list[list[str]] = []
    counter = 0
    for root in list(graph):
        if root in index:
            continue
        work = [(root, iter(graph.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(graph.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                scc = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.append(w)
                    if w == node:
                        break
                if len(scc) > 1 or node in graph.get(node, ()):
                    sccs.append(scc)
    loops = []
    for scc in sccs:
        members = set(scc)
        start = min(scc)
        # shortest cycle back to start inside the SCC (BFS)
        parent: dict[str, str | None] = {start: None}
        queue = [start]
        found = None
        while queue and found is None:
            nxt = []
            for node in queue:
                for child in graph.get(node, ()):
                    if child == start:
                        found = node
                        break
                    if child in members and child not in parent:
                        parent[child] = node
                        nxt.append(child)
                if found is not None:
                    break
            queue = nxt
        cycle = []
        node = found
        while node is not None:
            cycle.append(node)
            node = parent[node]
        loops.append(list(reversed(cycle)))
    return loops


def _loop_text(loop: list[str]) -> str:
    return " -> ".join([*loop, loop[0]])


_GIT: dict[str, Any] = {}


def git_revision() -> str | None:
    """``git rev-parse HEAD`` of the project (best effort, cached; None outside a git checkout)."""
    if "rev" not in _GIT:
        rev = None
        try:
            out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                                 capture_output=True, text=True, timeout=5)
            if out.returncode == 0:
                rev = out.stdout.strip() or None
        except (OSError, subprocess.SubprocessError):
            rev = None
        _GIT["rev"] = rev
    return _GIT["rev"]


# ---------------------------------------------------------------------------------------------- runtime slots
class _Slot:
    """Runtime data of one component: its instance and preallocated blocks into the master's buses."""

    def __init__(self, name: str, index: int, instance: Instance) -> None:
        self.name = name
        self.index = index
        self.instance = instance
        self.outputs: list[ValueBlock] = []  # per type, all outputs, views into the output buses
        self.connected_outputs: list[ValueBlock] = []  # per type, the outputs read after each step (a prefix of the
        # above): the connected ones, then those an every-step Recorder samples
        self.inputs: list[ValueBlock] = []  # per type, views into the input buses (connected inputs only)
        self.transfers: tuple[list, list, list] = ([], [], [])  # incoming (real identity, real linear, int)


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
        if self._own_system:
            system = load_system(system)
        elif any(c.model is None for c in system.components.values()):
            from .ssp import validate_system

            validate_system(system)
        self.system = system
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
        self._stop_request: str | None = None
        self._stop_status = "stopped"
        self.keep_temp = bool(keep_temp)
        self.warnings: list[str] = []
        self._archives: dict[Path, FmuArchive] = {}
        self._shared_archives = archives  # caller-owned extractions (see ``archives``), never cleaned up here
        self._slots: dict[str, _Slot] = {}
        self._instances: list[Instance] = []
        self._out_index: dict[str, tuple[str, int]] = {}
        self._in_index: dict[str, tuple[str, int]] = {}
        self._buses: dict[str, ctypes.Array] = {}
        self._init_time = 0.0
        self._wall_time = 0.0
        self._cpu_time = 0.0
        self._init_sweeps: list[int] = []
        self._connected_outputs: set[str] = set()

    # ------------------------------------------------------------------------------------------ parameters
    def _override(self, qualified: str, value: Any) -> None:
        where = f"parameter override {qualified!r}"
        try:
            cname, var_name = self.system.component_of(qualified)
        except SspError as exc:
            raise SspError(f"{where}: {exc}") from None
        model = self.system.components[cname].model
        var = model.variables.get(var_name)
        if var is None:
            import difflib

            close = difflib.get_close_matches(var_name, list(model.variables), n=3, cutoff=0.6)
            hint = f"; did you mean {' or '.join(repr(f'{cname}.{c}') for c in close)}?" if close else ""
            raise SspError(f"{where}: FMU {model.model_name} of component '{cname}' has no variable "
                           f"{var_name!r}{hint}")
        if not settable(var):
            raise SspError(f"{where}: '{qualified}' (causality {var.causality}) cannot be set before initialization")
        driver = next((c for c in self.system.connections if (c.end_element, c.end_connector) == (cname, var_name)),
                      None)
        if driver is not None:  # the connection would overwrite it at every step: the override would do nothing
            raise SspError(f"{where}: '{qualified}' is an input connected to {driver.start_element}."
                           f"{driver.start_connector}, which sets it at every step, so an override would have no "
                           f"effect; override the source's parameters instead, or remove the connection from the SSD")
        if isinstance(value, str) and var.type != "String":
            try:  # typed and range-checked, the message names the text as given (cosim/typecheck.py)
                parsed = parse_text(var, value, qualified)
            except ParameterValueError as exc:
                raise SspError(f"{where}: {exc}") from None
            pv = ParameterValue(parsed, "Integer" if var.type == "Enumeration" else var.type)
        elif isinstance(value, ParameterValue):
            pv = value
        else:
            try:
                pv = ParameterValue(value, _ssv_type(value))
            except TypeError:
                if isinstance(value, np.generic):
                    pv = ParameterValue(value.item(), _ssv_type(value.item()))
                else:
                    raise SspError(f"{where}: value {value!r} has unsupported type {type(value).__name__}") from None
        self.parameters.setdefault(cname, {})[var_name] = coerce(var, pv, where)
        self.parameter_origins[qualified] = "override"

    # ------------------------------------------------------------------------------------------ context
    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc) -> None:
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
            self._start_inputs()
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
        for i, (name, comp) in enumerate(self.system.components.items()):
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
            self._slots[name] = _Slot(name, i, inst)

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
                if var.causality == "output" and _bus_type(var) is not None:
                    wanted.add(f"{cname}.{var.name}")
        return wanted

    def _layout(self) -> None:
        """Resolve value references once and lay out the contiguous output/input buses."""
        system = self.system
        prefetch = self._prefetch()
        connected = _connected_inputs(system)
        outs: dict[str, list[tuple[_Slot, list[Variable]]]] = {"Real": [], "Integer": [], "Boolean": []}
        ins: dict[str, list[tuple[_Slot, list[Variable]]]] = {"Real": [], "Integer": [], "Boolean": []}
        for name, slot in self._slots.items():
            model = slot.instance.model
            used = {c.start_connector for c in system.connections if c.start_element == name}
            for type_ in outs:
                ovars = [v for v in model.outputs if _bus_type(v) == type_]
                ovars = ([v for v in ovars if v.name in used]
                         + [v for v in ovars if v.name not in used and f"{name}.{v.name}" in prefetch]
                         + [v for v in ovars if v.name not in used and f"{name}.{v.name}" not in prefetch])
                ivars = [model.variables[c] for c in system.components[name].connectors
                         if c in connected[name] and _bus_type(model.variables[c]) == type_]
                outs[type_].append((slot, ovars))
                ins[type_].append((slot, ivars))
        for kind, table, index in (("out", outs, self._out_index), ("in", ins, self._in_index)):
            sizes = {"real": 0, "int": 0}
            for type_, rows in table.items():
                sizes[_BUS[type_]] += sum(len(v) for _, v in rows)
            buses = {bus: (CTYPES["Real" if bus == "real" else "Integer"] * max(size, 1))()
                     for bus, size in sizes.items()}
            offset = {"real": 0, "int": 0}
            for type_, rows in table.items():
                bus = _BUS[type_]
                for slot, variables in rows:
                    if not variables:
                        continue
                    block = ValueBlock(type_, variables, buses[bus], offset[bus])
                    (slot.outputs if kind == "out" else slot.inputs).append(block)
                    if kind == "out":
                        used = {c.start_connector for c in system.connections if c.start_element == slot.name}
                        k = sum(1 for v in variables if v.name in used or f"{slot.name}.{v.name}" in prefetch)
                        if k:
                            slot.connected_outputs.append(ValueBlock(type_, variables[:k], buses[bus], offset[bus]))
                    for j, v in enumerate(variables):
                        index[f"{slot.name}.{v.name}"] = (bus, offset[bus] + j)
                    offset[bus] += len(variables)
            self._buses[f"{kind}_real"], self._buses[f"{kind}_int"] = buses["real"], buses["int"]
        self._connected_outputs = {c.start for c in system.connections} | prefetch
        for conn in system.connections:
            bus, s = self._out_index[conn.start]
            _, d = self._in_index[conn.end]
            rid, rlin, iid = self._slots[conn.end_element].transfers
            if bus == "int":
                iid.append((d, s))
            elif conn.gain == 1.0 and conn.bias == 0.0:
                rid.append((d, s))
            else:
                rlin.append((d, s, conn.gain, conn.bias))

    def _start_inputs(self) -> None:
        """Fill the input buses with the inputs' start values (or their parameter-binding values)."""
        for slot in self._slots.values():
            model, bound = slot.instance.model, self.parameters.get(slot.name, {})
            for block in slot.inputs:
                for j, var_name in enumerate(block.names):
                    value = bound.get(var_name, model.variables[var_name].start)
                    if value is None:
                        value = 0
                    block.values[j] = float(value) if block.type == "Real" else int(value)

    def _sweep(self, t: float) -> None:
        ob, ib = self._buses["out_real"], self._buses["in_real"]
        oi, ii = self._buses["out_int"], self._buses["in_int"]
        for name in self.order:
            slot = self._slots[name]
            rid, rlin, iid = slot.transfers
            for d, s in rid:
                ib[d] = ob[s]
            for d, s, g, b in rlin:
                ib[d] = g * ob[s] + b
            for d, s in iid:
                ii[d] = oi[s]
            inst = slot.instance
            for block in slot.inputs:
                inst.check(inst.set(block), f"fmi2Set{block.type} of inputs {', '.join(block.names)}", t, self.n)
            for block in slot.outputs:
                inst.check(inst.get(block), f"fmi2Get{block.type} of outputs {', '.join(block.names)}", t, self.n)

    def _read_outputs(self, t: float) -> None:
        for slot in self._slots.values():
            inst = slot.instance
            for block in slot.outputs:
                inst.check(inst.get(block), f"fmi2Get{block.type} of outputs {', '.join(block.names)}", t, self.n)

    def _propagate(self, phase: str) -> None:
        self._read_outputs(self.start_time)  # the first transfer must see the FMUs' outputs, not an empty bus
        ib, ii = self._buses["in_real"], self._buses["in_int"]
        in_real = np.frombuffer(ib, dtype=np.float64)
        max_sweeps = self.max_init_iterations if self.algebraic_loops else len(self._slots) + 1
        before_r, before_i = bytes(ib), bytes(ii)
        change = 0.0
        for sweep in range(1, max_sweeps + 1):
            previous = in_real.copy()
            self._sweep(self.start_time)
            after_r, after_i = bytes(ib), bytes(ii)
            if after_r == before_r and after_i == before_i:
                self._init_sweeps.append(sweep)
                if self.algebraic_loops:
                    self.log(f"initialization ({phase}): algebraic loop(s) "
                             f"{'; '.join(_loop_text(lp) for lp in self.algebraic_loops)} converged in {sweep} sweeps")
                return
            with np.errstate(invalid="ignore"):
                change = float(np.max(np.abs(in_real - previous) / (1.0 + np.abs(previous)))) if in_real.size else 0.0
            if after_i == before_i and self.algebraic_loops and change <= self.init_tolerance:
                self._init_sweeps.append(sweep)
                self.log(f"initialization ({phase}): algebraic loop(s) converged to {change:.1e} in {sweep} sweeps")
                return
            before_r, before_i = after_r, after_i
        loops = "; ".join(_loop_text(lp) for lp in self.algebraic_loops)
        what = f"algebraic loop {loops}" if loops else "the initial values"
        raise CosimError(f"initialization ({phase}): {what} did not converge in {max_sweeps} sweeps (last relative "
                         f"change {change:.3g}); break the loop, e.g. with an output that does not depend instantly "
                         f"on its inputs (ModelStructure dependencies), or give consistent start values",
                         time=self.start_time, step=0)

    # ------------------------------------------------------------------------------------------ observers' API
    def output_names(self) -> list[str]:
        """Every Real/Integer/Boolean output as ``component.variable``, in component then FMU order."""
        names = []
        for cname, comp in self.system.components.items():
            names += [f"{cname}.{v.name}" for v in comp.model.outputs if _bus_type(v) is not None]
        return names

    def variable(self, qualified: str) -> tuple[str, Variable]:
        """(component, Variable) for ``"component.variable"``; KeyError with suggestions if unknown."""
        try:
            cname, var_name = self.system.component_of(qualified)
        except SspError as exc:
            raise KeyError(str(exc)) from None
        model = self.system.components[cname].model
        if var_name not in model.variables:
            import difflib

            close = difflib.get_close_matches(var_name, list(model.variables), n=3, cutoff=0.6)
            hint = f"; did you mean {' or '.join(repr(f'{cname}.{c}') for c in close)}?" if close else ""
            raise KeyError(f"component '{cname}' ({model.model_name}) has no variable {var_name!r}{hint}")
        return cname, model.variables[var_name]

    def variable_info(self, names: Iterable[str]) -> dict[str, tuple[str, str | None]]:
        """``name -> (type, unit)``; the unit is the connector unit if declared, else the FMU's."""
        out = {}
        for name in names:
            cname, var = self.variable(name)
            con = self.system.components[cname].connectors.get(var.name)
            out[name] = (var.type if var.type != "Enumeration" else "Integer",
                         (con.unit if con is not None and con.unit else var.unit))
        return out

    def sampler(self, names: list[str]) -> Callable[[np.ndarray], None]:
        """A function filling a float64 row with the current values of ``names`` (batched reads).

        Connected outputs and connected inputs are copied from the buses with one numpy take per bus; other variables
        (unconnected outputs included) are read when sampled, with one FMI get per component and type (status
        checked). String variables cannot be sampled.
        """
        views = {key: np.frombuffer(bus, dtype=np.float64 if key.endswith("real") else np.int32)
                 for key, bus in self._buses.items()}
        copies: dict[str, tuple[list[int], list[int]]] = {}
        probes: dict[tuple[str, str], tuple[list[Variable], list[int]]] = {}
        for col, name in enumerate(names):
            cname, var = self.variable(name)
            qualified = f"{cname}.{var.name}"
            if qualified in self._connected_outputs:  # connected or prefetched: refreshed in the buses every step
                bus, i = self._out_index[qualified]
                src, dst = copies.setdefault(f"out_{bus}", ([], []))
            elif qualified in self._in_index:
                bus, i = self._in_index[qualified]
                src, dst = copies.setdefault(f"in_{bus}", ([], []))
            else:
                if _bus_type(var) is None:
                    raise KeyError(f"'{name}' is a {var.type} variable; only Real, Integer and Boolean variables can "
                                   f"be recorded")
                vars_, cols = probes.setdefault((cname, _bus_type(var)), ([], []))
                vars_.append(var)
                cols.append(col)
                continue
            src.append(i)
            dst.append(col)
        plan_copies = [(views[key], np.array(src, dtype=np.intp), np.array(dst, dtype=np.intp))
                       for key, (src, dst) in copies.items()]
        plan_probes = []
        for (cname, type_), (vars_, cols) in probes.items():
            block = ValueBlock(type_, vars_)
            view = np.frombuffer(block.values, dtype=np.float64 if type_ == "Real" else np.int32)[:block.n]
            plan_probes.append((self._slots[cname].instance, block, view, np.array(cols, dtype=np.intp)))

        def fill(row: np.ndarray) -> None:
            for view, src, dst in plan_copies:
                row[dst] = view[src]
            for inst, block, view, dst in plan_probes:
                status = inst.get(block)
                if status > WARNING:
                    inst.check(status, f"fmi2Get{block.type} of {', '.join(block.names)} (recording)", self.time,
                               self.n)
                row[dst] = view

        return fill

    def bus_rows(self, names: list[str]) -> tuple[list[tuple[int, ctypes.Array, int]], int, np.ndarray] | None:
        """Raw-snapshot recording plan, when every one of ``names`` is a Real kept fresh in a bus (connected or
        prefetched output, connected input); else None (use :meth:`sampler`).

        Returns ``(segments, width, columns)``: copying each bus ``ctypes.memmove(row + offset, bus, nbytes)`` for
        ``(offset, bus, nbytes)`` in ``segments`` fills a float64 row of ``width`` values, and ``row[columns]`` are
        the values of ``names`` -- one memmove per bus and step, the column selection once per chunk.
        """
        src: list[int] = []
        buses: dict[str, int] = {}
        for name in names:
            cname, var = self.variable(name)
            qualified = f"{cname}.{var.name}"
            if qualified in self._connected_outputs:
                bus, i = self._out_index[qualified]
                key = f"out_{bus}"
            elif qualified in self._in_index:
                bus, i = self._in_index[qualified]
                key = f"in_{bus}"
            else:
                return None
            if bus != "real" or var.type != "Real":
                return None
            buses.setdefault(key, 0)
            src.append((key, i))
        width = 0
        segments = []
        for key in buses:
            bus = self._buses[key]
            buses[key] = width
            segments.append((width * 8, bus, ctypes.sizeof(bus)))
            width += len(bus)
        columns = np.array([buses[key] + i for key, i in src], dtype=np.intp)
        return segments, width, columns

    def get(self, name: str) -> Any:
        """Current value of ``"component.variable"`` (from the buses, or one FMI get)."""
        cname, var = self.variable(name)
        qualified = f"{cname}.{var.name}"
        fresh_in_bus = self.status != "running" or qualified in self._connected_outputs
        for index, kind in ((self._out_index, "out"), (self._in_index, "in")):
            if qualified in index and (kind == "in" or fresh_in_bus):
                bus, i = index[qualified]
                value = self._buses[f"{kind}_{bus}"][i]
                return bool(value) if var.type == "Boolean" else value
        inst = self._slots[cname].instance
        status, values = inst.get_values([var])
        inst.check(status, f"fmi2Get{var.type} of {var.name}", self.time, self.n)
        return values[0]

    def set(self, name: str, value: Any) -> None:
        """Set an unconnected input or a tunable parameter between steps (a manipulator's job; status checked)."""
        cname, var = self.variable(name)
        qualified = f"{cname}.{var.name}"
        if qualified in self._in_index:
            raise CosimError(f"'{qualified}' is fed by a connection; setting it would be overwritten at the next "
                             f"transfer")
        if not (var.causality == "input" or (var.causality == "parameter" and var.variability == "tunable")):
            raise CosimError(f"'{qualified}' (causality {var.causality}, variability {var.variability}) cannot be set "
                             f"during a run; only unconnected inputs and tunable parameters can")
        inst = self._slots[cname].instance
        inst.check(inst.set_values([var], [value]), f"fmi2Set{var.type} of {var.name}", self.time, self.n)

    def fmu_messages(self, component: str) -> list:
        """Every log message the component's FMU instance sent (oldest first, last 200), as LogRecords."""
        if component not in self._slots:
            raise KeyError(f"no instantiated component {component!r} (components: {', '.join(self.system.components)})")
        return list(self._slots[component].instance.messages)

    def request_stop(self, reason: str) -> None:
        """Ask the master to stop after the current step (status ``"stopped"``, results kept)."""
        self._stop_request = reason

    def interrupt(self, signum: int | None = None) -> None:
        """Ask the master to stop at the next step boundary with status ``"interrupted"`` (safe to call from a
        signal handler: it only sets a flag)."""
        name = signal.Signals(signum).name if signum is not None else "a request"
        if self._stop_request is None:
            self._stop_request = f"interrupted by {name}"
        self._stop_status = "interrupted"

    # ------------------------------------------------------------------------------------------ run
    def _steps_to(self, stop_time: float) -> int:
        span = (stop_time - self.start_time) / self.step_size
        n = round(span)
        if abs(span - n) > 1e-9 * max(1.0, abs(span)):
            n = math.ceil(span)
        return int(n)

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
        self.n_end = self._steps_to(stop)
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
                if self._stop_request is not None:  # interrupted during initialization
                    pass
                elif self.algorithm == "jacobi":
                    self._loop_jacobi(self.n_end)
                else:
                    self._loop_gauss_seidel(self.n_end)
            finally:
                self._wall_time = _time.perf_counter() - t_loop
                self._cpu_time = _time.process_time() - c_loop
            if self._stop_request is not None:
                status, self.stop_reason = self._stop_status, self._stop_request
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

    def _fail(self, slot: _Slot, function: str, status: int, t: float, n: int) -> None:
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

    def _step_outputs(self, slot: _Slot) -> list[ValueBlock]:
        """Output blocks read after each step: the connected outputs (observers read what else they sample)."""
        return slot.connected_outputs

    def _loop_jacobi(self, n_end: int) -> None:
        ob, ib = self._buses["out_real"], self._buses["in_real"]
        oi, ii = self._buses["out_int"], self._buses["in_int"]
        slots = [self._slots[name] for name in self.order]
        rid = [tr for s in slots for tr in s.transfers[0]]
        rlin = [tr for s in slots for tr in s.transfers[1]]
        iid = [tr for s in slots for tr in s.transfers[2]]
        comp = {s.name: s.instance.hot_component for s in slots}
        sets = [(s.instance.hot(f"fmi2Set{b.type}"), comp[s.name], b.vrs, ctypes.c_size_t(b.n), b.values, s,
                 f"fmi2Set{b.type}") for s in slots for b in s.inputs]
        steps = [(s.instance.hot("fmi2DoStep"), comp[s.name], s) for s in slots]
        gets = [(s.instance.hot(f"fmi2Get{b.type}"), comp[s.name], b.vrs, ctypes.c_size_t(b.n), b.values, s,
                 f"fmi2Get{b.type}") for s in slots for b in self._step_outputs(s)]
        on_step = [o.on_step for o in self.observers]
        t0, h, fail = self.start_time, self.step_size, self._fail
        for n in range(self.n, n_end):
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
            self.n = n1 = n + 1
            t1 = t0 + n1 * h
            for cb in on_step:
                cb(n1, t1, self)
            if self._stop_request is not None:
                return

    def _loop_gauss_seidel(self, n_end: int) -> None:
        ob, ib = self._buses["out_real"], self._buses["in_real"]
        oi, ii = self._buses["out_int"], self._buses["in_int"]
        plan = []
        for name in self.order:
            s = self._slots[name]
            inst = s.instance
            sets = [(inst.hot(f"fmi2Set{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Set{b.type}")
                    for b in s.inputs]
            gets = [(inst.hot(f"fmi2Get{b.type}"), b.vrs, ctypes.c_size_t(b.n), b.values, f"fmi2Get{b.type}")
                    for b in self._step_outputs(s)]
            plan.append((s.transfers[0], s.transfers[1], s.transfers[2], inst.hot_component, sets,
                         inst.hot("fmi2DoStep"), gets, s))
        on_step = [o.on_step for o in self.observers]
        t0, h, fail = self.start_time, self.step_size, self._fail
        for n in range(self.n, n_end):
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
            self.n = n1 = n + 1
            t1 = t0 + n1 * h
            for cb in on_step:
                cb(n1, t1, self)
            if self._stop_request is not None:
                return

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
            "algebraic_loops": [_loop_text(lp) for lp in self.algebraic_loops],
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
            "git_revision": git_revision(),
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
                if archive.keep():  # marked as kept (cosim/stale.py leaves it alone); logged once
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


def _bus_type(var: Variable) -> str | None:
    if var.type in ("Real", "Integer", "Boolean"):
        return var.type
    if var.type == "Enumeration":
        return "Integer"
    return None


class Interrupted(Exception):
    """SIGINT/SIGTERM arrived while no master was attached (loading, writing): ``signum`` tells which."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """The shell convention: 128 + signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


class StopOnSignals:
    """Context manager: SIGINT and SIGTERM stop a run cleanly instead of killing it.

    While a master is attached (:meth:`attach`, before its FMUs are loaded) a signal only calls
    :meth:`Master.interrupt`: the loop ends at the next step boundary, the FMUs are freed, and the results so far are
    written with status ``"interrupted"`` -- no exception ever runs inside an FMU's code (where pythonfmu would turn
    it into fmi2Fatal). Without an attached master (loading, unpacking) the handler raises :class:`Interrupted`, so
    the caller's ``finally`` blocks remove temporary files. ``signum`` is the first signal received (None if none);
    the previous handlers are restored on exit. Main thread only.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self.master: Master | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopOnSignals:
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def attach(self, master: Master | None) -> None:
        """From now on, signals interrupt ``master`` at a step boundary (None: raise Interrupted again)."""
        self.master = master
        if master is not None and self.signum is not None:
            master.interrupt(self.signum)

    def _handle(self, signum: int, frame: Any) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if self.master is not None:
            self.master.interrupt(signum)
        elif first:
            raise Interrupted(signum)

    @property
    def exit_code(self) -> int | None:
        return 128 + self.signum if self.signum is not None else None


def simulate(system_or_path: System | str | Path, stop_time: float | None = None, **kw: Any) -> Results:
    """Load (if a path), run and close: ``simulate("ssp/x.ssp", 2.0, algorithm="jacobi")``.

    Keyword arguments are those of :class:`Master`.
    """
    with Master(system_or_path, **kw) as master:
        return master.run(stop_time)
