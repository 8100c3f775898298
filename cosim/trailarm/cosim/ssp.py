"""SSP 1.0 system structures: load, validate, describe and write (fmi-notes §3.2, §3.3, §6).

:func:`load_system` reads an ``.ssp`` archive, an unpacked SSP folder or an ``.ssd`` file into a :class:`System` and
validates it against the FMUs it references *before* anything runs. Every problem is an :class:`SspError` whose
message names the file or element and says how to fix it.

Supported subset (everything else is refused with a clear message rather than silently ignored):

* one ``ssd:System`` of ``ssd:Component`` elements of type ``application/x-fmu-sharedlibrary`` (FMI 2.0
  co-simulation FMUs; several components may share one FMU); no nested systems, signal dictionaries or system
  connectors;
* typed connectors (``ssc:Real``/``ssc:Integer``/``ssc:Boolean``/``ssc:String``, optional ``unit``); a connector
  without a type child takes the FMU variable's type;
* element-to-element connections from an output to an input, with an optional ``ssc:LinearTransformation``
  (``ssd:LinearTransformation`` is accepted too, as FMPy writes it) and unit conversion between connector units
  defined in ``ssd:Units`` (unless ``suppressUnitConversion="true"``);
* parameter bindings from ``.ssv`` files (``source`` relative to the SSD) and inline ``ssd:ParameterValues``, with
  ``prefix``, on components (names = FMU variable names) and on the system (names = ``component.variable``).
  Precedence (SSP 1.0 §5.4): a later binding beats an earlier one at the same level, the system level beats the
  component level. Unlike the SSP default, an unknown name is an *error* (with close-name suggestions): a typo in a
  parameter file must not run silently with the FMU's default;
* ``ssd:DefaultExperiment`` start/stop times; the step size from the OSP annotation
  (``ssc:Annotation type="com.opensimulationplatform"`` / ``osp:Algorithm`` / ``osp:FixedStepAlgorithm
  baseStepSize``) or from the project annotation ``ssc:Annotation type="org.trailarm.master"`` whose single child
  element carries ``stepSize``, ``algorithm`` (``gauss-seidel`` | ``jacobi``) and ``order`` (component names
  separated by spaces or commas). The project annotation wins. Annotations are looked up under
  ``ssd:DefaultExperiment``, the root and the ``ssd:System`` (first found wins, in that order).

:func:`write_ssp` writes packages in the subset that both ``fmpy.ssp.ssd.read_ssd`` and libcosim accept (§3.3).
"""

from __future__ import annotations

import difflib
import math
import shutil
import unicodedata
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import unquote, urlparse

from lxml import etree

from .archive import (
    DEFAULT_LIMITS,
    ArchiveError,
    Limits,
    TempDir,
    member_name,
    open_zip,
    read_member,
    safe_extract,
)
from .fmi import FmuFormatError, ModelInfo, Variable, read_model
from .typecheck import ParameterValueError, check_value

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "https://opensimulationplatform.com/xsd/OspModelDescription-1.0.0"
MASTER_NS = "https://trailarm.org/xsd/master-1.0"
OSP_ANNOTATION = "com.opensimulationplatform"
MASTER_ANNOTATION = "org.trailarm.master"
ALGORITHMS = ("gauss-seidel", "jacobi")
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
TYPES = ("Real", "Integer", "Boolean", "String")
KINDS = ("input", "output", "parameter", "calculatedParameter")
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_SSD = f"{{{SSD_NS}}}"
_SSC = f"{{{SSC_NS}}}"
_SSV = f"{{{SSV_NS}}}"


class SspError(ValueError):
    """An SSP package, SSD, SSV or binding that cannot be run; the message names the element and the fix."""


# ---------------------------------------------------------------------------------------------- data model
@dataclass
class ParameterValue:
    """One parameter value with its SSV type (``Real``/``Integer``/``Boolean``/``String``) and optional unit."""

    value: Any
    type: str = "Real"
    unit: str | None = None


@dataclass
class ParameterBinding:
    """One ``ssd:ParameterBinding``: values from an ``.ssv`` file (``source``) or inline (``source`` None).

    ``values`` maps the names as written in the parameter set (before ``prefix`` is prepended) to their values.
    """

    values: dict[str, ParameterValue] = field(default_factory=dict)
    source: str | None = None
    prefix: str = ""
    name: str | None = None

    @property
    def origin(self) -> str:
        return self.source if self.source else "inline ssd:ParameterValues"


