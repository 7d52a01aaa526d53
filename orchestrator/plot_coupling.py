"""Plot of a coupling check: FRF magnitude and phase error of the co-simulation vs the reference (PNG)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure


def plot_coupling(report, path, *, title: str = "", dpi: int = 110) -> Figure:
    """Magnitude error [dB] and phase error [deg] against frequency, one line per channel, with the
    tolerance band of ``report.tolerances``.

    Parameters
    ----------
    report : orchestrator.coupling_check.CouplingReport
    path : path-like
        PNG written.
    """
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    f = report.frequency_hz
    for k, ch in enumerate(report.channels):
        label = f"{ch.input} -> {ch.output}"
        ax_m.semilogx(f, report.error_db[:, k], lw=1, label=label)
        ax_p.semilogx(f, report.error_deg[:, k], lw=1, label=label)
    tol = report.tolerances
    for ax, lim in ((ax_m, tol.db), (ax_p, tol.deg)):
        ax.axhspan(-lim, lim, color="0.85", zorder=0, label="tolerance")
        ax.grid(True, which="both", lw=0.3)
    ax_m.set_ylabel("magnitude error [dB]")
    ax_p.set_ylabel("phase error [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    verdict = "pass" if report.passed else "FAIL"
    ax_m.set_title(title or f"{report.algorithm}, h = {report.step_size:g} s: {verdict}")
    if len(report.channels) <= 12:
        ax_m.legend(fontsize=6, ncol=2)
    fig.savefig(Path(path), dpi=dpi)
    return fig
