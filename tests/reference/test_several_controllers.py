"""The reference with several controllers on one clock (issue 16: examples/hmbtr_fe has one per plane).

Independent check: examples/hmbtr's two-channel SISO controller split into two controller FMUs, one per
channel (``controller`` keeps channel 1's law, ``controller_b`` gets channel 2's), is the same physical loop.
Its stacked reference must equal the single-controller reference (a different code path: one controller,
unqualified names) to rounding, and ``check-coupling`` must report the same errors on both. Controllers on
different clocks or with different delays are refused with one line.
"""

import json
import re
import shutil

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from orchestrator.cli import main
from orchestrator.master import load_system
from orchestrator.reference import continuous_poles, record_response, reference_from_system, spectral_radius

CHANNEL_LAW = {
    1: [{"type": "pid", "kp": 5.0, "ki": 0.0, "kd": 0.06, "tf": 0.000265}],
    2: [{"type": "pid", "kp": 5.0, "ki": 0.5, "kd": 0.06, "tf": 0.000265}],
}
for _chain in CHANNEL_LAW.values():
    _chain += [{"type": "lowpass", "order": 2, "frequency_hz": 600.0},
               {"type": "notch", "frequency_hz": 112.0, "depth_db": -20.0, "damping": 0.2},
               {"type": "notch", "frequency_hz": 480.0, "depth_db": -20.0, "damping": 0.2}]


def _law(channels):
    return json.dumps({"kind": "siso", "channels": list(channels),
                       "channel_blocks": {str(c): CHANNEL_LAW[c] for c in channels}})


# The same law, stated explicitly on both systems so that a change of the example's reading does not
# change what is compared.
SINGLE = {"controller.law": _law([1, 2]), "controller.sample_period": 2e-4, "controller.sensor_gain": 8000.0}
SPLIT = {"controller.law": _law([1]), "controller.sample_period": 2e-4, "controller.sensor_gain": 8000.0,
         "controller_b.law": _law([2]), "controller_b.sample_period": 2e-4, "controller_b.sensor_gain": 8000.0}


@pytest.fixture(scope="module")
def split_hmbtr(built_examples, tmp_path_factory):
    """examples/hmbtr with channel 2 (NDE) on a second controller FMU ``controller_b``."""
    root = tmp_path_factory.mktemp("split") / "hmbtr"
    shutil.copytree(built_examples / "hmbtr", root)
    ssd = root / "SystemStructure.ssd"
    text = ssd.read_text()
    block = re.search(r'( *<ssd:Component name="controller" .*?</ssd:Component>\n)', text, re.S).group(1)
    text = text.replace(block, block + block.replace('name="controller"', 'name="controller_b"'))
    text, n = re.subn(r'(startElement|endElement)="controller"( (?:start|end)Connector="ch_2\.)',
                      r'\1="controller_b"\2', text)
    assert n == 4  # ch_2.y, ch_2.u, ch_2.exc, ch_2.v
    text, n = re.subn(r'order="controller ', 'order="controller controller_b ', text)
    assert n == 1
    ssd.write_text(text)
    return root


def test_stacked_controllers_equal_the_single_controller(built_examples, split_hmbtr):
    with load_system(built_examples / "hmbtr", overrides=SINGLE) as system:
        one = reference_from_system(system).held(5e-5, "end")
    with load_system(split_hmbtr, overrides=SPLIT) as system:
        two = reference_from_system(system).held(5e-5, "end")
    assert two.metadata["controller"] == "controller, controller_b"
    assert sorted(two.metadata["controllers"]) == ["controller", "controller_b"]
    assert "controller_b.ch_2.u" in two.plant.commands and "controller.ch_1.y" in two.plant.sampled
    assert all(v.startswith("ch_") for v in one.plant.commands + one.plant.sampled)  # one controller: unqualified
    assert two.controller.Ts == one.controller.Ts and two.controller.delay == one.controller.delay
    # Channel 2's unused inputs/commands on controller (and 1's on controller_b) add only shift-free slots:
    # the same number of lifted poles away from z = 0, equal to rounding.
    p1, p2 = continuous_poles(one), continuous_poles(two)
    assert len(p1) == len(p2)
    rows, cols = linear_sum_assignment(np.abs(p1[:, None] - p2[None, :]))
    assert np.max(np.abs(p2[cols] - p1[rows]) / np.abs(p1[rows])) < 1e-8
    assert spectral_radius(two) == pytest.approx(spectral_radius(one), rel=1e-12)
    assert two.plant.inputs == one.plant.inputs and two.plant.outputs == one.plant.outputs
    f = np.geomspace(5.0, 1000.0, 60)
    lag = [1] * len(one.plant.outputs)  # both outputs are pass-through ch_k.v
    h1, h2 = record_response(one, f, lag), record_response(two, f, lag)
    assert np.max(np.abs(h2 - h1)) <= 1e-9 * np.max(np.abs(h1))


