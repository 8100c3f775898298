"""Helpers for the native plant tests: one QuarterCarNative.fmu instance driven through fmpy, and the Python
reference (plant.quarter_car.QuarterCar) built from the same FMU parameter values as the face
trailarm.fmus.faces.quarter_car does."""

from __future__ import annotations

from typing import Any

import numpy as np

from tests.isolated import project_fmu

QC_OUTPUTS = ("arm_angle", "arm_rate", "acc_body", "body_z", "wheel_z", "tyre_force", "strut_pressure",
              "strut_length", "suspension_deflection", "tau_applied", "road_z_used", "arm_angle_meas",
              "acc_body_meas")


class NativeQuarterCar:
    """One instance of QuarterCarNative.fmu with QuarterCar FMU parameter values."""

    def __init__(self, values: dict[str, Any] | None = None, name: str = "plant", logger=None, init: bool = True):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        path = project_fmu("QuarterCarNative")
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        kw = {"callbacks": logger} if logger is not None else {}
        self.slave.instantiate(**kw)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for key, value in (values or {}).items():
            self.set(key, value)
        self._out = [self.vr[n] for n in QC_OUTPUTS]
        self._in = [self.vr[n] for n in ("tau_cmd", "road_z", "road_zdot")]
        self.n = 0
        self.status = None
        if init:
            self.status = self.slave.exitInitializationMode()

    def set(self, name: str, value: Any) -> None:
        kind = self.vars[name].type
        s = self.slave
        {"Real": lambda: s.setReal([self.vr[name]], [float(value)]),
         "Integer": lambda: s.setInteger([self.vr[name]], [int(value)]),
         "Boolean": lambda: s.setBoolean([self.vr[name]], [bool(value)]),
         "String": lambda: s.setString([self.vr[name]], [str(value)])}[kind]()

    def outputs(self) -> list[float]:
        return self.slave.getReal(self._out)

    def step(self, tau: float, road_z: float = 0.0, road_zdot: float = 0.0, h: float = 1e-3) -> list[float]:
        self.slave.setReal(self._in, [tau, road_z, road_zdot])
        self.slave.doStep(self.n * 1e-3, h)
        self.n += int(round(h / 1e-3))
        return self.outputs()

    def free(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def reference_model(values: dict[str, Any] | None = None):
    """QuarterCar(params, road, n_sub, start_angle, realism) as the pythonfmu face builds it from ``values``."""
    from trailarm.plant.params import ArmParams, QuarterCarParams, StrutParams, TyreParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.plant.realism import Realism
    from trailarm.plant.roads import V_REF, make_road

    v = dict(values or {})
    arm_keys = ("L_a", "r_arm", "m_arm", "I_arm_cg", "m_w", "lever_l_d", "lever_bend", "a0", "strut_beta0",
                "strut_l0", "a_stop_lo", "a_stop_hi", "k_stop", "c_stop")
    strut_keys = ("A_p", "n_poly", "p_atm", "k_w_target", "c1", "c2_bump", "c2_reb", "V_min_frac")
    arm = {k: v[k] for k in arm_keys if k in v}
    if v.get("custom_mount"):
        arm.update(xi_D=v.get("xi_D", 0.8), eta_D=v.get("eta_D", 0.13))
    strut = {k: v[k] for k in strut_keys if k in v}
    if v.get("p_s", 0.0) != 0.0 or v.get("V_s", 0.0) != 0.0:
        strut.update(p_s=v.get("p_s", 0.0), V_s=v.get("V_s", 0.0))
    tyre = {k: v[k] for k in ("R0", "k_t", "c_t") if k in v}
    tau_max = v.get("tau_max", 1e30)
    car = {k: v[k] for k in ("M_q", "g") if k in v}
    params = QuarterCarParams(arm=ArmParams(**arm), strut=StrutParams(**strut), tyre=TyreParams(**tyre),
                              tau_max=np.inf if tau_max >= 1e30 else tau_max, **car)
    from types import SimpleNamespace

    from trailarm.fmus.faces.plant_vars import ROAD_KINDS, make_road_from

    face = SimpleNamespace(road_kind=v.get("road_kind", "bump"), road_mode=v.get("road_mode", "time"),
                           road_h=v.get("road_h", 0.04), road_speed=v.get("road_speed", V_REF),
                           road_t0=v.get("road_t0", 0.0), road_sides=v.get("road_sides", "both"),
                           road_class=v.get("road_class", "C"), road_seed=v.get("road_seed", 0),
                           road_lateral=v.get("road_lateral", "identical"))
    road = make_road_from(face, make_road, ROAD_KINDS)
    kind = str(face.road_kind).strip().lower()
    names = ("acc_bias", "acc_noise_rms", "sensor_seed", "angle_resolution", "actuator_lag", "actuator_rate_max",
             "actuator_delay", "payload_mass", "gas_precharge_scale", "damping_scale", "tyre_stiffness_scale",
             "road_grade")
    rl = {k: v[k] for k in names if k in v}
    if rl.get("actuator_rate_max", 0.0) >= 1e30:
        rl["actuator_rate_max"] = np.inf
    start = v.get("start_angle", params.arm.a0)
    model = QuarterCar(params, road=road, n_sub=int(v.get("n_sub", 1)),
                       start_angle=None if start == params.arm.a0 else start, realism=Realism(**rl))
    return model, kind == "external"


def replay_quarter_car(values: dict[str, Any] | None, tau: np.ndarray, road_z: np.ndarray | None = None,
                       road_zdot: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(native, python) outputs, one row per sample (the initial outputs first), for the torque sequence ``tau``."""
    model, external = reference_model(values)
    nat = NativeQuarterCar(values)
    n = len(tau)
    zr = np.zeros(n) if road_z is None else road_z
    zd = np.zeros(n) if road_zdot is None else road_zdot
    try:
        a = [nat.outputs()]
        b = [[getattr(model, o) for o in QC_OUTPUTS]]
        for k in range(n):
            a.append(nat.step(float(tau[k]), float(zr[k]), float(zd[k])))
            if external:
                model.step(k * 1e-3, 1e-3, float(tau[k]), road_z=float(zr[k]), road_zdot=float(zd[k]))
            else:
                model.step(k * 1e-3, 1e-3, float(tau[k]))
            b.append([getattr(model, o) for o in QC_OUTPUTS])
    finally:
        nat.free()
    return np.array(a), np.array(b)
