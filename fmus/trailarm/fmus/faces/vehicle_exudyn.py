"""VehicleExudyn FMU: the six-wheel vehicle of plant-spec §3 rebuilt as an Exudyn multibody system, FMI 2.0 CS.

A second, independent plant with the interface of ``Vehicle.fmu`` (same inputs, outputs, names, units and signs; the
same parameter names where the two models share them), so that ``vehicle_exudyn.ssp`` is ``vehicle.ssp`` with the
plant swapped.  A thin face over ``plant.exudyn_vehicle.ExudynVehicle``: hull, four trailing arms on revolute joints
with torque actuators, hydropneumatic struts as force elements between their mounts, rear double A-arms, tyres as
radial point contacts that lift off, arm end stops, the paper's roads with axle delays.  Exudyn's generalized-alpha
integrator advances the engine over each 1 ms communication step with the torques held; outputs at the step's end.

Actuator realism (issue 18): ``actuator_lag``, ``actuator_rate_max``, ``actuator_delay`` -- the parameters of
``Vehicle.fmu`` with the same names, units, defaults, ranges and meaning, applied by the same
``plant.realism.Actuator``; the sensor and plant-variation parameters of ``Vehicle.fmu`` are not modelled here.

``exudyn`` is imported from the host Python's site-packages (``pip install exudyn``); without it the FMU refuses to
initialise with a message saying so.  FMU state get/set/serialize: supported (the engine restarts every step from its
initial configuration, which the state holds).  An engine failure (Newton divergence, strut bottoming out) ends the
step with fmi2Discard and a logged message.
"""

from __future__ import annotations

from pythonfmu import DefaultExperiment

from ...constants import UNLIMITED
from ...errors import ParameterError
from ...plant.exudyn_vehicle import OUTPUT_UNITS, ExudynVehicle, RearGeometry
from ...plant.realism import REALISM_DESCRIPTIONS, REALISM_UNITS, Realism
from ...plant.roads import V_REF, make_road
from ...plant.vehicle_params import VehicleParams
from ..envelope import add_envelope_parameters
from ..exit_guard import PythonThread
from ..exit_guard import install as install_exit_guard
from ..layer import fmi_limit
from .plant_vars import VEHICLE_ROAD_KINDS, add_realism_parameters, add_road_parameters, make_road_from, read_realism
from .six_wheel import SixWheelFace

HULL = {
    "m_total": ("kg", "total vehicle mass (hull = m_total - unsprung masses)"),
    "I_yy": ("kg.m2", "hull pitch inertia about its centre of gravity"),
    "I_xx": ("kg.m2", "hull roll inertia about its centre of gravity (yaw inertia I_xx + I_yy; yaw is held)"),
    "h_cg": ("m", "hull centre-of-gravity height above flat ground at the design state"),
    "half_track": ("m", "lateral distance of the wheel centres from the centre line"),
    "g": ("m/s2", "gravitational acceleration"),
}
REAR = {
    "m_r": ("kg", "rear unsprung mass per wheel (upright + wheel; the A-arms are massless links)"),
    "k_r": ("N/m", "rear wheel rate (coil-over spring, vertical, motion ratio 1 at rest)"),
    "c_r_bump": ("N.s/m", "rear damping, bump"),
    "c_r_reb": ("N.s/m", "rear damping, rebound"),
    "s_lo": ("m", "rear bump stop spring travel (negative = compression)"),
    "s_hi": ("m", "rear rebound stop spring travel"),
    "k_rstop": ("N/m", "rear stop stiffness"),
}
REAR_GEOMETRY = {
    "rear_arm_length": ("arm_length", "m", "rear A-arms: inner pivot to ball joint (equal, parallel arms)"),
    "rear_ball_inboard": ("ball_inboard", "m", "rear ball joints inboard of the wheel centre"),
    "rear_lower_ball_dz": ("lower_ball_dz", "m", "rear lower ball joint below (negative) the wheel centre"),
    "rear_upper_ball_dz": ("upper_ball_dz", "m", "rear upper ball joint above the wheel centre"),
    "rear_a_arm_base": ("a_arm_base", "m", "rear A-arms: distance of the two inner pivots along x"),
    "rear_tie_rod_dx": ("tie_rod_dx", "m", "rear tie rod behind the wheel centre"),
    "rear_I_upright": ("I_upright", "kg.m2", "rear upright + wheel inertia about each axis"),
    "rear_spring_height": ("spring_height", "m", "rear coil-over length at rest (vertical)"),
}

#: the realism parameters of Vehicle.fmu that this plant models: the actuator's (plant.realism.Actuator)
ACTUATOR_REALISM = ("actuator_lag", "actuator_rate_max", "actuator_delay")

