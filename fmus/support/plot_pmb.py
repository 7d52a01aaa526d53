"""Plots of the PMB rotor model (matplotlib, Agg backend): unbalance run-up against the PMB air gap."""

from __future__ import annotations

from pathlib import Path


def plot_runup(responses, path, *, air_gap: float = 500e-6, absolute: bool = False) -> Path:
    """Orbit radius in every PMB plane over speed, one line per unbalance case and plane.

    Parameters
    ----------
    responses : sequence of fmus.support.pmb_rotor.UnbalanceResponse
    path : path-like
        PNG file to write.
    air_gap : float, keyword-only
        Geometric PMB air gap drawn as the limit [m] (seed Table 1: 0.5 mm).
    absolute : bool, keyword-only
        Plot the absolute rotor motion instead of rotor minus stator.

    Returns
    -------
    Path of the written file.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for res in responses:
        data = res.absolute_rotor if absolute else res.relative
        for plane, amp in data.items():
            ax.plot(res.speeds_rpm, 1e6 * amp, label=f"{res.unbalance.name}, {plane}")
    if not absolute:
        ax.axhline(1e6 * air_gap, color="k", ls="--", lw=1, label="PMB air gap")
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel(("absolute rotor" if absolute else "relative rotor-stator") + " deflection [um]")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
