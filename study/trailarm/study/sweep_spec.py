"""Study specifications for ``trailarm sweep``: a TOML file, validated, expanded into runs (docs/sweeps.md).

A spec names an SSP system, a stop time, fixed parameter overrides, a grid (Cartesian product), seeded random draws,
the ISO 2631 metrics to compute, an optional pairing (reductions between modes of otherwise identical runs), what
to record and a per-run timeout::

    system = "../build/ssp/vehicle.ssp"     # relative to the spec file
    stop_time = 8.0
    timeout = 120.0                          # s of wall time per run (optional)
    record = false                           # or true (every output) or ["vehicle.acc_driver", ...]
    pair = "ctrl_*.mode"                     # optional: a grid key; its first value is the baseline

    [params]                                 # fixed overrides
    "vehicle.road_kind" = "bump"
    [grid]                                   # lists; every combination is run
    "vehicle.road_speed" = [2.78, 5.56]
    "ctrl_*.mode" = ["passive", "alq"]       # a component glob: the same value for every matching component
    [random]                                 # samples x grid runs, draws from numpy's default_rng(seed)
    samples = 100
    seed = 1
    "vehicle.road_seed" = { integers = [0, 1000000] }
    "vehicle.road_class" = { choice = ["C", "D", "E"] }
    "vehicle.road_speed" = { uniform = [5.0, 20.0] }     # or { normal = [mean, std] }
    [metrics]                                # default: the report's ride set (heave, pitch, driver, crew)
    driver = { output = "vehicle.acc_driver", weighting = "Wk", k = 1.0 }

Every key and value is checked, and against the system too (components, variables, settable, value types); the
error names the key and the fix. Nothing here runs a simulation.
"""

from __future__ import annotations

import fnmatch
import itertools
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trailarm.study.errors import StudyError

TOP_KEYS = ("system", "stop_time", "params", "grid", "random", "metrics", "pair", "record", "timeout", "description",
            "case")
CASE_KEYS = ("name", "axis", "params", "stop_time", "algorithm")
ALGORITHMS = ("gauss-seidel", "jacobi")
DISTRIBUTIONS = ("uniform", "normal", "choice", "integers")


#: default bound on the runs of one study (``trailarm sweep --max-runs``): a spec above it is refused before anything
#: is materialised (issue 21: a 300**4 grid grew to 3.8 GB before a MemoryError)
MAX_RUNS = 100_000
#: the shortest record the ride metrics take: MTVV's 1 s running RMS needs round(fs) samples (study/ride.py)
METRIC_MIN_DURATION_S = 1.0
#: draws are generated this many samples at a time (the same values as one vector: numpy's streams are sequential)
DRAW_CHUNK = 4096


class SpecError(StudyError, ValueError):
    """A study specification that cannot be run; the message names the file, the key and the fix."""


@dataclass(frozen=True)
class Metric:
    """ISO 2631-1 metrics of one output: ``ride_metrics(output, fs, weighting, k)`` -> columns ``name.<metric>``."""

    name: str
    output: str
    weighting: str
    k: float = 1.0


@dataclass
class Spec:
    """A parsed (not yet system-checked) study specification."""

    path: Path | None
    system: Path
    stop_time: float
    params: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    random: dict[str, tuple[str, Any]] = field(default_factory=dict)
    samples: int = 0
    seed: int | None = None
    metrics: list[Metric] | None = None  # None: the report's ride set
    pair: str | None = None
    record: bool | list[str] = False
    timeout: float | None = None
    description: str = ""
    cases: dict[str, list[Case]] = field(default_factory=dict)  # axis -> its named cases, in file order
    raw: dict[str, Any] = field(default_factory=dict)

    def metric_list(self) -> list[Metric]:
        """The metrics evaluated per run: the spec's, or the report's ride set (:func:`default_metrics`)."""
        return self.metrics if self.metrics is not None else default_metrics()


@dataclass(frozen=True)
class Case:
    """A named case of a ``[[case]]`` axis: parameter overrides, and optionally its own stop time and coupling."""

    name: str
    axis: str
    params: dict[str, Any]
    stop_time: float | None = None
    algorithm: str | None = None


@dataclass
class Run:
    """One run of a study: its overrides, the varied values (as columns), its place in the study."""

    index: int
    params: dict[str, Any]  # every override, globs expanded (fixed + varied)
    varied: dict[str, Any]  # varied parameters, expanded: column ``component.variable`` -> value
    group: tuple | None = None  # pairing: the values of every varied key except the pair key
    pair_value: Any = None  # pairing: this run's value of the pair key
    pair_columns: tuple[str, ...] = ()  # pairing: the pair key's expanded names
    stop_time: float | None = None  # a case's own stop time (None: the spec's)
    algorithm: str | None = None  # a case's coupling algorithm (None: the SSD's)


