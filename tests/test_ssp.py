"""SSP loading, validation, description and writing (cosim/ssp.py), cross-checked with fmpy's ``read_ssd``."""

from __future__ import annotations

import re
import zipfile

import pytest
from fmpy.ssp.ssd import read_ssd

from trailarm.cosim.ssp import (
    Component,
    Connection,
    Connector,
    ParameterBinding,
    ParameterValue,
    SspError,
    System,
    Unit,
    load_system,
    ssd_xml,
    ssv_xml,
    write_ssp,
)

SSV_P = {"a": 1.0, "b": 1.0, "n": 3, "flag": True, "label": "x<y & z"}


@pytest.fixture
def params_ssp(make_ssp):
    """src -> g, a TstParams component with an .ssv + inline binding, a system-level binding, project annotation."""
    return make_ssp({"src": "TstSource", "g": "TstGain", "p": "TstParams"}, [("src.y", "g.u", 2.0, 0.25)],
                    start_time=0.5, stop_time=1.5, algorithm="jacobi", order=["g", "src"],
                    resources={"resources/p.ssv": ssv_xml(SSV_P, name="p-set")},
                    bindings={"p": [ParameterBinding(source="resources/p.ssv"),
                                    ParameterBinding({"b": ParameterValue(2.0), "c": ParameterValue(2.0)})],
                              "g": [ParameterBinding({"k": ParameterValue(4.0)})]},
                    system_bindings=[ParameterBinding({"c": ParameterValue(3.0)}, prefix="p."),
                                     ParameterBinding({"g.k": ParameterValue(5.0)})],
                    name="params.ssp")


def test_archive_folder_and_ssd_load_the_same_system(params_ssp, tmp_path):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(params_ssp) as zf:
        zf.extractall(folder)
    systems = [load_system(params_ssp), load_system(folder), load_system(folder / "SystemStructure.ssd")]
    for s in systems:
        assert list(s.components) == ["src", "g", "p"]
        assert [str(c) for c in s.connections] == ["src.y -> g.u"]
        assert s.parameters == systems[0].parameters
        assert (s.start_time, s.stop_time, s.step_size, s.algorithm, s.order) == (0.5, 1.5, 1e-3, "jacobi",
                                                                                   ["g", "src"])
        assert s.components["g"].path.name == "TstGain.fmu" and s.components["g"].path.is_file()
    assert systems[1].components["g"].path == (folder / "resources" / "TstGain.fmu").resolve()


def test_parameter_precedence_and_types(params_ssp):
    s = load_system(params_ssp)
    # component .ssv < later inline binding < system level (prefix "p." and plain "g.k")
    assert s.parameters["p"] == {"a": 1.0, "b": 2.0, "n": 3, "flag": True, "label": "x<y & z", "c": 3.0}
    assert s.parameters["g"] == {"k": 5.0}
    assert type(s.parameters["p"]["n"]) is int and type(s.parameters["p"]["a"]) is float
    assert s.parameter_origins["p.a"] == "resources/p.ssv"
    assert s.parameter_origins["p.b"] == "inline ssd:ParameterValues"
    assert s.parameter_origins["g.k"] == "system inline ssd:ParameterValues"


def test_connectors_connections_and_transformation(params_ssp):
    s = load_system(params_ssp)
    g = s.components["g"]
    assert g.connectors["u"] == Connector("u", "input", "Real", "m")
    conn = s.connections[0]
    assert (conn.factor, conn.offset, conn.gain, conn.bias) == (2.0, 0.25, 2.0, 0.25)
    assert g.model.feedthrough["y"] == ("u",) and s.components["src"].model.feedthrough["y"] == ()


def test_fmpy_read_ssd_agrees(params_ssp):
    ours = load_system(params_ssp)
    theirs = read_ssd(str(params_ssp))
    assert theirs.version == "1.0"
    comps = {c.name: c for c in theirs.system.elements}
    assert list(comps) == list(ours.components)
    for name, comp in ours.components.items():
        assert comps[name].source == comp.source
        kinds = {(c.name, c.kind) for c in comp.connectors.values()}
        assert {(c.name, c.kind) for c in comps[name].connectors} == kinds
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in theirs.system.connections] == \
        [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in ours.connections]
    sets = [ps for b in comps["p"].parameterBindings for ps in b.parameterValues]
    values = {p.name: (p.type, p.value) for ps in sets for p in ps.parameters}
    assert values["a"] == ("Real", "1.0") and values["n"] == ("Integer", "3") and values["flag"] == ("Boolean", "true")
    assert values["label"] == ("String", "x<y & z")


