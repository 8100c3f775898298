"""What the two 6x6 vehicle faces (Vehicle.fmu, VehicleExudyn.fmu) share: the same interface over two engines.

Both expose the fields of ``plant.vehicle_params.VehicleParams`` (hull, the tuple fields one variable per entry, arm,
strut, tyre, rear corner), the torque limit, the road selection and the envelope, one torque input per actuated arm
and the vehicle's outputs; both build the same ``VehicleParams`` from those values, publish the model's ``outputs``
dict as plain attributes and check the envelope after every step. :class:`SixWheelFace` holds that once; a face
adds its engine's own parameters and its texts (the two engines describe some variables differently).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

from pythonfmu.enums import Fmi2Status

from ...constants import ARM_CORNERS, UNLIMITED
from ...plant.params import ArmParams, StrutParams, TyreParams
from ...plant.vehicle_params import RearCornerParams, VehicleParams
from ..envelope import Envelope
from ..layer import TrailarmSlave, escape_log, fmi_limit
from .plant_vars import ARM, STRUT, TYRE, VEHICLE_TRIPLES

#: parameter tables: FMI name (= field) -> (unit, description)
Table = dict[str, tuple[str, str]]


def describe(name: str, named: Mapping[str, str], per_corner: Mapping[str, str]) -> str:
    """Description of vehicle output ``name``: ``named[name]``, else ``per_corner[prefix]`` for ``prefix_corner``."""
    if name in named:
        return named[name]
    prefix, corner = name.rsplit("_", 1)
    return per_corner[prefix].format(c=corner)


class SixWheelFace(TrailarmSlave):
    """Base of the 6x6 vehicle faces: the shared parameters, inputs, outputs, parameter reading and stepping."""

    #: the face's texts of the hull and rear-corner fields of VehicleParams
    HULL: ClassVar[Table]
    REAR: ClassVar[Table]
    #: output descriptions: whole names, and per-corner templates (``{c}`` = corner)
    NAMED: ClassVar[dict[str, str]]
    PER_CORNER: ClassVar[dict[str, str]]

    #: the engine (plant.vehicle.Vehicle or plant.exudyn_vehicle.ExudynVehicle), built at exitInitializationMode
    model: Any

    def add_vehicle_parameters(self, vp: VehicleParams) -> None:
        """Register the fields of ``vp`` (hull, tuple fields, arm, strut, tyre, rear corner), start values from it."""
        self.add_parameter_table(vp, self.HULL)
        for field_name, (names, text) in VEHICLE_TRIPLES.items():
            for name, value, axis in zip(names, getattr(vp, field_name), "xyz", strict=True):
                label = text if field_name == "x_axles" else f"{text}, {axis}"
                self.add_real(name, "parameter", "m", label, start=float(value))
        self.add_parameter_table(vp.arm, ARM)
        self.add_parameter_table(vp.strut, STRUT)
        self.add_parameter_table(vp.tyre, TYRE)
        self.add_parameter_table(vp.rear, self.REAR)

    def add_torque_limit(self) -> None:
        self.add_real("tau_max", "parameter", "N.m", f"actuator torque limit +-tau_max of the four arms; {UNLIMITED:g} "
                      "= ideal actuator (the paper's simulations)", start=UNLIMITED)

    def add_inputs_and_outputs(self, output_units: Mapping[str, str]) -> None:
        """One torque input per actuated arm, then every output of the engine (all without feedthrough)."""
        for c in ARM_CORNERS:
            self.add_real(f"tau_{c}", "input", "N.m", f"actuator torque command {c}, + increases the arm angle")
        for name, unit in output_units.items():
            if hasattr(type(self), name):
                raise TypeError(f"{type(self).__name__} output {name!r} would shadow a class attribute of the FMU "
                                "slave")
            self.add_real(name, "output", unit, describe(name, self.NAMED, self.PER_CORNER), depends_on=[])
        self._tau_names = [f"tau_{c}" for c in ARM_CORNERS]

    def vehicle_params(self) -> VehicleParams:
        """The VehicleParams of the current parameter values."""
        fields: dict[str, Any] = self.read_parameter_table(self.HULL)
        fields.update({f: tuple(float(getattr(self, n)) for n in names) for f, (names, _) in VEHICLE_TRIPLES.items()})
        return VehicleParams(arm=ArmParams(**self.read_parameter_table(ARM)),
                             strut=StrutParams(**self.read_parameter_table(STRUT)),
                             tyre=TyreParams(**self.read_parameter_table(TYRE)),
                             rear=RearCornerParams(**self.read_parameter_table(self.REAR)),
                             tau_max=fmi_limit(self.tau_max), **fields)

    def start(self, model: Any, params: VehicleParams) -> None:
        """Take ``model`` (outputs, step, get_state, set_state) as the engine; start the envelope watch, publish."""
        self.model = model
        self._envelope = Envelope(lambda text: self.log(escape_log(text), Fmi2Status.warning),
                                  float(self.env_acc_max), float(self.env_disp_max), float(self.env_stop_time),
                                  ("acc_heave", "acc_driver", "acc_crew", "acc_hull_mid"),
                                  ("heave", "driver_z", "crew_z"), tuple(f"a_{c}" for c in ARM_CORNERS),
                                  params.arm.a_stop_lo, params.arm.a_stop_hi)
        self._publish()

    def _publish(self) -> None:
        self.__dict__.update(self.model.outputs)  # output names are plain attributes (checked at registration)

    def advance(self, t: float, h: float) -> None:
        d = self.__dict__
        tau = [float(d[n]) for n in self._tau_names]
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1]) and math.isfinite(tau[2]) and math.isfinite(tau[3])):
            for name, value in zip(self._tau_names, tau, strict=True):
                if not math.isfinite(value):
                    raise ValueError(f"input {name} is not finite ({value!r} N.m)")
        self.model.step(t, h, tau)
        self._publish()
        self._envelope.check(t + h, self.model.outputs)

    def model_state(self) -> Any:
        return self.model.get_state()

    def set_model_state(self, state: Any) -> None:
        self.model.set_state(state)
        self._publish()
