"""The root of the project's own errors.

Every error the project raises on purpose -- bad input a user can fix (a malformed SSP, an invalid parameter, an
unwritable output, a bad sweep spec) or a run that failed for a reason it can name -- derives from
:class:`TrailarmError`. The CLI maps exactly these to exit code 2 with their one-line message; anything else is a bug
and exits 3 (traceback with ``--debug``).

The models (``trailarm.plant``, ``trailarm.controller``) are bundled into FMUs under another package name and import
this module relatively (``from ..errors import TrailarmError``), so it stays dependency-free.
"""

from __future__ import annotations


class TrailarmError(Exception):
    """Base class of the errors the project raises on purpose (user-fixable input, named failures)."""


class ParameterError(TrailarmError, ValueError):
    """An invalid parameter value: the message names the parameter, the value given and the allowed range."""