def test_linear_transformation_in_either_namespace(params_ssp, tmp_path):
    folder = tmp_path / "f"
    with zipfile.ZipFile(params_ssp) as zf:
        zf.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert "<ssc:LinearTransformation" in text
    ssd.write_text(text.replace("<ssc:LinearTransformation", "<ssd:LinearTransformation"))  # as fmpy writes it
    conn = load_system(folder).connections[0]
    assert (conn.factor, conn.offset) == (2.0, 0.25)
    ssd.write_text(re.sub(r'<ssd:LinearTransformation factor="2.0" offset="0.25"/>',
                          '<ssc:LinearTransformation factor="-3"/>', ssd.read_text()))
    conn = load_system(folder).connections[0]
    assert (conn.factor, conn.offset) == (-3.0, 0.0)


def test_unit_conversion_on_connections(make_ssp, tst_fmus, tmp_path):
    # wall.x [m] -> g.u declared in mm: SSP converts units first, then applies the linear transformation
    system = System(name="units", step_size=1e-3, stop_time=0.01,
                    units={"m": Unit("m", {"m": 1}), "mm": Unit("mm", {"m": 1}, factor=1e-3)})
    system.components["wall"] = Component("wall", "resources/TstWallMass.fmu",
                                          connectors={"x": Connector("x", "output", "Real", "m")})
    system.components["g"] = Component("g", "resources/TstGain.fmu",
                                       connectors={"u": Connector("u", "input", "Real", "mm")})
    system.connections = [Connection("wall", "x", "g", "u", factor=2.0, offset=1.0)]
    path = write_ssp(tmp_path / "units.ssp", system, {"resources/TstWallMass.fmu": tst_fmus["TstWallMass"],
                                                      "resources/TstGain.fmu": tst_fmus["TstGain"]})
    assert [u.name for u in read_ssd(str(path)).units] == ["m", "mm"]
    loaded = load_system(path)
    conn = loaded.connections[0]
    assert (conn.gain, conn.bias) == (2.0 * 1000.0, 1.0)
    assert "applied: x2000.0 +1.0" in loaded.describe()
    suppressed = tmp_path / "suppressed.ssp"
    system.connections[0].suppress_unit_conversion = True
    write_ssp(suppressed, system, {"resources/TstWallMass.fmu": tst_fmus["TstWallMass"],
                                   "resources/TstGain.fmu": tst_fmus["TstGain"]})
    assert (load_system(suppressed).connections[0].gain, load_system(suppressed).connections[0].bias) == (2.0, 1.0)
    read_ssd(str(suppressed))
    system.connections[0].suppress_unit_conversion = False
    system.units["mm"] = Unit("mm", {"s": 1})
    write_ssp(tmp_path / "bad.ssp", system, {"resources/TstWallMass.fmu": tst_fmus["TstWallMass"],
                                             "resources/TstGain.fmu": tst_fmus["TstGain"]})
    read_ssd(str(tmp_path / "bad.ssp"))  # schema-valid; the units are what is wrong
    with pytest.raises(SspError, match="units 'm' and 'mm' are not commensurable"):
        load_system(tmp_path / "bad.ssp")


def test_step_size_annotations_and_precedence(params_ssp, tmp_path):
    folder = tmp_path / "f"
    with zipfile.ZipFile(params_ssp) as zf:
        zf.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert load_system(folder).step_origin == "org.trailarm.master annotation"
    # the project annotation wins over the OSP one
    ssd.write_text(text.replace('stepSize="0.001"', 'stepSize="0.002"'))
    s = load_system(folder)
    assert s.step_size == 0.002 and s.step_origin == "org.trailarm.master annotation"
    # without it, the OSP step
    ssd.write_text(re.sub(r'<ssc:Annotation type="org.trailarm.master">.*?</ssc:Annotation>', "", text, flags=re.S))
    s = load_system(folder)
    assert (s.step_size, s.step_origin, s.algorithm, s.order) == (0.001, "OSP annotation", None, None)
    # annotations may also sit at the root
    moved = re.sub(r"<ssd:DefaultExperiment (.*?)>\s*(<ssd:Annotations>.*?</ssd:Annotations>)\s*"
                   r"</ssd:DefaultExperiment>", r"<ssd:DefaultExperiment \1/>\2", text, flags=re.S)
    assert moved != text
    ssd.write_text(moved)
    s = load_system(folder)
    assert (s.step_size, s.algorithm) == (0.001, "jacobi")
    read_ssd_folder = tmp_path / "moved.ssp"
    with zipfile.ZipFile(read_ssd_folder, "w") as zf:
        for f in folder.rglob("*"):
            if f.is_file():
                zf.write(f, f.relative_to(folder).as_posix())
    read_ssd(str(read_ssd_folder))  # still schema-valid


def test_default_experiment_must_be_ordered(params_ssp, tmp_path):
    folder = tmp_path / "f"
    with zipfile.ZipFile(params_ssp) as zf:
        zf.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    ssd.write_text(ssd.read_text().replace('stopTime="1.5"', 'stopTime="0.5"'))
    with pytest.raises(SspError, match=r"stopTime=0.5 must be greater than startTime=0.5"):
        load_system(folder)


