"""Bode plots of FRF matrices and unbalance responses (PNG, matplotlib Agg; no pyplot global state).

One figure per FRF matrix: a column per input and, per output, a magnitude [dB] panel, a phase [deg]
panel and optionally a coherence panel, all against frequency [Hz] on a log axis. A model FRF is drawn
over the measurement when given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from orchestrator.frf import FrfEstimate, magnitude_db, phase_deg

__all__ = ["plot_frf", "plot_unbalance_response", "plot_sensitivity"]


def plot_frf(
    estimate: FrfEstimate,
    path=None,
    *,
    model: FrfEstimate | None = None,
    coherence: bool = True,
    title: str = "",
    dpi: int = 110,
) -> Figure:
    """Bode plot of every (output, input) pair, measurement vs model.

    Parameters
    ----------
    estimate : FrfEstimate
        The measured (or co-simulated) FRF.
    path : path-like, optional
        PNG written when given.
    model : FrfEstimate, keyword-only
        Reference drawn as a dashed line; pairs are matched by connector names.
    coherence : bool, keyword-only
        Add a coherence panel under each phase panel.
    title : str, keyword-only
    dpi : int, keyword-only

    Returns
    -------
    matplotlib.figure.Figure
    """
    n_out, n_in = len(estimate.outputs), len(estimate.inputs)
    per = 3 if coherence else 2
    fig = Figure(figsize=(4.2 * max(n_in, 1), 2.0 * per * max(n_out, 1)), layout="constrained")
    ratios = ([2, 1.6, 1] if coherence else [2, 1.6]) * max(n_out, 1)
    grid = fig.add_gridspec(per * max(n_out, 1), max(n_in, 1), height_ratios=ratios)
    f = estimate.frequency_hz
    for i, out in enumerate(estimate.outputs):
        for j, inp in enumerate(estimate.inputs):
            ax_m = fig.add_subplot(grid[per * i, j])
            ax_p = fig.add_subplot(grid[per * i + 1, j], sharex=ax_m)
            H = estimate.H[:, i, j]
            ax_m.semilogx(f, magnitude_db(H), ".-", ms=3, lw=1, label="measured")
            ax_p.semilogx(f, phase_deg(H), ".-", ms=3, lw=1)
            if model is not None and out in model.outputs and inp in model.inputs:
                Hm, _ = model.channel(out, inp)
                ax_m.semilogx(model.frequency_hz, magnitude_db(Hm), "--", lw=1.2, label="model")
                ax_p.semilogx(model.frequency_hz, phase_deg(Hm), "--", lw=1.2)
            ax_m.set_title(f"{out} / {inp}", fontsize=9)
            ax_m.set_ylabel(f"|H| [dB{', ' + estimate.units if estimate.units else ''}]", fontsize=8)
            ax_p.set_ylabel("phase [deg]", fontsize=8)
            for ax in (ax_m, ax_p):
                ax.grid(True, which="both", lw=0.3)
            if i == 0 and j == 0:
                ax_m.legend(fontsize=7)
            last = ax_p
            if coherence:
                ax_c = fig.add_subplot(grid[per * i + 2, j], sharex=ax_m)
                ax_c.semilogx(f, estimate.coherence[:, i, j], lw=1)
                ax_c.set_ylim(0, 1.05)
                ax_c.set_ylabel("coh.", fontsize=8)
                ax_c.grid(True, which="both", lw=0.3)
                last = ax_c
            last.set_xlabel("frequency [Hz]", fontsize=8)
    if title or not estimate.complete:
        fig.suptitle(title + ("" if estimate.complete else "  (INCOMPLETE)"), fontsize=10)
    if path is not None:
        fig.savefig(Path(path), dpi=dpi)
    return fig


def plot_unbalance_response(
    response, path=None, *, limit_m: float | None = None, title: str = "", dpi: int = 110, unit: str = "m"
) -> Figure:
    """Amplitude [``unit``] and phase [deg] of an :class:`UnbalanceResponse` vs speed [rpm], with a limit line."""
    fig = Figure(figsize=(6.5, 5), layout="constrained")
    ax_a, ax_p = fig.subplots(2, 1, sharex=True)
    rpm = 60.0 * np.asarray(response.speed_hz)
    for i, out in enumerate(response.outputs):
        ax_a.plot(rpm, response.amplitude_m[:, i], label=out)
        ax_p.plot(rpm, response.phase_deg[:, i])
    if limit_m is not None:
        ax_a.axhline(limit_m, color="k", ls="--", lw=1, label="limit")
    ax_a.set_ylabel(f"1X amplitude [{unit}]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("speed [rpm]")
    ax_a.legend(fontsize=8)
    for ax in (ax_a, ax_p):
        ax.grid(True, lw=0.3)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(Path(path), dpi=dpi)
    return fig


def plot_sensitivity(report, path=None, *, title: str = "", dpi: int = 110) -> Figure:
    """|S| [linear] of each channel vs frequency [Hz] with the ISO 14839-3 zone limits 3, 4 and 5."""
    from orchestrator.iso14839 import ZONE_LIMITS

    fig = Figure(figsize=(6.5, 4), layout="constrained")
    ax = fig.subplots()
    for i, ch in enumerate(report.channels):
        ax.semilogx(
            report.frequency_hz,
            np.abs(report.S[:, i]),
            label=f"{ch}: peak {report.peak[i]:.2f} (zone {report.zones[i]})",
        )
    for zone, limit in ZONE_LIMITS:
        ax.axhline(limit, color="0.4", ls=":", lw=1)
        ax.text(report.frequency_hz[0], limit, f" {zone}/{chr(ord(zone) + 1)}", va="bottom", fontsize=7)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|S| (sensitivity)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(Path(path), dpi=dpi)
    return fig
