"""The layout of issue 9: one ``trailarm`` import namespace; the generic master apart from the application.

* every import between project modules (top-level and inside functions) is read from the sources with ``ast``; the
  graph must have no cycle, and the generic master (``trailarm.cosim``) must import nothing of the plant, the
  controller, the FMU faces or the application; the plant and the controller import no FMI package;
* the installed distribution (a wheel built from this tree) holds one top-level package, ``trailarm``: run from
  outside the repository, ``import plant`` (and ``controller``, ``fmus``, ``cosim``) fails, ``import trailarm`` works.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
#: the folders that hold a portion of the ``trailarm`` namespace (pyproject.toml, dev-mode-dirs)
PORTIONS = ("src", "plant", "controller", "fmus", "cosim", "study")
#: package -> source folder: the directory tree is the import tree (``<portion>/trailarm/<package path>``)
PACKAGES = {
    "trailarm": REPO / "src" / "trailarm",
    "trailarm.plant": REPO / "plant" / "trailarm" / "plant",
    "trailarm.controller": REPO / "controller" / "trailarm" / "controller",
    "trailarm.fmus": REPO / "fmus" / "trailarm" / "fmus",
    "trailarm.cosim": REPO / "cosim" / "trailarm" / "cosim",
    "trailarm.study": REPO / "study" / "trailarm" / "study",
}
GENERIC = "trailarm.cosim"
DOMAIN = ("trailarm.plant", "trailarm.controller", "trailarm.fmus", "trailarm.study")
FMI_PACKAGES = ("fmpy", "pythonfmu", "libcosimpy")


def project_modules() -> dict[str, Path]:
    """Every module of every package, subpackages (folders with an ``__init__.py``) included, e.g. trailarm.cosim.ssp
    and the FMU faces trailarm.fmus.faces."""
    modules = {}
    for package, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            if not all((folder.joinpath(*parts[:i]) / "__init__.py").is_file() for i in range(1, len(parts))):
                continue
            name = ".".join([package, *(parts[:-1] if parts[-1] == "__init__" else parts)])
            modules[name] = path
    return modules


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """Project modules imported by module ``name`` (absolute and relative, at any depth of the code)."""
    package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        for t in targets:
            # the longest known module that the target names (``from x import y`` may import module x.y)
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def external_imports_of(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = project_modules()
    known = set(modules)
    return {name: imports_of(name, path, known) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the graph as a list of modules, or None (depth-first search with colours)."""
    colour: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        colour[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if m == n.rpartition(".")[0] or n == m.rpartition(".")[0]:
                continue  # a package and its own submodule (``from . import x`` / __init__ re-exports)
            if colour.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if colour.get(m) is None:
                c = visit(m)
                if c:
                    return c
        stack.pop()
        colour[n] = 2
        return None

    for n in sorted(graph):
        if colour.get(n) is None:
            c = visit(n)
            if c:
                return c
    return None


def test_the_import_graph_is_read_from_every_package(graph):
    # the checker sees the edges it must police: otherwise the tests below could pass on an empty graph
    assert "trailarm.cosim.recorder" in graph["trailarm.cosim.master"]
    # the FMU faces are package modules with relative imports into the layer and the models
    assert {"trailarm.fmus.layer", "trailarm.fmus.faces.six_wheel", "trailarm.plant.vehicle"} <= graph[
        "trailarm.fmus.faces.vehicle"]
    assert "trailarm.fmus.faces.six_wheel" in graph["trailarm.fmus.faces.vehicle_exudyn"]
    assert "trailarm.controller.channel" in graph["trailarm.fmus.faces.alq_controller"]
    assert "trailarm.cosim.ssp.model" in graph["trailarm.cosim.ssp.read"]  # a subpackage's modules are read too
    assert "trailarm.plant.elements" in graph["trailarm.plant.vehicle"]  # relative import
    assert "trailarm.cosim.master" in graph["trailarm.study.report"]  # lazy import inside a function
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_between_project_modules(graph):
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_the_generic_master_imports_nothing_of_the_application(graph):
    offending = {n: sorted(m for m in deps if m.startswith(DOMAIN))
                 for n, deps in graph.items() if n.startswith(GENERIC)}
    offending = {n: d for n, d in offending.items() if d}
    assert not offending, f"the generic master imports application code: {offending}"


def test_only_the_application_and_the_entry_point_import_the_application(graph):
    entry = {"trailarm", "trailarm.__main__"}  # python -m trailarm runs the application's CLI
    offending = {n: sorted(m for m in deps if m.startswith("trailarm.study"))
                 for n, deps in graph.items() if not n.startswith("trailarm.study") and n not in entry}
    offending = {n: d for n, d in offending.items() if d}
    assert not offending, f"lower layers import the application: {offending}"


@pytest.mark.parametrize("package", ["trailarm.plant", "trailarm.controller"])
def test_models_import_no_fmi_package(package):
    paths = list(PACKAGES[package].rglob("*.py"))
    assert paths
    for path in paths:
        bad = external_imports_of(path) & set(FMI_PACKAGES)
        assert not bad, f"{path.relative_to(REPO)} imports {sorted(bad)}: models know nothing of FMI"


#: what an FMU bundles must import the project relatively (the bundle is the package under another name)
BUNDLED = ("trailarm.plant", "trailarm.controller", "trailarm.fmus.faces", "trailarm.fmus.layer",
           "trailarm.fmus.envelope", "trailarm.fmus.exit_guard", "trailarm.constants", "trailarm.errors",
           "trailarm.validate")


def test_bundled_modules_import_the_project_only_relatively():
    checked = [n for n in project_modules() if n.startswith(BUNDLED)]
    assert "trailarm.fmus.faces.quarter_car" in checked and "trailarm.plant.vehicle" in checked
    for name in checked:
        path = project_modules()[name]
        absolute = {m for m in external_imports_of(path) if m == "trailarm"}
        assert not absolute, f"{path.relative_to(REPO)} imports trailarm absolutely: inside an FMU that is another copy"


def test_each_face_is_a_package_class_named_after_its_fmu_and_bundles_only_what_it_needs():
    import importlib

    from pythonfmu import Fmi2Slave

    from trailarm.fmus.build import PROJECT_FACES, bundle_modules, face_script

    for name, module in PROJECT_FACES.items():
        face = getattr(importlib.import_module(module), name)
        assert issubclass(face, Fmi2Slave) and face.__module__ == module
        bundle = set(bundle_modules([module]))
        assert {module, "trailarm.fmus.layer", "trailarm.constants", "trailarm.errors"} <= bundle, bundle
        # offline helpers (scipy), the master, the application and the build never go into an FMU
        assert not {m for m in bundle if m.startswith(("trailarm.cosim", "trailarm.study", "trailarm.fmus.build",
                                                       "trailarm.fmus.native_build", "trailarm.controller.design"))}
        model = "trailarm.controller" if name.startswith("Alq") else "trailarm.plant"
        assert model in bundle and not {m for m in bundle if m.startswith(("trailarm.plant", "trailarm.controller"))
                                        and not m.startswith(model)}
        # the generated script: one import of the face from the FMU's own bundle, one class deriving from it
        tree = ast.parse(face_script(name, module))
        imports = [n for n in tree.body if isinstance(n, ast.ImportFrom)]
        classes = [n for n in tree.body if isinstance(n, ast.ClassDef)]
        assert [i.module for i in imports] == [f"{name}_impl.{module.partition('.')[2]}"]
        assert [c.name for c in classes] == [name]
    assert "trailarm.plant.exudyn_vehicle" not in bundle_modules([PROJECT_FACES["Vehicle"]])
    assert "trailarm.plant.exudyn_vehicle" in bundle_modules([PROJECT_FACES["VehicleExudyn"]])


@pytest.mark.slow
def test_installed_distribution_has_one_top_level_package(tmp_path):
    """Build the wheel as pip would install it, then import from it outside the repository."""
    wheels = tmp_path / "wheels"
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(REPO)],
                          capture_output=True, text=True, timeout=600)
    if proc.returncode != 0 and "Could not find a version" in proc.stderr:
        pytest.skip("no package index reachable to build the wheel: " + proc.stderr.strip()[-200:])
    assert proc.returncode == 0, proc.stderr
    (wheel,) = wheels.glob("trailarm-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        zf.extractall(tmp_path / "site")
    tops = {n.split("/")[0] for n in names}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"trailarm"}, tops
    assert "trailarm/fmus/faces/alq_controller.py" in names  # what `trailarm build` needs ships in the package
    assert "trailarm/ssp/vehicle/SystemStructure.ssd" in names
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    # the .venv's own editable finder for trailarm is taken out, so only the extracted wheel can answer
    code = (
        "import sys, importlib\n"
        f"sys.path[:] = [p for p in sys.path if p and p not in {[str(REPO / x) for x in PORTIONS]!r}]\n"
        f"sys.path.insert(0, {str(tmp_path / 'site')!r})\n"
        "for name in ('plant', 'controller', 'fmus', 'cosim', 'study'):\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except ModuleNotFoundError:\n"
        "        pass\n"
        "    else:\n"
        "        raise SystemExit(f'import {name} worked')\n"
        "import trailarm, trailarm.cosim.master, trailarm.study.cli, trailarm.plant.vehicle\n"
        "import trailarm.study.paths as p\n"
        "assert list(trailarm.__path__) == [sys.path[0] + '/trailarm'], trailarm.__path__\n"
        "assert trailarm.plant.__file__.startswith(sys.path[0]), trailarm.plant.__file__\n"
        "assert (p.SSP_SOURCES / 'vehicle' / 'SystemStructure.ssd').is_file()\n"
        "print('ok', trailarm.plant.__file__)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=outside, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith("ok")


def test_version_prints_version_and_revision():
    for cmd in ([sys.executable, "-m", "trailarm", "--version"], [str(Path(sys.executable).parent / "trailarm"),
                                                                     "--version"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=60)
        assert proc.returncode == 0, proc.stderr
        out = proc.stdout.strip()
        assert out.startswith("trailarm 0.") and "revision" in out, out
        git = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=REPO)
        if git.returncode == 0:
            assert git.stdout.strip() in out


def test_the_projects_errors_share_one_root():
    from trailarm.errors import ParameterError, TrailarmError
    from trailarm.fmus.build import FmuBuildError
    from trailarm.fmus.layer import ParameterError as LayerParameterError
    from trailarm.fmus.native_build import NativeBuildError
    from trailarm.plant.elements import StrutVolumeError
    from trailarm.plant.exudyn_vehicle import ExudynVehicleError

    assert LayerParameterError is ParameterError and issubclass(ParameterError, ValueError)
    for cls in (ParameterError, FmuBuildError, NativeBuildError, StrutVolumeError, ExudynVehicleError):
        assert issubclass(cls, TrailarmError), cls


def test_one_set_of_parameter_validators():
    """trailarm.validate holds the validators; no model or face module defines its own (they did, in three files)."""
    names = {"_finite", "_positive", "_nonneg", "_nonnegative", "_positive_or_inf", "finite", "positive",
             "nonnegative", "positive_or_inf"}
    own = [(n, f.name) for n, p in project_modules().items() if n.startswith(BUNDLED) and n != "trailarm.validate"
           for f in ast.walk(ast.parse(p.read_text())) if isinstance(f, ast.FunctionDef) and f.name in names]
    assert not own, own
    from trailarm.controller import AlqParams
    from trailarm.errors import ParameterError
    from trailarm.plant import ArmParams, BumpRoad, Realism

    for make, text in ((lambda: ArmParams(m_w=-1.0), r"ArmParams\.m_w must be > 0 kg \(got -1\.0\)"),
                       (lambda: AlqParams(q1=float("nan")), r"AlqParams\.q1 must be finite"),
                       (lambda: BumpRoad(h="0.04"), r"BumpRoad\.h must be a real number"),
                       (lambda: Realism(damping_scale=0.0), r"Realism\.damping_scale must be > 0 \(got 0\.0\)")):
        with pytest.raises(ParameterError, match=text):
            make()
