"""VehicleNative.fmu (plant/native/tp_vehicle*.c + fmus/native/plant/vh_fmu.c) and build/ssp/vehicle_all_native.ssp
(VehicleNative + four AlqControllerNative: no Python anywhere).

Back to back with the Python reference plant.vehicle.Vehicle in-process (paper road cases with the torques of the
in-process ALQ closed loop, random torques with saturation and the realism effects) and through our master
(vehicle.ssp == vehicle_all_native.ssp, bit for bit, the paper cases and a held-out scenario with the issue-10
baselines); libcosim runs vehicle_all_native.ssp equal to our Jacobi; a plain C host runs 20 all-native vehicles and
exits cleanly. Deterministic sequences are bit for bit from the first sample; documented exceptions held to <= 1e-12
of each signal's peak: the ISO 8608 road and the sensor noise (tests/test_native_plant.py docstring) and a varied plant
(payload, precharge, damping, tyre, grade), whose static equilibrium uses numpy.linalg.solve (LAPACK) in Python and a
partial-pivoting elimination in C."""

from __future__ import annotations

import re
import subprocess
import zipfile

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO, project_fmu, run_libcosim

TOL = 1e-12
CORNERS = ("FL", "FR", "ML", "MR")


def _outputs():
    from trailarm.plant.vehicle import OUTPUT_NAMES

    return OUTPUT_NAMES


class NativeVehicle:
    def __init__(self, values=None, name="vehicle", logger=None, init=True):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        path = project_fmu("VehicleNative")
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier="VehicleNative", instanceName=name)
        self.slave.instantiate(**({"callbacks": logger} if logger is not None else {}))
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for key, value in (values or {}).items():
            kind, vr = self.vars[key].type, [self.vr[key]]
            if kind == "Real":
                self.slave.setReal(vr, [float(value)])
            elif kind == "Integer":
                self.slave.setInteger(vr, [int(value)])
            else:
                self.slave.setString(vr, [str(value)])
        self._out = [self.vr[n] for n in _outputs()]
        self._in = [self.vr[f"tau_{c}"] for c in CORNERS]
        self.n = 0
        if init:
            self.slave.exitInitializationMode()

    def outputs(self):
        return self.slave.getReal(self._out)

    def step(self, tau):
        self.slave.setReal(self._in, [float(v) for v in tau])
        self.slave.doStep(self.n * 1e-3, 1e-3)
        self.n += 1
        return self.outputs()

    def free(self):
        self.slave.terminate()
        self.slave.freeInstance()


def reference_vehicle(values=None):
    """plant.vehicle.Vehicle as trailarm.fmus.faces.vehicle builds it from the FMU parameter values ``values``."""
    from types import SimpleNamespace

    from trailarm.fmus.faces.plant_vars import VEHICLE_ROAD_KINDS, make_road_from
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import V_REF, make_road
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams

    v = dict(values or {})
    face = SimpleNamespace(road_kind=v.get("road_kind", "bump"), road_mode=v.get("road_mode", "time"),
                           road_h=v.get("road_h", 0.04), road_speed=v.get("road_speed", V_REF),
                           road_t0=v.get("road_t0", 0.0), road_sides=v.get("road_sides", "both"),
                           road_class=v.get("road_class", "C"), road_seed=v.get("road_seed", 0),
                           road_lateral=v.get("road_lateral", "identical"))
    road = make_road_from(face, make_road, VEHICLE_ROAD_KINDS)
    tau_max = v.get("tau_max", 1e30)
    params = VehicleParams(tau_max=np.inf if tau_max >= 1e30 else tau_max)
    names = ("acc_bias", "acc_noise_rms", "sensor_seed", "angle_resolution", "actuator_lag", "actuator_rate_max",
             "actuator_delay", "payload_mass", "payload_x", "gas_precharge_scale", "damping_scale",
             "tyre_stiffness_scale", "road_grade")
    rl = {k: v[k] for k in names if k in v}
    return Vehicle(params, road=road, n_sub=int(v.get("n_sub", 1)), speed=float(face.road_speed),
                   realism=Realism(**rl))


