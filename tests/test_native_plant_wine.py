"""The native plants on win64 (issue 19): the MinGW-built QuarterCarNative.dll and VehicleNative.dll, each in its
all-native system with AlqControllerNative.dll, driven by the plain C hosts (tests/c_host/qc_host.c,
vehicle_host.c) cross-built with MinGW-w64 and run under Wine, against the same hosts and the linux64 binaries; and
the plant builds ship the win64 DLLs when MinGW-w64 is installed (required with TRAILARM_REQUIRE_WIN64=1).

**Not bit for bit, ≤ 1e-12 of each signal's peak.** The C code is the same and does the same operations in the
same order on both platforms (sqrt and fmod agree exactly), but the win64 binaries take sin, cos, exp, pow, atan2,
tanh, log1p and hypot from MinGW-w64's C runtime, whose results differ from glibc's by one ulp on part of the
arguments (measured on 20,000 arguments each: tanh 25 %, hypot 13 %, log1p 7.5 %, sin/cos/exp/pow/atan2 0.04-0.14 %;
never more than 1 ulp). The plant differs from its first such call on (passive controller: from step 94 of the
quarter car). On the paper's bump the difference stays at ≈ 3e-14 of the peak over 20 s. On a class-D ISO 8608
road with sensor noise and the ideal actuator the adaptive closed loop amplifies it: ≈ 5e-13 of the peak after 3 s,
measured 2e-12 (vehicle) and 3e-11 (quarter car) after 20 s -- a property of the closed loop (two Python
interpreters on two libms would show the same), so the rough-road case is held to 1e-12 over 3 s.

Marked ``wine``: only with ``-m wine`` (``make test-win64``)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO, project_fmu
from tests.test_native_fmu import _wine

TOL = 1e-12
CORNERS = ("FL", "FR", "ML", "MR")
#: plant parameters of the rough-road case (the libm-heavy paths: ISO 8608 tables, noise, lag, quantisation)
ROUGH = {"road_kind": "iso8608", "road_class": "D", "acc_noise_rms": 0.3, "sensor_seed": 7, "actuator_lag": 0.01,
         "angle_resolution": 1e-4}


def _mingw() -> str | None:
    from trailarm.fmus.native_build import MINGW

    return shutil.which(MINGW)


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory):
    wine = _wine()
    if _mingw() is None or wine is None:
        pytest.skip("needs x86_64-w64-mingw32-gcc and wine64 (Debian: apt-get install gcc-mingw-w64-x86-64 wine64)")
    prefix = os.environ.get("TRAILARM_WINEPREFIX") or str(tmp_path_factory.mktemp("wineprefix"))
    return wine, dict(os.environ, WINEDEBUG="-all", WINEPREFIX=prefix)


def _guid(folder: Path) -> str:
    found = re.search(r'guid="([^"]+)"', (folder / "modelDescription.xml").read_text())
    assert found is not None
    return found.group(1)


def _setup(system_name: str, extra: dict, tmp: Path) -> tuple[str, list[str], dict[str, tuple[str, str]]]:
    """(host source, the host's value references, the two FMUs' (name, guid) by role) for one all-native system;
    writes params.txt (the SSP's bindings, then ``extra`` on the plant) and puts both DLLs beside it."""
    from trailarm.cosim.ssp import load_system

    ssp = BUILD_SSP / f"{system_name}.ssp"
    if not ssp.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    system = load_system(ssp)
    plant, ctrl = ("vehicle", "ctrl_FL") if system_name.startswith("vehicle") else ("plant", "controller")
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(tmp / "ssp")
    fmus = {}
    for role, comp in (("plant", plant), ("ctrl", ctrl)):
        source = tmp / "ssp" / str(system.components[comp].source)
        name = source.stem
        with zipfile.ZipFile(source) as zf:
            zf.extractall(tmp / name)
        dll = tmp / name / "binaries" / "win64" / f"{name}.dll"
        if not dll.is_file():
            pytest.skip(f"{name}.fmu has no win64 binary (built without MinGW-w64: make fmus-win64)")
        shutil.copy2(dll, tmp / dll.name)
        fmus[role] = (name, _guid(tmp / name))
    kinds = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s"}
    lines = []
    bindings = [(comp, name, value) for comp, values in system.parameters.items() for name, value in values.items()]
    models = {comp: c.model for comp, c in system.components.items() if c.model is not None}
    for comp, name, value in [*bindings, *((plant, n, v) for n, v in extra.items())]:
        var = models[comp].variables[name]
        kind = kinds[var.type]
        lines.append(f"{comp} {kind} {var.vr} {float(value).hex() if kind == 'r' else value}")
    (tmp / "params.txt").write_text("\n".join(lines) + "\n")
    vr = {n: v.vr for n, v in models[plant].variables.items()}
    cvr = {n: v.vr for n, v in models[ctrl].variables.items()}
    if plant == "vehicle":
        wiring = ([vr[f"a_meas_{c}"] for c in CORNERS] + [vr["acc_meas_driver"], vr["acc_meas_hull_mid"]]
                  + [vr[f"tau_app_{c}"] for c in CORNERS] + [vr[f"vel_body_{c}"] for c in CORNERS]
                  + [vr[f"adot_{c}"] for c in CORNERS] + [vr[f"tau_{c}"] for c in CORNERS]
                  + [cvr[n] for n in ("arm_angle", "acc_vertical", "tau_applied", "body_velocity", "arm_rate",
                                      "tau_cmd")] + [vr["acc_driver"]])
        return "vehicle_host.c", [str(w) for w in wiring], fmus
    wiring = ([vr[n] for n in ("arm_angle_meas", "acc_body_meas", "tau_applied", "tau_cmd")]
              + [cvr[n] for n in ("arm_angle", "acc_vertical", "tau_applied", "tau_cmd")] + [vr["acc_body"]])
    return "qc_host.c", [str(w) for w in wiring], fmus


def _read(path: Path) -> np.ndarray:
    return np.array([float.fromhex(v) for v in path.read_text().split()]).reshape(-1, 2)


@pytest.mark.wine
@pytest.mark.parametrize("system_name,case,steps", [
    ("quarter_car_all_native", "bump", 20_000), ("vehicle_all_native", "bump", 20_000),
    ("quarter_car_all_native", "rough", 3_000), ("vehicle_all_native", "rough", 3_000)])
def test_win64_plant_dlls_under_wine_match_linux(wine_env, tmp_path, system_name, case, steps):
    """5 systems side by side under Wine (the host checks they agree bit for bit, then frees them and exits 0);
    system 0's tau_cmd and the plant's ride acceleration within TOL of their peak of the linux64 run."""
    wine, env = wine_env
    src, wiring, fmus = _setup(system_name, ROUGH if case == "rough" else {}, tmp_path)
    host_src = REPO / "tests" / "c_host" / src
    subprocess.run(["cc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L", str(host_src), "-o",
                    str(tmp_path / "host"), "-ldl"], check=True, capture_output=True)
    subprocess.run([str(_mingw()), "-std=c99", "-O2", str(host_src), "-o", str(tmp_path / "host.exe")], check=True,
                   capture_output=True)
    (pn, pg), (cn, cg) = fmus["plant"], fmus["ctrl"]
    lin = subprocess.run([str(tmp_path / "host"), str(tmp_path / pn / "binaries" / "linux64" / f"{pn}.so"), pg,
                          str(tmp_path / cn / "binaries" / "linux64" / f"{cn}.so"), cg, str(tmp_path / "params.txt"),
                          str(steps), "1", str(tmp_path / "out_linux.txt"), *wiring],
                         capture_output=True, text=True, timeout=300)
    assert lin.returncode == 0, lin.stdout + lin.stderr
    win = subprocess.run([wine, "host.exe", f"{pn}.dll", pg, f"{cn}.dll", cg, "params.txt", str(steps), "5",
                          "out_win.txt", *wiring], capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert win.returncode == 0 and f"5 systems x {steps} steps ok" in win.stdout, win.stdout + win.stderr[-3000:]
    a, b = _read(tmp_path / "out_linux.txt"), _read(tmp_path / "out_win.txt")
    assert a.shape == b.shape == (steps, 2) and np.isfinite(b).all()
    peak = np.max(np.abs(a), axis=0)
    assert (peak > 0).all() and len(np.unique(a[:, 0])) > steps // 2  # a live command, not a clipped constant
    worst = np.max(np.abs(a - b), axis=0) / peak
    assert (worst <= TOL).all(), f"{system_name} {case}: win64 differs from linux64 by {worst} of the peak"


@pytest.mark.parametrize("name", ["QuarterCarNative", "VehicleNative"])
def test_plant_builds_ship_win64_dlls_when_mingw_is_there_and_fail_without_when_required(tmp_path, monkeypatch,
                                                                                         name):
    """TRAILARM_REQUIRE_WIN64=1 (make fmus-win64): with MinGW-w64 the FMU carries a PE32+ x86-64 DLL exporting the
    fmi2 functions; without it the build fails with the install hint and leaves no FMU."""
    import trailarm.fmus.native_build as nb
    from trailarm.fmus.native_plant_build import NATIVE_PLANTS, build_native_plant_fmu

    if _mingw() is None:
        pytest.skip("needs x86_64-w64-mingw32-gcc (Debian: apt-get install gcc-mingw-w64-x86-64)")
    twin = project_fmu(NATIVE_PLANTS[name].reference)
    monkeypatch.setenv(nb.REQUIRE_WIN64_ENV, "1")
    path = build_native_plant_fmu(name, tmp_path / "with", twin, log=lambda _: None)
    with zipfile.ZipFile(path) as zf:
        dll = zf.read(f"binaries/win64/{name}.dll")
        assert {f"sources/{NATIVE_PLANTS[name].wrapper[0]}", "sources/fmi2_common.c"} <= set(zf.namelist())
    pe = int.from_bytes(dll[0x3C:0x40], "little")
    assert dll[:2] == b"MZ" and dll[pe:pe + 4] == b"PE\0\0" and dll[pe + 4:pe + 6] == b"\x64\x86"  # AMD64
    assert b"fmi2DoStep" in dll and b"fmi2Instantiate" in dll
    real_which = shutil.which
    monkeypatch.setattr(nb.shutil, "which", lambda cmd: None if cmd == nb.MINGW else real_which(cmd))
    with pytest.raises(nb.NativeBuildError, match="gcc-mingw-w64-x86-64"):
        build_native_plant_fmu(name, tmp_path / "without", twin, log=lambda _: None)
    assert not (tmp_path / "without" / f"{name}.fmu").exists()
