"""Reading SSP systems: unpack an ``.ssp`` archive, parse its ``SystemStructure.ssd`` and ``.ssv`` parameter sets into
a :class:`~trailarm.cosim.ssp.model.System` (fmi-notes §3.2).

:func:`load_system` reads an ``.ssp`` archive, an unpacked SSP folder or an ``.ssd`` file and validates it against the
FMUs it references (:func:`~trailarm.cosim.ssp.validate.validate_system`). An archive is unpacked into a private
temporary folder, and only the SSD and the files it references are extracted; every reference must resolve inside
the package unless the caller allows external ones. Unsupported SSP features are refused with a clear
:class:`~trailarm.cosim.ssp.model.SspError`, never silently ignored (the supported subset: :mod:`trailarm.cosim.ssp`).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any, overload
from urllib.parse import unquote, urlparse

from lxml import etree

from ..archive import DEFAULT_LIMITS, ArchiveError, Limits, TempDir, member_name, open_zip, read_member, safe_extract
from .bind import parse_literal
from .model import (
    ALGORITHMS,
    BASE_UNITS,
    FMU_TYPE,
    KINDS,
    MASTER_ANNOTATION,
    OSP_ANNOTATION,
    PARAMETER_SET_TYPE,
    SSC,
    SSC_NS,
    SSD,
    SSD_NS,
    SSV,
    SSV_NS,
    TYPES,
    Component,
    Connection,
    Connector,
    ParameterBinding,
    ParameterValue,
    SspError,
    System,
    Unit,
)
from .validate import check_name, check_step, validate_system


def _local(el: Any) -> str:
    return str(etree.QName(el).localname)


@overload
def _float_attr(el: Any, attr: str, where: str, default: float) -> float: ...


@overload
def _float_attr(el: Any, attr: str, where: str, default: None = None) -> float | None: ...


def _float_attr(el: Any, attr: str, where: str, default: float | None = None) -> float | None:
    text = el.get(attr)
    if text is None:
        return default
    try:
        return float(text)
    except ValueError:
        raise SspError(f"{where}: attribute {attr}={text!r} is not a number") from None


def _parse_xml(data: bytes, where: str) -> Any:
    """Parse SSD/SSV bytes without resolving entities or touching the network; SspError naming ``where``."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_blank_text=False)
    try:
        return etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise SspError(f"{where}: invalid XML: {exc}") from None


@dataclass
class _Ctx:
    """Where references are resolved and confined while reading one SSD."""

    base: Path  # the SSD's folder
    root: Path  # every referenced file must resolve inside this folder ...
    allow_external: bool = False  # ... unless the user allows external references
    package: str = ""  # how to name the package in messages


def _resolve(ctx: _Ctx, uri: str, where: str) -> Path:
    parsed = urlparse(uri)
    if parsed.scheme == "file":
        path = Path(unquote(parsed.path)).resolve()
    elif parsed.scheme and len(parsed.scheme) > 1:  # (a one-letter "scheme" is a Windows drive)
        raise SspError(f"{where}: URI scheme {parsed.scheme!r} of {uri!r} is not supported; use a path relative to "
                       f"the SSD")
    else:
        path = (ctx.base / unquote(uri)).resolve()
    root = ctx.root.resolve()
    if not ctx.allow_external and path != root and root not in path.parents:
        raise SspError(f"{where}: {uri!r} resolves to {path}, outside the package {ctx.package or root}; an SSP may "
                       f"reference only its own files: put the file into the package (path relative to the SSD), or "
                       f"pass --allow-external (load_system(allow_external=True)) if you trust this SSP")
    return path


