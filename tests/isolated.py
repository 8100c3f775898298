"""Run FMU-loading code in a fresh Python process (fmi-notes §1.3: pythonfmu FMUs share one interpreter and
``sys.modules``; a fresh process guarantees the FMU's own bundled code runs, never a stale or master-side copy)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BUILD_FMUS = REPO / "build" / "fmus"
BUILD_SSP = REPO / "build" / "ssp"


#: appended to every isolated script: skip interpreter exit handlers, where pythonfmu 0.7.0's library destructor
#: can corrupt the heap and abort an otherwise finished process (docs/performance.md)
_CLEAN_EXIT = "\nimport os as _os, sys as _sys\n_sys.stdout.flush(); _sys.stderr.flush(); _os._exit(0)\n"


def run_isolated(code: str, timeout: float = 300.0) -> dict:
    """Run ``code`` in a new interpreter; it must print one JSON object as its last stdout line."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code) + _CLEAN_EXIT], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO)
    if proc.returncode != 0:
        raise AssertionError(f"isolated run failed (rc {proc.returncode}):\n"
                             f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    return json.loads(lines[-1])


def project_fmu(name: str) -> Path:
    """Path of a built project FMU (``make fmus`` / ``trailarm build``), built on demand if missing."""
    path = BUILD_FMUS / f"{name}.fmu"
    if not path.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build", "--fmus-only", "--only", name], check=True, cwd=REPO)
    return path


_FMPY_MAIN = """
import os, sys, traceback
from fmpy.cli import main
sys.argv = ["fmpy", *sys.argv[1:]]
rc = 0
try:
    main()
except SystemExit as exc:
    rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
except BaseException:
    traceback.print_exc()
    rc = 1
sys.stdout.flush(); sys.stderr.flush()
os._exit(rc)
"""


def fmpy_cli(*args: str) -> subprocess.CompletedProcess:
    """Run the fmpy command line (``fmpy validate|simulate ...``) in a fresh process (fmpy's own ``main``; the
    process ends with ``os._exit`` so that pythonfmu's exit-time heap corruption cannot fail a finished run)."""
    return subprocess.run([sys.executable, "-c", _FMPY_MAIN, *args], capture_output=True, text=True, cwd=REPO)


_LIBCOSIM = """
import json, sys
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.WARNING)
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
path, steps, wanted = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
ex = CosimExecution.from_ssp_file(path)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
index = {s.name.decode(): s.index for s in ex.slave_infos()}
rows = []
for _ in range(steps):
    assert ex.step()
    rows.append([obs.last_real_values(index[c], [vr])[0] for c, vr in wanted])
print(json.dumps(rows))
sys.stdout.flush()
import os
os._exit(0)
"""


def run_libcosim(path: Path, wanted: list[tuple[str, int]], steps: int, timeout: float = 600.0):
    """Run an SSP with libcosim (an independent C++ master) in a fresh process for ``steps`` steps of the SSP's own
    step size; returns the (steps x len(wanted)) array of the Real variables ``wanted`` = [(component, vr), ...]."""
    import numpy as np

    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(_LIBCOSIM), str(path), str(steps),
                           json.dumps(wanted)], capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"libcosim run failed (rc {proc.returncode}):\n{proc.stderr[-3000:]}")
    return np.array(json.loads(proc.stdout.strip().splitlines()[-1]))
