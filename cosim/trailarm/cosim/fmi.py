"""Thin layer over FMPy's FMI 2.0 co-simulation binding (fmi-notes §1.6, §1.7, §2.1, §2.2, §7).

Three things live here, and nothing about co-simulation algorithms:

* :func:`read_model` -- the parts of ``modelDescription.xml`` a master needs (variables by name with value references,
  types, causality, units; direct-feedthrough dependencies of outputs), with a clear :class:`FmuFormatError` for an
  FMU that is not a readable FMI 2.0 co-simulation unit;
* :class:`FmuArchive` -- one extraction of one ``.fmu`` file, shared by all its instances;
* :class:`Instance` -- one FMU instance driven through FMPy's raw ctypes function pointers
  (``FMU2Slave._functions``), never through FMPy's raising wrappers: every call returns the FMI status, which the
  caller checks, and :meth:`Instance.check` turns a failing status into a :class:`CosimError` that names the
  instance, the function, the time and the FMU's last log messages. :class:`ValueBlock` holds preallocated ctypes
  value-reference and value arrays so that a step allocates nothing.

Logging: FMPy's native logger proxy (``fmpy.logging.addLoggerProxy``) formats the FMU's printf-style message and
forwards it to *one* process-wide function pointer (fmi-notes §1.6). So there is one module-level capturing logger
that dispatches on ``componentEnvironment`` (a per-instance integer) to the instance's message buffer; messages of
instances this module did not create go to FMPy's ``printLogMessage`` as before.
"""

from __future__ import annotations

import ctypes
import itertools
import re
import shutil
import tempfile
import zipfile
import zlib
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from trailarm.errors import TrailarmError

#: FMI 2.0 status codes (fmi2Status)
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")

#: FMI base types handled by the master, with their ctypes value type
CTYPES: dict[str, type[ctypes._SimpleCData[Any]]] = {"Real": ctypes.c_double, "Integer": ctypes.c_int,
                                                     "Boolean": ctypes.c_int, "String": ctypes.c_char_p}
_GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean", "String": "fmi2GetString"}
_SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean", "String": "fmi2SetString"}

_fmi2Terminated = 3
_fmi2LastSuccessfulTime = 2

#: Lean prototypes of the step-loop calls (:meth:`Instance.hot`): untyped pointers (no per-call type checks) and
#: PYFUNCTYPE, i.e. the GIL stays held during the call -- a pythonfmu FMU re-enters the interpreter at once
#: (PyGILState_Ensure on the holding thread) instead of a release/re-acquire per call. ~0.3 us less per call.
_HOT_VALUES = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)
_HOT_STEP = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


def status_name(status: int) -> str:
    """``"fmi2Discard"`` for 2 etc.; an out-of-range code is named as such."""
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"illegal status {status}"


class FmuFormatError(TrailarmError, ValueError):
    """An ``.fmu`` file that is missing, not a ZIP, or not an FMI 2.0 co-simulation FMU."""


class LogRecord(NamedTuple):
    """One message an FMU instance sent to the logger callback."""

    status: int
    category: str
    message: str

    def __str__(self) -> str:
        label = status_name(self.status).removeprefix("fmi2").lower()
        return f"[{label}] " + " ".join(self.message.split())  # one line (pythonfmu's fatal texts span several)


class CosimError(TrailarmError, RuntimeError):
    """A co-simulation that cannot go on: a failing FMI call, or a master-level failure (e.g. initialization).

    Attributes
    ----------
    component : instance name of the failing component (None for master-level errors).
    function : the FMI function that failed, e.g. ``"fmi2DoStep"`` (None for master-level errors).
    status : the FMI status returned (None for master-level errors).
    time : simulated time of the failure [s] (the communication point), if known.
    step : step counter n of the failure (t = t0 + n*h), if known.
    messages : the FMU's last log messages, oldest first.
    """

    def __init__(self, message: str, *, component: str | None = None, function: str | None = None,
                 status: int | None = None, time: float | None = None, step: int | None = None,
                 messages: Sequence[LogRecord] = ()) -> None:
        super().__init__(message)
        self.component = component
        self.function = function
        self.status = status
        self.time = time
        self.step = step
        self.messages = list(messages)