def test_describe_lists_components_connections_parameters_step_and_algorithm(params_ssp):
    text = load_system(params_ssp).describe()
    for fragment in ("System 'params'", "step 0.001 s (org.trailarm.master annotation)", "algorithm jacobi",
                     "order g, src", "src: resources/TstSource.fmu [TstSource]", "input               u (Real, m)",
                     "src.y -> g.u  [x2.0 +0.25]", "p.a = 1.0 m  (resources/p.ssv)", "g.k = 5.0  (system",
                     "p.label = 'x<y & z'"):
        assert fragment in text, text


def test_component_names_and_dotted_variables(params_ssp):
    s = load_system(params_ssp, validate=False)
    assert s.components["p"].model is None  # validate=False does not even open the FMUs
    assert s.component_of("p.a") == ("p", "a")
    assert s.component_of("p.sub.var") == ("p", "sub.var")
    with pytest.raises(SspError, match="did you mean 'src'"):
        s.component_of("srx.y")


def test_system_close_removes_the_unpacked_archive(params_ssp):
    s = load_system(params_ssp)
    folder = s.components["g"].path.parent.parent
    assert folder.is_dir()
    s.close()
    assert not folder.exists()


# ---------------------------------------------------------------------------------------------- writing
def test_ssv_round_trip_and_ssd_text(tmp_path):
    data = ssv_xml({"r": 0.1, "i": -4, "b": False, "s": "%d ünïcode", "u": ParameterValue(2.5, "Real", "N")})
    text = data.decode()
    assert '<ssv:Real value="0.1"/>' in text and '<ssv:Integer value="-4"/>' in text
    assert '<ssv:Boolean value="false"/>' in text and '<ssv:Real value="2.5" unit="N"/>' in text
    system = System(name="s", step_size=1e-3, algorithm="gauss-seidel")
    xml = ssd_xml(system).decode()
    assert 'version="1.0"' in xml and "<ssd:SystemStructureDescription" in xml
    assert '<osp:FixedStepAlgorithm baseStepSize="0.001"/>' in xml
    assert 'type="org.trailarm.master"' in xml and 'algorithm="gauss-seidel"' in xml


def test_write_ssp_to_a_folder_and_read_it_back(tst_fmus, tmp_path):
    system = System(name="f", step_size=1e-3, stop_time=0.1)
    system.components["g"] = Component("g", "resources/TstGain.fmu",
                                       bindings=[ParameterBinding(source="resources/g.ssv")])
    out = write_ssp(tmp_path / "folder", system, {"resources/TstGain.fmu": tst_fmus["TstGain"],
                                                  "resources/g.ssv": ssv_xml({"k": 7.0})})
    assert (out / "SystemStructure.ssd").is_file() and (out / "resources" / "TstGain.fmu").is_file()
    assert load_system(out).parameters == {"g": {"k": 7.0}}


@pytest.mark.parametrize("mutate, fragment", [
    (lambda s: setattr(s.components["g"], "source", "./resources/TstGain.fmu"), "without './'"),
    (lambda s: s.components["g"].connectors.update(u=Connector("u", "input", "Real")), "declared but not connected"),
    (lambda s: setattr(s, "step_size", None), "no step size"),
    (lambda s: setattr(s.components["g"], "source", "resources/Other.fmu"), "is not among the resources"),
    (lambda s: s.components["g"].bindings.append(ParameterBinding(source="resources/x.ssv")),
     "parameter file 'resources/x.ssv' is not among the resources"),
])
def test_write_ssp_refuses_packages_outside_the_compatible_subset(tst_fmus, tmp_path, mutate, fragment):
    system = System(name="w", step_size=1e-3)
    system.components["g"] = Component("g", "resources/TstGain.fmu")
    mutate(system)
    with pytest.raises(SspError, match=re.escape(fragment)):
        write_ssp(tmp_path / "w.ssp", system, {"resources/TstGain.fmu": tst_fmus["TstGain"]})
    assert not (tmp_path / "w.ssp").exists()


def test_write_ssp_refuses_unsafe_resource_names(tmp_path):
    with pytest.raises(SspError, match="must be a relative path"):
        write_ssp(tmp_path / "x.ssp", "<x/>", {"../evil.fmu": b""})
    with pytest.raises(SspError, match="must be a relative path"):
        write_ssp(tmp_path / "x.ssp", "<x/>", {"./resources/a.fmu": b""})


def test_write_ssp_accepts_raw_xml(params_ssp, tmp_path):
    with zipfile.ZipFile(params_ssp) as zf:
        xml = zf.read("SystemStructure.ssd")
        resources = {n: zf.read(n) for n in zf.namelist() if n != "SystemStructure.ssd"}
    copy = write_ssp(tmp_path / "copy.ssp", xml, resources)
    read_ssd(str(copy))
    assert load_system(copy).parameters == load_system(params_ssp).parameters
