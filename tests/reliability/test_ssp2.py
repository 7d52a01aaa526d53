"""SSP 2.0 documents: validated against the 2.0 XSDs (pyssp-standard) and run like their 1.0 twin."""

from __future__ import annotations

from pathlib import Path

import pytest
from _hostile import record_case, write_system

from orchestrator.cli import main
from orchestrator.errors import DefinitionError, SspError
from orchestrator.ssp import read_ssp


def test_ssp2_system_runs_like_its_ssp1_twin(tmp_path, hostile_fmu, capsys):
    one = write_system(tmp_path / "v1", hostile_fmu, version="1.0")
    two = write_system(tmp_path / "v2", hostile_fmu, version="2.0")
    assert main(["run", str(one), "--out", str(tmp_path / "one.csv")]) == 0
    assert main(["run", str(two), "--out", str(tmp_path / "two.csv")]) == 0
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()
    assert len((tmp_path / "two.csv").read_text().splitlines()) == 102  # header + t = 0 .. 1 s


def test_ssp2_schema_errors_name_the_version(tmp_path, hostile_fmu):
    two = write_system(tmp_path / "v2", hostile_fmu, version="2.0")
    ssd = two / "SystemStructure.ssd"
    ssd.write_text(ssd.read_text().replace('kind="output"><ssc:Real/>', 'kind="sideways"><ssc:Real/>', 1))
    with pytest.raises(SspError, match=r"schema validation failed \(SSP 2\.0 XSD\): .*SystemStructure\.ssd:\d+"):
        read_ssp(two)


def test_unknown_ssp_version_is_refused(tmp_path, hostile_fmu, capsys):
    three = write_system(tmp_path / "v3", hostile_fmu, version="3.0")
    assert main(["run", str(three)]) == 2
    err = capsys.readouterr().err.strip()
    assert "version='3.0'" in err and "SSP 1.0 and 2.0 are read" in err and len(err.splitlines()) == 1
    record_case("SSD attribute", "version='3.0'", clear_error=True, message=err)


NESTED = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:rc="urn:rotorcosim" version="2.0" name="nested">
<ssd:System name="top">
 <ssd:Connectors><ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
 <ssd:Elements>
  <ssd:Component name="ramp" source="resources/Ramp.fmu">
   <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
  </ssd:Component>
  <ssd:System name="sub">
   <ssd:Connectors>
    <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
    <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
   </ssd:Connectors>
   {sub_bindings}
   <ssd:Elements>
    <ssd:Component name="g1" source="resources/Gain.fmu">
     <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
      <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
     {g1_bindings}
    </ssd:Component>
    <ssd:Component name="g2" source="resources/Gain.fmu">
     <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
      <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
     {g2_bindings}
    </ssd:Component>
   </ssd:Elements>
   <ssd:Connections>
    <ssd:Connection startConnector="u" endElement="g1" endConnector="u"/>
    <ssd:Connection startElement="g1" startConnector="y" endElement="g2" endConnector="u"/>
    <ssd:Connection startElement="g2" startConnector="y" endConnector="y"/>
   </ssd:Connections>
  </ssd:System>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startElement="ramp" startConnector="y" endElement="sub" endConnector="u">
   <ssc:LinearTransformation factor="10" offset="1"/></ssd:Connection>
  <ssd:Connection startElement="sub" startConnector="y" endConnector="out"/>
 </ssd:Connections>
</ssd:System>
<ssd:DefaultExperiment startTime="0.0" stopTime="1.0">
 <ssd:Annotations><ssc:Annotation type="org.rotorcosim.step"><rc:Step size="0.125"/></ssc:Annotation>
 </ssd:Annotations>
</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def _bind(values: dict) -> str:
    params = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
                     for k, v in values.items())
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="2.0" name="p"><ssv:Parameters>{params}</ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


@pytest.fixture(scope="module")
def gain_and_ramp(tmp_path_factory):
    from _hostile import ROOT
    from pythonfmu import FmuBuilder

    out = tmp_path_factory.mktemp("gain_ramp")
    src = ROOT / "tests" / "orchestrator" / "fmu_sources"
    return {n: FmuBuilder.build_FMU(src / f"{n}.py", dest=out) for n in ("Gain", "Ramp")}


