"""``rotorcosim bench``: a short run reports every figure, finite and positive; missing FMUs are named.

No timing is asserted (timings depend on the machine): only that each figure exists and is a positive,
finite number.
"""

from __future__ import annotations

import importlib.util
import json
import math
import shutil

from _ssp_helpers import GAIN_IO, component, connection, connector, write_ssd

from orchestrator.cli import main

HAS_LIBCOSIM = importlib.util.find_spec("libcosimpy") is not None


def _positive_finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def test_bench_json_reports_positive_finite_figures(built_examples, capsys):
    argv = ["bench", str(built_examples / "hmbtr"), "--stop-time", "0.05", "--repeat", "1", "--json"]
    if not HAS_LIBCOSIM:
        argv.append("--no-libcosim")
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    keys = ["real_time_factor", "us_per_step", "wall_time_s", "monolithic_ratio"]
    keys += ["libcosim_ratio"] if HAS_LIBCOSIM else []
    for key in keys:
        assert _positive_finite(report[key]), (key, report[key])
    assert report["steps"] == 250 and report["algorithm"] == "gauss_seidel"
    assert set(report["component_do_step_us"]) == {"rotor", "controller", "amplifier"}
    assert all(_positive_finite(v) for v in report["component_do_step_us"].values())
    phases = report["profile"]["components"]
    assert set(phases) == {"rotor", "controller", "amplifier"}
    assert all(_positive_finite(v) for c in phases.values() for v in c.values())
    assert _positive_finite(report["monolithic"]["us_per_step"])
    # the levitation run moves: the sensor signals are not all zero after 50 ms
    assert any(abs(v) > 0 for v in report["final"].values())
    assert report["summary"].count("\n") >= 3


def test_bench_without_fmus_names_the_missing_fmu_and_the_build_command(built_examples, tmp_path, capsys):
    bare = tmp_path / "hmbtr"
    shutil.copytree(built_examples / "hmbtr", bare, ignore=shutil.ignore_patterns("*.fmu"))
    assert main(["bench", str(bare), "--stop-time", "0.05", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "not installed" in err and "rotorcosim build-fmus" in err


def test_bench_on_any_system_reports_what_it_cannot_compare(fmus, tmp_path, capsys):
    # ramp -> gain: general FMUs without a linear provider (no monolithic model) and no parameter set
    path = write_ssd(
        tmp_path,
        [
            component("src", fmus["Ramp"], [connector("y", "output")]),
            component("g", fmus["Gain"], GAIN_IO, parameters={"k": 2.0}),
        ],
        [connection("src.y", "g.u"), connection("g.y", "y")],
        system_connectors=[connector("y", "output")],
    )
    argv = ["bench", str(path), "--stop-time", "0.05", "--repeat", "1", "--algorithm", "gauss-seidel", "--json"]
    assert main(argv + ([] if HAS_LIBCOSIM else ["--no-libcosim"])) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["parameter_set"] is None and report["steps"] == 250
    assert _positive_finite(report["real_time_factor"])
    assert "unavailable" in report["monolithic"] and report["monolithic_ratio"] is None
    if HAS_LIBCOSIM:
        assert _positive_finite(report["libcosim_ratio"])
        assert report["libcosim"]["final_relative_deviation"] < 1e-12
