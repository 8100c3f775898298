"""Build the native plant FMUs: ``QuarterCarNative.fmu`` (the quarter car in C, ``plant/native``) behind the project's
FMI 2.0 CS plant wrapper (``fmus/native/plant``), compiled like ``AlqControllerNative.fmu`` (fmus/native_build.py:
``-std=c99 -O2 -ffp-contract=off``, linux64 always, win64 when MinGW-w64 is installed, ``sources/`` always).

The FMU carries the modelDescription of its pythonfmu twin (``QuarterCar.fmu``: same variables, value references,
units, descriptions, start values and structure), with its own model identifier, a GUID derived from the sources and
``<SourceFiles>``. The build refuses a wrapper whose variable table (``qc_fmu_vars.h``) differs from the twin's.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from trailarm.fmus.native_build import (
    FMI2_COMMON,
    FMI2_HEADERS,
    NativeBuildError,
    compile_binaries,
    fmi2_header_dir,
    pack_validated,
)

HERE = Path(__file__).resolve().parent
PLANT_WRAPPER = HERE / "native" / "plant"


@dataclass(frozen=True)
class NativePlant:
    """One native plant FMU: its name, pythonfmu twin, wrapper sources and variable table."""

    name: str
    reference: str
    wrapper: tuple[str, ...]  # files in fmus/native/plant
    vars_header: str
    macro: str
    guid_header: str
    guid_macro: str
    description: str


NATIVE_PLANTS: dict[str, NativePlant] = {
    "QuarterCarNative": NativePlant(
        name="QuarterCarNative", reference="QuarterCar", wrapper=("qc_fmu.c", "qc_fmu_vars.h"),
        vars_header="qc_fmu_vars.h", macro="QC_FMU_VARIABLES", guid_header="qc_fmu_guid.h", guid_macro="QC_FMU_GUID",
        description="Native C build of the quarter car (no Python needed). "),
    "VehicleNative": NativePlant(
        name="VehicleNative", reference="Vehicle", wrapper=("vh_fmu.c", "vh_fmu_vars.h"),
        vars_header="vh_fmu_vars.h", macro="VH_FMU_VARIABLES", guid_header="vh_fmu_guid.h", guid_macro="VH_FMU_GUID",
        description="Native C build of the 9-DOF vehicle (no Python needed). "),
}


def plant_sources() -> Path:
    """Folder of the C port of the plant models (``plant/native``)."""
    import trailarm.plant

    return Path(trailarm.plant.__file__).resolve().parent / "native"


def source_files(spec: NativePlant) -> list[Path]:
    """The repository's C sources and headers of the FMU (for the GUID and the sources/ folder): the plant port, the
    shared FMI layer (``fmus/native/fmi2_common``) and the plant's wrapper."""
    return [*sorted(plant_sources().glob("*.[ch]")), *FMI2_COMMON, *(PLANT_WRAPPER / f for f in spec.wrapper)]


def variable_table(spec: NativePlant) -> list[tuple[int, str, str, str]]:
    """``(value reference, name, type, causality)`` of every variable the C wrapper implements."""
    text = (PLANT_WRAPPER / spec.vars_header).read_text()
    rows = re.findall(r"X\((\d+), (\w+), (\w+), (\w+), ", text)
    return [(int(vr), name, typ, caus) for vr, name, typ, caus in rows]


def _digest(files: list[Path]) -> str:
    h = hashlib.sha256()
    for f in sorted(files, key=lambda p: p.name):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def stage_sources(spec: NativePlant, dest: Path, guid: str) -> list[Path]:
    """Copy every C source and header of the FMU into ``dest`` (plus the GUID header); return the ``.c`` files."""
    dest.mkdir(parents=True, exist_ok=True)
    for src in source_files(spec):
        shutil.copy2(src, dest / src.name)
    hdr = fmi2_header_dir()
    for name in FMI2_HEADERS:
        shutil.copy2(hdr / name, dest / name)
    (dest / spec.guid_header).write_text(
        f"/* GUID of this build of {spec.name}.fmu (written by trailarm build; must equal the guid of\n"
        " * modelDescription.xml). */\n"
        f'#define {spec.guid_macro} "{guid}"\n'
    )
    return sorted(dest.glob("*.c"))


def native_model_description(reference_md: bytes, guid: str, c_files: list[str], spec: NativePlant) -> bytes:
    """The modelDescription of the pythonfmu twin re-labelled for the native build (variables untouched)."""
    root = etree.fromstring(reference_md)
    table = variable_table(spec)
    svs = root.find("ModelVariables").findall("ScalarVariable")
    got = [(int(sv.get("valueReference")), sv.get("name"), sv[0].tag, sv.get("causality")) for sv in svs]
    if got != table:
        diff = sorted(set(got) ^ set(table))
        raise NativeBuildError(
            f"the variables of {spec.reference}.fmu and fmus/native/plant/{spec.vars_header} differ: {diff[:6]}; "
            f"update the C table (and the wrapper) when the {spec.reference} face (trailarm.fmus.faces) changes"
        )
    root.set("modelName", spec.name)
    root.set("guid", guid)
    root.set("generationTool", "trailarm native build (C99, fmus/native_plant_build.py)")
    root.attrib.pop("generationDateAndTime", None)
    root.set("description", spec.description + root.get("description", ""))
    cs = root.find("CoSimulation")
    cs.set("modelIdentifier", spec.name)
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


def _reference_md(path: Path, spec: NativePlant) -> bytes:
    if not Path(path).is_file():
        raise NativeBuildError(f"{path} does not exist: {spec.name}.fmu copies the modelDescription of "
                               f"{spec.reference}.fmu, build that first (trailarm build)")
    with zipfile.ZipFile(path) as zf:
        return zf.read("modelDescription.xml")


def build_native_plant_fmu(name: str, out_dir: Path, reference: Path | None = None, log=print,
                           cc: str | None = None) -> Path:
    """Build and validate ``out_dir/<name>.fmu`` (:data:`NATIVE_PLANTS`); ``reference`` = the built twin FMU
    (default ``out_dir/<twin>.fmu``)."""

    spec = NATIVE_PLANTS[name]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cc = cc or os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise NativeBuildError(f"no C compiler '{cc}' found; install one (Debian: apt-get install gcc) or set CC")
    reference_md = _reference_md(reference or out_dir / f"{spec.reference}.fmu", spec)
    digest = hashlib.sha256(_digest(source_files(spec)).encode() + reference_md.split(b"<ModelVariables>")[-1])
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "trailarm:" + name + ":" + digest.hexdigest())) + "}"
    with tempfile.TemporaryDirectory(prefix="trailarm_native_plant_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        c_files = stage_sources(spec, sources, guid)
        md = native_model_description(reference_md, guid, [f.name for f in c_files], spec)
        (stage / "modelDescription.xml").write_bytes(md)
        compile_binaries(c_files, sources, stage, name, cc, log)
        dest = pack_validated(stage, Path(tmp), out_dir, name)
    return dest


__all__ = ["NATIVE_PLANTS", "NativePlant", "build_native_plant_fmu", "variable_table"]
