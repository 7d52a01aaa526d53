"""Plot of a co-simulation time series (matplotlib, Agg backend): one axis per recorded variable."""

from __future__ import annotations

from pathlib import Path

from orchestrator.results import CoSimResult

__all__ = ["plot_result"]


def plot_result(result: CoSimResult, path: str | Path, *, max_axes: int = 8) -> Path:
    """Write a PNG with the first ``max_axes`` recorded variables over time; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = result.names[:max_axes]
    fig, axes = plt.subplots(
        max(len(names), 1), 1, sharex=True, figsize=(8, 1.8 * max(len(names), 1) + 0.6), squeeze=False
    )
    for ax, name in zip(axes[:, 0], names, strict=False):
        ax.plot(result.time, result[name], lw=1.0)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
