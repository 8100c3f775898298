"""QuarterCarNative.fmu (plant/native + fmus/native/plant): back to back with the Python reference
plant.quarter_car.QuarterCar, interface identity with QuarterCar.fmu, FMI behaviour, portability.

Back-to-back (docs/plants.md, "Native plants"): the paper road cases with the torque of the in-process closed loop
(study/inprocess.run_quarter_car), random torque sequences that hit the stops, lift the tyre off and saturate the
actuator, every realism effect, the road kinds and modes, n_sub, an external road, a custom mount and an explicit
precharge. Deterministic sequences must agree bit for bit from the first sample. Two documented exceptions, held to
<= 1e-12 of each signal's peak instead: the ISO 8608 road (numpy builds its tables with pocketfft, we with our own
FFT: table entries differ by ulps) and the accelerometer noise (numpy's ziggurat tables come from a double-precision
recurrence we do not reproduce; ours differ by <= 4e-15 per N(0,1) sample)."""

from __future__ import annotations

import subprocess
import zipfile

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO, project_fmu
from tests.native_plant_support import QC_OUTPUTS, NativeQuarterCar, reference_model, replay_quarter_car

TOL = 1e-12


def _peak_errors(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    out = {}
    for i, name in enumerate(QC_OUTPUTS):
        peak = float(np.max(np.abs(b[:, i]))) or 1.0
        out[name] = float(np.max(np.abs(a[:, i] - b[:, i]))) / peak
    return out


def _assert_bit_for_bit(values, tau, label, road_z=None, road_zdot=None):
    a, b = replay_quarter_car(values, tau, road_z, road_zdot)
    errors = _peak_errors(a, b)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= TOL, f"{label}: {worst} differs by {errors[worst]:.3g} of its peak"
    differing = np.nonzero(np.any(a != b, axis=1))[0]
    assert len(differing) == 0, f"{label}: differs at {len(differing)} samples, first {differing[0]} of {len(a)}"
    return a, b


@pytest.fixture(scope="module")
def native():
    return project_fmu("QuarterCarNative")


# ---------------------------------------------------------------------------------------------- interface
def test_same_interface_as_the_pythonfmu_quarter_car(native):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native)) == []
    ref = read_model_description(str(project_fmu("QuarterCar")))
    md = read_model_description(str(native))

    def table(m):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit, v.description,
                 v.start) for v in m.modelVariables]

    assert table(md) == table(ref)
    assert [(u.variable.name, [d.name for d in u.dependencies or []]) for u in md.outputs] == \
        [(u.variable.name, [d.name for d in u.dependencies or []]) for u in ref.outputs]
    assert [u.variable.name for u in md.initialUnknowns] == [u.variable.name for u in ref.initialUnknowns]
    assert md.coSimulation.modelIdentifier == "QuarterCarNative"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert (md.defaultExperiment.stopTime, md.defaultExperiment.stepSize) == \
        (ref.defaultExperiment.stopTime, ref.defaultExperiment.stepSize)
    assert md.guid != ref.guid


def test_start_values_are_the_c_defaults():
    nat = NativeQuarterCar(init=False)
    try:
        s = nat.slave
        get = {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean, "String": s.getString}
        for v in nat.md.modelVariables:
            if v.causality not in ("parameter", "input"):
                continue
            got = get[v.type]([v.valueReference])[0]
            got = got.decode() if isinstance(got, bytes) else got
            want = {"Real": float, "Integer": int, "Boolean": lambda x: x in ("true", True),
                    "String": str}[v.type](v.start)
            assert got == want, v.name
    finally:
        nat.slave.exitInitializationMode()
        nat.free()


def test_binary_has_no_python_and_sources_compile(native, tmp_path):
    with zipfile.ZipFile(native) as zf:
        zf.extractall(tmp_path / "fmu")
    so = tmp_path / "fmu" / "binaries" / "linux64" / "QuarterCarNative.so"
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = sorted({line.split()[0] for line in ldd.splitlines() if line.strip()})
    assert all(lib.split(".so")[0] in ("linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64") for lib in libs), libs
    assert b"python" not in so.read_bytes().lower()
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    assert all(line.split()[-1].startswith("fmi2") for line in nm.splitlines() if line.strip())
    sources = sorted((tmp_path / "fmu" / "sources").glob("*.c"))
    assert {p.name for p in sources} >= {"tp_quarter_car.c", "tp_roads.c", "tp_realism.c", "tp_rng.c",
                                          "tp_params.c", "tp_geometry.c", "tp_elements.c", "qc_fmu.c"}
    subprocess.run(["cc", "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC", "-I",
                    str(tmp_path / "fmu" / "sources"), *map(str, sources), "-o", str(tmp_path / "rebuilt.so"),
                    "-lm"], check=True, capture_output=True)