def replay(values, tau):
    model = reference_vehicle(values)
    nat = NativeVehicle(values)
    names = _outputs()
    try:
        a = [nat.outputs()]
        b = [[model.outputs[n] for n in names]]
        for k in range(len(tau)):
            a.append(nat.step(tau[k]))
            model.step(k * 1e-3, 1e-3, [float(t) for t in tau[k]])
            b.append([model.outputs[n] for n in names])
    finally:
        nat.free()
    return np.array(a), np.array(b)


def _errors(a, b):
    peak = np.max(np.abs(b), axis=0)
    peak[peak == 0.0] = 1.0
    return np.max(np.abs(a - b), axis=0) / peak


def _assert_bit_for_bit(values, tau, label):
    a, b = replay(values, tau)
    err = _errors(a, b)
    assert err.max() <= TOL, f"{label}: {_outputs()[int(err.argmax())]} differs by {err.max():.3g} of its peak"
    rows = np.nonzero(np.any(a != b, axis=1))[0]
    assert len(rows) == 0, f"{label}: differs at {len(rows)} samples, first {rows[0]}"


# ---------------------------------------------------------------------------------------------- interface
def test_same_interface_as_the_pythonfmu_vehicle():
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    native = project_fmu("VehicleNative")
    assert validate_fmu(str(native)) == []
    ref = read_model_description(str(project_fmu("Vehicle")))
    md = read_model_description(str(native))

    def table(m):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit, v.description,
                 v.start) for v in m.modelVariables]

    assert table(md) == table(ref)
    assert [(u.variable.name, [d.name for d in u.dependencies or []]) for u in md.outputs] == \
        [(u.variable.name, [d.name for d in u.dependencies or []]) for u in ref.outputs]
    assert [u.variable.name for u in md.initialUnknowns] == [u.variable.name for u in ref.initialUnknowns]
    assert md.coSimulation.modelIdentifier == "VehicleNative"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


def test_binary_needs_only_libc_and_libm(tmp_path):
    with zipfile.ZipFile(project_fmu("VehicleNative")) as zf:
        zf.extractall(tmp_path)
    so = tmp_path / "binaries" / "linux64" / "VehicleNative.so"
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = sorted({line.split()[0] for line in ldd.splitlines() if line.strip()})
    assert all(lib.split(".so")[0] in ("linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64") for lib in libs), libs
    assert b"python" not in so.read_bytes().lower()
    assert (tmp_path / "sources" / "tp_vehicle.c").is_file() and (tmp_path / "sources" / "vh_fmu.c").is_file()


# ---------------------------------------------------------------------------------------------- back to back
@pytest.mark.parametrize("case_name", ["bump_25", "ramp_25", "sine_25", "sine_70"])
def test_back_to_back_paper_case(case_name):
    from trailarm.plant.roads import make_road
    from trailarm.study.cases import CASES
    from trailarm.study.inprocess import run_vehicle

    case = CASES[case_name]
    road = make_road(case.road_kind, h=0.04, mode="space", speed=case.speed)
    stop = 2.5
    out = run_vehicle(road=road, stop_time=stop, speed=case.speed, record=[f"tau_app_{c}" for c in CORNERS])
    tau = np.column_stack([out[f"tau_app_{c}"][1:] for c in CORNERS])
    assert np.max(np.abs(tau)) > 100.0
    values = {"road_kind": case.road_kind, "road_mode": "space", "road_speed": case.speed}
    _assert_bit_for_bit(values, tau, case_name)


RANDOM = {
    "limited_bump_left": {"road_kind": "bump", "road_sides": "left", "road_h": 0.15, "tau_max": 5000.0},
    "ramp_t0_nsub2": {"road_kind": "ramp", "road_t0": 0.2, "n_sub": 2},
    "flat_actuator_sensors": {"road_kind": "flat", "actuator_lag": 0.01, "actuator_rate_max": 1e5,
                              "actuator_delay": 0.002, "acc_bias": 0.2, "angle_resolution": 1e-3},
    "big_bump_liftoff_stops": {"road_kind": "bump", "road_h": 0.3, "road_mode": "space", "road_speed": 12.0},
}


