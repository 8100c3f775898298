"""Vehicle FMU: the 9-DOF six-wheel vehicle (plant-spec §3) with four actively torqued trailing arms, FMI 2.0 CS.

A thin face over ``plant.vehicle.Vehicle``: hull heave/pitch/roll, four trailing arms with hydropneumatic struts and
torque actuators (FL, FR, ML, MR), two passive rear corners; tyres that lift off, arm end stops. The road case, speed
and mode are parameters; each wheel sees the road with its axle delay. Outputs are everything a ride study and the
four ALQ channels need (plant-spec §3.5), accelerations from the RHS at the end-of-step state. Fixed step 1 ms.
"""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from Vehicle_impl.envelope import Envelope, add_envelope_parameters
from Vehicle_impl.exit_guard import install as install_exit_guard
from Vehicle_impl.layer import UNLIMITED, TrailarmSlave, escape_log, fmi_limit
from Vehicle_impl.plant.params import ArmParams, StrutParams, TyreParams
from Vehicle_impl.plant.realism import REALISM_DESCRIPTIONS, REALISM_UNITS, Realism
from Vehicle_impl.plant.roads import V_REF, make_road
from Vehicle_impl.plant.vehicle import ARM_CORNERS, OUTPUT_UNITS
from Vehicle_impl.plant.vehicle import Vehicle as VehicleModel
from Vehicle_impl.plant.vehicle_params import RearCornerParams, VehicleParams
from Vehicle_impl.plant_vars import (
    ARM,
    STRUT,
    TYRE,
    VEHICLE_ROAD_KINDS,
    VEHICLE_TRIPLES,
    add_realism_parameters,
    add_road_parameters,
    make_road_from,
    read_realism,
)

HULL = {
    "m_total": ("kg", "total vehicle mass (hull = m_total - unsprung masses)"),
    "I_yy": ("kg.m2", "hull pitch inertia about its centre of gravity"),
    "I_xx": ("kg.m2", "hull roll inertia about its centre of gravity"),
    "h_cg": ("m", "hull centre-of-gravity height above flat ground at the static state"),
    "half_track": ("m", "lateral distance of the wheel centres from the centre line"),
    "g": ("m/s2", "gravitational acceleration"),
}
REAR = {
    "m_r": ("kg", "rear (passive double A-arm) unsprung mass per wheel"),
    "k_r": ("N/m", "rear wheel rate"),
    "c_r_bump": ("N.s/m", "rear damping at the wheel, bump"),
    "c_r_reb": ("N.s/m", "rear damping at the wheel, rebound"),
    "s_lo": ("m", "rear bump stop travel (negative = compression)"),
    "s_hi": ("m", "rear rebound stop travel"),
    "k_rstop": ("N/m", "rear stop stiffness"),
}

_DESCRIPTIONS = {
    "a": "arm angle {c} (absolute, + = rebound / wheel down)",
    "adot": "arm angular rate {c}",
    "defl": "suspension deflection {c}, compression positive",
    "tyre": "vertical tyre force {c} (0 = lifted off)",
    "contact": "tyre contact flag {c} (1 = in contact)",
    "p": "strut gas pressure {c}",
    "stroke": "strut stroke {c} (static length minus length)",
    "tau_app": "applied (saturated) actuator torque {c}",
    "power": "actuator power tau_app * adot {c}",
    "road": "road height under wheel {c}",
    "vel_body": "true hull vertical velocity above the wheel centre {c} (ideal body-velocity sensor, skyhook)",
    "a_meas": "MEASURED arm angle {c} (encoder quantisation, plant.realism); the controllers read this",
}
_NAMED = {
    "acc_driver": "driver seat vertical acceleration z'' - x_d theta'' (roll omitted, paper Fig. 8), kinematic",
    "acc_driver_full": "driver seat vertical acceleration including the roll term",
    "acc_hull_mid": "hull vertical acceleration above the middle axle, centre line (z'' - x_mid theta'')",
    "acc_heave": "hull CG vertical (heave) acceleration, kinematic, up positive",
    "acc_crew": "crew seat vertical acceleration z'' - x_c theta'' + y_c phi''",
    "acc_pitch": "hull pitch angular acceleration (+ = nose down)",
    "acc_roll": "hull roll angular acceleration (+ = right side down)",
    "heave": "hull CG heave from the static state, up positive",
    "pitch": "hull pitch angle (+ = nose down)",
    "roll": "hull roll angle (+ = right side down, left side up)",
    "driver_z": "driver seat vertical displacement",
    "crew_z": "crew seat vertical displacement",
    "acc_meas_driver": "MEASURED driver-seat vertical acceleration (bias, noise, grade term); front controllers read "
                       "this",
    "acc_meas_hull_mid": "MEASURED hull vertical acceleration above the middle axle (bias, noise, grade term); middle "
                         "controllers read this",
}


