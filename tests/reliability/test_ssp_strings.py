"""String signals: FMU String outputs into String inputs, String system inputs and outputs, String columns
in the result CSV; SSP 1.0 and 2.0, Jacobi and Gauss-Seidel, run through our master.

Test FMUs (fmu_sources/): ``Labeler`` names an Integer ``mode`` by a String ``label`` (labels with a comma,
double quotes and a non-ASCII letter); ``StrLen`` gives the length of its String input ``text`` as a Real and
echoes it. The system::

    mode (Integer) -> lab.mode; lab.label -> len.text; len.length -> n; lab.label -> label (String)
    word (String)  -> len2.text; len2.length -> m; len2.echo -> echo (String)

The expected rows follow from the coupling schemes alone (docs/master.md): Gauss-Seidel moves the values of
t_n along the chain within the step, Jacobi adds one macro step per connection.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from _hostile import record_case

from fmus.errors import DefinitionError
from orchestrator.cli import main
from orchestrator.errors import FmuStepError, SspError
from orchestrator.master import Master, load_system, simulate
from orchestrator.results import read_csv

SOURCES = Path(__file__).parent / "fmu_sources"
H, STOP = 0.125, 1.0
N = round(STOP / H)

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:rc="urn:rotorcosim" version="{version}" name="strings">
<ssd:System name="top">
 <ssd:Connectors>
  <ssd:Connector name="mode" kind="input"><ssc:Integer/></ssd:Connector>
  <ssd:Connector name="word" kind="input"><ssc:String/></ssd:Connector>
  <ssd:Connector name="n" kind="output"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="label" kind="output"><ssc:String/></ssd:Connector>
  <ssd:Connector name="m" kind="output"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="echo" kind="output"><ssc:String/></ssd:Connector>
 </ssd:Connectors>
 <ssd:Elements>
  <ssd:Component name="lab" source="resources/Labeler.fmu"><ssd:Connectors>
   <ssd:Connector name="mode" kind="input"><ssc:Integer/></ssd:Connector>
   <ssd:Connector name="label" kind="output"><ssc:String/></ssd:Connector></ssd:Connectors></ssd:Component>
  <ssd:Component name="len" source="resources/StrLen.fmu"><ssd:Connectors>
   <ssd:Connector name="text" kind="input"><ssc:String/></ssd:Connector>
   <ssd:Connector name="length" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
  <ssd:Component name="len2" source="resources/StrLen.fmu"><ssd:Connectors>
   <ssd:Connector name="text" kind="input"><ssc:String/></ssd:Connector>
   <ssd:Connector name="length" kind="output"><ssc:Real/></ssd:Connector>
   <ssd:Connector name="echo" kind="output"><ssc:String/></ssd:Connector></ssd:Connectors></ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startConnector="mode" endElement="lab" endConnector="mode"/>
  <ssd:Connection startElement="lab" startConnector="label" endElement="len" endConnector="text"/>
  <ssd:Connection startElement="len" startConnector="length" endConnector="n"/>
  <ssd:Connection startElement="lab" startConnector="label" endConnector="label"/>
  <ssd:Connection startConnector="word" endElement="len2" endConnector="text"/>
  <ssd:Connection startElement="len2" startConnector="length" endConnector="m"/>
  <ssd:Connection startElement="len2" startConnector="echo" endConnector="echo"/>
 </ssd:Connections>
</ssd:System>
<ssd:DefaultExperiment startTime="0.0" stopTime="1.0">
 <ssd:Annotations><ssc:Annotation type="org.rotorcosim.step"><rc:Step size="0.125"/></ssc:Annotation>
 </ssd:Annotations>
</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


# StrLen twice with only its Real output connected (its String input stays at its start value "").
REAL_ONLY = SSD.split("<ssd:System ")[0] + """<ssd:System name="top">
 <ssd:Connectors>
  <ssd:Connector name="n" kind="output"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="m" kind="output"><ssc:Real/></ssd:Connector>
 </ssd:Connectors>
 <ssd:Elements>
  <ssd:Component name="len" source="resources/StrLen.fmu"><ssd:Connectors>
   <ssd:Connector name="length" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
  <ssd:Component name="len2" source="resources/StrLen.fmu"><ssd:Connectors>
   <ssd:Connector name="length" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startElement="len" startConnector="length" endConnector="n"/>
  <ssd:Connection startElement="len2" startConnector="length" endConnector="m"/>
 </ssd:Connections>
