"""``rotorcosim identify ... --time-series``: the raw records of every run as a time-series dataset.

The records are checked against a direct simulation of the same run (exact: CSV floats round-trip), and
against the analytic loop that ``calibrate`` builds (its time-domain residual: the co-simulated FMUs against
the exact h-rate periodic model of the loop, independent code).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from _exp_helpers import H, closed_loop_simulator

from orchestrator.cli import main
from orchestrator.dataset import read_dataset
from orchestrator.errors import ExperimentError
from orchestrator.experiments import ExperimentIncomplete, load_experiment, parse_experiment, signals
from orchestrator.experiments.identify import identify
from orchestrator.experiments.runner import MAX_RECORD_BYTES, plan, record_bytes, run_experiment_with_records

# Linear regime (linear force law, bidirectional coil currents, no ADC/DAC quantization): the analytic loop
# is then the co-simulation to rounding, so the time-domain residual below measures the records only.
LINEAR = ("amplifier.coil_current_min=-3.75", "amplifier.force_law=linear", "controller.quantization=false")

# A short copy of examples/hmbtr/experiments/multisine.toml: 10 Hz resolution (2000-step period at 50 us),
# 2 settle + 4 analysed periods, 40 log-spaced lines: 12000 steps per input.
SHORT_MULTISINE = """
[experiment]
kind = "multisine"
system = "hmbtr"
description = "short closed-loop multisine"
inputs = ["exc_DE_x", "exc_NDE_x"]
outputs = ["y_DE_x", "y_NDE_x"]
amplitude = 0.05
step_size = 5e-05
nyquist_hz = 2500.0
units = "V/V"

[multisine]
f_min_hz = 10.0
f_max_hz = 1000.0
frequency_resolution_hz = 10.0
lines = 40
spacing = "log"
settle = "fixed"
settle_periods = 2
periods = 4
settle_tolerance = 0.05
"""


def _params():
    return [a for p in LINEAR for a in ("--param", p)]


def test_hmbtr_records_equal_a_direct_simulation_and_the_analytic_loop(native_examples, tmp_path, capsys):
    from orchestrator.master import SystemSimulator
    from orchestrator.ssp import parse_overrides

    system = native_examples / "hmbtr"
    exp_file = tmp_path / "short_multisine.toml"
    exp_file.write_text(SHORT_MULTISINE)
    out = tmp_path / "ds"
    # Two Dask workers: the records travel back with the runs' results.
    rc = main(["identify", str(system), "--experiment", str(exp_file), "--out", str(out), "--time-series",
               "--workers", "2", "--no-progress", "--json", *_params()])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert json.loads(captured.out)["time_series"] == str(out / "timeseries" / "dataset.toml")
    assert (out / "dataset.toml").is_file()  # the FRF dataset is still written

    sim = SystemSimulator(str(system), overrides=tuple(sorted(parse_overrides(list(LINEAR)).items())),
                          algorithm="gauss_seidel")
    ds = read_dataset(out / "timeseries", known_inputs=sim.inputs, known_outputs=sim.outputs,
                      expected_units={"exc_DE_x": "V", "exc_NDE_x": "V", "y_DE_x": "V", "y_NDE_x": "V"})
    assert ds.kind == "timeseries" and ds.complete
    exp = load_experiment(exp_file)
    h = exp.step_size
    runs = plan(exp, step_size=h)
    excitation = signals(exp, step_size=h)
    assert [c.input for c in ds.channels] == ["exc_DE_x", "exc_NDE_x"]
    for run, c in zip(runs, ds.channels, strict=True):
        assert list(c.columns) == [run.input, "y_DE_x", "y_NDE_x"]  # the driven input, then the outputs
        assert c.units == {run.input: "V", "y_DE_x": "V", "y_NDE_x": "V"}
        n = run.n_steps + 1
        np.testing.assert_allclose(c.time_s, np.arange(n) * h, rtol=0, atol=1e-15)
        # The same run simulated here directly: the excitation is regenerated from the experiment file.
        inputs = excitation[run.index]
        direct = sim(inputs, step_size=h, n_steps=run.n_steps, outputs=list(exp.outputs))
        np.testing.assert_allclose(c.columns[run.input], inputs[run.input], rtol=0, atol=1e-12)
        for name in exp.outputs:
            assert np.ptp(direct[name]) > 1e-3  # a real response (V), not zeros
            np.testing.assert_allclose(c.columns[name], direct[name], rtol=0, atol=1e-12)

    # calibrate reads the records as they are (one excited input per file, the system's step, phase 0 first)
    # and drives its analytic loop with them: the exact model reproduces the co-simulated outputs.
    cal = tmp_path / "cal"
    rc = main(["calibrate", str(system), "--data", str(out / "timeseries"), "--out", str(cal),
               "--scheduler", "serial", "--json", *_params()])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    report = json.loads(captured.out)
    assert report["effects"] == []
    tdr = report["time_domain_residual"]
    assert tdr["relative_rms_before"] < 1e-9, tdr


@dataclass(frozen=True)
class _FailsOn:
    """A simulator that fails every run exciting ``bad`` (a run that cannot finish)."""

    inner: object
    bad: str

    inputs = property(lambda self: self.inner.inputs)
    outputs = property(lambda self: self.inner.outputs)

    def __call__(self, inputs, **kw):
        if self.bad in inputs:
            raise ExperimentError(f"{self.bad}: simulated failure")
        return self.inner(inputs, **kw)


MULTISINE = f"""
[experiment]
kind = "multisine"
inputs = ["e1", "e2"]
outputs = ["y1", "y2"]
amplitude = 0.1
step_size = {H!r}
units = "m/V"