def _describe(name: str) -> str:
    if name in _NAMED:
        return _NAMED[name]
    prefix, corner = name.rsplit("_", 1)
    return _DESCRIPTIONS[prefix].format(c=corner)


class Vehicle(TrailarmSlave):
    """6x6 vehicle, 9 DOF: four actively torqued trailing arms (front, middle), passive double A-arm rear axle."""

    description = ("9-DOF 6x6 vehicle: hull heave/pitch/roll, four torqued trailing arms with hydropneumatic struts, "
                   "passive rear axle, tyre lift-off, end stops, road with axle delays")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=8.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        install_exit_guard(kwargs.get("resources"), "Vehicle")  # pythonfmu 0.7.0 exit-path fix (exit_guard.py)
        vp = VehicleParams()
        self.add_parameter_table(vp, HULL)
        for field_name, (names, text) in VEHICLE_TRIPLES.items():
            for name, value, axis in zip(names, getattr(vp, field_name), "xyz", strict=True):
                label = text if field_name == "x_axles" else f"{text}, {axis}"
                self.add_real(name, "parameter", "m", label, start=float(value))
        self.add_parameter_table(vp.arm, ARM)
        self.add_parameter_table(vp.strut, STRUT)
        self.add_parameter_table(vp.tyre, TYRE)
        self.add_parameter_table(vp.rear, REAR)
        self.add_real("tau_max", "parameter", "N.m", f"actuator torque limit +-tau_max of the four arms; {UNLIMITED:g} "
                      "= ideal actuator (the paper's simulations)", start=UNLIMITED, min=0.0)
        self.add_integer("n_sub", "parameter", "RK4 sub-steps per 1 ms communication step", start=1,
                         min=1, max=1000)
        add_road_parameters(self, "bump", VEHICLE_ROAD_KINDS, V_REF)
        add_envelope_parameters(self)
        add_realism_parameters(self, REALISM_UNITS, REALISM_DESCRIPTIONS, REALISM_UNITS, UNLIMITED)
        for c in ARM_CORNERS:
            self.add_real(f"tau_{c}", "input", "N.m", f"actuator torque command {c}, + increases the arm angle")
        self._outputs = [name for name in OUTPUT_UNITS]
        for name, unit in OUTPUT_UNITS.items():
            if hasattr(type(self), name):
                raise TypeError(f"Vehicle output {name!r} would shadow a class attribute of the FMU slave")
            self.add_real(name, "output", unit, _describe(name), depends_on=[])
        self.model = None

    def _params(self) -> VehicleParams:
        hull = self.read_parameter_table(HULL)
        triples = {f: tuple(float(getattr(self, n)) for n in names) for f, (names, _) in VEHICLE_TRIPLES.items()}
        tau_max = fmi_limit(self.tau_max)
        return VehicleParams(arm=ArmParams(**self.read_parameter_table(ARM)),
                             strut=StrutParams(**self.read_parameter_table(STRUT)),
                             tyre=TyreParams(**self.read_parameter_table(TYRE)),
                             rear=RearCornerParams(**self.read_parameter_table(REAR)),
                             tau_max=tau_max, **hull, **triples)

    def build_model(self) -> None:
        road = make_road_from(self, make_road, VEHICLE_ROAD_KINDS)
        params = self._params()
        realism = read_realism(self, Realism, REALISM_UNITS, fmi_limit)
        self.model = VehicleModel(params, road=road, n_sub=int(self.n_sub), speed=float(self.road_speed),
                                  realism=realism)
        self._tau_names = [f"tau_{c}" for c in ARM_CORNERS]
        self._envelope = Envelope(lambda text: self.log(escape_log(text), Fmi2Status.warning),
                                  float(self.env_acc_max), float(self.env_disp_max), float(self.env_stop_time),
                                  ("acc_heave", "acc_driver", "acc_crew", "acc_hull_mid"),
                                  ("heave", "driver_z", "crew_z"), tuple(f"a_{c}" for c in ARM_CORNERS),
                                  params.arm.a_stop_lo, params.arm.a_stop_hi)
        self._publish()

    def _publish(self) -> None:
        self.__dict__.update(self.model.outputs)  # output names are plain attributes (checked in __init__)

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

    def model_state(self):
        return self.model.get_state()

    def set_model_state(self, state) -> None:
        self.model.set_state(state)
        self._publish()
