"""``rotorcosim bench``: a short run reports every figure, finite and positive; missing FMUs are named.

No timing is asserted (timings depend on the machine): only that each figure exists and is a positive,
finite number, and the checks the bench makes of itself: the compiled kernel's outputs equal the Python
master's bit for bit on every loop, and the C monolithic loop equals the numpy one.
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
    argv = ["bench", str(built_examples / "hmbtr"), "--stop-time", "0.05", "--repeat", "1", "--json",
            "--step", "2e-4", "--no-native"]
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
    # no native kind for Ramp/Gain: the native rows are absent and the reason names the components
    assert "none of its FMUs is native" in report["native"]["unavailable"]
    assert "src, g" in report["native"]["unavailable"]
    assert {(r["fmus"], r["master"]) for r in report["steps_table"][0]["rows"] if "unavailable" not in r} >= {
        ("pythonfmu", "python"), ("pythonfmu", "kernel")}
    assert report["steps_table"][0]["kernel_bit_equal"] == {"pythonfmu": True}
    if HAS_LIBCOSIM:
        assert _positive_finite(report["libcosim_ratio"])
        assert report["libcosim"]["final_relative_deviation"] < 1e-12


def test_bench_loop_table_native_kernel_libcosim_and_monolithic_at_three_steps(built_examples, capsys):
    argv = ["bench", str(built_examples / "hmbtr"), "--stop-time", "0.01", "--repeat", "1", "--no-profile",
            "--json"]
    if not HAS_LIBCOSIM:
        argv.append("--no-libcosim")
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["native"]["variant"] == "native" and report["native"]["built"]
    table = report["steps_table"]
    assert [s["step_size"] for s in table] == [2e-4, 5e-5, 2e-5] and [s["steps"] for s in table] == [50, 200, 500]
    expected = {("pythonfmu", "python"), ("pythonfmu", "kernel"), ("native", "python"), ("native", "kernel"),
                ("linear model", "monolithic numpy"), ("linear model", "monolithic C")}
    if HAS_LIBCOSIM:
        expected |= {("native", "libcosim")}
    for step in table:
        rows = step["rows"]
        assert not [r for r in rows if "unavailable" in r], rows
        assert {(r["fmus"], r["master"]) for r in rows} == expected
        for r in rows:
            assert _positive_finite(r["us_per_step"]) and _positive_finite(r["real_time_factor"]), r
            assert _positive_finite(r["cpu_us_per_step"]), r
        # the bench's own checks: kernel == Python master bit for bit, C monolithic == numpy monolithic
        assert step["kernel_bit_equal"] == {"pythonfmu": True, "native": True}
        mono_c = next(r for r in rows if r["master"] == "monolithic C")
        assert mono_c["max_deviation_from_numpy"] < 1e-12 and mono_c["states"] > 10
        assert mono_c["phases"] == round(2e-4 / step["step_size"])
        for key in ("kernel_speedup_native", "native_over_pythonfmu_speedup", "native_monolithic_ratio",
                    "native_real_time_factor") + (("native_libcosim_ratio",) if HAS_LIBCOSIM else ()):
            assert _positive_finite(step["ratios"][key]), key
    met = report["native_goals_met"]
    assert set(met) == {"native_real_time_factor", "native_libcosim_ratio", "native_monolithic_ratio"}
    assert all(isinstance(v, bool) for k, v in met.items() if HAS_LIBCOSIM or k != "native_libcosim_ratio")
    assert "native / kernel" in report["summary"]


def test_compiled_monolithic_loop_equals_the_periodic_system_simulation():
    import numpy as np

    from orchestrator.bench import _step_state_space_c
    from orchestrator.linear_system import PeriodicSystem

    rng = np.random.default_rng(7)
    nx, nu, ny, n = 6, 2, 3, 40
    phases = tuple((0.3 * rng.standard_normal((nx, nx)), rng.standard_normal((nx, nu)),
                    rng.standard_normal((ny, nx)), rng.standard_normal((ny, nu))) for _ in range(3))
    u = np.vstack([np.zeros(nu), rng.standard_normal((n, nu))])
    _, y, _ = _step_state_space_c(list(phases), u)  # starts from x = 1e-6 in every entry
    # The same recurrence from rest plus the free response of x0 = 1e-6 (linearity), by PeriodicSystem
    ref = PeriodicSystem(phases, 1e-3, ("a", "b"), ("p", "q", "r")).simulate(u[1:].T).T
    x = np.full(nx, 1e-6)
    for k in range(n):
        A, _, C, _ = phases[k % 3]
        ref[k] += C @ x
        x = A @ x
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
