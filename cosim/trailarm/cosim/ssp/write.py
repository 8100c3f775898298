"""Writing SSP packages and parameter sets (fmi-notes §3.3, §6).

:func:`write_ssp` writes packages in the subset that both ``fmpy.ssp.ssd.read_ssd`` and libcosim accept: ``ssd:``/
``ssc:``/``ssv:``/``osp:`` prefixes, version 1.0, typed connectors, only connected inputs, the OSP step annotation
(:func:`ssd_xml`); :func:`ssv_xml` writes an ``.ssv`` parameter set. An ``.ssp`` file is replaced atomically.
"""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Mapping
from pathlib import Path, PurePosixPath
from typing import Any

from lxml import etree

from .bind import format_literal, ssv_type
from .model import (
    FMU_TYPE,
    MASTER_ANNOTATION,
    MASTER_NS,
    OSP_ANNOTATION,
    OSP_NS,
    SSC,
    SSC_NS,
    SSD,
    SSD_NS,
    SSV,
    SSV_NS,
    ParameterBinding,
    ParameterValue,
    SspError,
    System,
)
from .validate import check_step


def _parameter_set(parent, values: Mapping[str, Any], name: str | None):
    attrs = {"version": "1.0", "name": name or "parameters"}
    if parent is None:
        ps = etree.Element(f"{SSV}ParameterSet", nsmap={"ssv": SSV_NS}, **attrs)
    else:
        ps = etree.SubElement(parent, f"{SSV}ParameterSet", **attrs)
    params = etree.SubElement(ps, f"{SSV}Parameters")
    for pname, value in values.items():
        pv = value if isinstance(value, ParameterValue) else ParameterValue(value, ssv_type(value))
        p = etree.SubElement(params, f"{SSV}Parameter", name=pname)
        attrs = {"value": format_literal(pv.value, pv.type)}
        if pv.unit and pv.type == "Real":
            attrs["unit"] = pv.unit
        etree.SubElement(p, f"{SSV}{pv.type}", **attrs)
    return ps


def ssv_xml(values: Mapping[str, Any], name: str = "parameters") -> bytes:
    """An ``.ssv`` parameter set; values are Python floats/ints/bools/strs or :class:`ParameterValue`."""
    root = _parameter_set(None, values, name)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _bindings_xml(parent, bindings: list[ParameterBinding]) -> None:
    if not bindings:
        return
    pbs = etree.SubElement(parent, f"{SSD}ParameterBindings")
    for b in bindings:
        attrs = {}
        if b.source:
            attrs["source"] = b.source
        if b.prefix:
            attrs["prefix"] = b.prefix
        pb = etree.SubElement(pbs, f"{SSD}ParameterBinding", **attrs)
        if not b.source:
            pv = etree.SubElement(pb, f"{SSD}ParameterValues")
            _parameter_set(pv, b.values, b.name)


