"""Test systems for co-simulation masters, with their exact solutions (issue 20, docs/master-algorithms.md).

* ``twomass_fd`` -- the two-mass oscillator cut at the coupling spring, **force-displacement** coupling: ``body1``
  (m1 on the wall spring-damper k1, d1; force input) and ``body2`` (m2 with the coupling spring-damper kc, dc; gets
  x1, v1, returns the coupling force F, a direct-feedthrough output);
* ``twomass_dd`` -- the same oscillator, **displacement-displacement** coupling: each body carries the coupling
  spring-damper and gets the other's displacement and velocity (no feedthrough, both directions delayed under
  Jacobi);
* ``algebraic_loop`` -- two ``TsLoopGain`` elements in a ring, ``y1 = a1 y2 + s1(t)``, ``y2 = a2 y1 + s2(t)``: an
  algebraic loop whose solution is ``y1 = (a1 s2 + s1) / (1 - a1 a2)``.

The exact solutions: the linear ODE of the uncut oscillator
``m1 x1'' = -k1 x1 - d1 x1' + kc (x2 - x1) + dc (x2' - x1')``, ``m2 x2'' = -kc (x2 - x1) - dc (x2' - x1')`` by
eigendecomposition (``x(t) = V exp(L t) V^-1 x(0)``), the loop in closed form. The FMUs are the native C
``TsMass`` / ``TsLoopGain`` (:mod:`trailarm.fmus.testsys_build`), each instance parameterised by SSD bindings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trailarm.study.errors import UsageError

#: oscillator parameters (SI): masses [kg], stiffnesses [N/m], damping [N.s/m], initial displacement of body 1 [m]
OSCILLATOR = {"m1": 1.0, "k1": 4.0, "d1": 0.1, "m2": 0.5, "kc": 10.0, "dc": 0.2, "x10": 0.1}
#: loop parameters: gains and the sine sources s_i = b_i sin(omega_i t + phase_i) + c_i
LOOP = {"a1": 0.8, "a2": -0.9, "b1": 1.0, "omega1": 2 * math.pi, "phase1": 0.0, "c1": 0.1,
        "b2": 0.5, "omega2": 3.0, "phase2": math.pi / 2, "c2": -0.2}
STOP_TIME = 5.0
NAMES = ("twomass_fd", "twomass_dd", "algebraic_loop")


@dataclass
class TestSystem:
    """What a master benchmark needs to know of one test system."""

    name: str
    description: str
    signals: list[str] = field(default_factory=list)  # the signals compared with the exact solution
    has_loop: bool = False


SYSTEMS = {
    "twomass_fd": TestSystem("twomass_fd", "two-mass oscillator, force-displacement coupling",
                             ["body1.x", "body1.v", "body2.x", "body2.v"]),
    "twomass_dd": TestSystem("twomass_dd", "two-mass oscillator, displacement-displacement coupling",
                             ["body1.x", "body1.v", "body2.x", "body2.v"]),
    "algebraic_loop": TestSystem("algebraic_loop", "two feedthrough gains in a ring (algebraic loop)",
                                 ["g1.y", "g2.y"], has_loop=True),
}


def oscillator_matrix(p: dict[str, float] | None = None) -> np.ndarray:
    """The 4x4 system matrix of state (x1, v1, x2, v2)."""
    p = {**OSCILLATOR, **(p or {})}
    m1, k1, d1, m2, kc, dc = (p[k] for k in ("m1", "k1", "d1", "m2", "kc", "dc"))
    return np.array([[0.0, 1.0, 0.0, 0.0],
                     [-(k1 + kc) / m1, -(d1 + dc) / m1, kc / m1, dc / m1],
                     [0.0, 0.0, 0.0, 1.0],
                     [kc / m2, dc / m2, -kc / m2, -dc / m2]])


def exact_oscillator(t: np.ndarray, p: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """``body1.x, body1.v, body2.x, body2.v`` of the uncut oscillator at times ``t`` (x1(0) = x10, rest 0)."""
    p = {**OSCILLATOR, **(p or {})}
    a = oscillator_matrix(p)
    lam, vec = np.linalg.eig(a)
    coef = np.linalg.solve(vec, np.array([p["x10"], 0.0, 0.0, 0.0]))
    t = np.asarray(t, dtype=float)
    states = np.real((vec[None, :, :] * (np.exp(np.outer(t, lam)) * coef)[:, None, :]).sum(axis=2))
    return {"body1.x": states[:, 0], "body1.v": states[:, 1], "body2.x": states[:, 2], "body2.v": states[:, 3]}


def exact_loop(t: np.ndarray, p: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """``g1.y, g2.y`` of the algebraic loop at times ``t``."""
    p = {**LOOP, **(p or {})}
    t = np.asarray(t, dtype=float)
    s1 = p["b1"] * np.sin(p["omega1"] * t + p["phase1"]) + p["c1"]
    s2 = p["b2"] * np.sin(p["omega2"] * t + p["phase2"]) + p["c2"]
    y1 = (p["a1"] * s2 + s1) / (1.0 - p["a1"] * p["a2"])
    return {"g1.y": y1, "g2.y": p["a2"] * y1 + s2}


def exact(name: str, t: np.ndarray) -> dict[str, np.ndarray]:
    """The exact solution of test system ``name`` at ``t``."""
    if name == "algebraic_loop":
        return exact_loop(t)
    if name in ("twomass_fd", "twomass_dd"):
        return exact_oscillator(t)
    raise UsageError(f"no test system {name!r} (known: {', '.join(NAMES)})")


def _system(name: str, fmus: dict[str, Path], step: float):
    from trailarm.cosim.fmi import read_model
    from trailarm.cosim.ssp import Component, Connection, Connector, ParameterBinding, ParameterValue, System

    def real(values: dict[str, float]) -> list[ParameterBinding]:
        return [ParameterBinding({k: ParameterValue(float(v), "Real") for k, v in values.items()})]

    o, lp = OSCILLATOR, LOOP
    if name == "twomass_fd":
        comps = {"body1": ("TsMass", {"m": o["m1"], "k": o["k1"], "d": o["d1"], "x0": o["x10"]}),
                 "body2": ("TsMass", {"m": o["m2"], "kc": o["kc"], "dc": o["dc"]})}
        conns = ["body2.F -> body1.F_in", "body1.x -> body2.x_in", "body1.v -> body2.v_in"]
        outputs = {"body1": ["x", "v"], "body2": ["x", "v"]}
    elif name == "twomass_dd":
        comps = {"body1": ("TsMass", {"m": o["m1"], "k": o["k1"], "d": o["d1"], "kc": o["kc"], "dc": o["dc"],
                                      "x0": o["x10"]}),
                 "body2": ("TsMass", {"m": o["m2"], "kc": o["kc"], "dc": o["dc"]})}
        conns = ["body2.x -> body1.x_in", "body2.v -> body1.v_in", "body1.x -> body2.x_in", "body1.v -> body2.v_in"]
        outputs = {"body1": ["x", "v"], "body2": ["x", "v"]}
    elif name == "algebraic_loop":
        comps = {f"g{i}": ("TsLoopGain", {"a": lp[f"a{i}"], "b": lp[f"b{i}"], "omega": lp[f"omega{i}"],
                                          "phase": lp[f"phase{i}"], "c": lp[f"c{i}"]}) for i in (1, 2)}
        conns = ["g1.y -> g2.u", "g2.y -> g1.u"]
        outputs = {"g1": ["y"], "g2": ["y"]}
    else:
        raise UsageError(f"no test system {name!r} (known: {', '.join(NAMES)})")
    system = System(name=name, step_size=step, stop_time=STOP_TIME,
                    description=SYSTEMS[name].description + " (issue 20 master test system; exact solution in "
                                                            "trailarm.study.testsystems)")
    parsed = []
    for c in conns:
        start, end = (s.strip() for s in c.split("->"))
        (se, sc), (ee, ec) = start.split(".", 1), end.split(".", 1)
        parsed.append(Connection(se, sc, ee, ec))
    for cname, (fmu, params) in comps.items():
        model = read_model(fmus[fmu])
        used = [c.start_connector for c in parsed if c.start_element == cname] + \
            [c.end_connector for c in parsed if c.end_element == cname] + outputs[cname]
        connectors = {}
        for var_name in dict.fromkeys(used):
            var = model.variables[var_name]
            connectors[var_name] = Connector(var_name, var.causality, var.type, var.unit)
        system.components[cname] = Component(cname, f"resources/{fmu}.fmu", connectors=connectors,
                                             bindings=real(params))
    system.connections = parsed
    return system


def write_test_ssp(name: str, fmus: dict[str, Path], out: Path, step: float = 1e-3) -> Path:
    """Write the SSP of test system ``name`` (its FMUs embedded) to ``out``."""
    from trailarm.cosim.ssp import write_ssp

    system = _system(name, fmus, step)
    files = {f"resources/{fmu}.fmu": fmus[fmu] for fmu in {c.source.split('/')[-1][:-4]
                                                           for c in system.components.values()}}
    return write_ssp(Path(out), system, files)


def build_test_systems(fmu_dir: Path, ssp_dir: Path, log=print) -> dict[str, Path]:
    """Build the test FMUs into ``fmu_dir`` and the three test SSPs into ``ssp_dir``; name -> SSP path."""
    from fmpy.ssp.ssd import read_ssd

    from trailarm.fmus.testsys_build import build_test_fmus

    fmus = build_test_fmus(Path(fmu_dir))
    for path in fmus.values():
        log(f"built and validated {path}")
    out = {}
    Path(ssp_dir).mkdir(parents=True, exist_ok=True)
    for name in NAMES:
        out[name] = write_test_ssp(name, fmus, Path(ssp_dir) / f"{name}.ssp")
        read_ssd(str(out[name]))  # fmpy's (XSD-validating) reader accepts it
        log(f"packed and validated {out[name]}")
    return out


__all__ = ["LOOP", "NAMES", "OSCILLATOR", "STOP_TIME", "SYSTEMS", "TestSystem", "build_test_systems", "exact",
           "exact_loop", "exact_oscillator", "oscillator_matrix", "write_test_ssp"]
