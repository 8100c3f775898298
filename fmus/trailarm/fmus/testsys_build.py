"""Build the master-test FMUs of issue 20 (docs/master-algorithms.md): native C FMI 2.0 co-simulation units with a
known answer, for testing and benchmarking co-simulation masters.

* ``TsMass``: one body (mass ``m``) on a wall spring-damper (``k``, ``d``), with a coupling spring-damper (``kc``,
  ``dc``) to a body whose motion (``x_in``, ``v_in``) is an input, and an input force ``F_in``; outputs ``x``, ``v``
  and the coupling force ``F`` (direct feedthrough from ``x_in``, ``v_in``). Two instances make the two-mass
  oscillator cut at the coupling spring, as force-displacement or as displacement-displacement coupling.
* ``TsLoopGain``: ``y = a u + b sin(omega t + phase) + c`` (direct feedthrough): two instances in a ring are an
  algebraic loop with the closed-form solution ``y1 = (a1 s2 + s1) / (1 - a1 a2)``.

Both interpolate their inputs (``canInterpolateInputs``, ``fmi2SetRealInputDerivatives`` of order 1), accept any
communication step and save/restore their state (``canGetAndSetFMUstate``; ``rollback=False`` builds a variant
``<Name>NoRollback`` that declares and refuses it, for the masters' error paths). One C source
(``testsys/ts_fmu.c``) on the project's shared FMI 2.0 layer (``native/fmi2_common.c``), one variable table
(``testsys/ts_vars.h``), the same flags as the native controller (``-std=c99 -O2 -ffp-contract=off``).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
import uuid
from pathlib import Path

from lxml import etree

from .native_build import FMI2_COMMON, FMI2_HEADERS, NativeBuildError, compile_shared, fmi2_header_dir, pack_validated

HERE = Path(__file__).resolve().parent / "testsys"
SOURCE = HERE / "ts_fmu.c"
VARS = HERE / "ts_vars.h"
#: the files of an FMU's sources/ folder (the C files first)
FILES = (SOURCE, FMI2_COMMON[0], VARS, FMI2_COMMON[1])
#: model name -> (C macro selecting it, X-macro table in ts_vars.h, description)
MODELS = {
    "TsMass": ("TS_MODEL_MASS", "TS_MASS_VARIABLES",
               "One body on a wall spring-damper with a coupling spring-damper to an input body (master tests)"),
    "TsLoopGain": ("TS_MODEL_LOOP", "TS_LOOP_VARIABLES",
                   "Static feedthrough element y = a u + b sin(omega t + phase) + c (algebraic-loop master tests)"),
}
_UNIT_DIMS = {"kg": {"kg": "1"}, "N/m": {"kg": "1", "s": "-2"}, "N.s/m": {"kg": "1", "s": "-1"},
              "m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}, "N": {"kg": "1", "m": "1", "s": "-2"},
              "s": {"s": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "rad": {"rad": "1"}, "1": {}}


def variable_table(model: str) -> list[tuple[int, str, str, float, str, str]]:
    """``(vr, name, causality, start, unit, description)`` of ``model`` as ts_vars.h declares them."""
    text = VARS.read_text()
    macro = MODELS[model][1]
    m = re.search(rf"#define {macro}\(X\)(.*?)\n\n", text, re.S)
    if m is None:
        raise NativeBuildError(f"{VARS}: no table {macro}")
    rows = re.findall(r'X\((\d+), (\w+), (\w+), ([-+0-9.eE]+), "([^"]*)", "([^"]*)"\)', m.group(1))
    return [(int(vr), name, caus, float(start), unit, desc) for vr, name, caus, start, unit, desc in rows]


def _model_description(model: str, identifier: str, guid: str, rollback: bool) -> bytes:
    rows = variable_table(model)
    root = etree.Element("fmiModelDescription", fmiVersion="2.0", modelName=identifier, guid=guid,
                         description=MODELS[model][2], generationTool="trailarm testsys build (fmus/testsys_build.py)",
                         variableNamingConvention="flat", numberOfEventIndicators="0")
    flag = "true" if rollback else "false"
    cs = etree.SubElement(root, "CoSimulation", modelIdentifier=identifier, needsExecutionTool="false",
                          canHandleVariableCommunicationStepSize="true", canInterpolateInputs="true",
                          maxOutputDerivativeOrder="0", canRunAsynchronuously="false",
                          canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
                          canGetAndSetFMUstate=flag, canSerializeFMUstate=flag,
                          providesDirectionalDerivative="false")
    files = etree.SubElement(cs, "SourceFiles")
    for path in FILES:
        if path.suffix == ".c":
            etree.SubElement(files, "File", name=path.name)
    units = etree.SubElement(root, "UnitDefinitions")
    for unit in dict.fromkeys(r[4] for r in rows):
        u = etree.SubElement(units, "Unit", name=unit)
        etree.SubElement(u, "BaseUnit", **_UNIT_DIMS[unit])
    etree.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="10.0", stepSize="0.001")
    mv = etree.SubElement(root, "ModelVariables")
    for vr, name, caus, start, unit, desc in rows:
        attrs = {"name": name, "valueReference": str(vr), "description": desc, "causality": caus}
        if caus == "parameter":
            attrs["variability"] = "fixed"
        elif caus == "output":
            attrs["variability"] = "continuous"
            attrs["initial"] = "calculated"
        else:
            attrs["variability"] = "continuous"
        sv = etree.SubElement(mv, "ScalarVariable", **attrs)
        real = etree.SubElement(sv, "Real", unit=unit)
        if caus != "output":
            real.set("start", repr(start))
    ms = etree.SubElement(root, "ModelStructure")
    outs = etree.SubElement(ms, "Outputs")
    index = {name: i + 1 for i, (_, name, *_rest) in enumerate(rows)}
    inputs = [r[1] for r in rows if r[2] == "input"]
    init = etree.SubElement(ms, "InitialUnknowns")
    for _, name, caus, *_ in rows:
        if caus != "output":
            continue
        deps = _dependencies(model, name, inputs)
        etree.SubElement(outs, "Unknown", index=str(index[name]),
                         dependencies=" ".join(str(index[d]) for d in deps))
        etree.SubElement(init, "Unknown", index=str(index[name]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _dependencies(model: str, output: str, inputs: list[str]) -> list[str]:
    """The inputs an output depends on instantly (what ts_fmu.c computes)."""
    if model == "TsMass":
        return ["x_in", "v_in"] if output == "F" else []
    return list(inputs)


def build_test_fmu(model: str, out_dir: Path, rollback: bool = True, cc: str | None = None) -> Path:
    """Build and validate ``out_dir/<model>[NoRollback].fmu`` (linux64); returns its path."""

    if model not in MODELS:
        raise NativeBuildError(f"unknown test FMU {model!r} (known: {', '.join(MODELS)})")
    cc = cc or os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise NativeBuildError(f"no C compiler '{cc}' found; install one (Debian: apt-get install gcc) or set CC")
    identifier = model if rollback else f"{model}NoRollback"
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in FILES) + identifier.encode()).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "trailarm:" + identifier + ":" + digest)) + "}"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="trailarm_testsys_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        sources.mkdir(parents=True)
        for path in FILES:
            shutil.copy2(path, sources / path.name)
        hdr = fmi2_header_dir()
        for name in FMI2_HEADERS:
            shutil.copy2(hdr / name, sources / name)
        defines = [f"-D{MODELS[model][0]}", f'-DTS_NAME="{identifier}"', f'-DTS_GUID="{guid}"',
                   f"-DTS_ROLLBACK={int(rollback)}"]
        (sources / "ts_build.txt").write_text("compile with: cc -std=c99 -O2 -ffp-contract=off -shared -fPIC "
                                              + " ".join(f"'{d}'" for d in defines) + " ts_fmu.c fmi2_common.c -lm\n")
        (stage / "modelDescription.xml").write_bytes(_model_description(model, identifier, guid, rollback))
        c_files = [sources / p.name for p in FILES if p.suffix == ".c"]
        compile_shared(c_files, sources, stage / "binaries" / "linux64" / f"{identifier}.so", cc, extra=defines)
        dest = pack_validated(stage, Path(tmp), out_dir, identifier)
    return dest


def build_test_fmus(out_dir: Path, rollback: bool = True, cc: str | None = None) -> dict[str, Path]:
    """Every master-test FMU into ``out_dir``: model name -> path."""
    return {model: build_test_fmu(model, out_dir, rollback, cc) for model in MODELS}


__all__ = ["MODELS", "build_test_fmu", "build_test_fmus", "variable_table"]
