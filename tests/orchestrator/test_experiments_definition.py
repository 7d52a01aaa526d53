"""Experiment TOML files: the documented format parses, every bad input names file, line and field."""

from __future__ import annotations

import numpy as np
import pytest

from fmus.errors import DefinitionError
from orchestrator.experiments import OZ_IN_TO_KG_M, load_experiment, parse_experiment

GOOD = """\
[experiment]
kind = "stepped_sine"
system = "hmbtr"
description = "closed-loop stepped sine"
inputs = ["exc_DE_x", "exc_NDE_x"]
outputs = ["y_DE_x", "y_NDE_x"]
amplitude = [0.05, 0.1]
step_size = 2e-4
nyquist_hz = 2500.0
units = "V/V"

[stepped_sine]
frequencies_hz = { start = 5.0, stop = 1000.0, points = 40, spacing = "log" }
settle_cycles = 20
settle_s = 0.2
measure_cycles = 10
"""


def test_good_file_parses_with_every_field(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(GOOD)
    exp = load_experiment(path)
    assert exp.kind == "stepped_sine" and exp.system == "hmbtr" and exp.units == "V/V"
    assert exp.inputs == ("exc_DE_x", "exc_NDE_x") and exp.outputs == ("y_DE_x", "y_NDE_x")
    assert exp.amplitude == (0.05, 0.1)
    assert exp.step_size == 2e-4 and exp.nyquist_hz == 2500.0 and exp.source == str(path)
    np.testing.assert_allclose(exp.settings.frequencies_hz, np.geomspace(5.0, 1000.0, 40))
    assert exp.settings.settle_cycles == 20 and exp.settings.measure_cycles == 10


def test_scalar_amplitude_applies_to_every_input_and_list_of_frequencies():
    text = GOOD.replace("amplitude = [0.05, 0.1]", "amplitude = 0.2").replace(
        '{ start = 5.0, stop = 1000.0, points = 40, spacing = "log" }', "[10, 20.5, 40]"
    )
    exp = parse_experiment(text)
    assert exp.amplitude == (0.2, 0.2)
    np.testing.assert_allclose(exp.settings.frequencies_hz, [10.0, 20.5, 40.0])


def test_runup_unbalance_in_oz_in_is_converted_to_kg_m():
    text = """
[experiment]
kind = "runup"
outputs = ["y"]
[runup]
speed_input = "speed"
force_inputs = ["Fx", "Fy"]
unbalance_oz_in = 0.03
speed_start_hz = 10
speed_stop_hz = 200
ramp_s = 10
"""
    exp = parse_experiment(text)
    # 0.03 oz in: the HMBTR standard unbalance, 2.16e-5 kg m.
    assert exp.settings.unbalance_kg_m == pytest.approx(0.03 * 0.028349523125 * 0.0254, rel=1e-15)
    assert OZ_IN_TO_KG_M == pytest.approx(7.200778e-4, rel=1e-6)
    assert exp.inputs == ("Fx", "Fy")


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('kind = "stepped_sine"', 'kind = "hammer"', r"exp.toml:2: experiment.kind: must be one of"),
        (
            "settle_cycles = 20",
            "settle_cycles = -1",
            r"exp.toml:14: stepped_sine.settle_cycles: must be >= 0",
        ),
        (
            "measure_cycles = 10",
            "measure_cycles = 2.5",
            r"exp.toml:16: stepped_sine.measure_cycles: must be an "
            r"integer",
        ),
        (
            "amplitude = [0.05, 0.1]",
            "amplitude = [0.05, 0.1, 0.2]",
            r"exp.toml:7: experiment.amplitude: needs one "
            r"value or one per input \(2\), got 3",
        ),
        (
            "amplitude = [0.05, 0.1]",
            "amplitude = [0.05, -0.1]",
            r"experiment.amplitude: must be finite numbers > 0",
        ),
        (
            'outputs = ["y_DE_x", "y_NDE_x"]',
            'outputs = ["y_DE_x", "y_DE_x"]',
            r"experiment.outputs: lists a "
            r"connector twice",
        ),
        ('outputs = ["y_DE_x", "y_NDE_x"]', "outputs = []", r"experiment.outputs: must be a connector name"),
        ("step_size = 2e-4", "step_size = 0", r"exp.toml:8: experiment.step_size: must be > 0"),
        ("settle_s = 0.2", "settle_z = 0.2", r"exp.toml:15: stepped_sine.settle_z: unknown field"),
        ('units = "V/V"', 'units = "V/V"\ncolour = "red"', r"exp.toml:11: experiment.colour: unknown field"),
        ('spacing = "log" }', 'spacing = "cubic" }', r"stepped_sine.frequencies_hz: spacing: must be one of"),
        ("points = 40", "points = 1", r"stepped_sine.frequencies_hz: needs stop > start and points >= 2"),
        (
            '{ start = 5.0, stop = 1000.0, points = 40, spacing = "log" }',
            "[10, 5]",
            r"exp.toml:13: stepped_sine.frequencies_hz: must be finite, > 0 and strictly increasing",
        ),
        ('inputs = ["exc_DE_x", "exc_NDE_x"]\n', "", r"experiment.inputs: missing \(required\)"),
        (
            "measure_cycles = 10",
            "measure_cycles = true",
            r"stepped_sine.measure_cycles: must be a finite number",
        ),
        (
            "[stepped_sine]",
            "[multisine]",
            r"exp.toml:12: multisine: unexpected table for an experiment of kind",
        ),
        ("nyquist_hz = 2500.0", "nyquist_hz = = 2500.0", r"exp.toml: invalid TOML: .*line 9, column 14"),
    ],
)
def test_bad_field_is_reported_with_file_line_and_field(tmp_path, old, new, match):
    assert old in GOOD
    path = tmp_path / "exp.toml"
    path.write_text(GOOD.replace(old, new))
    with pytest.raises(DefinitionError, match=match):
        load_experiment(path)