</ssd:System>
<ssd:DefaultExperiment""" + SSD.split("<ssd:DefaultExperiment")[1]
REAL_ONLY = REAL_ONLY.format(version="2.0")


def _labels() -> dict:
    spec = importlib.util.spec_from_file_location("labeler_source", SOURCES / "Labeler.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.LABELS


@pytest.fixture(scope="module")
def string_fmus(tmp_path_factory) -> dict:
    from pythonfmu import FmuBuilder

    out = tmp_path_factory.mktemp("string_fmus")
    return {name: Path(FmuBuilder.build_FMU(SOURCES / f"{name}.py", dest=out)) for name in ("Labeler", "StrLen")}


def _system(folder: Path, fmus: dict, version: str = "2.0") -> Path:
    (folder / "resources").mkdir(parents=True)
    for name, fmu in fmus.items():
        shutil.copy(fmu, folder / "resources" / f"{name}.fmu")
    (folder / "SystemStructure.ssd").write_text(SSD.format(version=version), encoding="utf-8")
    return folder


def _mode(t):
    return np.floor(np.asarray(t) / H + 1e-9) % 3


def _word(t: float) -> str:
    return "x" * (1 + round(t / H))


def _expected(algorithm: str) -> dict:
    """Rows 0..N of every output, from the coupling scheme (see the module docstring)."""
    labels = _labels()
    time = np.arange(N + 1) * H
    mode = [labels[int(m)] for m in _mode(time)]
    word = [_word(t) for t in time]
    if algorithm == "gauss_seidel":  # row i: everything from the inputs of t_i
        label, echo = mode, word
        n = [len(s) for s in label]
    else:  # Jacobi: one step per connection; row 0 comes from the initialization, in execution order
        label = mode[:1] + mode[:-1]
        echo = word[:1] + word[:-1]
        n = [len(label[0])] + [len(s) for s in label[:-1]]
    return {"label": tuple(label), "echo": tuple(echo), "n": np.array(n, float),
            "m": np.array([len(s) for s in echo], float)}


@pytest.mark.parametrize("version", ["1.0", "2.0"])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_string_signals_through_the_master(tmp_path, string_fmus, version, algorithm):
    folder = _system(tmp_path / "s", string_fmus, version)
    expected = _expected(algorithm)
    assert len(set(expected["label"])) == 3 and expected["label"] != _expected("gauss_seidel" if algorithm ==
                                                                              "jacobi" else "jacobi")["label"]
    csv_file = tmp_path / "run.csv"
    with load_system(folder) as system:
        result = simulate(system, stop_time=STOP, step_size=H, algorithm=algorithm, result_file=csv_file,
                          inputs={"mode": _mode, "word": _word})
    assert result.names == ("n", "m")  # Real columns; the String ones are apart
    assert tuple(result.strings) == ("label", "echo")
    assert result["label"] == expected["label"]
    assert result["echo"] == expected["echo"]
    np.testing.assert_array_equal(result["n"], expected["n"])
    np.testing.assert_array_equal(result["m"], expected["m"])
    text = csv_file.read_text(encoding="utf-8")
    assert text.splitlines()[0] == "time_s,n,m,label,echo"
    assert '"run, ""fast"""' in text and '"Störung"' in text  # csv quoting, UTF-8
    assert result.to_csv(tmp_path / "again.csv").read_text(encoding="utf-8") == text  # same writer, same text
    back = read_csv(csv_file)
    assert back.names == result.names and dict(back.strings) == dict(result.strings)
    np.testing.assert_array_equal(back.values, result.values)
    np.testing.assert_array_equal(back.time, result.time)
    record_case("SSP", f"String signals FMU->FMU and on the system boundary (SSP {version}, {algorithm})",
                clear_error=True)


