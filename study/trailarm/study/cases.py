"""The paper's road cases (control-spec §5.1, §6), the actuator variants and the report's ride signals.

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
ACTUATORS: dict[str, float] = {"ideal": UNLIMITED, "limited_5kNm": 5000.0}
#: report signal -> (vehicle output, ISO 2631-1 weighting, multiplying factor k)
SIGNALS: dict[str, tuple[str, str, float]] = {
    "heave": ("acc_heave", "Wk", 1.0),
    "pitch": ("acc_pitch", "We", 0.40),
    "driver": ("acc_driver", "Wk", 1.0),
    "crew": ("acc_crew", "Wk", 1.0),
}


def run_parameters(case: Case, actuator: str, mode: str) -> dict[str, object]:
    """Master parameter overrides of one run (component.variable -> value)."""
    tau = ACTUATORS[actuator]
    params: dict[str, object] = {
        "vehicle.road_kind": case.road_kind,
        "vehicle.road_mode": "space",
        "vehicle.road_speed": case.speed,
        "vehicle.road_h": 0.04,
        "vehicle.tau_max": tau,
    }
    for c in CORNERS:
        params[f"ctrl_{c}.mode"] = mode
        params[f"ctrl_{c}.tau_max"] = tau
    return params
