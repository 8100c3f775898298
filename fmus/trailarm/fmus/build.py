"""Build pythonfmu FMUs from the FMU faces (:mod:`trailarm.fmus.faces`) and check them with ``fmpy validate``.

A face is an ordinary module of the ``trailarm`` package that imports the layer and the models relatively
(``from ..layer import TrailarmSlave``, ``from ...plant.vehicle import Vehicle``). Every FMU gets its own copy of the
part of the package the face needs, under a unique name ``<Name>_impl`` that mirrors the package
(``<Name>_impl/fmus/faces/vehicle.py``, ``<Name>_impl/plant/vehicle.py``, ``<Name>_impl/constants.py``, ...): the
modules the face reaches through its relative imports, found by reading them (:func:`bundle_modules`). All pythonfmu
FMUs of a process share one interpreter and one ``sys.modules`` (fmi-notes §1.3), so the unique names keep two FMUs
-- or an FMU and the master process that imported ``trailarm.plant`` itself -- from running each other's code.

The script pythonfmu packs is generated (:func:`face_script`): one import of the face from the bundle and the class
definition pythonfmu looks for (its builder and its C++ loader take the deepest ``Fmi2Slave`` subclass the script
defines; the generated one subclasses the face and adds nothing).

The FMU is written to a temporary file next to the destination and renamed only after ``fmpy validate`` found no
problems, so a failed build never leaves a half-written or invalid ``.fmu`` behind.
"""

from __future__ import annotations

import ast
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterable
from pathlib import Path

from ..errors import TrailarmError

HERE = Path(__file__).resolve().parent
#: the root package whose modules are bundled; its portions are the folders of ``trailarm.__path__``
ROOT = "trailarm"
#: the layer alone: what a hand-written slave script (tests) imports as ``<Name>_impl.fmus.layer``
LAYER = "trailarm.fmus.layer"

#: the project's pythonfmu FMUs: model identifier -> face module (the face class has the identifier as its name)
PROJECT_FACES: dict[str, str] = {
    "QuarterCar": "trailarm.fmus.faces.quarter_car",
    "AlqController": "trailarm.fmus.faces.alq_controller",
    "Vehicle": "trailarm.fmus.faces.vehicle",
    # the same vehicle rebuilt in Exudyn (issue 14); exudyn itself comes from the host Python's site-packages
    "VehicleExudyn": "trailarm.fmus.faces.vehicle_exudyn",
}


_BUILDER = """
import sys
from pathlib import Path
sys.path.insert(0, str(Path(sys.argv[1]).parent))
from pythonfmu.builder import FmuBuilder
fmu = FmuBuilder.build_FMU(Path(sys.argv[1]), dest=Path(sys.argv[2]), project_files=[Path(sys.argv[3])],
                           needsExecutionTool="false", canHandleVariableCommunicationStepSize="false",
                           canGetAndSetFMUstate="true", canSerializeFMUstate="true")
print(fmu)
"""


class FmuBuildError(TrailarmError, RuntimeError):
    """An FMU could not be built or did not validate."""


def _module_file(name: str) -> tuple[Path, bool] | None:
    """The source file of project module ``name`` and whether it is a package (None if there is none)."""
    import trailarm

    parts = name.split(".")[1:]
    for root in trailarm.__path__:
        package = Path(root, *parts, "__init__.py")
        if parts and package.is_file():
            return package, True
        module = Path(root, *parts[:-1], f"{parts[-1]}.py") if parts else None
        if module is not None and module.is_file():
            return module, False
    return None


def bundle_modules(roots: Iterable[str]) -> dict[str, Path]:
    """The project modules that ``roots`` need at run time: module name -> source file.

    The closure over relative imports (at any depth of the code) and over the packages that hold each module. An
    absolute import of a project module is refused: inside an FMU it would load a different copy (or none).
    """
    found: dict[str, Path] = {}
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in found or name == ROOT:
            continue
        located = _module_file(name)
        if located is None:
            raise FmuBuildError(f"module {name} has no source file under {ROOT}'s portions; cannot bundle it")
        path, is_package = located
        found[name] = path
        parent = name.rpartition(".")[0]
        todo.append(parent)
        package = name if is_package else parent
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                absolute = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                absolute = [node.module or ""]
            elif isinstance(node, ast.ImportFrom):
                base = package.split(".")
                if node.level > len(base):
                    raise FmuBuildError(f"{path}: relative import beyond the {ROOT} package")
                target = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
                todo.append(target)
                todo.extend(sub for a in node.names if a.name != "*"
                            and _module_file(sub := f"{target}.{a.name}") is not None)
                continue
            else:
                continue
            bad = [m for m in absolute if m == ROOT or m.startswith(ROOT + ".")]
            if bad:
                raise FmuBuildError(f"{path}: absolute import of {bad[0]} cannot be bundled into an FMU; import it "
                                    "relatively (from ..module import name)")
    return found


