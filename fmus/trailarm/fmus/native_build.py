"""Build ``AlqControllerNative.fmu``: the ALQ channel in C (``controller/native``) behind the project's FMI 2.0 CS
wrapper (``fmus/native``), compiled with the system C compiler, and with MinGW-w64 for win64 when it is installed.

The FMU carries the modelDescription of ``AlqController.fmu`` (same variables, value references, units,
descriptions, start values and structure), with its own model identifier, a GUID derived from the sources, and
``<SourceFiles>``; ``sources/`` holds every C file and header needed to compile it on another platform
(``cc -c sources/*.c``). The FMI 2.0 platform headers are copied from the installed fmpy package (2-clause BSD,
Modelica Association; their licence text is in the headers) -- they are not kept in this repository.

Compiler flags: ``-std=c99 -O2 -ffp-contract=off`` and no ``-ffast-math``: the C code performs the floating-point
operations of the Python reference in the same order, and contraction into FMAs would change the bits
(docs/controller-fmu.md, "Keeping C and Python in step").
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path

from lxml import etree

from ..errors import TrailarmError

HERE = Path(__file__).resolve().parent
NATIVE_WRAPPER = HERE / "native"
#: the FMI 2.0 layer every C FMU wrapper of the project is compiled with (fmus/native/fmi2_common.h says what it does)
FMI2_COMMON = (NATIVE_WRAPPER / "fmi2_common.c", NATIVE_WRAPPER / "fmi2_common.h")
NAME = "AlqControllerNative"
REFERENCE = "AlqController"
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra")
MINGW = "x86_64-w64-mingw32-gcc"
#: set to 1 to make a missing MinGW-w64 an error (``make fmus-win64``)
REQUIRE_WIN64_ENV = "TRAILARM_REQUIRE_WIN64"


class NativeBuildError(TrailarmError, RuntimeError):
    """The native FMU could not be built or did not validate."""


def controller_sources() -> Path:
    """Folder of the C port of the controller (``controller/native``)."""
    import trailarm.controller

    return Path(trailarm.controller.__file__).resolve().parent / "native"


def fmi2_header_dir() -> Path:
    """Folder of the FMI 2.0 headers shipped with fmpy."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    missing = [h for h in FMI2_HEADERS if not (path / h).is_file()]
    if missing:
        raise NativeBuildError(f"the FMI 2.0 headers {missing} are not in {path}; reinstall fmpy (pip install fmpy)")
    return path


def variable_table() -> list[tuple[int, str, str, str]]:
    """``(value reference, name, type, causality)`` of every variable the C wrapper implements (alq_fmu_vars.h)."""
    text = (NATIVE_WRAPPER / "alq_fmu_vars.h").read_text()
    rows = re.findall(r"X\((\d+), (\w+), (\w+), (\w+)\)", text)
    return [(int(vr), name, typ, caus) for vr, name, typ, caus in rows]


def range_table() -> dict[str, tuple[float, float]]:
    """``name -> (min, max)`` of the C wrapper's declared ranges (``ALQ_FMU_RANGES`` in alq_fmu_vars.h)."""
    text = (NATIVE_WRAPPER / "alq_fmu_vars.h").read_text()
    rows = re.findall(r"R\((\w+), (?:real|integer), ([-\w.+]+), ([-\w.+]+)\)", text)

    def num(s: str) -> float:
        return float("inf") if s == "HUGE_VAL" else float(s)

    return {name: (num(lo), num(hi)) for name, lo, hi in rows}


def _source_digest(files: list[Path]) -> str:
    h = hashlib.sha256()
    for f in sorted(files, key=lambda p: p.name):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def stage_sources(dest: Path, guid: str = "{00000000-0000-0000-0000-000000000000}") -> list[Path]:
    """Copy every C source and header of the FMU into ``dest`` (plus ``alq_fmu_guid.h``); return the ``.c`` files."""
    dest.mkdir(parents=True, exist_ok=True)
    for src in [*sorted(controller_sources().glob("*.[ch]")), *sorted(NATIVE_WRAPPER.glob("*.[ch]"))]:
        shutil.copy2(src, dest / src.name)
    hdr = fmi2_header_dir()
    for name in FMI2_HEADERS:
        shutil.copy2(hdr / name, dest / name)
    (dest / "alq_fmu_guid.h").write_text(
        "/* GUID of this build of AlqControllerNative.fmu (written by trailarm build; must equal the guid of\n"
        " * modelDescription.xml). */\n"
        f'#define ALQ_FMU_GUID "{guid}"\n'
    )
    return sorted(dest.glob("*.c"))


def source_files() -> list[Path]:
    """The repository's C sources and headers of the FMU (for the GUID and the sources/ folder)."""
    return [*sorted(controller_sources().glob("*.[ch]")), *sorted(NATIVE_WRAPPER.glob("*.[ch]"))]


