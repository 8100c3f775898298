"""AlqControllerNative.fmu (controller/native + fmus/native): back to back with the Python reference AlqChannel,
interface identity with AlqController.fmu, FMI behaviour, portability (no Python in the binary, a plain C host,
win64 under Wine).

Back-to-back inputs (docs/controller-fmu.md, "Keeping C and Python in step"): the controller inputs of the Python
in-process closed loops (study/inprocess.py) on every paper road case for the quarter car and the vehicle (eq. 4 and
the anchored reference with its governor), and random sequences that exercise saturation, measured torque, reference
switching across the observer grid, the governor, the skyhook mode, the other modes and the optional estimator
features. Both implementations get the same inputs; every output must agree to TOL of its peak (a readable
message) and bit for bit over the whole sequence: the per-step arithmetic is the same operations in the same order,
and so are the matrix exponential behind Phi and Gamma (controller/linalg.expm) and the initial LQ design
(controller/linalg.care3: Bass gain + Kleinman iterations), both in plain floats on the Python side."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests.isolated import REPO, project_fmu
from tests.native_support import (
    OUTPUTS,
    NativeController,
    assert_native_refuses,
    python_outputs,
    relative_errors,
    replay,
)
from tests.native_support import capturing_logger as _capturing_logger

#: issue 12: <= 1e-12 of each signal's peak (measured: 0, bit for bit on every sequence; the tests also require that)
TOL = 1e-12
HOST_SRC = REPO / "tests" / "c_host" / "fmu_host.c"


@pytest.fixture(scope="module")
def native():
    return project_fmu("AlqControllerNative")


@pytest.fixture(scope="module")
def extracted(native, tmp_path_factory):
    d = tmp_path_factory.mktemp("native_fmu")
    with zipfile.ZipFile(native) as zf:
        zf.extractall(d)
    return d


def _guid(extracted: Path) -> str:
    from fmpy import read_model_description

    return read_model_description(str(extracted / "modelDescription.xml")).guid


def _assert_back_to_back(values, y, acc, tau, label, vel=None, rate=None, instrument=None):
    nat, py = replay(values, y, acc, tau, vel, rate, instrument)
    errors = relative_errors(nat, py)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= TOL, f"{label}: {worst} differs by {errors[worst]:.3g} of its peak ({errors})"
    # bit for bit from the first sample (same operations in the same order, the initial LQ design included)
    differing = np.nonzero(np.any(nat != py, axis=1))[0]
    assert len(differing) == 0, \
        f"{label}: native and Python outputs differ at {len(differing)} steps, first {differing[0]} of {len(y)}"
    return nat, py


# ---------------------------------------------------------------------------------------------- back to back
@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_back_to_back_vehicle_paper_case(case_name):
    from trailarm.plant.roads import make_road
    from trailarm.study.cases import CASES
    from trailarm.study.inprocess import CHANNEL_ACC, CORNERS, run_vehicle, vehicle_channel_values

    case = CASES[case_name]
    road = make_road(case.road_kind, h=0.04, mode="space", speed=case.speed)
    record = [f"a_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS] + ["acc_driver", "acc_hull_mid"]
    out = run_vehicle(road=road, stop_time=case.stop_time, speed=case.speed, record=record)
    seen = set()
    for c in CORNERS:  # the controller reads the outputs at t_n before the plant steps: samples 0 .. N-1
        y, acc, tau = out[f"a_{c}"][:-1], out[CHANNEL_ACC[c]][:-1], out[f"tau_app_{c}"][:-1]
        key = (y.tobytes(), acc.tobytes(), tau.tobytes())
        if key in seen:  # left/right mirror channels with identical inputs: compared once
            continue
        seen.add(key)
        nat, _ = _assert_back_to_back(vehicle_channel_values(c), y, acc, tau, f"{case_name} {c}")
        assert np.max(np.abs(nat[:, 0])) > 100.0  # a real closed-loop torque history, not a quiet channel


@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_back_to_back_quarter_car_paper_case(case_name):
    from trailarm.study.cases import CASES
    from trailarm.study.inprocess import quarter_car_values, run_quarter_car

    case = CASES[case_name]
    overrides = {"plant.road_kind": case.road_kind, "plant.road_speed": case.speed, "plant.road_mode": "space"}
    out = run_quarter_car(stop_time=case.stop_time, overrides=overrides)
    _, ctrl = quarter_car_values(overrides)
    nat, py = _assert_back_to_back(ctrl, out["arm_angle"][:-1], out["acc_body"][:-1], out["tau_applied"][:-1],
                                   case_name)
    np.testing.assert_array_equal(py[:, 0], out["tau_cmd"][1:])  # the replay is the closed loop's own channel


def _governor_counter(moved: list):
    """Instrument a Python channel: append 1 to ``moved`` whenever its reference governor moves the reference."""
    def instrument(ch):
        original = ch._govern

        def counting(r, u_bar, tau_r, k):
            out = original(r, u_bar, tau_r, k)
            if out[0] != r:
                moved.append(1)
            return out
        ch._govern = counting
    return instrument


@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_back_to_back_vehicle_paper_case_anchored(case_name):
    """The anchored, saturation-aware ALQ (study/evaluation.py ANCHORED, the tuned set) with adaptation and the 5 kN m
    actuator on the paper roads: the governor acts in the closed loop (counted on the replayed Python channel)."""
    from trailarm.plant.roads import make_road
    from trailarm.plant.vehicle_params import VehicleParams
    from trailarm.study.cases import CASES
    from trailarm.study.evaluation import ANCHORED
    from trailarm.study.inprocess import CHANNEL_ACC, CORNERS, run_vehicle, vehicle_channel_values

    case = CASES[case_name]
    road = make_road(case.road_kind, h=0.04, mode="space", speed=case.speed)
    record = [f"a_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS] + ["acc_driver", "acc_hull_mid"]
    # with adaptation (gamma 1e3, the evaluation's alq baseline), so that the vehicle cases also exercise the estimator
    # (the vehicle SSP's default is the fixed model, gamma = 0; the eq. 4 cases above run it as shipped)
    values = {c: vehicle_channel_values(c, {**ANCHORED, "tau_max": 5000.0, "gamma": 1.0e3}) for c in CORNERS}
    out = run_vehicle(road=road, stop_time=case.stop_time, speed=case.speed, record=record, channel_values=values,
                      vehicle_params=VehicleParams(tau_max=5000.0))
    seen, moved = set(), []
    for c in CORNERS:
        y, acc, tau = out[f"a_{c}"][:-1], out[CHANNEL_ACC[c]][:-1], out[f"tau_app_{c}"][:-1]
        key = (y.tobytes(), acc.tobytes(), tau.tobytes())
        if key in seen:
            continue
        seen.add(key)
        nat, _ = _assert_back_to_back(values[c], y, acc, tau, f"{case_name} {c} anchored",
                                      instrument=_governor_counter(moved))
        assert np.max(np.abs(nat[:, 0])) > 100.0
    if case_name == "bump_25":  # measured: 78 governed samples (FL); the other roads stay below 0.9 tau_max
        assert len(moved) > 20, "the governor never acted: the test does not cover it"


@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_back_to_back_quarter_car_paper_case_anchored(case_name):
    """quarter_car.ssp's channel with the anchored reference and a 2 kN m limit (governor) on the paper roads."""
    from trailarm.study.cases import CASES
    from trailarm.study.evaluation import ANCHORED
    from trailarm.study.inprocess import quarter_car_values, run_quarter_car

    case = CASES[case_name]
    overrides = {"plant.road_kind": case.road_kind, "plant.road_speed": case.speed, "plant.road_mode": "space",
                 "controller.tau_max": 2000.0, "controller.use_measured_torque": True,
                 **{f"controller.{k}": v for k, v in ANCHORED.items()}}
    out = run_quarter_car(stop_time=case.stop_time, overrides=overrides)
    _, ctrl = quarter_car_values(overrides)
    moved: list = []
    nat, py = _assert_back_to_back(ctrl, out["arm_angle"][:-1], out["acc_body"][:-1], out["tau_applied"][:-1],
                                   f"{case_name} anchored", instrument=_governor_counter(moved))
    np.testing.assert_array_equal(py[:, 0], out["tau_cmd"][1:])  # the replay is the closed loop's own channel
    np.testing.assert_array_equal(py[:, 1], out["reference"][1:])
    if case_name != "sine_25":  # measured governed samples: bump 327, ramp 215, sine_70 68, sine_25 0 (max 1.2 kN m)
        assert len(moved) > 20, len(moved)