def stage_bundle(impl: Path, roots: Iterable[str]) -> list[Path]:
    """Copy the modules ``roots`` need into the package folder ``impl`` (``<Name>_impl``), mirroring the package."""
    impl.mkdir(parents=True)
    (impl / "__init__.py").write_text(f'"""This FMU\'s copy of the parts of {ROOT} it needs (generated by '
                                      f'trailarm.fmus.build)."""\n')
    copied = []
    for name, path in sorted(bundle_modules(roots).items()):
        dest = impl.joinpath(*name.split(".")[1:])
        dest = dest / "__init__.py" if path.name == "__init__.py" else dest.with_suffix(".py")
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, dest)
        copied.append(dest)
    return copied


def face_script(name: str, face: str) -> str:
    """The slave script of FMU ``name`` whose face class ``name`` lives in module ``face`` (``trailarm.fmus...``)."""
    bundled = f"{name}_impl.{face.partition('.')[2]}"
    return (f'"""{name} FMU: the face {face}.{name}, from this FMU\'s bundle {name}_impl (generated by '
            f'trailarm.fmus.build)."""\n\n'
            f"from {bundled} import {name} as _Face\n\n\n"
            f"class {name}(_Face):\n"
            f'    """The slave class pythonfmu loads: the face, unchanged."""\n')


STATUS_ADAPTER = HERE / "pyfmu_status" / "pyfmu_status.c"


def _status_adapter_library(windows: bool = False) -> Path | None:
    """The compiled pythonfmu status adapter (fmus/pyfmu_status/pyfmu_status.c), built once per source version:
    linux64 with the system C compiler, win64 with MinGW-w64 (None when MinGW-w64 is not installed)."""
    from .native_build import MINGW, compile_shared, fmi2_header_dir

    compiler = shutil.which(MINGW) if windows else (os.environ.get("CC") or "cc")
    if compiler is None:
        return None
    digest = hashlib.sha256(STATUS_ADAPTER.read_bytes()).hexdigest()[:16]
    ext = "dll" if windows else "so"
    lib = Path(tempfile.gettempdir()) / f"trailarm-pyfmu-status-{os.getuid()}-{digest}.{ext}"
    if not lib.is_file():
        partial = lib.with_suffix(f".{os.getpid()}.partial")
        try:
            compile_shared([STATUS_ADAPTER], fmi2_header_dir(), partial, compiler, windows=windows,
                           extra=[] if windows else ["-ldl"])
        except Exception as exc:
            raise FmuBuildError(f"compiling the pythonfmu status adapter failed: {exc}") from exc
        os.replace(partial, lib)
    return lib


def _add_status_adapter(fmu: Path, tmp: Path) -> None:
    """Put the status adapter in front of pythonfmu's library (it returns fmi2Error where pythonfmu 0.7.0 can only
    say fmi2Discard; see fmus/pyfmu_status/pyfmu_status.c and docs/design.md): linux64 always, win64 when MinGW-w64
    is installed (else pythonfmu's DLL stays as it is)."""
    adapters = {}
    for platform, ext, windows in (("linux64", "so", False), ("win64", "dll", True)):
        lib = _status_adapter_library(windows)
        if lib is not None:
            adapters[f"binaries/{platform}/{fmu.stem}.{ext}"] = (f"binaries/{platform}/{fmu.stem}_pythonfmu.{ext}", lib)
    rewritten = tmp / f"{fmu.stem}.adapted.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(rewritten, "w", zipfile.ZIP_DEFLATED) as dst:
        present = set(src.namelist())
        for item in src.infolist():
            name = adapters[item.filename][0] if item.filename in adapters else item.filename
            dst.writestr(name, src.read(item.filename))
        for original, (_, lib) in adapters.items():
            if original in present:
                dst.write(lib, original)
    os.replace(rewritten, fmu)