def compile_shared(sources: list[Path], include: Path, out: Path, compiler: str = "cc",
                   windows: bool = False, extra: list[str] | None = None) -> None:
    """Compile ``sources`` into the shared library ``out`` (raises :class:`NativeBuildError` with the compiler log)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [compiler, *CFLAGS, "-shared", f"-I{include}", *map(str, sources), "-o", str(out)]
    cmd += ["-static-libgcc"] if windows else ["-fPIC", "-fvisibility=hidden", "-lm"]
    cmd += list(extra or [])
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise NativeBuildError(f"compiling {out.name} failed ({' '.join(cmd)}):\n{proc.stderr.strip()[-3000:]}")


def _native_model_description(reference_md: bytes, guid: str, c_files: list[str]) -> bytes:
    """The modelDescription of AlqController.fmu re-labelled for the native build (variables untouched)."""
    root = etree.fromstring(reference_md)
    table = variable_table()
    svs = root.find("ModelVariables").findall("ScalarVariable")
    got = [(int(sv.get("valueReference")), sv.get("name"), sv[0].tag, sv.get("causality")) for sv in svs]
    if got != table:
        diff = sorted(set(got) ^ set(table))
        raise NativeBuildError(
            f"the variables of {REFERENCE}.fmu and fmus/native/alq_fmu_vars.h differ: {diff[:6]}; update the C table "
            "(and the wrapper) when fmus/faces/alq_controller.py changes"
        )
    declared = {}
    for sv in svs:
        lo, hi = sv[0].get("min"), sv[0].get("max")
        if lo is not None or hi is not None:
            declared[sv.get("name")] = (float(lo) if lo is not None else float("-inf"),
                                        float(hi) if hi is not None else float("inf"))
    if declared != range_table():
        raise NativeBuildError(
            f"the declared ranges of {REFERENCE}.fmu {declared} and ALQ_FMU_RANGES in fmus/native/alq_fmu_vars.h "
            f"{range_table()} differ; update the C table when fmus/slaves/AlqController.py changes")
    root.set("modelName", NAME)
    root.set("guid", guid)
    root.set("generationTool", "trailarm native build (C99, fmus/native_build.py)")
    root.attrib.pop("generationDateAndTime", None)
    root.set("description", "Native C build of the ALQ controller (no Python needed). " + root.get("description", ""))
    cs = root.find("CoSimulation")
    cs.set("modelIdentifier", NAME)
    cs.set("canNotUseMemoryManagementFunctions", "true")
    cs.set("canGetAndSetFMUstate", "true")
    cs.set("canSerializeFMUstate", "true")
    cs.set("needsExecutionTool", "false")
    for old in cs.findall("SourceFiles"):
        cs.remove(old)
    files = etree.SubElement(cs, "SourceFiles")
    for name in c_files:
        etree.SubElement(files, "File", name=name)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _reference_model_description(reference: Path) -> bytes:
    if not Path(reference).is_file():
        raise NativeBuildError(f"{reference} does not exist: the native FMU copies the modelDescription of "
                               f"{REFERENCE}.fmu, build that first (trailarm build)")
    with zipfile.ZipFile(reference) as zf:
        return zf.read("modelDescription.xml")


def build_native_fmu(out_dir: Path, reference: Path | None = None, log=print, cc: str | None = None) -> Path:
    """Build and validate ``out_dir/AlqControllerNative.fmu`` (linux64 always, win64 when MinGW-w64 is present).

    Parameters
    ----------
    out_dir : destination folder.
    reference : the built ``AlqController.fmu`` whose modelDescription is copied (default ``out_dir`` /
        ``AlqController.fmu``).
    log : progress/notice printer.
    cc : C compiler for linux64 (default ``$CC`` or ``cc``).
    """

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cc = cc or os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise NativeBuildError(f"no C compiler '{cc}' found; install one (Debian: apt-get install gcc) or set CC")
    reference_md = _reference_model_description(reference or out_dir / f"{REFERENCE}.fmu")
    digest = hashlib.sha256(_source_digest(source_files()).encode() + reference_md.split(b"<ModelVariables>")[-1])
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "trailarm:" + NAME + ":" + digest.hexdigest())) + "}"
    with tempfile.TemporaryDirectory(prefix="trailarm_native_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        c_files = stage_sources(sources, guid)
        (stage / "modelDescription.xml").write_bytes(
            _native_model_description(reference_md, guid, [f.name for f in c_files])
        )
        compile_binaries(c_files, sources, stage, NAME, cc, log)
        dest = pack_validated(stage, Path(tmp), out_dir, NAME)
    return dest


def compile_binaries(c_files: list[Path], include: Path, stage: Path, name: str, cc: str, log=print) -> None:
    """``binaries/linux64/<name>.so`` with ``cc``; ``binaries/win64/<name>.dll`` with MinGW-w64 when installed
    (required when TRAILARM_REQUIRE_WIN64=1, else a note). Shared by every native FMU build."""
    compile_shared(c_files, include, stage / "binaries" / "linux64" / f"{name}.so", cc)
    mingw = shutil.which(MINGW)
    if mingw:
        compile_shared(c_files, include, stage / "binaries" / "win64" / f"{name}.dll", mingw, windows=True)
    elif os.environ.get(REQUIRE_WIN64_ENV) == "1":
        raise NativeBuildError(f"{MINGW} not found; install MinGW-w64 "
                               "(Debian: apt-get install gcc-mingw-w64-x86-64)")
    else:
        log(f"note: {MINGW} not found, {name}.fmu has no win64 binary (sources/ included; "
            "apt-get install gcc-mingw-w64-x86-64 adds it)")


def pack_validated(stage: Path, tmp: Path, out_dir: Path, name: str) -> Path:
    """Zip ``stage`` into ``<name>.fmu``, refuse it unless ``fmpy validate`` finds no problem, and put it into
    ``out_dir`` atomically (a ``.partial`` renamed over the destination). Shared by every native FMU build."""
    from fmpy.validation import validate_fmu

    fmu_tmp = tmp / f"{name}.fmu"
    with zipfile.ZipFile(fmu_tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(stage.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(stage).as_posix())
    problems = validate_fmu(str(fmu_tmp))
    if problems:
        raise NativeBuildError(f"{name}.fmu does not validate:\n  " + "\n  ".join(problems))
    dest = out_dir / f"{name}.fmu"
    partial = out_dir / f".{name}.fmu.partial"
    shutil.copy2(fmu_tmp, partial)
    os.replace(partial, dest)
    return dest


__all__ = ["FMI2_COMMON", "NativeBuildError", "build_native_fmu", "compile_binaries", "compile_shared",
           "pack_validated", "stage_sources", "variable_table"]
