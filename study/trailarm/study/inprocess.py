"""The project's closed loops stepped in-process, without FMI: the same plain-Python plant and controller objects the
FMUs wrap, in the same order, with the same connections and the same parameter values as the SSP systems under our
Gauss-Seidel master. This module holds the ONE implementation of those loops (:class:`VehicleLoop`,
:class:`QuarterCarLoop`); the evaluation, the studies, the bench and the tuning tools build their plants and channels
and step them here.

Used as the reference of the FMI overhead (``make bench``), by parameter studies that need no FMUs, and by a test
that the co-simulation of ``build/ssp/*.ssp`` gives the *same bits* as these loops (so the FMU faces, the SSP and the
master add nothing but data transport).

Semantics per step n (t_n = t0 + n h): every controller reads the plant outputs at t_n (the measured arm angle and
acceleration, the torque applied over the previous step, the body velocity and arm rate for the sky-hook mode --
the SSP's connections) and computes its torque; the plant then steps over [t_n, t_n+1) with those torques held
(sample -> compute -> actuate). A Jacobi master holds every command one step more (``jacobi`` / ``actuation_delay``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache
from operator import attrgetter
from types import SimpleNamespace
from typing import Any

import numpy as np

from trailarm.constants import ARM_CORNERS, BASE_STEP, UNLIMITED, V_PAPER_LOW
from trailarm.study.paths import SSP_SOURCES

CORNERS = ARM_CORNERS
#: the true acceleration each channel's measured input derives from (plant-spec §3.5, paper Fig. 8)
CHANNEL_ACC = {"FL": "acc_driver", "FR": "acc_driver", "ML": "acc_hull_mid", "MR": "acc_hull_mid"}
#: the measured acceleration each channel reads in vehicle.ssp (equal to :data:`CHANNEL_ACC` without sensor realism)
CHANNEL_ACC_MEAS = {"FL": "acc_meas_driver", "FR": "acc_meas_driver", "ML": "acc_meas_hull_mid",
                    "MR": "acc_meas_hull_mid"}
_FMU_ONLY = {"use_measured_torque"}
#: start values of the plant FMUs' road parameters (trailarm.fmus.faces.plant_vars.add_road_parameters)
ROAD_DEFAULTS: dict[str, Any] = {"road_kind": "bump", "road_mode": "time", "road_h": 0.04, "road_speed": V_PAPER_LOW,
                                 "road_t0": 0.0, "road_sides": "both", "road_class": "C", "road_seed": 0,
                                 "road_lateral": "identical"}


# ------------------------------------------------------------------------------------------------ parameter values
@lru_cache(maxsize=8)
def _source_values(system: str) -> dict[str, dict[str, Any]]:
    """Component -> {parameter: value} of the source SSP ``ssp/<system>/`` (its ``.ssv`` bindings, read by the
    master's SSP reader without opening any FMU)."""
    from trailarm.cosim.ssp import load_system

    loaded = load_system(SSP_SOURCES / system, validate=False)
    try:
        return {name: {p: pv.value for b in comp.bindings for p, pv in b.values.items()}
                for name, comp in loaded.components.items()}
    finally:
        loaded.close()


def source_values(system: str, component: str) -> dict[str, Any]:
    """The parameter values the source ``ssp/<system>/`` binds to ``component`` (a fresh dict)."""
    return dict(_source_values(system)[component])


def alq_params(values: Mapping[str, Any]) -> Any:
    """``AlqParams`` from AlqController FMU parameter values (the FMU face's mapping, mirrored)."""
    from trailarm.controller.params import AlqParams

    kw = {k: v for k, v in values.items()
          if k not in _FMU_ONLY and not k.startswith("theta0_") and k not in ("model_n", "model_m")}
    n, m = int(values.get("model_n", 2)), int(values.get("model_m", 0))
    if n != 2 or m != 0:
        kw["n"], kw["m"] = n, m
    # theta = (b_m .. b_0, a_(n-1) .. a_0) from theta0_b0..b3, theta0_a0..a3 (faces/alq_controller.py model_theta0)
    names = [f"b{i}" for i in range(m, -1, -1)] + [f"a{j}" for j in range(n - 1, -1, -1)]
    if any(f"theta0_{x}" in values for x in names):
        kw["theta0"] = tuple(float(values.get(f"theta0_{x}", 0.0)) for x in names)
    for key in ("tau_max", "hf_cutoff", "anchor_cutoff", "tau_rate_max", "supervisor_power", "supervisor_tracking",
                "supervisor_duty", "supervisor_verify"):
        if key in kw and kw[key] >= UNLIMITED:
            kw[key] = math.inf
    if kw.get("torque_scale", None) == 0.0:
        kw["torque_scale"] = None
    return AlqParams(**kw)


def road_from_values(values: Mapping[str, Any], vehicle: bool = False) -> Any:
    """The road a plant FMU builds from its road parameter values (missing ones take the FMU's start values); None
    for a flat (or external) road. The FMU faces' own function
    (``trailarm.fmus.faces.plant_vars.make_road_from``) does the work."""
    from trailarm.fmus.faces.plant_vars import ROAD_KINDS, VEHICLE_ROAD_KINDS, make_road_from
    from trailarm.plant.roads import make_road

    road = SimpleNamespace(**{**ROAD_DEFAULTS, **{k: v for k, v in values.items() if k.startswith("road_")}})
    return make_road_from(road, make_road, VEHICLE_ROAD_KINDS if vehicle else ROAD_KINDS)


def vehicle_channel_values(corner: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The FMU parameter values of channel ``corner`` in ``build/ssp/vehicle.ssp``: the source ``.ssv`` of its axle
    plus the computed initial model (:func:`trailarm.study.project.computed_parameters`), plus ``overrides``."""
    from trailarm.study.project import computed_parameters

    name = "controller_front.ssv" if corner.startswith("F") else "controller_mid.ssv"
    values = source_values("vehicle", f"ctrl_{corner}")
    values.update(computed_parameters()["vehicle"][name])
    values.update(overrides or {})
    return values


def quarter_car_values(overrides: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """(plant, controller) FMU parameter values of ``build/ssp/quarter_car.ssp`` (sources + computed θ0)."""
    from trailarm.study.project import computed_parameters

    plant = source_values("quarter_car", "plant")
    ctrl = source_values("quarter_car", "controller")
    ctrl.update(computed_parameters()["quarter_car"]["controller.ssv"])
    for key, value in (overrides or {}).items():
        comp, name = key.split(".", 1)
        (plant if comp == "plant" else ctrl)[name] = value
    return plant, ctrl


# ------------------------------------------------------------------------------------------------ the loops
class VehicleLoop:
    """The vehicle and its four ALQ channels, wired as in ``vehicle.ssp`` (each channel reads ``a_meas_<c>``, its
    measured acceleration, ``tau_app_<c>`` if it uses the measured torque, ``vel_body_<c>`` and ``adot_<c>``).

    ``channels``: corner -> (channel, uses the measured torque); the channels are reset to the plant's initial
    measured arm angles here.
    """

    def __init__(self, vehicle: Any, channels: Mapping[str, tuple[Any, bool]]) -> None:
        self.vehicle = vehicle
        self.channels = dict(channels)
        o = vehicle.outputs
        for c, (ch, _) in self.channels.items():
            ch.reset(o[f"a_meas_{c}"])

    def run(self, n_steps: int, h: float = BASE_STEP, record: Sequence[str] = (), jacobi: bool = False,
            acc_offset: tuple[int, float] | None = None) -> dict[str, np.ndarray]:
        """Step ``n_steps`` times; returns the ``record`` columns (``n_steps + 1`` samples each, t_0 .. t_N).

        ``record``: vehicle output names and ``ctrl_<corner>.<attribute>`` channel attributes. ``jacobi``: every
        command reaches the plant one step later (the first step applies the channels' initial commands).
        ``acc_offset = (n_on, offset)``: from step ``n_on`` on, ``offset`` is added to the measured accelerations
        the channels read (an accelerometer drift appearing after power-up).
        """
        vehicle = self.vehicle
        veh_cols = [n for n in record if not n.startswith("ctrl_")]
        ctl_names = [n for n in record if n.startswith("ctrl_")]
        ctl_cols = [(self.channels[n[5:].split(".", 1)[0]][0], n.split(".", 1)[1]) for n in ctl_names]
        buf = np.empty((n_steps + 1, len(veh_cols) + len(ctl_cols)))

        def row() -> list[float]:
            o = vehicle.outputs
            return [o[k] for k in veh_cols] + [getattr(ch, a) for ch, a in ctl_cols]

        wiring = [(ch.step, meas, f"a_meas_{c}", CHANNEL_ACC_MEAS[c], f"tau_app_{c}", f"vel_body_{c}", f"adot_{c}")
                  for c, (ch, meas) in self.channels.items()]
        acc_keys = sorted({w[3] for w in wiring})
        held = [ch.tau_cmd for ch, _ in self.channels.values()]
        step_on, offset = acc_offset if acc_offset is not None else (n_steps + 1, 0.0)
        nan = math.nan
        vstep = vehicle.step
        buf[0] = row()
        for n in range(n_steps):
            o = vehicle.outputs
            if n >= step_on:
                o = dict(o)
                for k in acc_keys:
                    o[k] += offset
            taus = [chstep(o[a], o[acc], o[ta] if meas else nan, body_velocity=o[vb], arm_rate=o[ad])
                    for chstep, meas, a, acc, ta, vb, ad in wiring]
            if jacobi:
                taus, held = held, taus
            vstep(n * h, h, taus)
            buf[n + 1] = row()
        names = veh_cols + ctl_names
        return {name: buf[:, i] for i, name in enumerate(names)}


class QuarterCarLoop:
    """The quarter car and one ALQ channel, wired as in ``quarter_car.ssp`` (the channel reads ``arm_angle_meas``,
    ``acc_body_meas`` and, if ``measured``, ``tau_applied``); the channel is reset to the initial measured angle."""

    def __init__(self, plant: Any, channel: Any, measured: bool) -> None:
        self.plant, self.channel, self.measured = plant, channel, measured
        channel.reset(plant.arm_angle_meas)

    def run(self, n_steps: int, h: float = BASE_STEP, record: Sequence[str] = (),
            actuation_delay: int = 0) -> dict[str, np.ndarray]:
        """Step ``n_steps`` times; returns the ``record`` columns (``plant.<attribute>`` / ``controller.<attribute>``,
        ``n_steps + 1`` samples each). ``actuation_delay`` holds each command that many more steps (1 = Jacobi)."""
        qc, ch, measured = self.plant, self.channel, self.measured
        plant_cols = [name for name in record if name.startswith("plant.")]
        ctrl_cols = [name for name in record if not name.startswith("plant.")]
        plant_get, ctrl_get = _getter(plant_cols), _getter(ctrl_cols)
        buf = np.empty((n_steps + 1, len(record)))

        def row() -> tuple[float, ...]:
            return plant_get(qc) + ctrl_get(ch)

        pending = [ch.tau_cmd] * actuation_delay
        nan = math.nan
        chstep, qstep = ch.step, qc.step
        buf[0] = row()
        for n in range(n_steps):
            tau = chstep(qc.arm_angle_meas, qc.acc_body_meas, qc.tau_applied if measured else nan)
            if actuation_delay:
                pending.append(tau)
                tau = pending.pop(0)
            qstep(n * h, h, tau)
            buf[n + 1] = row()
        return {name: buf[:, i] for i, name in enumerate(plant_cols + ctrl_cols)}


def _getter(names: Sequence[str]) -> Callable[[Any], tuple[float, ...]]:
    """A function returning the attributes ``<owner>.<attribute>`` of ``names`` of one object, as a tuple."""
    attrs = [name.split(".", 1)[1] for name in names]
    if not attrs:
        return lambda obj: ()
    if len(attrs) == 1:
        get_one = attrgetter(attrs[0])
        return lambda obj: (get_one(obj),)
    return attrgetter(*attrs)


def n_steps_of(stop_time: float, h: float = BASE_STEP) -> int:
    """Number of steps of a run of ``stop_time`` seconds."""
    return int(round(stop_time / h))


# ------------------------------------------------------------------------------------------------ the SSP systems
def vehicle_loop(road: Any = None, vehicle_params: Any = None,
                 channel_values: Mapping[str, Mapping[str, Any]] | None = None, mode: str | None = None,
                 speed: float | None = None, realism: Any = None) -> VehicleLoop:
    """A :class:`VehicleLoop` of ``vehicle.ssp``'s models (see :func:`run_vehicle` for the parameters)."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams

    if vehicle_params is None:
        vehicle_params = VehicleParams(tau_max=math.inf)
    vehicle = Vehicle(vehicle_params, road=road, speed=speed, realism=realism)
    channel_values = channel_values or {c: vehicle_channel_values(c) for c in CORNERS}
    channels = {}
    for c in CORNERS:
        values = dict(channel_values[c])
        if mode is not None:
            values["mode"] = mode
        channels[c] = (AlqChannel(alq_params(values)), bool(values.get("use_measured_torque", False)))
    return VehicleLoop(vehicle, channels)


def run_vehicle(road: Any = None, stop_time: float = 8.0, h: float = BASE_STEP, vehicle_params: Any = None,
                channel_values: dict[str, dict[str, Any]] | None = None, mode: str | None = None,
                record: Sequence[str] | None = None, speed: float | None = None) -> dict[str, np.ndarray]:
    """The vehicle + four ALQ channels closed loop; returns ``time`` and the recorded outputs.

    Parameters
    ----------
    road : road object (``plant.roads``); None = flat.
    vehicle_params : ``VehicleParams``; default: the FMU's defaults (plant-spec §4.2 set, ideal actuator).
    channel_values : corner -> AlqController FMU parameter values; default: those of ``vehicle.ssp``.
    mode : if given, overrides every channel's ``mode`` ("alq", "ordinary_alq", "passive").
    record : vehicle output names (default: a ride set) and ``ctrl_<corner>.<attribute>`` controller attributes.
    """
    loop = vehicle_loop(road, vehicle_params, channel_values, mode, speed)
    record = record or ["acc_heave", "acc_pitch", "acc_driver", "acc_crew", "heave", "pitch"] + \
        [f"a_{c}" for c in CORNERS] + [f"tau_app_{c}" for c in CORNERS]
    n_steps = n_steps_of(stop_time, h)
    out = loop.run(n_steps, h, record)
    out["time"] = np.arange(n_steps + 1) * h
    return out


def quarter_car_loop(overrides: Mapping[str, Any] | None = None, plant_params: Any = None) -> QuarterCarLoop:
    """A :class:`QuarterCarLoop` of ``quarter_car.ssp``'s models and parameter values (plus ``overrides``,
    ``component.variable -> value``)."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import QuarterCar

    plant_values, ctrl_values = quarter_car_values(overrides)
    qc = QuarterCar(plant_params if plant_params is not None else QuarterCarParams(),
                    road=road_from_values(plant_values))
    return QuarterCarLoop(qc, AlqChannel(alq_params(ctrl_values)),
                          bool(ctrl_values.get("use_measured_torque", False)))


def run_quarter_car(stop_time: float = 8.0, h: float = BASE_STEP, overrides: dict[str, Any] | None = None,
                    actuation_delay: int = 0) -> dict[str, np.ndarray]:
    """The quarter car + one ALQ channel of ``quarter_car.ssp``, in-process.

    ``actuation_delay = 0`` is the Gauss-Seidel semantics of our master (controller first); ``1`` holds each torque
    command one more step before the plant sees it -- exactly what a Jacobi master does (the plant steps from the
    controller output of the previous communication point).
    """
    loop = quarter_car_loop(overrides)
    names = {"plant.arm_angle": "arm_angle", "plant.acc_body": "acc_body", "plant.tau_applied": "tau_applied",
             "controller.tau_cmd": "tau_cmd", "controller.reference": "reference"}
    n_steps = n_steps_of(stop_time, h)
    cols = loop.run(n_steps, h, list(names), actuation_delay=actuation_delay)
    out = {short: cols[name] for name, short in names.items()}
    out["time"] = np.arange(n_steps + 1) * h
    return out


__all__ = ["CHANNEL_ACC", "CHANNEL_ACC_MEAS", "CORNERS", "QuarterCarLoop", "VehicleLoop", "alq_params",
           "quarter_car_loop", "quarter_car_values", "road_from_values", "run_quarter_car", "run_vehicle",
           "source_values", "vehicle_channel_values", "vehicle_loop"]