# ---------------------------------------------------------------------------------------------- model description
@dataclass(frozen=True)
class Variable:
    """One ScalarVariable of an FMU (FMI 2.0 §2.2.7)."""

    name: str
    vr: int
    type: str  # "Real" | "Integer" | "Boolean" | "String" | "Enumeration"
    causality: str
    variability: str
    initial: str | None
    start: Any
    unit: str | None
    description: str | None


@dataclass
class ModelInfo:
    """What the master needs from one FMU's ``modelDescription.xml``.

    ``feedthrough[output]`` lists the inputs the output depends on *instantaneously* (ModelStructure/Outputs
    ``dependencies``; a missing attribute means "all inputs", FMI 2.0 §2.2.8).
    """

    path: Path
    fmi_version: str
    model_name: str
    guid: str
    model_identifier: str
    variables: dict[str, Variable]
    feedthrough: dict[str, tuple[str, ...]]
    can_handle_variable_step: bool = True
    can_get_and_set_state: bool = False
    only_one_per_process: bool = False
    default_step: float | None = None
    unit_names: tuple[str, ...] = field(default=())

    @property
    def inputs(self) -> list[Variable]:
        """Input variables, in modelDescription order."""
        return [v for v in self.variables.values() if v.causality == "input"]

    @property
    def outputs(self) -> list[Variable]:
        """Output variables, in modelDescription order."""
        return [v for v in self.variables.values() if v.causality == "output"]


_MODEL_CACHE: dict[tuple[str, int, int], ModelInfo] = {}


def _typed_start(type_: str, text: str | None) -> Any:
    """The start attribute as a Python value of the variable's type (None if absent or unreadable)."""
    if text is None:
        return None
    try:
        if type_ == "Real":
            return float(text)
        if type_ in ("Integer", "Enumeration"):
            return int(text)
        if type_ == "Boolean":
            return text.strip().lower() in ("true", "1")
    except ValueError:
        return None
    return text


def read_model(path: str | Path) -> ModelInfo:
    """Read an FMU's model description (cached per file path, size and mtime).

    Raises
    ------
    FmuFormatError
        if the file is missing, is not a ZIP archive, has no readable ``modelDescription.xml``, is not FMI 2.0, or has
        no CoSimulation interface. The message names the file.
    """
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise FmuFormatError(f"FMU file {path} not found")
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key in _MODEL_CACHE:
        return _MODEL_CACHE[key]
    if not zipfile.is_zipfile(path):
        raise FmuFormatError(f"{path} is not an FMU (not a ZIP archive)")
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            if "modelDescription.xml" not in names:
                raise FmuFormatError(f"{path} has no modelDescription.xml at its root; it is not an FMU")
            head = zf.open("modelDescription.xml").read(4096)
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, NotImplementedError, zlib.error) as exc:
        raise FmuFormatError(f"{path}: broken FMU archive: {exc}") from None
    version = re.search(rb'fmiVersion\s*=\s*["\']([^"\']*)["\']', head)
    if version is not None and version.group(1) != b"2.0":
        raise FmuFormatError(f"{path} is an FMI {version.group(1).decode('utf-8', 'replace')} FMU; this master runs "
                             f"FMI 2.0 co-simulation FMUs only (export the model as FMI 2.0 CS)")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises plain Exceptions for missing/invalid XML
        raise FmuFormatError(f"{path}: cannot read modelDescription.xml: {exc}") from None
    if md.fmiVersion != "2.0":
        raise FmuFormatError(f"{path} is an FMI {md.fmiVersion} FMU; this master runs FMI 2.0 co-simulation FMUs only")
    if md.coSimulation is None:
        raise FmuFormatError(f"{path} has no CoSimulation interface (Model Exchange only); this master needs FMI 2.0 "
                             f"co-simulation FMUs")
    try:
        variables: dict[str, Variable] = {}
        for v in md.modelVariables:
            variables[v.name] = Variable(
                name=v.name, vr=int(v.valueReference), type=v.type, causality=v.causality or "local",
                variability=v.variability or ("continuous" if v.type == "Real" else "discrete"), initial=v.initial,
                start=_typed_start(v.type, v.start),
                unit=getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit", None),
                description=v.description)
        inputs = tuple(v.name for v in variables.values() if v.causality == "input")
        feedthrough: dict[str, tuple[str, ...]] = {}
        for unknown in md.outputs:
            if unknown.dependencies is None:
                feedthrough[unknown.variable.name] = inputs
            else:
                feedthrough[unknown.variable.name] = tuple(d.name for d in unknown.dependencies if d.name in inputs)
        for v in variables.values():  # an output missing from ModelStructure: assume it depends on every input
            if v.causality == "output" and v.name not in feedthrough:
                feedthrough[v.name] = inputs
        cs = md.coSimulation
        de = md.defaultExperiment
        info = ModelInfo(
            path=path, fmi_version=md.fmiVersion, model_name=md.modelName, guid=md.guid,
            model_identifier=cs.modelIdentifier, variables=variables, feedthrough=feedthrough,
            can_handle_variable_step=bool(cs.canHandleVariableCommunicationStepSize),
            can_get_and_set_state=bool(cs.canGetAndSetFMUstate),
            only_one_per_process=bool(cs.canBeInstantiatedOnlyOncePerProcess),
            default_step=float(de.stepSize) if de is not None and de.stepSize is not None else None,
            unit_names=tuple(u.name for u in md.unitDefinitions))
    except (TypeError, ValueError, AttributeError) as exc:
        raise FmuFormatError(f"{path}: modelDescription.xml is not a valid FMI 2.0 description ({exc}); re-export "
                             f"the FMU") from None
    _MODEL_CACHE[key] = info
    return info


