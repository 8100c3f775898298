"""The parameter validators of the models (one set for the plant, the roads and the controller).

Each checks one value, raises :class:`~trailarm.errors.ParameterError` naming ``Owner.name``, the value and what is
expected (e.g. ``ArmParams.m_w must be > 0 kg (got -1.0)``), and returns the value as a float. Numbers are real
numbers that are not bools (numpy scalars included); strings and other objects are refused.

Dependency-free: the models import it relatively (``from ..validate import positive``) and the FMU build bundles it
into every FMU with them.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

from .errors import ParameterError

__all__ = ["finite", "positive", "nonnegative", "positive_or_inf"]


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def finite(owner: str, name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float: a real number (not a bool), finite."""
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise ParameterError(f"{owner}.{name} must be a real number{unit and ' in ' + unit} (got {value!r})")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{owner}.{name} must be finite (got {value!r})")
    return v


def positive(owner: str, name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float: finite and > 0."""
    v = finite(owner, name, value, unit)
    if v <= 0.0:
        raise ParameterError(f"{owner}.{name} must be > 0{_unit(unit)} (got {value!r})")
    return v


def nonnegative(owner: str, name: str, value: Any, unit: str = "") -> float:
    """``value`` as a float: finite and >= 0."""
    v = finite(owner, name, value, unit)
    if v < 0.0:
        raise ParameterError(f"{owner}.{name} must be >= 0{_unit(unit)} (got {value!r})")
    return v


def positive_or_inf(owner: str, name: str, value: Any, unit: str = "", hint: str = "") -> float:
    """``value`` as a float: a limit > 0 where ``inf`` means none (NaN and non-numbers refused)."""
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or math.isnan(value):
        raise ParameterError(f"{owner}.{name} must be a number > 0 or inf{_unit(unit)} (got {value!r})")
    if value <= 0.0:
        raise ParameterError(f"{owner}.{name} must be > 0{_unit(unit)} ({hint + '; ' if hint else ''}got {value!r})")
    return float(value)
