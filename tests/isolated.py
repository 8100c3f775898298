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


def run_isolated(code: str, timeout: float = 300.0) -> dict:
    """Run ``code`` in a new interpreter; it must print one JSON object as its last stdout line."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)
    if proc.returncode != 0:
        raise AssertionError(f"isolated run failed (rc {proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    return json.loads(lines[-1])


def project_fmu(name: str) -> Path:
    """Path of a built project FMU (``make fmus`` / ``trailarm build``), built on demand if missing."""
    path = BUILD_FMUS / f"{name}.fmu"
    if not path.is_file():
        subprocess.run([sys.executable, "-m", "cosim", "build", "--fmus-only", "--only", name], check=True, cwd=REPO)
    return path
