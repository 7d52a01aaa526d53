"""Datasets: round trips of every kind, wrapped/unwrapped phase, every bad input with its location."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from orchestrator.dataset import IncompleteDatasetWarning, read_dataset, write_dataset
from orchestrator.errors import DatasetError
from orchestrator.experiments import UnbalanceResponse
from orchestrator.frf import FrfEstimate


def _estimate(complete=True, reason=""):
    rng = np.random.default_rng(5)
    f = np.geomspace(5.0, 1000.0, 25)
    # A resonance so that the phase goes through more than 180 deg (unwrapping matters).
    s = 2j * np.pi * f
    w = 2 * np.pi * 80.0
    base = w**2 / (s**2 + 0.04 * w * s + w**2) * np.exp(-s * 1e-3)
    H = base[:, None, None] * (1 + 0.1 * rng.normal(size=(1, 2, 2)))
    coh = np.clip(1 - 0.01 * rng.random((25, 2, 2)), 0, 1)
    return FrfEstimate(
        f,
        H,
        coh,
        ("exc_DE_x", "exc_NDE_x"),
        ("y_DE_x", "y_NDE_x"),
        units="V/V",
        kind="stepped_sine",
        complete=complete,
        reason=reason,
    )


@pytest.mark.parametrize("form", ["db", "complex"])
def test_frf_round_trip(tmp_path, form):
    est = _estimate()
    write_dataset(tmp_path, est, system="hmbtr", description="closed loop", speed_rpm=0.0, frf_format=form)
    ds = read_dataset(
        tmp_path,
        known_inputs=est.inputs,
        known_outputs=est.outputs,
        expected_units={"y_DE_x/exc_DE_x": "V/V"},
    )
    assert ds.kind == "frf" and ds.system == "hmbtr" and ds.complete and len(ds.channels) == 4
    back = ds.frf_estimate()
    assert back.inputs == est.inputs and back.outputs == est.outputs and back.units == "V/V"
    np.testing.assert_allclose(back.frequency_hz, est.frequency_hz, rtol=0)
    np.testing.assert_allclose(back.H, est.H, rtol=1e-13)
    np.testing.assert_allclose(back.coherence, est.coherence, rtol=0)


def test_wrapped_and_unwrapped_phase_read_the_same(tmp_path):
    f = np.array([10.0, 20.0, 30.0, 40.0])
    unwrapped = np.array([-10.0, -170.0, -200.0, -390.0])
    wrapped = (unwrapped + 180.0) % 360.0 - 180.0
    mag = np.array([0.0, 6.0, -3.0, -20.0])
    H = {}
    for name, ph in (("w", wrapped), ("u", unwrapped)):
        d = tmp_path / name
        d.mkdir()
        (d / "ch.csv").write_text(
            "frequency_hz,magnitude_db,phase_deg\n"
            + "".join(f"{a},{b},{c}\n" for a, b, c in zip(f, mag, ph, strict=True))
        )
        (d / "dataset.toml").write_text(
            '[experiment]\nkind = "frf"\n\n[[channels]]\ninput = "e"\n'
            'output = "y"\nfile = "ch.csv"\nunits = "m/N"\n'
        )
        H[name] = read_dataset(d).channels[0].H
    np.testing.assert_allclose(H["w"], H["u"], rtol=1e-12)
    np.testing.assert_allclose(np.abs(H["u"]), 10 ** (mag / 20), rtol=1e-12)
    np.testing.assert_allclose(np.angle(H["u"], deg=True), wrapped, atol=1e-9)


def test_unbalance_response_round_trip(tmp_path):
    speed = np.linspace(10, 200, 30)
    resp = UnbalanceResponse(
        speed,
        np.column_stack([1e-5 * np.exp(1j * speed / 50), 2e-5 * np.exp(-1j * speed / 30)]),
        ("x_NDE", "y_NDE"),
        2.16e-5,
    )
    write_dataset(tmp_path, resp, system="hmbtr", speed_rpm=0.0)
    ds = read_dataset(tmp_path, known_outputs=["x_NDE", "y_NDE"])
    assert ds.kind == "unbalance_response"
    back = ds.unbalance_response(unbalance_kg_m=2.16e-5)
    np.testing.assert_allclose(back.response, resp.response, rtol=1e-12)
    np.testing.assert_allclose(ds.channels[0].amplitude_m, resp.amplitude_m[:, 0], rtol=1e-15)


def test_timeseries_round_trip_with_units_table(tmp_path):
    t = np.arange(100) * 2e-4
    data = {"time_s": t, "exc_DE_x": np.sin(t * 300), "y_DE_x": 1e-5 * np.cos(t * 300)}
    write_dataset(tmp_path, data, units={"exc_DE_x": "V", "y_DE_x": "m"})
    ds = read_dataset(
        tmp_path, known_inputs=["exc_DE_x"], known_outputs=["y_DE_x"], expected_units={"y_DE_x": "m"}
    )
    (ch,) = ds.channels
    assert ds.kind == "timeseries" and dict(ch.units) == {"exc_DE_x": "V", "y_DE_x": "m"}
    np.testing.assert_array_equal(ch.time_s, t)
    np.testing.assert_array_equal(ch.columns["y_DE_x"], data["y_DE_x"])


def test_incomplete_dataset_round_trips_and_warns(tmp_path):
    write_dataset(tmp_path, _estimate(complete=False, reason="12 of 60 runs failed; first: e1 at 400 Hz"))
    with pytest.warns(IncompleteDatasetWarning, match="dataset is incomplete: 12 of 60 runs failed"):
        ds = read_dataset(tmp_path)
    assert not ds.complete and ds.reason.startswith("12 of 60")
    assert not ds.frf_estimate().complete
    text = (tmp_path / "dataset.toml").read_text()
    assert "complete = false" in text


def test_complete_dataset_does_not_warn(tmp_path):
    write_dataset(tmp_path, _estimate())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_dataset(tmp_path)


GOOD_TOML = """\
[experiment]
kind = "frf"
system = "hmbtr"
speed_rpm = 0.0
description = "closed-loop stepped sine"