def test_ssp2_nested_subsystem_runs(tmp_path, gain_and_ramp, capsys):
    """ramp -> [sub: g1 -> g2] -> out with factor 10, offset 1 on the way in; g1.k = 2, g2.k = 3.

    g2 has k = 5 at component level and k = 3 from the subsystem's bindings (higher level wins). Jacobi at
    h = 1/8 s (exact in binary): each of the three component connections adds one step of delay, so
    out(t_n) = 3 * 2 * (10 * t_{n-2} + 1) for n >= 2, and the values before are those of the zero start.
    """
    import shutil

    from orchestrator.master import load_system, simulate

    (tmp_path / "resources").mkdir()
    for name, fmu in gain_and_ramp.items():
        shutil.copy(fmu, tmp_path / "resources" / f"{name}.fmu")
    (tmp_path / "SystemStructure.ssd").write_text(NESTED.format(
        sub_bindings=_bind({"g2.k": 3.0}), g1_bindings=_bind({"k": 2.0}), g2_bindings=_bind({"k": 5.0})))
    with load_system(tmp_path) as system:
        assert system.components == ("ramp", "sub.g1", "sub.g2")
        assert system.structure.parameters["sub.g2"]["k"].value == 3.0
        link = next(ln for ln in system.links if ln.end == "sub.g1.u")
        assert (link.start, link.factor, link.offset) == ("ramp.y", 10.0, 1.0)
        result = simulate(system, stop_time=1.0, step_size=0.125, algorithm="jacobi")
    t = result.time
    expected = [6.0 * (10.0 * (t[n] - 0.25) + 1.0) for n in range(2, len(t))]
    assert list(result["out"][2:]) == expected  # exact: every number is a binary fraction
    record_case("SSP", "nested subsystem flattened and run", clear_error=True)


def test_nested_system_runs_the_same_in_libcosim(tmp_path, gain_and_ramp):
    """export_flat writes the flattened system (components 'sub.g1', 'sub.g2'); libcosim gives the same
    numbers as the master, exactly (libcosim's rows start at t = h)."""
    import shutil

    from orchestrator.libcosim import run_libcosim_isolated
    from orchestrator.master import load_system, simulate

    (tmp_path / "resources").mkdir()
    for name, fmu in gain_and_ramp.items():
        shutil.copy(fmu, tmp_path / "resources" / f"{name}.fmu")
    (tmp_path / "SystemStructure.ssd").write_text(NESTED.format(
        sub_bindings=_bind({"g2.k": 3.0}), g1_bindings=_bind({"k": 2.0}), g2_bindings=""))
    with load_system(tmp_path) as system:
        ours = simulate(system, stop_time=1.0, step_size=0.125, algorithm="jacobi")
    theirs = run_libcosim_isolated(tmp_path, stop_time=1.0, step_size=0.125, record=["out"])
    assert list(theirs.time) == list(ours.time[1:])
    assert list(theirs["out"]) == list(ours["out"][1:])
    record_case("SSP", "nested subsystem in libcosim (export_flat)", clear_error=True)


def test_nested_connector_driven_twice_is_refused(tmp_path, gain_and_ramp):
    text = NESTED.format(sub_bindings="", g1_bindings="", g2_bindings="").replace(
        '<ssd:Connection startElement="sub" startConnector="y" endConnector="out"/>',
        '<ssd:Connection startElement="sub" startConnector="y" endConnector="out"/>'
        '<ssd:Connection startElement="ramp" startConnector="y" endElement="sub" endConnector="u"/>')
    (tmp_path / "SystemStructure.ssd").write_text(text)
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:\d+: subsystem connector sub\.u is driven twice"):
        read_ssp(tmp_path)


SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="2.0"
  name="gains"><ssv:Parameters>
 <ssv:Parameter name="gain_in"><ssv:Real value="0.25"/></ssv:Parameter>
 <ssv:Parameter name="gain_out"><ssv:Real value="3"/></ssv:Parameter>
 <ssv:Parameter name="ramp.slope"><ssv:Real value="0.5"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet>
