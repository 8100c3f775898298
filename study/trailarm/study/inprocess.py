"""The project's closed loops stepped in-process, without FMI: the same plain-Python plant and controller objects the
FMUs wrap, in the same order and with the same parameter values as the SSP systems under our Gauss-Seidel master.

Used as the reference of the FMI overhead (``make bench``), by parameter studies that need no FMUs, and by a test
that the co-simulation of ``build/ssp/*.ssp`` gives the *same bits* as these loops (so the FMU faces, the SSP and the
master add nothing but data transport).

Semantics per step n (t_n = t0 + n h): every controller reads the plant outputs at t_n (arm angle, its
acceleration, the torque applied over the previous step) and computes its torque; the plant then steps over
[t_n, t_n+1) with those torques held (sample -> compute -> actuate).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

from trailarm.fmus.layer import UNLIMITED
from trailarm.study.paths import SSP_SOURCES

SSV_NS = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
CORNERS = ("FL", "FR", "ML", "MR")
#: the acceleration each channel is fed (plant-spec §3.5, paper Fig. 8)
CHANNEL_ACC = {"FL": "acc_driver", "FR": "acc_driver", "ML": "acc_hull_mid", "MR": "acc_hull_mid"}
_FMU_ONLY = {"use_measured_torque"}


def read_ssv(path: Path) -> dict[str, Any]:
    """Parameter name -> Python value of an ``.ssv`` file (Real -> float, Integer -> int, Boolean, String)."""
    values: dict[str, Any] = {}
    for p in etree.parse(str(path)).getroot().iter(f"{SSV_NS}Parameter"):
        child = next(c for c in p if isinstance(c.tag, str))
        kind, text = etree.QName(child).localname, child.get("value")
        values[p.get("name")] = {"Real": float, "Integer": int, "String": str,
                                 "Boolean": lambda s: s.strip().lower() in ("true", "1")}[kind](text)
    return values


def alq_params(values: dict[str, Any]):
    """``AlqParams`` from AlqController FMU parameter values (the FMU face's mapping, mirrored)."""
    from trailarm.controller.params import AlqParams

    kw = {k: v for k, v in values.items() if k not in _FMU_ONLY and not k.startswith("theta0_")}
    theta = [values[f"theta0_{n}"] for n in ("b0", "a1", "a0") if f"theta0_{n}" in values]
    if theta:
        kw["theta0"] = tuple(float(x) for x in theta)
    for key in ("tau_max", "hf_cutoff", "anchor_cutoff"):
        if key in kw and kw[key] >= UNLIMITED:
            kw[key] = math.inf
    if kw.get("torque_scale", None) == 0.0:
        kw["torque_scale"] = None
    return AlqParams(**kw)


def vehicle_channel_values(corner: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The FMU parameter values of channel ``corner`` in ``build/ssp/vehicle.ssp``: the source ``.ssv`` of its axle
    plus the computed initial model (:func:`cosim.project.computed_parameters`), plus ``overrides``."""
    from trailarm.study.project import computed_parameters

    name = "controller_front.ssv" if corner.startswith("F") else "controller_mid.ssv"
    values = read_ssv(SSP_SOURCES / "vehicle" / "resources" / name)
    values.update(computed_parameters()["vehicle"][name])
    values.update(overrides or {})
    return values


def run_vehicle(road=None, stop_time: float = 8.0, h: float = 1e-3, vehicle_params=None,
                channel_values: dict[str, dict[str, Any]] | None = None, mode: str | None = None,
                record: list[str] | None = None, speed: float | None = None) -> dict[str, np.ndarray]:
    """The vehicle + four ALQ channels closed loop; returns ``time`` and the recorded outputs.

    Parameters
    ----------
    road : road object (``plant.roads``); None = flat.
    vehicle_params : ``VehicleParams``; default: the FMU's defaults (plant-spec §4.2 set, ideal actuator).
    channel_values : corner -> AlqController FMU parameter values; default: those of ``vehicle.ssp``.
    mode : if given, overrides every channel's ``mode`` ("alq", "ordinary_alq", "passive").
    record : vehicle output names (default: a ride set) and ``ctrl_<corner>.<attribute>`` controller attributes.
    """
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams

    if vehicle_params is None:
        vehicle_params = VehicleParams(tau_max=math.inf)
    vehicle = Vehicle(vehicle_params, road=road, speed=speed)
    channel_values = channel_values or {c: vehicle_channel_values(c) for c in CORNERS}
    channels = {}
    for c in CORNERS:
        values = dict(channel_values[c])
        if mode is not None:
            values["mode"] = mode
        measured = bool(values.get("use_measured_torque", False))
        ch = AlqChannel(alq_params(values))
        ch.reset(vehicle.outputs[f"a_{c}"])
        channels[c] = (ch, measured)
    record = record or ["acc_heave", "acc_pitch", "acc_driver", "acc_crew", "heave", "pitch"] + \
        [f"a_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS]
    n_steps = int(round(stop_time / h))
    out = {name: np.empty(n_steps + 1) for name in record}
    veh_names = [n for n in record if not n.startswith("ctrl_")]
    ctl_names = [(n, channels[n[5:7]][0], n.split(".", 1)[1]) for n in record if n.startswith("ctrl_")]

    def sample(i: int) -> None:
        o = vehicle.outputs
        for name in veh_names:
            out[name][i] = o[name]
        for name, ch, attr in ctl_names:
            out[name][i] = getattr(ch, attr)

    sample(0)
    taus = [0.0, 0.0, 0.0, 0.0]
    for n in range(n_steps):
        t = n * h
        o = vehicle.outputs
        for i, c in enumerate(CORNERS):
            ch, measured = channels[c]
            taus[i] = ch.step(o[f"a_{c}"], o[CHANNEL_ACC[c]], o[f"tau_app_{c}"] if measured else math.nan)
        vehicle.step(t, h, taus)
        sample(n + 1)
    out["time"] = np.arange(n_steps + 1) * h
    return out


def quarter_car_values(overrides: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """(plant, controller) FMU parameter values of ``build/ssp/quarter_car.ssp`` (sources + computed θ0)."""
    from trailarm.study.project import computed_parameters

    res = SSP_SOURCES / "quarter_car" / "resources"
    plant = read_ssv(res / "plant.ssv")
    ctrl = read_ssv(res / "controller.ssv")
    ctrl.update(computed_parameters()["quarter_car"]["controller.ssv"])
    for key, value in (overrides or {}).items():
        comp, name = key.split(".", 1)
        (plant if comp == "plant" else ctrl)[name] = value
    return plant, ctrl


def run_quarter_car(stop_time: float = 8.0, h: float = 1e-3, overrides: dict[str, Any] | None = None,
                    actuation_delay: int = 0) -> dict[str, np.ndarray]:
    """The quarter car + one ALQ channel of ``quarter_car.ssp``, in-process.

    ``actuation_delay = 0`` is the Gauss-Seidel semantics of our master (controller first); ``1`` holds each torque
    command one more step before the plant sees it -- exactly what a Jacobi master does (the plant steps from the
    controller output of the previous communication point).
    """
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar
    from trailarm.plant.roads import make_road

    plant_values, ctrl_values = quarter_car_values(overrides)
    kind = plant_values.get("road_kind", "bump")
    road = None if kind == "flat" else make_road(kind, h=plant_values.get("road_h", 0.04),
                                                  mode=plant_values.get("road_mode", "time"),
                                                  speed=plant_values.get("road_speed", 25 / 3.6))
    qc = QuarterCar(QuarterCarParams(), road=road)
    ch = AlqChannel(alq_params(ctrl_values))
    ch.reset(qc.arm_angle)
    measured = bool(ctrl_values.get("use_measured_torque", False))
    n_steps = int(round(stop_time / h))
    names = ("arm_angle", "acc_body", "tau_applied", "tau_cmd", "reference")
    out = {name: np.empty(n_steps + 1) for name in names}

    def sample(i: int) -> None:
        out["arm_angle"][i], out["acc_body"][i], out["tau_applied"][i] = qc.arm_angle, qc.acc_body, qc.tau_applied
        out["tau_cmd"][i], out["reference"][i] = ch.tau_cmd, ch.reference

    sample(0)
    pending = [ch.tau_cmd] * actuation_delay
    for n in range(n_steps):
        tau = ch.step(qc.arm_angle, qc.acc_body, qc.tau_applied if measured else math.nan)
        if actuation_delay:
            pending.append(tau)
            tau = pending.pop(0)
        qc.step(n * h, h, tau)
        sample(n + 1)
    out["time"] = np.arange(n_steps + 1) * h
    return out