[[channels]]
input = "exc_NDE_x"
output = "y_NDE_x"
file = "nde.csv"
units = "V/V"
"""

GOOD_CSV = """\
frequency_hz,magnitude_db,phase_deg,coherence
10.0,-3.0,-10.0,0.99
20.0,-2.0,-20.0,0.98
30.0,-1.0,-40.0,0.97
40.0,2.0,-80.0,0.99
"""


def _write(tmp_path, toml=GOOD_TOML, csv=GOOD_CSV):
    (tmp_path / "dataset.toml").write_text(toml)
    (tmp_path / "nde.csv").write_text(csv)
    return tmp_path


def test_reference_dataset_reads(tmp_path):
    ds = read_dataset(_write(tmp_path), known_inputs=["exc_NDE_x"], known_outputs=["y_NDE_x"])
    ch = ds.channels[0]
    np.testing.assert_allclose(np.abs(ch.H), 10 ** (np.array([-3.0, -2, -1, 2]) / 20), rtol=1e-12)
    np.testing.assert_allclose(ch.coherence, [0.99, 0.98, 0.97, 0.99])


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (
            "frequency_hz,magnitude_db,phase_deg,coherence",
            "frequency_hz,magnitude_db,phase,coherence",
            r"nde.csv:1: missing column 'phase_deg' \(expected frequency_hz, magnitude_db, phase_deg or "
            r"frequency_hz, real, imag",
        ),
        (
            "30.0,-1.0",
            "15.0,-1.0",
            r"nde.csv:4: column 1 \(frequency_hz\): not strictly increasing \(15.0 after 20.0\)",
        ),
        ("20.0,-2.0", "10.0,-2.0", r"nde.csv:3: column 1 \(frequency_hz\): not strictly increasing"),
        ("-2.0,-20.0", "nan,-20.0", r"nde.csv:3: column 2 \(magnitude_db\): nan is not a finite number"),
        ("-20.0,0.98", "-20.0,abc", r"nde.csv:3: column 4 \(coherence\): not a number: 'abc'"),
        ("-40.0,0.97", "-40.0,1.2", r"nde.csv:4: column 4 \(coherence\): 1.2 outside \[0, 1\]"),
        (
            "40.0,2.0,-80.0,0.99",
            "40.0,2.0,-80.0",
            r"nde.csv:5: 3 values, the header \(line 1\) has 4 columns",
        ),
        (
            "phase_deg,coherence",
            "phase_deg,temperature",
            r"nde.csv:1: column 4 \(temperature\): unexpected column",
        ),
        (
            "phase_deg,coherence",
            "phase_deg,phase_deg",
            r"nde.csv:1: column 4 \(phase_deg\): duplicate column",
        ),
    ],
)
def test_bad_csv_is_reported_with_file_line_and_column(tmp_path, old, new, match):
    assert old in GOOD_CSV
    _write(tmp_path, csv=GOOD_CSV.replace(old, new))
    with pytest.raises(DatasetError, match=match):
        read_dataset(tmp_path)


@pytest.mark.parametrize(
    ("old", "new", "kwargs", "match"),
    [
        (
            'input = "exc_NDE_x"',
            'input = "exc_XYZ"',
            {"known_inputs": ["exc_NDE_x", "exc_DE_x"]},
            r"dataset.toml:8: channels\[0\].input: unknown input connector 'exc_XYZ' "
            r"\(known: exc_NDE_x, exc_DE_x\)",
        ),
        (
            'output = "y_NDE_x"',
            'output = "y_Q"',
            {"known_outputs": ["y_NDE_x"]},
            r"dataset.toml:9: channels\[0\].output: unknown output connector 'y_Q'",
        ),
        (
            'units = "V/V"',
            'units = "m/N"',
            {"expected_units": {"y_NDE_x/exc_NDE_x": "V/V"}},
            r"dataset.toml:11: channels\[0\].units: unit mismatch: 'y_NDE_x/exc_NDE_x' is in 'V/V', "
            r"the channel declares 'm/N'",
        ),
        (
            'file = "nde.csv"',
            'file = "missing.csv"',
            {},
            r"dataset.toml:10: channels\[0\].file: file 'missing.csv' "
            r"not found",
        ),
        ('units = "V/V"\n', "", {}, r"dataset.toml:7: channels\[0\]: missing field 'units'"),
        (
            'kind = "frf"',
            'kind = "movie"',
            {},
            r"dataset.toml:2: experiment.kind: must be one of frf, timeseries",
        ),
        ("speed_rpm = 0.0", "speed_rpm = -5.0", {}, r"dataset.toml:4: experiment.speed_rpm: must be >= 0"),
        ("speed_rpm = 0.0", 'speed_rpm = "fast"', {}, r"dataset.toml:4: experiment.speed_rpm: wrong type"),
        ("speed_rpm = 0.0", "speed_rpm = = 0.0", {}, r"dataset.toml: invalid TOML: .*line 4"),
        ("[[channels]]", "[[channel]]", {}, r"channels: needs at least one \[\[channels\]\] table"),
    ],
)
def test_bad_description_is_reported_with_file_line_and_field(tmp_path, old, new, kwargs, match):
    assert old in GOOD_TOML
    _write(tmp_path, toml=GOOD_TOML.replace(old, new))
    with pytest.raises(DatasetError, match=match):
        read_dataset(tmp_path, **kwargs)


def test_too_few_points_is_refused(tmp_path):
    _write(tmp_path, csv="frequency_hz,real,imag\n1.0,1.0,0.0\n2.0,1.0,0.0\n")
    with pytest.raises(DatasetError, match=r"nde.csv: only 2 data rows, at least 3 needed"):
        read_dataset(tmp_path)


def test_duplicate_pair_is_refused(tmp_path):
    toml = (
        GOOD_TOML
        + '\n[[channels]]\ninput = "exc_NDE_x"\noutput = "y_NDE_x"\nfile = "nde.csv"\nunits = "V/V"\n'
    )
    _write(tmp_path, toml=toml)
    with pytest.raises(
        DatasetError, match=r"dataset.toml:13: channels\[1\]: pair 'y_NDE_x' / 'exc_NDE_x' already"
    ):
        read_dataset(tmp_path)


def test_missing_dataset_toml_and_empty_csv(tmp_path):
    with pytest.raises(DatasetError, match="dataset.toml: cannot read dataset description"):
        read_dataset(tmp_path)
    _write(tmp_path, csv="# only a comment\n")
    with pytest.raises(DatasetError, match=r"nde.csv: empty file"):
        read_dataset(tmp_path)


def test_comment_lines_are_skipped_and_line_numbers_stay_true(tmp_path):
    _write(tmp_path, csv="# measured 2026-12-01\n" + GOOD_CSV.replace("30.0,-1.0", "15.0,-1.0"))
    with pytest.raises(DatasetError, match=r"nde.csv:5: column 1"):
        read_dataset(tmp_path)


def test_frf_channels_on_different_grids_cannot_form_a_matrix(tmp_path):
    toml = (
        GOOD_TOML + '\n[[channels]]\ninput = "exc_DE_x"\noutput = "y_NDE_x"\nfile = "de.csv"\nunits = "V/V"\n'
    )
    _write(tmp_path, toml=toml)
    (tmp_path / "de.csv").write_text(GOOD_CSV.replace("40.0,", "45.0,"))
    ds = read_dataset(tmp_path)
    with pytest.raises(DatasetError, match=r"de.csv: frequency grid differs from that of nde.csv"):
        ds.frf_estimate()


@pytest.mark.parametrize(
    ("csv", "kwargs", "match"),
    [
        (
            "time_s,a,b\n0,1,2\n1,1,2\n0.5,1,2\n",
            {},
            r"ts.csv:4: column 1 \(time_s\): not strictly increasing",
        ),
        ("t,a\n0,1\n1,1\n2,1\n", {}, r"ts.csv:1: column 1 \(t\): the first column must be 'time_s'"),
        (
            "time_s,a,zz\n0,1,2\n1,1,2\n2,1,2\n",
            {"known_inputs": ["a"], "known_outputs": ["b"]},
            r"ts.csv:1: column 3 \(zz\): unknown connector",
        ),
        ("time_s,a,b\n0,1,2\n1,inf,2\n2,1,2\n", {}, r"ts.csv:3: column 2 \(a\): inf is not a finite number"),
        (
            "time_s,a,b\n0,1,2\n1,1,2\n2,1,2\n",
            {"expected_units": {"b": "m"}},
            r"channels\[0\].units: unit mismatch: 'b' is in 'm', the channel declares 'mm'",
        ),
    ],
)
def test_bad_timeseries(tmp_path, csv, kwargs, match):
    (tmp_path / "dataset.toml").write_text(
        '[experiment]\nkind = "timeseries"\n\n[[channels]]\nfile = "ts.csv"\nunits = { a = "V", b = "mm" }\n'
    )
    (tmp_path / "ts.csv").write_text(csv)
    with pytest.raises(DatasetError, match=match):
        read_dataset(tmp_path, **kwargs)


def test_unbalance_amplitude_must_be_in_metres(tmp_path):
    (tmp_path / "dataset.toml").write_text(
        '[experiment]\nkind = "unbalance_response"\n\n[[channels]]\n'
        'output = "x"\nfile = "u.csv"\nunits = "mm"\n'
    )
    (tmp_path / "u.csv").write_text("speed_hz,amplitude_m,phase_deg\n1,1e-5,0\n2,2e-5,10\n3,3e-5,20\n")
    with pytest.raises(
        DatasetError,
        match=r"dataset.toml:7: channels\[0\].units: unit mismatch: the file's "
        r"columns are in 'm'",
    ):
        read_dataset(tmp_path)
    (tmp_path / "u.csv").write_text("speed_hz,amplitude_m,phase_deg\n1,1e-5,0\n2,-2e-5,10\n3,3e-5,20\n")
    (tmp_path / "dataset.toml").write_text((tmp_path / "dataset.toml").read_text().replace('"mm"', '"m"'))
    with pytest.raises(DatasetError, match=r"u.csv:3: column 2 \(amplitude_m\): -2e-05 outside \[0, inf\]"):
        read_dataset(tmp_path)


def test_identify_writes_a_dataset_and_keeps_a_failed_experiment_marked_incomplete(tmp_path):
    from _exp_helpers import DivergesAbove, H, closed_loop, closed_loop_simulator, frf

    from orchestrator.experiments import ExperimentIncomplete, parse_experiment
    from orchestrator.experiments.identify import identify

    text = f"""