@dataclass
class Connector:
    """A typed component connector; ``kind`` is input | output | parameter | calculatedParameter."""

    name: str
    kind: str
    type: str | None = "Real"
    unit: str | None = None


@dataclass
class Unit:
    """An ``ssc:Unit``: SI base-unit exponents plus ``factor``/``offset`` (value_SI = factor*value + offset)."""

    name: str
    exponents: dict[str, int] = field(default_factory=dict)
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class Component:
    """One FMU component; ``path`` is the resolved FMU file, ``model`` its model description once validated."""

    name: str
    source: str
    path: Path | None = None
    connectors: dict[str, Connector] = field(default_factory=dict)
    bindings: list[ParameterBinding] = field(default_factory=list)
    implementation: str = "any"
    model: ModelInfo | None = None

    def variable(self, name: str) -> Variable:
        """The FMU variable ``name`` (the component must have been validated)."""
        assert self.model is not None, f"component {self.name!r} was not validated"
        return self.model.variables[name]


@dataclass
class Connection:
    """A connection ``start_element.start_connector -> end_element.end_connector``.

    ``factor``/``offset`` are the ``ssc:LinearTransformation``; ``gain``/``bias`` (set by validation) are the
    transformation actually applied on transfer, including unit conversion: ``end = gain*start + bias``.
    """

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float = 1.0
    offset: float = 0.0
    suppress_unit_conversion: bool = False
    gain: float = 1.0
    bias: float = 0.0

    @property
    def start(self) -> str:
        return f"{self.start_element}.{self.start_connector}"

    @property
    def end(self) -> str:
        return f"{self.end_element}.{self.end_connector}"

    @property
    def has_transformation(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0

    def __str__(self) -> str:
        return f"{self.start} -> {self.end}"


@dataclass
class System:
    """A co-simulation system: components, connections, merged parameters and experiment settings.

    Attributes
    ----------
    name : name of the SSD (root ``name``) or of the ``ssd:System``.
    components : component name -> :class:`Component`, in SSD element order.
    connections : :class:`Connection` list, in SSD order.
    parameters : component -> {variable: value}: every binding merged with SSP precedence (values converted to the
        FMU variable type by validation).
    units : unit name -> :class:`Unit` (``ssd:Units``).
    start_time, stop_time : ``ssd:DefaultExperiment`` [s] (stop None if absent).
    step_size : communication step [s] from the annotations (None if absent).
    algorithm : ``"gauss-seidel"`` | ``"jacobi"`` from the project annotation (None if absent).
    order : Gauss-Seidel base order from the project annotation (None: SSD element order).
    source : the file or folder the system was loaded from.
    bindings : system-level parameter bindings (names ``component.variable``).
    parameter_origins : ``"component.variable"`` -> where its value came from.
    step_origin : where ``step_size`` came from.
    """

    name: str
    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    units: dict[str, Unit] = field(default_factory=dict)
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str | None = None
    order: list[str] | None = None
    source: Path | None = None
    bindings: list[ParameterBinding] = field(default_factory=list)
    parameter_origins: dict[str, str] = field(default_factory=dict)
    step_origin: str | None = None
    description: str = ""
    _workdir: Any = field(default=None, repr=False, compare=False)
    _root: Any = field(default=None, repr=False, compare=False)

    # -------------------------------------------------------------- helpers
    def component_of(self, qualified: str) -> tuple[str, str]:
        """Split ``"component.variable"`` (the variable may contain dots); raises SspError if no component fits."""
        best = None
        for name in self.components:
            if qualified.startswith(name + ".") and (best is None or len(name) > len(best)):
                best = name
        if best is None:
            head = qualified.split(".", 1)[0]
            hint = _suggest(head, self.components)
            raise SspError(f"'{qualified}' does not start with a component name followed by '.' (components: "
                           f"{', '.join(self.components) or 'none'}){hint}")
        return best, qualified[len(best) + 1:]

    def describe(self, parameters: Mapping[str, Mapping[str, Any]] | None = None,
                 origins: Mapping[str, str] | None = None) -> str:
        """A readable summary for ``trailarm info``: components with their FMU (as a path inside the package),
        connectors, connections, and *every* parameter of every component with its value, unit and origin (FMU
        default, the ``.ssv``/inline binding, or an override when ``parameters``/``origins`` come from a master)."""
        parameters = self.parameters if parameters is None else parameters
        origins = self.parameter_origins if origins is None else origins
        lines = [f"System '{self.name}'" + (f" from {self.source}" if self.source else "")]
        if self.description:
            lines.append(f"  {self.description}")
        step = f"{self.step_size!r} s ({self.step_origin})" if self.step_size else "not set (pass a step size)"
        stop = f"{self.stop_time!r} s" if self.stop_time is not None else "not set"
        lines.append(f"  time {self.start_time!r} s .. {stop}; step {step}")
        lines.append(f"  algorithm {self.algorithm or 'gauss-seidel (default)'}; order "
                     f"{', '.join(self.order) if self.order else 'SSD element order'}")
        lines.append(f"Components ({len(self.components)}; FMU paths inside the package, relative to its SSD):")
        for comp in self.components.values():
            fmu = comp.model.model_name if comp.model else "?"
            where = ""
            root = self._root
            if comp.path is not None and root is not None and Path(root).resolve() not in comp.path.parents:
                where = f" -> {comp.path} (outside the package)"
            lines.append(f"  {comp.name}: {comp.source} [{fmu}]{where}")
            for con in comp.connectors.values():
                unit = self._unit_of(comp, con.name)
                lines.append(f"      {con.kind:<19} {con.name} ({con.type}{', ' + unit if unit else ''})")
        lines.append(f"Connections ({len(self.connections)}):")
        for c in self.connections:
            extra = f"  [x{c.factor!r} {c.offset:+}]" if c.has_transformation else ""
            if (c.gain, c.bias) != (c.factor, c.offset):
                extra += f"  [applied: x{c.gain!r} {c.bias:+}]"
            lines.append(f"  {c}{extra}")
        rows = []
        for cname, comp in self.components.items():
            bound = parameters.get(cname, {})
            names = [v.name for v in comp.model.variables.values() if v.causality == "parameter"] if comp.model \
                else []
            names += [v for v in bound if v not in names]
            for var in names:
                unit = self._unit_of(comp, var)
                if var in bound:
                    value, origin = bound[var], origins.get(f"{cname}.{var}", "binding")
                else:
                    value, origin = comp.model.variables[var].start, "FMU default"
                rows.append(f"  {cname}.{var} = {value!r}{' ' + unit if unit else ''}  ({origin})")
        bound_count = sum(len(v) for v in parameters.values())
        lines.append(f"Parameters ({len(rows)}, {bound_count} set by bindings or overrides):")
        lines += rows
        if self.units:
            lines.append("Units: " + ", ".join(self.units))
        return "\n".join(lines)

    def _unit_of(self, comp: Component, var: str) -> str | None:
        con = comp.connectors.get(var)
        if con is not None and con.unit:
            return con.unit
        if comp.model is not None and var in comp.model.variables:
            return comp.model.variables[var].unit
        return None

    @property
    def workdir(self) -> Path | None:
        """The private temporary folder an ``.ssp`` archive was unpacked into (None for folders and ``.ssd``)."""
        return self._workdir.path if self._workdir is not None else None

    @property
    def package_root(self) -> Path | None:
        """The folder every referenced file must lie in: the unpacked archive, or the SSD's folder."""
        return self._root

    def close(self, keep_temp: bool = False) -> None:
        """Remove the private temporary folder of an unpacked ``.ssp`` archive (idempotent); ``keep_temp`` leaves it
        for debugging. Also done when the last reference to the System (or a shallow copy) goes."""
        if self._workdir is not None:
            if keep_temp:
                self._workdir.keep()
            else:
                self._workdir.cleanup()
        self._workdir = None


# ---------------------------------------------------------------------------------------------- small helpers
def _suggest(name: str, candidates, n: int = 3) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=n, cutoff=0.6)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def _local(el) -> str:
    return etree.QName(el).localname


