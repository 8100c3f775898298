"""Validation of a :class:`~trailarm.cosim.ssp.model.System` against its FMUs, *before* anything runs.

:func:`validate_system` opens every component's FMU (its model description), checks connectors, connections and
units, and merges the parameter bindings into ``System.parameters``. :func:`check_name`, :func:`check_step` and
:func:`check_order` are the checks the reader, the writer and the master share. Every problem is an
:class:`~trailarm.cosim.ssp.model.SspError` that names the element and says how to fix it.
"""

from __future__ import annotations

import math
import unicodedata
from pathlib import Path

from ..fmi import FmuFormatError, read_model
from .bind import bind_parameter
from .model import MASTER_ANNOTATION, BoundComponent, Connection, Connector, SspError, System, suggest

_CAUSALITY_OF_KIND = {"input": "input", "output": "output", "parameter": "parameter",
                      "calculatedParameter": "calculatedParameter"}


def check_name(name: str, what: str, where: str) -> str:
    """Refuse a component or connector name that cannot be a CSV column or a ``component.variable`` key: empty,
    with leading/trailing blanks, or with a control character (line break, tab, NUL, ...). A comma or a quote is
    fine: the results CSV quotes such names (RFC 4180)."""
    if not name or name != name.strip():
        raise SspError(f"{where}: {what} name {name!r} is empty or has leading/trailing blanks; rename it")
    bad = [c for c in name if unicodedata.category(c).startswith("C")]
    if bad:
        raise SspError(f"{where}: {what} name {name!r} contains the control character {bad[0]!r}; it cannot be a CSV "
                       f"column header or a command-line name: rename it (letters, digits, '_' and '.')")
    return name


def check_step(value: float | None, where: str) -> float:
    """A communication step size: present, finite and > 0 s; raises SspError naming ``where`` otherwise."""
    if value is None:
        raise SspError(f"{where}: missing")
    if not (math.isfinite(value) and value > 0):
        raise SspError(f"{where}={value!r}: the step size must be a finite number > 0 s (e.g. 0.001)")
    return value


def validate_system(system: System) -> None:
    """Check the system against its FMUs and merge the parameter bindings into ``system.parameters``.

    Checks, each raising :class:`SspError` naming the element: FMU file missing / not FMI 2.0 / no CoSimulation / only
    one instance per process but shared; connector not a variable of the FMU, kind not matching the causality, type
    not matching the variable type; connection naming an unknown component or undeclared connector, running from an
    input or into an output, between different types, with a transformation on a non-Real signal, or between units
    that cannot be converted; an input fed twice; a binding naming an unknown component or variable (with close-name
    suggestions), a variable that cannot be set, or a value of the wrong type; an order naming unknown components.
    """
    where = str(system.source) if system.source else system.name
    if not system.components:
        raise SspError(f"{where}: system '{system.name}' has no components; add ssd:Component elements (FMUs) to "
                       f"its ssd:Elements")
    users: dict[Path, list[str]] = {}
    for comp in system.components.values():
        cwhere = f"{where}: component '{comp.name}'"
        if comp.path is None or not comp.path.is_file():
            raise SspError(f"{cwhere}: FMU file {comp.source!r} not found (resolved to {comp.path}); build the FMU or "
                           f"fix the component's source attribute (relative to the SSD)")
        try:
            comp.model = read_model(comp.path)
        except FmuFormatError as exc:
            raise SspError(f"{cwhere} (source {comp.source!r}): {exc}") from None
        users.setdefault(comp.path, []).append(comp.name)
        bound = comp.bound()
        for con in comp.connectors.values():
            _check_connector(bound, con, cwhere)
    components = system.bound()
    for path, names in users.items():
        if len(names) > 1 and components[names[0]].model.only_one_per_process:
            raise SspError(f"{where}: components {', '.join(names)} share {path.name}, which declares "
                           f"canBeInstantiatedOnlyOncePerProcess=\"true\"; give each component its own FMU copy")

    fed: dict[str, list[Connection]] = {}
    for i, conn in enumerate(system.connections, 1):
        _check_connection(system, components, conn, f"{where}: connection {i} ({conn})")
        fed.setdefault(conn.end, []).append(conn)
    for end, conns in fed.items():
        if len(conns) > 1:
            raise SspError(f"{where}: input '{end}' is fed by {len(conns)} connections ("
                           f"{'; '.join(str(c) for c in conns)}); an input accepts at most one connection")

    system.parameters, system.parameter_origins = {}, {}
    for comp in system.components.values():
        for binding in comp.bindings:
            for pname, pv in binding.values.items():
                bind_parameter(system, comp.name, binding.prefix + pname, pv, f"{where}: component '{comp.name}' "
                               f"binding {binding.origin}: parameter {pname!r}", binding.origin)
    for binding in system.bindings:
        for pname, pv in binding.values.items():
            pwhere = f"{where}: system binding {binding.origin}: parameter {pname!r}"
            try:
                cname, var = system.component_of(binding.prefix + pname)
            except SspError as exc:
                raise SspError(f"{pwhere}: {exc}") from None
            bind_parameter(system, cname, var, pv, pwhere, f"system {binding.origin}")

    if system.order is not None:
        check_order(system, system.order, f"{where}: annotation {MASTER_ANNOTATION!r} order")


