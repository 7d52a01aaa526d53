"""SSP parameter values of every type: Enumeration values in .ssv, Boolean/Integer/Enumeration mapping tables in
.ssm, and parameter connectors of nested subsystems; SSP 1.0 and 2.0, run through our master (and libcosim).

The test FMU ``Selector`` (fmu_sources/Selector.py) folds its parameters into one output,
``y = gain * (100 mode + count) * (-1 if flip else 1)``, so each run's y (exact in binary) says which value
every parameter got. ``mode`` is declared an FMI Enumeration (type Mode, items m1 = 1 .. m8 = 8; the items
and their values are the FMU's, the SSP files name them only).
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import pytest
from _hostile import record_case

from orchestrator.cli import main
from orchestrator.errors import SspError, WiringError
from orchestrator.master import load_system, simulate

HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:rc="urn:rotorcosim" version="{version}" name="values">
"""
TAIL = """<ssd:DefaultExperiment startTime="0.0" stopTime="0.5">
 <ssd:Annotations><ssc:Annotation type="org.rotorcosim.step"><rc:Step size="0.125"/></ssc:Annotation>
 </ssd:Annotations>
</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
SEL = """<ssd:Component name="sel" source="{source}">
   <ssd:Connectors>{connectors}<ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
  </ssd:Component>"""
FLAT = HEAD + """<ssd:System name="top">
 <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
 {binding}
 <ssd:Elements>
  """ + SEL.format(source="resources/Selector.fmu", connectors="") + """
 </ssd:Elements>
 <ssd:Connections><ssd:Connection startElement="sel" startConnector="y" endConnector="y"/></ssd:Connections>
</ssd:System>
""" + TAIL

SSV_ENUM = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="{version}"
  name="set"><ssv:Parameters>{parameters}</ssv:Parameters></ssv:ParameterSet>
"""


def _p(name: str, kind: str, value) -> str:
    return f'<ssv:Parameter name="{name}"><ssv:{kind} value="{value}"/></ssv:Parameter>'


def _binding(source: str = "resources/set.ssv", mapping: str | None = None) -> str:
    inner = f'<ssd:ParameterMapping source="{mapping}"/>' if mapping else ""
    return (f'<ssd:ParameterBindings><ssd:ParameterBinding source="{source}">{inner}</ssd:ParameterBinding>'
            "</ssd:ParameterBindings>")


@pytest.fixture(scope="module")
def selector_fmu(tmp_path_factory) -> Path:
    """Selector.fmu with ``mode`` declared as the Enumeration type Mode (m1 = 1 .. m8 = 8)."""
    from pythonfmu import FmuBuilder

    out = tmp_path_factory.mktemp("selector")
    built = Path(FmuBuilder.build_FMU(Path(__file__).parent / "fmu_sources" / "Selector.py", dest=out / "built"))
    fmu = out / "Selector.fmu"
    with zipfile.ZipFile(built) as zin, zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                xml = data.decode()
                items = "".join(f'<Item name="m{i}" value="{i}"/>' for i in range(1, 9))
                xml = xml.replace("<LogCategories>", '<TypeDefinitions><SimpleType name="Mode"><Enumeration>'
                                  f"{items}</Enumeration></SimpleType></TypeDefinitions><LogCategories>", 1)
                xml, n = re.subn(r'(name="mode" valueReference="0" causality="parameter" variability="fixed">\s*)'
                                 r'<Integer start="1"/>', r'\1<Enumeration declaredType="Mode" start="1"/>', xml)
                assert n == 1
                data = xml.encode()
            zout.writestr(info, data)
    return fmu


def _system(folder: Path, fmu: Path, ssd: str, **files: str) -> Path:
    (folder / "resources").mkdir(parents=True)
    shutil.copy(fmu, folder / "resources" / "Selector.fmu")
    for name, text in files.items():
        (folder / "resources" / name.replace("_", ".")).write_text(text)
    (folder / "SystemStructure.ssd").write_text(ssd)
    return folder