def _float_attr(el, attr: str, where: str, default: float | None = None) -> float | None:
    text = el.get(attr)
    if text is None:
        return default
    try:
        return float(text)
    except ValueError:
        raise SspError(f"{where}: attribute {attr}={text!r} is not a number") from None


def parse_literal(type_: str, text: str | None, where: str) -> Any:
    """Convert an SSV/XML literal to a Python value of SSV type ``type_``; raises SspError naming ``where``."""
    if text is None:
        raise SspError(f"{where}: ssv:{type_} has no value attribute")
    try:
        if type_ == "Real":
            return float(text.replace("INF", "inf"))
        if type_ in ("Integer", "Enumeration"):
            return int(text)
        if type_ == "Boolean":
            low = text.strip().lower()
            if low in ("true", "1"):
                return True
            if low in ("false", "0"):
                return False
            raise ValueError(text)
        if type_ == "String":
            return text
    except ValueError:
        raise SspError(f"{where}: value {text!r} is not a valid ssv:{type_}") from None
    raise SspError(f"{where}: parameter type ssv:{type_} is not supported (use Real, Integer, Boolean or String)")


def _parse_xml(data: bytes, where: str):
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


# ---------------------------------------------------------------------------------------------- reading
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
        system._workdir, system._root = workdir, ssd.parent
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
    for el in root.iter(f"{_SSD}Component", f"{_SSD}ParameterBinding"):
        if el.get("source"):
            refs.append(el.get("source"))
    return refs


