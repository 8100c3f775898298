"""trailarm: FMI 2.0 co-simulation components for adaptive LQ control of a 6x6 vehicle's trailing-arm suspension.

Subpackages (one import namespace over the repository's design-card folders, see ``docs/design.md``):

* :mod:`trailarm.plant` -- plain Python/numpy plant models (quarter car, 9-DOF vehicle, roads), no FMI;
* :mod:`trailarm.controller` -- the plain Python ALQ channel, no FMI;
* :mod:`trailarm.fmus` -- the FMU faces over pythonfmu and the validated FMU build;
* :mod:`trailarm.cosim` -- the generic SSP/FMI master (imports nothing of the application);
* :mod:`trailarm.study` -- the application: ride metrics, project build, report, plots, the CLI.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version

try:
    __version__ = _dist_version("trailarm")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"


def revision() -> str:
    """The git revision of the source tree this package runs from (``+dirty`` when it has local changes), or
    ``unknown`` outside a git checkout (e.g. an installed wheel)."""
    import subprocess
    from pathlib import Path

    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
