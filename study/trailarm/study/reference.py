"""Reference solutions of co-simulated systems (``trailarm reference``, issue 20, docs/master-algorithms.md).

How a reference is made (the sidecar's ``reference.method`` says which):

* ``exact`` -- the master test systems (``twomass_fd``, ``twomass_dd``, ``algebraic_loop`` of
  :mod:`trailarm.study.testsystems`, without ``--param``): their closed-form solution on the communication grid;
* ``in-process`` -- the project's quarter car (``quarter_car.ssp``, ``--param plant.X=...`` / ``controller.X=...``
  allowed) and vehicle (``vehicle.ssp``, its default case): the plain-Python plant and controller stepped in one
  process (:mod:`trailarm.study.inprocess`), i.e. the coupled solution without any exchange delay -- the controller
  samples the plant at t_n and its torque acts over [t_n, t_n+1), which is the system's own (sampled-data)
  definition; the tests show our Gauss-Seidel master equal to it bit for bit;
* ``iterative`` -- any other SSP whose FMUs can roll back: a converged ``--algorithm iterative`` run (Aitken,
  rtol 1e-10, atol 1e-12) at the communication step divided by ``--refine`` (default 10), recorded on the
  system's own grid. FMUs with a fixed internal sample rate (the ALQ controller: 1 kHz) cannot be refined; there the
  ``in-process`` method is the reference.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from trailarm.study.errors import RunFailedError, UsageError
from trailarm.study.testsystems import NAMES as TEST_SYSTEMS
from trailarm.study.testsystems import exact

METHODS = ("auto", "exact", "in-process", "iterative")


def _project_kind(system: Any) -> str | None:
    models = {c.model.model_name for c in system.components.values()}
    names = set(system.components)
    if names == {"plant", "controller"} and any(m.startswith("QuarterCar") for m in models):
        return "quarter_car"
    if "vehicle" in names and any(m == "Vehicle" for m in models) and len(names) == 5:
        return "vehicle"
    return None


def _test_kind(system: Any) -> str | None:
    models = {c.model.model_name for c in system.components.values()}
    if system.name in TEST_SYSTEMS and models <= {"TsMass", "TsLoopGain"}:
        return system.name
    return None


def make_reference(path: str | Path, stop_time: float | None = None, params: dict[str, object] | None = None,
                   method: str = "auto", step: float | None = None, refine: int = 10,
                   record: list[str] | None = None) -> tuple[Any, dict[str, Any]]:
    """Compute the reference of the SSP at ``path``; returns (:class:`~cosim.recorder.Results`, how it was made)."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.recorder import Recorder, Results
    from trailarm.cosim.ssp import SspError, load_system

    if method not in METHODS:
        raise UsageError(f"--method {method!r} is not one of {', '.join(METHODS)}")
    if not (isinstance(refine, int) and refine >= 1):
        raise UsageError(f"--refine {refine!r}: must be an integer >= 1")
    overrides: dict[str, object] = dict(params or {})
    system = load_system(path)
    try:
        h = float(step if step is not None else (system.step_size or 1e-3))
        stop = float(stop_time if stop_time is not None else (system.stop_time or math.nan))
        if not (math.isfinite(stop) and stop > system.start_time):
            raise UsageError(f"--stop-time {stop_time!r}: give a finite stop time in seconds after the start "
                             f"time (the SSD has none)")
        test, project = _test_kind(system), _project_kind(system)
        if method == "auto":
            method = ("exact" if test and not overrides else "in-process" if project and
                      (project == "quarter_car" or not overrides) else "iterative")
        n_steps = int(round((stop - system.start_time) / h))
        t = system.start_time + np.arange(n_steps + 1) * h
        how: dict[str, Any] = {"method": method, "source": str(path), "step_size": h, "stop_time": float(t[-1])}
        if method == "exact":
            if not test:
                raise UsageError(f"{path}: --method exact needs one of the master test systems "
                                 f"({', '.join(TEST_SYSTEMS)}); this is {system.name!r}")
            if overrides:
                raise UsageError("--method exact uses the test system's own parameters; drop --param or use "
                                 "--method iterative")
            data = exact(test, t)
            how["description"] = f"closed-form solution of test system {test} (trailarm.study.testsystems)"
        elif method == "in-process":
            if abs(h - 1e-3) > 1e-12:
                raise UsageError(f"--step {h!r}: the in-process reference runs the controller at its 1 kHz (h = "
                                 f"0.001 s); drop --step (compare matches a coarser result on the 1 ms grid)")
            data = _in_process(project, system, overrides, stop, h, path)
            how["description"] = (f"{project} stepped in-process without FMI (trailarm.study.inprocess): the "
                                  f"coupled solution without exchange delay")
        else:
            fine = h / refine
            rec = Recorder(record or None, decimation=refine)
            opts = {"relaxation": "aitken", "rtol": 1e-10, "atol": 1e-12, "max_iterations": 100}
            try:
                with Master(system, algorithm="iterative", step_size=fine, params=overrides, observers=[rec],
                            algorithm_options=opts) as master:
                    res = master.run(stop)
            except SspError as exc:
                raise UsageError(f"cannot make an iterative reference: {exc}") from None
            if res.status != "completed":
                hint = (f" (the run used h/{refine} = {fine!r} s: an FMU with a fixed sample rate cannot be refined; "
                        f"--refine 1 iterates at the system's own step)") if refine > 1 else ""
                raise RunFailedError(f"the iterative reference run stopped: {res.error}{hint}")
            how.update(description=f"converged iterative run (Aitken, rtol 1e-10, atol 1e-12) at h/{refine} = "
                                   f"{fine!r} s, recorded every {refine} steps", fine_step=fine,
                       algorithm_stats=res.meta.get("algorithm_stats"))
            res.meta["reference"] = how
            return res, how
        if record:
            missing = [n for n in record if n not in data]
            if missing:
                raise UsageError(f"--record {', '.join(missing)}: the {method} reference has only "
                                 f"{', '.join(data)}")
            data = {n: data[n] for n in record}
        units: dict[str, str | None] = {n: None for n in data}
        meta = {"system": system.name, "source": str(path), "step_size": h, "start_time": system.start_time,
                "stop_time": float(t[-1]), "parameters": overrides, "reference": how}
        return Results(t, {n: np.asarray(v, dtype=float) for n, v in data.items()}, units, meta,
                       types={n: "Real" for n in data}), how
    finally:
        system.close()