def _unpack(path: Path, limits: Limits, allow_external: bool):
    """Unpack ``SystemStructure.ssd`` and the members it references into a private temporary folder."""
    try:
        if not zipfile.is_zipfile(path):
            raise SspError(f"{path}: not an SSP package (not a ZIP archive); pass an .ssp file, an SSP folder or an "
                           f".ssd")
    except OSError as exc:
        raise SspError(f"{path}: cannot read: {exc.strerror or exc}") from None
    workdir = None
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
    except ArchiveError as exc:
        if workdir is not None:
            workdir.cleanup()
        raise SspError(str(exc)) from None
    except BaseException:
        if workdir is not None:
            workdir.cleanup()
        raise
    return workdir, workdir.path / "SystemStructure.ssd"


def _read_ssd(ssd: Path, ctx: _Ctx) -> System:
    where = str(ssd) if not ctx.package.endswith(".ssp") else f"{ctx.package}!/SystemStructure.ssd"
    root = _parse_xml(ssd.read_bytes(), where)
    if root.tag != f"{_SSD}SystemStructureDescription":
        raise SspError(f"{where}: root element is {root.tag!r}; expected ssd:SystemStructureDescription in namespace "
                       f"{SSD_NS}")
    version = root.get("version")
    if version is None or version.split(".")[0] not in ("1", "2"):
        raise SspError(f"{where}: SSD version {version!r} is not supported (write version=\"1.0\")")
    sys_el = root.find(f"{_SSD}System")
    if sys_el is None:
        raise SspError(f"{where}: no ssd:System element")
    system = System(name=root.get("name") or sys_el.get("name") or ssd.stem,
                    description=sys_el.get("description") or "")

    for el in sys_el.iterfind(f"{_SSD}Connectors/{_SSD}Connector"):
        raise SspError(f"{where}: system connector {el.get('name')!r}: system-level connectors are not supported; "
                       f"connect the components directly")
    system.bindings = _read_bindings(sys_el, ctx, f"{where}: system '{sys_el.get('name')}'")

    elements = sys_el.find(f"{_SSD}Elements")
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

    for i, el in enumerate(sys_el.iterfind(f"{_SSD}Connections/{_SSD}Connection"), 1):
        system.connections.append(_read_connection(el, i, where))

    for unit_el in root.iterfind(f"{_SSD}Units/{_SSC}Unit"):
        system.units[unit_el.get("name")] = _read_unit(unit_el, where)

    de = root.find(f"{_SSD}DefaultExperiment")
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
    for c in el.iterfind(f"{_SSD}Connectors/{_SSD}Connector"):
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
    bu = el.find(f"{_SSC}BaseUnit")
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
    if ps.tag != f"{_SSV}ParameterSet":
        raise SspError(f"{where}: expected ssv:ParameterSet (namespace {SSV_NS}), found {ps.tag!r}")
    for p in ps.iterfind(f"{_SSV}Parameters/{_SSV}Parameter"):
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
    for b in el.iterfind(f"{_SSD}ParameterBindings/{_SSD}ParameterBinding"):
        btype = b.get("type", PARAMETER_SET_TYPE)
        source = b.get("source")
        bwhere = f"{where} parameter binding" + (f" {source!r}" if source else "")
        if btype != PARAMETER_SET_TYPE:
            raise SspError(f"{bwhere}: type {btype!r} is not supported (only {PARAMETER_SET_TYPE})")
        if b.get("sourceBase", "SSD") != "SSD":
            raise SspError(f"{bwhere}: sourceBase={b.get('sourceBase')!r} is not supported; put the .ssv in the SSP "
                           f"and give its path relative to the SSD")
        if b.find(f"{_SSD}ParameterMapping") is not None:
            raise SspError(f"{bwhere}: ssd:ParameterMapping is not supported; name the parameters as the FMU does")
        inline = b.find(f"{_SSD}ParameterValues")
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
        yield from owner.iterfind(f"{_SSD}Annotations/{_SSC}Annotation")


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
        system.step_size = _check_step(_float_attr(el, "baseStepSize", awhere), awhere + " baseStepSize")
        system.step_origin = "OSP annotation"
    if master_el is not None:
        awhere = f"{where}: annotation {MASTER_ANNOTATION!r}"
        step = _float_attr(master_el, "stepSize", awhere)
        if step is not None:
            system.step_size = _check_step(step, awhere + " stepSize")
            system.step_origin = f"{MASTER_ANNOTATION} annotation"
        algo = master_el.get("algorithm")
        if algo is not None:
            if algo not in ALGORITHMS:
                raise SspError(f"{awhere}: algorithm={algo!r} is not one of {', '.join(ALGORITHMS)}")
            system.algorithm = algo
        order = master_el.get("order")
        if order is not None:
            system.order = [n for n in order.replace(",", " ").split() if n]


