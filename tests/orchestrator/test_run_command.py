"""``rotorcosim run``: JSON summary, parameters from the command line, failures with exit code."""

from __future__ import annotations

import json

import numpy as np
from _ssp_helpers import GAIN_IO, component, connection, connector, write_ssd
from numpy.testing import assert_allclose, assert_array_equal

from orchestrator.cli import main
from orchestrator.results import read_csv

SSV = ('<?xml version="1.0" encoding="UTF-8"?>\n'
       '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
       'version="1.0" name="steep"><ssv:Parameters><ssv:Parameter name="src.slope"><ssv:Real value="4.0"/>'
       '</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>\n')


def _system(tmp_path, fmus):
    (tmp_path / "steep.ssv").write_text(SSV, encoding="utf-8")
    return write_ssd(tmp_path, [
        component("src", fmus["Ramp"], [connector("y", "output")]),
        component("g", fmus["Gain"], GAIN_IO, parameters={"k": 2.0}),
    ], [connection("src.y", "g.u"), connection("g.y", "y"), connection("src.y", "ramp")],
        system_connectors=[connector("y", "output"), connector("ramp", "output")], step=0.125, stop=1.0)


def test_run_prints_json_with_final_values_and_writes_csv(tmp_path, fmus, capsys):
    path = _system(tmp_path, fmus)
    out = tmp_path / "res.csv"
    code = main(["run", str(path.parent), "--algorithm", "gauss-seidel", "--out", str(out), "--json",
                 "--plot", str(tmp_path / "res.png")])
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    assert report["steps"] == 8 and report["stop_time"] == 1.0 and report["algorithm"] == "gauss_seidel"
    assert report["final"] == {"y": 2.0, "ramp": 1.0}
    assert set(report["step_time_s"]) == {"src", "g"} and report["real_time_factor"] > 0
    csv = read_csv(out)
    assert_array_equal(csv.time, np.arange(9) * 0.125)
    assert_allclose(csv["y"], 2.0 * csv.time, rtol=1e-15)
    assert (tmp_path / "res.png").stat().st_size > 1000


def test_run_applies_parameter_set_then_param_overrides(tmp_path, fmus, capsys):
    path = _system(tmp_path, fmus)
    assert main(["run", str(path), "--parameter-set", "steep", "--json"]) == 0
    # Jacobi (default): the gain output at t is 2 * ramp(t - h).
    assert json.loads(capsys.readouterr().out)["final"] == {"y": 2 * 4.0 * 0.875, "ramp": 4.0}
    assert main(["run", str(path), "--parameter-set", "steep", "--param", "g.k=0.5",
                 "--param", "src.offset=1", "--stop-time", "0.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["final"] == {"y": 0.5 * (1 + 4 * 0.375), "ramp": 3.0}


def test_run_failure_exits_non_zero_with_one_line_naming_component_and_time(tmp_path, fmus, capsys):
    path = write_ssd(tmp_path, [component("bad", fmus["Failing"], [connector("y", "output")])],
                     [connection("bad.y", "y")], system_connectors=[connector("y", "output")])
    out = tmp_path / "partial.csv"
    code = main(["run", str(path), "--stop-time", "1", "--step", "0.125", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert len(err.splitlines()) == 1
    assert "component 'bad'" in err and "t=0.5 s" in err and str(out) in err
    assert read_csv(out).n_steps == 4


def test_run_without_step_size_says_which_option_is_missing(tmp_path, fmus, capsys):
    path = write_ssd(tmp_path, [component("src", fmus["Ramp"], [connector("y", "output")])], stop=1.0)
    assert main(["run", str(path)]) == 2
    assert "no step size: give --step" in capsys.readouterr().err
