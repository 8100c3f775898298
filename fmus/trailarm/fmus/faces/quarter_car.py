"""QuarterCar FMU: the nonlinear trailing-arm quarter car with hydropneumatic strut (plant-spec §2), FMI 2.0 CS.

A thin face over ``plant.quarter_car.QuarterCar``: parameters are the fields of ``plant.params`` (start values taken
from the dataclass defaults), the road is selected by parameters (the paper's bump / limited ramp / sinusoid,
ISO 8608, flat) or given as an external input (``road_kind = "external"``: ``road_z``/``road_zdot`` held over the
step). Fixed communication step 1 ms, RK4 with ``n_sub`` sub-steps inside.
"""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from ...constants import UNLIMITED
from ...plant.params import ArmParams, QuarterCarParams, StrutParams, TyreParams
from ...plant.quarter_car import QuarterCar as QuarterCarModel
from ...plant.realism import REALISM_DESCRIPTIONS, REALISM_UNITS, Realism
from ...plant.roads import V_REF, make_road
from ..envelope import Envelope, add_envelope_parameters
from ..exit_guard import install as install_exit_guard
from ..layer import TrailarmSlave, escape_log, fmi_limit
from .plant_vars import (
    ARM,
    QUARTER_CAR_REALISM,
    ROAD_KINDS,
    STRUT,
    TYRE,
    add_realism_parameters,
    add_road_parameters,
    make_road_from,
    read_realism,
)

CAR = {
    "M_q": ("kg", "body (hull) mass share carried by the corner"),
    "g": ("m/s2", "gravitational acceleration"),
}


class QuarterCar(TrailarmSlave):
    """Trailing-arm quarter car with hydropneumatic strut, tyre lift-off, end stops and a torque actuator."""

    description = "Nonlinear trailing-arm quarter car (hydropneumatic strut, tyre lift-off, end stops, torque actuator)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        install_exit_guard(kwargs.get("resources"), "QuarterCar")  # pythonfmu 0.7.0 exit-path fix (exit_guard.py)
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
                      f"actuator torque limit +-tau_max; {UNLIMITED:g} = ideal actuator (the paper's simulations)",
                      start=UNLIMITED)
        self.add_real("start_angle", "parameter", "rad",
                      "initial arm angle at rest; equal to a0 = static equilibrium", start=qc.arm.a0)
        self.add_integer("n_sub", "parameter", "RK4 sub-steps per 1 ms communication step", start=1)
        add_road_parameters(self, "bump", ROAD_KINDS, V_REF)
        add_envelope_parameters(self)
        add_realism_parameters(self, REALISM_UNITS, REALISM_DESCRIPTIONS, QUARTER_CAR_REALISM, UNLIMITED)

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
            ("arm_angle_meas", "rad", "MEASURED arm angle (encoder quantisation, plant.realism); the controller "
             "reads this"),
            ("acc_body_meas", "m/s2", "MEASURED body acceleration (bias, noise, grade term); the controller reads "
             "this"),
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
        tau_max = fmi_limit(self.tau_max)
        tyre = TyreParams(**self.read_parameter_table(TYRE))
        return QuarterCarParams(arm=ArmParams(**arm), strut=StrutParams(**strut), tyre=tyre, tau_max=tau_max, **car)

    def build_model(self) -> None:
        params = self._params()
        road = make_road_from(self, make_road, ROAD_KINDS)
        self._external = str(self.road_kind).strip().lower() == "external"
        start = None if self.start_angle == params.arm.a0 else float(self.start_angle)
        realism = read_realism(self, Realism, QUARTER_CAR_REALISM, fmi_limit)
        self.model = QuarterCarModel(params, road=road,
                                     n_sub=int(self.n_sub), start_angle=start, realism=realism)
        self._envelope = Envelope(lambda text: self.log(escape_log(text), Fmi2Status.warning),
                                  float(self.env_acc_max), float(self.env_disp_max), float(self.env_stop_time),
                                  ("acc_body",), ("body_z",), ("arm_angle",), params.arm.a_stop_lo,
                                  params.arm.a_stop_hi)
        self._publish()

    def _publish(self) -> None:
        m = self.model
        d = self.__dict__
        d["arm_angle"] = m.arm_angle
        d["arm_rate"] = m.arm_rate
        d["acc_body"] = m.acc_body
        d["body_z"] = m.body_z
        d["wheel_z"] = m.wheel_z
        d["tyre_force"] = m.tyre_force
        d["strut_pressure"] = m.strut_pressure
        d["strut_length"] = m.strut_length
        d["suspension_deflection"] = m.suspension_deflection
        d["tau_applied"] = m.tau_applied
        d["road_z_used"] = m.road_z_used
        d["arm_angle_meas"] = m.arm_angle_meas
        d["acc_body_meas"] = m.acc_body_meas

    def advance(self, t: float, h: float) -> None:
        d = self.__dict__
        tau = float(d["tau_cmd"])
        if not math.isfinite(tau):
            raise ValueError(f"input tau_cmd is not finite ({tau!r} N.m)")
        if self._external:
            z, zd = float(d["road_z"]), float(d["road_zdot"])
            if not (math.isfinite(z) and math.isfinite(zd)):
                raise ValueError(f"input road_z/road_zdot is not finite ({z!r} m, {zd!r} m/s)")
            self.model.step(t, h, tau, road_z=z, road_zdot=zd)
        else:
            self.model.step(t, h, tau)
        self._publish()
        self._envelope.check(t + h, self.__dict__)

    def model_state(self):
        m = self.model
        return m.get_state(), m.tau_applied, m.road_z_used, m.road_zdot_used, m.realism_state()

    def set_model_state(self, state) -> None:
        x, tau, zr, zrd, realism = state
        self.model.tau_applied, self.model.road_z_used, self.model.road_zdot_used = tau, zr, zrd
        self.model.set_state(x)
        self.model.set_realism_state(realism)
        self._publish()
