"""A generic FMI 2.0 co-simulation master: SSP 1.0 systems of FMU 2.0 CS units stepped at a fixed step.

* :mod:`trailarm.cosim.ssp` -- SSP/SSD/SSV: the data model, reading, validation, parameter binding and writing;
* :mod:`trailarm.cosim.fmi` -- FMU archives and instances over FMPy's raw FMI 2.0 calls;
* :mod:`trailarm.cosim.archive` -- safe, budgeted ZIP extraction into private temporary folders;
* :mod:`trailarm.cosim.graph` -- feedthrough edges, the Gauss-Seidel order, algebraic loops;
* :mod:`trailarm.cosim.buses` -- the contiguous value buses, transfers and recording plans of a run;
* :mod:`trailarm.cosim.stepping` -- the Jacobi and Gauss-Seidel step loops on an integer step counter;
* :mod:`trailarm.cosim.master` -- :class:`~trailarm.cosim.master.Master`: initialization, run, observers' API;
* :mod:`trailarm.cosim.signals` -- SIGINT/SIGTERM stop a run at a step boundary;
* :mod:`trailarm.cosim.recorder`, :mod:`trailarm.cosim.output` -- streamed CSV + JSON sidecar results, progress
  bar, step hooks, atomic locked output files.

Knows nothing of this project's models, controller or ride metrics: it imports only the standard library, numpy,
lxml, fmpy, tqdm and the root modules every layer may use (:mod:`trailarm.errors`: its errors derive from
``TrailarmError``; :mod:`trailarm.version`: the revision in the results' sidecar). ``tests/test_architecture.py``
checks it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> the module that defines it (imported on first use: ``import trailarm.cosim.ssp`` stays cheap)
_EXPORTS = {
    **dict.fromkeys(("Master", "simulate", "StopOnSignals", "Interrupted"), "trailarm.cosim.master"),
    **dict.fromkeys(("System", "SspError", "load_system"), "trailarm.cosim.ssp"),
    **dict.fromkeys(("Recorder", "Results", "ProgressBar"), "trailarm.cosim.recorder"),
    **dict.fromkeys(("CosimError", "FmuFormatError"), "trailarm.cosim.fmi"),
}

if TYPE_CHECKING:
    from trailarm.cosim.fmi import CosimError, FmuFormatError
    from trailarm.cosim.master import Interrupted, Master, StopOnSignals, simulate
    from trailarm.cosim.recorder import ProgressBar, Recorder, Results
    from trailarm.cosim.ssp import SspError, System, load_system

__all__ = ["CosimError", "FmuFormatError", "Interrupted", "Master", "ProgressBar", "Recorder", "Results", "SspError",
           "StopOnSignals", "System", "load_system", "simulate"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'trailarm.cosim' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
