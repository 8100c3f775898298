"""Realism of the plants: sensor and actuator non-idealities and plant variations (issue 10).

One parameter set, :class:`Realism`, with the names the FMUs expose (``acc_bias``, ``acc_noise_rms``, ``sensor_seed``,
``angle_resolution``, ``actuator_lag``, ``actuator_rate_max``, ``actuator_delay``, ``payload_mass``, ``payload_x``,
``gas_precharge_scale``, ``damping_scale``, ``tyre_stiffness_scale``, ``road_grade``).  The defaults are the ideal
plant of plant-spec §2-§3: with them every model output is bit-for-bit what it was without this module (every
effect below is skipped, not multiplied by 1 or added as 0).

Sensors (only the *measured* outputs that controllers read, ``*_meas*``; the ride outputs stay true):

* ``acc_bias`` [m/s²]: constant offset added to every accelerometer reading;
* ``acc_noise_rms`` [m/s²]: white Gaussian noise, one independent sample per accelerometer and output time, from a
  ``numpy.random.Generator(PCG64(sensor_seed))`` (reproducible, part of the model snapshot);
* ``angle_resolution`` [rad]: arm-angle encoder quantisation ``res * floor(a/res + 1/2)`` (0 = off);
* ``road_grade`` [rad]: a body-fixed accelerometer on a grade γ with the hull pitched by θ (nose down) reads
  ``g (cos(θ - γ) - 1) ≈ g (cos γ - 1) + g θ sin γ`` in addition to the kinematic acceleration (gravity removed).

Actuator (between the saturated command and the torque the plant applies, in this order):

* ``actuator_delay`` [s]: pure transport delay, a whole number of communication steps (FIFO of commands; the torque
  before the first delayed command is 0);
* ``actuator_lag`` [s]: first-order lag T, exact for the held (ZOH) command: the lag state moves
  ``x+ = u + (x - u) e^(-h/T)`` and the plant is given the *mean* torque of the interval,
  ``u + (x - u)(T/h)(1 - e^(-h/T))`` (so the torque impulse is exact);
* ``actuator_rate_max`` [N·m/s]: the lag state changes by at most ``rate_max h`` per step; a limited step applies the
  mean of the linear ramp, ``(x + x+)/2``; without a lag every step is such a ramp (``inf`` = off).

Plant variations (used by :class:`plant.vehicle.Vehicle` and :class:`plant.quarter_car.QuarterCar`): a payload
``payload_mass`` [kg] on the hull at ``x = payload_x`` [m] (hull frame, at the hull CG height; negative = mass removed,
a lighter hull; the quarter car adds it to its body share M_q); the struts' gas
precharge (gas mass, ``p_s`` at the design volume) × ``gas_precharge_scale``; every suspension damper (strut bleed and
orifices, the rear dampers) × ``damping_scale``; the tyre radial stiffness × ``tyre_stiffness_scale``; a road grade
``road_grade`` [rad] (normal gravity ``g cos γ``, longitudinal load transfer as a hull pitch moment).  The hardware
(strut precharge, mounts, rear preload) stays that of the nominal design: a varied plant is *not* re-designed, it
settles to its own static equilibrium, where the model starts.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

from ..errors import ParameterError
from ..validate import finite, nonnegative, positive, positive_or_inf

__all__ = ["Realism", "Actuator", "Sensors", "REALISM_UNITS", "REALISM_DESCRIPTIONS"]

#: FMU parameter name -> unit
REALISM_UNITS: dict[str, str] = {
    "acc_bias": "m/s2", "acc_noise_rms": "m/s2", "sensor_seed": "1", "angle_resolution": "rad",
    "actuator_lag": "s", "actuator_rate_max": "N.m/s", "actuator_delay": "s",
    "payload_mass": "kg", "payload_x": "m", "gas_precharge_scale": "1", "damping_scale": "1",
    "tyre_stiffness_scale": "1", "road_grade": "rad",
}
#: FMU parameter name -> description
REALISM_DESCRIPTIONS: dict[str, str] = {
    "acc_bias": "constant offset of every accelerometer reading (measured outputs only)",
    "acc_noise_rms": "white Gaussian noise RMS per accelerometer sample (measured outputs only)",
    "sensor_seed": "seed of the accelerometer noise generator",
    "angle_resolution": "arm-angle encoder resolution (quantisation of the measured arm angle; 0 = off)",
    "actuator_lag": "first-order lag time constant of the torque actuators (0 = none)",
    "actuator_rate_max": "torque-rate limit of the actuators (1e30 = none)",
    "actuator_delay": "transport delay of the torque actuators, a multiple of the 1 ms step (0 = none)",
    "payload_mass": "payload on the hull (plant variation; struts not re-designed)",
    "payload_x": "payload position in the hull frame, x forward of the hull CG (at CG height)",
    "gas_precharge_scale": "factor on the strut gas precharge of the nominal design",
    "damping_scale": "factor on every suspension damper (strut bleed and orifices, rear dampers)",
    "tyre_stiffness_scale": "factor on the tyre radial stiffness",
    "road_grade": "road grade (+ = climbing): normal gravity g cos(grade), load transfer, accelerometer gravity term",
}


@dataclass(frozen=True, slots=True)
class Realism:
    """Sensor, actuator and plant-variation parameters (module docstring); defaults = the ideal, nominal plant."""

    acc_bias: float = 0.0
    acc_noise_rms: float = 0.0
    sensor_seed: int = 0
    angle_resolution: float = 0.0
    actuator_lag: float = 0.0
    actuator_rate_max: float = math.inf
    actuator_delay: float = 0.0
    payload_mass: float = 0.0
    payload_x: float = 0.0
    gas_precharge_scale: float = 1.0
    damping_scale: float = 1.0
    tyre_stiffness_scale: float = 1.0
    road_grade: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            unit = "" if REALISM_UNITS[f.name] == "1" else REALISM_UNITS[f.name]
            if f.name == "sensor_seed":
                if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 0:
                    raise ParameterError(f"Realism.sensor_seed must be an integer >= 0 (got {v!r})")
            elif f.name == "actuator_rate_max":
                positive_or_inf("Realism", f.name, v, unit, "inf = no limit")
            elif f.name in ("acc_noise_rms", "angle_resolution", "actuator_lag", "actuator_delay"):
                nonnegative("Realism", f.name, v, unit)
            elif f.name in ("gas_precharge_scale", "damping_scale", "tyre_stiffness_scale"):
                positive("Realism", f.name, v, unit)
            else:
                finite("Realism", f.name, v, unit)
        if not abs(self.road_grade) < 0.5:
            raise ParameterError(f"Realism.road_grade must lie within +-0.5 rad (got {self.road_grade!r})")

    @property
    def ideal_sensors(self) -> bool:
        """No sensor effect: the measured outputs equal the true ones bit for bit."""
        return (self.acc_bias == 0.0 and self.acc_noise_rms == 0.0 and self.angle_resolution == 0.0
                and self.road_grade == 0.0)

    @property
    def ideal_actuator(self) -> bool:
        """No actuator dynamics: the plant applies the saturated command."""
        return self.actuator_lag == 0.0 and self.actuator_rate_max == math.inf and self.actuator_delay == 0.0

    @property
    def nominal_plant(self) -> bool:
        """No plant variation."""
        return (self.payload_mass == 0.0 and self.gas_precharge_scale == 1.0 and self.damping_scale == 1.0
                and self.tyre_stiffness_scale == 1.0 and self.road_grade == 0.0)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Actuator:
    """Delay -> rate-limited first-order lag for ``n`` torque actuators (module docstring); state in SI N·m."""

    def __init__(self, n: int, realism: Realism) -> None:
        self.n = n
        self.lag = float(realism.actuator_lag)
        self.rate_max = float(realism.actuator_rate_max)
        self.delay = float(realism.actuator_delay)
        self._dt: float | None = None
        self.reset()

    def reset(self) -> None:
        self.x = [0.0] * self.n  # lag state (the torque at the start of the next step)
        self.fifo: list[list[float]] = []

    def _configure(self, dt: float) -> None:
        nd = round(self.delay / dt)
        if abs(nd * dt - self.delay) > 1e-9 * max(1.0, self.delay):
            raise ValueError(f"actuator_delay = {self.delay!r} s must be a whole number of steps of {dt!r} s")
        self._nd = int(nd)
        if self.lag > 0.0:
            e = math.exp(-dt / self.lag)
            self._e = e
            self._m = (self.lag / dt) * (1.0 - e)  # mean weight of (x - u) over the step
        self._dmax = self.rate_max * dt
        self._dt = dt

    def apply(self, u: list[float], dt: float) -> list[float]:
        """The torques the plant applies over the next step of ``dt`` given the (saturated) commands ``u``."""
        if dt != self._dt:
            self._configure(dt)
        if self._nd:
            self.fifo.append(list(u))
            u = self.fifo.pop(0) if len(self.fifo) > self._nd else [0.0] * self.n
        lag = self.lag > 0.0
        limited = math.isfinite(self.rate_max)
        if not lag and not limited:
            self.x = list(u)
            return list(u)
        out = []
        for i in range(self.n):
            x, ui = self.x[i], u[i]
            if lag:
                xn = ui + (x - ui) * self._e
                mean = ui + (x - ui) * self._m
            else:  # rate limit alone: the torque ramps linearly from x to x+ over the step
                xn = ui
                mean = ui
            if limited:
                if abs(xn - x) > self._dmax:
                    xn = x + math.copysign(self._dmax, xn - x)
                    mean = 0.5 * (x + xn)
                elif not lag:
                    mean = 0.5 * (x + xn)
            self.x[i] = xn
            out.append(mean)
        return out

    def get_state(self) -> tuple:
        return (tuple(self.x), tuple(tuple(c) for c in self.fifo))

    def set_state(self, state: tuple) -> None:
        x, fifo = state
        self.x = [float(v) for v in x]
        self.fifo = [list(c) for c in fifo]


class Sensors:
    """Accelerometer bias/noise/grade term and arm-angle quantisation (module docstring)."""

    def __init__(self, realism: Realism, g: float) -> None:
        self.bias = float(realism.acc_bias)
        self.noise = float(realism.acc_noise_rms)
        self.res = float(realism.angle_resolution)
        self.seed = int(realism.sensor_seed)
        gamma = float(realism.road_grade)
        self.grade_const = g * (math.cos(gamma) - 1.0) if gamma != 0.0 else 0.0
        self.grade_pitch = g * math.sin(gamma) if gamma != 0.0 else 0.0
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.Generator(np.random.PCG64(self.seed))

    def angle(self, a: float) -> float:
        res = self.res
        return res * math.floor(a / res + 0.5) if res > 0.0 else a

    def accelerations(self, values: list[float], pitch: float = 0.0) -> list[float]:
        """Measured readings of the true kinematic accelerations ``values`` (hull pitch ``pitch`` [rad])."""
        offset = self.bias + self.grade_const + self.grade_pitch * pitch
        out = [v + offset for v in values] if offset != 0.0 else list(values)
        if self.noise > 0.0:
            w = self.rng.standard_normal(len(out))
            out = [v + self.noise * float(wi) for v, wi in zip(out, w, strict=True)]
        return out

    def get_state(self) -> dict:
        return dict(self.rng.bit_generator.state)

    def set_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state