def _where(spec_path: Path | None, key: str) -> str:
    return f"{spec_path or 'spec'}: {key}"


def _number(value: Any, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise SpecError(f"{where} must be a finite number (got {value!r})")
    if positive and not float(value) > 0:
        raise SpecError(f"{where} must be > 0 (got {value!r})")
    return float(value)


def _scalar(value: Any, where: str) -> Any:
    if isinstance(value, bool | int | float | str):
        if isinstance(value, float) and not math.isfinite(value):
            raise SpecError(f"{where}: {value!r} is not a usable parameter value")
        return value
    raise SpecError(f"{where}: a parameter value must be a number, a string or a boolean (got {type(value).__name__} "
                    f"{value!r})")


def _name(key: str, where: str) -> str:
    if not isinstance(key, str) or "." not in key or key.startswith(".") or key.endswith("."):
        raise SpecError(f"{where}: {key!r} is not a parameter name; write \"component.variable\" (a component glob "
                        f"such as \"ctrl_*.mode\" is allowed)")
    return key


def parse_spec(data: dict[str, Any], path: Path | None = None, base: Path | None = None) -> Spec:
    """Check a decoded TOML table and return the :class:`Spec` (``base``: folder for a relative ``system``)."""
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        import difflib

        hints = []
        for k in unknown:
            close = difflib.get_close_matches(k, TOP_KEYS, n=1)
            hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise SpecError(f"{path or 'spec'}: unknown key {', '.join(hints)}; the keys are {', '.join(TOP_KEYS)}")
    if "system" not in data:
        raise SpecError(f"{_where(path, 'system')} is missing: give the SSP file, e.g. system = "
                        f"\"../build/ssp/vehicle.ssp\" (relative to the spec file)")
    if not isinstance(data["system"], str) or not data["system"]:
        raise SpecError(f"{_where(path, 'system')} must be a path string (got {data['system']!r})")
    system = Path(data["system"]).expanduser()
    if not system.is_absolute():
        system = (base or Path.cwd()) / system
    if "stop_time" not in data:
        raise SpecError(f"{_where(path, 'stop_time')} is missing: give the simulated time of each run in s, e.g. "
                        f"stop_time = 8.0")
    stop_time = _number(data["stop_time"], _where(path, "stop_time"), positive=True)
    from .systems import python_twin  # TRAILARM_PYTHON_FMUS=1: an all-native system's pythonfmu twin (issue 19)

    spec = Spec(path=path, system=python_twin(system.resolve()), stop_time=stop_time, raw=data)

    if "description" in data:
        if not isinstance(data["description"], str):
            raise SpecError(f"{_where(path, 'description')} must be a string")
        spec.description = data["description"]
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise SpecError(f"{_where(path, 'params')} must be a table of \"component.variable\" = value")
    for key, value in params.items():
        _name(key, _where(path, "params"))
        spec.params[key] = _scalar(value, _where(path, f"params.{key!r}"))

    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise SpecError(f"{_where(path, 'grid')} must be a table of \"component.variable\" = [values]")
    for key, values in grid.items():
        _name(key, _where(path, "grid"))
        where = _where(path, f"grid.{key!r}")
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where} must be a non-empty list of values (got {values!r})")
        items = [_scalar(v, where) for v in values]
        if len(set(map(repr, items))) != len(items):
            raise SpecError(f"{where} lists a value twice: {values!r}")
        spec.grid[key] = items

    rnd = data.get("random", {})
    if not isinstance(rnd, dict):
        raise SpecError(f"{_where(path, 'random')} must be a table (samples, seed, \"component.variable\" = "
                        f"{{ uniform = [lo, hi] }} ...)")
    if rnd:
        for req in ("samples", "seed"):
            if req not in rnd:
                raise SpecError(f"{_where(path, 'random.' + req)} is missing: a random study needs samples (number "
                                f"of draws) and seed (an integer, so the study can be repeated)")
        samples, seed = rnd["samples"], rnd["seed"]
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise SpecError(f"{_where(path, 'random.samples')} must be an integer >= 1 (got {samples!r})")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SpecError(f"{_where(path, 'random.seed')} must be an integer >= 0 (got {seed!r})")
        spec.samples, spec.seed = samples, seed
        for key, dist in rnd.items():
            if key in ("samples", "seed"):
                continue
            _name(key, _where(path, "random"))
            where = _where(path, f"random.{key!r}")
            if key in spec.grid:
                raise SpecError(f"{where}: {key!r} is also in [grid]; vary it one way only")
            if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
                raise SpecError(f"{where} must be one of {{ uniform = [lo, hi] }}, {{ normal = [mean, std] }}, "
                                f"{{ integers = [lo, hi] }} (both inclusive), {{ choice = [a, b, ...] }} "
                                f"(got {dist!r})")
            kind, args = next(iter(dist.items()))
            if not isinstance(args, list) or not args:
                raise SpecError(f"{where}.{kind} must be a list (got {args!r})")
            if kind == "choice":
                spec.random[key] = (kind, [_scalar(v, f"{where}.choice") for v in args])
                continue
            if len(args) != 2:
                raise SpecError(f"{where}.{kind} must be a list of two numbers (got {args!r})")
            a, b = (_number(v, f"{where}.{kind}") for v in args)
            if kind == "integers":
                if not all(isinstance(v, int) and not isinstance(v, bool) for v in args) or a > b:
                    raise SpecError(f"{where}.integers must be two integers lo <= hi (got {args!r})")
                spec.random[key] = (kind, [int(args[0]), int(args[1])])
            elif kind == "uniform":
                if not a < b:
                    raise SpecError(f"{where}.uniform must be [lo, hi] with lo < hi (got {args!r})")
                spec.random[key] = (kind, [a, b])
            else:
                if not b > 0:
                    raise SpecError(f"{where}.normal must be [mean, std] with std > 0 (got {args!r})")
                spec.random[key] = (kind, [a, b])
        if not spec.random:
            raise SpecError(f"{_where(path, 'random')} draws nothing: add \"component.variable\" = "
                            f"{{ uniform = [lo, hi] }} (or normal, integers, choice)")
    for key in spec.params:
        if key in spec.grid or key in spec.random:
            raise SpecError(f"{_where(path, 'params.' + repr(key))} is also varied in [grid] or [random]; remove it "
                            f"from [params]")

    metrics = data.get("metrics")
    if metrics is not None:
        if not isinstance(metrics, dict) or not metrics:
            raise SpecError(f"{_where(path, 'metrics')} must be a table: name = {{ output = \"component.variable\", "
                            f"weighting = \"Wk\", k = 1.0 }}")
        from trailarm.study.ride import WEIGHTINGS

        spec.metrics = []
        for name, m in metrics.items():
            where = _where(path, f"metrics.{name}")
            if not name.isidentifier():
                raise SpecError(f"{where}: the metric name must be a plain word (letters, digits, _)")
            if not isinstance(m, dict):
                raise SpecError(f"{where} must be a table {{ output = \"component.variable\", weighting = \"Wk\" }}")
            bad = [k for k in m if k not in ("output", "weighting", "k")]
            if bad:
                raise SpecError(f"{where}: unknown key {bad[0]!r}; the keys are output, weighting, k")
            if not isinstance(m.get("output"), str):
                raise SpecError(f"{where}.output is missing: the output to evaluate, e.g. \"vehicle.acc_driver\"")
            weighting = m.get("weighting", "Wk")
            if weighting not in WEIGHTINGS:
                raise SpecError(f"{where}.weighting {weighting!r} is not an ISO 2631-1 weighting; one of "
                                f"{', '.join(WEIGHTINGS)}")
            factor = _number(m.get("k", 1.0), f"{where}.k", positive=True)
            spec.metrics.append(Metric(name, _name(m["output"], f"{where}.output"), weighting, factor))

    pair = data.get("pair")
    if pair is not None:
        if not isinstance(pair, str) or pair not in spec.grid:
            raise SpecError(f"{_where(path, 'pair')} must name a [grid] key (its first value is the baseline, e.g. "
                            f"pair = \"ctrl_*.mode\" with \"ctrl_*.mode\" = [\"passive\", \"alq\"]); got {pair!r}; "
                            f"grid keys: {', '.join(spec.grid) or 'none'}")
        if len(spec.grid[pair]) < 2:
            raise SpecError(f"{_where(path, 'pair')}: grid {pair!r} needs at least two values to compare")
        spec.pair = pair

    cases = data.get("case", [])
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise SpecError(f"{_where(path, 'case')} must be an array of tables: [[case]] name = \"...\", "
                        f"params = {{ ... }}, optional axis, stop_time, algorithm")
    for i, raw in enumerate(cases):
        where = _where(path, f"case[{i}]")
        bad = [k for k in raw if k not in CASE_KEYS]
        if bad:
            raise SpecError(f"{where}: unknown key {bad[0]!r}; the keys of a case are {', '.join(CASE_KEYS)}")
        name, axis = raw.get("name"), raw.get("axis", "case")
        if not isinstance(name, str) or not name:
            raise SpecError(f"{where}.name is missing: every case needs a name (its value in the results' "
                            f"\"case.<axis>\" column)")
        if not isinstance(axis, str) or not axis.isidentifier():
            raise SpecError(f"{where}.axis must be a plain word (got {axis!r})")
        where = _where(path, f"case {name!r}")
        if any(c.name == name for c in spec.cases.get(axis, [])):
            raise SpecError(f"{where} appears twice in axis {axis!r}")
        cparams = raw.get("params", {})
        if not isinstance(cparams, dict):
            raise SpecError(f"{where}.params must be a table of \"component.variable\" = value")
        checked = {}
        for key, value in cparams.items():
            _name(key, f"{where}.params")
            if key in spec.params or key in spec.grid or key in spec.random:
                raise SpecError(f"{where}.params.{key!r} is also set in [params], [grid] or [random]; set it one "
                                f"way only")
            checked[key] = _scalar(value, f"{where}.params.{key!r}")
        stop = _number(raw["stop_time"], f"{where}.stop_time", positive=True) if "stop_time" in raw else None
        algorithm = raw.get("algorithm")
        if algorithm is not None and algorithm not in ALGORITHMS:
            raise SpecError(f"{where}.algorithm must be one of {', '.join(ALGORITHMS)} (got {algorithm!r})")
        spec.cases.setdefault(axis, []).append(Case(name, axis, checked, stop, algorithm))
    for attr in ("stop_time", "algorithm"):
        setters = [a for a, cs in spec.cases.items() if any(getattr(c, attr) is not None for c in cs)]
        if len(setters) > 1:
            raise SpecError(f"{path or 'spec'}: case: {attr} is set by cases of the axes {', '.join(setters)}; only "
                            f"one axis may set it")

    record = data.get("record", False)
    if isinstance(record, bool):
        spec.record = record
    elif isinstance(record, list) and record and all(isinstance(r, str) for r in record):
        spec.record = [_name(r, _where(path, "record")) for r in record]
    else:
        raise SpecError(f"{_where(path, 'record')} must be true (every output), false, or a list of "
                        f"\"component.variable\" (got {record!r})")
    if "timeout" in data:
        spec.timeout = _number(data["timeout"], _where(path, "timeout"), positive=True)
    return spec


