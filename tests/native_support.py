"""Back-to-back support for the native controller FMU (tests/test_native_*.py): drive ``AlqControllerNative.fmu``
(loaded in-process through FMPy -- a native FMU needs no fresh process) and the Python reference ``AlqChannel`` on
the same input sequences, and compare every output."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tests.isolated import project_fmu

#: inputs of the FMU, in the order NativeController.step takes them
INPUTS = ("arm_angle", "acc_vertical", "tau_applied", "body_velocity", "arm_rate")
#: outputs compared back to back (every output of the FMU)
OUTPUTS = ("tau_cmd", "reference", "theta_hat_b0", "theta_hat_a1", "theta_hat_a0", "lq_gain_1", "lq_gain_2",
           "lq_gain_3", "estimation_error", "theta_hat_b1", "theta_hat_b2", "theta_hat_b3", "theta_hat_a2",
           "theta_hat_a3", "lq_gain_4", "lq_gain_5", "supervisor_active", "supervisor_trips")


class NativeController:
    """One instance of AlqControllerNative.fmu, parameterised with AlqController FMU parameter values."""

    def __init__(self, values: dict[str, Any] | None = None, name: str = "ctrl", logger=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        path = project_fmu("AlqControllerNative")
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        kw = {"callbacks": logger} if logger is not None else {}
        self.slave.instantiate(**kw)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for key, value in (values or {}).items():
            self.set(key, value)
        self._in = [self.vr[n] for n in INPUTS]
        self._out = [self.vr[n] for n in OUTPUTS]
        self.t = 0.0
        self.n = 0

    def set(self, name: str, value: Any) -> None:
        kind = self.vars[name].type
        s = self.slave
        {"Real": lambda: s.setReal([self.vr[name]], [float(value)]),
         "Integer": lambda: s.setInteger([self.vr[name]], [int(value)]),
         "Boolean": lambda: s.setBoolean([self.vr[name]], [bool(value)]),
         "String": lambda: s.setString([self.vr[name]], [str(value)])}[kind]()

    def initialize(self, arm_angle: float) -> None:
        self.slave.setReal([self.vr["arm_angle"]], [float(arm_angle)])
        self.slave.exitInitializationMode()

    def step(self, y: float, acc: float, tau: float, body_velocity: float = 0.0, arm_rate: float = 0.0) -> list[float]:
        self.slave.setReal(self._in, [y, acc, tau, body_velocity, arm_rate])
        self.slave.doStep(self.n * 1e-3, 1e-3)
        self.n += 1
        return self.slave.getReal(self._out)

    def outputs(self) -> list[float]:
        return self.slave.getReal(self._out)

    def free(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def python_outputs(ch) -> list[float]:
    """The FMU outputs of a Python channel (the face's mapping: theta_hat_<name> by coefficient, 0 if unused)."""
    p = ch.params
    names = [f"b{i}" for i in range(p.m, -1, -1)] + [f"a{j}" for j in range(p.n - 1, -1, -1)]
    th = dict(zip(names, map(float, ch.theta_hat), strict=True))
    k = list(map(float, ch.lq_gain)) + [0.0] * (5 - len(ch.lq_gain))
    vals = {"tau_cmd": ch.tau_cmd, "reference": ch.reference, "estimation_error": ch.estimation_error,
            **{f"theta_hat_{x}": th.get(x, 0.0) for x in ("b0", "b1", "b2", "b3", "a0", "a1", "a2", "a3")},
            **{f"lq_gain_{i + 1}": k[i] for i in range(5)},
            "supervisor_active": 1.0 if ch.supervisor_active else 0.0, "supervisor_trips": float(ch.supervisor_trips)}
    return [vals[name] for name in OUTPUTS]


def replay(values: dict[str, Any], y: np.ndarray, acc: np.ndarray, tau: np.ndarray, vel: np.ndarray | None = None,
           rate: np.ndarray | None = None, instrument=None) -> tuple[np.ndarray, np.ndarray]:
    """(native, python) outputs, shape (len(y), len(OUTPUTS)), for the controller inputs y, acc, tau (tau is used
    only if ``use_measured_torque``) and body velocity / arm rate (default 0; read in mode skyhook only).
    ``instrument(channel)`` is called with the Python channel before the run (tests count what it does)."""
    from trailarm.controller.channel import AlqChannel
    from trailarm.study.inprocess import alq_params

    measured = bool(values.get("use_measured_torque", False))
    ch = AlqChannel(alq_params(values))
    ch.reset(float(y[0]))
    if instrument is not None:
        instrument(ch)
    vel = np.zeros(len(y)) if vel is None else vel
    rate = np.zeros(len(y)) if rate is None else rate
    nat = NativeController(values)
    nat.initialize(float(y[0]))
    n = len(y)
    a, b = np.empty((n, len(OUTPUTS))), np.empty((n, len(OUTPUTS)))
    try:
        for k in range(n):
            yk, ak, tk, vk, wk = float(y[k]), float(acc[k]), float(tau[k]), float(vel[k]), float(rate[k])
            a[k] = nat.step(yk, ak, tk, vk, wk)
            ch.step(yk, ak, tk if measured else math.nan, body_velocity=vk, arm_rate=wk)
            b[k] = python_outputs(ch)
    finally:
        nat.free()
    return a, b


def relative_errors(native: np.ndarray, python: np.ndarray) -> dict[str, float]:
    """Output name -> max |native - python| / max |python| (0 where the signal is identically 0 in both)."""
    out = {}
    for j, name in enumerate(OUTPUTS):
        peak = float(np.max(np.abs(python[:, j])))
        err = float(np.max(np.abs(native[:, j] - python[:, j])))
        out[name] = err / peak if peak > 0 else err
    return out


#: FMPy's logger proxy forwards every FMU's messages to ONE process-wide Python function (the last one registered,
#: fmi-notes §1.6). A capturing logger must therefore outlive its test: if it were freed, the next in-process FMU
#: that logs through FMPy's default callbacks (e.g. the native plants' envelope warnings) would call freed memory
#: (seen: a segfault in tests/test_native_plant.py after these tests). Kept here for the life of the process.
_KEEP_ALIVE: list = []


def capturing_logger(msgs):
    from ctypes import byref

    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )
    from fmpy.logging import addLoggerProxy

    cb = fmi2CallbackFunctions()
    capture = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: msgs.append((status, msg.decode())))
    cb.logger = capture
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    _KEEP_ALIVE.append((cb, capture))  # the proxy replaced cb.logger: keep the Python function itself too
    return cb


def assert_native_refuses(values: dict[str, Any], want: str) -> None:
    """AlqControllerNative with the parameter ``values`` fails fmi2ExitInitializationMode (fmi2Error) and logs a
    message containing ``want`` (the text of the Python refusal: the two FMUs refuse in the same words)."""
    msgs: list = []
    nat = NativeController(values, logger=capturing_logger(msgs))
    try:
        assert nat.slave.dll.fmi2ExitInitializationMode(nat.slave.component) == 3
    finally:
        nat.slave.freeInstance()
    assert any(want in m for _, m in msgs), (want, msgs)


def assert_bitwise(values: dict[str, Any], y, acc, tau, label: str, vel=None, rate=None) -> np.ndarray:
    """:func:`replay` the inputs through the native and the Python channel; every output equal on every step.
    Returns the Python outputs."""
    nat, py = replay(values, y, acc, tau, vel, rate)
    differing = np.nonzero(np.any(nat != py, axis=1))[0]
    assert len(differing) == 0, f"{label}: native and Python differ at {len(differing)} steps, first {differing[0]}"
    return py
