"""Fuzzing the SSP loader (issue 13, item 5): hypothesis-generated SSD/SSV documents and randomly mutated ``.ssp``
archives. The property: :func:`load_system` returns a System or raises :class:`SspError` -- never anything else --
and writes nothing outside its private temporary folder, which ``close()`` (or the error path) removes.

``-m fuzz`` runs >= 2,000 generated documents and 2,000 mutated archives (``make soak``); the default suite runs a
small sample of each (the same tests with fewer examples).
"""

from __future__ import annotations

import os
import random
import tempfile
import warnings
from pathlib import Path
from xml.sax.saxutils import quoteattr

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trailarm.cosim.ssp import SspError, load_system

FULL = 2000  # examples per marked run
SAMPLE = 40  # examples per run of the default suite

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:osp="https://opensimulationplatform.com/xsd/OspModelDescription-1.0.0"')

names = st.one_of(st.sampled_from(["src", "g", "p", "y", "u", "k", "offset", "step", "a,b", "x.y", "", " g"]),
                  st.text(min_size=0, max_size=8))
sources = st.one_of(st.sampled_from(["resources/TstGain.fmu", "resources/TstSource.fmu", "resources/p.ssv",
                                     "./resources/TstGain.fmu", "../outside.fmu", "/etc/passwd", "file:///etc/passwd",
                                     "http://example.com/x.fmu", "resources/../resources/TstGain.fmu",
                                     "resources/missing.fmu", "resources", "C:/x.fmu", "resources%2FTstGain.fmu"]),
                    st.text(max_size=12))
numbers = st.one_of(st.sampled_from(["0", "1", "-1", "0.001", "1e-3", "nan", "inf", "-inf", "1e400", "", "abc",
                                     "0x10", "2.5"]), st.floats(allow_nan=True).map(repr))
kinds = st.sampled_from(["input", "output", "parameter", "calculatedParameter", "inout", ""])
types = st.sampled_from(["Real", "Integer", "Boolean", "String", "Enumeration", "Binary", "Other"])
ssv_types = st.sampled_from(["Real", "Integer", "Boolean", "String", "Enumeration", "Float"])


def attr(name: str, value: str | None) -> str:
    return "" if value is None else f" {name}={quoteattr(value)}"


@st.composite
def parameter_set(draw) -> str:
    params = []
    for _ in range(draw(st.integers(0, 4))):
        t = draw(ssv_types)
        value = draw(st.one_of(numbers, st.sampled_from(["true", "false", "alq", "passive"])))
        params.append(f"<ssv:Parameter{attr('name', draw(names))}><ssv:{t}{attr('value', value)}/>"
                      f"</ssv:Parameter>")
    return (f'<ssv:ParameterSet {NS} version="1.0"{attr("name", draw(st.one_of(st.none(), names)))}>'
            f"<ssv:Parameters>{''.join(params)}</ssv:Parameters></ssv:ParameterSet>")


@st.composite
def bindings(draw) -> str:
    items = []
    for _ in range(draw(st.integers(0, 2))):
        if draw(st.booleans()):
            items.append(f"<ssd:ParameterBinding{attr('source', draw(sources))}"
                         f"{attr('prefix', draw(st.one_of(st.none(), names)))}/>")
        else:
            items.append(f"<ssd:ParameterBinding><ssd:ParameterValues>{draw(parameter_set())}</ssd:ParameterValues>"
                         f"</ssd:ParameterBinding>")
    return f"<ssd:ParameterBindings>{''.join(items)}</ssd:ParameterBindings>" if items else ""


@st.composite
def component(draw) -> str:
    connectors = []
    for _ in range(draw(st.integers(0, 3))):
        t = draw(types)
        unit = draw(st.one_of(st.none(), st.sampled_from(["m", "s", "rad", "N.m", "bogus"])))
        connectors.append(f"<ssd:Connector{attr('name', draw(names))}{attr('kind', draw(kinds))}>"
                          f"<ssc:{t}{attr('unit', unit)}/></ssd:Connector>")
    ctype = draw(st.sampled_from([None, "application/x-fmu-sharedlibrary", "application/x-ssp-package"]))
    impl = draw(st.sampled_from([None, "any", "CoSimulation", "ModelExchange"]))
    return (f"<ssd:Component{attr('name', draw(names))}{attr('source', draw(sources))}{attr('type', ctype)}"
            f"{attr('implementation', impl)}><ssd:Connectors>{''.join(connectors)}</ssd:Connectors>"
            f"{draw(bindings())}</ssd:Component>")