# ---------------------------------------------------------------------------------------------- back to back
@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_back_to_back_paper_case(case_name):
    """The paper road under the wheel (space mode at the case speed) with the torque of the ALQ closed loop."""
    from trailarm.study.cases import CASES
    from trailarm.study.inprocess import run_quarter_car

    case = CASES[case_name]
    road = {"plant.road_kind": case.road_kind, "plant.road_mode": "space", "plant.road_speed": case.speed}
    stop = min(case.stop_time, 4.0)
    tau = run_quarter_car(stop_time=stop, overrides=road)["tau_applied"][1:]
    assert np.max(np.abs(tau)) > 100.0
    values = {k.split(".", 1)[1]: v for k, v in road.items()}
    _assert_bit_for_bit(values, tau, case_name)


RANDOM_CASES = {
    "bump_stops_liftoff": {"road_kind": "bump", "road_h": 0.25},
    "ramp_time_saturated": {"road_kind": "ramp", "tau_max": 3000.0},
    "sine_left_t0": {"road_kind": "sine", "road_sides": "left", "road_t0": 0.3},
    "sine_right_is_flat": {"road_kind": "sine", "road_sides": "right"},
    "flat_nsub3_start": {"road_kind": "flat", "n_sub": 3, "start_angle": 0.5},
    "bump_space_custom_mount": {"road_kind": "bump", "road_mode": "space", "road_speed": 14.0, "custom_mount": True,
                                "xi_D": 0.78, "eta_D": 0.12},
    "precharge_given": {"road_kind": "bump", "p_s": 4.0e6, "V_s": 1.2e-3},
    "actuator": {"road_kind": "bump", "actuator_lag": 0.012, "actuator_rate_max": 1.5e5, "actuator_delay": 0.003},
    "rate_limit_only": {"road_kind": "sine", "actuator_rate_max": 8.0e4},
    "variations": {"road_kind": "bump", "payload_mass": 400.0, "gas_precharge_scale": 1.08, "damping_scale": 0.7,
                   "tyre_stiffness_scale": 0.85, "road_grade": -0.06},
    "sensors": {"road_kind": "ramp", "acc_bias": -0.2, "angle_resolution": 2e-3, "road_grade": 0.1},
}


@pytest.mark.parametrize("name", sorted(RANDOM_CASES))
def test_back_to_back_random_torque(name):
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    n = 2500
    tau = np.cumsum(rng.normal(0.0, 400.0, n))  # a wandering command
    tau += rng.normal(0.0, 1500.0, n)
    _assert_bit_for_bit(RANDOM_CASES[name], tau, name)


def test_back_to_back_external_road():
    rng = np.random.default_rng(7)
    n = 2000
    t = np.arange(n) * 1e-3
    z = 0.03 * np.sin(2 * np.pi * 1.7 * t) + 0.002 * rng.normal(size=n)
    zd = 0.03 * 2 * np.pi * 1.7 * np.cos(2 * np.pi * 1.7 * t)
    _assert_bit_for_bit({"road_kind": "external"}, rng.normal(0, 800.0, n), "external", z, zd)


@pytest.mark.parametrize("values", [
    {"road_kind": "iso8608", "road_class": "C", "road_seed": 3, "road_speed": 12.0},
    {"road_kind": "iso8608", "road_class": "D", "road_seed": 11, "road_speed": 19.4, "road_lateral": "independent"},
    {"road_kind": "bump", "acc_noise_rms": 0.05, "sensor_seed": 2},
], ids=["iso_C", "iso_D", "noise"])
def test_back_to_back_documented_tolerance(values):
    """ISO 8608 road and sensor noise: <= 1e-12 of each signal's peak (module docstring), over 20 s for ISO."""
    rng = np.random.default_rng(5)
    n = 20000 if values["road_kind"] == "iso8608" else 3000
    a, b = replay_quarter_car(values, rng.normal(0.0, 1000.0, n))
    errors = _peak_errors(a, b)
    assert max(errors.values()) <= TOL, errors
    assert np.max(np.abs(b[:, QC_OUTPUTS.index("road_z_used")])) > 0.005 or "acc_noise_rms" in values


