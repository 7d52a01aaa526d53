"""Plots of the ship model (matplotlib, Agg backend): RAOs and radiation-kernel fits."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fmus.ship.hull import DOF_NAMES  # noqa: E402
from fmus.ship.radiation import kernel_frequency_response  # noqa: E402

_UNITS = ("m/m", "m/m", "m/m", "deg/m", "deg/m", "deg/m")


def plot_raos(model, path, *, headings_deg=(180.0, 135.0, 90.0), n=300):
    """Write |RAO| of the six DOFs against frequency for a few headings to ``path`` (PNG)."""
    lo, hi = model.db.omega_range
    w = np.linspace(lo, hi, n)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
    for beta in headings_deg:
        rao = np.abs(model.rao(w, np.radians(beta)))
        rao[:, 3:] = np.degrees(rao[:, 3:])
        for k, ax in enumerate(axes.flat):
            ax.plot(w, rao[:, k], label=f"{beta:.0f} deg")
    for k, ax in enumerate(axes.flat):
        ax.set_title(DOF_NAMES[k])
        ax.set_ylabel(f"|RAO| [{_UNITS[k]}]")
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("wave frequency [rad/s]")
    axes[0, 0].legend(title="heading")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_kernel_fit(model, path):
    """Write the BEM retardation kernel K(jw) and its rational fits (diagonal terms) to ``path`` (PNG)."""
    db = model.db
    k = kernel_frequency_response(db.omega, db.added_mass, db.radiation_damping, db.added_mass_inf)
    w = np.linspace(db.omega[0] / 2, db.omega[-1] * 1.5, 400)
    kf = model.radiation.response(w)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
    for i, ax in enumerate(axes.flat):
        ax.plot(db.omega, k[:, i, i].real, "o", ms=3, color="tab:blue", label="Re K (BEM)")
        ax.plot(db.omega, k[:, i, i].imag, "s", ms=3, color="tab:red", label="Im K (BEM)")
        ax.plot(w, kf[:, i, i].real, "-", color="tab:blue", label="Re K (fit)")
        ax.plot(w, kf[:, i, i].imag, "-", color="tab:red", label="Im K (fit)")
        ax.set_title(f"{DOF_NAMES[i]}-{DOF_NAMES[i]}")
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("frequency [rad/s]")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