RANDOM_SETS = {
    "saturated_measured_torque": dict(tau_max=40.0, use_measured_torque=True),
    "ordinary_newton_leakage": dict(mode="ordinary_alq", gain_update="newton", sigma0=2.0, sigma_m0=0.05,
                                    dead_zone=1e-5, gain_update_steps=3),
    "zoh_scaled_offset": dict(foh=False, torque_scale=500.0, tau0=120.0, ref_change_tol=1e-4, hf_cutoff=1e30,
                              k_ref=0.8),
    "passive": dict(mode="passive", tau_max=1e30),
    # issue 10: the anchored reference with the governor acting (saturation, measured torque), the unfiltered anchor
    # (anchor_cutoff = 1e30 = inf) without governor, and the skyhook mode with strut-damping cancellation
    "anchored_governor_measured": dict(reference_form="anchored", velocity_gain=8.0, velocity_cutoff=0.3,
                                       headroom=0.8, tau_max=40.0, use_measured_torque=True),
    "anchored_unfiltered_ordinary_newton": dict(reference_form="anchored", anchor_cutoff=1e30, mode="ordinary_alq",
                                                gain_update="newton", velocity_gain=3.0, hf_cutoff=1e30,
                                                use_measured_torque=True),
    "anchored_zoh_scaled_offset": dict(reference_form="anchored", foh=False, torque_scale=500.0, tau0=120.0,
                                       ref_change_tol=1e-4, velocity_gain=5.0, anchor_cutoff=0.5, tau_max=300.0,
                                       headroom=1.0),
    "skyhook_cancellation_saturated": dict(mode="skyhook", skyhook_c=1.5e4, arm_length=0.48, strut_lever=0.21,
                                           strut_c1=3.0e3, strut_c2_bump=2.0e4, strut_c2_reb=6.0e4, tau_max=2500.0,
                                           use_measured_torque=True),
}


