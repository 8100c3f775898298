"""The pythonfmu status adapter (fmus/pyfmu_status/pyfmu_status.c) over a mock of pythonfmu's library: a doStep
that pythonfmu would report as fmi2Discard, and a call during which the FMU logged an error, become fmi2Error; other
calls keep their status; messages of status warning or worse reach a host that switched logging off, OK messages
do not; a '%' reaches the host doubled (printf-safe). The real pythonfmu path is covered by the FMU tests
(test_fmu_layer.py, test_fmu_quarter_car.py, test_master*.py). Linux always; win64 under Wine with ``-m wine``."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.isolated import REPO

C_HOST = REPO / "tests" / "c_host"
ADAPTER = REPO / "fmus" / "trailarm" / "fmus" / "pyfmu_status" / "pyfmu_status.c"


def _build(tmp: Path, cc: str, windows: bool) -> tuple[Path, Path]:
    from trailarm.fmus.native_build import compile_shared, fmi2_header_dir

    ext = ".dll" if windows else ".so"
    compile_shared([C_HOST / "mock_pythonfmu.c"], fmi2_header_dir(), tmp / f"Model_pythonfmu{ext}", cc, windows)
    compile_shared([ADAPTER], fmi2_header_dir(), tmp / f"Model{ext}", cc, windows, extra=[] if windows else ["-ldl"])
    host = tmp / ("adapter_host.exe" if windows else "adapter_host")
    cmd = [cc, "-std=c99", f"-I{fmi2_header_dir()}", str(C_HOST / "adapter_host.c"), "-o", str(host)]
    subprocess.run(cmd + ([] if windows else ["-D_POSIX_C_SOURCE=200809L", "-ldl"]), check=True, capture_output=True)
    return host, tmp / f"Model{ext}"


def _check(stdout: str) -> None:
    lines = stdout.replace("\r", "").splitlines()
    status = {ln.split()[1]: int(ln.split()[2]) for ln in lines if ln.startswith("status ")}
    assert status == {"setup": 0, "enter": 0, "set_good": 0, "set_bad": 3, "exit": 0, "step_ok": 0, "step_bad": 3,
                      "get": 0, "terminate": 0}, status
    assert "value 42" in lines
    logs = [ln for ln in lines if ln.startswith("log ")]
    assert "log 3 k = -1 refused: must be > 0 (100%% sure)" in logs  # one '%' meant, doubled for printf hosts
    assert "log 3 communication step size refused: not a multiple of 0.001 s" in logs
    assert not any("stepped" in ln or "initialised" in ln for ln in logs)  # OK messages: host logging is off


def test_adapter_maps_refusals_to_error_linux(tmp_path):
    host, lib = _build(tmp_path, "cc", windows=False)
    proc = subprocess.run([str(host), str(lib)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    _check(proc.stdout)


@pytest.mark.wine
def test_adapter_maps_refusals_to_error_win64_under_wine(tmp_path):
    from tests.test_native_fmu import _wine
    from trailarm.fmus.native_build import MINGW

    wine = _wine()
    if not shutil.which(MINGW) or wine is None:
        pytest.skip(f"needs {MINGW} and wine64 (Debian: apt-get install gcc-mingw-w64-x86-64 wine64)")
    host, lib = _build(tmp_path, MINGW, windows=True)
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(Path(os.environ.get("TRAILARM_WINEPREFIX",
                                                                                tmp_path / "wineprefix"))))
    proc = subprocess.run([wine, str(host), lib.name], capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    _check(proc.stdout)
