"""Every validation error is refused before running, with a message naming the element (and the fix).

Each test starts from a valid generated SSP (``src -> p -> g``) and injects exactly one fault into its
``SystemStructure.ssd`` (or its files), then asserts the error text.
"""

from __future__ import annotations

import io
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from trailarm.cosim.fmi import CosimError
from trailarm.cosim.master import Master, simulate
from trailarm.cosim.recorder import Recorder
from trailarm.cosim.ssp import ParameterBinding, ParameterValue, SspError, load_system, ssv_xml

CONNECTION_SRC_P = '<ssd:Connection startElement="src" startConnector="y" endElement="p" endConnector="u"/>'
CONNECTION_P_G = '<ssd:Connection startElement="p" startConnector="y" endElement="g" endConnector="u"/>'
G_U = '<ssd:Connector name="u" kind="input"><ssc:Real unit="m"/>'
INLINE_K = '<ssv:Parameter name="k"><ssv:Real value="3.0"/>'
IN_G = '<ssd:Component name="g"'
OSP = 'baseStepSize="0.001"'


@pytest.fixture
def base(make_ssp):
    """A valid system: src (TstSource, .ssv) -> p (TstPass) -> g (TstGain, inline k)."""
    return make_ssp({"src": "TstSource", "p": "TstPass", "g": "TstGain"}, ["src.y -> p.u", "p.y -> g.u"],
                    stop_time=0.01, resources={"resources/src.ssv": ssv_xml({"offset": 1.0})},
                    bindings={"src": [ParameterBinding(source="resources/src.ssv")],
                              "g": [ParameterBinding({"k": ParameterValue(3.0)})]})


def patched(path: Path, *replacements: tuple[str, ...], extra: dict[str, bytes] | None = None,
            drop: tuple[str, ...] = ()) -> Path:
    """A copy of the SSP with text replacements in its SSD (whitespace between tags removed first; an optional third
    item anchors the replacement to its first occurrence after that text), extra archive entries, entries dropped."""
    with zipfile.ZipFile(path) as zf:
        entries = {name: zf.read(name) for name in zf.namelist()}
    ssd = re.sub(r">\s+<", "><", entries["SystemStructure.ssd"].decode())
    for old, new, *anchor in replacements:
        start = ssd.index(anchor[0]) if anchor else 0
        at = ssd.find(old, start)
        assert at >= 0, f"{old!r} not in the SSD:\n{ssd}"
        ssd = ssd[:at] + new + ssd[at + len(old):]
    entries["SystemStructure.ssd"] = ssd.encode()
    entries.update(extra or {})
    out = path.with_name(f"patched_{path.name}")
    with zipfile.ZipFile(out, "w") as zf:
        for name, data in entries.items():
            if name not in drop:
                zf.writestr(name, data)
    return out


def refused(path, *fragments: str) -> str:
    with pytest.raises(SspError) as info:
        load_system(path)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_the_base_system_is_valid(base):
    assert simulate(base).status == "completed"


# ---------------------------------------------------------------------------------------------- topology
def test_unknown_component_in_a_connection(base):
    bad = patched(base, (CONNECTION_P_G, CONNECTION_P_G.replace('endElement="g"', 'endElement="gg"')))
    refused(bad, "connection 2 (p.y -> gg.u)", "endElement 'gg' is not a component", "did you mean 'g'")


def test_connector_that_is_not_a_variable_of_the_fmu(base):
    bad = patched(base, (G_U, G_U.replace('name="u"', 'name="uu"'), IN_G))
    refused(bad, "component 'g'", "connector 'uu' is not a variable of the FMU TstGain", "did you mean 'u'")


def test_connector_kind_not_matching_the_causality(base):
    bad = patched(base, (G_U, G_U.replace('kind="input"', 'kind="output"'), IN_G))
    refused(bad, "component 'g'", "connector 'u' has kind 'output'", "causality 'input'", 'set kind="input"')


def test_connector_type_not_matching_the_variable_type(base):
    bad = patched(base, (G_U, G_U.replace('<ssc:Real unit="m"/>', '<ssc:Integer/>'), IN_G))
    refused(bad, "component 'g'", "connector 'u' is ssc:Integer but FMU variable 'u' of TstGain is Real")


def test_connection_in_the_wrong_direction(base):
    reverse = '<ssd:Connection startElement="g" startConnector="u" endElement="p" endConnector="y"/>'
    refused(patched(base, (CONNECTION_P_G, reverse)), "connection 2 (g.u -> p.y)", "wrong direction",
            "starts at input 'g.u' and ends at output 'p.y'", "look swapped")


def test_input_fed_twice(base):
    twice = CONNECTION_P_G + '<ssd:Connection startElement="src" startConnector="y" endElement="g" endConnector="u"/>'
    refused(patched(base, (CONNECTION_P_G, twice)), "input 'g.u' is fed by 2 connections", "p.y -> g.u",
            "src.y -> g.u")