@pytest.mark.parametrize("name", sorted(RANDOM))
def test_back_to_back_random_torque(name):
    rng = np.random.default_rng(len(name))
    n = 1500
    tau = np.cumsum(rng.normal(0.0, 300.0, (n, 4)), axis=0) + rng.normal(0.0, 1500.0, (n, 4))
    _assert_bit_for_bit(RANDOM[name], tau, name)


@pytest.mark.parametrize("values", [
    {"road_kind": "iso8608", "road_seed": 6, "road_speed": 12.5, "road_lateral": "independent"},
    {"road_kind": "bump", "acc_noise_rms": 0.05, "sensor_seed": 1},
    {"road_kind": "bump", "payload_mass": 800.0, "payload_x": -1.0, "gas_precharge_scale": 1.1, "damping_scale": 0.8,
     "tyre_stiffness_scale": 0.9, "road_grade": 0.05},
], ids=["iso", "noise", "varied"])
def test_back_to_back_documented_tolerance(values):
    rng = np.random.default_rng(4)
    n = 20000 if values["road_kind"] == "iso8608" else 2000
    a, b = replay(values, rng.normal(0.0, 1000.0, (n, 4)))
    assert _errors(a, b).max() <= TOL


def test_state_restore_and_refusals():
    from fmpy.fmi1 import FMICallException

    from tests.native_support import capturing_logger as _capturing_logger

    rng = np.random.default_rng(1)
    tau = rng.normal(0.0, 1500.0, (800, 4))
    nat = NativeVehicle({"road_kind": "iso8608", "road_seed": 2, "acc_noise_rms": 0.05, "actuator_delay": 0.003})
    try:
        s = nat.slave
        for k in range(300):
            nat.step(tau[k])
        state = s.getFMUstate()
        blob = s.serializeFMUstate(state)
        a = [nat.step(tau[k]) for k in range(300, 600)]
        s.setFMUstate(s.deSerializeFMUstate(blob))
        nat.n = 300
        assert a == [nat.step(tau[k]) for k in range(300, 600)]
    finally:
        nat.free()
    msgs: list = []
    bad = NativeVehicle({"x_axle_middle": 3.0}, logger=_capturing_logger(msgs), init=False)
    with pytest.raises(FMICallException):
        bad.slave.exitInitializationMode()
    bad.slave.freeInstance()
    assert any("invalid parameters: VehicleParams.x_axles must be ordered front > middle > rear (x forward) (got "
               "(2.2, 3.0, -1.8))" in m for _, m in msgs), msgs
    msgs.clear()
    nat = NativeVehicle({"road_kind": "bump"}, logger=_capturing_logger(msgs))
    try:
        with pytest.raises(FMICallException):
            nat.slave.setReal([nat.vr["tau_ML"]], [float("inf")])
        with pytest.raises(FMICallException):
            nat.slave.doStep(0.0, 0.5e-3)
    finally:
        nat.free()
    assert any("input tau_ML = inf refused" in m for _, m in msgs)
    assert any("communication step size 0.0005" in m for _, m in msgs)


# ---------------------------------------------------------------------------------------------- systems
NAMES = ["vehicle.a_FL", "vehicle.a_ML", "ctrl_FL.tau_cmd", "ctrl_MR.tau_cmd", "vehicle.acc_driver",
         "vehicle.heave"]


@pytest.fixture(scope="module")
def systems():
    wanted = {n: BUILD_SSP / f"{n}.ssp" for n in ("vehicle", "vehicle_all_native")}
    if not all(p.is_file() for p in wanted.values()):
        subprocess.run(["python", "-m", "trailarm", "build"], check=True, cwd=REPO)
    return wanted