# ---------------------------------------------------------------------------------------------- logging
_LOG_BUFFERS: dict[int, deque] = {}
_WARNINGS: dict[int, list] = {}
_MAX_WARNINGS = 100
_ENV_IDS = itertools.count(1)


def _capture(env: int | None, instance_name: bytes | None, status: int, category: bytes | None,
             message: bytes | None) -> None:
    buffer = _LOG_BUFFERS.get(env or 0)
    if buffer is None:  # not one of ours: keep FMPy's default behaviour
        from fmpy.fmi1 import printLogMessage

        printLogMessage(None, instance_name or b"", status, category or b"", message or b"")
        return
    record = LogRecord(int(status), (category or b"").decode("utf-8", "replace"),
                       (message or b"").decode("utf-8", "replace"))
    buffer.append(record)
    if record.status == WARNING:  # kept apart: a long run's info messages must not push a warning out
        warnings = _WARNINGS.get(env or 0)
        if warnings is not None and len(warnings) < _MAX_WARNINGS:
            warnings.append(record)


_LOGGER = None  # the ctypes callback object; created lazily, kept alive for the process lifetime


def _callbacks(env: int) -> ctypes.Structure:
    """An fmi2CallbackFunctions structure whose logger (through FMPy's printf proxy) feeds buffer ``env``."""
    global _LOGGER
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    if _LOGGER is None:
        _LOGGER = (fmi2CallbackLoggerTYPE(_capture), fmi2CallbackAllocateMemoryTYPE(calloc),
                   fmi2CallbackFreeMemoryTYPE(free))
    cb = fmi2CallbackFunctions()
    cb.logger, cb.allocateMemory, cb.freeMemory = _LOGGER
    cb.componentEnvironment = env
    addLoggerProxy(ctypes.byref(cb))  # native proxy formats the varargs, then calls _capture
    return cb


