"""Which build of a project system a study runs (issue 19).

``build/ssp/vehicle_all_native.ssp`` and ``build/ssp/quarter_car_all_native.ssp`` are ``vehicle.ssp`` /
``quarter_car.ssp`` with every FMU swapped for its native C build (study/project.py DERIVED_SYSTEMS): the same
system, the same results (bit for bit on the deterministic cases, within 1e-12 of each signal's peak with an ISO 8608
road, sensor noise or a varied plant: docs/plants.md, "Native plants"), several times faster and with no Python in
any FMU. `trailarm report` and the held-out evaluation therefore run the all-native twin of a pythonfmu system when
it has been built (:func:`preferred`); the sweep specs of ``studies/`` name the all-native systems. With
``TRAILARM_PYTHON_FMUS=1`` all of them run the pythonfmu systems instead (:func:`preferred`, :func:`python_twin`).
"""

from __future__ import annotations

import os
from pathlib import Path

#: pythonfmu system file name -> its all-native twin
ALL_NATIVE = {"vehicle.ssp": "vehicle_all_native.ssp", "quarter_car.ssp": "quarter_car_all_native.ssp"}
ENV_PYTHON_FMUS = "TRAILARM_PYTHON_FMUS"


def preferred(path: Path | str) -> Path:
    """``path``, or its all-native twin next to it when that is built and ``TRAILARM_PYTHON_FMUS`` is not ``1``."""
    path = Path(path)
    twin = ALL_NATIVE.get(path.name)
    if twin is None or os.environ.get(ENV_PYTHON_FMUS) == "1":
        return path
    native = path.with_name(twin)
    return native if native.is_file() else path


def python_twin(path: Path | str) -> Path:
    """A sweep spec's ``system``: its pythonfmu twin when ``TRAILARM_PYTHON_FMUS=1`` and it is an all-native system."""
    path = Path(path)
    if os.environ.get(ENV_PYTHON_FMUS) != "1":
        return path
    for python, native in ALL_NATIVE.items():
        if path.name == native:
            return path.with_name(python)
    return path


__all__ = ["ALL_NATIVE", "ENV_PYTHON_FMUS", "preferred", "python_twin"]