def ssd_xml(system: System) -> bytes:
    """Serialize a :class:`System` to an SSD in the subset FMPy's ``read_ssd`` and libcosim both accept (§3.3).

    ``ssd:``/``ssc:``/``ssv:``/``osp:`` prefixes, version 1.0, typed connectors, component sources as given (write
    them without ``./``), bindings as on the components/system (file ``source`` or inline values), ``ssd:Units``,
    ``ssd:DefaultExperiment`` with the OSP step annotation and, if ``algorithm`` or ``order`` is set, the project
    annotation.
    """
    nsmap = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS}
    root = etree.Element(f"{SSD}SystemStructureDescription", nsmap=nsmap, version="1.0", name=system.name)
    sys_attrs = {"name": system.name}
    if system.description:
        sys_attrs["description"] = system.description
    sys_el = etree.SubElement(root, f"{SSD}System", **sys_attrs)
    _bindings_xml(sys_el, system.bindings)
    elements = etree.SubElement(sys_el, f"{SSD}Elements")
    for comp in system.components.values():
        attrs = {"name": comp.name, "type": FMU_TYPE, "source": comp.source}
        if comp.implementation != "any":
            attrs["implementation"] = comp.implementation
        cel = etree.SubElement(elements, f"{SSD}Component", **attrs)
        if comp.connectors:
            cons = etree.SubElement(cel, f"{SSD}Connectors")
            for con in comp.connectors.values():
                c = etree.SubElement(cons, f"{SSD}Connector", name=con.name, kind=con.kind)
                tattrs = {"unit": con.unit} if con.unit and (con.type or "Real") == "Real" else {}
                etree.SubElement(c, f"{SSC}{con.type or 'Real'}", **tattrs)
        _bindings_xml(cel, comp.bindings)
    if system.connections:
        conns = etree.SubElement(sys_el, f"{SSD}Connections")
        for conn in system.connections:
            c = etree.SubElement(conns, f"{SSD}Connection", startElement=conn.start_element,
                                 startConnector=conn.start_connector, endElement=conn.end_element,
                                 endConnector=conn.end_connector)
            if conn.suppress_unit_conversion:
                c.set("suppressUnitConversion", "true")
            if conn.has_transformation:
                etree.SubElement(c, f"{SSC}LinearTransformation", factor=repr(float(conn.factor)),
                                 offset=repr(float(conn.offset)))
    if system.units:
        units = etree.SubElement(root, f"{SSD}Units")
        for unit in system.units.values():
            u = etree.SubElement(units, f"{SSC}Unit", name=unit.name)
            battrs = {k: str(v) for k, v in unit.exponents.items() if v}
            if unit.factor != 1.0:
                battrs["factor"] = repr(unit.factor)
            if unit.offset != 0.0:
                battrs["offset"] = repr(unit.offset)
            etree.SubElement(u, f"{SSC}BaseUnit", **battrs)
    de_attrs = {"startTime": repr(float(system.start_time))}
    if system.stop_time is not None:
        de_attrs["stopTime"] = repr(float(system.stop_time))
    de = etree.SubElement(root, f"{SSD}DefaultExperiment", **de_attrs)
    if system.step_size is not None or system.algorithm or system.order:
        anns = etree.SubElement(de, f"{SSD}Annotations")
        if system.step_size is not None:
            a = etree.SubElement(anns, f"{SSC}Annotation", type=OSP_ANNOTATION)
            alg = etree.SubElement(a, f"{{{OSP_NS}}}Algorithm")
            etree.SubElement(alg, f"{{{OSP_NS}}}FixedStepAlgorithm", baseStepSize=repr(float(system.step_size)))
        if system.algorithm or system.order:
            a = etree.SubElement(anns, f"{SSC}Annotation", type=MASTER_ANNOTATION)
            mattrs = {}
            if system.step_size is not None:
                mattrs["stepSize"] = repr(float(system.step_size))
            if system.algorithm:
                mattrs["algorithm"] = system.algorithm
            if system.order:
                mattrs["order"] = " ".join(system.order)
            etree.SubElement(a, f"{{{MASTER_NS}}}Master", nsmap={"tam": MASTER_NS}, **mattrs)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _check_writable(system: System, arcnames: set[str]) -> None:
    """The compatibility subset of fmi-notes §6 (read_ssd + libcosim), checked on a System before writing it."""
    if system.step_size is None:
        raise SspError(f"system '{system.name}': no step size; libcosim needs the OSP step annotation (set step_size)")
    check_step(system.step_size, f"system '{system.name}' step_size")
    connected = {c.end for c in system.connections}
    for comp in system.components.values():
        if comp.source.startswith("./") or comp.source.startswith("/"):
            raise SspError(f"component '{comp.name}': source {comp.source!r} must be a relative path without './' "
                           f"(fmpy's read_ssd looks it up as a literal ZIP entry)")
        if comp.source not in arcnames:
            raise SspError(f"component '{comp.name}': source {comp.source!r} is not among the resources written "
                           f"({', '.join(sorted(arcnames)) or 'none'})")
        for con in comp.connectors.values():
            if con.type is None:
                raise SspError(f"component '{comp.name}' connector {con.name!r}: give it a type (libcosim needs one)")
            if con.kind == "input" and f"{comp.name}.{con.name}" not in connected:
                raise SspError(f"component '{comp.name}': input connector {con.name!r} is declared but not "
                               f"connected; declare only connected inputs (fmi-notes §2.4)")
        for b in comp.bindings:
            if b.source and b.source not in arcnames:
                raise SspError(f"component '{comp.name}': parameter file {b.source!r} is not among the resources")
    for b in system.bindings:
        if b.source and b.source not in arcnames:
            raise SspError(f"system '{system.name}': parameter file {b.source!r} is not among the resources")


def write_ssp(path: str | Path, ssd: System | str | bytes | etree._Element,
              resources: Mapping[str, str | Path | bytes] | None = None) -> Path:
    """Write an SSP package (ZIP, deflate) with ``SystemStructure.ssd`` at its root.

    Parameters
    ----------
    path : the ``.ssp`` file to write (replaced atomically), or an existing/new *folder* if it has no ``.ssp``
        suffix (then an unpacked SSP folder is written).
    ssd : a :class:`System` (serialized by :func:`ssd_xml` after checking the §6 compatibility subset), or the SSD
        XML text/bytes/element to write as is.
    resources : archive name (e.g. ``"resources/Plant.fmu"``) -> file path, or bytes content (e.g. from
        :func:`ssv_xml`). Names must be relative, without ``./`` or ``..``.

    Returns
    -------
    The path written.
    """
    path = Path(path)
    resources = dict(resources or {})
    for arcname in resources:
        pure = PurePosixPath(arcname)
        if arcname.startswith("./") or pure.is_absolute() or ".." in pure.parts or arcname == "SystemStructure.ssd":
            raise SspError(f"resource name {arcname!r} must be a relative path without './' or '..' (and not the SSD)")
    if isinstance(ssd, System):
        _check_writable(ssd, set(resources))
        data = ssd_xml(ssd)
    elif isinstance(ssd, etree._Element):
        data = etree.tostring(ssd, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    else:
        data = ssd.encode("utf-8") if isinstance(ssd, str) else bytes(ssd)

    def content(value):
        return value if isinstance(value, bytes | bytearray) else Path(value).read_bytes()

    if path.suffix.lower() != ".ssp":
        path.mkdir(parents=True, exist_ok=True)
        (path / "SystemStructure.ssd").write_bytes(data)
        for arcname, value in resources.items():
            dest = path / arcname
            dest.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(value, bytes | bytearray):
                dest.write_bytes(value)
            else:
                shutil.copyfile(value, dest)
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    with zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", data)
        for arcname, value in resources.items():
            zf.writestr(arcname, content(value))
    partial.replace(path)
    return path
