"""Thin shared layer over pythonfmu used by every trailarm FMU.

It fixes what pythonfmu 0.7.0 leaves out (fmi-notes §1.4, §1.6–§1.8) so that every FMU of the project passes
``fmpy validate`` and behaves like the Reference FMUs:

* units on every Real variable, with a ``<UnitDefinitions>`` block (SI base-unit exponents);
* a description on every variable (registration refuses an empty one);
* explicit output dependencies (``dependencies=""`` when there is no direct feedthrough) and ``<InitialUnknowns>``;
* any commensurate communication step: a step that is an integer multiple of the model's fixed step (1 ms) runs as
  that many internal steps with the inputs held; any other step, a communication point that does not continue the
  last one, or a non-finite Real input is refused with a logged error naming it;
* exceptions in the model's ``advance`` are caught and logged (``%`` escaped: pythonfmu passes the text as a printf
  format); an invalid parameter set is refused at ``exitInitializationMode`` with a logged error naming the parameter
  and its limit. Nothing is raised (pythonfmu turns an exception into ``fmi2Fatal`` and its later calls can crash);
  ``do_step`` returns False. pythonfmu 0.7.0 reports that as ``fmi2Discard`` and an error logged during a call not
  at all, so fmus/build.py puts a status adapter (fmus/pyfmu_status) in front of pythonfmu's library that returns
  ``fmi2Error`` for both (docs/design.md, "pythonfmu status mapping"): importers raise instead of ending quietly;
* FMU state get/set/serialize that includes the model's hidden state (pickled).

The FMU build copies this module into each FMU under a unique package name (``<Model>_impl.fmus.layer``), so it
imports the project only relatively (the root modules ``constants`` and ``errors``, bundled with it).
"""

from __future__ import annotations

import copy
import math
import pickle
import sys
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from ..constants import BASE_STEP, UNLIMITED
from ..errors import ParameterError

__all__ = ["UNITS", "UNLIMITED", "ParameterError", "TrailarmSlave", "escape_log", "fmi_limit"]

