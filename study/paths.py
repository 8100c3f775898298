"""Where the application finds its sources and writes its outputs.

``SOURCE`` is the folder that holds the packaged sources (``plant/``, ``ssp/``, ...): the repository root in a source
checkout (editable install), ``site-packages/trailarm`` in an installed wheel. Outputs (``build/``, ``out/``) go to
the repository root in a checkout and to the current directory otherwise, never into site-packages.
"""

from __future__ import annotations

from pathlib import Path

import trailarm.plant

SOURCE = Path(trailarm.plant.__file__).resolve().parent.parent
SSP_SOURCES = SOURCE / "ssp"
CHECKOUT = (SOURCE / "pyproject.toml").is_file()
REPO = SOURCE if CHECKOUT else Path.cwd()
BUILD = REPO / "build"
OUT = REPO / "out"