def check_order(system: System, order: list[str], where: str) -> list[str]:
    """Validate a Gauss-Seidel base order; components it leaves out are appended in SSD order."""
    seen = set()
    for name in order:
        if name not in system.components:
            raise SspError(f"{where}: {name!r} is not a component (components: {', '.join(system.components)})"
                           f"{suggest(name, system.components)}")
        if name in seen:
            raise SspError(f"{where}: component {name!r} is listed twice")
        seen.add(name)
    return list(order) + [n for n in system.components if n not in seen]


def _check_connector(comp: BoundComponent, con: Connector, where: str) -> None:
    model = comp.model
    var = model.variables.get(con.name)
    if var is None:
        raise SspError(f"{where} ({comp.source}): connector {con.name!r} is not a variable of the FMU "
                       f"{model.model_name}{suggest(con.name, model.variables)} (FMU variables: "
                       f"{', '.join(list(model.variables)[:12])}{', ...' if len(model.variables) > 12 else ''})")
    if _CAUSALITY_OF_KIND[con.kind] != var.causality:
        raise SspError(f"{where}: connector {con.name!r} has kind {con.kind!r} but FMU variable {con.name!r} of "
                       f"{model.model_name} has causality {var.causality!r}; set kind=\"{var.causality}\"")
    if con.type is None:
        con.type = var.type if var.type != "Enumeration" else "Integer"
    elif con.type != (var.type if var.type != "Enumeration" else "Integer"):
        raise SspError(f"{where}: connector {con.name!r} is ssc:{con.type} but FMU variable {con.name!r} of "
                       f"{model.model_name} is {var.type}; write <ssc:{var.type}/>")
    if con.unit is None and var.type == "Real":
        con.unit = var.unit


def _check_connection(system: System, components: dict[str, BoundComponent], conn: Connection, where: str) -> None:
    ends = []
    for role, element, connector in (("start", conn.start_element, conn.start_connector),
                                     ("end", conn.end_element, conn.end_connector)):
        comp = components.get(element)
        if comp is None:
            names = ", ".join(system.components) or "none"
            raise SspError(f"{where}: {role}Element {element!r} is not a component of system '{system.name}' "
                           f"(components: {names}){suggest(element, system.components)}")
        con = comp.connectors.get(connector)
        if con is None:
            var = comp.model.variables.get(connector)
            fix = (f"declare it: <ssd:Connector name=\"{connector}\" kind=\"{var.causality}\"><ssc:{var.type}/>"
                   f"</ssd:Connector>" if var is not None else
                   f"the FMU has no such variable{suggest(connector, comp.model.variables)}")
            raise SspError(f"{where}: component '{element}' declares no connector {connector!r}; {fix}")
        ends.append(con)
    src, dst = ends
    if src.kind == "input" or dst.kind == "output":
        swap = " (startElement/startConnector and endElement/endConnector look swapped)" if (
            src.kind == "input" and dst.kind == "output") else ""
        raise SspError(f"{where}: wrong direction: a connection runs from an output to an input, but it starts at "
                       f"{src.kind} '{conn.start}' and ends at {dst.kind} '{conn.end}'{swap}")
    if (src.kind, dst.kind) != ("output", "input"):
        raise SspError(f"{where}: a {src.kind} -> {dst.kind} connection is not supported by this master (only "
                       f"output -> input); set parameters with a parameter binding instead")
    if src.type != dst.type:
        raise SspError(f"{where}: type mismatch: '{conn.start}' is {src.type} but '{conn.end}' is {dst.type}")
    if src.type == "String":
        raise SspError(f"{where}: String connections are not supported by this master")
    if conn.has_transformation and src.type != "Real":
        raise SspError(f"{where}: a LinearTransformation needs Real connectors, not {src.type}")
    conn.gain, conn.bias = conn.factor, conn.offset
    if src.type == "Real" and src.unit and dst.unit and src.unit != dst.unit and not conn.suppress_unit_conversion:
        us, ud = system.units.get(src.unit), system.units.get(dst.unit)
        if us is None or ud is None:
            missing = src.unit if us is None else dst.unit
            raise SspError(f"{where}: units differ ('{conn.start}' in {src.unit!r}, '{conn.end}' in {dst.unit!r}) and "
                           f"unit {missing!r} is not defined in ssd:Units; define both units or set "
                           f"suppressUnitConversion=\"true\"")
        if {k: v for k, v in us.exponents.items() if v} != {k: v for k, v in ud.exponents.items() if v}:
            raise SspError(f"{where}: units {src.unit!r} and {dst.unit!r} are not commensurable (different SI "
                           f"base-unit exponents)")
        # SSP: convert to the target unit first, then apply the linear transformation
        a = us.factor / ud.factor
        b = (us.offset - ud.offset) / ud.factor
        conn.gain, conn.bias = conn.factor * a, conn.factor * b + conn.offset