[multisine]
f_min_hz = 5.0
f_max_hz = 1000.0
frequency_resolution_hz = 5.0
settle = "fixed"
settle_periods = 1
periods = 4
"""


def test_partial_experiment_writes_the_records_of_the_runs_that_finished(tmp_path):
    exp = parse_experiment(MULTISINE)
    sim = closed_loop_simulator()
    with pytest.raises(ExperimentIncomplete) as info:
        identify(exp, _FailsOn(sim, "e2"), tmp_path / "ds", scheduler="serial", progress=False,
                 time_series=True, units={"e1": "V", "y1": "m", "y2": "m"})
    assert info.value.time_series == tmp_path / "ds" / "timeseries" / "dataset.toml"
    with pytest.warns(UserWarning, match="incomplete"):
        ds = read_dataset(tmp_path / "ds" / "timeseries")
    assert not ds.complete and "e2: simulated failure" in ds.reason
    (c,) = ds.channels  # only the e1 run finished
    assert c.input == "e1" and c.units == {"e1": "V", "y1": "m", "y2": "m"}
    run = plan(exp)[0]
    u = {"e1": c.columns["e1"]}
    direct = sim(u, step_size=H, n_steps=run.n_steps, outputs=["y1", "y2"])
    assert np.ptp(direct["y1"]) > 0
    for name in ("y1", "y2"):
        np.testing.assert_allclose(c.columns[name], direct[name], rtol=0, atol=1e-12)


def test_records_above_the_size_limit_are_refused_before_any_run(tmp_path):
    # 0.001 Hz resolution at 0.125 ms: an 8e6-step period, 5 periods per run, 2 runs, 4 float64 columns
    # (time, the excited input, 2 outputs): 2.4 GiB.
    exp = parse_experiment(MULTISINE.replace("frequency_resolution_hz = 5.0", "frequency_resolution_hz = 0.001")
                           .replace("f_min_hz = 5.0", "f_min_hz = 0.01"))
    runs = plan(exp)
    expected = 8 * (1 + 1 + 2) * sum(r.n_steps + 1 for r in runs)
    assert record_bytes(exp, runs) == expected
    assert expected > MAX_RECORD_BYTES  # else this test would not test the limit

    def never(*a, **k):
        raise AssertionError("a run was started")

    never.inputs, never.outputs = ("e1", "e2"), ("y1", "y2")
    with pytest.raises(ExperimentError, match=r"GiB, above the 2 GiB limit of --time-series"):
        run_experiment_with_records(exp, never, scheduler="serial", progress=False)
