"""The master's runtime data: one :class:`Slot` per component instance and the contiguous value buses between them.

Value references are resolved once (:meth:`Buses.layout`): every Real/Integer/Boolean output of every component
has a place in an output bus (``out_real``: c_double, ``out_int``: c_int, Integer and Boolean together), every
connected input one in an input bus (``in_real``/``in_int``), and each :class:`~trailarm.cosim.fmi.ValueBlock` of a
slot is a view into them, so an FMI get or set writes or reads the buses directly and numpy reads a whole bus at
once. A connection is a *transfer* between two bus positions: identity (``in[d] = out[s]``), linear
(``in[d] = g*out[s] + b``: ``ssc:LinearTransformation`` with unit conversion) or integer.

After a step the master reads a slot's ``connected_outputs`` blocks: the connected outputs, then the unconnected
ones an every-step recorder samples (*prefetched*, read in the same FMI call). :meth:`Buses.sampler` and
:meth:`Buses.bus_rows` are the recording plans over these buses.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from .fmi import CTYPES, WARNING, Instance, ValueBlock, Variable
from .ssp import BoundComponent, Connection

#: the bus of each FMI type: Integer and Boolean share one c_int bus
BUS = {"Real": "real", "Integer": "int", "Boolean": "int"}

#: identity transfers (destination, source), linear ones (destination, source, gain, bias), integer ones
Transfers = tuple[list[tuple[int, int]], list[tuple[int, int, float, float]], list[tuple[int, int]]]


def bus_type(var: Variable) -> str | None:
    """The FMI type a variable has on the buses (an Enumeration is an Integer); None for a String."""
    if var.type in ("Real", "Integer", "Boolean"):
        return var.type
    if var.type == "Enumeration":
        return "Integer"
    return None


def _view(bus: ctypes.Array[Any]) -> np.ndarray:
    """A numpy array sharing the bus's memory (float64 for c_double, int32 for c_int)."""
    return np.ctypeslib.as_array(bus)


class Slot:
    """Runtime data of one component: its instance and preallocated blocks into the master's buses."""

    def __init__(self, name: str, index: int, instance: Instance) -> None:
        self.name = name
        self.index = index
        self.instance = instance
        self.outputs: list[ValueBlock] = []  # per type, all outputs, views into the output buses
        self.connected_outputs: list[ValueBlock] = []  # per type, the outputs read after each step (a prefix of the
        # above): the connected ones, then those an every-step Recorder samples
        self.inputs: list[ValueBlock] = []  # per type, views into the input buses (connected inputs only)
        self.transfers: Transfers = ([], [], [])  # incoming (real identity, real linear, int)


