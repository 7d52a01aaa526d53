"""Pareto fronts of sampled designs (minimization of every objective)."""

from __future__ import annotations

import numpy as np


def pareto_mask(objectives: np.ndarray) -> np.ndarray:
    """True for the non-dominated rows of ``objectives`` (n, k), all objectives minimized.

    A row is dominated when another is no worse in every objective and better in one. O(n^2 k), which is
    nothing for the few thousand designs a study samples.
    """
    F = np.asarray(objectives, float)
    n = len(F)
    mask = np.ones(n, bool)
    for i in range(n):
        if not mask[i]:
            continue
        dominated = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        if dominated.any():
            mask[i] = False
    return mask
