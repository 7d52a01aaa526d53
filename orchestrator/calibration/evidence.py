"""The tests an effect must pass before it is added to the model (besides the BIC ranking).

1. **Significance against the noise floor**: a likelihood-ratio test on the noise-weighted residual. With
   the floor's variance (:class:`.noise.NoiseFloor`), an effect of ``k`` parameters that only fits noise
   lowers the chi-square by a chi-square of ``k`` degrees of freedom; the statistic ``(delta chi2 / k)`` is
   compared with ``F(k, dof)`` (chi-square over ``k`` when the floor is declared) at level
   ``ALPHA / n_fits`` (Bonferroni over every candidate-target fit of the round: the best of many fits is
   the one most likely to have fitted noise).
2. **Physical plausibility**: no fitted parameter at a bound of its search range (the fit wanted to go
   further: the effect is a stand-in for another one), plus the candidate's own check
   (:meth:`Candidate.implausible`: a housing heavier than a stated multiple of the rotor mass, a mode
   outside the measured band or where the coherence is poor).
3. **Improvement on held-out lines**: ``FOLDS``-fold cross-validation over interleaved frequency lines
   (every ``FOLDS``-th line held out in turn): the effect refitted without the held-out lines must lower
   their chi-square, in total by more than ``k``. Noise on different lines is independent, so an effect
   that fitted noise does not predict the held-out lines, while a real effect (smooth across lines) does.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from orchestrator.calibration.noise import NoiseFloor
from orchestrator.calibration.residual import FrfData, log_ratio
from orchestrator.calibration.verdict import ALPHA

FOLDS = 3
BOUND_TOLERANCE = 1e-3  # of the search span (in the fitted, log or linear, coordinate)


@dataclass(frozen=True)
class Check:
    passed: bool
    text: str


def significance(chi2_before: float, chi2_after: float, k: int, floor: NoiseFloor, n_fits: int,
                 *, alpha: float = ALPHA) -> Check:
    """Likelihood-ratio test of an effect of ``k`` parameters (see the module docstring)."""
    delta = chi2_before - chi2_after
    if delta <= 0:
        return Check(False, f"chi-square not lowered ({chi2_before:.1f} -> {chi2_after:.1f})")
    if np.isfinite(floor.dof):
        p = float(stats.f.sf(delta / k, k, floor.dof))
    else:
        p = float(stats.chi2.sf(delta, k))
    level = alpha / max(n_fits, 1)
    text = (f"chi-square against the noise floor {chi2_before:.1f} -> {chi2_after:.1f} (delta {delta:.1f} for "
            f"{k} parameters, p = {p:.2g}, needed < {level:.2g})")
    return Check(p < level, text)


def at_bound(candidate, spec, target, features, fit) -> str | None:
    """The first fitted parameter that sits at a bound of its range, described, or None."""
    for p in candidate.parameters(spec, target, features):
        v = fit.values[p.name]
        lo, hi, u = ((np.log(p.lower), np.log(p.upper), np.log(max(v, 1e-300))) if p.log
                     else (p.lower, p.upper, v))
        span = hi - lo
        if span > 0 and (u - lo < BOUND_TOLERANCE * span or hi - u < BOUND_TOLERANCE * span):
            return f"{p.name} = {v:.4g} {p.unit} at the bound of its range [{p.lower:.4g}, {p.upper:.4g}]"
    return None


def subset(data: FrfData, lines: np.ndarray) -> FrfData:
    """``data`` on the frequency lines ``lines`` (boolean mask or indices)."""
    return replace(data, frequency_hz=data.frequency_hz[lines], H=data.H[lines], coherence=data.coherence[lines])


def cross_validate(candidate, current, target, data: FrfData, fit, features, floor: NoiseFloor) -> Check:
    """Held-out improvement of the effect ``fit`` over the model ``current`` (see the module docstring)."""
    from orchestrator.calibration.fit import fit_candidate

    idx = np.arange(data.frequency_hz.size)
    channels = list(data.channels)
    gain = 0.0
    for j in range(FOLDS):
        test, train = idx % FOLDS == j, idx % FOLDS != j
        refit = fit_candidate(candidate, current, target, subset(data, train), features, start=fit.values,
                              only_start=True)
        f = data.frequency_hz[test]
        lines = np.zeros(data.H.shape, bool)
        lines[test] = True
        full = np.zeros(data.H.shape, complex)
        full[test] = log_ratio(data.H[test], current.frf(f, channels))
        before = floor.chi2(full, lines)
        full[test] = log_ratio(data.H[test], refit.spec.frf(f, channels))
        gain += before - floor.chi2(full, lines)
    return Check(gain > fit.k, f"held-out lines ({FOLDS}-fold, interleaved): chi-square lowered by {gain:.1f} "
                               f"(needed > {fit.k})")