[experiment]
kind = "stepped_sine"
system = "test2x2"
inputs = ["e1", "e2"]
outputs = ["y1", "y2"]
amplitude = 0.1
step_size = {H!r}
units = "m/V"
[stepped_sine]
frequencies_hz = [20.0, 120.0, 250.0, 500.0]
settle_s = 0.15
measure_cycles = 5
"""
    exp = parse_experiment(text)
    result, path = identify(exp, closed_loop_simulator(), tmp_path / "ok", scheduler="serial", progress=False)
    back = read_dataset(path.parent, known_inputs=["e1", "e2"], known_outputs=["y1", "y2"]).frf_estimate()
    np.testing.assert_allclose(back.H, frf(closed_loop(), [20.0, 120.0, 250.0, 500.0]), rtol=1e-3)
    assert back.units == "m/V"
    with pytest.raises(ExperimentIncomplete, match="incomplete: 2 of 8 runs failed") as info:
        identify(
            exp,
            DivergesAbove(closed_loop_simulator(), 300.0),
            tmp_path / "bad",
            scheduler="serial",
            progress=False,
        )
    with pytest.warns(IncompleteDatasetWarning, match="response not settled"):
        partial = read_dataset(info.value.dataset.parent)
    np.testing.assert_allclose(partial.frf_estimate().frequency_hz, [20.0, 120.0, 250.0])