class Buses:
    """The value buses of one master run and where each ``component.variable`` lives in them.

    Attributes
    ----------
    arrays : ``"out_real"``, ``"out_int"``, ``"in_real"``, ``"in_int"`` -> the ctypes array (empty before layout).
    out_index, in_index : ``"component.variable"`` -> (``"real"`` | ``"int"``, position in that bus).
    fresh : the outputs refreshed in the output buses after every step (connected and prefetched ones).
    """

    def __init__(self) -> None:
        self.arrays: dict[str, ctypes.Array[Any]] = {}
        self.out_index: dict[str, tuple[str, int]] = {}
        self.in_index: dict[str, tuple[str, int]] = {}
        self.fresh: set[str] = set()

    def layout(self, slots: Mapping[str, Slot], components: Mapping[str, BoundComponent],
               connections: Sequence[Connection], connected: Mapping[str, set[str]], prefetch: set[str]) -> None:
        """Resolve value references once and lay out the contiguous output/input buses, the slots' blocks and their
        transfers (``connected``: each component's connected inputs; ``prefetch``: unconnected outputs read after
        every step)."""
        outs: dict[str, list[tuple[Slot, list[Variable]]]] = {"Real": [], "Integer": [], "Boolean": []}
        ins: dict[str, list[tuple[Slot, list[Variable]]]] = {"Real": [], "Integer": [], "Boolean": []}
        for name, slot in slots.items():
            model = slot.instance.model
            used = {c.start_connector for c in connections if c.start_element == name}
            for type_ in outs:
                ovars = [v for v in model.outputs if bus_type(v) == type_]
                ovars = ([v for v in ovars if v.name in used]
                         + [v for v in ovars if v.name not in used and f"{name}.{v.name}" in prefetch]
                         + [v for v in ovars if v.name not in used and f"{name}.{v.name}" not in prefetch])
                ivars = [model.variables[c] for c in components[name].connectors
                         if c in connected[name] and bus_type(model.variables[c]) == type_]
                outs[type_].append((slot, ovars))
                ins[type_].append((slot, ivars))
        for kind, table, index in (("out", outs, self.out_index), ("in", ins, self.in_index)):
            sizes = {"real": 0, "int": 0}
            for type_, rows in table.items():
                sizes[BUS[type_]] += sum(len(v) for _, v in rows)
            buses: dict[str, ctypes.Array[Any]] = {
                bus: (CTYPES["Real" if bus == "real" else "Integer"] * max(size, 1))() for bus, size in sizes.items()}
            offset = {"real": 0, "int": 0}
            for type_, rows in table.items():
                bus = BUS[type_]
                for slot, variables in rows:
                    if not variables:
                        continue
                    block = ValueBlock(type_, variables, buses[bus], offset[bus])
                    (slot.outputs if kind == "out" else slot.inputs).append(block)
                    if kind == "out":
                        used = {c.start_connector for c in connections if c.start_element == slot.name}
                        k = sum(1 for v in variables if v.name in used or f"{slot.name}.{v.name}" in prefetch)
                        if k:
                            slot.connected_outputs.append(ValueBlock(type_, variables[:k], buses[bus], offset[bus]))
                    for j, v in enumerate(variables):
                        index[f"{slot.name}.{v.name}"] = (bus, offset[bus] + j)
                    offset[bus] += len(variables)
            self.arrays[f"{kind}_real"], self.arrays[f"{kind}_int"] = buses["real"], buses["int"]
        self.fresh = {c.start for c in connections} | prefetch
        for conn in connections:
            bus, s = self.out_index[conn.start]
            _, d = self.in_index[conn.end]
            rid, rlin, iid = slots[conn.end_element].transfers
            if bus == "int":
                iid.append((d, s))
            elif conn.gain == 1.0 and conn.bias == 0.0:
                rid.append((d, s))
            else:
                rlin.append((d, s, conn.gain, conn.bias))

    # ------------------------------------------------------------------------------------------ initialization
    @staticmethod
    def start_inputs(slots: Mapping[str, Slot], parameters: Mapping[str, Mapping[str, Any]]) -> None:
        """Fill the input buses with the inputs' start values (or their parameter-binding values)."""
        for slot in slots.values():
            model, bound = slot.instance.model, parameters.get(slot.name, {})
            for block in slot.inputs:
                for j, var_name in enumerate(block.names):
                    value = bound.get(var_name, model.variables[var_name].start)
                    if value is None:
                        value = 0
                    block.values[j] = float(value) if block.type == "Real" else int(value)

    def sweep(self, slots: Sequence[Slot], t: float, n: int) -> None:
        """One initialization sweep: for each slot in order, transfer its inputs, set them, get all its outputs."""
        ob, ib = self.arrays["out_real"], self.arrays["in_real"]
        oi, ii = self.arrays["out_int"], self.arrays["in_int"]
        for slot in slots:
            rid, rlin, iid = slot.transfers
            for d, s in rid:
                ib[d] = ob[s]
            for d, s, g, b in rlin:
                ib[d] = g * ob[s] + b
            for d, s in iid:
                ii[d] = oi[s]
            inst = slot.instance
            for block in slot.inputs:
                inst.check(inst.set(block), f"fmi2Set{block.type} of inputs {', '.join(block.names)}", t, n)
            for block in slot.outputs:
                inst.check(inst.get(block), f"fmi2Get{block.type} of outputs {', '.join(block.names)}", t, n)

    @staticmethod
    def read_outputs(slots: Sequence[Slot], t: float, n: int) -> None:
        """Get every output of every slot into the output buses (status checked)."""
        for slot in slots:
            inst = slot.instance
            for block in slot.outputs:
                inst.check(inst.get(block), f"fmi2Get{block.type} of outputs {', '.join(block.names)}", t, n)

    def input_reals(self) -> np.ndarray:
        """The Real input bus as a float64 array sharing its memory."""
        return _view(self.arrays["in_real"])

    # ------------------------------------------------------------------------------------------ recording plans
    def sampler(self, names: list[str], resolve: Callable[[str], tuple[str, Variable]], slots: Mapping[str, Slot],
                now: Callable[[], tuple[float, int]]) -> Callable[[np.ndarray], None]:
        """A function filling a float64 row with the current values of ``names`` (batched reads).

        ``resolve`` maps a name to (component, Variable) (KeyError if unknown); ``now`` gives (time, step) for the
        messages of a failing read. Fresh outputs and connected inputs are copied from the buses with one numpy take
        per bus; other variables (unconnected outputs included) are read when sampled, with one FMI get per
        component and type (status checked). String variables cannot be sampled.
        """
        views = {key: _view(bus) for key, bus in self.arrays.items()}
        copies: dict[str, tuple[list[int], list[int]]] = {}
        probes: dict[tuple[str, str], tuple[list[Variable], list[int]]] = {}
        for col, name in enumerate(names):
            cname, var = resolve(name)
            qualified = f"{cname}.{var.name}"
            if qualified in self.fresh:  # connected or prefetched: refreshed in the buses every step
                bus, i = self.out_index[qualified]
                src, dst = copies.setdefault(f"out_{bus}", ([], []))
            elif qualified in self.in_index:
                bus, i = self.in_index[qualified]
                src, dst = copies.setdefault(f"in_{bus}", ([], []))
            else:
                type_ = bus_type(var)
                if type_ is None:
                    raise KeyError(f"'{name}' is a {var.type} variable; only Real, Integer and Boolean variables can "
                                   f"be recorded")
                vars_, cols = probes.setdefault((cname, type_), ([], []))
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
            view = _view(block.values)[:block.n]
            plan_probes.append((slots[cname].instance, block, view, np.array(cols, dtype=np.intp)))

        def fill(row: np.ndarray) -> None:
            for view, src, dst in plan_copies:
                row[dst] = view[src]
            for inst, block, view, dst in plan_probes:
                status = inst.get(block)
                if status > WARNING:
                    t, n = now()
                    inst.check(status, f"fmi2Get{block.type} of {', '.join(block.names)} (recording)", t, n)
                row[dst] = view

        return fill

    def bus_rows(self, names: list[str], resolve: Callable[[str], tuple[str, Variable]]
                 ) -> tuple[list[tuple[int, ctypes.Array[Any], int]], int, np.ndarray] | None:
        """Raw-snapshot recording plan, when every one of ``names`` is a Real kept fresh in a bus (connected or
        prefetched output, connected input); else None (use :meth:`sampler`).

        Returns ``(segments, width, columns)``: copying each bus ``ctypes.memmove(row + offset, bus, nbytes)`` for
        ``(offset, bus, nbytes)`` in ``segments`` fills a float64 row of ``width`` values, and ``row[columns]`` are
        the values of ``names`` -- one memmove per bus and step, the column selection once per chunk.
        """
        src: list[tuple[str, int]] = []
        starts: dict[str, int] = {}
        for name in names:
            cname, var = resolve(name)
            qualified = f"{cname}.{var.name}"
            if qualified in self.fresh:
                bus, i = self.out_index[qualified]
                key = f"out_{bus}"
            elif qualified in self.in_index:
                bus, i = self.in_index[qualified]
                key = f"in_{bus}"
            else:
                return None
            if bus != "real" or var.type != "Real":
                return None
            starts.setdefault(key, 0)
            src.append((key, i))
        width = 0
        segments = []
        for key in starts:
            array = self.arrays[key]
            starts[key] = width
            segments.append((width * 8, array, ctypes.sizeof(array)))
            width += len(array)
        columns = np.array([starts[key] + i for key, i in src], dtype=np.intp)
        return segments, width, columns

    def value(self, qualified: str, var: Variable, outputs_fresh: bool) -> tuple[bool, Any]:
        """``(True, value)`` of ``qualified`` from the buses (an output only if ``outputs_fresh``: the run has not
        started, or the output is refreshed every step), else ``(False, None)``."""
        for index, kind in ((self.out_index, "out"), (self.in_index, "in")):
            if qualified in index and (kind == "in" or outputs_fresh):
                bus, i = index[qualified]
                value = self.arrays[f"{kind}_{bus}"][i]
                return True, (bool(value) if var.type == "Boolean" else value)
        return False, None
