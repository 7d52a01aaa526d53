"""Plots of rotor results (matplotlib, Agg backend): Campbell diagram."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_campbell(result, path, *, title=""):
    """Write a Campbell diagram (whirl frequencies, 1X line, forward critical speeds) to ``path`` (PNG)."""
    rpm = result.speeds_rpm
    fig, ax = plt.subplots(figsize=(7, 5))
    styles = {
        "forward": ("tab:blue", "forward"),
        "backward": ("tab:red", "backward"),
        "none": ("0.5", "none"),
    }
    seen = set()
    for kind, (color, label) in styles.items():
        mask = result.whirl == kind
        f = np.where(mask, result.frequency_hz, np.nan)
        for k in range(f.shape[1]):
            ax.plot(rpm, f[:, k], ".", ms=3, color=color, label=None if kind in seen else label)
            seen.add(kind)
    ax.plot(rpm, rpm / 60, "k--", lw=1, label="1X")
    for c in result.critical_speeds_rpm:
        ax.plot(c, c / 60, "ko", mfc="none")
        ax.annotate(f"{c:.0f} rpm", (c, c / 60), textcoords="offset points", xytext=(5, -12), fontsize=8)
    fmax = np.nanmax(result.frequency_hz) if np.isfinite(result.frequency_hz).any() else rpm[-1] / 60
    ax.set_ylim(0, 1.05 * fmax)
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("whirl frequency [Hz]")
    ax.set_title(title or "Campbell diagram")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
