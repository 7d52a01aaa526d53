"""Plots of modal updating (matplotlib, Agg): measured vs model frequencies, MAC matrix."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_frequencies(result, data, path) -> Path:
    """Model against measured frequency, before and after, with the 1-sigma bars and the diagonal."""
    fm = np.array([m.frequency_hz for m in data.modes])
    sig = np.array([m.uncertainty_hz for m in data.modes])
    fb = np.array([p.frequency_hz for p in result.before.paired])
    fa = np.array([p.frequency_hz for p in result.after.paired])
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.5))
    lim = [0, 1.1 * np.nanmax(np.concatenate([fm, fb, fa]))]
    ax.plot(lim, lim, "k--", lw=1)
    ax.errorbar(fm, fb, xerr=sig, fmt="o", mfc="none", label="model before")
    ax.errorbar(fm, fa, xerr=sig, fmt="x", label="model after")
    ax.set_xlabel("measured frequency [Hz]")
    ax.set_ylabel("model frequency [Hz]")
    ax.legend()
    ax.grid(alpha=0.3)
    k = np.arange(fm.size)
    ax2.axhline(0, color="k", lw=1)
    ax2.bar(k - 0.2, (fb - fm) / sig, 0.4, label="before")
    ax2.bar(k + 0.2, (fa - fm) / sig, 0.4, label="after")
    ax2.set_xticks(k, [m.label for m in data.modes], rotation=45, ha="right", fontsize=8)
    ax2.set_ylabel("(model - measured) / sigma")
    ax2.set_yscale("symlog", linthresh=3)
    ax2.legend()
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_mac(result, data, path) -> Path | None:
    """MAC between the measured shapes and the model modes (after updating), one panel per speed."""
    macs = result.after.mac_matrix
    if not macs:
        return None
    fig, axes = plt.subplots(1, len(macs), figsize=(5 * len(macs), 4.2), squeeze=False)
    for ax, (speed, (mac, fmodel, group)) in zip(axes[0], sorted(macs.items()), strict=True):
        im = ax.imshow(mac, vmin=0, vmax=1, cmap="viridis", aspect="auto")
        ax.set_yticks(range(len(group)), [data.modes[i].label for i in group], fontsize=8)
        ax.set_xticks(range(len(fmodel)), [f"{f:.0f}" for f in fmodel], rotation=90, fontsize=7)
        ax.set_xlabel("model mode [Hz]")
        ax.set_title(f"MAC at {speed:g} rpm")
    fig.colorbar(im, ax=axes[0].tolist())
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