# ---------------------------------------------------------------------------------------------- archive
class FmuArchive:
    """One ``.fmu`` file extracted once into a private temporary directory, shared by all instances of it.

    Extraction is confined and budgeted like an SSP's (:func:`~cosim.archive.safe_extract`); ``parent`` puts the
    folder inside a given directory (e.g. the run's own temporary folder).
    """

    def __init__(self, model: ModelInfo, parent: Path | None = None) -> None:
        from .archive import ArchiveError, open_zip, safe_extract

        self.model = model
        self.directory = Path(tempfile.mkdtemp(prefix=f"cosim_{model.model_identifier}_", dir=parent))
        try:
            with open_zip(Path(model.path)) as zf:
                safe_extract(zf, self.directory, model.path)
        except ArchiveError as exc:
            shutil.rmtree(self.directory, ignore_errors=True)
            raise FmuFormatError(f"cannot extract the FMU: {exc}") from None
        except BaseException:
            shutil.rmtree(self.directory, ignore_errors=True)
            raise
        self.instances: list[Instance] = []  # the live (not yet freed) instances

    def cleanup(self) -> None:
        """Remove the extraction directory (call after every instance was freed)."""
        shutil.rmtree(self.directory, ignore_errors=True)


# ---------------------------------------------------------------------------------------------- values
class ValueBlock:
    """Preallocated value-reference and value arrays for one get/set call of one type on one instance.

    ``values`` may be a view into a larger shared buffer (``buffer``/``offset``), so that the master's value buses are
    contiguous and numpy can read them in one operation.
    """

    __slots__ = ("type", "names", "n", "vrs", "values")

    def __init__(self, type_: str, variables: Sequence[Variable], buffer: ctypes.Array[Any] | None = None,
                 offset: int = 0) -> None:
        ctype = CTYPES[type_]
        n = len(variables)
        self.type = type_
        self.names = [v.name for v in variables]
        self.n = n
        self.vrs = (ctypes.c_uint * max(n, 1))(*[v.vr for v in variables])
        self.values: ctypes.Array[Any]  # elements read as Python float / int / bytes
        if buffer is None:
            self.values = (ctype * max(n, 1))()
        else:
            self.values = (ctype * max(n, 1)).from_buffer(buffer, offset * ctypes.sizeof(ctype))