def _y(folder: Path, **load) -> list[float]:
    with load_system(folder, **load) as system:
        return list(simulate(system, stop_time=0.5, step_size=0.125)["y"])


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_enumeration_value_in_ssv(tmp_path, selector_fmu, version):
    """sel.mode = m3 (by item name), count 7, flip true, gain 0.5: y = 0.5 * 307 * -1 = -153.5 in every row;
    --param sel.mode=m5 (an item name) gives -0.5 * 507."""
    params = (_p("sel.mode", "Enumeration", "m3") + _p("sel.count", "Integer", 7) + _p("sel.flip", "Boolean", "true")
              + _p("sel.gain", "Real", 0.5))
    folder = _system(tmp_path / "s", selector_fmu, FLAT.format(version=version, binding=_binding()),
                     set_ssv=SSV_ENUM.format(version=version, parameters=params))
    with load_system(folder) as system:
        assert system.descriptions["sel"].variables["mode"].items[2] == ("m3", 3)
        assert system.structure.parameters["sel"]["mode"].value == "m3"
    assert _y(folder) == [-153.5] * 5
    assert _y(folder, overrides={"sel.mode": "m5"}) == [-0.5 * 507] * 5
    assert _y(folder, overrides={"sel.mode": "2"}) == [-0.5 * 207] * 5  # the integer value works too
    record_case("SSP", f"Enumeration value by item name in .ssv (SSP {version})", clear_error=True)