def test_undeclared_connector_in_a_connection(base):
    bad = patched(base, (CONNECTION_SRC_P, CONNECTION_SRC_P.replace('startConnector="y"', 'startConnector="count"')))
    refused(bad, "component 'src' declares no connector 'count'", '<ssd:Connector name="count" kind="output">')


def test_units_that_cannot_be_converted(make_ssp):
    path = make_ssp({"coupled": "TstCoupledMass", "g": "TstGain"}, ["coupled.F -> g.u"], stop_time=0.01)
    refused(path, "connection 1 (coupled.F -> g.u)", "units differ", "'N'", "suppressUnitConversion")


# ---------------------------------------------------------------------------------------------- FMU files
def test_missing_fmu_file(base):
    bad = patched(base, ('source="resources/TstGain.fmu"', 'source="resources/Missing.fmu"'))
    refused(bad, "component 'g'", "FMU file 'resources/Missing.fmu' not found")


def _fake_fmu(xml: str) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return buf.getvalue()


FMI3 = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="3.0" modelName="Fake" instantiationToken="{x}">'
        '<CoSimulation modelIdentifier="Fake"/><ModelVariables/><ModelStructure/></fmiModelDescription>')
ME_ONLY = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="Fake" guid="{x}">'
           '<ModelExchange modelIdentifier="Fake"/><ModelVariables/><ModelStructure/></fmiModelDescription>')


@pytest.mark.parametrize("content, fragment", [
    (_fake_fmu(FMI3), "is an FMI 3.0 FMU; this master runs FMI 2.0 co-simulation FMUs only"),
    (_fake_fmu(ME_ONLY), "has no CoSimulation interface"),
    (b"not a zip", "is not an FMU (not a ZIP archive)"),
])
def test_fmu_that_is_not_fmi2_cosimulation(base, content, fragment):
    bad = patched(base, ('source="resources/TstGain.fmu"', 'source="resources/Fake.fmu"'),
                  extra={"resources/Fake.fmu": content})
    refused(bad, "component 'g' (source 'resources/Fake.fmu')", "Fake.fmu", fragment)


# ---------------------------------------------------------------------------------------------- parameters
def test_binding_of_an_unknown_variable_suggests_close_names(base):
    refused(patched(base, (INLINE_K, INLINE_K.replace('name="k"', 'name="kk"'))),
            "component 'g' binding inline ssd:ParameterValues", "has no variable 'kk'", "did you mean 'k'")
    bad = patched(base, extra={"resources/src.ssv": ssv_xml({"ofset": 1.0})})
    refused(bad, "resources/src.ssv", "FMU TstSource of component 'src' has no variable 'ofset'",
            "did you mean 'offset'")


def test_system_binding_of_an_unknown_component(make_ssp):
    path = make_ssp({"g": "TstGain"}, [], stop_time=0.01,
                    system_bindings=[ParameterBinding({"gg.k": ParameterValue(1.0)})])
    refused(path, "system binding", "'gg.k' does not start with a component name", "did you mean 'g'")


def test_binding_value_of_the_wrong_type(base):
    refused(patched(base, (INLINE_K, INLINE_K.replace('<ssv:Real value="3.0"/>', '<ssv:Boolean value="true"/>'))),
            "parameter 'k'", "value True is ssv:Boolean but FMU variable 'k' is Real")
    refused(patched(base, (INLINE_K, INLINE_K.replace('value="3.0"', 'value="three"'))),
            "parameter 'k'", "value 'three' is not a valid ssv:Real")
    refused(patched(base, (INLINE_K, INLINE_K.replace('name="k"', 'name="y"'))),
            "variable 'g.y' (causality output", "cannot be set by a parameter binding")


def test_override_of_an_unknown_name_or_with_a_wrong_value(base):
    with pytest.raises(SspError, match=r"parameter override 'g.kk'.*has no variable 'kk'; did you mean 'g.k'"):
        Master(base, params={"g.kk": 1.0})
    with pytest.raises(SspError, match=r"'gg.k' does not start with a component name.*did you mean 'g'"):
        Master(base, params={"gg.k": 1.0})
    with pytest.raises(SspError, match=r"'src.discard_at'.*ssv:Real but FMU variable 'discard_at' is Integer"):
        Master(base, params={"src.discard_at": 1.5})
    with pytest.raises(SspError, match=r"'g.k'.*value 'abc' is not a valid ssv:Real"):
        Master(base, params={"g.k": "abc"})


def test_missing_or_broken_parameter_file(base):
    refused(patched(base, drop=("resources/src.ssv",)), "component 'src' parameter binding 'resources/src.ssv'",
            "src.ssv not found")
    refused(patched(base, extra={"resources/src.ssv": b"<ssv:ParameterSet"}), "resources/src.ssv", "invalid XML")