#: fixed seed per set (the inputs of a set do not change when sets are added)
RANDOM_SEEDS = {"ordinary_newton_leakage": 11, "passive": 12, "saturated_measured_torque": 13, "zoh_scaled_offset": 14,
                "anchored_governor_measured": 15, "anchored_unfiltered_ordinary_newton": 16,
                "anchored_zoh_scaled_offset": 17, "skyhook_cancellation_saturated": 18}
#: sets whose reference governor must act (anchored form, mode alq, finite tau_max)
GOVERNED = ("anchored_governor_measured", "anchored_zoh_scaled_offset")


@pytest.mark.parametrize("name", sorted(RANDOM_SETS))
def test_back_to_back_random_inputs(name):
    """Random arm angle and acceleration (piecewise constant with jumps, so the reference switches and crosses
    r_mid), random measured torque, random body velocity and arm rate (skyhook); 4 s per parameter set."""
    rng = np.random.default_rng(RANDOM_SEEDS[name])
    n = 4000
    y = 0.45 + 0.06 * np.sin(np.arange(n) * 0.004) + np.cumsum(rng.normal(0.0, 4e-4, n))
    acc = np.repeat(rng.normal(0.0, 2.5, n // 50), 50) + rng.normal(0.0, 0.3, n)
    tau = rng.normal(0.0, 30.0, n)
    vel = np.repeat(rng.normal(0.0, 0.4, n // 40), 40) + rng.normal(0.0, 0.02, n)
    rate = np.repeat(rng.normal(0.0, 1.5, n // 25), 25) + rng.normal(0.0, 0.05, n)
    values = dict(RANDOM_SETS[name])
    moved: list = []
    nat, py = _assert_back_to_back(values, y, acc, tau, name, vel, rate, _governor_counter(moved))
    ref, tau_cmd = py[:, 1], py[:, 0]
    if values.get("mode") == "skyhook":  # no reference, estimator or gain update: the torque law alone
        assert np.all(ref == 0.45) and np.all(py[:, 8] == 0.0)
        assert np.sum(np.abs(tau_cmd) == values["tau_max"]) > 100
        assert np.sum(rate > 0) > 1000 and np.sum(rate < 0) > 1000  # both orifice coefficients used
        return
    assert ref.min() < 0.475 < ref.max()  # the reference crossed r_mid: both interpolation branches used
    if name in GOVERNED:  # the governor moved the reference on many samples and holds the torque at the headroom
        hl = values["headroom"] * values["tau_max"]
        assert len(moved) > 500, len(moved)
        assert np.sum(np.abs(np.abs(tau_cmd) - hl) <= 1e-9 * hl) > 500
    else:
        assert not moved
        if "tau_max" in values and values["tau_max"] < 1e3:
            assert np.sum(np.abs(tau_cmd) == values["tau_max"]) > 100  # saturated for a good part of the run
    if values.get("mode") == "passive":
        assert np.all(nat[:, 0] == 0.0)


# ---------------------------------------------------------------------------------------------- interface
def test_same_interface_as_the_pythonfmu_controller(native):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native)) == []
    ref = read_model_description(str(project_fmu("AlqController")))
    md = read_model_description(str(native))

    def table(m):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit, v.description,
                 v.start) for v in m.modelVariables]

    assert table(md) == table(ref)
    assert [(u.variable.name, [d.name for d in u.dependencies or []]) for u in md.outputs] == \
        [(u.variable.name, [d.name for d in u.dependencies or []]) for u in ref.outputs]
    assert md.coSimulation.modelIdentifier == "AlqControllerNative"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.guid != ref.guid and md.guid.startswith("{")


def test_start_values_are_the_c_defaults(native):
    """Every parameter and input read back after instantiation equals the modelDescription start value."""
    nat = NativeController()
    try:
        s = nat.slave
        for v in nat.md.modelVariables:
            if v.causality not in ("parameter", "input"):
                continue
            get = {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean, "String": s.getString}
            got = get[v.type]([v.valueReference])[0]
            want = {"Real": float, "Integer": int, "Boolean": lambda x: x in ("true", True),
                    "String": str}[v.type](v.start)
            got = got.decode() if isinstance(got, bytes) else got
            assert got == want, v.name
    finally:
        nat.free()


def test_binary_has_no_python_and_sources_compile(extracted, tmp_path):
    so = extracted / "binaries" / "linux64" / "AlqControllerNative.so"
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = sorted({line.split()[0] for line in ldd.splitlines() if line.strip()})
    assert all(lib.split(".so")[0] in ("linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64") for lib in libs), libs
    assert b"python" not in so.read_bytes().lower() and b"numpy" not in so.read_bytes().lower()
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines()}
    assert exported and all(name.startswith("fmi2") for name in exported)  # nothing else leaks into the host
    sources = sorted((extracted / "sources").glob("*.c"))
    assert {p.name for p in sources} >= {"alq_channel.c", "alq_estimator.c", "alq_lq.c", "alq_observer.c",
                                          "alq_reference.c", "alq_linalg.c", "alq_params.c", "alq_fmu.c"}
    for src in sources:  # the FMU's C files compile on their own (a host without our build can use sources/)
        subprocess.run(["cc", "-std=c99", "-c", "-I", str(extracted / "sources"), str(src), "-o",
                        str(tmp_path / (src.stem + ".o"))], check=True, capture_output=True)


# ---------------------------------------------------------------------------------------------- FMI behaviour
def test_state_steps_nan_and_parameter_refusal():
    from ctypes import c_double

    msgs: list = []
    nat = NativeController({"tau_max": 60.0}, logger=_capturing_logger(msgs))
    nat.initialize(0.45)
    s, do = nat.slave, nat.slave.dll.fmi2DoStep
    inputs = [(0.45 + 0.03 * math.sin(k * 0.01), 2.0 * math.cos(k * 0.013), 0.0) for k in range(1200)]
    for k in range(400):
        nat.step(*inputs[k])
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    a = [nat.step(*inputs[k]) for k in range(400, 800)]
    s.setFMUstate(state)
    nat.n = 400
    b = [nat.step(*inputs[k]) for k in range(400, 800)]
    s.setFMUstate(s.deSerializeFMUstate(blob))
    nat.n = 400
    c = [nat.step(*inputs[k]) for k in range(400, 800)]
    assert a == b == c
    # a 5 ms step = five 1 ms samples with the inputs held, bit for bit
    s.setFMUstate(state)
    nat.n = 400
    for _ in range(5):
        fine = nat.step(*inputs[400])
    s.setFMUstate(state)
    s.setReal(nat._in, [*inputs[400], 0.0, 0.0])
    assert do(s.component, c_double(0.4), c_double(0.005), 1) == 0
    assert nat.outputs() == fine
    # refusals: fmi2Error with a message naming the thing
    assert do(s.component, c_double(0.405), c_double(0.0015), 1) == 3
    assert s.dll.fmi2SetReal(s.component, (nat.slave.dll.fmi2SetReal.argtypes[1]._type_ * 1)(nat.vr["acc_vertical"]),
                             1, (c_double * 1)(math.nan)) == 3
    assert do(s.component, c_double(0.406), c_double(0.001), 1) == 3  # communication point does not continue
    text = "\n".join(m for _, m in msgs)
    assert "communication step size 0.0015 s refused" in text and "integer multiple of 0.001 s" in text
    assert "input acc_vertical = nan refused" in text
    assert "expected currentCommunicationPoint = 0.405" in text
    assert "%" not in text
    nat.free()
    # invalid parameter set: refused at exitInitializationMode naming the field and its limit
    msgs.clear()
    bad = NativeController({"r_min": 0.8}, logger=_capturing_logger(msgs))
    status = bad.slave.dll.fmi2ExitInitializationMode(bad.slave.component)
    assert status == 3
    assert any("AlqParams.r_min must be < r_max (got r_min=0.80000000000000004, r_max=0.69999999999999996)" in m
               for _, m in msgs), msgs
    bad.slave.freeInstance()


@pytest.mark.parametrize("bad", [{"reference_form": "eq5"}, {"mode": "sky_hook"}, {"headroom": 1.5},
                                 {"anchor_cutoff": -1.0}, {"velocity_cutoff": 0.0}, {"arm_length": 0.0},
                                 {"strut_c2_reb": -2.0}, {"velocity_gain": -1.0}])
def test_issue10_parameter_refusals_name_the_field_like_python(bad):
    """An invalid issue-10 parameter fails exitInitializationMode with the message of AlqParams' ValueError (up to
    the formatting of the offending number)."""
    from trailarm.study.inprocess import alq_params

    with pytest.raises(ValueError) as err:
        alq_params(bad)
    want = str(err.value).split(" (got")[0].split(" (use")[0]
    assert_native_refuses(bad, want)


def test_many_instances_in_one_process_are_independent():
    """20 instances alive at once, different parameters, stepped interleaved: each equals a lone Python channel."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    n_inst, n = 20, 300
    sets = [{"tau_max": 20.0 + 10.0 * i, "lq_weight": 1e-4 * (1 + i % 3)} for i in range(n_inst)]
    nats = [NativeController(v, name=f"c{i}") for i, v in enumerate(sets)]
    chans = [AlqChannel(alq_params(v)) for v in sets]
    for nat, ch in zip(nats, chans, strict=True):
        nat.initialize(0.45)
        ch.reset(0.45)
    got, want = np.empty((n, n_inst)), np.empty((n, n_inst))
    for k in range(n):
        y, acc = 0.45 + 0.02 * math.sin(0.02 * k), 3.0 * math.sin(0.011 * k)
        for i, (nat, ch) in enumerate(zip(nats, chans, strict=True)):
            got[k, i] = nat.step(y, acc, 0.0)[0]
            want[k, i] = ch.step(y, acc)
    for nat in nats:
        nat.free()
    assert np.all(np.max(np.abs(got - want), axis=0) <= TOL * np.max(np.abs(want), axis=0))
    assert len({want[:, i].tobytes() for i in range(n_inst)}) == n_inst  # the parameters really differ


# ---------------------------------------------------------------------------------------------- plain C hosts
def _inputs_csv(path: Path, n: int = 3000) -> None:
    rng = np.random.default_rng(5)
    k = np.arange(n)
    rows = np.column_stack([0.45 + 0.05 * np.sin(k * 0.01), 3.0 * np.cos(k * 0.007) + rng.normal(0, 1, n),
                            rng.normal(0, 30, n)])
    path.write_text("".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in rows))


def _host(tmp_path: Path, compiler: str, exe: str, extra: list[str]) -> Path:
    from trailarm.fmus.native_build import fmi2_header_dir

    out = tmp_path / exe
    subprocess.run([compiler, "-std=c99", "-O2", f"-I{fmi2_header_dir()}", str(HOST_SRC), "-o", str(out), *extra],
                   check=True, capture_output=True, text=True)
    return out


def _read_hex(path: Path) -> np.ndarray:
    return np.array([float.fromhex(line) for line in path.read_text().split()])


def test_c_host_runs_and_frees_20_instances(extracted, tmp_path):
    import re

    from fmpy import read_model_description

    vrs = {v.name: v.valueReference for v in read_model_description(str(extracted / "modelDescription.xml"))
           .modelVariables}
    host_vrs = dict(re.findall(r"VR_(\w+) = (\d+)", HOST_SRC.read_text()))
    names = {"TAU_MAX": "tau_max", "USE_MEASURED": "use_measured_torque", "ARM": "arm_angle", "ACC": "acc_vertical",
             "TAU_APPLIED": "tau_applied", "TAU_CMD": "tau_cmd"}
    assert {names[k]: int(v) for k, v in host_vrs.items()} == {n: vrs[n] for n in names.values()}
    host = _host(tmp_path, "cc", "fmu_host", ["-D_POSIX_C_SOURCE=200809L", "-ldl"])
    _inputs_csv(tmp_path / "in.csv")
    lib = extracted / "binaries" / "linux64" / "AlqControllerNative.so"
    proc = subprocess.run([str(host), str(lib), _guid(extracted), str(tmp_path / "in.csv"), str(tmp_path / "out.csv"),
                           "20"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "20 instances x 3000 steps ok" in proc.stdout
    tau = _read_hex(tmp_path / "out.csv")
    assert len(tau) == 3000 and np.max(np.abs(tau)) == 50.0  # the host's tau_max = 50 N m is reached


def _wine() -> str | None:
    for name in ("wine64", "wine"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/lib/wine/wine64" if os.access("/usr/lib/wine/wine64", os.X_OK) else None


@pytest.mark.wine
def test_win64_dll_under_wine_matches_linux(extracted, tmp_path):
    """The MinGW-built DLL, driven by the same C host cross-built with MinGW, under Wine, against linux64.

    With the host's 50 N m limit the command is saturated on every sample (20 instances; same bits). Unsaturated
    (tau_max = 1e30, the command carries every operation of the control law) the two agree to 1e-12 of the peak but
    not bit for bit: MinGW-w64's tanh/exp (under Wine) differ from glibc's by 1 ulp on part of the arguments
    (measured: 392 of 3000 samples differ, by <= 8e-16 of the peak)."""
    from trailarm.fmus.native_build import MINGW

    wine = _wine()
    dll = extracted / "binaries" / "win64" / "AlqControllerNative.dll"
    if not shutil.which(MINGW) or wine is None:
        pytest.skip(f"needs {MINGW} and wine64 (Debian: apt-get install gcc-mingw-w64-x86-64 wine64)")
    if not dll.is_file():
        pytest.skip("the FMU has no win64 binary (it was built without MinGW-w64)")
    host_exe = _host(tmp_path, MINGW, "fmu_host.exe", [])
    _inputs_csv(tmp_path / "in.csv")
    shutil.copy2(dll, tmp_path / dll.name)
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(Path(os.environ.get("TRAILARM_WINEPREFIX", tmp_path /
                                                                                 "wineprefix"))))
    host = _host(tmp_path, "cc", "fmu_host", ["-D_POSIX_C_SOURCE=200809L", "-ldl"])
    for tau_max, instances in (("50", "20"), ("1e30", "1")):
        proc = subprocess.run([wine, str(host_exe), dll.name, _guid(extracted), "in.csv", "out_win.csv", instances,
                               tau_max], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        subprocess.run([str(host), str(extracted / "binaries" / "linux64" / "AlqControllerNative.so"),
                        _guid(extracted), str(tmp_path / "in.csv"), str(tmp_path / "out_linux.csv"), "1", tau_max],
                       check=True, capture_output=True)
        win, lin = _read_hex(tmp_path / "out_win.csv"), _read_hex(tmp_path / "out_linux.csv")
        if tau_max == "50":
            np.testing.assert_array_equal(win, lin)
        else:
            assert np.max(np.abs(lin)) > 100.0 and len(np.unique(lin)) == len(lin)  # ideal actuator: never clipped
            assert np.max(np.abs(win - lin)) <= TOL * np.max(np.abs(lin))


def test_outputs_are_every_fmu_output(native):
    from fmpy import read_model_description

    md = read_model_description(str(native))
    assert tuple(v.name for v in md.modelVariables if v.causality == "output") == OUTPUTS
    assert len(python_outputs(__import__("trailarm.controller.channel", fromlist=["AlqChannel"]).AlqChannel(
        __import__("trailarm.controller.params", fromlist=["AlqParams"]).AlqParams()))) == len(OUTPUTS)


def test_build_without_mingw_says_so_in_one_line_and_keeps_sources(tmp_path, monkeypatch):
    import trailarm.fmus.native_build as nb

    real_which = shutil.which
    monkeypatch.setattr(nb.shutil, "which", lambda name: None if name == nb.MINGW else real_which(name))
    monkeypatch.delenv(nb.REQUIRE_WIN64_ENV, raising=False)
    lines: list[str] = []
    path = nb.build_native_fmu(tmp_path, project_fmu("AlqController"), log=lines.append)
    assert len(lines) == 1 and nb.MINGW in lines[0] and "no win64 binary" in lines[0]
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    assert "binaries/linux64/AlqControllerNative.so" in names and not any("win64" in n for n in names)
    assert "sources/alq_channel.c" in names and "sources/fmi2Functions.h" in names
    monkeypatch.setenv(nb.REQUIRE_WIN64_ENV, "1")  # make fmus-win64: a missing MinGW is an error
    with pytest.raises(nb.NativeBuildError, match="gcc-mingw-w64-x86-64"):
        nb.build_native_fmu(tmp_path / "w", project_fmu("AlqController"), log=lines.append)
    assert not (tmp_path / "w" / "AlqControllerNative.fmu").exists()


# ---------------------------------------------------------------------------------------------- issue 18: general N
def _model_values(n: int, m: int, params=None) -> dict:
    """model_n, model_m and theta0_* of the quarter car's (n, m) model: the exact a/τ for (4, 2) (the hop-mode design
    model), the equation-error fit otherwise."""
    from trailarm.controller.design import fmu_model_values, hop_model_from_quarter_car, theta0_from_quarter_car

    th = (hop_model_from_quarter_car(params).theta0 if (n, m) == (4, 2)
          else theta0_from_quarter_car(params, n=n, m=m))
    return fmu_model_values(th, n, m)


#: (n, m) -> random-input parameter set (the hop-mode model with adaptation, saturation, the governor, Newton
#: updates; the other orders the native channel supports)
GENERAL_SETS = {
    (4, 2): dict(tau_max=40.0, use_measured_torque=True, lq_weight=1e-2, observer_pole=15.0, gamma=1e4),
    (4, 3): dict(gain_update="newton", gain_update_steps=3, lq_weight=1e-2, observer_pole=15.0),
    (3, 1): dict(reference_form="anchored", velocity_gain=8.0, velocity_cutoff=0.3, headroom=0.8, tau_max=40.0,
                 use_measured_torque=True, lq_weight=1e-2, observer_pole=15.0),
    (1, 0): dict(foh=False, sigma0=2.0, sigma_m0=0.05, dead_zone=1e-5, lq_weight=1e-2),
    (2, 1): dict(lq_weight=1e-3, tau_max=60.0),
}


@pytest.mark.parametrize(("n", "m"), sorted(GENERAL_SETS))
def test_back_to_back_general_order_random_inputs(n, m):
    """Random inputs (as test_back_to_back_random_inputs) for model orders other than n = 2, m = 0: the C channel's
    general-N paths (observer bank, estimator, plain-float LQ: Bass + Kleinman, Lyapunov on N(N+1)/2 unknowns,
    Routh-Hurwitz, P > 0 by pivots) give the Python channel's bits from the first sample."""
    rng = np.random.default_rng(100 + 10 * n + m)
    k = 4000
    y = 0.45 + 0.06 * np.sin(np.arange(k) * 0.004) + np.cumsum(rng.normal(0.0, 4e-4, k))
    acc = np.repeat(rng.normal(0.0, 2.5, k // 50), 50) + rng.normal(0.0, 0.3, k)
    tau = rng.normal(0.0, 30.0, k)
    values = {**GENERAL_SETS[n, m], **_model_values(n, m)}
    moved: list = []
    nat, py = _assert_back_to_back(values, y, acc, tau, f"n={n} m={m}", instrument=_governor_counter(moved))
    assert py[:, 1].min() < 0.475 < py[:, 1].max()
    gains = [OUTPUTS.index(f"lq_gain_{i + 1}") for i in range(5)]
    assert np.all(py[:, gains[: n + 1]] != 0.0) and np.all(py[:, gains[n + 1:]] == 0.0)  # N = n + 1 gains
    if values.get("reference_form") == "anchored":
        assert len(moved) > 100, len(moved)


@pytest.mark.parametrize("case_name", ["bump_25", "sine_25"])
def test_back_to_back_quarter_car_hop_model(case_name):
    """quarter_car.ssp's channel with the n = 4, m = 2 design model (exact corner a/τ), the anchored reference and a
    5 kN m limit, adapting, in the in-process closed loop on the paper roads: the native channel replays it bit for
    bit (the replay is the closed loop's own channel)."""
    from trailarm.study.cases import CASES
    from trailarm.study.evaluation import ANCHORED
    from trailarm.study.inprocess import quarter_car_values, run_quarter_car

    case = CASES[case_name]
    ctrl_over = {**ANCHORED, **_model_values(4, 2), "tau_max": 5000.0, "use_measured_torque": True, "gamma": 1e3}
    overrides = {"plant.road_kind": case.road_kind, "plant.road_speed": case.speed, "plant.road_mode": "space",
                 **{f"controller.{k}": v for k, v in ctrl_over.items()}}
    out = run_quarter_car(stop_time=case.stop_time, overrides=overrides)
    _, ctrl = quarter_car_values(overrides)
    assert ctrl["model_n"] == 4
    nat, py = _assert_back_to_back(ctrl, out["arm_angle"][:-1], out["acc_body"][:-1], out["tau_applied"][:-1],
                                   f"{case_name} n=4")
    np.testing.assert_array_equal(py[:, 0], out["tau_cmd"][1:])
    assert np.max(np.abs(py[:, 0])) > 100.0 and py[-1, OUTPUTS.index("lq_gain_5")] != 0.0


@pytest.mark.parametrize(("bad", "want"), [
    ({"model_n": 5}, "model_n = 5"),
    ({"model_n": 2, "model_m": 2}, "model_m = 2 must satisfy 0 <= model_m <= model_n - 1 = 1"),
    ({"theta0_a3": 5.0}, "theta0_a3 = 5 is not used by the model (model_n = 2, model_m = 0"),
])
def test_general_model_refusals_name_the_parameter(bad, want):
    """model_n / model_m out of range, or a theta0 entry the model does not use: exitInitializationMode fails with
    a message naming the parameter, in both FMUs' words (faces/alq_controller.py model_theta0)."""
    from trailarm.fmus.faces.alq_controller import model_theta0

    with pytest.raises(ValueError) as err:
        model_theta0({"b0": 1.0, "a1": 2.0, "a0": 3.0, "a3": bad.get("theta0_a3", 0.0)}, bad.get("model_n", 2),
                     bad.get("model_m", 0))
    assert want in str(err.value).replace("5.0 is", "5 is")
    assert_native_refuses(bad, want)
