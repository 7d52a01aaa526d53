"""Bode plots: one figure per FRF matrix, panels per (output, input), PNG written."""

from __future__ import annotations

import numpy as np
from matplotlib.image import imread

from orchestrator.experiments import UnbalanceResponse
from orchestrator.frf import FrfEstimate
from orchestrator.plot_frf import plot_frf, plot_sensitivity, plot_unbalance_response


def _est(n_out=2, n_in=3, complete=True):
    f = np.geomspace(5, 1000, 40)
    H = (1 / (1 + 1j * f / 100.0))[:, None, None] * np.ones((1, n_out, n_in))
    return FrfEstimate(
        f,
        H,
        np.ones(H.shape),
        [f"e{j}" for j in range(n_in)],
        [f"y{i}" for i in range(n_out)],
        units="m/N",
        complete=complete,
        reason="" if complete else "failed",
    )


def test_bode_png_has_magnitude_phase_and_coherence_panels_per_pair(tmp_path):
    est = _est(2, 2)
    path = tmp_path / "bode.png"
    fig = plot_frf(est, path, model=_est(2, 2), title="closed loop")
    assert len(fig.axes) == 2 * 2 * 3
    img = imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 300
    # The measured and the model lines are both drawn on the first magnitude panel.
    assert len(fig.axes[0].lines) == 2
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), 20 * np.log10(np.abs(est.H[:, 0, 0])))


def test_bode_without_coherence_and_incomplete_title(tmp_path):
    fig = plot_frf(_est(1, 1, complete=False), tmp_path / "b.png", coherence=False)
    assert len(fig.axes) == 2
    assert "INCOMPLETE" in fig.get_suptitle()
    assert (tmp_path / "b.png").stat().st_size > 1000


def test_unbalance_plot_draws_the_limit(tmp_path):
    speed = np.linspace(10, 100, 20)
    resp = UnbalanceResponse(speed, np.ones((20, 1)) * 1e-5, ("x",), 1e-5)
    fig = plot_unbalance_response(resp, tmp_path / "u.png", limit_m=1.14e-4)
    assert (tmp_path / "u.png").exists()
    assert any(np.allclose(line.get_ydata(), 1.14e-4) for line in fig.axes[0].lines)


def test_sensitivity_plot_shows_channels_and_zone_limits(tmp_path):
    from orchestrator.iso14839 import sensitivity_report

    f = np.geomspace(1, 1000, 50)
    S = np.column_stack([1 + 2 * np.exp(-((np.log(f / 100)) ** 2)), np.ones(50)])
    fig = plot_sensitivity(sensitivity_report(f, S, ["DE", "NDE"]), tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 1000
    labels = [line.get_label() for line in fig.axes[0].lines]
    assert labels[0].startswith("DE: peak 3.00 (zone ") and len(fig.axes[0].lines) == 2 + 3