def load_spec(path: str | Path) -> Spec:
    """Read and check a spec file (TOML syntax errors are named with their line)."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such spec file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason}); save the spec as UTF-8") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the spec: {exc.strerror or exc}") from None
    return parse_spec(data, path, path.parent)


# ---------------------------------------------------------------------------------------------- against the system
def expand_key(key: str, system) -> list[str]:
    """``"ctrl_*.mode"`` -> ``["ctrl_FL.mode", ...]``: a component glob names that variable of every matching
    component that has it (``"*.tau_max"``: the plant's and every controller's); exact names pass through."""
    comp, _, var = key.partition(".")
    if not any(ch in comp for ch in "*?["):
        return [key]
    names = [c for c, component in system.components.items() if fnmatch.fnmatchcase(c, comp)
             and (component.model is None or var in component.model.variables)]
    return [f"{c}.{var}" for c in names]


def default_metrics() -> list[Metric]:
    """The report's ride set (:data:`trailarm.study.cases.SIGNALS`) on the ``vehicle`` component."""
    from trailarm.study.cases import SIGNALS

    return [Metric(sig, f"vehicle.{out}", w, k) for sig, (out, w, k) in SIGNALS.items()]


def check_against(spec: Spec, system) -> None:
    """Check every name and value of the spec against a loaded system (raises :class:`SpecError`)."""
    from trailarm.cosim.master import Master
    from trailarm.cosim.ssp import SspError

    where = str(spec.path or "spec")
    keys: list[tuple[str, Any]] = [("params", k) for k in spec.params] + [("grid", k) for k in spec.grid]
    keys += [("random", k) for k in spec.random]
    keys += [(f"case {c.name!r}", (c, k)) for cs in spec.cases.values() for c in cs for k in c.params]
    for table, key in keys:
        if isinstance(key, tuple):  # a case parameter
            case, key = key
            for name in expand_key(key, system) or [key]:
                try:
                    Master(system, params={name: case.params[key]})
                except SspError as exc:
                    raise SpecError(f"{where}: {table}: params.{key!r}: {exc}") from None
            continue
        expanded = expand_key(key, system)
        if not expanded:
            raise SpecError(f"{where}: {table}.{key!r}: the glob matches no component that has that variable "
                            f"(components: {', '.join(system.components)})")
        for name in expanded:
            values = ([spec.params[key]] if table == "params" else spec.grid[key] if table == "grid"
                      else _sample_values(spec.random[key]))
            for value in values:
                try:
                    Master(system, params={name: value})  # checks name, causality and value type; runs nothing
                except SspError as exc:
                    raise SpecError(f"{where}: {table}.{key!r}: {exc}") from None
    if spec.metrics is None:
        spec.metrics = default_metrics()
        missing = [m.output for m in spec.metrics if not _is_output(system, m.output)]
        if missing:
            raise SpecError(f"{where}: metrics: the default ride set needs the outputs {', '.join(missing)}, which "
                            f"{spec.system.name} does not have; name the outputs in [metrics]")
    for m in spec.metrics:
        if not _is_output(system, m.output):
            raise SpecError(f"{where}: metrics.{m.name}.output {m.output!r} is not a Real output of the system "
                            f"({_outputs_hint(system)})")
    if isinstance(spec.record, list):
        for name in spec.record:
            try:
                cname, var = system.component_of(name)
                if var not in system.components[cname].model.variables:
                    raise SspError(f"component '{cname}' has no variable {var!r}")
            except SspError as exc:
                raise SpecError(f"{where}: record {name!r}: {exc}") from None