"""
SSM = """<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="2.0">
 <ssm:MappingEntry source="gain_in" target="sub.g1.k"><ssc:LinearTransformation factor="8" offset="0"/>
 </ssm:MappingEntry>
 <ssm:MappingEntry source="gain_out" target="sub.g2.k"/>
</ssm:ParameterMapping>
"""
TOP_BINDING = ('<ssd:ParameterBindings><ssd:ParameterBinding source="resources/gains.ssv">'
               '<ssd:ParameterMapping source="resources/gains.ssm"/></ssd:ParameterBinding>'
               '</ssd:ParameterBindings>')


def _with_top_binding(text: str) -> str:
    """The nested system with TOP_BINDING on the top-level system (before its Elements)."""
    anchor = ' <ssd:Elements>\n  <ssd:Component name="ramp"'
    assert text.count(anchor) == 1
    return text.replace(anchor, f" {TOP_BINDING}\n{anchor}")


def test_ssm_parameter_mapping_renames_and_transforms(tmp_path, gain_and_ramp):
    """gains.ssv (gain_in = 0.25, gain_out = 3, ramp.slope = 0.5) through gains.ssm: sub.g1.k = 8 * 0.25 = 2,
    sub.g2.k = 3 (renamed only), ramp.slope by its own name; the top-level binding beats the subsystem's."""
    import shutil

    from orchestrator.master import load_system, simulate

    (tmp_path / "resources").mkdir()
    for name, fmu in gain_and_ramp.items():
        shutil.copy(fmu, tmp_path / "resources" / f"{name}.fmu")
    (tmp_path / "resources" / "gains.ssv").write_text(SSV)
    (tmp_path / "resources" / "gains.ssm").write_text(SSM)
    text = NESTED.format(sub_bindings=_bind({"g2.k": 7.0}), g1_bindings="", g2_bindings="")
    text = _with_top_binding(text)
    (tmp_path / "SystemStructure.ssd").write_text(text)
    with load_system(tmp_path) as system:
        p = system.structure.parameters
        assert (p["sub.g1"]["k"].value, p["sub.g2"]["k"].value, p["ramp"]["slope"].value) == (2.0, 3.0, 0.5)
        result = simulate(system, stop_time=1.0, step_size=0.125, algorithm="jacobi")
    t = result.time
    assert list(result["out"][2:]) == [6.0 * (10.0 * 0.5 * (t[n] - 0.25) + 1.0) for n in range(2, len(t))]
    record_case("SSP", ".ssm parameter mapping with a LinearTransformation", clear_error=True)


def test_ssm_table_of_another_type_is_refused(tmp_path, gain_and_ramp):
    """A Real parameter through an IntegerMappingTransformation: refused with both files and lines (the
    tables themselves are run in test_ssp_values.py)."""
    (tmp_path / "resources").mkdir()
    (tmp_path / "resources" / "gains.ssv").write_text(SSV)
    (tmp_path / "resources" / "gains.ssm").write_text(SSM.replace(
        '<ssm:MappingEntry source="gain_out" target="sub.g2.k"/>',
        '<ssm:MappingEntry source="gain_out" target="sub.g2.k"><ssc:IntegerMappingTransformation>'
        '<ssc:MapEntry source="1" target="2"/></ssc:IntegerMappingTransformation></ssm:MappingEntry>'))
    text = _with_top_binding(NESTED.format(sub_bindings="", g1_bindings="", g2_bindings=""))
    (tmp_path / "SystemStructure.ssd").write_text(text)
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:\d+: mapping of 'gain_out' \(.*gains\.ssm:\d+\): an "
                                       r"ssc:IntegerMappingTransformation needs an Integer value, not Real"):
        read_ssp(tmp_path)


