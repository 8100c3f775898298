"""QuarterCar FMU: the nonlinear trailing-arm quarter car with hydropneumatic strut (plant-spec §2), FMI 2.0 CS.

A thin face over ``plant.quarter_car.QuarterCar``: parameters are the fields of ``plant.params`` (start values taken
from the dataclass defaults), the road is selected by parameters (the paper's bump / limited ramp / sinusoid,
ISO 8608, flat) or given as an external input (``road_kind = "external"``: ``road_z``/``road_zdot`` held over the
step). Fixed communication step 1 ms, RK4 with ``n_sub`` sub-steps inside.
"""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment
from QuarterCar_impl.layer import TrailarmSlave
from QuarterCar_impl.plant.params import ArmParams, QuarterCarParams, StrutParams, TyreParams
from QuarterCar_impl.plant.quarter_car import QuarterCar as QuarterCarModel
from QuarterCar_impl.plant.roads import V_REF, make_road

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
CAR = {
    "M_q": ("kg", "body (hull) mass share carried by the corner"),
    "g": ("m/s2", "gravitational acceleration"),
}
ROAD_KINDS = ("bump", "ramp", "sine", "iso8608", "flat", "external")
IDEAL_TAU = 1e30


class QuarterCar(TrailarmSlave):
    """Trailing-arm quarter car with hydropneumatic strut, tyre lift-off, end stops and a torque actuator."""

    description = "Nonlinear trailing-arm quarter car (hydropneumatic strut, tyre lift-off, end stops, torque actuator)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        qc = QuarterCarParams()
        self.add_parameter_table(qc.arm, ARM)
        self.add_parameter_table(qc.strut, STRUT)
        self.add_parameter_table(qc.tyre, TYRE)
        self.add_parameter_table(qc, CAR)
        self.add_real("p_s", "parameter", "Pa", "static gas pressure; 0 = design mode (computed from the static load)",
                      start=0.0)
        self.add_real("V_s", "parameter", "m3", "static gas volume; 0 = design mode (computed from k_w_target)",
                      start=0.0)
        self.add_boolean("custom_mount", "parameter", "use xi_D/eta_D for the lower strut mount "
                         "(false: interpretation A, on the 41 deg lever)", start=False)
        self.add_real("xi_D", "parameter", "m", "lower strut mount along pivot->wheel (if custom_mount)", start=0.8)
        self.add_real("eta_D", "parameter", "m", "lower strut mount normal to the arm, up positive (if custom_mount)",
                      start=0.13)
        self.add_real("tau_max", "parameter", "N.m",
                      f"actuator torque limit +-tau_max; {IDEAL_TAU:g} = ideal actuator (the paper's simulations)",
                      start=IDEAL_TAU)
        self.add_real("start_angle", "parameter", "rad",
                      "initial arm angle at rest; equal to a0 = static equilibrium", start=qc.arm.a0)
        self.add_integer("n_sub", "parameter", "RK4 sub-steps per 1 ms communication step", start=1)
        self.add_string("road_kind", f"road under the wheel: {', '.join(ROAD_KINDS)} (external = road_z input)",
                        start="bump")
        self.add_string("road_mode", "time: eqs. 11-13 in time at any speed; space: fixed spatial profile",
                        start="time")
        self.add_real("road_h", "parameter", "m", "bump height / ramp final height / sine peak-to-peak", start=0.04)
        self.add_real("road_speed", "parameter", "m/s", "vehicle speed (space mode, ISO 8608)", start=V_REF)
        self.add_real("road_t0", "parameter", "s", "time at which the wheel reaches the road feature", start=0.0)
        self.add_string("road_class", "ISO 8608 class A..H (road_kind = iso8608)", start="C")
        self.add_integer("road_seed", "parameter", "seed of the ISO 8608 random phases", start=0)

        self.add_real("tau_cmd", "input", "N.m", "actuator torque command at the pivot, + increases the arm angle")
        self.add_real("road_z", "input", "m", "road height under the wheel (road_kind = external), held over the step")
        self.add_real("road_zdot", "input", "m/s", "road height rate (road_kind = external), held over the step")

        for name, unit, text in (
            ("arm_angle", "rad", "arm angle a below the hull plane, + = rebound (wheel down)"),
            ("arm_rate", "rad/s", "arm angular rate"),
            ("acc_body", "m/s2", "body vertical acceleration, kinematic (gravity removed), up positive"),
            ("body_z", "m", "body vertical displacement from the design position, up positive"),
            ("wheel_z", "m", "wheel centre vertical displacement from the design position"),
            ("tyre_force", "N", "vertical tyre force (0 = lifted off)"),
            ("strut_pressure", "Pa", "strut gas pressure"),
            ("strut_length", "m", "strut length"),
            ("suspension_deflection", "m", "L_a (sin a0 - sin a), compression positive"),
            ("tau_applied", "N.m", "saturated actuator torque applied over the last step"),
            ("road_z_used", "m", "road height under the wheel at the output time"),
        ):
            self.add_real(name, "output", unit, text, depends_on=[])
        self.model = None

    # ------------------------------------------------------------------ model
    def _params(self) -> QuarterCarParams:
        arm = self.read_parameter_table(ARM)
        if self.custom_mount:
            arm.update(xi_D=float(self.xi_D), eta_D=float(self.eta_D))
        strut = self.read_parameter_table(STRUT)
        if self.p_s != 0.0 or self.V_s != 0.0:
            strut.update(p_s=float(self.p_s), V_s=float(self.V_s))
        car = self.read_parameter_table(CAR)
        tau_max = math.inf if self.tau_max >= IDEAL_TAU else float(self.tau_max)
        tyre = TyreParams(**self.read_parameter_table(TYRE))
        return QuarterCarParams(arm=ArmParams(**arm), strut=StrutParams(**strut), tyre=tyre, tau_max=tau_max, **car)

    def _road(self):
        kind = str(self.road_kind).strip().lower()
        if kind not in ROAD_KINDS:
            raise ValueError(f"road_kind {self.road_kind!r} is unknown; use one of {', '.join(ROAD_KINDS)}")
        self._external = kind == "external"
        if kind in ("external", "flat"):
            return None
        if kind == "iso8608":
            return make_road("iso8608", road_class=str(self.road_class), speed=float(self.road_speed),
                             seed=int(self.road_seed))
        kw = dict(h=float(self.road_h), mode=str(self.road_mode), speed=float(self.road_speed))
        return make_road(kind, **kw)

    def build_model(self) -> None:
        params = self._params()
        road = self._road()
        self._road_t0 = float(self.road_t0)
        start = None if self.start_angle == params.arm.a0 else float(self.start_angle)
        if road is not None and self._road_t0 != 0.0:
            road = _Shifted(road, self._road_t0)
        self.model = QuarterCarModel(params, road=road,
                                     n_sub=int(self.n_sub), start_angle=start)
        self._publish()

    def _publish(self) -> None:
        m = self.model
        self.arm_angle = m.arm_angle
        self.arm_rate = m.arm_rate
        self.acc_body = m.acc_body
        self.body_z = m.body_z
        self.wheel_z = m.wheel_z
        self.tyre_force = m.tyre_force
        self.strut_pressure = m.strut_pressure
        self.strut_length = m.strut_length
        self.suspension_deflection = m.suspension_deflection
        self.tau_applied = m.tau_applied
        self.road_z_used = m.road_z_used

    def advance(self, t: float, h: float) -> None:
        tau = float(self.tau_cmd)
        if not math.isfinite(tau):
            raise ValueError(f"input tau_cmd is not finite ({tau!r} N.m)")
        if self._external:
            z, zd = float(self.road_z), float(self.road_zdot)
            if not (math.isfinite(z) and math.isfinite(zd)):
                raise ValueError(f"input road_z/road_zdot is not finite ({z!r} m, {zd!r} m/s)")
            self.model.step(t, h, tau, road_z=z, road_zdot=zd)
        else:
            self.model.step(t, h, tau)
        self._publish()

    def model_state(self):
        return self.model.get_state(), self.model.tau_applied, self.model.road_z_used, self.model._road_zdot_used

    def set_model_state(self, state) -> None:
        x, tau, zr, zrd = state
        self.model.tau_applied, self.model.road_z_used, self.model._road_zdot_used = tau, zr, zrd
        self.model.set_state(x)
        self._publish()


class _Shifted:
    """The road with its feature starting at ``t0`` instead of 0 (time shift, any road object)."""

    def __init__(self, road, t0: float) -> None:
        self.road, self.t0 = road, t0

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0):
        return self.road.z_zdot(t, delay + self.t0, side)
