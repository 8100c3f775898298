"""Vehicle FMU: the 9-DOF six-wheel vehicle (plant-spec §3) with four actively torqued trailing arms, FMI 2.0 CS.

A thin face over ``plant.vehicle.Vehicle``: hull heave/pitch/roll, four trailing arms with hydropneumatic struts and
torque actuators (FL, FR, ML, MR), two passive rear corners; tyres that lift off, arm end stops. The road case, speed
and mode are parameters; each wheel sees the road with its axle delay. Outputs are everything a ride study and the
four ALQ channels need (plant-spec §3.5), accelerations from the RHS at the end-of-step state. Fixed step 1 ms.
"""

from __future__ import annotations

from pythonfmu import DefaultExperiment

from ...constants import UNLIMITED
from ...plant.realism import REALISM_DESCRIPTIONS, REALISM_UNITS, Realism
from ...plant.roads import V_REF, make_road
from ...plant.vehicle import OUTPUT_UNITS
from ...plant.vehicle import Vehicle as VehicleModel
from ...plant.vehicle_params import VehicleParams
from ..envelope import add_envelope_parameters
from ..exit_guard import install as install_exit_guard
from ..layer import fmi_limit
from .plant_vars import VEHICLE_ROAD_KINDS, add_realism_parameters, add_road_parameters, make_road_from, read_realism
from .six_wheel import SixWheelFace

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

PER_CORNER = {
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
NAMED = {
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


class Vehicle(SixWheelFace):
    """6x6 vehicle, 9 DOF: four actively torqued trailing arms (front, middle), passive double A-arm rear axle."""

    description = ("9-DOF 6x6 vehicle: hull heave/pitch/roll, four torqued trailing arms with hydropneumatic struts, "
                   "passive rear axle, tyre lift-off, end stops, road with axle delays")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=8.0, step_size=1e-3)

    HULL, REAR, NAMED, PER_CORNER = HULL, REAR, NAMED, PER_CORNER

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        install_exit_guard(kwargs.get("resources"), "Vehicle")  # pythonfmu 0.7.0 exit-path fix (exit_guard.py)
        self.add_vehicle_parameters(VehicleParams())
        self.add_torque_limit()
        self.add_integer("n_sub", "parameter", "RK4 sub-steps per 1 ms communication step", start=1)
        add_road_parameters(self, "bump", VEHICLE_ROAD_KINDS, V_REF)
        add_envelope_parameters(self)
        add_realism_parameters(self, REALISM_UNITS, REALISM_DESCRIPTIONS, REALISM_UNITS, UNLIMITED)
        self.add_inputs_and_outputs(OUTPUT_UNITS)
        self.model = None

    def build_model(self) -> None:
        road = make_road_from(self, make_road, VEHICLE_ROAD_KINDS)
        params = self.vehicle_params()
        realism = read_realism(self, Realism, REALISM_UNITS, fmi_limit)
        self.start(VehicleModel(params, road=road, n_sub=int(self.n_sub), speed=float(self.road_speed),
                                realism=realism), params)