SWITCH_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="2.0" name="switch">
<ssd:System name="top">
 <ssd:Connectors>
  <ssd:Connector name="n" kind="input"><ssc:Integer/></ssd:Connector>
  <ssd:Connector name="on" kind="input"><ssc:Boolean/></ssd:Connector>
  <ssd:Connector name="n_out" kind="output"><ssc:Integer/></ssd:Connector>
  <ssd:Connector name="on_out" kind="output"><ssc:Boolean/></ssd:Connector>
  <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
 </ssd:Connectors>
 <ssd:Elements>
  <ssd:Component name="sw" source="resources/Switch.fmu">
   <ssd:Connectors>
    <ssd:Connector name="n" kind="input"><ssc:Integer/></ssd:Connector>
    <ssd:Connector name="on" kind="input"><ssc:Boolean/></ssd:Connector>
    <ssd:Connector name="n_out" kind="output"><ssc:Integer/></ssd:Connector>
    <ssd:Connector name="on_out" kind="output"><ssc:Boolean/></ssd:Connector>
    <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
   </ssd:Connectors>
  </ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startConnector="n" endElement="sw" endConnector="n"/>
  <ssd:Connection startConnector="on" endElement="sw" endConnector="on"/>
  <ssd:Connection startElement="sw" startConnector="n_out" endConnector="n_out"/>
  <ssd:Connection startElement="sw" startConnector="on_out" endConnector="on_out"/>
  <ssd:Connection startElement="sw" startConnector="y" endConnector="y"/>
 </ssd:Connections>
</ssd:System>
</ssd:SystemStructureDescription>
"""


@pytest.fixture(scope="module")
def switch_system(tmp_path_factory):
    from pythonfmu import FmuBuilder

    out = tmp_path_factory.mktemp("switch")
    FmuBuilder.build_FMU(Path(__file__).parent / "fmu_sources" / "Switch.py", dest=out / "resources")
    (out / "SystemStructure.ssd").write_text(SWITCH_SSD)
    return out


def test_integer_and_boolean_system_connectors(switch_system):
    """Jacobi: the inputs of t_n are held over the step, so outputs at t_{n+1} are f(inputs at t_n):
    n_out = 2 n, on_out = not on, y = n if on else -n."""
    import numpy as np

    from orchestrator.master import load_system, simulate

    n, on = np.array([0, 1, 2, 3, 4.0]), np.array([0, 1, 0, 1, 1.0])
    with load_system(switch_system) as system:
        r = simulate(system, stop_time=0.5, step_size=0.125, inputs={"n": n, "on": on})
        assert list(r["n_out"][1:]) == list(2 * n[:-1])
        assert list(r["on_out"][1:]) == list(1 - on[:-1])
        assert list(r["y"][1:]) == list(np.where(on[:-1] == 1, n[:-1], -n[:-1]))
        with pytest.raises(DefinitionError, match=r"inputs\['n'\]: Integer system input given 0\.5"):
            simulate(system, stop_time=0.5, step_size=0.125, inputs={"n": n + 0.5})
        with pytest.raises(DefinitionError, match=r"inputs\['on'\]: Boolean system input given 2\.0"):
            simulate(system, stop_time=0.5, step_size=0.125, inputs={"on": 2 * on})
    record_case("SSP", "Integer/Boolean system connectors", clear_error=True)


PARAM_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="2.0" name="param">
<ssd:System name="top">
 <ssd:Connectors>
  <ssd:Connector name="K" kind="parameter"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector>
 </ssd:Connectors>
 {binding}
 <ssd:Elements>
  <ssd:Component name="ramp" source="resources/Ramp.fmu">
   <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
  </ssd:Component>
  <ssd:Component name="g" source="resources/Gain.fmu">
   <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
    <ssd:Connector name="k" kind="parameter"><ssc:Real/></ssd:Connector>
    <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
  </ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startConnector="K" endElement="g" endConnector="k">
   <ssc:LinearTransformation factor="0.5" offset="0"/></ssd:Connection>
  <ssd:Connection startElement="ramp" startConnector="y" endElement="g" endConnector="u"/>
  <ssd:Connection startElement="g" startConnector="y" endConnector="out"/>
 </ssd:Connections>
</ssd:System>
</ssd:SystemStructureDescription>
"""


