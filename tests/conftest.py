"""Shared fixtures: the ``Tst*`` test FMUs (built by the suite itself) and a small SSP writer.

The FMUs are built once into a temporary folder keyed by a hash of their sources, the FMU layer and the builder, so a
forked or repeated run reuses them and an edited source gets a fresh build. Each script has a unique ``Tst*`` name and
bundles its own ``Tst*_impl`` package, so nothing leaks into another FMU's module namespace (fmi-notes §1.3).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"


def _build_tst_fmus() -> dict[str, Path]:
    from trailarm.fmus.build import build_fmu

    scripts = sorted(FMU_SOURCES.glob("Tst*.py"))
    digest = hashlib.sha256()
    fmus_pkg = REPO / "fmus" / "trailarm" / "fmus"
    for path in [*scripts, fmus_pkg / "layer.py", fmus_pkg / "build.py"]:
        digest.update(path.name.encode() + path.read_bytes())
    out = Path(tempfile.gettempdir()) / f"trailarm-tst-fmus-{os.getuid()}-{digest.hexdigest()[:16]}"
    fmus = {p.stem: out / f"{p.stem}.fmu" for p in scripts}
    if not all(f.is_file() for f in fmus.values()):
        stage = Path(tempfile.mkdtemp(prefix="trailarm-tst-build-"))
        for script in scripts:
            build_fmu(script, stage)
        try:
            stage.rename(out)
        except OSError:  # built concurrently by another process: use theirs
            shutil.rmtree(stage, ignore_errors=True)
    return fmus


@pytest.fixture(scope="session")
def tst_fmus() -> dict[str, Path]:
    """Test FMU name (e.g. ``"TstGain"``) -> path of the built, ``fmpy validate``-clean FMU."""
    return _build_tst_fmus()


@pytest.fixture
def make_ssp(tmp_path, tst_fmus):
    """Write an SSP of ``Tst*`` components; connectors are derived from the connections (every declared input is
    connected), and every written package is checked to load with ``fmpy.ssp.ssd.read_ssd`` (XSD-validated).

    ``make_ssp(components={"g": "TstGain"}, connections=["src.y -> g.u", ("a.y", "b.u", factor, offset), Connection],
    bindings={"g": [ParameterBinding(...)]}, system_bindings=[...], resources={arcname: bytes|path}, name="x.ssp",
    **system_fields)``
    """
    from fmpy.ssp.ssd import read_ssd

    from trailarm.cosim.fmi import read_model
    from trailarm.cosim.ssp import Component, Connection, Connector, System, write_ssp

    def make(components: dict[str, str], connections=(), bindings=None, system_bindings=(), resources=None,
             name: str = "system.ssp", **fields) -> Path:
        system = System(name=Path(name).stem, **{"step_size": 1e-3, **fields})
        conns = []
        for c in connections:
            if isinstance(c, Connection):
                conns.append(c)
                continue
            if isinstance(c, str):
                start, end = (s.strip() for s in c.split("->"))
                factor, offset = 1.0, 0.0
            else:
                start, end, factor, offset = c
            (se, sc), (ee, ec) = start.split(".", 1), end.split(".", 1)
            conns.append(Connection(se, sc, ee, ec, factor=factor, offset=offset))
        files = dict(resources or {})
        for cname, fmu in components.items():
            files[f"resources/{fmu}.fmu"] = tst_fmus[fmu]
            model = read_model(tst_fmus[fmu])
            used = [c.start_connector for c in conns if c.start_element == cname] + \
                [c.end_connector for c in conns if c.end_element == cname]
            connectors = {}
            for var_name in dict.fromkeys(used):
                var = model.variables.get(var_name)
                if var is None:  # deliberately wrong names: let validation complain
                    connectors[var_name] = Connector(var_name, "output", "Real")
                else:
                    connectors[var_name] = Connector(var_name, var.causality, var.type, var.unit)
            system.components[cname] = Component(cname, f"resources/{fmu}.fmu", connectors=connectors,
                                                 bindings=list((bindings or {}).get(cname, [])))
        system.connections = conns
        system.bindings = list(system_bindings)
        path = write_ssp(tmp_path / name, system, files)
        read_ssd(str(path))  # the fmpy/XSD side of the compatibility subset (fmi-notes §3.3)
        return path

    return make


def pytest_collection_modifyitems(config, items):
    """Tests marked ``wine`` (the win64 DLL under Wine, tests/test_native_fmu.py) run only when selected with
    ``-m wine`` (``make test-win64``; .ci/run does): Wine's first start alone takes ~10 s."""
    if "wine" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="Wine test: run with -m wine (make test-win64)")
    for item in items:
        if "wine" in item.keywords:
            item.add_marker(skip)