def load_system(path: str | Path, validate: bool = True, allow_external: bool = False,
                limits: Limits = DEFAULT_LIMITS, keep_temp: bool = False) -> System:
    """Load an SSP system from an ``.ssp`` archive, an unpacked SSP folder or a ``SystemStructure.ssd`` path.

    Parameters
    ----------
    path : the ``.ssp`` file, the folder holding ``SystemStructure.ssd``, or an ``.ssd`` file.
    validate : check the system against its FMUs (default). Without it, FMU files are not even opened.
    allow_external : allow references (FMUs, ``.ssv``) that resolve outside the package (the unpacked archive, or
        the SSD's folder). Off by default: an SSP from someone else must not read or load arbitrary local files.
    limits : extraction budget of an ``.ssp`` archive (:class:`~cosim.archive.Limits`).
    keep_temp : do not remove the unpacked archive when the System is collected (``close()`` still decides).

    An ``.ssp`` is unpacked into a private temporary folder (mode 0700), and only ``SystemStructure.ssd`` and the
    files it references are extracted. The folder is removed by :meth:`System.close` (and on any error here).

    Raises
    ------
    SspError
        for a broken archive, invalid XML, unsupported SSP features, references outside the package and every
        validation failure (see :func:`validate_system`).
    """
    path = Path(path)
    workdir = None
    if path.is_dir():
        ssd = path / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SspError(f"{path}: folder has no SystemStructure.ssd (an SSP folder must hold it at its root)")
    elif not path.exists():
        raise SspError(f"{path}: no such file or folder")
    elif path.suffix.lower() == ".ssd":
        ssd = path
    elif not path.is_file():
        raise SspError(f"{path}: not a regular file; pass an .ssp file, an SSP folder or an .ssd")
    else:
        workdir, ssd = _unpack(path, limits, allow_external)
    try:
        ctx = _Ctx(base=ssd.parent, root=ssd.parent, allow_external=allow_external,
                   package=str(path) if workdir is not None else str(ssd.parent))
        system = _read_ssd(ssd, ctx)
        system.source = path
        system.attach_package(workdir, ssd.parent)
        if workdir is not None and keep_temp:
            workdir.keep()
        if validate:
            validate_system(system)
    except BaseException:
        if workdir is not None and not keep_temp:
            workdir.cleanup()
        raise
    return system


def _references(root, where: str) -> list[str]:
    """Every ``source`` an SSD references (components and parameter bindings), as written."""
    refs = []
    for el in root.iter(f"{SSD}Component", f"{SSD}ParameterBinding"):
        if el.get("source"):
            refs.append(el.get("source"))
    return refs


def _unpack(path: Path, limits: Limits, allow_external: bool) -> tuple[TempDir, Path]:
    """Unpack ``SystemStructure.ssd`` and the members it references into a private temporary folder."""
    try:
        if not zipfile.is_zipfile(path):
            raise SspError(f"{path}: not an SSP package (not a ZIP archive); pass an .ssp file, an SSP folder or an "
                           f".ssd")
    except OSError as exc:
        raise SspError(f"{path}: cannot read: {exc.strerror or exc}") from None
    workdir: TempDir | None = None
    try:
        with open_zip(path, limits) as zf:
            names = {member_name(n, path) for n in zf.namelist()}
            if "SystemStructure.ssd" not in names:
                listed = sorted(names)
                raise SspError(f"{path}: the archive has no SystemStructure.ssd at its root (entries: "
                               f"{', '.join(listed[:8])}{', ...' if len(listed) > 8 else ''})")
            data = read_member(zf, "SystemStructure.ssd", limits.max_ssd_bytes, path)
            wanted = ["SystemStructure.ssd"]
            for ref in _references(_parse_xml(data, f"{path}!/SystemStructure.ssd"), str(path)):
                parsed = urlparse(ref)
                if parsed.scheme:  # file: URIs and others are checked (and refused) by _resolve later
                    continue
                pure = PurePosixPath(unquote(ref))
                parts: list[str] = []
                for part in pure.parts:
                    if part == "..":
                        if not parts:
                            break  # leaves the package: refused (or allowed) by _resolve later
                        parts.pop()
                    elif part not in (".", ""):
                        parts.append(part)
                else:
                    if parts:
                        wanted.append("/".join(parts))
            workdir = TempDir("cosim_ssp_")
            safe_extract(zf, workdir.path, path, wanted, limits)
            return workdir, workdir.path / "SystemStructure.ssd"
    except ArchiveError as exc:
        if workdir is not None:
            workdir.cleanup()
        raise SspError(str(exc)) from None
    except BaseException:
        if workdir is not None:
            workdir.cleanup()
        raise


