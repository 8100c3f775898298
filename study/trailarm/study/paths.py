"""Where the application finds its sources and writes its outputs.

``SOURCE`` is the folder that holds the SSP sources (``ssp/``): the repository root in a source checkout (where each
design-card folder holds a portion of the ``trailarm`` namespace, ``plant/trailarm/plant/...``), ``site-packages/
trailarm`` in an installed wheel (``trailarm/ssp/`` ships as package data). Outputs (``build/``, ``out/``) go to the
repository root in a checkout and to the current directory otherwise, never into site-packages.
"""

from __future__ import annotations

from pathlib import Path

import trailarm.plant

_PACKAGE = Path(trailarm.plant.__file__).resolve().parent  # .../trailarm/plant
_REPO_CANDIDATE = _PACKAGE.parents[2]  # <repo>/plant/trailarm/plant -> <repo>
CHECKOUT = (_REPO_CANDIDATE / "pyproject.toml").is_file() and (_REPO_CANDIDATE / "ssp").is_dir()
SOURCE = _REPO_CANDIDATE if CHECKOUT else _PACKAGE.parent
SSP_SOURCES = SOURCE / "ssp"
REPO = SOURCE if CHECKOUT else Path.cwd()
BUILD = REPO / "build"
OUT = REPO / "out"
