"""The trailarm application on top of the generic master (:mod:`trailarm.cosim`).

* :mod:`trailarm.study.cases` -- the paper's road cases, actuators and ride signals;
* :mod:`trailarm.study.ride` -- ISO 2631-1 frequency weightings and ride metrics;
* :mod:`trailarm.study.project` -- the project build: FMUs, SSP packages with computed controller parameters;
* :mod:`trailarm.study.inprocess` -- the same closed loops without FMI (the one in-process stepper; reference for
  the bitwise tests, used by the evaluation, the bench and the tuning tools);
* :mod:`trailarm.study.evaluation` -- the held-out evaluation: scenario sets, baselines, runs, summaries, studies;
* :mod:`trailarm.study.report`, :mod:`trailarm.study.plots` -- the ride report and its figures;
* :mod:`trailarm.study.sweep_spec`, :mod:`trailarm.study.sweep` -- parameter studies on Dask;
* :mod:`trailarm.study.errors` -- the application's errors (all :class:`trailarm.errors.TrailarmError`);
* :mod:`trailarm.study.cli` -- the ``trailarm`` command.

Depends on the master, the plant, the controller and the FMU build; nothing depends on it.

The public API is importable from here (``from trailarm.study import run_vehicle, ride_metrics, load_set``); each
name is imported on first use, so ``import trailarm.study`` (and the CLI) stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> the module that defines it
_EXPORTS = {
    **dict.fromkeys(("ACTUATORS", "CASES", "SIGNALS", "Case", "run_parameters"), "trailarm.study.cases"),
    **dict.fromkeys(("ride_metrics", "reduction_pct", "weight", "weighted_rms"), "trailarm.study.ride"),
    **dict.fromkeys(("QuarterCarLoop", "VehicleLoop", "alq_params", "quarter_car_loop", "quarter_car_values",
                     "road_from_values", "run_quarter_car", "run_vehicle", "vehicle_channel_values", "vehicle_loop"),
                    "trailarm.study.inprocess"),
    **dict.fromkeys(("BASELINES", "HELDOUT_SET", "TUNING_SET", "Scenario", "ScenarioSet", "evaluate", "load_set",
                     "simulate", "ssp_parameters"), "trailarm.study.evaluation"),
    **dict.fromkeys(("build_all", "computed_parameters"), "trailarm.study.project"),
    **dict.fromkeys(("Spec", "SpecError", "load_spec"), "trailarm.study.sweep_spec"),
    **dict.fromkeys(("Engine", "run_sweep"), "trailarm.study.sweep"),
    **dict.fromkeys(("MissingInputError", "RunFailedError", "StudyError", "UsageError"), "trailarm.study.errors"),
    "ride_report": "trailarm.study.report",
    "main": "trailarm.study.cli",
}
_RENAMED = {"ride_report": "report"}

if TYPE_CHECKING:
    from trailarm.study.cases import ACTUATORS, CASES, SIGNALS, Case, run_parameters
    from trailarm.study.cli import main
    from trailarm.study.errors import MissingInputError, RunFailedError, StudyError, UsageError
    from trailarm.study.evaluation import (
        BASELINES,
        HELDOUT_SET,
        TUNING_SET,
        Scenario,
        ScenarioSet,
        evaluate,
        load_set,
        simulate,
        ssp_parameters,
    )
    from trailarm.study.inprocess import (
        QuarterCarLoop,
        VehicleLoop,
        alq_params,
        quarter_car_loop,
        quarter_car_values,
        road_from_values,
        run_quarter_car,
        run_vehicle,
        vehicle_channel_values,
        vehicle_loop,
    )
    from trailarm.study.project import build_all, computed_parameters
    from trailarm.study.report import report as ride_report
    from trailarm.study.ride import reduction_pct, ride_metrics, weight, weighted_rms
    from trailarm.study.sweep import Engine, run_sweep
    from trailarm.study.sweep_spec import Spec, SpecError, load_spec

__all__ = [
    "ACTUATORS", "BASELINES", "CASES", "Case", "Engine", "HELDOUT_SET", "MissingInputError", "QuarterCarLoop",
    "RunFailedError", "SIGNALS", "Scenario", "ScenarioSet", "Spec", "SpecError", "StudyError", "TUNING_SET",
    "UsageError", "VehicleLoop", "alq_params", "build_all", "computed_parameters", "evaluate", "load_set",
    "load_spec", "main", "quarter_car_loop", "quarter_car_values", "reduction_pct", "ride_metrics", "ride_report",
    "road_from_values", "run_parameters", "run_quarter_car", "run_sweep", "run_vehicle", "simulate", "ssp_parameters",
    "vehicle_channel_values", "vehicle_loop", "weight", "weighted_rms",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'trailarm.study' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), _RENAMED.get(name, name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