# ---------------------------------------------------------------------------------------------- step, order
def test_missing_step_size(base):
    no_step = patched(base, ('<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
                             '<osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm></ssc:Annotation>'
                             '</ssd:Annotations>', ""))
    system = load_system(no_step)
    assert system.step_size is None
    with pytest.raises(SspError, match="no step size: add the OSP annotation"):
        Master(system)
    assert Master(system, step_size=1e-3).step_size == 1e-3


@pytest.mark.parametrize("value, fragment", [("0", "must be a finite number > 0"), ("-1e-3", "> 0"),
                                             ("abc", "baseStepSize='abc' is not a number"),
                                             ("nan", "must be a finite number")])
def test_invalid_step_size(base, value, fragment):
    refused(patched(base, (OSP, f'baseStepSize="{value}"')), "OSP annotation osp:FixedStepAlgorithm", fragment)


def test_invalid_step_size_argument(base):
    with pytest.raises(SspError, match="step size -0.001 s is invalid"):
        Master(base, step_size=-1e-3)


def test_step_size_the_fmu_refuses_stops_with_its_message(base):
    res = simulate(base, step_size=1.5e-3)  # no integer multiple of the components' 1 ms step
    assert res.status == "stopped" and len(res.time) == 1
    assert "component 'src'" in res.error and "communication step size 0.0015 s refused" in res.error
    assert "fmi2Error" in res.error


def test_commensurate_step_is_substepped_with_inputs_held(base):
    """A 2 ms master step = two 1 ms FMU steps: src's counter output y advances by 2 per communication step."""
    fine, coarse = simulate(base, step_size=1e-3), simulate(base, step_size=2e-3)
    assert fine.status == coarse.status == "completed"
    np.testing.assert_array_equal(coarse.time, fine.time[::2])
    np.testing.assert_array_equal(coarse["src.y"], fine["src.y"][::2])


def test_invalid_algorithm_and_order(base):
    with pytest.raises(SspError, match="algorithm 'rk4' is not one of gauss-seidel, jacobi"):
        Master(base, algorithm="rk4")
    annotation = ('<ssc:Annotation type="org.trailarm.master"><tam:Master xmlns:tam="urn:x" '
                  'order="src g q"/></ssc:Annotation>')
    end = "</ssd:Annotations>"
    refused(patched(base, (end, annotation + end)), "order", "'q' is not a component", "components: src, p, g")
    annotation = annotation.replace('order="src g q"', 'algorithm="newton"')
    refused(patched(base, (end, annotation + end)), "org.trailarm.master", "algorithm='newton' is not one of")


def test_algebraic_loop_that_does_not_converge(make_ssp):
    path = make_ssp({"g1": "TstGain", "g2": "TstGain"}, ["g1.y -> g2.u", "g2.y -> g1.u"], stop_time=0.01,
                    bindings={"g1": [ParameterBinding({"u": ParameterValue(1.0)})],
                              "g2": [ParameterBinding({"u": ParameterValue(1.0)})]})  # y1 = 4 y1 diverges
    with pytest.raises(CosimError, match=r"algebraic loop g1.u -> g1.y -> g2.u -> g2.y -> g1.u did not converge"):
        simulate(path, max_init_iterations=20)


def test_recording_an_unknown_variable(base):
    with pytest.raises(KeyError, match=r"has no variable 'yy'; did you mean 'g.y'"):
        simulate(base, observers=[Recorder(["g.yy"])])


# ---------------------------------------------------------------------------------------------- archives
def test_archive_that_is_not_a_zip(tmp_path):
    bad = tmp_path / "broken.ssp"
    bad.write_text("hello")
    refused(bad, str(bad), "not an SSP package (not a ZIP archive)")


def test_archive_without_system_structure(base):
    refused(patched(base, drop=("SystemStructure.ssd",)), "patched_system.ssp", "has no SystemStructure.ssd")


def test_invalid_xml_names_the_file(base, tmp_path):
    bad = patched(base, ("</ssd:SystemStructureDescription>", "</ssd:SystemStructure>"))
    refused(bad, "SystemStructure.ssd", "invalid XML")
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "SystemStructure.ssd").write_text("<ssd:oops")
    refused(folder, str(folder / "SystemStructure.ssd"), "invalid XML")
    refused(tmp_path, str(tmp_path), "has no SystemStructure.ssd")


def test_wrong_root_and_unsupported_features(base):
    refused(patched(base, ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
                           'xmlns:ssd="urn:not-ssp"')), "expected ssd:SystemStructureDescription")
    refused(patched(base, ('version="1.0"', 'version="3.0"')), "SSD version '3.0' is not supported")
    nested = '<ssd:Elements><ssd:System name="sub"/>'
    refused(patched(base, ("<ssd:Elements>", nested)), "<System name='sub'> is not supported")
    refused(patched(base, ('type="application/x-fmu-sharedlibrary" source="resources/TstGain.fmu"',
                           'type="application/x-ssp-package" source="resources/TstGain.fmu"')),
            "component 'g' has type 'application/x-ssp-package'")
