"""Plots of the support models (matplotlib, Agg backend): the fitted master curve."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_master_curve(fit, path, *, n_points: int = 300) -> Path:
    """Storage modulus and loss factor against reduced frequency, data shifted by the fitted ``a_T``.

    Parameters
    ----------
    fit : fmus.support.fit.MaterialFit
    path : path-like
        PNG file to write.
    n_points : int, keyword-only
        Points of the model curve.

    Returns
    -------
    Path of the written file.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mat, data = fit.material, fit.data
    t_ref = mat.reference_temperature
    # data shifted by the fitted per-isotherm a_T (the free values when the fit had no law)
    log_a = np.interp(data.temperature, fit.isotherm_temperatures, fit.log10_shift)
    reduced = data.frequency * 10.0**log_a  # Hz at T_ref
    k_t = mat.modulus_factor(data.temperature)
    f = np.logspace(np.log10(reduced.min()) - 0.3, np.log10(reduced.max()) + 0.3, n_points)
    model = mat.prony.complex_modulus(2 * np.pi * f)

    fig, (ax_e, ax_eta) = plt.subplots(2, 1, sharex=True, figsize=(7, 7), constrained_layout=True)
    colors = plt.cm.coolwarm(np.linspace(0, 1, fit.isotherm_temperatures.size))
    for tk, c in zip(fit.isotherm_temperatures, colors, strict=True):
        sel = data.temperature == tk
        ax_e.loglog(
            reduced[sel],
            data.storage_modulus[sel] / k_t[sel] / 1e6,
            "x",
            color=c,
            label=f"{tk - 273.15:.0f} degC",
        )
        ax_eta.semilogx(reduced[sel], data.loss_factor[sel], "x", color=c)
    ax_e.loglog(f, model.real / 1e6, "-", color="tab:red", label="Prony fit")
    ax_eta.semilogx(f, model.imag / model.real, "-", color="tab:blue", label="Prony fit")
    ax_e.set_ylabel("storage modulus E' [MPa]")
    ax_eta.set_ylabel("loss factor eta [-]")
    ax_eta.set_xlabel(f"reduced frequency f a_T at {t_ref - 273.15:.1f} degC [Hz]")
    ax_e.set_title(
        f"{mat.name}: master curve ({mat.prony.n_terms} Maxwell terms, {mat.shift.law.upper()}); "
        f"rms error E' {100 * fit.rms_storage_error:.2f} %, eta {100 * fit.rms_loss_factor_error:.2f} %",
        fontsize=9,
    )
    ax_e.legend(fontsize=7, ncol=2)
    for ax in (ax_e, ax_eta):
        ax.grid(True, which="both", alpha=0.3)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
