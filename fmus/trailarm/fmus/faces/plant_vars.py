"""FMI variable tables shared by the plant FMUs (QuarterCar, Vehicle): names, units and descriptions of the
parameters of ``plant.params`` and of the road selection (bundled into each plant FMU as
``<Model>_impl.fmus.faces.plant_vars``; the road factory is passed in by the face).
"""

from __future__ import annotations

from ...errors import ParameterError

ARM = {
    "L_a": ("m", "trailing arm length, pivot to wheel centre"),
    "r_arm": ("m", "pivot to arm centre of gravity"),
    "m_arm": ("kg", "arm mass including the lower strut part"),
    "I_arm_cg": ("kg.m2", "arm moment of inertia about its centre of gravity"),
    "m_w": ("kg", "wheel mass (tyre, rim, hub) at the wheel centre"),
    "lever_l_d": ("m", "wheel centre to lower strut mount D (lever of eq. 1)"),
    "lever_bend": ("rad", "bend between arm line and lever (41 deg of eq. 1)"),
    "a0": ("rad", "design (static) arm angle; the strut is designed to hold it with zero torque"),
    "strut_beta0": ("rad", "strut inclination to the hull horizontal at a0"),
    "strut_l0": ("m", "strut length at a0 (defines the hull mount U)"),
    "a_stop_lo": ("rad", "bump stop arm angle"),
    "a_stop_hi": ("rad", "rebound stop arm angle"),
    "k_stop": ("N.m/rad", "end stop stiffness"),
    "c_stop": ("N.m.s/rad", "end stop damping"),
}
STRUT = {
    "A_p": ("m2", "strut piston area"),
    "n_poly": ("1", "polytropic index of the gas (1 isothermal ... 1.4 adiabatic)"),
    "p_atm": ("Pa", "ambient pressure"),
    "k_w_target": ("N/m", "static wheel rate that sizes the gas volume (design mode)"),
    "c1": ("N.s/m", "linear bleed damping along the strut axis"),
    "c2_bump": ("N.s2/m2", "quadratic orifice damping, compression"),
    "c2_reb": ("N.s2/m2", "quadratic orifice damping, extension"),
    "V_min_frac": ("1", "guard: the step fails if the gas volume falls below this fraction of V_s"),
}
TYRE = {
    "R0": ("m", "unloaded tyre radius"),
    "k_t": ("N/m", "tyre radial stiffness"),
    "c_t": ("N.s/m", "tyre radial damping (no tension: the tyre can lift off)"),
}
ROAD_KINDS = ("bump", "ramp", "sine", "iso8608", "flat", "external")


#: the 6x6 vehicle faces (Vehicle.fmu, VehicleExudyn.fmu): tuple fields of VehicleParams, exposed one FMI variable
#: per entry, and the road kinds (no external road: the six wheels need their own delayed profiles)
VEHICLE_TRIPLES = {
    "x_axles": (("x_axle_front", "x_axle_middle", "x_axle_rear"), "wheel-centre x of the axle from the hull CG "
                "(x forward)"),
    "driver_seat": (("driver_seat_x", "driver_seat_y", "driver_seat_z"),
                    "driver seat reference point in the hull frame"),
    "crew_seat": (("crew_seat_x", "crew_seat_y", "crew_seat_z"), "crew seat reference point in the hull frame"),
}
VEHICLE_ROAD_KINDS = ("bump", "ramp", "sine", "iso8608", "flat")
SIDES = {"both": (True, True), "left": (True, False), "right": (False, True)}


def add_road_parameters(slave, default_kind: str, kinds: tuple[str, ...], v_ref: float) -> None:
    """Register the road-selection parameters on a plant FMU (road_kind, road_mode, road_h, road_speed, ...)."""
    slave.add_string("road_kind", f"road under the wheels: {', '.join(kinds)}", start=default_kind)
    slave.add_string("road_mode", "time: eqs. 11-13 in time at the front wheel at any speed; space: the fixed "
                     "spatial profile they describe at 25 km/h", start="time")
    slave.add_real("road_h", "parameter", "m", "bump height / ramp final height / sine peak-to-peak", start=0.04)
    slave.add_real("road_speed", "parameter", "m/s", "vehicle speed (axle delays, space mode, ISO 8608)",
                   start=v_ref)
    slave.add_real("road_t0", "parameter", "s", "time at which the (front) wheel reaches the road feature",
                   start=0.0)
    slave.add_string("road_sides", "wheel tracks carrying the bump/ramp/sine: both, left, right", start="both")
    slave.add_string("road_class", "ISO 8608 class A..H (road_kind = iso8608)", start="C")
    slave.add_integer("road_seed", "parameter", "seed of the ISO 8608 random phases", start=0)
    slave.add_string("road_lateral", "ISO 8608 left/right tracks: identical or independent", start="identical")


def make_road_from(slave, make_road, kinds: tuple[str, ...]):
    """Build the road object selected by the slave's road parameters (None = flat or external)."""
    kind = str(slave.road_kind).strip().lower()
    if kind not in kinds:
        raise ParameterError(f"road_kind {slave.road_kind!r} is unknown; use one of {', '.join(kinds)}")
    sides = str(slave.road_sides).strip().lower()
    if sides not in SIDES:
        raise ParameterError(f"road_sides {slave.road_sides!r} is unknown; use one of {', '.join(SIDES)}")
    if kind in ("external", "flat"):
        return None
    if kind == "iso8608":
        road = make_road("iso8608", road_class=str(slave.road_class), speed=float(slave.road_speed),
                         seed=int(slave.road_seed), lateral=str(slave.road_lateral))
    else:
        road = make_road(kind, h=float(slave.road_h), mode=str(slave.road_mode), speed=float(slave.road_speed),
                         sides=SIDES[sides])
    t0 = float(slave.road_t0)
    return road if t0 == 0.0 else ShiftedRoad(road, t0)


class ShiftedRoad:
    """A road whose feature reaches the front wheel at ``t0`` instead of 0 (a pure time shift)."""

    def __init__(self, road, t0: float) -> None:
        self.road, self.t0 = road, t0
        self.speed = getattr(road, "speed", None)

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0):
        return self.road.z_zdot(t, delay + self.t0, side)


#: realism parameters that apply to the quarter car (payload_x needs a hull, so it is Vehicle-only)
QUARTER_CAR_REALISM = ("acc_bias", "acc_noise_rms", "sensor_seed", "angle_resolution", "actuator_lag",
                       "actuator_rate_max", "actuator_delay", "payload_mass", "gas_precharge_scale", "damping_scale",
                       "tyre_stiffness_scale", "road_grade")


def add_realism_parameters(slave, units: dict, descriptions: dict, names, unlimited: float) -> None:
    """Register the realism parameters (plant.realism.Realism, issue 10) with their ideal defaults."""
    defaults = {"gas_precharge_scale": 1.0, "damping_scale": 1.0, "tyre_stiffness_scale": 1.0,
                "actuator_rate_max": unlimited}
    for name in names:
        if name == "sensor_seed":
            slave.add_integer(name, "parameter", descriptions[name], start=0)
        else:
            slave.add_real(name, "parameter", units[name], descriptions[name], start=defaults.get(name, 0.0))


def read_realism(slave, realism_cls, names, fmi_limit):
    """The ``Realism`` of the slave's parameter values (``actuator_rate_max >= UNLIMITED`` = no limit)."""
    kw = {}
    for name in names:
        v = getattr(slave, name)
        kw[name] = int(v) if name == "sensor_seed" else (fmi_limit(v) if name == "actuator_rate_max" else float(v))
    return realism_cls(**kw)
