"""``rotorcosim iso14839`` on the built HMBTR systems: zones consistent with the peaks, peaks equal to the
transfer exc_k -> ch_k.u of the analytic loop, plot written, bad input refused with exit code 2."""

import json

import numpy as np
from numpy.testing import assert_allclose

from orchestrator.analysis import system_loop
from orchestrator.analysis.loop import frf_function, with_outputs
from orchestrator.cli import main
from orchestrator.iso14839 import sensitivity_zone


def _run(capsys, *argv):
    code = main(["iso14839", *map(str, argv), "--json"])
    return code, json.loads(capsys.readouterr().out) if code == 0 else None


def test_zones_are_those_of_the_peaks(built_examples, capsys, tmp_path):
    code, out = _run(capsys, built_examples / "hmbtr", "--plot", tmp_path / "s.png")
    assert code == 0
    assert [c["input"] for c in out["channels"]] == ["exc_DE_x", "exc_NDE_x"]
    assert [c["command"] for c in out["channels"]] == ["controller.ch_1.u", "controller.ch_2.u"]
    for c in out["channels"]:
        assert c["zone"] == sensitivity_zone(c["peak"])
        assert 0 < c["peak_frequency_hz"] < out["nyquist_hz"] == 2500.0
    assert out["zone"] == max(c["zone"] for c in out["channels"])
    assert out["spectral_radius"] < 1.0
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_peaks_are_the_maxima_of_the_command_transfer(built_examples, capsys):
    """Independent check on the same loop: evaluate exc_k -> ch_k.u on a dense grid around each reported
    peak; nothing there may exceed the reported peak, which the grid must approach to 1e-4."""
    _, out = _run(capsys, built_examples / "hmbtr")
    loop = system_loop(built_examples / "hmbtr")
    for k, c in enumerate(out["channels"], start=1):
        spec = with_outputs(loop, {"u": (("controller", f"ch_{k}.u"), 1.0)})
        f0 = c["peak_frequency_hz"]
        f = np.linspace(0.98 * f0, 1.02 * f0, 4001)
        mag = np.abs(frf_function(spec, [(c["input"], "u")])(f)[:, 0])
        assert mag.max() <= c["peak"] * (1 + 1e-4)
        assert_allclose(mag.max(), c["peak"], rtol=1e-4)


def test_modal_system_is_graded_too(built_examples, capsys):
    code, out = _run(capsys, built_examples / "hmbtr_modal")
    assert code == 0
    assert all(c["zone"] == sensitivity_zone(c["peak"]) for c in out["channels"])


def test_unknown_input_is_refused_with_one_line(built_examples, capsys):
    assert main(["iso14839", str(built_examples / "hmbtr"), "--input", "y_DE_x"]) == 2
    err = capsys.readouterr().err
    assert "no input 'y_DE_x'" in err and len(err.strip().splitlines()) == 1
