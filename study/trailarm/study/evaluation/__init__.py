"""Held-out evaluation (issue 10): scenario sets, baselines, in-process runs, summaries, plots and studies.

Protocol (docs/evaluation.md): two scenario sets defined in the repository, ``studies/sets/tuning.toml`` (the only
scenarios any tuning may use) and ``studies/sets/heldout.toml`` (evidence only; its ``representative`` subset is
what ``trailarm report`` runs within its 10-minute budget, the full set is a sweep study). Every scenario runs with
every baseline (:mod:`.baselines`), on the same plant (the scenario's road and ``realism`` plant parameters,
``plant/realism.py``) and with the same actuator limit (5 kN.m and ideal).

Each baseline is a parameter set of the same ``build/ssp/vehicle.ssp``: :func:`ssp_parameters` gives the master
overrides, and tests/test_evaluation.py checks that the SSP run of every baseline equals the in-process loop
(:func:`simulate`, the one stepper of :mod:`trailarm.study.inprocess`) bit for bit. :func:`evaluate`
(``trailarm report``) runs the same jobs as SSP runs through the sweep engine (:func:`run_jobs_engine`;
tests/test_evaluation_engine.py: same metrics, bit for bit); the tuning tools keep the in-process loop
(:func:`run_jobs`).

Modules: :mod:`.scenarios` (the sets), :mod:`.baselines`, :mod:`.run` (runs and metrics), :mod:`.summary`
(distributions, table, plots), :mod:`.studies` (the evaluation and the issue-10 studies).
"""

from trailarm.study.evaluation.baselines import (
    ANCHORED,
    BASELINES,
    PASSIVE_DAMPING,
    SKYHOOK_C,
    ZERO_TORQUE,
    actuator_applies,
    base_channel_values,
    baseline_parameters,
    baseline_setup,
    skyhook_cancellation,
    ssp_parameters,
)
from trailarm.study.evaluation.run import (
    RECORD,
    RIDE_KEYS,
    SUPERVISOR_TRIPS,
    VEHICLE_SSP,
    Job,
    engine_request,
    engine_result,
    jobs_for,
    quarter_car_case,
    run_jobs,
    run_jobs_engine,
    run_metrics,
    run_one,
    simulate,
)
from trailarm.study.evaluation.scenarios import (
    COUPLINGS,
    HELDOUT_SET,
    ROAD_KINDS,
    SETS_DIR,
    TUNING_SET,
    Scenario,
    ScenarioSet,
    ScenarioSetError,
    load_set,
    make_road,
    scenario_parameters,
)
from trailarm.study.evaluation.studies import (
    PROBE,
    adaptation_study,
    coupling_study,
    coupling_study_quarter_car,
    evaluate,
    offset_study,
    report_hook,
    stability_probe,
)
from trailarm.study.evaluation.summary import (
    NOT_APPLICABLE,
    assemble_heldout,
    format_scenarios,
    format_summary,
    plot_heldout,
    summarise,
)

__all__ = [
    "ANCHORED", "BASELINES", "COUPLINGS", "HELDOUT_SET", "NOT_APPLICABLE", "PASSIVE_DAMPING", "PROBE", "RECORD",
    "RIDE_KEYS", "ROAD_KINDS", "SETS_DIR", "SKYHOOK_C", "SUPERVISOR_TRIPS", "TUNING_SET", "VEHICLE_SSP",
    "ZERO_TORQUE", "Job", "Scenario", "ScenarioSet", "ScenarioSetError", "actuator_applies", "adaptation_study",
    "assemble_heldout", "base_channel_values", "baseline_parameters", "baseline_setup", "coupling_study",
    "coupling_study_quarter_car", "engine_request", "engine_result", "evaluate", "format_scenarios", "format_summary",
    "jobs_for", "load_set", "make_road", "offset_study", "plot_heldout", "quarter_car_case", "report_hook",
    "run_jobs", "run_jobs_engine", "run_metrics", "run_one", "scenario_parameters", "simulate",
    "skyhook_cancellation", "ssp_parameters", "stability_probe", "summarise",
]
