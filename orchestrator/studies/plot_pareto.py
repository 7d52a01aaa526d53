"""Pareto plot of a two-objective design study (matplotlib, Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_pareto(F, pareto, chosen, path, *, labels=("objective 1", "objective 2"), scale=1e6, unit="um",
                reference=None, title="", reference_label="seed Table 3 design", chosen_label="chosen (minimax)"):
    """Scatter of all designs, the front, the chosen point and an optional reference point (x, y) [SI]."""
    F = np.asarray(F) * scale
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ax.scatter(F[:, 0], F[:, 1], s=8, c="0.7", label="designs")
    front = F[pareto]
    order = np.argsort(front[:, 0])
    ax.plot(front[order, 0], front[order, 1], "C0o-", ms=4, label="Pareto front")
    ax.plot(*F[chosen], "C3*", ms=14, label=chosen_label)
    if reference is not None:
        ax.plot(reference[0] * scale, reference[1] * scale, "ks", ms=8, mfc="none", label=reference_label)
    ax.set_xlabel(f"{labels[0]} [{unit}]")
    ax.set_ylabel(f"{labels[1]} [{unit}]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
