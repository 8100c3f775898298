"""The project's version and the git revision of the source tree it runs from (one implementation of each).

``trailarm`` is a PEP 420 namespace package over the design card's folders (``plant/trailarm/plant``,
``controller/trailarm/controller``, ...; docs/design.md "Layout"), so it has no ``__init__``: the root portion
``src/trailarm/`` holds the modules that every layer may use (this one, :mod:`trailarm.errors`,
:mod:`trailarm.constants`) and ``python -m trailarm``.
"""

from __future__ import annotations

import subprocess
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version
from pathlib import Path

try:
    __version__ = _dist_version("trailarm")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"


def revision(dirty: bool = True) -> str:
    """The git revision of the source tree this package runs from (with ``+dirty`` when it has local changes and
    ``dirty`` is true), or ``unknown`` outside a git checkout (e.g. an installed wheel)."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return "unknown"
        if not dirty:
            return rev.stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                                capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("+dirty" if status.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
