"""Build pythonfmu FMUs from a slave script plus plain-Python packages, and check them with ``fmpy validate``.

Every FMU gets its own bundled package ``<Script>_impl`` holding a copy of :mod:`trailarm.fmus.layer` and of the model
packages it needs (``plant``, ``controller``). All pythonfmu FMUs of a process share one interpreter and one
``sys.modules`` (fmi-notes §1.3), so unique script and package names keep two FMUs -- or an FMU and the master
process that imported ``plant`` itself -- from running each other's code.

The FMU is written to a temporary file next to the destination and renamed only after ``fmpy validate`` found no
problems, so a failed build never leaves a half-written or invalid ``.fmu`` behind.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
LAYER = HERE / "layer.py"
PLANT_VARS = HERE / "plant_vars.py"
ENVELOPE = HERE / "envelope.py"
EXIT_GUARD = HERE / "exit_guard.py"

_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "README.md", "design.py", "*.egg-info", "native")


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


class FmuBuildError(RuntimeError):
    """An FMU could not be built or did not validate."""


STATUS_ADAPTER = HERE / "pyfmu_status" / "pyfmu_status.c"


def _status_adapter_library(windows: bool = False) -> Path | None:
    """The compiled pythonfmu status adapter (fmus/pyfmu_status/pyfmu_status.c), built once per source version:
    linux64 with the system C compiler, win64 with MinGW-w64 (None when MinGW-w64 is not installed)."""
    from trailarm.fmus.native_build import MINGW, compile_shared, fmi2_header_dir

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


def build_fmu(script: Path, out_dir: Path, bundle: dict[str, Path] | None = None,
              modules: list[Path] | None = None) -> Path:
    """Build one FMU 2.0 co-simulation unit.

    Parameters
    ----------
    script : slave script ``<Name>.py``; it imports ``<Name>_impl.layer`` and ``<Name>_impl.<package>``.
    out_dir : destination folder; the FMU is ``out_dir/<ClassName>.fmu``.
    bundle : package name inside ``<Name>_impl`` -> source folder (copied without caches and offline helpers).
    modules : extra single-file modules copied into ``<Name>_impl`` (e.g. shared variable tables).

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
        impl = stage / f"{name}_impl"
        impl.mkdir(parents=True)
        shutil.copy2(script, stage / script.name)
        (impl / "__init__.py").write_text(f'"""Bundled implementation of the {name} FMU (generated)."""\n')
        shutil.copy2(LAYER, impl / "layer.py")
        for module in modules or []:
            shutil.copy2(module, impl / Path(module).name)
        for package, src in (bundle or {}).items():
            src = Path(src)
            if not (src / "__init__.py").is_file():
                raise FmuBuildError(f"bundle entry {package!r}: {src} is not a Python package")
            shutil.copytree(src, impl / package, ignore=_IGNORE)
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


def project_fmus() -> dict[str, tuple[Path, dict[str, Path], list[Path]]]:
    """The project's FMUs: name -> (slave script, bundled packages, extra modules)."""
    import trailarm.controller
    import trailarm.plant

    slaves = HERE / "slaves"
    plant = Path(trailarm.plant.__file__).resolve().parent
    controller = Path(trailarm.controller.__file__).resolve().parent
    table = {
        "QuarterCar": (slaves / "QuarterCar.py", {"plant": plant}, [PLANT_VARS, ENVELOPE, EXIT_GUARD]),
        "AlqController": (slaves / "AlqController.py", {"controller": controller}, [EXIT_GUARD]),
        "Vehicle": (slaves / "Vehicle.py", {"plant": plant}, [PLANT_VARS, ENVELOPE, EXIT_GUARD]),
        # the same vehicle rebuilt in Exudyn (issue 14); exudyn itself comes from the host Python's site-packages
        "VehicleExudyn": (slaves / "VehicleExudyn.py", {"plant": plant}, [PLANT_VARS, ENVELOPE, EXIT_GUARD]),
    }
    return {k: v for k, v in table.items() if v[0].is_file()}


#: FMUs built from C sources (fmus/native_build.py), after the pythonfmu ones
NATIVE_FMUS = ("AlqControllerNative", "QuarterCarNative", "VehicleNative")


def build_project_fmus(out_dir: Path, names: list[str] | None = None, log=print) -> list[Path]:
    """Build the project's FMUs (all, or ``names``) into ``out_dir``."""
    table = project_fmus()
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
                    script, bundle, modules = table[twin]
                    path = build_native_plant_fmu(name, out_dir, build_fmu(script, Path(tmp), bundle, modules),
                                                  log=log)
            log(f"built and validated {path}")
            built.append(path)
            continue
        if name in NATIVE_FMUS:
            from trailarm.fmus.native_build import REFERENCE, build_native_fmu

            reference = Path(out_dir) / f"{REFERENCE}.fmu"
            if reference.is_file() and (names is None or REFERENCE in names):
                path = build_native_fmu(out_dir, reference, log=log)
            else:  # the reference modelDescription from a fresh build of AlqController.fmu
                with tempfile.TemporaryDirectory(prefix="trailarm_ref_") as tmp:
                    script, bundle, modules = table[REFERENCE]
                    path = build_native_fmu(out_dir, build_fmu(script, Path(tmp), bundle, modules), log=log)
            log(f"built and validated {path}")
            built.append(path)
            continue
        script, bundle, modules = table[name]
        path = build_fmu(script, out_dir, bundle, modules)
        log(f"built and validated {path}")
        built.append(path)
    return built
