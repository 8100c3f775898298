"""Scenario sets of the evaluation (docs/evaluation.md): ``studies/sets/tuning.toml`` (the only scenarios any
tuning may use) and ``studies/sets/heldout.toml`` (evidence only), read and validated here."""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trailarm.study.cases import ACTUATORS
from trailarm.study.errors import StudyError
from trailarm.study.paths import REPO

SETS_DIR = REPO / "studies" / "sets"
TUNING_SET = SETS_DIR / "tuning.toml"
HELDOUT_SET = SETS_DIR / "heldout.toml"
ROAD_KINDS = ("bump", "ramp", "sine", "iso8608", "flat")
COUPLINGS = ("gauss-seidel", "jacobi")


class ScenarioSetError(StudyError, ValueError):
    """A scenario-set file that is missing or invalid: the message names the file, the scenario and the fix."""


@dataclass(frozen=True)
class Scenario:
    name: str
    group: str
    road: dict[str, Any]
    stop_time: float
    realism: dict[str, Any] = field(default_factory=dict)
    coupling: str = "gauss-seidel"

    @property
    def speed(self) -> float:
        return float(self.road["speed_kmh"]) / 3.6

    def key(self) -> tuple[Any, ...]:
        """Canonical configuration (road, plant realism, coupling): two scenarios with equal keys are the same run."""
        road = tuple(sorted((k, float(v) if isinstance(v, (int, float)) else v) for k, v in self.road.items()))
        realism = tuple(sorted((k, float(v)) for k, v in self.realism.items()))
        return (road, realism, self.coupling)


@dataclass(frozen=True)
class ScenarioSet:
    name: str
    path: Path
    scenarios: tuple[Scenario, ...]
    actuators: tuple[str, ...]
    representative: tuple[str, ...] = ()

    def get(self, name: str) -> Scenario:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise KeyError(f"scenario {name!r} is not in the {self.name} set ({self.path})")

    def subset(self, names: Iterable[str]) -> list[Scenario]:
        return [self.get(n) for n in names]


def load_set(path: Path | str) -> ScenarioSet:
    """Read and validate a scenario-set TOML file (docs/evaluation.md); errors name the scenario and the fix."""
    from trailarm.plant.realism import Realism

    path = Path(path)
    if not path.is_file():
        raise ScenarioSetError(f"scenario set {path} does not exist")
    with path.open("rb") as f:
        data = tomllib.load(f)
    name = data.get("name") or path.stem
    actuators = tuple(data.get("actuators", list(ACTUATORS)))
    for a in actuators:
        if a not in ACTUATORS:
            raise ScenarioSetError(f"{path}: unknown actuator {a!r}; use one of {', '.join(ACTUATORS)}")
    scenarios = []
    seen = set()
    realism_fields = set(Realism().as_dict())
    for i, raw in enumerate(data.get("scenario", [])):
        sname = raw.get("name")
        if not sname:
            raise ScenarioSetError(f"{path}: scenario #{i + 1} has no name")
        if sname in seen:
            raise ScenarioSetError(f"{path}: scenario name {sname!r} appears twice")
        seen.add(sname)
        road = dict(raw.get("road", {}))
        if road.get("kind") not in ROAD_KINDS:
            raise ScenarioSetError(f"{path}: scenario {sname!r}: road.kind must be one of {ROAD_KINDS} "
                                   f"(got {road.get('kind')!r})")
        if not float(road.get("speed_kmh", 0.0)) > 0.0:
            raise ScenarioSetError(f"{path}: scenario {sname!r}: road.speed_kmh must be > 0")
        realism = dict(raw.get("realism", {}))
        unknown = sorted(set(realism) - realism_fields)
        if unknown:
            raise ScenarioSetError(f"{path}: scenario {sname!r}: unknown realism parameter(s) {unknown}; "
                                   f"valid: {sorted(realism_fields)}")
        Realism(**realism)  # validates the values
        coupling = raw.get("coupling", "gauss-seidel")
        if coupling not in COUPLINGS:
            raise ScenarioSetError(f"{path}: scenario {sname!r}: coupling must be one of {COUPLINGS} "
                                   f"(got {coupling!r})")
        stop = float(raw.get("stop_time", 6.0))
        if not stop > 0.0:
            raise ScenarioSetError(f"{path}: scenario {sname!r}: stop_time must be > 0 s")
        scenarios.append(Scenario(sname, str(raw.get("group", road["kind"])), road, stop, realism, coupling))
    rep = tuple(data.get("representative", ()))
    for r in rep:
        if r not in seen:
            raise ScenarioSetError(f"{path}: representative scenario {r!r} is not defined in the set")
    return ScenarioSet(name, path, tuple(scenarios), actuators, rep)


def scenario_parameters(scenario: Scenario) -> dict[str, Any]:
    """The vehicle overrides of a scenario alone: its road and its realism parameters."""
    r = scenario.road
    params: dict[str, Any] = {"vehicle.road_kind": r["kind"], "vehicle.road_speed": scenario.speed}
    if r["kind"] == "iso8608":
        params.update({"vehicle.road_class": r["road_class"], "vehicle.road_seed": int(r.get("seed", 0)),
                       "vehicle.road_lateral": r.get("lateral", "identical")})
    elif r["kind"] != "flat":
        params.update({"vehicle.road_h": float(r["h"]), "vehicle.road_mode": r.get("mode", "space")})
    for k, v in scenario.realism.items():
        params[f"vehicle.{k}"] = v
    return params


def make_road(scenario: Scenario) -> Any:
    """The plant.roads object of a scenario: the road the Vehicle FMU builds from :func:`scenario_parameters`
    (bump/ramp/sine: the spatial profiles unless the scenario says ``mode``); None for a flat road."""
    from trailarm.study.inprocess import road_from_values

    values = {k.split(".", 1)[1]: v for k, v in scenario_parameters(scenario).items() if k.startswith("vehicle.road_")}
    return road_from_values(values, vehicle=True)