def _is_output(system, name: str) -> bool:
    from trailarm.cosim.ssp import SspError

    try:
        cname, var = system.component_of(name)
    except SspError:
        return False
    v = system.components[cname].model.variables.get(var)
    return v is not None and v.causality == "output" and v.type == "Real"


def _outputs_hint(system) -> str:
    outs = [f"{c}.{v.name}" for c, comp in system.components.items() for v in comp.model.outputs if v.type == "Real"]
    return "Real outputs: " + ", ".join(outs[:12]) + (", ..." if len(outs) > 12 else "")


def _sample_values(dist: tuple[str, Any]) -> list[Any]:
    """The values to check of a distribution: every choice, both bounds of uniform/integers, a normal's mean."""
    kind, args = dist
    return list(args) if kind in ("choice", "integers", "uniform") else [float(args[0])]


def run_count(spec: Spec) -> int:
    """The number of runs of a spec, computed from its sizes alone (case axes x grid product x random samples)."""
    n = 1
    for cases in spec.cases.values():
        n *= len(cases)
    for values in spec.grid.values():
        n *= len(values)
    if spec.random:
        n *= spec.samples
    return n


def check_size(spec: Spec, max_runs: int = MAX_RUNS) -> int:
    """The run count, or :class:`SpecError` if it exceeds ``max_runs`` (nothing is expanded to find out)."""
    n = run_count(spec)
    if n > max_runs:
        sizes = [f"{len(c)} cases ({axis})" for axis, c in spec.cases.items()]
        sizes += [f"{len(v)} values of {k!r}" for k, v in spec.grid.items()]
        sizes += [f"{spec.samples} random samples"] if spec.random else []
        raise SpecError(f"{spec.path or 'spec'}: the study has {n:,} runs ({' x '.join(sizes)}), more than the limit "
                        f"of {max_runs:,}; shrink the grid or the samples, split the study, or raise --max-runs")
    return n