def _check_step(value: float | None, where: str) -> float:
    if value is None:
        raise SspError(f"{where}: missing")
    if not (math.isfinite(value) and value > 0):
        raise SspError(f"{where}={value!r}: the step size must be a finite number > 0 s (e.g. 0.001)")
    return value


# ---------------------------------------------------------------------------------------------- validation
_CAUSALITY_OF_KIND = {"input": "input", "output": "output", "parameter": "parameter",
                      "calculatedParameter": "calculatedParameter"}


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
        for con in comp.connectors.values():
            _check_connector(comp, con, cwhere)
    for path, names in users.items():
        model = system.components[names[0]].model
        if len(names) > 1 and model.only_one_per_process:
            raise SspError(f"{where}: components {', '.join(names)} share {path.name}, which declares "
                           f"canBeInstantiatedOnlyOncePerProcess=\"true\"; give each component its own FMU copy")

    fed: dict[str, list[Connection]] = {}
    for i, conn in enumerate(system.connections, 1):
        _check_connection(system, conn, f"{where}: connection {i} ({conn})")
        fed.setdefault(conn.end, []).append(conn)
    for end, conns in fed.items():
        if len(conns) > 1:
            raise SspError(f"{where}: input '{end}' is fed by {len(conns)} connections ("
                           f"{'; '.join(str(c) for c in conns)}); an input accepts at most one connection")

    system.parameters, system.parameter_origins = {}, {}
    for comp in system.components.values():
        for binding in comp.bindings:
            for pname, pv in binding.values.items():
                _bind(system, comp.name, binding.prefix + pname, pv, f"{where}: component '{comp.name}' binding "
                      f"{binding.origin}: parameter {pname!r}", binding.origin)
    for binding in system.bindings:
        for pname, pv in binding.values.items():
            pwhere = f"{where}: system binding {binding.origin}: parameter {pname!r}"
            try:
                cname, var = system.component_of(binding.prefix + pname)
            except SspError as exc:
                raise SspError(f"{pwhere}: {exc}") from None
            _bind(system, cname, var, pv, pwhere, f"system {binding.origin}")

    if system.order is not None:
        check_order(system, system.order, f"{where}: annotation {MASTER_ANNOTATION!r} order")


def check_order(system: System, order: list[str], where: str) -> list[str]:
    """Validate a Gauss-Seidel base order; components it leaves out are appended in SSD order."""
    seen = set()
    for name in order:
        if name not in system.components:
            raise SspError(f"{where}: {name!r} is not a component (components: {', '.join(system.components)})"
                           f"{_suggest(name, system.components)}")
        if name in seen:
            raise SspError(f"{where}: component {name!r} is listed twice")
        seen.add(name)
    return list(order) + [n for n in system.components if n not in seen]


