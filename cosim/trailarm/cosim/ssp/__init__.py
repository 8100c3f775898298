"""SSP 1.0 system structures: load, validate, describe and write (fmi-notes §3.2, §3.3, §6).

* :mod:`.model` -- the data model (:class:`System`, :class:`Component`, ...), the namespaces and :class:`SspError`;
* :mod:`.read` -- unpacking an ``.ssp`` and parsing SSD/SSV files (:func:`load_system`);
* :mod:`.validate` -- checking a system against its FMUs (:func:`validate_system`);
* :mod:`.bind` -- parameter values: SSV literals, type checks, bindings;
* :mod:`.write` -- writing SSD/SSV/SSP files (:func:`write_ssp`).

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

from .bind import as_parameter_value, coerce, format_literal, parse_literal, settable, ssv_type
from .model import (
    ALGORITHMS,
    BASE_UNITS,
    FMU_TYPE,
    KINDS,
    MASTER_ANNOTATION,
    MASTER_NS,
    OSP_ANNOTATION,
    OSP_NS,
    PARAMETER_SET_TYPE,
    SSC_NS,
    SSD_NS,
    SSV_NS,
    TYPES,
    BoundComponent,
    Component,
    Connection,
    Connector,
    ParameterBinding,
    ParameterValue,
    SspError,
    System,
    Unit,
)
from .read import load_system
from .validate import check_name, check_order, check_step, validate_system
from .write import ssd_xml, ssv_xml, write_ssp

__all__ = [
    "ALGORITHMS", "BASE_UNITS", "FMU_TYPE", "KINDS", "MASTER_ANNOTATION", "MASTER_NS", "OSP_ANNOTATION", "OSP_NS",
    "PARAMETER_SET_TYPE", "SSC_NS", "SSD_NS", "SSV_NS", "TYPES",
    "BoundComponent", "Component", "Connection", "Connector", "ParameterBinding", "ParameterValue", "SspError",
    "System", "Unit",
    "as_parameter_value", "check_name", "check_order", "check_step", "coerce", "format_literal", "load_system",
    "parse_literal", "settable", "ssd_xml", "ssv_type", "ssv_xml", "validate_system", "write_ssp",
]
