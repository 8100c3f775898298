"""The SSP data model: a :class:`System` of :class:`Component` s, :class:`Connection` s, parameter bindings and units,
the SSP namespaces and names this master supports, and :class:`SspError`.

A component read from an SSD has no model description yet (``Component.model`` is None) until
:func:`~trailarm.cosim.ssp.validate.validate_system` has opened its FMU; the code that runs a system works on
:meth:`System.bound`, whose :class:`BoundComponent` s always have their FMU file and model description.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trailarm.errors import TrailarmError

from ..archive import TempDir
from ..fmi import ModelInfo, Variable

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

#: ``{namespace}`` prefixes of qualified element names, as lxml spells them
SSD = f"{{{SSD_NS}}}"
SSC = f"{{{SSC_NS}}}"
SSV = f"{{{SSV_NS}}}"


class SspError(TrailarmError, ValueError):
    """An SSP package, SSD, SSV or binding that cannot be run; the message names the element and the fix."""


def suggest(name: str, candidates: Iterable[str], n: int = 3) -> str:
    """``"; did you mean 'x' or 'y'?"`` for the candidates close to ``name`` (empty if none is)."""
    close = difflib.get_close_matches(name, list(candidates), n=n, cutoff=0.6)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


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

    def bound(self) -> BoundComponent:
        """This component with its FMU file and model description; SspError if it was not validated."""
        if self.model is None or self.path is None:
            raise SspError(f"component {self.name!r} was not validated: load the system with validate=True or call "
                           f"validate_system(system) first")
        return BoundComponent(self.name, self.source, self.path, self.model, self.connectors)

    def variable(self, name: str) -> Variable:
        """The FMU variable ``name`` (the component must have been validated)."""
        return self.bound().model.variables[name]


@dataclass(frozen=True)
class BoundComponent:
    """A validated component as the master runs it: its FMU file and model description are never None.

    ``connectors`` is the component's own dictionary (validation completed their types and units).
    """

    name: str
    source: str
    path: Path
    model: ModelInfo
    connectors: dict[str, Connector]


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
    _workdir: TempDir | None = field(default=None, repr=False, compare=False)
    _root: Path | None = field(default=None, repr=False, compare=False)

    # -------------------------------------------------------------- helpers
    def bound(self) -> dict[str, BoundComponent]:
        """Component name -> :class:`BoundComponent`, in SSD element order; SspError if not validated."""
        return {name: comp.bound() for name, comp in self.components.items()}

    def component_of(self, qualified: str) -> tuple[str, str]:
        """Split ``"component.variable"`` (the variable may contain dots); raises SspError if no component fits."""
        best = None
        for name in self.components:
            if qualified.startswith(name + ".") and (best is None or len(name) > len(best)):
                best = name
        if best is None:
            head = qualified.split(".", 1)[0]
            hint = suggest(head, self.components)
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
            model = comp.model
            names = [v.name for v in model.variables.values() if v.causality == "parameter"] if model else []
            names += [v for v in bound if v not in names]
            for var in names:
                unit = self._unit_of(comp, var)
                if var in bound:
                    value, origin = bound[var], origins.get(f"{cname}.{var}", "binding")
                else:  # a name not bound is a parameter of the model, so the model is known here
                    value, origin = model.variables[var].start if model else None, "FMU default"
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

    def attach_package(self, workdir: TempDir | None, root: Path) -> None:
        """Record where the system was read from: ``root`` is the folder every referenced file must lie in, and
        ``workdir`` the private temporary folder an ``.ssp`` archive was unpacked into (the System owns it)."""
        self._workdir, self._root = workdir, root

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