#: SI base-unit exponents of every unit name the project uses (FMI 2.0 §2.2.2 BaseUnit attributes).
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "1/s": {"s": -1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m": {"kg": 1, "m": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.s2/m2": {"kg": 1, "m": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "J": {"kg": 1, "m": 2, "s": -2},
    "rad/(N.m)": {"kg": -1, "m": -2, "s": 2, "rad": 1},
    "rad/(N.m.s2)": {"kg": -1, "m": -2, "rad": 1},
    "1/s2": {"s": -2},
    "N.m/s": {"kg": 1, "m": 2, "s": -3},  # issue 10: actuator_rate_max
    "m/rad": {"m": 1, "rad": -1},  # issue 10: strut_lever
    "rad.s/m": {"rad": 1, "s": 1, "m": -1},  # issue 10: velocity_gain
}

def fmi_limit(value: float) -> float:
    """A limit parameter as the model wants it: ``inf`` for values >= :data:`~trailarm.constants.UNLIMITED` (an XML
    start value cannot be infinite)."""
    value = float(value)
    return math.inf if value >= UNLIMITED else value


_CAUSALITY = {
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "parameter": Fmi2Causality.parameter,
    "local": Fmi2Causality.local,
}

_STEP_TOL = 1e-9  # relative tolerance on the communication step and point (fmpy adds float noise, fmi-notes §2.3)


def escape_log(text: str) -> str:
    """Make ``text`` safe for pythonfmu's logger, which uses it as a printf format (fmi-notes §1.6)."""
    return str(text).replace("%", "%%")


#: references to the namespaces of the modules that define slave classes (see TrailarmSlave.__init_subclass__)
_PINNED: list[dict[str, Any]] = []


class TrailarmSlave(Fmi2Slave):
    """Base class of all project FMUs.

    Subclasses register their variables in ``__init__`` with :meth:`add_real` and friends, then implement

    * :meth:`build_model` -- called at ``exitInitializationMode``: build the plain-Python model from the parameter
      attributes and set the initial outputs; raise ``ValueError`` for an invalid parameter set;
    * :meth:`advance` -- one communication step ``[t, t + h]``: read inputs from attributes, step the model, write
      outputs to attributes;
    * :meth:`model_state` / :meth:`set_model_state` -- the hidden state for FMU state save/restore.
    """

    #: the model's internal step [s]; communication steps must be integer multiples of it
    fixed_step: ClassVar[float] = BASE_STEP
    #: Real outputs computed only when read: after :meth:`mark_stale`, the first read of one of them (fmi2GetReal,
    #: FMU state) calls :meth:`refresh_outputs` first
    lazy_outputs: ClassVar[frozenset[str]] = frozenset()
    author = "trailarm"
    license = "MIT"
    version = "0.1.0"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Keep a reference to the namespace of the module that defines the class.

        pythonfmu 0.7.0's loader (``findClass`` in PySlaveInstance.cpp) runs the slave script again in its module's
        namespace at every fmi2Instantiate, then releases one reference to that namespace that it never took (a
        ``Py_DECREF`` of the borrowed ``PyModule_GetDict``). A script whose namespace is referenced only by its module
        (the generated scripts define no functions) loses its namespace at the first instantiation, and the next one
        fails with ``module has no attribute``. Each class statement the script runs, the loader's re-run included,
        takes one reference here, which balances the one the loader drops.
        """
        super().__init_subclass__(**kwargs)
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _PINNED.append(vars(module))

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._deps: dict[str, list[str]] = {}
        self._n_steps = 0  # communication steps taken since initialization
        self._t0 = 0.0
        self._ready = False
        self._initializing = False
        # fast Real get/set (docs/performance.md): value reference -> attribute name, for variables whose value is a
        # plain instance attribute (default pythonfmu getter/setter); anything else takes pythonfmu's generic path
        self._fast_get: dict[int, str] = {}
        self._fast_set: dict[int, str] = {}
        self._lazy_vrs: frozenset[int] = frozenset()
        self._stale = False
        self._real_inputs: list[str] = []  # Real inputs, checked finite before every step
        self._init_error = ""  # why the last exitInitializationMode refused the parameters

    # ------------------------------------------------------------------ registration
    def add_real(
        self,
        name: str,
        causality: str,
        unit: str,
        description: str,
        start: float | None = None,
        variability: str | None = None,
        depends_on: list[str] | None = None,
    ) -> None:
        """Register a Real variable backed by the attribute ``name``.

        Parameters
        ----------
        name : FMI variable name (and attribute name).
        causality : "input", "output", "parameter" or "local".
        unit : a key of :data:`UNITS` ("1" for dimensionless).
        description : non-empty text shown by importers.
        start : start value for inputs and parameters (default: the current attribute value, else 0).
        variability : "fixed" or "tunable" for parameters (default "fixed"); outputs/inputs are "continuous".
        depends_on : for outputs, the inputs it depends on *instantly* (direct feedthrough); default none.
        """
        if unit not in UNITS:
            raise KeyError(f"unit {unit!r} of FMU variable {name!r} is not in fmus.layer.UNITS; add it there")
        self._register(Real, name, causality, unit, description, start, variability, depends_on, 0.0)

    def add_integer(self, name: str, causality: str, description: str, start: int | None = None,
                    variability: str | None = None, depends_on: list[str] | None = None) -> None:
        """Register an Integer variable (parameters fixed by default, outputs discrete)."""
        self._register(Integer, name, causality, None, description, start, variability, depends_on, 0)

    def add_boolean(self, name: str, causality: str, description: str, start: bool | None = None,
                    variability: str | None = None, depends_on: list[str] | None = None) -> None:
        """Register a Boolean variable (parameters fixed by default, outputs discrete)."""
        self._register(Boolean, name, causality, None, description, start, variability, depends_on, False)

    def add_string(self, name: str, description: str, start: str) -> None:
        """Register a fixed String parameter (e.g. a mode name)."""
        self._register(String, name, "parameter", None, description, start, "fixed", None, "")

    def add_parameter_table(self, defaults: Any, table: dict[str, tuple[str, str]], prefix: str = "",
                            variability: str = "fixed") -> None:
        """Register one Real parameter per entry of ``table`` (field -> (unit, description)).

        Start values are the field values of the dataclass instance ``defaults`` (so the FMU's defaults are the
        model's defaults, never a second copy of the numbers). The FMI name is ``prefix + field``.
        """
        for fname, (unit, description) in table.items():
            value = getattr(defaults, fname)
            self.add_real(prefix + fname, "parameter", unit, description, start=float(value), variability=variability)

    def read_parameter_table(self, table: dict[str, tuple[str, str]], prefix: str = "") -> dict[str, float]:
        """Current values of the parameters registered with :meth:`add_parameter_table` (field -> value)."""
        return {fname: float(getattr(self, prefix + fname)) for fname in table}

    def _register(self, cls, name, causality, unit, description, start, variability, depends_on, zero) -> None:
        if not description:
            raise ValueError(f"FMU variable {name!r} needs a description")
        if causality not in _CAUSALITY:
            raise ValueError(f"causality of {name!r} must be one of {sorted(_CAUSALITY)}, got {causality!r}")
        if start is None:
            start = getattr(self, name, zero)
        setattr(self, name, start)
        if causality == "parameter":
            var_kind = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable}[variability or "fixed"]
        elif cls is Real:
            var_kind = Fmi2Variability.continuous
        else:
            var_kind = Fmi2Variability.discrete
        kwargs: dict[str, Any] = dict(causality=_CAUSALITY[causality], variability=var_kind, description=description)
        if causality == "output":
            kwargs["initial"] = Fmi2Initial.calculated
            self._deps[name] = list(depends_on or [])
        elif causality == "local":
            kwargs["initial"] = Fmi2Initial.calculated
        setter = None
        if causality == "input" and type(self).inputs_changed is not TrailarmSlave.inputs_changed:
            # direct-feedthrough FMUs: refresh the outputs whenever an input is set (needed for initial-value
            # propagation through chains of feedthrough outputs, and for reading outputs before the next doStep)
            def setter(value, _name=name):
                setattr(self, _name, value)
                if self._ready or self._initializing:
                    self.inputs_changed()
        var = cls(name, setter=setter, **kwargs)
        self.register_variable(var)
        if cls is Real and causality == "input":
            self._real_inputs.append(name)
        if cls is Real and "." not in name and not hasattr(type(self), name):
            self._fast_get[var.value_reference] = name
            if setter is None:
                self._fast_set[var.value_reference] = name
            if name in self.lazy_outputs:
                self._lazy_vrs = self._lazy_vrs | {var.value_reference}
        if unit is not None:
            self._units[name] = unit

    # ------------------------------------------------------------------ model hooks (override)
    def build_model(self) -> None:  # pragma: no cover - abstract
        """Build the model from the parameter attributes; raise ValueError for invalid parameters."""
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:  # pragma: no cover - abstract
        """Advance the model over one communication step [t, t+h] and refresh the output attributes."""
        raise NotImplementedError

    def inputs_changed(self) -> None:
        """Override in FMUs with direct feedthrough: recompute the outputs that depend instantly on the inputs.

        Called after every input set during initialization and step mode (never for FMUs that do not override it).
        """

    def refresh_outputs(self) -> None:
        """Override with :data:`lazy_outputs`: set the lazily computed output attributes from the model."""

    def mark_stale(self) -> None:
        """The lazy outputs no longer match the model (call after each step); they are refreshed when read."""
        self._stale = True

    def model_state(self) -> Any:
        """Hidden model state (picklable, a copy) for FMU state save/restore."""
        return None

    def set_model_state(self, state: Any) -> None:
        """Restore what :meth:`model_state` returned."""

    # ------------------------------------------------------------------ FMI callbacks
    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._t0 = float(start_time)

    def enter_initialization_mode(self) -> None:
        # Build once here so that InitialUnknowns are readable in initialization mode; parameters may still change,
        # so a failure is only reported at exitInitializationMode, where the model is rebuilt from the final values.
        try:
            self.build_model()
            self._initializing = True
        except Exception:
            pass

    def exit_initialization_mode(self) -> None:
        self._initializing = False
        self._ready = False
        try:
            self.build_model()
        except Exception as exc:  # refused parameter set: log it as an error (the status adapter returns fmi2Error)
            self._init_error = f"{self.modelName} '{self.instance_name}': invalid parameters: {exc}"
            self.log(escape_log(self._init_error), Fmi2Status.error)
            return
        self._init_error = ""
        self._n_steps = 0
        self._ready = True

    def _refuse(self, text: str) -> bool:
        """Log ``text`` as an error; the refused doStep returns False (fmi2Error through the status adapter)."""
        self.log(escape_log(text), Fmi2Status.error)
        return False

    def do_step(self, current_time: float, step_size: float) -> bool:
        h = self.fixed_step
        who = f"{self.modelName} '{self.instance_name}'"
        if not self._ready:
            why = self._init_error or "doStep before a successful exitInitializationMode"
            return self._refuse(f"{who}: doStep refused: {why}")
        k = round(step_size / h) if math.isfinite(step_size) else 0
        if k < 1 or (step_size != k * h and not math.isclose(step_size, k * h, rel_tol=_STEP_TOL, abs_tol=0.0)):
            return self._refuse(
                f"{who}: communication step size {step_size!r} s refused at t={current_time!r} s; the step must be an "
                f"integer multiple of the model step {h!r} s (it runs at {1.0 / h:g} Hz). Fix: set the master's step "
                f"to a multiple of {h!r} s (fmpy simulate: --output-interval {h!r}).")
        expected = self._t0 + self._n_steps * h
        if current_time != expected and not math.isclose(current_time, expected, rel_tol=_STEP_TOL, abs_tol=1e-12):
            return self._refuse(
                f"{who}: expected currentCommunicationPoint = {expected!r} s but got {current_time!r} s "
                "(communication points must continue the last one).")
        d = self.__dict__
        for name in self._real_inputs:
            value = d[name] if name in d else getattr(self, name)  # plain attribute, else a property
            if value - value != 0.0:  # NaN or inf (fast path for finite floats)
                return self._refuse(f"{who}: input {name} = {value!r} refused at t={expected!r} s: inputs must be "
                                    "finite (check the signal or connection feeding it).")
        for _ in range(k):  # inputs held over the communication step
            t = self._t0 + self._n_steps * h
            try:
                self.advance(t, h)
            except Exception as exc:  # an exception would become fmi2Fatal: report it and discard instead
                self.log(escape_log(f"{who}: step at t={t!r} s failed: {type(exc).__name__}: {exc}"),
                         Fmi2Status.error)
                return False
            self._n_steps += 1
        return True

    # ------------------------------------------------------------------ fast Real access
    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal: plain attributes straight from the instance dict (one dict lookup per value); lazy outputs
        refreshed first; anything else (and every error) through pythonfmu's generic path."""
        if self._stale and not self._lazy_vrs.isdisjoint(vrs):
            self._stale = False
            self.refresh_outputs()
        names = self._fast_get
        d = self.__dict__
        try:
            return [float(d[names[vr]]) for vr in vrs]
        except KeyError:
            return super().get_real(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal: plain attributes straight into the instance dict; variables with their own setter (inputs of
        feedthrough FMUs) and every error through pythonfmu's generic path."""
        names = self._fast_set
        d = self.__dict__
        try:
            for vr, value in zip(vrs, values):  # noqa: B905 - fmi2SetReal passes equal lengths
                d[names[vr]] = value
        except KeyError:
            super().set_real(vrs, values)  # re-applies the plain ones (idempotent), then the rest in order

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        if self._stale:
            self._stale = False
            self.refresh_outputs()
        state = super()._get_fmu_state()
        state["__layer"] = (self._n_steps, self._t0, self._ready)
        state["__model"] = copy.deepcopy(self.model_state()) if self._ready else None
        return state

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        state = dict(state)
        layer = state.pop("__layer", None)
        model = state.pop("__model", None)
        super()._set_fmu_state(state)
        if layer is not None:
            self._n_steps, self._t0, self._ready = layer
        if model is not None:
            self.set_model_state(copy.deepcopy(model))

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return pickle.loads(state)

    # ------------------------------------------------------------------ modelDescription fixes
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's modelDescription plus units, dependencies and InitialUnknowns (fmi-notes §1.8)."""
        root = super().to_xml(model_options or {})
        names = [v.name for v in self.vars.values()]
        index = {name: i + 1 for i, name in enumerate(names)}

        used = sorted(set(self._units.values()) - {"1"})
        if used:
            unit_defs = Element("UnitDefinitions")
            for unit in used:
                u = SubElement(unit_defs, "Unit", {"name": unit})
                exps = UNITS[unit]
                SubElement(u, "BaseUnit", {k: str(v) for k, v in exps.items()})
            children = list(root)
            pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
            root.insert(pos, unit_defs)

        for sv in root.find("ModelVariables"):
            real = sv.find("Real")
            if real is None:
                continue
            var_unit = self._units.get(sv.get("name", ""))
            if var_unit is not None and var_unit != "1":
                real.set("unit", var_unit)
            if real.get("start") is not None:  # 17 significant digits: the start value round-trips exactly
                real.set("start", repr(float(getattr(self, sv.get("name")))))

        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        initial_unknowns = []
        if outputs is not None:
            for unknown in outputs:
                name = names[int(unknown.get("index")) - 1]
                deps = self._deps.get(name, [])
                missing = [d for d in deps if d not in index]
                if missing:
                    raise KeyError(f"output {name!r} depends on unknown inputs {missing}")
                unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
                initial_unknowns.append(unknown.get("index"))
        if initial_unknowns:
            init = SubElement(structure, "InitialUnknowns")
            for idx in initial_unknowns:
                SubElement(init, "Unknown", {"index": idx})
        return root