def test_enumeration_item_that_the_fmu_lacks(tmp_path, selector_fmu, capsys):
    params = _p("sel.mode", "Enumeration", "m9")
    folder = _system(tmp_path / "s", selector_fmu, FLAT.format(version="2.0", binding=_binding()),
                     set_ssv=SSV_ENUM.format(version="2.0", parameters=params))
    assert main(["run", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(r"component 'sel': parameter 'mode' \(.*set\.ssv:\d+\): 'm9' is not an item of the "
                     r"variable's enumeration \(m1=1, m2=2, .*m8=8\)", err), err
    record_case("SSP", "Enumeration item the FMU does not have", clear_error=True, message=err)
    params = _p("sel.count", "Enumeration", "m1")  # count is a plain Integer: no items to look up
    (folder / "resources" / "set.ssv").write_text(SSV_ENUM.format(version="2.0", parameters=params))
    with pytest.raises(WiringError, match=r"parameter 'count'.*an Enumeration value \('m1'\) for a variable of "
                                          r"type Integer that declares no enumeration type"):
        _y(folder)


SSM_TABLES = """<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="{version}">
 <ssm:MappingEntry source="opmode" target="sel.mode"><ssc:EnumerationMappingTransformation>
  <ssc:MapEntry source="slow" target="m1"/><ssc:MapEntry source="fast" target="m4"/>
 </ssc:EnumerationMappingTransformation></ssm:MappingEntry>
 <ssm:MappingEntry source="n" target="sel.count"><ssc:IntegerMappingTransformation>
  <ssc:MapEntry source="3" target="42"/><ssc:MapEntry source="4" target="7"/>
 </ssc:IntegerMappingTransformation></ssm:MappingEntry>
 <ssm:MappingEntry source="inverted" target="sel.flip"><ssc:BooleanMappingTransformation>
  <ssc:MapEntry source="false" target="true"/><ssc:MapEntry source="true" target="false"/>
 </ssc:BooleanMappingTransformation></ssm:MappingEntry>
 <ssm:MappingEntry source="g" target="sel.gain"><ssc:LinearTransformation factor="0.25" offset="0"/>
 </ssm:MappingEntry>
</ssm:ParameterMapping>
"""


def _tables(version: str, opmode="fast", n=3, inverted="false") -> str:
    return SSV_ENUM.format(version=version, parameters=_p("opmode", "Enumeration", opmode) + _p("n", "Integer", n)
                           + _p("inverted", "Boolean", inverted) + _p("g", "Real", 2))


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_ssm_mapping_tables(tmp_path, selector_fmu, version):
    """set.ssv (opmode = fast, n = 3, inverted = false, g = 2) through the tables of set.ssm: mode = m4,
    count = 42, flip = true, gain = 0.5: y = -0.5 * 442; the other table rows: opmode slow, n 4, inverted true
    give mode 1, count 7, flip false: y = 0.5 * 107."""
    ssd = FLAT.format(version=version, binding=_binding(mapping="resources/set.ssm"))
    folder = _system(tmp_path / "s", selector_fmu, ssd, set_ssv=_tables(version),
                     set_ssm=SSM_TABLES.format(version=version))
    with load_system(folder) as system:
        p = system.structure.parameters["sel"]
        assert (p["mode"].value, p["count"].value, p["flip"].value, p["gain"].value) == ("m4", 42, True, 0.5)
    assert _y(folder) == [-0.5 * 442] * 5
    (folder / "resources" / "set.ssv").write_text(_tables(version, "slow", 4, "true"))
    assert _y(folder) == [0.5 * 107] * 5
    record_case("SSP", f".ssm Boolean/Integer/Enumeration mapping tables (SSP {version})", clear_error=True)


@pytest.mark.parametrize("case, ssv, pattern", [
    ("value not in the table", {"n": 5}, r"mapping of 'n' \(.*set\.ssm:\d+\): value 5 is not in the mapping "
                                         r"table \(sources: 3, 4\)"),
    ("value of another type", {"n": None}, r"mapping of 'n' \(.*set\.ssm:\d+\): an "
                                           r"ssc:IntegerMappingTransformation needs an Integer value, not Real"),
])
def test_ssm_mapping_table_refusals(tmp_path, selector_fmu, case, ssv, pattern):
    text = _tables("2.0", n=ssv["n"] if ssv["n"] is not None else 3)
    if ssv["n"] is None:
        text = text.replace('<ssv:Integer value="3"/>', '<ssv:Real value="3"/>')
    ssd = FLAT.format(version="2.0", binding=_binding(mapping="resources/set.ssm"))
    folder = _system(tmp_path / "s", selector_fmu, ssd, set_ssv=text, set_ssm=SSM_TABLES.format(version="2.0"))
    with pytest.raises(SspError, match=pattern) as info:
        load_system(folder)
    record_case("SSP", f".ssm mapping table: {case}", clear_error=True, message=str(info.value))


NESTED = HEAD + """<ssd:System name="top">
 <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
 {top_binding}
 <ssd:Elements>
  <ssd:System name="sub">
   <ssd:Connectors>
    <ssd:Connector name="K" kind="parameter"><ssc:Real/></ssd:Connector>
    <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
   </ssd:Connectors>
   {sub_binding}
   <ssd:Elements>
    """ + SEL.format(source="resources/Selector.fmu",
                     connectors='<ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>') + """
   </ssd:Elements>
   <ssd:Connections>
    <ssd:Connection startConnector="K" endElement="sel" endConnector="gain">
     <ssc:LinearTransformation factor="2" offset="0"/></ssd:Connection>
    <ssd:Connection startElement="sel" startConnector="y" endConnector="y"/>
   </ssd:Connections>
  </ssd:System>
 </ssd:Elements>
 <ssd:Connections><ssd:Connection startElement="sub" startConnector="y" endConnector="y"/></ssd:Connections>
</ssd:System>
""" + TAIL


def _inline(values: dict, version: str) -> str:
    params = "".join(_p(k, "Real", v) for k, v in values.items())
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="{version}" name="p"><ssv:Parameters>{params}</ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_parameter_connector_of_a_nested_subsystem(tmp_path, selector_fmu, version):
    """sub's parameter connector K drives sel.gain through factor 2 (mode 1, count 0: y = 100 gain): K bound
    inside sub (0.25) gives y = 50; the top level's binding of sub.K (1) wins over it: y = 200; --param
    sub.K=3 wins over both: y = 600. Unbound, the error names sub.K."""
    ssd = NESTED.format(version=version, top_binding="", sub_binding=_inline({"K": 0.25}, version))
    folder = _system(tmp_path / "s", selector_fmu, ssd)
    with load_system(folder) as system:
        assert system.components == ("sub.sel",)
        assert [c.name for c in system.structure.connectors] == ["y"]
    assert _y(folder) == [50.0] * 5
    (folder / "SystemStructure.ssd").write_text(NESTED.format(
        version=version, top_binding=_inline({"sub.K": 1.0}, version), sub_binding=_inline({"K": 0.25}, version)))
    assert _y(folder) == [200.0] * 5
    assert _y(folder, overrides={"sub.K": "3"}) == [600.0] * 5
    (folder / "SystemStructure.ssd").write_text(NESTED.format(version=version, top_binding="", sub_binding=""))
    with pytest.raises(SspError, match=r"connection sub\.K -> sub\.sel\.gain: system parameter 'sub\.K' has no value"):
        load_system(folder)
    record_case("SSP", f"parameter connector of a nested subsystem (SSP {version})", clear_error=True)


def test_driven_subsystem_parameter_connector(tmp_path, selector_fmu):
    """The top level's parameter connector P drives sub.K (P -> sub.K -> sel.gain: factors 0.5 and 2, so
    gain = P): P = 3 gives y = 300; a binding of sub.K itself would be lost, so it is refused."""
    text = NESTED.format(version="2.0", top_binding=_inline({"P": 3.0}, "2.0"), sub_binding="")
    text = text.replace('<ssd:Connectors><ssd:Connector name="y" kind="output">',
                        '<ssd:Connectors><ssd:Connector name="P" kind="parameter"><ssc:Real/></ssd:Connector>'
                        '<ssd:Connector name="y" kind="output">', 1)
    text = text.replace('<ssd:Connections><ssd:Connection startElement="sub" startConnector="y" endConnector="y"/>',
                        '<ssd:Connections><ssd:Connection startElement="sub" startConnector="y" endConnector="y"/>'
                        '<ssd:Connection startConnector="P" endElement="sub" endConnector="K">'
                        '<ssc:LinearTransformation factor="0.5" offset="0"/></ssd:Connection>', 1)
    folder = _system(tmp_path / "s", selector_fmu, text)
    assert _y(folder) == [300.0] * 5
    with pytest.raises(SspError, match=r"override sub\.K=1: parameter 'sub\.K': the subsystem's parameter connector "
                                       r"is driven by a connection from its parent"):
        load_system(folder, overrides={"sub.K": "1"})


def test_typed_parameters_and_nested_parameter_in_libcosim(tmp_path, selector_fmu):
    """export_flat writes the resolved values: with the Integer and Boolean tables of set.ssm (count = 42,
    flip = true, gain = 0.5; mode left at 1) libcosim's y equals ours, -0.5 * 142, and so does the nested
    subsystem's sub.K. An Enumeration value is refused by the export: libcosim ignores FMI Enumerations."""
    from orchestrator.libcosim import export_flat, run_libcosim_isolated

    ssd = FLAT.format(version="2.0", binding=_binding(mapping="resources/set.ssm"))
    no_mode = _tables("2.0").replace(_p("opmode", "Enumeration", "fast"), "")
    flat = _system(tmp_path / "flat", selector_fmu, ssd, set_ssv=no_mode, set_ssm=SSM_TABLES.format(version="2.0"))
    nested = _system(tmp_path / "nested", selector_fmu, NESTED.format(
        version="2.0", top_binding=_inline({"sub.K": 1.0}, "2.0"), sub_binding=""))
    for folder, expected in ((flat, -0.5 * 142), (nested, 200.0)):
        theirs = run_libcosim_isolated(folder, stop_time=0.5, step_size=0.125, record=["y"])
        assert list(theirs["y"]) == [expected] * 4  # libcosim's rows start at t = h
        assert _y(folder)[1:] == list(theirs["y"])
    (flat / "resources" / "set.ssv").write_text(_tables("2.0"))
    with load_system(flat) as system, pytest.raises(
            WiringError, match=r"component 'sel': 'mode' is an FMI Enumeration, which libcosim ignores"):
        export_flat(system, tmp_path / "export")
    record_case("SSP", ".ssm Integer/Boolean tables and nested parameter connector in libcosim",
                clear_error=True)


TABLED = HEAD + """<ssd:System name="top">
 <ssd:Connectors>
  <ssd:Connector name="M" kind="parameter"><ssc:Enumeration name="Speed"/></ssd:Connector>
  <ssd:Connector name="N" kind="parameter"><ssc:Integer/></ssd:Connector>
  <ssd:Connector name="B" kind="parameter"><ssc:Boolean/></ssd:Connector>
  <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
 </ssd:Connectors>
 {binding}
 <ssd:Elements>
  """ + SEL.format(source="resources/Selector.fmu", connectors=(
    '<ssd:Connector name="mode" kind="parameter"><ssc:Enumeration name="Mode"/></ssd:Connector>'
    '<ssd:Connector name="count" kind="parameter"><ssc:Integer/></ssd:Connector>'
    '<ssd:Connector name="flip" kind="parameter"><ssc:Boolean/></ssd:Connector>')) + """
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startConnector="M" endElement="sel" endConnector="mode"><ssc:EnumerationMappingTransformation>
   <ssc:MapEntry source="slow" target="m1"/><ssc:MapEntry source="fast" target="m4"/>
  </ssc:EnumerationMappingTransformation></ssd:Connection>
  <ssd:Connection startConnector="N" endElement="sel" endConnector="count"><ssc:IntegerMappingTransformation>
   <ssc:MapEntry source="3" target="42"/><ssc:MapEntry source="4" target="7"/>
  </ssc:IntegerMappingTransformation></ssd:Connection>
  <ssd:Connection startConnector="B" endElement="sel" endConnector="flip"><ssc:BooleanMappingTransformation>
   <ssc:MapEntry source="false" target="true"/><ssc:MapEntry source="true" target="false"/>
  </ssc:BooleanMappingTransformation></ssd:Connection>
  <ssd:Connection startElement="sel" startConnector="y" endConnector="y"/>
 </ssd:Connections>
</ssd:System>
""" + TAIL


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_mapping_tables_on_parameter_connections(tmp_path, selector_fmu, version):
    """System parameter connectors M (Enumeration), N (Integer), B (Boolean) reach sel.mode, sel.count and
    sel.flip through the tables on their connections: M = fast, N = 3, B = false give mode 4, count 42,
    flip true: y = -442; --param N=4 B=true: count 7, flip false: y = 407. A value the table lacks is refused,
    and so is a table on a signal connection."""
    values = _p("M", "Enumeration", "fast") + _p("N", "Integer", 3) + _p("B", "Boolean", "false")
    binding = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
               f'<ssv:ParameterSet version="{version}" name="p"><ssv:Parameters>{values}</ssv:Parameters>'
               '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')
    folder = _system(tmp_path / "s", selector_fmu, TABLED.format(version=version, binding=binding))
    assert _y(folder) == [-442.0] * 5
    assert _y(folder, overrides={"N": "4", "B": "true"}) == [407.0] * 5
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:\d+: connection N -> sel\.count \(value from override "
                                       r"N=5\): value 5 is not in the mapping table \(sources: 3, 4\)"):
        load_system(folder, overrides={"N": "5"})
    text = TABLED.format(version=version, binding=binding).replace(
        '<ssd:Connection startElement="sel" startConnector="y" endConnector="y"/>',
        '<ssd:Connection startElement="sel" startConnector="y" endConnector="y"><ssc:BooleanMappingTransformation>'
        '<ssc:MapEntry source="true" target="false"/></ssc:BooleanMappingTransformation></ssd:Connection>')
    (folder / "SystemStructure.ssd").write_text(text)
    with pytest.raises(SspError, match=r"connection sel\.y -> y: ssc:BooleanMappingTransformation on a signal "
                                       r"connection is not supported") as info:
        load_system(folder)
    record_case("SSP", f"mapping tables on parameter connections (SSP {version})", clear_error=True)
    record_case("SSP", "mapping table on a signal connection", clear_error=True, message=str(info.value))


def test_mapping_table_through_a_subsystem(tmp_path, selector_fmu):
    """P (Integer, top) -> sub.K -> sel.count with the table on the inner connection: P = 4 gives count 7
    (mode 1, gain 1: y = 107); a table plus a LinearTransformation on one chain is refused."""
    text = NESTED.format(version="2.0", top_binding=_inline({}, "2.0").replace(
        "<ssv:Parameters></ssv:Parameters>", "<ssv:Parameters>" + _p("P", "Integer", 4) + "</ssv:Parameters>"),
        sub_binding="")
    text = text.replace('<ssd:Connectors><ssd:Connector name="y" kind="output">',
                        '<ssd:Connectors><ssd:Connector name="P" kind="parameter"><ssc:Integer/></ssd:Connector>'
                        '<ssd:Connector name="y" kind="output">', 1)
    text = text.replace('<ssd:Connector name="K" kind="parameter"><ssc:Real/>',
                        '<ssd:Connector name="K" kind="parameter"><ssc:Integer/>')
    text = text.replace('<ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>',
                        '<ssd:Connector name="count" kind="parameter"><ssc:Integer/></ssd:Connector>')
    inner = ('<ssd:Connection startConnector="K" endElement="sel" endConnector="count">'
             '<ssc:IntegerMappingTransformation><ssc:MapEntry source="4" target="7"/>'
             '</ssc:IntegerMappingTransformation></ssd:Connection>')
    text = re.sub(r'<ssd:Connection startConnector="K" endElement="sel" endConnector="gain">.*?</ssd:Connection>',
                  inner, text, flags=re.S)
    outer = '<ssd:Connection startConnector="P" endElement="sub" endConnector="K"/>'
    anchor = '<ssd:Connections><ssd:Connection startElement="sub" startConnector="y" endConnector="y"/>'
    text = text.replace(anchor, anchor + outer, 1)
    folder = _system(tmp_path / "s", selector_fmu, text)
    assert _y(folder) == [107.0] * 5
    (folder / "SystemStructure.ssd").write_text(text.replace(
        outer, '<ssd:Connection startConnector="P" endElement="sub" endConnector="K">'
               '<ssc:LinearTransformation factor="2" offset="0"/></ssd:Connection>'))
    with pytest.raises(SspError, match=r"may carry one mapping table and no other transformation"):
        load_system(folder)