def _check_connector(comp: Component, con: Connector, where: str) -> None:
    model = comp.model
    var = model.variables.get(con.name)
    if var is None:
        raise SspError(f"{where} ({comp.source}): connector {con.name!r} is not a variable of the FMU "
                       f"{model.model_name}{_suggest(con.name, model.variables)} (FMU variables: "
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


def _check_connection(system: System, conn: Connection, where: str) -> None:
    ends = []
    for role, element, connector in (("start", conn.start_element, conn.start_connector),
                                     ("end", conn.end_element, conn.end_connector)):
        comp = system.components.get(element)
        if comp is None:
            names = ", ".join(system.components) or "none"
            raise SspError(f"{where}: {role}Element {element!r} is not a component of system '{system.name}' "
                           f"(components: {names}){_suggest(element, system.components)}")
        con = comp.connectors.get(connector)
        if con is None:
            var = comp.model.variables.get(connector) if comp.model is not None else None
            fix = (f"declare it: <ssd:Connector name=\"{connector}\" kind=\"{var.causality}\"><ssc:{var.type}/>"
                   f"</ssd:Connector>" if var is not None else
                   f"the FMU has no such variable{_suggest(connector, comp.model.variables if comp.model else [])}")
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


def settable(var: Variable) -> bool:
    """Whether a parameter binding may set ``var`` before initialization (SSP 1.0 §5.4, FMI 2.0 §4.2.4)."""
    if var.variability == "constant" or var.causality == "independent":
        return False
    if var.causality in ("parameter", "input"):
        return True
    return var.initial in ("exact", "approx")


def coerce(var: Variable, pv: ParameterValue, where: str) -> Any:
    """Convert a parameter value to the FMU variable's type; raises SspError for a wrong type."""
    ftype = "Integer" if var.type == "Enumeration" else var.type
    value, vtype = pv.value, pv.type
    if vtype == "Enumeration":
        vtype = "Integer"
    if ftype == vtype or (ftype == "Real" and vtype == "Integer"):  # same type, or lossless widening
        try:  # FMI type range and declared min/max (cosim/typecheck.py), before any FMU is loaded
            return check_value(var, value, given=value)
        except ParameterValueError as exc:
            raise SspError(f"{where}: {exc}") from None
    raise SspError(f"{where}: value {value!r} is ssv:{pv.type} but FMU variable {var.name!r} is {var.type}; write "
                   f"<ssv:{var.type} value=\"...\"/>")


def _bind(system: System, cname: str, var_name: str, pv: ParameterValue, where: str, origin: str) -> None:
    comp = system.components.get(cname)
    if comp is None:
        raise SspError(f"{where}: no component {cname!r}{_suggest(cname, system.components)}")
    var = comp.model.variables.get(var_name)
    if var is None:
        raise SspError(f"{where}: FMU {comp.model.model_name} of component '{cname}' has no variable {var_name!r}"
                       f"{_suggest(var_name, comp.model.variables)}")
    if not settable(var):
        raise SspError(f"{where}: variable '{cname}.{var_name}' (causality {var.causality}, variability "
                       f"{var.variability}) cannot be set by a parameter binding")
    system.parameters.setdefault(cname, {})[var_name] = coerce(var, pv, where)
    system.parameter_origins[f"{cname}.{var_name}"] = origin


# ---------------------------------------------------------------------------------------------- writing
def _ssv_type(value: Any) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    if isinstance(value, str):
        return "String"
    raise TypeError(f"cannot write parameter value {value!r} of type {type(value).__name__} to SSV")


def _literal(value: Any, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Real":
        return repr(float(value))
    return str(value)


def _parameter_set(parent, values: Mapping[str, Any], name: str | None):
    attrs = {"version": "1.0", "name": name or "parameters"}
    if parent is None:
        ps = etree.Element(f"{_SSV}ParameterSet", nsmap={"ssv": SSV_NS}, **attrs)
    else:
        ps = etree.SubElement(parent, f"{_SSV}ParameterSet", **attrs)
    params = etree.SubElement(ps, f"{_SSV}Parameters")
    for pname, value in values.items():
        pv = value if isinstance(value, ParameterValue) else ParameterValue(value, _ssv_type(value))
        p = etree.SubElement(params, f"{_SSV}Parameter", name=pname)
        attrs = {"value": _literal(pv.value, pv.type)}
        if pv.unit and pv.type == "Real":
            attrs["unit"] = pv.unit
        etree.SubElement(p, f"{_SSV}{pv.type}", **attrs)
    return ps


def ssv_xml(values: Mapping[str, Any], name: str = "parameters") -> bytes:
    """An ``.ssv`` parameter set; values are Python floats/ints/bools/strs or :class:`ParameterValue`."""
    root = _parameter_set(None, values, name)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _bindings_xml(parent, bindings: list[ParameterBinding]) -> None:
    if not bindings:
        return
    pbs = etree.SubElement(parent, f"{_SSD}ParameterBindings")
    for b in bindings:
        attrs = {}
        if b.source:
            attrs["source"] = b.source
        if b.prefix:
            attrs["prefix"] = b.prefix
        pb = etree.SubElement(pbs, f"{_SSD}ParameterBinding", **attrs)
        if not b.source:
            pv = etree.SubElement(pb, f"{_SSD}ParameterValues")
            _parameter_set(pv, b.values, b.name)


def ssd_xml(system: System) -> bytes:
    """Serialize a :class:`System` to an SSD in the subset FMPy's ``read_ssd`` and libcosim both accept (§3.3).

    ``ssd:``/``ssc:``/``ssv:``/``osp:`` prefixes, version 1.0, typed connectors, component sources as given (write
    them without ``./``), bindings as on the components/system (file ``source`` or inline values), ``ssd:Units``,
    ``ssd:DefaultExperiment`` with the OSP step annotation and, if ``algorithm`` or ``order`` is set, the project
    annotation.
    """
    nsmap = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS}
    root = etree.Element(f"{_SSD}SystemStructureDescription", nsmap=nsmap, version="1.0", name=system.name)
    sys_attrs = {"name": system.name}
    if system.description:
        sys_attrs["description"] = system.description
    sys_el = etree.SubElement(root, f"{_SSD}System", **sys_attrs)
    _bindings_xml(sys_el, system.bindings)
    elements = etree.SubElement(sys_el, f"{_SSD}Elements")
    for comp in system.components.values():
        attrs = {"name": comp.name, "type": FMU_TYPE, "source": comp.source}
        if comp.implementation != "any":
            attrs["implementation"] = comp.implementation
        cel = etree.SubElement(elements, f"{_SSD}Component", **attrs)
        if comp.connectors:
            cons = etree.SubElement(cel, f"{_SSD}Connectors")
            for con in comp.connectors.values():
                c = etree.SubElement(cons, f"{_SSD}Connector", name=con.name, kind=con.kind)
                tattrs = {"unit": con.unit} if con.unit and (con.type or "Real") == "Real" else {}
                etree.SubElement(c, f"{_SSC}{con.type or 'Real'}", **tattrs)
        _bindings_xml(cel, comp.bindings)
    if system.connections:
        conns = etree.SubElement(sys_el, f"{_SSD}Connections")
        for conn in system.connections:
            c = etree.SubElement(conns, f"{_SSD}Connection", startElement=conn.start_element,
                                 startConnector=conn.start_connector, endElement=conn.end_element,
                                 endConnector=conn.end_connector)
            if conn.suppress_unit_conversion:
                c.set("suppressUnitConversion", "true")
            if conn.has_transformation:
                etree.SubElement(c, f"{_SSC}LinearTransformation", factor=repr(float(conn.factor)),
                                 offset=repr(float(conn.offset)))
    if system.units:
        units = etree.SubElement(root, f"{_SSD}Units")
        for unit in system.units.values():
            u = etree.SubElement(units, f"{_SSC}Unit", name=unit.name)
            battrs = {k: str(v) for k, v in unit.exponents.items() if v}
            if unit.factor != 1.0:
                battrs["factor"] = repr(unit.factor)
            if unit.offset != 0.0:
                battrs["offset"] = repr(unit.offset)
            etree.SubElement(u, f"{_SSC}BaseUnit", **battrs)
    de_attrs = {"startTime": repr(float(system.start_time))}
    if system.stop_time is not None:
        de_attrs["stopTime"] = repr(float(system.stop_time))
    de = etree.SubElement(root, f"{_SSD}DefaultExperiment", **de_attrs)
    if system.step_size is not None or system.algorithm or system.order:
        anns = etree.SubElement(de, f"{_SSD}Annotations")
        if system.step_size is not None:
            a = etree.SubElement(anns, f"{_SSC}Annotation", type=OSP_ANNOTATION)
            alg = etree.SubElement(a, f"{{{OSP_NS}}}Algorithm")
            etree.SubElement(alg, f"{{{OSP_NS}}}FixedStepAlgorithm", baseStepSize=repr(float(system.step_size)))
        if system.algorithm or system.order:
            a = etree.SubElement(anns, f"{_SSC}Annotation", type=MASTER_ANNOTATION)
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
    _check_step(system.step_size, f"system '{system.name}' step_size")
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