def check_durations(spec: Spec, step_size: float, start_time: float = 0.0, max_steps: int | None = None) -> None:
    """Refuse stop times knowable to fail every run: shorter than the metrics need, or over the step budget."""
    if max_steps is None:
        from trailarm.cosim.master import MAX_STEPS

        max_steps = MAX_STEPS
    stops = [("stop_time", spec.stop_time)] + [(f"case {c.name!r}.stop_time", c.stop_time)
                                              for cs in spec.cases.values() for c in cs if c.stop_time is not None]
    for key, stop in stops:
        span = stop - start_time
        steps = math.ceil(span / step_size - 1e-9)
        if span <= 0:
            raise SpecError(f"{spec.path or 'spec'}: {key} = {stop!r} s is not after the system's start time "
                            f"{start_time!r} s; give a later stop time")
        if steps > max_steps:
            raise SpecError(f"{spec.path or 'spec'}: {key} = {stop!r} s is {steps:.3g} steps of {step_size!r} s, more "
                            f"than the {max_steps:.0e} one run may take; give a smaller stop_time")
        if spec.metrics and (steps + 1) < round(METRIC_MIN_DURATION_S / step_size):
            raise SpecError(f"{spec.path or 'spec'}: {key} = {stop!r} s is too short for the ride metrics (MTVV needs "
                            f"{METRIC_MIN_DURATION_S:g} s of record, {round(METRIC_MIN_DURATION_S / step_size)} "
                            f"samples of {step_size!r} s); give stop_time >= {start_time + METRIC_MIN_DURATION_S:g}")


