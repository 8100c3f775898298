"""Parameter values and their binding to FMU variables (SSP 1.0 §5.4, FMI 2.0 §4.2.4).

SSV literals are read (:func:`parse_literal`) and written (:func:`format_literal`, :func:`ssv_type`) here; a value is
checked against the variable it sets (:func:`settable`, :func:`coerce`) and merged into ``System.parameters`` with its
origin (:func:`bind_parameter`); :func:`as_parameter_value` turns a caller's override (a command-line string, a
Python or numpy scalar) into a typed value.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..fmi import Variable
from .model import ParameterValue, SspError, System, suggest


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


def ssv_type(value: Any) -> str:
    """The SSV type of a Python value (bool, int, float, str); TypeError for anything else."""
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    if isinstance(value, str):
        return "String"
    raise TypeError(f"cannot write parameter value {value!r} of type {type(value).__name__} to SSV")


def format_literal(value: Any, type_: str) -> str:
    """The SSV literal of ``value`` as SSV type ``type_`` (a Real exactly, as ``repr`` of the float)."""
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Real":
        return repr(float(value))
    return str(value)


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
    if ftype == vtype:
        if ftype == "Real":
            return float(value)
        return value
    if ftype == "Real" and vtype == "Integer":  # lossless widening
        return float(value)
    raise SspError(f"{where}: value {value!r} is ssv:{pv.type} but FMU variable {var.name!r} is {var.type}; write "
                   f"<ssv:{var.type} value=\"...\"/>")


def as_parameter_value(var: Variable, value: Any, where: str) -> ParameterValue:
    """A caller's value for ``var`` as a :class:`ParameterValue`: a string (e.g. from a command line) is parsed as
    the variable's type, a Python or numpy scalar keeps its own type (checked later by :func:`coerce`)."""
    if isinstance(value, str) and var.type != "String":
        type_ = "Integer" if var.type == "Enumeration" else var.type
        return ParameterValue(parse_literal(type_, value, where), type_)
    if isinstance(value, ParameterValue):
        return value
    try:
        return ParameterValue(value, ssv_type(value))
    except TypeError:
        if isinstance(value, np.generic):
            return ParameterValue(value.item(), ssv_type(value.item()))
        raise SspError(f"{where}: value {value!r} has unsupported type {type(value).__name__}") from None


def bind_parameter(system: System, cname: str, var_name: str, pv: ParameterValue, where: str, origin: str) -> None:
    """Set ``cname.var_name`` to ``pv`` in ``system.parameters`` (with its origin), after checking that the component
    and variable exist, that the variable can be set before initialization and that the value has its type."""
    comp = system.components.get(cname)
    if comp is None:
        raise SspError(f"{where}: no component {cname!r}{suggest(cname, system.components)}")
    model = comp.bound().model
    var = model.variables.get(var_name)
    if var is None:
        raise SspError(f"{where}: FMU {model.model_name} of component '{cname}' has no variable {var_name!r}"
                       f"{suggest(var_name, model.variables)}")
    if not settable(var):
        raise SspError(f"{where}: variable '{cname}.{var_name}' (causality {var.causality}, variability "
                       f"{var.variability}) cannot be set by a parameter binding")
    system.parameters.setdefault(cname, {})[var_name] = coerce(var, pv, where)
    system.parameter_origins[f"{cname}.{var_name}"] = origin
