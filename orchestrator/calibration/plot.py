"""Plots of a calibration: measured vs model before and after, and the residual (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_overlay(frequency_hz, measured, before, after, channels, path: str | Path) -> Path:
    """Bode overlay per channel: data, model before, model after. ``measured``/... are (n_f, n_ch)."""
    n = measured.shape[1]
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6), squeeze=False, sharex=True)
    for c in range(n):
        for H, label, style in ((measured, "measured", "k."), (before, "model before", "C1--"),
                                (after, "model after", "C0-")):
            axes[0, c].semilogx(frequency_hz, 20 * np.log10(np.abs(H[:, c])), style, label=label, ms=3)
            axes[1, c].semilogx(frequency_hz, np.degrees(np.unwrap(np.angle(H[:, c]))), style, ms=3)
        axes[0, c].set_title(f"{channels[c][0]} -> {channels[c][1]}", fontsize=9)
        axes[1, c].set_xlabel("frequency [Hz]")
    axes[0, 0].set_ylabel("magnitude [dB]")
    axes[1, 0].set_ylabel("phase [deg]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_residual(res_before, res_after, path: str | Path) -> Path:
    """Log-magnitude [dB] and phase [deg] error against frequency, before and after."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for res, label, style in ((res_before, "before", "C1"), (res_after, "after", "C0")):
        for c in range(len(res.channels)):
            kw = {"color": style, "alpha": 0.8, "lw": 1}
            lab = f"{label}" if c == 0 else None
            axes[0].semilogx(res.frequency_hz, res.log_magnitude_error_db[:, c], label=lab, **kw)
            axes[1].semilogx(res.frequency_hz, res.phase_error_deg[:, c], **kw)
    axes[0].set_ylabel("log-magnitude error [dB]")
    axes[1].set_ylabel("phase error [deg]")
    axes[1].set_xlabel("frequency [Hz]")
    axes[0].legend()
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