def test_vehicle_all_native_is_vehicle_with_every_fmu_swapped(systems):
    from trailarm.cosim.ssp import load_system

    a, b = load_system(systems["vehicle"]), load_system(systems["vehicle_all_native"])
    assert list(a.components) == list(b.components)
    for name, ca in a.components.items():
        want = ca.source.replace("Vehicle.fmu", "VehicleNative.fmu").replace("AlqController.fmu",
                                                                            "AlqControllerNative.fmu")
        assert b.components[name].source == want and ca.connectors == b.components[name].connectors
    assert a.connections == b.connections and a.parameters == b.parameters
    assert b.name == "VehicleAlqAllNative"


@pytest.mark.parametrize("case_name", ["bump_25", "sine_70"])
def test_all_native_closed_loop_equals_the_pythonfmu_system(systems, case_name):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.cases import CASES, run_parameters

    params = run_parameters(CASES[case_name], "limited_5kNm", "alq")
    runs = {}
    for name in ("vehicle", "vehicle_all_native"):
        with Master(systems[name], params=params, observers=[Recorder(NAMES)]) as master:
            runs[name] = master.run(2.0)
        assert runs[name].status == "completed", runs[name].error
    for n in NAMES:
        np.testing.assert_array_equal(np.asarray(runs["vehicle_all_native"][n]), np.asarray(runs["vehicle"][n]),
                                      err_msg=n)
    assert np.max(np.abs(runs["vehicle"]["ctrl_FL.tau_cmd"])) > 100.0