def _read_ssd(ssd: Path, ctx: _Ctx) -> System:
    where = str(ssd) if not ctx.package.endswith(".ssp") else f"{ctx.package}!/SystemStructure.ssd"
    root = _parse_xml(ssd.read_bytes(), where)
    if root.tag != f"{SSD}SystemStructureDescription":
        raise SspError(f"{where}: root element is {root.tag!r}; expected ssd:SystemStructureDescription in namespace "
                       f"{SSD_NS}")
    version = root.get("version")
    if version is None or version.split(".")[0] not in ("1", "2"):
        raise SspError(f"{where}: SSD version {version!r} is not supported (write version=\"1.0\")")
    sys_el = root.find(f"{SSD}System")
    if sys_el is None:
        raise SspError(f"{where}: no ssd:System element")
    system = System(name=root.get("name") or sys_el.get("name") or ssd.stem,
                    description=sys_el.get("description") or "")

    for el in sys_el.iterfind(f"{SSD}Connectors/{SSD}Connector"):
        raise SspError(f"{where}: system connector {el.get('name')!r}: system-level connectors are not supported; "
                       f"connect the components directly")
    system.bindings = _read_bindings(sys_el, ctx, f"{where}: system '{sys_el.get('name')}'")

    elements = sys_el.find(f"{SSD}Elements")
    for el in (elements if elements is not None else []):
        if not isinstance(el.tag, str):
            continue
        kind = _local(el)
        if kind != "Component" or etree.QName(el).namespace != SSD_NS:
            raise SspError(f"{where}: element <{kind} name={el.get('name')!r}> is not supported: only ssd:Component "
                           f"elements (FMUs) at the top level, no nested systems or signal dictionaries")
        comp = _read_component(el, ctx, where)
        if comp.name in system.components:
            raise SspError(f"{where}: two components are named {comp.name!r}; component names must be unique")
        system.components[comp.name] = comp

    for i, el in enumerate(sys_el.iterfind(f"{SSD}Connections/{SSD}Connection"), 1):
        system.connections.append(_read_connection(el, i, where))

    for unit_el in root.iterfind(f"{SSD}Units/{SSC}Unit"):
        system.units[unit_el.get("name")] = _read_unit(unit_el, where)

    de = root.find(f"{SSD}DefaultExperiment")
    if de is not None:
        system.start_time = _float_attr(de, "startTime", f"{where}: ssd:DefaultExperiment", 0.0)
        system.stop_time = _float_attr(de, "stopTime", f"{where}: ssd:DefaultExperiment", None)
        if system.stop_time is not None and not system.stop_time > system.start_time:
            raise SspError(f"{where}: ssd:DefaultExperiment stopTime={system.stop_time!r} must be greater than "
                           f"startTime={system.start_time!r}")
    _read_annotations(system, root, sys_el, de, where)
    return system


def _read_component(el, ctx: _Ctx, where: str) -> Component:
    name = el.get("name")
    source = el.get("source")
    if not name or not source:
        raise SspError(f"{where}: ssd:Component needs 'name' and 'source' attributes (got name={name!r}, "
                       f"source={source!r})")
    check_name(name, "component", where)
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        raise SspError(f"{where}: component '{name}' has type {ctype!r}; only FMUs ({FMU_TYPE}) are supported")
    impl = el.get("implementation", "any")
    if impl == "ModelExchange":
        raise SspError(f"{where}: component '{name}' asks for implementation='ModelExchange'; this master runs FMUs "
                       f"as CoSimulation (use implementation='CoSimulation' or omit it)")
    comp = Component(name=name, source=source, path=_resolve(ctx, source, f"{where}: component '{name}'"),
                     implementation=impl)
    for c in el.iterfind(f"{SSD}Connectors/{SSD}Connector"):
        cname, kind = c.get("name"), c.get("kind")
        cwhere = f"{where}: component '{name}' connector {cname!r}"
        if not cname:
            raise SspError(f"{where}: component '{name}' has a connector without a name")
        check_name(cname, "connector", f"{where}: component '{name}'")
        if kind not in KINDS:
            raise SspError(f"{cwhere}: kind {kind!r} is not one of {', '.join(KINDS)}")
        ctype_, unit = None, None
        for child in c:
            if isinstance(child.tag, str) and etree.QName(child).namespace == SSC_NS:
                local = _local(child)
                if local in TYPES:
                    ctype_, unit = local, child.get("unit")
                elif local in ("Enumeration", "Binary"):
                    raise SspError(f"{cwhere}: ssc:{local} connectors are not supported")
        if cname in comp.connectors:
            raise SspError(f"{cwhere}: declared twice")
        comp.connectors[cname] = Connector(cname, kind, ctype_, unit)
    comp.bindings = _read_bindings(el, ctx, f"{where}: component '{name}'")
    return comp