def test_pcg64_stream_and_iso_phases_equal_numpy(tmp_path):
    """The C SeedSequence/PCG64 (tp_rng.c) reproduces numpy's uniform stream bit for bit; the normals within 4e-15."""
    import ctypes

    src = REPO / "plant" / "trailarm" / "plant" / "native" / "tp_rng.c"
    lib = tmp_path / "rng.so"
    subprocess.run(["cc", "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC", str(src), "-o", str(lib),
                    "-lm"], check=True, capture_output=True)
    dll = ctypes.CDLL(str(lib))
    dll.tp_next_double.restype = ctypes.c_double
    dll.tp_standard_normal.restype = ctypes.c_double
    state = (ctypes.c_uint64 * 4)()
    for seed in (0, 1, 6, 123456789, 2**40 + 5):
        dll.tp_pcg64_seed(state, ctypes.c_ulonglong(seed))
        mine = [dll.tp_next_double(state) for _ in range(2000)]
        assert mine == list(np.random.default_rng(seed).random(2000)), seed
        dll.tp_pcg64_seed(state, ctypes.c_ulonglong(seed))
        normals = np.array([dll.tp_standard_normal(state) for _ in range(20000)])
        ref = np.random.Generator(np.random.PCG64(seed)).standard_normal(20000)
        assert np.max(np.abs(normals - ref)) <= 4e-15, seed


# ---------------------------------------------------------------------------------------------- FMI behaviour
def _capturing_logger(msgs):
    from tests.native_support import capturing_logger as make

    return make(msgs)


def test_state_get_set_serialize_and_multi_ms_steps():
    rng = np.random.default_rng(3)
    tau = rng.normal(0.0, 2000.0, 1200)
    nat = NativeQuarterCar({"road_kind": "iso8608", "road_seed": 4, "acc_noise_rms": 0.1, "actuator_delay": 0.002,
                            "actuator_lag": 0.01})
    try:
        s = nat.slave
        for k in range(400):
            nat.step(tau[k])
        state = s.getFMUstate()
        blob = s.serializeFMUstate(state)
        a = [nat.step(tau[k]) for k in range(400, 800)]
        s.setFMUstate(state)
        nat.n = 400
        b = [nat.step(tau[k]) for k in range(400, 800)]
        s.setFMUstate(s.deSerializeFMUstate(blob))
        nat.n = 400
        c = [nat.step(tau[k]) for k in range(400, 800)]
        assert a == b == c
        s.freeFMUstate(state)
    finally:
        nat.free()
    # a 5 ms communication step = five 1 ms steps with the input held
    one, five = NativeQuarterCar({"road_kind": "bump"}), NativeQuarterCar({"road_kind": "bump"})
    try:
        for k in range(40):
            for _ in range(5):
                r1 = one.step(float(tau[k]))
            r5 = five.step(float(tau[k]), h=5e-3)
            assert r1 == r5
    finally:
        one.free()
        five.free()


def test_bad_step_nan_input_and_invalid_parameters_give_fmi2error_with_a_message():
    from fmpy.fmi1 import FMICallException

    from trailarm.plant.params import ArmParams

    msgs: list = []
    nat = NativeQuarterCar({"road_kind": "bump"}, logger=_capturing_logger(msgs))
    try:
        with pytest.raises(FMICallException):
            nat.slave.doStep(0.0, 1.5e-3)
        assert any("communication step size 0.0015" in m and "multiple of 0.001" in m for _, m in msgs), msgs
        with pytest.raises(FMICallException):
            nat.slave.setReal([nat.vr["tau_cmd"]], [float("nan")])
        assert any("input tau_cmd = nan refused" in m for _, m in msgs), msgs
        nat.step(100.0)  # still usable after refusals
    finally:
        nat.free()
    msgs.clear()
    bad = NativeQuarterCar({"L_a": -1.0}, logger=_capturing_logger(msgs), init=False)
    with pytest.raises(FMICallException):
        bad.slave.exitInitializationMode()
    with pytest.raises(ValueError) as py_err:
        ArmParams(L_a=-1.0)
    assert any(f"invalid parameters: {py_err.value}" in m for _, m in msgs), (msgs, str(py_err.value))
    bad.slave.freeInstance()


@pytest.mark.parametrize("bad", [
    {"road_kind": "cobbles"}, {"road_mode": "spacey"}, {"a0": 0.95}, {"actuator_lag": -0.1}, {"n_sub": 0},
    {"road_kind": "iso8608", "road_class": "Z"}, {"p_s": 5e4, "V_s": 1e-3}, {"start_angle": 1.2},
    {"road_kind": "iso8608", "road_seed": -3}, {"actuator_rate_max": 0.0}, {"damping_scale": 0.0},
    {"tau_max": -5.0}, {"M_q": float("nan")}, {"acc_bias": float("inf")}, {"actuator_delay": -0.001},
])
def test_parameter_refusals_name_the_field_like_python(bad):
    from fmpy.fmi1 import FMICallException

    msgs: list = []
    nat = NativeQuarterCar(bad, logger=_capturing_logger(msgs), init=False)
    with pytest.raises(FMICallException):
        nat.slave.exitInitializationMode()
    nat.slave.freeInstance()
    with pytest.raises(ValueError) as py_err:
        reference_model(bad)
    text = str(py_err.value)
    assert any(text in m for _, m in msgs), (text, msgs)