def test_missing_kind_table_and_missing_experiment_table():
    with pytest.raises(DefinitionError, match=r"stepped_sine: missing \[stepped_sine\] table"):
        parse_experiment(GOOD.split("[stepped_sine]")[0])
    with pytest.raises(DefinitionError, match=r"experiment: missing \[experiment\] table"):
        parse_experiment("[stepped_sine]\nsettle_s = 1\n")


def test_missing_file_is_a_definition_error(tmp_path):
    with pytest.raises(DefinitionError, match="cannot read experiment file"):
        load_experiment(tmp_path / "nope.toml")


@pytest.mark.parametrize(
    ("table", "match"),
    [
        (
            "[multisine]\nf_min_hz = 100\nf_max_hz = 50\nfrequency_resolution_hz = 1\n",
            r"multisine.f_max_hz: must be greater than f_min_hz",
        ),
        (
            "[multisine]\nf_min_hz = 1\nf_max_hz = 50\nfrequency_resolution_hz = 1\nperiods = 1\n",
            r"multisine.periods: must be >= 2",
        ),
        (
            '[chirp]\nf_start_hz = 1\nf_stop_hz = 50\nsweep_s = 1\nmethod = "quadratic"\n',
            r"chirp.method: must be one of linear, logarithmic",
        ),
        ("[impact]\nwidth_s = 0.01\nrecord_s = 0.015\n", r"impact.record_s: must be longer than twice"),
        ("[impact]\nrecord_s = 1.0\n", r"impact.width_s: missing \(required\)"),
    ],
)
def test_bad_settings_of_other_kinds(table, match):
    kind = table.split("]")[0][1:]
    text = f'[experiment]\nkind = "{kind}"\ninputs = ["a"]\noutputs = ["b"]\namplitude = 1.0\n\n{table}'
    with pytest.raises(DefinitionError, match=match):
        parse_experiment(text)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (
            "unbalance_kg_m = 1e-5\nunbalance_oz_in = 0.03\n",
            "give exactly one of unbalance_kg_m or unbalance_oz_in",
        ),
        ("", "give exactly one of unbalance_kg_m or unbalance_oz_in"),
        ('unbalance_kg_m = 1e-5\nspeed_units = "furlong"\n', "runup.speed_units: must be one of"),
    ],
)
def test_bad_runup_settings(extra, match):
    text = (
        '[experiment]\nkind = "runup"\noutputs = ["y"]\n[runup]\nspeed_input = "w"\nforce_inputs = ["F"]\n'
        f"speed_start_hz = 1\nspeed_stop_hz = 2\nramp_s = 1\n{extra}"
    )
    with pytest.raises(DefinitionError, match=match):
        parse_experiment(text)