def draws(spec: Spec) -> list[dict[str, Any]]:
    """The random draws: ``samples`` dicts key -> value, from ``numpy.random.default_rng(seed)``, keys drawn in
    sorted order, each key as one vector of ``samples`` values (adding a key never changes the others' draws)."""
    return list(iter_draws(spec))


def iter_draws(spec: Spec) -> Iterator[dict[str, Any]]:
    """:func:`draws` one sample at a time, generated :data:`DRAW_CHUNK` samples at a time (memory flat in
    ``samples``; the values are those of one vector of ``samples`` draws per key)."""
    import numpy as np

    if not spec.random:
        yield {}
        return
    keys = sorted(spec.random)
    seed = int(spec.seed or 0)  # set whenever spec.random is (the parser requires it)
    rngs = {key: np.random.default_rng([seed, *key.encode()]) for key in keys}
    done = 0
    while done < spec.samples:
        n = min(DRAW_CHUNK, spec.samples - done)
        columns = []
        for key in keys:
            kind, args = spec.random[key]
            rng = rngs[key]
            if kind == "uniform":
                values = rng.uniform(args[0], args[1], n).tolist()
            elif kind == "normal":
                values = rng.normal(args[0], args[1], n).tolist()
            elif kind == "integers":
                values = rng.integers(args[0], args[1], n, endpoint=True).tolist()
            else:
                values = [args[i] for i in rng.integers(0, len(args), n).tolist()]
            columns.append(values)
        for i in range(n):
            yield {key: col[i] for key, col in zip(keys, columns, strict=True)}
        done += n


def expand(spec: Spec, system) -> list[Run]:
    """Every run of the study, in order: grid combinations (first key slowest) x random samples."""
    return list(iter_runs(spec, system))


def iter_runs(spec: Spec, system) -> Iterator[Run]:
    """:func:`expand` lazily: one :class:`Run` at a time (the draws are regenerated per grid combination, so memory
    stays flat in the number of runs)."""
    grid_keys = list(spec.grid)
    fixed: dict[str, Any] = {}
    for key, value in spec.params.items():
        for name in expand_key(key, system):
            fixed[name] = value
    index = 0
    pair_columns = tuple(expand_key(spec.pair, system)) if spec.pair else ()
    axes = list(spec.cases.values())
    for cases in itertools.product(*axes):  # [[case]] axes (zip within an axis, crossed between axes) first
        case_params: dict[str, Any] = {}
        for case in cases:  # a parameter several axes set: the later axis (file order) wins
            for key, value in case.params.items():
                for name in expand_key(key, system):
                    case_params[name] = value
        stop = next((c.stop_time for c in cases if c.stop_time is not None), None)
        algorithm = next((c.algorithm for c in cases if c.algorithm is not None), None)
        names = {f"case.{c.axis}": c.name for c in cases}
        for combo in itertools.product(*(spec.grid[k] for k in grid_keys)):
            chosen = dict(zip(grid_keys, combo, strict=True))
            for sample in iter_draws(spec):
                values = {**chosen, **sample}
                varied: dict[str, Any] = dict(names)
                for key, value in values.items():
                    for name in expand_key(key, system):
                        varied[name] = value
                group = pair_value = None
                if spec.pair is not None:
                    pair_value = values[spec.pair]
                    group = tuple(names.items()) + tuple((k, repr(v)) for k, v in values.items() if k != spec.pair)
                yield Run(index, {**fixed, **case_params, **varied_params(varied)}, varied, group, pair_value,
                          pair_columns, stop, algorithm)
                index += 1


def varied_params(varied: dict[str, Any]) -> dict[str, Any]:
    """The parameter overrides among a run's varied columns (without the ``case.<axis>`` name columns)."""
    return {k: v for k, v in varied.items() if not k.startswith("case.")}