def test_strut_bottoming_fails_the_step_like_python():
    """A huge torque into a stop-less bump side bottoms the strut out: StrutVolumeError in both, at the same step,
    with the same text."""
    from fmpy.fmi1 import FMICallException

    from trailarm.plant.elements import StrutVolumeError

    values = {"road_kind": "flat", "k_stop": 0.0, "c_stop": 0.0, "V_min_frac": 0.2}
    tau = [-2e5 * min(1.0, k / 500) for k in range(3000)]
    model, _ = reference_model(values)
    msgs: list = []
    nat = NativeQuarterCar(values, logger=_capturing_logger(msgs))
    k_py = k_nat = None
    for k in range(3000):
        try:
            model.step(k * 1e-3, 1e-3, tau[k])
        except StrutVolumeError as exc:
            k_py, text = k, str(exc)
            break
    assert k_py is not None
    try:
        for k in range(3000):
            try:
                nat.step(tau[k])
            except FMICallException:
                k_nat = k
                break
    finally:
        nat.slave.freeInstance()
    assert k_nat == k_py
    assert any(f"StrutVolumeError: {text}" in m for _, m in msgs), (text, msgs)


def test_envelope_warning_like_the_python_face():
    msgs: list = []
    nat = NativeQuarterCar({"road_kind": "bump", "road_h": 0.2, "env_acc_max": 5.0}, logger=_capturing_logger(msgs))
    try:
        for _ in range(400):
            nat.step(0.0)
    finally:
        nat.free()
    warn = [m for st, m in msgs if "envelope: hull acceleration acc_body" in m]
    assert len(warn) == 1 and "exceeds env_acc_max = 5 m/s2" in warn[0] and "(reported once)" in warn[0]


def test_many_instances_are_independent():
    rng = np.random.default_rng(9)
    tau = rng.normal(0.0, 1500.0, 300)
    configs = [{"road_kind": k, "road_seed": i} for i, k in enumerate(["bump", "iso8608", "sine", "iso8608"] * 5)]
    insts = [NativeQuarterCar(c, name=f"p{i}") for i, c in enumerate(configs)]
    try:
        rows = [[inst.step(float(t)) for t in tau] for inst in insts]
    finally:
        for inst in insts:
            inst.free()
    for c, got in zip(configs, rows, strict=True):
        solo = NativeQuarterCar(c)
        try:
            assert got == [solo.step(float(t)) for t in tau], c
        finally:
            solo.free()


# ---------------------------------------------------------------------------------------------- systems
QC_NAMES = ["plant.arm_angle", "plant.acc_body", "plant.tau_applied", "controller.tau_cmd", "plant.body_z"]


@pytest.fixture(scope="module")
def systems():
    wanted = {n: BUILD_SSP / f"{n}.ssp" for n in ("quarter_car", "quarter_car_all_native")}
    if not all(p.is_file() for p in wanted.values()):
        subprocess.run(["python", "-m", "trailarm", "build"], check=True, cwd=REPO)
    return wanted


def test_quarter_car_all_native_is_quarter_car_with_both_fmus_swapped(systems):
    from trailarm.cosim.ssp import load_system

    a, b = load_system(systems["quarter_car"]), load_system(systems["quarter_car_all_native"])
    assert list(a.components) == list(b.components)
    for name, ca in a.components.items():
        want = ca.source.replace("QuarterCar.fmu", "QuarterCarNative.fmu").replace("AlqController.fmu",
                                                                                   "AlqControllerNative.fmu")
        assert b.components[name].source == want and ca.connectors == b.components[name].connectors
    assert a.connections == b.connections and a.parameters == b.parameters
    assert (a.start_time, a.stop_time, a.step_size) == (b.start_time, b.stop_time, b.step_size)


@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_all_native_closed_loop_equals_the_pythonfmu_system(systems, case_name):
    """Our master, quarter_car.ssp (pythonfmu plant and controller) vs quarter_car_all_native.ssp: bit for bit."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.cases import CASES

    case = CASES[case_name]
    params = {"plant.road_kind": case.road_kind, "plant.road_mode": "space", "plant.road_speed": case.speed}
    runs = {}
    for name in ("quarter_car", "quarter_car_all_native"):
        with Master(systems[name], params=params, observers=[Recorder(QC_NAMES)]) as master:
            runs[name] = master.run(3.0)
        assert runs[name].status == "completed", runs[name].error
    for n in QC_NAMES:
        a, b = np.asarray(runs["quarter_car_all_native"][n]), np.asarray(runs["quarter_car"][n])
        assert np.max(np.abs(a - b)) <= TOL * np.max(np.abs(b)), n
        np.testing.assert_array_equal(a, b, err_msg=n)
    assert np.max(np.abs(runs["quarter_car"]["controller.tau_cmd"])) > 100.0
