"""Typed, range-checked parameter values (issue 21, item 1; docs/reliability.md R37).

FMI 2.0 passes an ``Integer`` as a 32-bit C ``int`` (``fmi2Integer``), a ``Boolean`` as an ``int`` 0/1, a ``Real``
as a C ``double`` and a ``String`` as a NUL-terminated ``char*``. A Python value handed to ctypes without a check is
silently narrowed: ``4294967297`` becomes 1, ``10**20`` becomes 1,661,992,959. Every value a user can give -- a
``--param`` on the command line, an ``.ssv`` binding, a sweep spec, ``Master(params=...)`` -- goes through
:func:`check_value` before any FMU is loaded. It checks

* the FMI type (an Integer must be an integral number, not a bool or a fraction; a Boolean a bool; a String a str
  without NUL characters; an Enumeration one of the declared item values, if the FMU declares them);
* the representable range (Integer/Enumeration: ``-2**31 .. 2**31-1``; Real: finite, unless the variable's declared
  range itself reaches the infinity that was given);
* the variable's declared ``min``/``max`` (``modelDescription.xml``), inclusive.

The message names the parameter, the value *as given* (never the narrowed one) and the allowed range. Generic: it
imports nothing of the application.
"""

from __future__ import annotations

import math
from typing import Any

from trailarm.errors import ParameterError

INT32_MIN = -(2 ** 31)
INT32_MAX = 2 ** 31 - 1


class ParameterValueError(ParameterError):
    """A parameter value outside its FMI type or declared range; the message names the parameter, value and range."""


def _fmt(x: float | int | None) -> str:
    if x is None:
        return "?"
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e16:
        return repr(x)
    return f"{x!r}" if isinstance(x, int) else f"{x:.17g}"


def allowed_range(var: Any) -> str:
    """Human-readable allowed values of ``var`` (a :class:`~cosim.fmi.Variable`), e.g. ``an Integer in [1, 1000]``."""
    t = var.type
    lo, hi = getattr(var, "min", None), getattr(var, "max", None)
    if t in ("Integer", "Enumeration"):
        items = getattr(var, "items", None) or ()
        if t == "Enumeration" and items:
            return f"an Enumeration, one of {', '.join(str(i) for i in items)}"
        lo_i = INT32_MIN if lo is None else int(lo)
        hi_i = INT32_MAX if hi is None else int(hi)
        return f"an {t} in [{lo_i}, {hi_i}]" + ("" if lo is not None or hi is not None else " (32-bit)")
    if t == "Real":
        if lo is None and hi is None:
            return "a finite Real"
        return f"a Real in [{_fmt(-math.inf if lo is None else lo)}, {_fmt(math.inf if hi is None else hi)}]"
    if t == "Boolean":
        return "a Boolean (true or false)"
    return "a String without NUL characters"


def _refuse(name: str, given: Any, var: Any, why: str = "") -> ParameterValueError:
    unit = f" {var.unit}" if getattr(var, "unit", None) else ""
    text = f"{name} = {given!r}{unit if not isinstance(given, str) else ''}"
    return ParameterValueError(f"{text}: {why + '; ' if why else ''}{name} must be {allowed_range(var)}")


def check_value(var: Any, value: Any, name: str | None = None, given: Any = None) -> Any:
    """The value ``value`` converted to the Python type of ``var``'s FMI type, or :class:`ParameterValueError`.

    ``name``: the parameter as the user named it (default the variable's name); ``given``: the value as the user
    gave it (e.g. the command-line text; default ``value``), named in the message.
    """
    name = name or var.name
    given = value if given is None else given
    t = var.type
    lo, hi = getattr(var, "min", None), getattr(var, "max", None)
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        try:
            value = value.item()
        except (TypeError, ValueError):
            pass
    if t in ("Integer", "Enumeration"):
        if isinstance(value, bool):
            raise _refuse(name, given, var, "a Boolean is not an Integer")
        if isinstance(value, float):
            if not math.isfinite(value) or not value.is_integer():
                raise _refuse(name, given, var, "not an integral number")
            value = int(value)
        if not isinstance(value, int):
            raise _refuse(name, given, var, f"a {type(value).__name__} is not an {t}")
        if not INT32_MIN <= value <= INT32_MAX:
            raise _refuse(name, given, var, "outside the 32-bit range of an FMI Integer")
        items = getattr(var, "items", None) or ()
        if t == "Enumeration" and items and value not in items:
            raise _refuse(name, given, var, "not a declared item")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise _refuse(name, given, var, "outside the declared range")
        return value
    if t == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _refuse(name, given, var, f"a {type(value).__name__} is not a Real")
        try:
            value = float(value)
        except OverflowError:
            raise _refuse(name, given, var, "too large for a double") from None
        if math.isnan(value):
            raise _refuse(name, given, var, "not a number")
        if math.isinf(value):
            if not ((value > 0 and hi is not None and math.isinf(hi)) or (value < 0 and lo is not None
                                                                           and math.isinf(lo))):
                raise _refuse(name, given, var, "not finite")
            return value
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise _refuse(name, given, var, "outside the declared range")
        return value
    if t == "Boolean":
        if isinstance(value, bool):
            return value
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise _refuse(name, given, var, "not a Boolean")
    if t == "String":
        if not isinstance(value, str):
            raise _refuse(name, given, var, f"a {type(value).__name__} is not a String")
        if "\x00" in value:
            raise _refuse(name, given, var, "contains a NUL character")
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            raise _refuse(name, given, var, "not encodable as UTF-8") from None
        return value
    raise ParameterValueError(f"{name}: FMU variable type {t!r} is not supported")


def parse_text(var: Any, text: str, name: str | None = None) -> Any:
    """A command-line / spec text for ``var`` parsed as its FMI type and checked (:func:`check_value`)."""
    name = name or var.name
    t = var.type
    s = text.strip()
    if t in ("Integer", "Enumeration"):
        try:
            value: Any = int(s, 10)
        except ValueError:
            try:
                value = float(s)  # "1e20": an integral number, refused by range, named as given
            except ValueError:
                raise _refuse(name, text, var, f"value {text!r} is not a valid ssv:Integer") from None
        return check_value(var, value, name, text)
    if t == "Real":
        try:
            value = float(s.replace("INF", "inf"))
        except ValueError:
            raise _refuse(name, text, var, f"value {text!r} is not a valid ssv:Real") from None
        return check_value(var, value, name, text)
    if t == "Boolean":
        low = s.lower()
        if low in ("true", "1"):
            return True
        if low in ("false", "0"):
            return False
        raise _refuse(name, text, var, f"value {text!r} is not a valid ssv:Boolean")
    return check_value(var, text, name, text)


def declared_range(v: Any) -> dict[str, Any]:
    """``min``/``max`` of an fmpy ScalarVariable (its own, else its declared type's); an Enumeration's items."""
    dt = getattr(v, "declaredType", None)
    out: dict[str, Any] = {}
    for key in ("min", "max"):
        text = getattr(v, key, None)
        if text is None and dt is not None:
            text = getattr(dt, key, None)
        if text is None:
            continue
        try:
            out[key] = int(text) if v.type in ("Integer", "Enumeration") else float(str(text).replace("INF", "inf"))
        except ValueError:
            continue  # an unreadable bound is not enforced (fmpy validate reports it)
    if v.type == "Enumeration" and dt is not None and getattr(dt, "items", None):
        try:
            out["items"] = tuple(int(i.value) for i in dt.items)
        except (TypeError, ValueError):
            pass
    return out