def test_string_system_uses_the_python_path_and_real_system_the_kernel(tmp_path, string_fmus):
    """With String connections the compiled kernel is not used (and refused when required); the same FMU
    with its String variables left unconnected runs in the kernel."""
    folder = _system(tmp_path / "s", string_fmus)
    with load_system(folder) as system:
        with Master(system, step_size=H, algorithm="gauss_seidel") as master:
            master.set_string_inputs(["abc"])
            master.initialize(0.0)
            assert master._kernel is None
            assert master.string_outputs() == {"label": _labels()[0], "echo": "abc"}
            master.step(None, ["abcdef"])
            assert master.string_outputs()["echo"] == "abcdef" and master.system_outputs()[1] == 6.0
        with Master(system, step_size=H, kernel=True) as master, pytest.raises(FmuStepError, match="String"):
            master.initialize(0.0)
    (folder / "SystemStructure.ssd").write_text(REAL_ONLY, encoding="utf-8")
    with load_system(folder) as system:
        assert system.components == ("len", "len2") and system.outputs == ("n", "m")
        with Master(system, step_size=H) as master:
            master.initialize(0.0)
            assert master._kernel is not None
            np.testing.assert_array_equal(master.run(3)[-1], [0.0, 0.0])  # text start value ""


def test_bad_string_input_is_refused(tmp_path, string_fmus, capsys):
    folder = _system(tmp_path / "s", string_fmus)
    with load_system(folder) as system, pytest.raises(DefinitionError, match=r"inputs\['word'\].*String system "
                                                                               r"input given 3") as info:
        simulate(system, stop_time=STOP, step_size=H, inputs={"word": lambda t: 3})
    out = tmp_path / "cli.csv"
    assert main(["run", str(folder), "--out", str(out)]) == 0
    back = read_csv(out)
    assert back.strings["echo"] == ("",) * (N + 1) and back.strings["label"] == (_labels()[0],) * (N + 1)
    record_case("SSP", "String system input given a number", clear_error=True, message=str(info.value))
    assert main(["run", str(folder), "--isolate"]) != 0  # refused before the child starts: rows are float64
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(r"String signals \(label, echo\) are not carried out of an "
                                                    r"isolated run", err), err
    record_case("SSP", "String signals in an isolated run", clear_error=True, message=err)


# ------------------------------------------------------------------------- mapping tables on signals
TABLED = SSD.split("<ssd:System ")[0] + """<ssd:System name="top">
 <ssd:Connectors>
  <ssd:Connector name="code" kind="input"><ssc:Integer/></ssd:Connector>
  <ssd:Connector name="quiet" kind="input"><ssc:Boolean/></ssd:Connector>
  <ssd:Connector name="label" kind="output"><ssc:String/></ssd:Connector>
  <ssd:Connector name="n" kind="output"><ssc:Real/></ssd:Connector>
 </ssd:Connectors>
 <ssd:Elements>
  <ssd:Component name="lab" source="resources/Labeler.fmu"><ssd:Connectors>
   <ssd:Connector name="mode" kind="input"><ssc:Integer/></ssd:Connector>
   <ssd:Connector name="shout" kind="input"><ssc:Boolean/></ssd:Connector>
   <ssd:Connector name="label" kind="output"><ssc:String/></ssd:Connector></ssd:Connectors></ssd:Component>
  <ssd:Component name="len" source="resources/StrLen.fmu"><ssd:Connectors>
   <ssd:Connector name="text" kind="input"><ssc:String/></ssd:Connector>
   <ssd:Connector name="length" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startConnector="code" endElement="lab" endConnector="mode"><ssc:IntegerMappingTransformation>
   <ssc:MapEntry source="10" target="0"/><ssc:MapEntry source="20" target="1"/><ssc:MapEntry source="30" target="2"/>
  </ssc:IntegerMappingTransformation></ssd:Connection>
  <ssd:Connection startConnector="quiet" endElement="lab" endConnector="shout"><ssc:BooleanMappingTransformation>
   <ssc:MapEntry source="false" target="true"/><ssc:MapEntry source="true" target="false"/>
  </ssc:BooleanMappingTransformation></ssd:Connection>
  <ssd:Connection startElement="lab" startConnector="label" endConnector="label"/>
  <ssd:Connection startElement="lab" startConnector="label" endElement="len" endConnector="text"/>
  <ssd:Connection startElement="len" startConnector="length" endConnector="n"/>
 </ssd:Connections>
</ssd:System>
<ssd:DefaultExperiment""" + SSD.split("<ssd:DefaultExperiment")[1]


