"""SSP 1.0 reading: structure, parameters and their precedence, schema validation, refused features."""

from __future__ import annotations

import zipfile

import pytest
from _ssp_helpers import component, connection, connector, inline_parameters, write_ssd

from orchestrator.errors import SspError
from orchestrator.ssp import parse_overrides, read_ssp

SSV = ('<?xml version="1.0" encoding="UTF-8"?>\n'
       '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
       'version="1.0" name="{name}"><ssv:Parameters>{body}</ssv:Parameters></ssv:ParameterSet>\n')


def _ssv(path, name, values):
    body = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
                   for k, v in values.items())
    path.write_text(SSV.format(name=name, body=body), encoding="utf-8")
    return path


def _binding(source):
    return f'<ssd:ParameterBindings><ssd:ParameterBinding source="{source}"/></ssd:ParameterBindings>'


def test_structure_connections_units_and_default_experiment(tmp_path):
    units = '<ssd:Units><ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>'
    path = write_ssd(tmp_path, [
        component("a", "fmus/A.fmu", [connector("y", "output", unit="mm")], multiple=4),
        component("b", "B.fmu", [connector("u", "input")]),
    ], [connection("a.y", "b.u", factor=2.5, offset=-1.0), connection("x", "b.u")],
        system_connectors=[connector("x", "input")], units=units, step=1e-4, stop=0.5)
    s = read_ssp(path)
    assert [c.name for c in s.components] == ["a", "b"]
    assert s.components[0].source == (tmp_path / "fmus" / "A.fmu").resolve()
    assert s.components[0].step_multiple == 4 and s.components[1].step_multiple == 1
    assert s.components[0].connector("y").unit == "mm"
    first = s.connections[0]
    assert (first.start, first.end, first.factor, first.offset) == ("a.y", "b.u", 2.5, -1.0)
    assert s.connections[1].start_element is None and s.connections[1].start == "x"
    assert s.units["mm"].exponents[1] == 1 and s.units["mm"].factor == 0.001
    assert (s.start_time, s.stop_time, s.step_size) == (0.0, 0.5, 1e-4)


def test_parameter_precedence_component_then_system_then_set_then_override(tmp_path):
    _ssv(tmp_path / "base.ssv", "base", {"c.k": 2.0, "c.m": 3.0, "c.x0": 0.1})
    _ssv(tmp_path / "stiff.ssv", "stiff-variant", {"c.k": 20.0})
    path = write_ssd(tmp_path, [component("c", "C.fmu", [], parameters={"k": 1.0, "m": 1.0, "c": 0.5})],
                     system_bindings=_binding("base.ssv"))
    s = read_ssp(path)
    assert {k: v.value for k, v in s.parameters["c"].items()} == {"k": 2.0, "m": 3.0, "c": 0.5, "x0": 0.1}
    # The set is found by its ParameterSet name; an override beats everything.
    s = read_ssp(path, parameter_set="stiff-variant", overrides=parse_overrides(["c.m=7"]))
    assert s.parameter_set == "stiff-variant"
    assert s.parameters["c"]["k"].value == 20.0
    assert s.parameters["c"]["m"].value == "7" and s.parameters["c"]["m"].type is None
    assert read_ssp(path, parameter_set="stiff").parameters["c"]["k"].value == 20.0  # by file stem


def test_unknown_parameter_set_lists_the_available_ones(tmp_path):
    _ssv(tmp_path / "base.ssv", "base", {})
    path = write_ssd(tmp_path, [component("c", "C.fmu", [])])
    with pytest.raises(SspError, match=r"no parameter set 'nope' \(available: base\)"):
        read_ssp(path, parameter_set="nope")


def test_override_naming_no_component_is_refused(tmp_path):
    path = write_ssd(tmp_path, [component("c", "C.fmu", [])])
    with pytest.raises(SspError, match=r"parameter 'd\.k' names no component"):
        read_ssp(path, overrides={"d.k": 1})
    with pytest.raises(SspError, match=r"expected component.variable=value"):
        parse_overrides(["c.k"])


def test_schema_invalid_ssd_reports_file_and_line(tmp_path):
    path = write_ssd(tmp_path, [component("c", "C.fmu", [connector("y", "sideways")])])
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:3: .*kind.*sideways"):
        read_ssp(path)


def test_schema_invalid_ssv_reports_file_and_line(tmp_path):
    (tmp_path / "bad.ssv").write_text(SSV.format(name="bad", body='<ssv:Parameter name="c.k"><ssv:Real/>'
                                                 "</ssv:Parameter>"), encoding="utf-8")
    path = write_ssd(tmp_path, [component("c", "C.fmu", [])], system_bindings=_binding("bad.ssv"))
    with pytest.raises(SspError, match=r"bad\.ssv:2: .*value"):
        read_ssp(path)


def test_malformed_xml_reports_line(tmp_path):
    (tmp_path / "SystemStructure.ssd").write_text('<?xml version="1.0"?>\n<a>\n<b></a>\n', encoding="utf-8")
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:3: malformed XML"):
        read_ssp(tmp_path)


@pytest.mark.parametrize("fragment, message", [
    # Nested systems are flattened (tests/reliability/test_ssp2.py); their content follows the same rules.
    ('<ssd:System name="inner"><ssd:Elements><ssd:SignalDictionaryReference name="d" dictionary="x"/>'
     '</ssd:Elements></ssd:System>', r"SignalDictionaryReference is not supported"),
    ('<ssd:SignalDictionaryReference name="d" dictionary="x"/>',
     r"SignalDictionaryReference is not supported"),
])
def test_unsupported_elements_are_refused(tmp_path, fragment, message):
    path = write_ssd(tmp_path, [component("c", "C.fmu", [])], elements_extra=fragment)
    with pytest.raises(SspError, match=message):
        read_ssp(path)


def test_mapping_transformation_on_a_signal_connection_is_kept(tmp_path):
    """The reader keeps the table (the master applies it: tests/reliability/test_ssp_strings.py)."""
    mapping = ('<ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u">'
               '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
               '</ssc:BooleanMappingTransformation></ssd:Connection>')
    path = write_ssd(tmp_path, [component("a", "A.fmu", []), component("b", "B.fmu", [])], [mapping])
    (c,) = read_ssp(path).connections
    assert (c.start, c.end, c.table_type, c.table, c.line) == ("a.y", "b.u", "Boolean", ((True, False),), 3)


def test_inline_parameter_set_with_prefix_is_stripped(tmp_path):
    bindings = inline_parameters({"ctrl_Kp": 5.0, "other": 1.0}).replace(
        "<ssd:ParameterBinding>", '<ssd:ParameterBinding prefix="ctrl_">')
    path = write_ssd(tmp_path, [component("c", "C.fmu", [], bindings=bindings)])
    assert {k: v.value for k, v in read_ssp(path).parameters["c"].items()} == {"Kp": 5.0}


def test_ssp_archive_is_extracted_and_cleaned_up(tmp_path):
    ssd = write_ssd(tmp_path / "src", [component("c", "resources/C.fmu", [])])
    archive = tmp_path / "sys.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.write(ssd, "SystemStructure.ssd")
    s = read_ssp(archive)
    assert s.workdir is not None and s.components[0].source == (s.workdir / "resources" / "C.fmu").resolve()
    s.cleanup()
    assert not s.workdir.exists()


def test_directory_without_ssd_is_an_error(tmp_path):
    with pytest.raises(SspError, match="holds no SystemStructure.ssd"):
        read_ssp(tmp_path)