def _read_connection(el, i: int, where: str) -> Connection:
    attrs = {k: el.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector")}
    text = f"{attrs['startElement']}.{attrs['startConnector']} -> {attrs['endElement']}.{attrs['endConnector']}"
    cwhere = f"{where}: connection {i} ({text})"
    if not attrs["startElement"] or not attrs["endElement"]:
        raise SspError(f"{cwhere}: connections to system connectors (no startElement/endElement) are not supported")
    if not attrs["startConnector"] or not attrs["endConnector"]:
        raise SspError(f"{cwhere}: startConnector and endConnector are required")
    conn = Connection(attrs["startElement"], attrs["startConnector"], attrs["endElement"], attrs["endConnector"])
    conn.suppress_unit_conversion = (el.get("suppressUnitConversion", "false").lower() in ("true", "1"))
    for child in el:
        if not isinstance(child.tag, str):
            continue
        local, ns = _local(child), etree.QName(child).namespace
        if local == "LinearTransformation" and ns in (SSC_NS, SSD_NS):
            conn.factor = _float_attr(child, "factor", f"{cwhere}: LinearTransformation", 1.0)
            conn.offset = _float_attr(child, "offset", f"{cwhere}: LinearTransformation", 0.0)
        elif local.endswith("MappingTransformation"):
            raise SspError(f"{cwhere}: {local} is not supported; only LinearTransformation")
    conn.gain, conn.bias = conn.factor, conn.offset
    return conn


def _read_unit(el, where: str) -> Unit:
    name = el.get("name")
    bu = el.find(f"{SSC}BaseUnit")
    unit = Unit(name=name)
    if bu is not None:
        uwhere = f"{where}: ssc:Unit {name!r}"
        for k in BASE_UNITS:
            if bu.get(k) is not None:
                try:
                    unit.exponents[k] = int(bu.get(k))
                except ValueError:
                    raise SspError(f"{uwhere}: BaseUnit {k}={bu.get(k)!r} is not an integer") from None
        unit.factor = _float_attr(bu, "factor", uwhere, 1.0)
        unit.offset = _float_attr(bu, "offset", uwhere, 0.0)
    return unit


def _read_parameter_set(ps, where: str) -> tuple[str | None, dict[str, ParameterValue]]:
    values: dict[str, ParameterValue] = {}
    if ps.tag != f"{SSV}ParameterSet":
        raise SspError(f"{where}: expected ssv:ParameterSet (namespace {SSV_NS}), found {ps.tag!r}")
    for p in ps.iterfind(f"{SSV}Parameters/{SSV}Parameter"):
        pname = p.get("name")
        pwhere = f"{where}: parameter {pname!r}"
        typed = [c for c in p if isinstance(c.tag, str) and etree.QName(c).namespace == SSV_NS]
        if not pname or len(typed) != 1:
            raise SspError(f"{pwhere}: needs a name and exactly one ssv:Real/Integer/Boolean/String child")
        type_ = _local(typed[0])
        values[pname] = ParameterValue(parse_literal(type_, typed[0].get("value"), pwhere), type_,
                                       typed[0].get("unit"))
    return ps.get("name"), values


def _read_bindings(el, ctx: _Ctx, where: str) -> list[ParameterBinding]:
    out = []
    for b in el.iterfind(f"{SSD}ParameterBindings/{SSD}ParameterBinding"):
        btype = b.get("type", PARAMETER_SET_TYPE)
        source = b.get("source")
        bwhere = f"{where} parameter binding" + (f" {source!r}" if source else "")
        if btype != PARAMETER_SET_TYPE:
            raise SspError(f"{bwhere}: type {btype!r} is not supported (only {PARAMETER_SET_TYPE})")
        if b.get("sourceBase", "SSD") != "SSD":
            raise SspError(f"{bwhere}: sourceBase={b.get('sourceBase')!r} is not supported; put the .ssv in the SSP "
                           f"and give its path relative to the SSD")
        if b.find(f"{SSD}ParameterMapping") is not None:
            raise SspError(f"{bwhere}: ssd:ParameterMapping is not supported; name the parameters as the FMU does")
        inline = b.find(f"{SSD}ParameterValues")
        binding = ParameterBinding(source=source, prefix=b.get("prefix", ""))
        if source and inline is not None:
            raise SspError(f"{bwhere}: has both a source and inline ssd:ParameterValues; use one")
        if source:
            file = _resolve(ctx, source, bwhere)
            if not file.is_file():
                raise SspError(f"{bwhere}: parameter file {source} not found in the package (resolved to {file})")
            try:
                data = file.read_bytes()
            except OSError as exc:
                raise SspError(f"{bwhere}: cannot read {file}: {exc.strerror or exc}") from None
            binding.name, binding.values = _read_parameter_set(_parse_xml(data, source), source)
        elif inline is not None:
            sets = [c for c in inline if isinstance(c.tag, str)]
            if len(sets) != 1:
                raise SspError(f"{bwhere}: ssd:ParameterValues must hold exactly one ssv:ParameterSet")
            binding.name, binding.values = _read_parameter_set(sets[0], f"{where} inline parameter set")
        else:
            raise SspError(f"{bwhere}: neither a source nor inline ssd:ParameterValues")
        out.append(binding)
    return out


def _annotations(*owners):
    for owner in owners:
        if owner is None:
            continue
        yield from owner.iterfind(f"{SSD}Annotations/{SSC}Annotation")


def _read_annotations(system: System, root, sys_el, de, where: str) -> None:
    osp_step = master_el = None
    for a in _annotations(de, root, sys_el):
        if a.get("type") == OSP_ANNOTATION and osp_step is None:
            for el in a.iter():
                if isinstance(el.tag, str) and _local(el) == "FixedStepAlgorithm":
                    osp_step = (el, f"{where}: OSP annotation osp:FixedStepAlgorithm")
                    break
        elif a.get("type") == MASTER_ANNOTATION and master_el is None:
            children = [c for c in a if isinstance(c.tag, str)]
            if len(children) != 1:
                raise SspError(f"{where}: annotation {MASTER_ANNOTATION!r} must hold exactly one element carrying "
                               f"stepSize/algorithm/order attributes")
            master_el = children[0]
    if osp_step is not None:
        el, awhere = osp_step
        system.step_size = check_step(_float_attr(el, "baseStepSize", awhere), awhere + " baseStepSize")
        system.step_origin = "OSP annotation"
    if master_el is not None:
        awhere = f"{where}: annotation {MASTER_ANNOTATION!r}"
        step = _float_attr(master_el, "stepSize", awhere)
        if step is not None:
            system.step_size = check_step(step, awhere + " stepSize")
            system.step_origin = f"{MASTER_ANNOTATION} annotation"
        algo = master_el.get("algorithm")
        if algo is not None:
            if algo not in ALGORITHMS:
                raise SspError(f"{awhere}: algorithm={algo!r} is not one of {', '.join(ALGORITHMS)}")
            system.algorithm = algo
        order = master_el.get("order")
        if order is not None:
            system.order = [n for n in order.replace(",", " ").split() if n]
