"""The evaluation's baselines: parameter sets of the one ``build/ssp/vehicle.ssp`` (controller ``mode`` and
parameters, Vehicle realism parameters), and the master overrides that run a (scenario, baseline, actuator).

* ``passive``: nominal dampers, zero torque;
* ``passive_damped``: zero torque with every damper x :data:`PASSIVE_DAMPING` (best ``damping_scale`` on the
  tuning set, ``tools/tune_eval.py passive``);
* ``skyhook``: ideal body-velocity sensor above each wheel, strut-damping cancellation, c = :data:`SKYHOOK_C`
  (best on the tuning set, ``tools/tune_eval.py skyhook``);
* ``lq_fixed``: the vehicle SSP's ALQ with ``gamma = 0`` (fixed model; the SSP default since issue 10);
* ``alq``: the vehicle SSP's ALQ with adaptation, ``gamma = 1e3`` (eq. 4 reference; the default before issue 10);
* ``alq_anchored``: the ALQ with the anchored, saturation-aware reference (controller/README.md), parameters
  :data:`ANCHORED` (tuned on the tuning set, ``tools/tune_eval.py anchored``).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Any

from trailarm.constants import ARM_CORNERS
from trailarm.study.cases import ACTUATOR_REALISM, ACTUATORS
from trailarm.study.evaluation.scenarios import Scenario, scenario_parameters

#: best ``damping_scale`` of the passive vehicle on the tuning set (tools/tune_eval.py passive; docs/evaluation.md)
PASSIVE_DAMPING = 0.7
#: sky-hook rate [N s/m] with cancellation, best on the tuning set (tools/tune_eval.py skyhook)
SKYHOOK_C = 10.0e3
#: the anchored, saturation-aware ALQ (tools/tune_eval.py anchored, tuning set only)
ANCHORED: dict[str, Any] = {"reference_form": "anchored", "velocity_gain": 1.0, "velocity_cutoff": 0.1,
                            "anchor_cutoff": 0.1, "headroom": 0.9}

BASELINES: tuple[str, ...] = ("passive", "passive_damped", "skyhook", "lq_fixed", "alq", "alq_anchored")
#: the baselines that apply no torque (run once per scenario: the actuator does not matter)
ZERO_TORQUE = ("passive", "passive_damped")


@lru_cache(maxsize=1)
def base_channel_values() -> dict[str, dict[str, Any]]:
    """Corner -> the AlqController parameter values of ``vehicle.ssp`` (cached; callers copy before changing)."""
    from trailarm.study.inprocess import vehicle_channel_values

    return {c: vehicle_channel_values(c) for c in ARM_CORNERS}


@lru_cache(maxsize=1)
def skyhook_cancellation() -> dict[str, float]:
    """Skyhook parameters from the nominal plant: arm length, strut lever dl/da at a0, strut damping coefficients."""
    from trailarm.plant.vehicle import Vehicle

    v = Vehicle()
    arm = v.params.arm
    lever = v.design.geometry.strut(arm.a0)[1]
    sd = v.design.strut_front
    return {"arm_length": arm.L_a, "strut_lever": float(lever), "strut_c1": sd.c1, "strut_c2_bump": sd.c2_bump,
            "strut_c2_reb": sd.c2_reb}


def baseline_setup(baseline: str, overrides: Mapping[str, Any] | None = None
                   ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(controller parameter overrides, vehicle realism overrides) of a baseline (module docstring)."""
    ctrl: dict[str, Any]
    plant: dict[str, Any] = {}
    if baseline == "passive":
        ctrl = {"mode": "passive"}
    elif baseline == "passive_damped":
        ctrl = {"mode": "passive"}
        plant = {"damping_scale": PASSIVE_DAMPING}
    elif baseline == "skyhook":
        ctrl = {"mode": "skyhook", "skyhook_c": SKYHOOK_C, **skyhook_cancellation()}
    elif baseline == "lq_fixed":
        ctrl = {"gamma": 0.0}
    elif baseline == "alq":
        ctrl = {"gamma": 1.0e3}  # the paper's adaptive ALQ (the SSP default is the fixed model since issue 10)
    elif baseline == "alq_anchored":
        ctrl = dict(ANCHORED)
    else:
        raise ValueError(f"unknown baseline {baseline!r}; known: {', '.join(BASELINES)}")
    ctrl.update(overrides or {})
    return ctrl, plant


def actuator_applies(scenario: Scenario, actuator: str) -> bool:
    """Whether (scenario, actuator) is a run of its own: not when the actuator sets an actuator realism parameter
    that the scenario varies too (the actuator's value wins, :func:`baseline_parameters`, so the run would repeat
    the scenario's road with the plain actuator: the held-out lag/rate/delay scenarios under ``nominal_real``)."""
    return not (set(ACTUATOR_REALISM[actuator]) & set(scenario.realism))


def baseline_parameters(baseline: str, actuator: str) -> dict[str, Any]:
    """The overrides of a (baseline, actuator) alone: torque limits, the actuator's realism parameters
    (``study.cases.ACTUATOR_REALISM``), the baseline's plant and controller settings (a baseline's plant setting and
    an actuator's realism parameter win over a scenario's realism value of the same name)."""
    ctrl, plant = baseline_setup(baseline)
    tau = ACTUATORS[actuator]
    params: dict[str, Any] = {"vehicle.tau_max": tau}
    for k, v in ACTUATOR_REALISM[actuator].items():
        params[f"vehicle.{k}"] = v
    for k, v in plant.items():
        params[f"vehicle.{k}"] = v
    for c in ARM_CORNERS:
        params[f"ctrl_{c}.tau_max"] = tau
        for k, v in ctrl.items():
            params[f"ctrl_{c}.{k}"] = v
    return params


def ssp_parameters(scenario: Scenario, baseline: str, actuator: str) -> dict[str, Any]:
    """Master parameter overrides that run (scenario, baseline, actuator) through build/ssp/vehicle.ssp."""
    return {**scenario_parameters(scenario), **baseline_parameters(baseline, actuator)}