# ---------------------------------------------------------------------------------------------- instance
class Instance:
    """One FMU 2.0 co-simulation instance on FMPy's raw function pointers.

    State names follow FMI 2.0 §4.2.4 loosely: ``created`` → ``instantiated`` → ``initializing`` → ``initialized`` →
    ``terminated`` → ``freed``; ``error`` after fmi2Error (only freeInstance allowed), ``fatal`` after fmi2Fatal
    (nothing allowed any more).
    """

    def __init__(self, archive: FmuArchive, name: str, log_capacity: int = 200) -> None:
        from fmpy.fmi2 import FMU2Slave

        self.archive = archive
        self.model = archive.model
        self.name = name
        self.env = next(_ENV_IDS)
        self.messages: deque[LogRecord] = deque(maxlen=log_capacity)
        self.warnings: list[LogRecord] = []  # every fmi2Warning message (first 100), whatever else was logged
        self.slave = FMU2Slave(guid=self.model.guid, unzipDirectory=str(archive.directory),
                               modelIdentifier=self.model.model_identifier, instanceName=name)
        self.functions = self.slave._functions  # raw ctypes pointers with argtypes set by FMPy
        self.component = None
        self.state = "created"
        self._callbacks: ctypes.Structure | None = None  # kept alive as long as the instance (the FMU calls it)
        self._library_loaded = True
        self._status_real = ctypes.c_double()
        self._status_bool = ctypes.c_int()
        archive.instances.append(self)

    # -------------------------------------------------------------- lifecycle
    def instantiate(self, logging_on: bool = True, visible: bool = False) -> None:
        """fmi2Instantiate with the capturing logger; raises CosimError if the FMU returns NULL."""
        from fmpy.fmi2 import fmi2CoSimulation

        _LOG_BUFFERS[self.env] = self.messages
        _WARNINGS[self.env] = self.warnings
        self._callbacks = callbacks = _callbacks(self.env)
        uri = (self.archive.directory / "resources").as_uri()
        component = self.functions["fmi2Instantiate"](
            self.name.encode("utf-8"), fmi2CoSimulation, self.model.guid.encode("utf-8"), uri.encode("utf-8"),
            ctypes.byref(callbacks), int(visible), int(logging_on))
        if not component:
            self.state = "fatal"
            raise CosimError(self.describe_failure("fmi2Instantiate", FATAL, note="returned NULL"),
                             component=self.name, function="fmi2Instantiate", status=FATAL,
                             messages=list(self.messages))
        self.component = component
        self.state = "instantiated"

    def hot(self, function: str) -> Callable[..., int]:
        """``fmi2DoStep`` / ``fmi2Get*`` / ``fmi2Set*`` (not String) on a lean prototype for step loops: call it as
        ``f(instance.hot_component, vrs, ctypes.c_size_t(n), values)`` or ``f(hot_component, t, h, 1)``; returns the
        status like the FMPy pointer it wraps."""
        proto = _HOT_STEP if function == "fmi2DoStep" else _HOT_VALUES
        address = ctypes.cast(self.functions[function], ctypes.c_void_p).value
        if address is None:
            raise CosimError(f"component '{self.name}': the FMU's {function} is a NULL pointer", component=self.name,
                             function=function)
        return proto(address)

    @property
    def hot_component(self) -> ctypes.c_void_p:
        """The instance handle as a ready ``c_void_p`` argument for :meth:`hot` functions."""
        return ctypes.c_void_p(self.component)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> int:
        """fmi2SetupExperiment; returns the status."""
        return self.functions["fmi2SetupExperiment"](
            self.component, int(tolerance is not None), tolerance or 0.0, start_time, int(stop_time is not None),
            stop_time if stop_time is not None else 0.0)

    def enter_initialization_mode(self) -> int:
        status = self.functions["fmi2EnterInitializationMode"](self.component)
        if status <= WARNING:
            self.state = "initializing"
        return status

    def exit_initialization_mode(self) -> int:
        status = self.functions["fmi2ExitInitializationMode"](self.component)
        if status <= WARNING:
            self.state = "initialized"
        return status

    def do_step(self, t: float, h: float) -> int:
        """fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint=true); returns the status."""
        return self.functions["fmi2DoStep"](self.component, t, h, 1)

    def get(self, block: ValueBlock) -> int:
        """fmi2Get<type> of a block into its value array; returns the status."""
        if not block.n:
            return OK
        return self.functions[_GET[block.type]](self.component, block.vrs, block.n, block.values)

    def set(self, block: ValueBlock) -> int:
        """fmi2Set<type> of a block from its value array; returns the status."""
        if not block.n:
            return OK
        return self.functions[_SET[block.type]](self.component, block.vrs, block.n, block.values)

    def set_values(self, variables: Sequence[Variable], values: Sequence[Any]) -> int:
        """Set variables of mixed types (parameters, start values); one call per type. Returns the worst status."""
        worst = OK
        by_type: dict[str, list[tuple[Variable, Any]]] = {}
        for var, value in zip(variables, values, strict=True):
            by_type.setdefault(var.type if var.type != "Enumeration" else "Integer", []).append((var, value))
        for type_, items in by_type.items():
            block = ValueBlock(type_, [v for v, _ in items])
            for i, (_, value) in enumerate(items):
                if type_ == "String":
                    block.values[i] = str(value).encode("utf-8")
                elif type_ == "Boolean":
                    block.values[i] = 1 if value else 0
                else:
                    block.values[i] = value
            worst = max(worst, self.set(block))
            if worst > WARNING:
                break
        return worst

    def get_values(self, variables: Sequence[Variable]) -> tuple[int, list[Any]]:
        """Get variables of mixed types; returns (worst status, values as Python objects)."""
        out: list[Any] = [None] * len(variables)
        worst = OK
        by_type: dict[str, list[int]] = {}
        for i, var in enumerate(variables):
            by_type.setdefault(var.type if var.type != "Enumeration" else "Integer", []).append(i)
        for type_, idx in by_type.items():
            block = ValueBlock(type_, [variables[i] for i in idx])
            worst = max(worst, self.get(block))
            if worst > WARNING:
                return worst, out
            for j, i in enumerate(idx):
                value = block.values[j]
                out[i] = (value.decode("utf-8") if value is not None else "") if type_ == "String" else (
                    bool(value) if type_ == "Boolean" else value)
        return worst, out

    def terminated(self) -> bool | None:
        """fmi2GetBooleanStatus(fmi2Terminated), or None if the FMU cannot tell."""
        status = self.functions["fmi2GetBooleanStatus"](self.component, _fmi2Terminated,
                                                        ctypes.byref(self._status_bool))
        return bool(self._status_bool.value) if status <= WARNING else None

    def last_successful_time(self) -> float | None:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime), or None if the FMU cannot tell."""
        status = self.functions["fmi2GetRealStatus"](self.component, _fmi2LastSuccessfulTime,
                                                     ctypes.byref(self._status_real))
        return float(self._status_real.value) if status <= WARNING else None

    def mark(self, status: int) -> None:
        """Record the consequence of a failing status on the instance state (FMI 2.0 §2.1.3)."""
        if status == FATAL:
            self.state = "fatal"
        elif status == ERROR and self.state != "fatal":
            self.state = "error"

    def close(self) -> None:
        """Terminate (if initialized) and free the instance, as far as the FMI state machine allows.

        After fmi2Fatal nothing is called (the library also stays loaded); after fmi2Error only fmi2FreeInstance.
        """
        if self.state in ("freed", "fatal"):
            return
        if self.component is not None:
            if self.state == "initialized":
                status = self.functions["fmi2Terminate"](self.component)
                if status == FATAL:
                    self.state = "fatal"
                    return
            self.functions["fmi2FreeInstance"](self.component)
            self.component = None
        if self._library_loaded:
            self.slave.freeLibrary()
            self._library_loaded = False
        self.state = "freed"
        if self in self.archive.instances:  # a reused archive must not keep every freed instance alive
            self.archive.instances.remove(self)
        _LOG_BUFFERS.pop(self.env, None)
        _WARNINGS.pop(self.env, None)

    # -------------------------------------------------------------- diagnostics
    def last_messages(self, count: int = 5) -> list[LogRecord]:
        """The last ``count`` log messages, preferring warnings and worse when there are any."""
        bad = [m for m in self.messages if m.status >= WARNING]
        chosen = bad if bad else list(self.messages)
        return chosen[-count:]

    def describe_failure(self, function: str, status: int, t: float | None = None, step: int | None = None,
                         note: str = "") -> str:
        """Human-readable text for a failing call: instance, FMU file, function, status, time, last log messages."""
        where = ""
        if t is not None:
            where = f" at t={t!r} s" + (f" (step {step})" if step is not None else "")
        text = (f"component '{self.name}' ({self.model.path.name}): {function} "
                f"{note or 'returned ' + status_name(status)}{where}")
        messages = self.last_messages()
        if messages:
            text += "; FMU log: " + " | ".join(str(m) for m in messages)
        else:
            text += "; the FMU logged nothing"
        return text

    def check(self, status: int, function: str, t: float | None = None, step: int | None = None,
              extra: str = "") -> None:
        """Raise :class:`CosimError` if ``status`` is worse than fmi2Warning (and update the instance state)."""
        if status <= WARNING:
            return
        self.mark(status)
        text = self.describe_failure(function, status, t, step)
        if extra:
            text += f"; {extra}"
        raise CosimError(text, component=self.name, function=function, status=status, time=t, step=step,
                         messages=self.last_messages())


def close_all(instances: Iterable[Instance]) -> None:
    """Close instances; an FMU whose instance returned fmi2Fatal gets no further call on *any* of its instances
    (FMI 2.0 §2.1.3: fatal means the computations of all instances of that FMU are corrupted)."""
    instances = list(instances)
    poisoned = {inst.archive for inst in instances if inst.state == "fatal"}
    for inst in instances:
        if inst.archive in poisoned and inst.state != "freed":
            inst.state = "fatal"
        inst.close()