def _check(capsys, path, *extra):
    code = main(["check-coupling", str(path), "--no-search", "--json", *extra])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else None), captured.err


def _params(overrides):
    return [a for k, v in overrides.items() for a in ("--param", f"{k}={v}")]


def test_check_coupling_reports_the_same_on_the_split_loop(built_examples, split_hmbtr, capsys):
    """Co-simulation side too: the split system's analytic co-simulation (two controller FMUs, declared order
    'controller controller_b amplifier rotor') against the stacked reference gives the single controller's
    numbers, and the pass-through outputs of both controllers are recorded one step late."""
    code, one, err = _check(capsys, built_examples / "hmbtr", *_params(SINGLE))
    assert code == 0, err
    code, two, err = _check(capsys, split_hmbtr, *_params(SPLIT))
    assert code == 0, err
    assert sorted(two["system_outputs"]["recorded_one_step_late"]) == ["y_DE_x", "y_NDE_x"]
    assert two["passed"] and one["passed"]
    for key in ("worst_db", "worst_deg", "worst_pole_rel_shift", "worst_pole_zeta_change"):
        assert two[key] == pytest.approx(one[key], rel=1e-6, abs=1e-9), key
    assert two["reference_spectral_radius"] == pytest.approx(one["reference_spectral_radius"], rel=1e-12)
    # Every channel (exc_* and F_* -> y_*) the same, not only the worst.
    assert [(c["input"], c["output"]) for c in two["channels"]] == [(c["input"], c["output"]) for c in one["channels"]]
    assert len(one["channels"]) == 8
    for c1, c2 in zip(one["channels"], two["channels"], strict=True):
        assert c2["worst_db"] == pytest.approx(c1["worst_db"], rel=1e-6, abs=1e-9)
        assert c2["worst_deg"] == pytest.approx(c1["worst_deg"], rel=1e-6, abs=1e-9)


@pytest.mark.parametrize(("override", "words"), [
    ({"controller_b.sample_period": 1e-4}, ["'controller' (sample_period 0.0002 s)",
                                            "'controller_b' (sample_period 0.0001 s)", "one clock"]),
    ({"controller_b.extra_delay": 5e-5}, ["'controller' (delay 0 s)", "'controller_b' (delay 5e-05 s",
                                          "one delay"]),
])
def test_controllers_on_different_clocks_or_delays_are_refused(split_hmbtr, capsys, override, words):
    code, _, err = _check(capsys, split_hmbtr, *_params({**SPLIT, **override}))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


def test_hmbtr_fe_planes_are_two_copies_of_one_loop(built_examples):
    """examples/hmbtr_fe: the axisymmetric FE rotor at standstill with identical controllers and amplifiers per
    plane, stacked into one controller, must have every closed-loop pole twice (the x and the y plane), the
    growing 470 Hz pole included (the loop the example declares is unstable)."""
    with load_system(built_examples / "hmbtr_fe") as system:
        ref = reference_from_system(system)
    assert ref.metadata["controller"] == "controller, controller_y"
    s = continuous_poles(ref)
    s = s[(s.imag > 1e-6 * np.abs(s)) & (np.abs(s) > 2 * np.pi * 5.0) & (np.abs(s) < 2 * np.pi * 1000.0)]
    s = s[np.argsort(np.abs(s))]
    assert len(s) >= 20 and len(s) % 2 == 0
    np.testing.assert_allclose(s[1::2], s[0::2], rtol=1e-7)
    grow = s[s.real > 0]
    assert len(grow) == 2 and np.allclose(np.abs(grow) / (2 * np.pi), 470.3, atol=0.5)
    assert spectral_radius(ref) > 1.003