def build_fmu(script: Path, out_dir: Path, modules: Iterable[str] = (LAYER,)) -> Path:
    """Build one FMU 2.0 co-simulation unit from a slave script.

    Parameters
    ----------
    script : slave script ``<Name>.py``; it imports from ``<Name>_impl``, the bundle of ``modules`` (e.g.
        ``from <Name>_impl.fmus.layer import TrailarmSlave``).
    out_dir : destination folder; the FMU is ``out_dir/<ClassName>.fmu``.
    modules : the project modules the script imports (their relative imports are followed, :func:`bundle_modules`).

    Returns
    -------
    Path of the validated FMU.
    """
    from fmpy.validation import validate_fmu

    script = Path(script).resolve()
    if not script.is_file():
        raise FmuBuildError(f"FMU slave script {script} does not exist")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = script.stem
    with tempfile.TemporaryDirectory(prefix=f"trailarm_{name}_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        impl = stage / f"{name}_impl"
        shutil.copy2(script, stage / script.name)
        stage_bundle(impl, modules)
        built_dir = Path(tmp) / "out"
        # pythonfmu imports and instantiates the script at build time. Do it in a fresh interpreter: in a process
        # that has loaded a pythonfmu FMU, ``pythonfmu`` is that FMU's bundled copy (no binaries to package), and
        # the script's modules must not linger in this process's sys.modules (fmi-notes §1.3).
        proc = subprocess.run([sys.executable, "-c", _BUILDER, str(stage / script.name), str(built_dir),
                               str(impl)], capture_output=True, text=True, cwd=stage)
        if proc.returncode != 0:
            raise FmuBuildError(f"building {script.name} failed:\n{proc.stderr.strip()[-3000:]}")
        fmu = Path(proc.stdout.strip().splitlines()[-1])
        with zipfile.ZipFile(fmu) as zf:
            binaries = [n for n in zf.namelist() if n.startswith("binaries/")]
        if not any(n.endswith(f"/{fmu.stem}.so") for n in binaries):
            raise FmuBuildError(f"{fmu.name}: no binaries/linux64/{fmu.stem}.so in the built FMU ({binaries})")
        _add_status_adapter(fmu, Path(tmp))
        problems = validate_fmu(str(fmu))
        if problems:
            raise FmuBuildError(f"{fmu.name} does not validate:\n  " + "\n  ".join(problems))
        dest = out_dir / fmu.name
        partial = out_dir / f".{fmu.name}.partial"
        shutil.copy2(fmu, partial)
        os.replace(partial, dest)
    return dest


def build_face_fmu(name: str, out_dir: Path, face: str | None = None) -> Path:
    """Build FMU ``name`` from its face (default: :data:`PROJECT_FACES`) with a generated slave script."""
    face = face or PROJECT_FACES.get(name)
    if face is None:
        raise FmuBuildError(f"no face for FMU {name!r}; known: {sorted(PROJECT_FACES)}")
    with tempfile.TemporaryDirectory(prefix=f"trailarm_{name}_script_") as tmp:
        script = Path(tmp) / f"{name}.py"
        script.write_text(face_script(name, face))
        return build_fmu(script, out_dir, (face,))


#: FMUs built from C sources (fmus/native_build.py), after the pythonfmu ones
NATIVE_FMUS = ("AlqControllerNative", "QuarterCarNative", "VehicleNative")


def build_project_fmus(out_dir: Path, names: list[str] | None = None,
                       log: Callable[[str], object] = print) -> list[Path]:
    """Build the project's FMUs (all, or ``names``) into ``out_dir``."""
    table = PROJECT_FACES
    unknown = sorted(set(names or []) - set(table) - set(NATIVE_FMUS))
    if unknown:
        raise FmuBuildError(f"unknown FMU name(s) {unknown}; known: {sorted([*table, *NATIVE_FMUS])}")
    built = []
    for name in names or [*table, *NATIVE_FMUS]:
        if name in NATIVE_FMUS and name != "AlqControllerNative":  # native plants (fmus/native_plant_build.py)
            from trailarm.fmus.native_plant_build import NATIVE_PLANTS, build_native_plant_fmu

            twin = NATIVE_PLANTS[name].reference
            reference = Path(out_dir) / f"{twin}.fmu"
            if reference.is_file() and (names is None or twin in names):
                path = build_native_plant_fmu(name, out_dir, reference, log=log)
            else:
                with tempfile.TemporaryDirectory(prefix="trailarm_ref_") as tmp:
                    path = build_native_plant_fmu(name, out_dir, build_face_fmu(twin, Path(tmp)), log=log)
            log(f"built and validated {path}")
            built.append(path)
            continue
        if name in NATIVE_FMUS:
            from .native_build import REFERENCE, build_native_fmu

            reference = Path(out_dir) / f"{REFERENCE}.fmu"
            if reference.is_file() and (names is None or REFERENCE in names):
                path = build_native_fmu(out_dir, reference, log=log)
            else:  # the reference modelDescription from a fresh build of AlqController.fmu
                with tempfile.TemporaryDirectory(prefix="trailarm_ref_") as tmp:
                    path = build_native_fmu(out_dir, build_face_fmu(REFERENCE, Path(tmp)), log=log)
            log(f"built and validated {path}")
            built.append(path)
            continue
        path = build_face_fmu(name, out_dir)
        log(f"built and validated {path}")
        built.append(path)
    return built