@pytest.mark.parametrize("baseline", ["skyhook", "alq_anchored"])
def test_all_native_heldout_baselines_equal_the_in_process_python_loop(systems, baseline):
    """A held-out scenario with an accelerometer bias and the 5 kN m actuator through vehicle_all_native.ssp against
    the in-process Python closed loop (study/evaluation.simulate): bit for bit."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.evaluation import HELDOUT_SET, load_set, simulate, ssp_parameters

    stop = 0.5
    scenario = load_set(HELDOUT_SET).get("bias_p050_bump_h040_v50")
    names = ["vehicle.acc_driver", "vehicle.tau_app_FL", "vehicle.tau_app_MR", "vehicle.heave"]
    with Master(systems["vehicle_all_native"], params=ssp_parameters(scenario, baseline, "limited_5kNm"),
                observers=[Recorder(names)]) as master:
        res = master.run(stop)
    assert res.status == "completed", res.error
    ref = simulate(scenario, baseline, "limited_5kNm", stop_time=stop)
    for n in names:
        np.testing.assert_array_equal(np.asarray(res[n]), ref[n.split(".", 1)[1]], err_msg=n)


def test_libcosim_runs_vehicle_all_native_like_our_jacobi(systems):
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.cosim.ssp import load_system

    steps = 600
    system = load_system(systems["vehicle_all_native"])
    wanted = [(n.split(".")[0], system.components[n.split(".")[0]].model.variables[n.split(".")[1]].vr)
              for n in NAMES]
    theirs = run_libcosim(systems["vehicle_all_native"], wanted, steps)
    with Master(systems["vehicle_all_native"], algorithm="jacobi", observers=[Recorder(NAMES)]) as master:
        res = master.run(steps * 1e-3)
    mine = np.column_stack([res[n][1:] for n in NAMES])
    np.testing.assert_array_equal(theirs, mine)
    assert np.max(np.abs(mine[:, 2])) > 100.0


HOST_SRC = REPO / "tests" / "c_host" / "vehicle_host.c"


def test_c_host_runs_20_all_native_vehicles_like_our_master(systems, tmp_path):
    """tests/c_host/vehicle_host.c: dlopen VehicleNative + AlqControllerNative, 20 systems of 1 + 4 instances side by
    side (Gauss-Seidel, controllers first), parameters as the SSP binds them; every system equals our master's run of
    vehicle_all_native.ssp bit for bit, and the host frees everything and exits 0."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.cosim.ssp import load_system

    system = load_system(systems["vehicle_all_native"])
    with zipfile.ZipFile(systems["vehicle_all_native"]) as zf:
        zf.extractall(tmp_path / "ssp")
    lines = []
    for comp, values in system.parameters.items():
        model = system.components[comp].model
        for name, value in values.items():
            var = model.variables[name]
            kind = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s"}[var.type]
            lines.append(f"{comp} {kind} {var.vr} {value if kind != 'r' else float(value).hex()}")
    (tmp_path / "params.txt").write_text("\n".join(lines) + "\n")
    host = tmp_path / "vehicle_host"
    subprocess.run(["cc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L", str(HOST_SRC), "-o", str(host), "-ldl"],
                   check=True, capture_output=True)
    fmus = {c: tmp_path / "ssp" / system.components[c].source for c in ("vehicle", "ctrl_FL")}

    def unpack(path, dest):
        with zipfile.ZipFile(path) as zf:
            zf.extractall(dest)
        md = (dest / "modelDescription.xml").read_text()
        return re.search(r'guid="([^"]+)"', md).group(1)

    gv, gc = unpack(fmus["vehicle"], tmp_path / "veh"), unpack(fmus["ctrl_FL"], tmp_path / "ctrl")
    vr = {n: system.components["vehicle"].model.variables[n].vr for n in system.components["vehicle"].model.variables}
    cvr = {n: system.components["ctrl_FL"].model.variables[n].vr
           for n in system.components["ctrl_FL"].model.variables}
    wiring = " ".join(str(x) for x in (
        [vr[f"a_meas_{c}"] for c in CORNERS] + [vr["acc_meas_driver"], vr["acc_meas_hull_mid"]] +
        [vr[f"tau_app_{c}"] for c in CORNERS] + [vr[f"vel_body_{c}"] for c in CORNERS] +
        [vr[f"adot_{c}"] for c in CORNERS] + [vr[f"tau_{c}"] for c in CORNERS] +
        [cvr[n] for n in ("arm_angle", "acc_vertical", "tau_applied", "body_velocity", "arm_rate", "tau_cmd")] +
        [vr["acc_driver"]]))
    steps = 1500
    proc = subprocess.run([str(host), str(tmp_path / "veh" / "binaries" / "linux64" / "VehicleNative.so"), gv,
                           str(tmp_path / "ctrl" / "binaries" / "linux64" / "AlqControllerNative.so"), gc,
                           str(tmp_path / "params.txt"), str(steps), "20", str(tmp_path / "out.txt"), *wiring.split()],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"20 systems x {steps} steps ok" in proc.stdout
    got = np.array([float.fromhex(v) for v in (tmp_path / "out.txt").read_text().split()]).reshape(steps, 2)
    with Master(systems["vehicle_all_native"], observers=[Recorder(["ctrl_FL.tau_cmd", "vehicle.acc_driver"])]) as m:
        res = m.run(steps * 1e-3)
    want = np.column_stack([np.asarray(res["ctrl_FL.tau_cmd"])[1:], np.asarray(res["vehicle.acc_driver"])[1:]])
    np.testing.assert_array_equal(got, want)


def test_a_runaway_loop_stops_at_the_plant_in_both_systems(systems):
    """A held-out run that diverges (skyhook, unlimited torque, class C road: found in the full held-out sweep) must
    stop *at the plant*, at the same step in both systems, with the plant's error: the native plant once passed a
    finite runaway state (|a| ~ 1e58 rad) on as NaN accelerations, which the controller then refused, blaming its
    sensor input (plant/vehicle.py and tp_vehicle.c now refuse non-finite accelerations, same text)."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder
    from trailarm.study.evaluation import HELDOUT_SET, load_set, ssp_parameters

    scenario = load_set(HELDOUT_SET).get("iso_C_v45_s1")
    params = ssp_parameters(scenario, "skyhook", "ideal")
    runs = {}
    for name in ("vehicle", "vehicle_all_native"):
        with Master(systems[name], params=params, observers=[Recorder(["vehicle.acc_driver"])]) as master:
            runs[name] = master.run(scenario.stop_time)
        res = runs[name]
        assert res.status != "completed" and "component 'vehicle'" in (res.error or ""), (name, res.error)
        assert np.all(np.isfinite(np.asarray(res["vehicle.acc_driver"]))), name  # nothing non-finite got out
    assert len(runs["vehicle"]["vehicle.acc_driver"]) == len(runs["vehicle_all_native"]["vehicle.acc_driver"])