@st.composite
def ssd_document(draw) -> str:
    comps = "".join(draw(component()) for _ in range(draw(st.integers(0, 3))))
    conns = []
    for _ in range(draw(st.integers(0, 3))):
        lt = (f"<ssc:LinearTransformation{attr('factor', draw(numbers))}{attr('offset', draw(numbers))}/>"
              if draw(st.booleans()) else "")
        conns.append(f"<ssd:Connection{attr('startElement', draw(names))}{attr('startConnector', draw(names))}"
                     f"{attr('endElement', draw(names))}{attr('endConnector', draw(names))}"
                     f"{attr('suppressUnitConversion', draw(st.sampled_from([None, 'true', 'false', 'x'])))}>"
                     f"{lt}</ssd:Connection>")
    units = ""
    if draw(st.booleans()):
        units = (f"<ssd:Units><ssc:Unit{attr('name', draw(names))}><ssc:BaseUnit{attr('m', draw(numbers))}"
                 f"{attr('factor', draw(numbers))}/></ssc:Unit></ssd:Units>")
    step = draw(numbers)
    annotation = (f'<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
                  f"<osp:FixedStepAlgorithm{attr('baseStepSize', step)}/></osp:Algorithm></ssc:Annotation>"
                  f"</ssd:Annotations>") if draw(st.booleans()) else ""
    algorithm = draw(st.sampled_from(["jacobi", "gauss-seidel", "x"]))
    master = (f'<ssd:Annotations><ssc:Annotation type="org.trailarm.master"><tam:Master '
              f'xmlns:tam="https://trailarm.org/xsd/master-1.0"{attr("algorithm", algorithm)}'
              f"{attr('order', draw(names))}/></ssc:Annotation></ssd:Annotations>") if draw(st.booleans()) else ""
    experiment = (f"<ssd:DefaultExperiment{attr('startTime', draw(numbers))}{attr('stopTime', draw(numbers))}>"
                  f"{annotation or master}</ssd:DefaultExperiment>") if draw(st.booleans()) else ""
    version = draw(st.sampled_from(["1.0", "2.0", "0.9", "", "1"]))
    text = (f'<?xml version="1.0" encoding="UTF-8"?><ssd:SystemStructureDescription {NS} version="{version}" '
            f'name="fuzz"><ssd:System name="fuzz">{draw(bindings())}<ssd:Elements>{comps}</ssd:Elements>'
            f"<ssd:Connections>{''.join(conns)}</ssd:Connections></ssd:System>{units}{experiment}"
            f"</ssd:SystemStructureDescription>")
    if draw(st.integers(0, 4)) == 0:  # raw damage: cut or insert somewhere
        at = draw(st.integers(0, len(text)))
        if draw(st.booleans()):
            text = text[:at] + text[at + draw(st.integers(1, 40)):]
        else:
            text = text[:at] + draw(st.text(max_size=10)) + text[at:]
    return text


