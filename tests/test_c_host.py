"""The project FMUs in a host with no Python of its own (issue 13, item 7; docs/reliability.md "FMUs in C hosts").

tests/hosts/fmu_host.c is compiled with the system C compiler; it dlopen()s an unzipped FMU, instantiates it, steps
2,000 x 1 ms, terminates, frees and returns from main, so the process goes through the normal C exit path (exit
handlers, library destructors) where pythonfmu 0.7.0 used to corrupt the heap (abort, rc 134, in 5 of 5 runs of
AlqController.fmu). Each FMU runs three times; every run must exit 0 after all its steps. The host needs the
libpython of this interpreter preloaded and the environment's site-packages on PYTHONPATH (fmi-notes §1.3).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from isolated import project_fmu  # noqa: E402

RUNS = 3


def _libpython() -> Path | None:
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if folder and name and (Path(folder) / name).is_file() and ".so" in name:
            return Path(folder) / name
    return None


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    if _libpython() is None:
        pytest.skip("this Python has no shared libpython to preload")
    exe = tmp_path_factory.mktemp("host") / "fmu_host"
    subprocess.run([cc, "-O1", "-Wall", "-o", str(exe), str(HERE / "hosts" / "fmu_host.c"), "-ldl"], check=True)
    return exe


def _unzip(fmu: Path, dest: Path) -> tuple[Path, str]:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    guid = re.search(r'guid="([^"]+)"', (dest / "modelDescription.xml").read_text()).group(1)
    return dest, guid


@pytest.mark.parametrize("name", ["AlqController", "QuarterCar", "Vehicle", "AlqControllerNative"])
def test_project_fmu_steps_and_exits_cleanly_in_a_c_host(host, name, tmp_path):
    folder, guid = _unzip(project_fmu(name), tmp_path / name)
    site = sysconfig.get_paths()["purelib"]
    env = {**os.environ, "LD_PRELOAD": str(_libpython()), "PYTHONPATH": site}
    if name == "AlqControllerNative":  # the C controller FMU: no Python at all in the host process
        env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    for run in range(RUNS):
        proc = subprocess.run([str(host), str(folder), name, guid, "2000"], capture_output=True, text=True,
                              env=env, timeout=300)
        assert proc.returncode == 0, f"run {run}: rc {proc.returncode}\n{proc.stdout}\n{proc.stderr[-3000:]}"
        assert "steps=2000 status=OK" in proc.stdout