def test_system_parameter_connector_binds_component_parameter(tmp_path, gain_and_ramp):
    """System connector K (kind parameter) = 4, connected to g.k through factor 0.5: k = 2; --param K=10
    gives k = 5. Jacobi at h = 1/8: out(t_n) = k t_{n-1}."""
    import shutil

    from orchestrator.master import load_system, simulate

    (tmp_path / "resources").mkdir()
    for name, fmu in gain_and_ramp.items():
        shutil.copy(fmu, tmp_path / "resources" / f"{name}.fmu")
    (tmp_path / "SystemStructure.ssd").write_text(PARAM_SSD.format(binding=_bind({"K": 4.0})))
    for overrides, k in ((None, 2.0), ({"K": "10"}, 5.0)):
        with load_system(tmp_path, overrides=overrides) as system:
            assert system.structure.parameters["g"]["k"].value == k
            assert "K" not in [c.name for c in system.structure.connectors]
            r = simulate(system, stop_time=1.0, step_size=0.125, algorithm="jacobi")
        assert list(r["out"][1:]) == [k * t for t in r.time[:-1]]
    (tmp_path / "SystemStructure.ssd").write_text(PARAM_SSD.format(binding=""))
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:\d+: connection K -> g\.k: system parameter 'K' "
                                       r"has no value"):
        read_ssp(tmp_path)
    record_case("SSP", "system parameter connector bound to a component parameter", clear_error=True)


def _enumerated_switch(folder: Path, switch_system: Path) -> Path:
    """The switch system with ``n`` and ``n_out`` declared as FMI Enumerations (type Mode: 1..8) in the FMU
    and as ssc:Enumeration connectors in the SSD (pythonfmu moves them with fmi2Get/SetInteger, as FMI does)."""
    import re
    import shutil
    import zipfile

    shutil.copytree(switch_system, folder)
    fmu = folder / "resources" / "Switch.fmu"
    src = fmu.read_bytes()
    (folder / "orig.fmu").write_bytes(src)
    with zipfile.ZipFile(folder / "orig.fmu") as zin, zipfile.ZipFile(fmu, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                xml = data.decode()
                items = "".join(f'<Item name="m{i}" value="{i}"/>' for i in range(1, 9))
                xml = xml.replace("<LogCategories>", '<TypeDefinitions><SimpleType name="Mode"><Enumeration>'
                                  f"{items}</Enumeration></SimpleType></TypeDefinitions><LogCategories>", 1)
                xml = re.sub(r'(name="n" valueReference="0" causality="input">\s*)<Integer start="0"/>',
                             r'\1<Enumeration declaredType="Mode" start="1"/>', xml)
                xml = re.sub(r'(name="n_out" valueReference="2" causality="output">\s*)<Integer/>',
                             r'\1<Enumeration declaredType="Mode"/>', xml)
                assert xml.count("declaredType") == 2
                data = xml.encode()
            zout.writestr(info, data)
    (folder / "orig.fmu").unlink()
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    for name in ("n", "n_out"):
        text = text.replace(f'<ssd:Connector name="{name}" kind="input"><ssc:Integer/>',
                            f'<ssd:Connector name="{name}" kind="input"><ssc:Enumeration name="Mode"/>')
        text = text.replace(f'<ssd:Connector name="{name}" kind="output"><ssc:Integer/>',
                            f'<ssd:Connector name="{name}" kind="output"><ssc:Enumeration name="Mode"/>')
    assert text.count("ssc:Enumeration") == 4
    ssd.write_text(text)
    return folder


def test_enumeration_connectors(tmp_path, switch_system):
    """Enumeration values travel as integers: n_out = 2 n (Jacobi, one step later), as for Integer."""
    import numpy as np

    from orchestrator.master import load_system, simulate

    folder = _enumerated_switch(tmp_path / "enum", switch_system)
    n, on = np.array([1, 2, 3, 4, 1.0]), np.ones(5)
    with load_system(folder) as system:
        assert system.descriptions["sw"].variables["n"].type == "Integer"
        r = simulate(system, stop_time=0.5, step_size=0.125, inputs={"n": n, "on": on})
    assert list(r["n_out"][1:]) == list(2 * n[:-1])
    assert list(r["y"][1:]) == list(n[:-1])
    record_case("SSP", "Enumeration connectors", clear_error=True)