@pytest.fixture(scope="module")
def package(tmp_path_factory, tst_fmus):
    """An SSP folder with two real FMUs and a parameter file, so that generated references can resolve."""
    root = tmp_path_factory.mktemp("fuzzpkg")
    (root / "resources").mkdir()
    for name in ("TstGain", "TstSource"):
        (root / "resources" / f"{name}.fmu").write_bytes(tst_fmus[name].read_bytes())
    (root / "resources" / "p.ssv").write_text(
        f'<ssv:ParameterSet {NS} version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="k">'
        f'<ssv:Real value="2"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
    return root


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


def check_load(path: Path, temp_root: Path, watched: Path) -> None:
    before = snapshot(watched)
    try:
        system = load_system(path)
    except SspError:
        pass
    else:
        system.close()
    assert list(temp_root.iterdir()) == [], "the loader left something in its temporary folder"
    assert snapshot(watched) == before, "the loader wrote into the package folder"


@pytest.fixture
def private_tempdir(tmp_path, monkeypatch):
    tmp = tmp_path / "t"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def _ssd_case(package: Path, private_tempdir: Path, doc: str, ssv: str | None) -> None:
    (package / "SystemStructure.ssd").write_text(doc, encoding="utf-8", errors="surrogatepass")
    if ssv is not None:
        (package / "resources" / "p.ssv").write_text(ssv, encoding="utf-8", errors="surrogatepass")
    check_load(package, private_tempdir, package / "resources")


def _mutate(rng: random.Random, data: bytearray, rounds: int) -> bytearray:
    for _ in range(rounds):
        if not data:
            break
        op = rng.random()
        at = rng.randrange(len(data))
        if op < 0.5:
            data[at] = rng.randrange(256)
        elif op < 0.7:
            del data[at:at + rng.randint(1, 64)]
        elif op < 0.85:
            data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
        else:
            data = data[:at]
    return data


def _rezip(rng: random.Random, base: bytes) -> bytes:
    """A well-formed ZIP whose *members* are damaged: one member's bytes mutated (the SSD, the .ssv, an FMU -- and
    inside an FMU its modelDescription.xml), sometimes a member renamed, dropped or duplicated."""
    import io
    import zipfile

    with zipfile.ZipFile(io.BytesIO(base)) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    names = list(members)
    victim = rng.choice(names)
    if victim.endswith(".fmu") and rng.random() < 0.7:
        with zipfile.ZipFile(io.BytesIO(members[victim])) as fz:
            inner = {n: fz.read(n) for n in fz.namelist()}
        inner["modelDescription.xml"] = bytes(_mutate(rng, bytearray(inner["modelDescription.xml"]), rng.randint(1, 6)))
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as fz:
            for n, d in inner.items():
                fz.writestr(n, d)
        members[victim] = buf.getvalue()
    else:
        members[victim] = bytes(_mutate(rng, bytearray(members[victim]), rng.randint(1, 6)))
    op = rng.random()
    entries = list(members.items())
    if op < 0.1:
        entries.append((rng.choice(["../evil.txt", "/abs.txt", "a\\b.txt", "resources/../../x"]), b"x"))
    elif op < 0.2:
        entries.pop(rng.randrange(len(entries)))
    elif op < 0.3:
        entries.append(entries[rng.randrange(len(entries))])
    buf = io.BytesIO()
    with warnings.catch_warnings(), zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        warnings.simplefilter("ignore")  # a duplicated entry is deliberate
        for n, d in entries:
            zf.writestr(n, d)
    return buf.getvalue()


def _archive_case(tmp_path: Path, private_tempdir: Path, base: bytes, seed: int) -> None:
    """Half the seeds damage the archive's bytes (ZIP structure, CRCs), half its members' contents in a valid ZIP."""
    rng = random.Random(seed)
    if seed % 2:
        data = bytes(_mutate(rng, bytearray(base), rng.randint(1, 8)))
    else:
        data = _rezip(rng, base)
    path = tmp_path / "mutant.ssp"
    path.write_bytes(data)
    check_load(path, private_tempdir, tmp_path / "watch")


def _settings(n: int):
    return settings(max_examples=n, deadline=None, database=None, derandomize=n == SAMPLE,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def valid_ssp(tmp_path_factory, tst_fmus) -> bytes:
    from trailarm.cosim.ssp import Component, Connection, Connector, ParameterBinding, System, ssv_xml, write_ssp

    system = System(name="fz", step_size=1e-3, stop_time=0.01)
    system.components["src"] = Component("src", "resources/TstSource.fmu", connectors={
        "y": Connector("y", "output", "Real")}, bindings=[ParameterBinding(source="resources/src.ssv")])
    system.components["g"] = Component("g", "resources/TstGain.fmu", connectors={
        "u": Connector("u", "input", "Real", "m")})
    system.connections = [Connection("src", "y", "g", "u", factor=2.0)]
    path = write_ssp(tmp_path_factory.mktemp("fz") / "fz.ssp", system, {
        "resources/TstSource.fmu": tst_fmus["TstSource"], "resources/TstGain.fmu": tst_fmus["TstGain"],
        "resources/src.ssv": ssv_xml({"offset": 1.0})})
    return path.read_bytes()


def _make_tests(n: int, marks):
    @marks
    @_settings(n)
    @given(doc=ssd_document(), ssv=st.one_of(st.none(), parameter_set()))
    def generated_documents(package, private_tempdir, doc, ssv):
        _ssd_case(package, private_tempdir, doc, ssv)

    @marks
    @_settings(n)
    @given(seed=st.integers(0, 2**32 - 1))
    def mutated_archives(tmp_path, private_tempdir, valid_ssp, seed):
        (tmp_path / "watch").mkdir(exist_ok=True)
        _archive_case(tmp_path, private_tempdir, valid_ssp, seed)

    return generated_documents, mutated_archives


def _nomark(f):
    return f


test_generated_ssd_ssv_documents_sample, test_mutated_archives_sample = _make_tests(SAMPLE, _nomark)
test_generated_ssd_ssv_documents_full, test_mutated_archives_full = _make_tests(FULL, pytest.mark.fuzz)


def test_the_valid_archive_loads(valid_ssp, tmp_path, private_tempdir):
    """The mutation base itself loads (so mutants start from a real package)."""
    path = tmp_path / "ok.ssp"
    path.write_bytes(valid_ssp)
    system = load_system(path)
    assert list(system.components) == ["src", "g"]
    system.close()
    assert os.listdir(private_tempdir) == []