PER_CORNER = {
    "a": "arm angle {c} (absolute, + = rebound / wheel down), from the engine's pivot and wheel-centre positions",
    "adot": "arm angular rate {c} (arm relative to hull about the joint axis)",
    "defl": "suspension deflection {c}, compression positive",
    "tyre": "vertical tyre force {c} (0 = lifted off)",
    "contact": "tyre contact flag {c} (1 = in contact)",
    "p": "strut gas pressure {c}",
    "stroke": "strut stroke {c} (static length minus length)",
    "tau_app": "applied actuator torque {c}: the saturated command after the actuator's delay, rate limit and lag "
               "(mean over the step)",
    "power": "actuator power tau_app * adot {c}",
    "road": "road height under wheel {c}",
    "vel_body": "hull vertical velocity above the wheel centre {c} (the engine's hull point velocity; skyhook input)",
    "a_meas": "measured arm angle {c}: equals the true one (this plant has no sensor models); the controllers read it",
}
NAMED = {
    "acc_driver": "driver seat vertical acceleration z'' - x_d theta'' (roll omitted, paper Fig. 8), kinematic",
    "acc_driver_full": "driver seat vertical acceleration (the engine's seat point acceleration)",
    "acc_hull_mid": "hull vertical acceleration above the middle axle, centre line (z'' - x_mid theta'')",
    "acc_heave": "hull CG vertical (heave) acceleration, kinematic, up positive",
    "acc_crew": "crew seat vertical acceleration (the engine's seat point acceleration)",
    "acc_pitch": "hull pitch angular acceleration (+ = nose down)",
    "acc_roll": "hull roll angular acceleration (+ = right side down)",
    "heave": "hull CG heave from the static state, up positive",
    "pitch": "hull pitch angle from the static state (+ = nose down)",
    "roll": "hull roll angle from the static state (+ = right side down, left side up)",
    "driver_z": "driver seat vertical displacement",
    "crew_z": "crew seat vertical displacement",
    "acc_meas_driver": "measured driver-seat acceleration: equals acc_driver (no sensor models); front controllers "
                       "read it",
    "acc_meas_hull_mid": "measured hull acceleration above the middle axle: equals acc_hull_mid (no sensor models); "
                         "middle controllers read it",
}


class VehicleExudyn(SixWheelFace):
    """6x6 vehicle as an Exudyn multibody system (hull, 4 trailing arms, 2 double A-arms), Vehicle.fmu's interface."""

    description = ("6x6 vehicle rebuilt in the Exudyn multibody engine: rigid hull, four torqued trailing arms on "
                   "revolute joints with hydropneumatic struts, rear double A-arms, point tyres that lift off, end "
                   "stops, road with axle delays; generalized-alpha integration")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=8.0, step_size=1e-3)

    HULL, REAR, NAMED, PER_CORNER = HULL, REAR, NAMED, PER_CORNER

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        install_exit_guard(kwargs.get("resources"), "VehicleExudyn")  # pythonfmu 0.7.0 exit-path fix (exit_guard.py)
        self._py = PythonThread()  # Exudyn's pybind11 calls on a Python-started thread in a C host (exit_guard.py)
        self.add_vehicle_parameters(VehicleParams())
        rg = RearGeometry()
        for name, (fname, unit, text) in REAR_GEOMETRY.items():
            self.add_real(name, "parameter", unit, text, start=float(getattr(rg, fname)))
        self.add_torque_limit()
        self.add_integer("n_sub", "parameter", "generalized-alpha steps per 1 ms communication step", start=1,
                         min=1, max=1000)
        self.add_real("spectral_radius", "parameter", "1", "generalized-alpha spectral radius rho_inf (1 = no "
                      "numerical damping)", start=0.9)
        add_road_parameters(self, "bump", VEHICLE_ROAD_KINDS, V_REF)
        add_envelope_parameters(self)
        add_realism_parameters(self, REALISM_UNITS, REALISM_DESCRIPTIONS, ACTUATOR_REALISM, UNLIMITED)
        self.add_inputs_and_outputs(OUTPUT_UNITS)
        self.model = None

    def build_model(self) -> None:
        self._py.call(self._build_model)

    def advance(self, t: float, h: float) -> None:
        self._py.call(super().advance, t, h)

    def model_state(self):
        return self._py.call(super().model_state)

    def set_model_state(self, state) -> None:
        self._py.call(super().set_model_state, state)

    def _build_model(self) -> None:
        n_sub = int(self.n_sub)
        if n_sub < 1:
            raise ParameterError(f"n_sub must be an integer >= 1 (got {n_sub})")
        road = make_road_from(self, make_road, VEHICLE_ROAD_KINDS)
        rear = RearGeometry(**{fname: float(getattr(self, name)) for name, (fname, _, _) in REAR_GEOMETRY.items()})
        params = self.vehicle_params()
        realism = read_realism(self, Realism, ACTUATOR_REALISM, fmi_limit)
        self.start(ExudynVehicle(params, road=road, speed=float(self.road_speed), rear=rear,
                                 h=self.fixed_step / n_sub, spectral_radius=float(self.spectral_radius),
                                 realism=realism), params)