def _in_process(project: str | None, system: Any, params: dict[str, object], stop: float, h: float,
                path: str | Path) -> dict[str, np.ndarray]:
    from trailarm.study.inprocess import run_quarter_car, run_vehicle

    if project == "quarter_car":
        overrides: dict[str, Any] = {}
        for key, text in params.items():
            cname, var_name = key.split(".", 1)
            var = system.components[cname].model.variables.get(var_name) if cname in system.components else None
            if var is None:
                raise UsageError(f"--param {key}: no variable {var_name!r} in component {cname!r}")
            text = str(text)
            overrides[key] = float(text) if var.type == "Real" else int(text) if var.type == "Integer" else text
        out = run_quarter_car(stop, h, overrides=overrides)
        return {f"plant.{n}" if n in ("arm_angle", "acc_body", "tau_applied") else f"controller.{n}": v
                for n, v in out.items() if n != "time"}
    if project == "vehicle":
        from trailarm.plant.roads import BumpRoad

        if params:
            raise UsageError("the in-process vehicle reference runs vehicle.ssp's default case only; drop --param")
        out = run_vehicle(BumpRoad(h=0.04), stop_time=stop, h=h, speed=25 / 3.6)
        return {f"vehicle.{n}": v for n, v in out.items() if n != "time"}
    raise UsageError(f"{path}: --method in-process knows the project's quarter_car and vehicle systems only; use "
                     f"--method iterative")


__all__ = ["METHODS", "make_reference"]
