"""The paper's road cases (control-spec §5.1, §6), the actuator variants and the report's ride signals.

Actuators (:data:`ACTUATORS`: name -> torque limit ``tau_max`` [N m]; :data:`ACTUATOR_REALISM`: name -> the Vehicle
actuator realism parameters of ``plant/realism.py`` it sets besides the limit):

* ``ideal``: no limit, no dynamics (the paper's simulations);
* ``limited_5kNm``: ``tau_max = 5 kN.m``, no dynamics;
* ``nominal_real``: the nominal real actuator of issue 18: 5 kN.m, first-order lag 15 ms, torque-rate limit
  200 kN.m/s, transport delay 1 ms (one 1 ms step) -- a hydraulic or electromechanical actuator of this size.

Shared by the report (:mod:`trailarm.study.report`) and its plots (:mod:`trailarm.study.plots`).
"""

from __future__ import annotations

from dataclasses import dataclass

from trailarm.constants import ARM_CORNERS, UNLIMITED, V_PAPER_HIGH, V_PAPER_LOW

V25, V70 = V_PAPER_LOW, V_PAPER_HIGH
CORNERS = ARM_CORNERS


@dataclass(frozen=True)
class Case:
    """One paper road case."""

    name: str
    road_kind: str
    speed: float  # m/s
    stop_time: float  # s: event + decay; the RMS window is the whole run (same T for passive and active)
    title: str
    paper_rms: tuple[float, float]  # [JL] reduction range of the weighted RMS (heave, pitch, driver), percent
    paper_peak: tuple[float, float] | None = None  # [JL] reduction range of the peaks, percent
    figure: str = ""


CASES: dict[str, Case] = {
    "bump_25": Case("bump_25", "bump", V25, 8.0, "bump (eq. 11), h = 0.04 m, 25 km/h", (46.71, 59.05),
                    (40.35, 49.81), "Figs. 11-14"),
    "ramp_25": Case("ramp_25", "ramp", V25, 9.0, "limited ramp (eq. 12), h = 0.04 m, 25 km/h", (39.41, 65.09),
                    None, "Figs. 15-19"),
    "sine_25": Case("sine_25", "sine", V25, 12.0, "sinusoid (eq. 13), h = 0.04 m, 25 km/h", (28.36, 54.87), None,
                    "Figs. 20-23"),
    "sine_70": Case("sine_70", "sine", V70, 12.0, "sinusoid (eq. 13), h = 0.04 m, 70 km/h", (48.57, 73.97), None,
                    "Figs. 24-26"),
}
ACTUATORS: dict[str, float] = {"ideal": UNLIMITED, "limited_5kNm": 5000.0, "nominal_real": 5000.0}
#: actuator -> the plant's actuator realism parameters (plant.realism.Realism names, SI) it sets; {} = none
ACTUATOR_REALISM: dict[str, dict[str, float]] = {
    "ideal": {},
    "limited_5kNm": {},
    "nominal_real": {"actuator_lag": 0.015, "actuator_rate_max": 200.0e3, "actuator_delay": 0.001},
}
#: the actuators of the report before issue 18 (the paper's two: ideal and 5 kN.m)
PAPER_ACTUATORS: tuple[str, ...] = ("ideal", "limited_5kNm")
#: report signal -> (vehicle output, ISO 2631-1 weighting, multiplying factor k)
SIGNALS: dict[str, tuple[str, str, float]] = {
    "heave": ("acc_heave", "Wk", 1.0),
    "pitch": ("acc_pitch", "We", 0.40),
    "driver": ("acc_driver", "Wk", 1.0),
    "crew": ("acc_crew", "Wk", 1.0),
}


def run_parameters(case: Case, actuator: str, mode: str) -> dict[str, object]:
    """Master parameter overrides of one run (component.variable -> value); the actuator's realism parameters
    (:data:`ACTUATOR_REALISM`) go to the vehicle."""
    tau = ACTUATORS[actuator]
    params: dict[str, object] = {
        "vehicle.road_kind": case.road_kind,
        "vehicle.road_mode": "space",
        "vehicle.road_speed": case.speed,
        "vehicle.road_h": 0.04,
        "vehicle.tau_max": tau,
    }
    for k, v in ACTUATOR_REALISM[actuator].items():
        params[f"vehicle.{k}"] = v
    for c in CORNERS:
        params[f"ctrl_{c}.mode"] = mode
        params[f"ctrl_{c}.tau_max"] = tau
    return params
