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


REPEAT = 20  # issue 21: every pythonfmu FMU, absolute and relative FMU folder, 20 runs each
PYTHONFMU_FMUS = ["AlqController", "QuarterCar", "Vehicle"]


def _python_env() -> dict:
    return {**os.environ, "LD_PRELOAD": str(_libpython()), "PYTHONPATH": sysconfig.get_paths()["purelib"]}


@pytest.mark.parametrize(("name", "runs"), [(n, 3) for n in PYTHONFMU_FMUS] + [
    pytest.param(n, REPEAT, marks=pytest.mark.soak) for n in PYTHONFMU_FMUS])  # 20 x 2 x 3 runs: ~100 s, make soak
def test_the_exit_guard_registers_with_absolute_and_relative_fmu_folders(host, name, runs, tmp_path):
    """The guard is found in <id>_pythonfmu.so (behind the status adapter <id>.so): every run from an absolute and
    from a relative FMU folder exits 0 after all its steps. On this machine the unguarded exit happens to return 0
    as well (the corruption is silent unless something frees afterwards), so the proof that the guard runs is the
    valgrind test below."""
    folder, guid = _unzip(project_fmu(name), tmp_path / name)
    for where, cwd in ((str(folder), None), (name, str(tmp_path))):
        for run in range(runs):
            proc = subprocess.run([str(host), where, name, guid, "20"], capture_output=True, text=True,
                                  env=_python_env(), cwd=cwd, timeout=120)
            assert proc.returncode == 0, f"{where} run {run}: rc {proc.returncode}\n{proc.stderr[-3000:]}"
            assert "steps=20 status=OK" in proc.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="no valgrind")
@pytest.mark.parametrize("name", [n if n == "QuarterCar" else pytest.param(n, marks=pytest.mark.soak)
                                  for n in PYTHONFMU_FMUS])  # ~30 s each under valgrind: two in make soak
def test_no_invalid_access_at_exit_under_valgrind(host, name, tmp_path):
    """valgrind memcheck: no invalid read/write in pythonfmu's exit path (finalizePythonInterpreter, the exit
    handlers, the library destructors). With the guard off (TRAILARM_NO_EXIT_GUARD=1) the same run shows the read
    into the freed PyState block -- the check can fail."""
    folder, guid = _unzip(project_fmu(name), tmp_path / name)

    def exit_path_errors(env: dict) -> list[str]:
        return _exit_path_errors(host, name, guid, tmp_path, env)

    assert exit_path_errors(_python_env()) == []
    if name == "QuarterCar":  # the control: the unguarded exit path is caught by the same check
        unguarded = {**_python_env(), "TRAILARM_NO_EXIT_GUARD": "1"}
        assert exit_path_errors(unguarded) != []



def _exit_path_errors(host: Path, name: str, guid: str, cwd: Path, env: dict, *mode: str) -> list[str]:
    """valgrind's invalid reads/writes in the exit path of a C-host run (FMU folder ``cwd/name``)."""
    proc = subprocess.run(["valgrind", "--error-exitcode=99", str(host), name, name, guid, "5", *mode],
                          capture_output=True, text=True, env=env, cwd=str(cwd), timeout=600)
    assert "steps=5 status=OK" in proc.stdout, proc.stderr[-3000:]
    records = re.split(r"==\d+== \n", proc.stderr)
    return [r for r in records if re.search(r"Invalid (read|write)", r)
            and re.search(r"finalizePythonInterpreter|__run_exit_handlers|_dl_fini", r)]


@pytest.mark.soak
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="no valgrind")
def test_a_host_may_call_the_forwarded_finalize_itself(host, tmp_path):
    """The status adapter (<id>.so) forwards pythonfmu's finalizePythonInterpreter(): a C host that calls it after its
    last fmi2FreeInstance (fmu_host ... finalize) exits without an invalid access even with the guard off."""
    folder, guid = _unzip(project_fmu("QuarterCar"), tmp_path / "QuarterCar")
    env = {**_python_env(), "TRAILARM_NO_EXIT_GUARD": "1"}
    assert _exit_path_errors(host, "QuarterCar", guid, tmp_path, env, "finalize") == []


PY_HOST = """
import os, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
d, steps, vrs = sys.argv[1], int(sys.argv[2]), [int(v) for v in sys.argv[3].split(",")]
md = read_model_description(d)
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="host")
s.instantiate()
s.setupExperiment(startTime=0.0, stopTime=steps * 1e-3)
s.enterInitializationMode()
s.exitInitializationMode()
for n in range(steps):
    s.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
for vr, v in zip(vrs, s.getReal(vrs), strict=True):
    print(f"real[{vr}]={v!r}")
sys.stdout.flush()
os._exit(0)
"""


def test_vehicle_exudyn_runs_in_a_c_host_as_in_python(host, tmp_path):
    """Exudyn's pybind11 module deadlocked on the GIL in a non-Python host (fmi2ExitInitializationMode never
    returned): the face now runs Exudyn's calls on a Python-started thread there (exit_guard.PythonThread). The C host
    takes 300 steps from an absolute and a relative folder, exits 0, and its outputs equal a Python host's (fmpy) bit
    for bit; every run under a timeout, so a hang fails the test instead of stalling it."""
    pytest.importorskip("exudyn")
    from fmpy import read_model_description

    folder, guid = _unzip(project_fmu("VehicleExudyn"), tmp_path / "VehicleExudyn")
    md = read_model_description(str(folder))
    names = ("acc_driver", "heave", "a_FL", "p_FL")
    vrs = ",".join(str(v.valueReference) for v in md.modelVariables if v.name in names)
    ref = subprocess.run([sys.executable, "-c", PY_HOST, str(folder), "300", vrs], capture_output=True, text=True,
                         timeout=120)
    want = dict(re.findall(r"real\[(\d+)\]=(\S+)", ref.stdout))
    assert len(want) == 4, ref.stdout + ref.stderr
    for where, cwd in ((str(folder), None), ("VehicleExudyn", str(tmp_path))):
        proc = subprocess.run([str(host), where, "VehicleExudyn", guid, "300"], capture_output=True, text=True,
                              env={**_python_env(), "FMU_HOST_REAL_VRS": vrs}, cwd=cwd, timeout=60)
        assert proc.returncode == 0 and "steps=300 status=OK" in proc.stdout, proc.stderr[-3000:]
        got = dict(re.findall(r"real\[(\d+)\]=(\S+)", proc.stdout))
        assert {k: float(v) for k, v in got.items()} == {k: float(v) for k, v in want.items()}
