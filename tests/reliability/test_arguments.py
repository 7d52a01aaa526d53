"""Bad numbers and paths: a one-line error naming the option, file or SSD attribute, before anything runs.

Every case goes through the CLI entry point in this process (``orchestrator.cli.main``): argparse errors
are checked as well as errors of the commands. A case passes when the exit status is non-zero, stderr is a
single line without a traceback or "unexpected error", and it names what is wrong (the words given).
"""

from __future__ import annotations

import re
import zipfile

import pytest
from _hostile import record_case

from orchestrator.cli import main


def _fail(argv, capsys) -> tuple[int, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    err = capsys.readouterr().err.strip()
    return code, err


def _check(category, case, argv, words, capsys, *, code=2):
    got, err = _fail(argv, capsys)
    clear = (got == code and len(err.splitlines()) == 1 and "Traceback" not in err
             and "unexpected error" not in err and all(w in err for w in words))
    record_case(category, case, clear_error=clear, message=err)
    assert got == code, err
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err and "unexpected error" not in err, err
    for w in words:
        assert w in err, (w, err)
    return err


RUN_OPTIONS = {
    "--step 0": (["--step", "0"], ["--step", "positive"]),
    "--step=-1e-3": (["--step=-1e-3"], ["--step", "positive"]),
    "--step nan": (["--step", "nan"], ["--step", "finite"]),
    "--stop-time nan": (["--stop-time", "nan"], ["--stop-time", "finite"]),
    "--stop-time inf": (["--stop-time", "inf"], ["--stop-time", "finite"]),
    "--stop-time 1e400": (["--stop-time", "1e400"], ["--stop-time", "finite"]),
    "--start-time=-inf": (["--start-time=-inf"], ["--start-time", "finite"]),
    "--stop-time abc": (["--stop-time", "abc"], ["--stop-time", "not a number"]),
    "step does not divide": (["--stop-time", "1", "--step", "0.3"], ["--step", "whole number of steps"]),
    "stop before start": (["--start-time", "2", "--stop-time", "1"], ["--stop-time", "positive whole number"]),
    "7 PiB step count": (["--stop-time", "9e11", "--step", "1e-6"], ["--stop-time", "the limit is 1e+08"]),
    "--step-timeout 0": (["--isolate", "--step-timeout", "0"], ["--step-timeout", "positive"]),
    "--step-timeout without --isolate": (["--step-timeout", "5"], ["--step-timeout needs --isolate"]),
}


@pytest.mark.parametrize("case", list(RUN_OPTIONS))
def test_run_numeric_options(case, hostile_system, capsys):
    extra, words = RUN_OPTIONS[case]
    _check("run option", case, ["run", hostile_system, *extra], words, capsys)


def test_out_naming_a_folder(hostile_system, tmp_path, capsys):
    _check("run option", "--out a folder", ["run", hostile_system, "--out", tmp_path], ["--out", "is a directory"],
           capsys)


def test_out_below_a_file(hostile_system, tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    _check("run option", "--out below a file", ["run", hostile_system, "--out", tmp_path / "file" / "run.csv"],
           ["--out", "is a file, not a directory"], capsys)


def test_plot_extension_checked_before_the_run(hostile_system, tmp_path, capsys):
    out = tmp_path / "run.csv"
    _check("run option", "--plot run.xyz", ["run", hostile_system, "--out", out, "--plot", tmp_path / "run.xyz"],
           ["--plot", "matplotlib cannot write .xyz", ".png"], capsys)
    assert not out.exists()  # refused before the run, not after it


def _edit_ssd(system, old, new):
    ssd = system / "SystemStructure.ssd"
    text = ssd.read_text()
    assert text.count(old) == 1
    ssd.write_text(text.replace(old, new))


SSD_CASES = {
    'stopTime="NaN"': ('stopTime="1.0"', 'stopTime="NaN"', ["SystemStructure.ssd:", "stopTime='NaN'", "finite"]),
    'stopTime="1e400"': ('stopTime="1.0"', 'stopTime="1e400"', ["stopTime='1e400'", "finite"]),
    'step size="inf"': ('size="0.01"', 'size="inf"', ["SystemStructure.ssd:", "step size 'inf'"]),
    'step size="0"': ('size="0.01"', 'size="0"', ["step size '0'", "positive"]),
    'LinearTransformation factor="NaN"': (
        'endConnector="y_hostile"/>',
        'endConnector="y_hostile"><ssc:LinearTransformation factor="NaN" offset="0"/></ssd:Connection>',
        ["SystemStructure.ssd:", "LinearTransformation attribute factor='NaN'", "finite"],
    ),
    'LinearTransformation offset="INF"': (
        'endConnector="y_hostile"/>',
        'endConnector="y_hostile"><ssc:LinearTransformation factor="1" offset="INF"/></ssd:Connection>',
        ["LinearTransformation attribute offset='INF'"],
    ),
}


@pytest.mark.parametrize("case", list(SSD_CASES))
def test_ssd_numbers(case, hostile_system, capsys):
    old, new, words = SSD_CASES[case]
    _edit_ssd(hostile_system, old, new)
    _check("SSD attribute", case, ["run", hostile_system], words, capsys)


def test_integer_parameter_that_is_not_an_integer(hostile_system, capsys):
    conns = '<ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>'
    _edit_ssd(hostile_system, f'<ssd:Component name="hostile" source="resources/Hostile.fmu">\n   {conns}',
              f'<ssd:Component name="hostile" source="resources/Hostile.fmu">{conns}<ssd:ParameterBindings>'
              '<ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p">'
              '<ssv:Parameters><ssv:Parameter name="mode"><ssv:Integer value="two"/></ssv:Parameter>'
              '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>'
              '</ssd:ParameterBindings>')
    _check("SSD attribute", "Integer value='two'", ["run", hostile_system], ["Integer", "attribute 'value'", "'two'"],
           capsys)


OTHER_COMMANDS = {
    "iso14839 --points 0": (["iso14839", "sys", "--points", "0"], ["--points", ">= 1000"]),
    "iso14839 --points 1": (["iso14839", "sys", "--points", "1"], ["--points", ">= 1000"]),
    "iso14839 --step-size nan": (["iso14839", "sys", "--step-size", "nan"], ["--step-size", "finite"]),
    "calibrate --step 0": (["calibrate", "sys", "--data", "d", "--out", "o", "--step", "0"], ["--step", "positive"]),
    "calibrate --max-effects -1": (["calibrate", "sys", "--data", "d", "--out", "o", "--max-effects", "-1"],
                                   ["--max-effects", ">= 0"]),
    "calibrate --min-delta-bic nan": (["calibrate", "sys", "--data", "d", "--out", "o", "--min-delta-bic", "nan"],
                                      ["--min-delta-bic", "finite"]),
    "identify --workers 0": (["identify", "sys", "--experiment", "e.toml", "--out", "o", "--workers", "0"],
                             ["--workers", ">= 1"]),
    "cache --max-gb -1": (["cache", "--prune", "--max-gb", "-1"], ["--max-gb", ">= 0"]),
}


@pytest.mark.parametrize("case", list(OTHER_COMMANDS))
def test_other_commands(case, capsys):
    argv, words = OTHER_COMMANDS[case]
    _check("other command option", case, argv, words, capsys)


def test_dataset_file_outside_its_folder_is_refused_and_not_echoed(tmp_path, capsys):
    """A channel ``file = "../../../../etc/passwd"``: refused before reading, nothing of the file echoed."""
    from orchestrator.dataset import read_dataset
    from orchestrator.errors import DatasetError

    secret = tmp_path / "secret.csv"
    secret.write_text("frequency_hz,magnitude_db,phase_deg\nroot:x:0:0:SECRET-LINE\n")
    data = tmp_path / "a" / "b" / "dataset"
    data.mkdir(parents=True)
    (data / "dataset.toml").write_text('[experiment]\nkind = "frf"\nsystem = "s"\n\n[[channels]]\ninput = "u"\n'
                                       'output = "y"\nfile = "../../../secret.csv"\nunits = "V/V"\n')
    for name in ("../../../secret.csv", str(secret)):
        text = (data / "dataset.toml").read_text()
        (data / "dataset.toml").write_text(re.sub(r'file = ".*"', f'file = "{name}"', text))
        with pytest.raises(DatasetError) as err:
            read_dataset(data)
        msg = str(err.value)
        assert "channels[0].file" in msg and "inside the dataset folder" in msg
        assert "SECRET" not in msg and "secret" not in msg
        record_case("dataset reference", f"file = {'absolute' if name.startswith('/') else name}",
                    clear_error=True, message=msg)


def test_fmu_without_a_binary_for_this_platform(hostile_system, capsys):
    import fmpy

    fmu = hostile_system / "resources" / "Hostile.fmu"
    other = hostile_system / "resources" / "other.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(other, "w") as dst:
        for info in src.infolist():
            name = info.filename
            if name.startswith(f"binaries/{fmpy.platform}/"):
                name = name.replace(f"binaries/{fmpy.platform}/", "binaries/win64/", 1)
            dst.writestr(name, src.read(info))
    other.replace(fmu)
    err = _check("FMU", "no binary for this platform", ["run", hostile_system],
                 ["component 'ramp'", "Hostile.fmu has no binary for this platform", fmpy.platform, "it has win64"],
                 capsys)
    assert "/tmp" not in err.split("it has")[0].split("(")[0]  # no temporary path in the message