def _code(t):
    return 10.0 * (1 + np.round(np.asarray(t) / H) % 3)


def _quiet(t):
    return np.round(np.asarray(t) / H) % 2


@pytest.mark.parametrize("version", ["1.0", "2.0"])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss_seidel"])
def test_mapping_tables_on_signal_connections(tmp_path, string_fmus, version, algorithm):
    """code 10/20/30 -> lab.mode 0/1/2 (Integer table), quiet -> lab.shout negated (Boolean table): lab.label
    is LABELS[code / 10 - 1], upper case when quiet is false; the unmapped values would give "?" (mode 10..30)
    and the opposite case. Jacobi delays the label by one step, Gauss-Seidel does not."""
    folder = _system(tmp_path / "s", string_fmus)
    (folder / "SystemStructure.ssd").write_text(TABLED.format(version=version), encoding="utf-8")
    labels, time = _labels(), np.arange(N + 1) * H
    now = [labels[int(c) // 10 - 1].upper() if q == 0 else labels[int(c) // 10 - 1]
           for c, q in zip(_code(time), _quiet(time), strict=True)]
    label = now if algorithm == "gauss_seidel" else now[:1] + now[:-1]
    with load_system(folder) as system:
        result = simulate(system, stop_time=STOP, step_size=H, algorithm=algorithm,
                          inputs={"code": _code, "quiet": _quiet})
    assert result["label"] == tuple(label) and {"OFF", "run, \"fast\"", "STÖRUNG", "off"} <= set(label)
    expected_n = [len(s) for s in label] if algorithm == "gauss_seidel" else [len(label[0])] + [len(s) for s in
                                                                                                label[:-1]]
    np.testing.assert_array_equal(result["n"], expected_n)
    record_case("SSP", f"Integer/Boolean mapping tables on signal connections (SSP {version}, {algorithm})",
                clear_error=True)


def test_signal_mapping_table_refusals(tmp_path, string_fmus, capsys):
    """A value the table does not list stops the run with one line naming the connection and the value (at
    t = 0 through the CLI, where code is 0; later in a run); an Enumeration table on a signal
    connection is refused when the system is loaded."""
    folder = _system(tmp_path / "s", string_fmus)
    (folder / "SystemStructure.ssd").write_text(TABLED.format(version="2.0"), encoding="utf-8")
    assert main(["run", str(folder)]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(r"SystemStructure\.ssd:\d+: connection code -> lab\.mode: value 0 at t=0 s is not in the "
                     r"mapping table \(sources: 10, 20, 30\)", err), err
    record_case("SSP", "signal value not in a mapping table", clear_error=True, message=err)
    # code = 40 from t_2 = 0.25 s on; Gauss-Seidel sets it for the step from t_1 = 0.125 s (the time named).
    with load_system(folder) as system, pytest.raises(FmuStepError, match=r"connection code -> lab\.mode: value 40 "
                                                                           r"at t=0\.125 s is not in the"):
        simulate(system, stop_time=STOP, step_size=H, algorithm="gauss_seidel",
                 inputs={"code": lambda t: np.where(t < 0.2, 10.0, 40.0), "quiet": _quiet})
    enum = TABLED.format(version="2.0").replace("IntegerMappingTransformation", "EnumerationMappingTransformation")
    (folder / "SystemStructure.ssd").write_text(enum, encoding="utf-8")
    with pytest.raises(SspError, match=r"connection code -> lab\.mode: ssc:EnumerationMappingTransformation on a "
                                       r"signal connection is not supported \(Enumeration signals move as their "
                                       r"integer values") as info:
        load_system(folder)
    record_case("SSP", "Enumeration mapping table on a signal connection", clear_error=True, message=str(info.value))
