"""Fitting one candidate effect to the data, and the information criterion that ranks them.

Parameters are fitted with bounded least squares (scipy ``least_squares``, trust-region reflective) on the
coherence-weighted complex log residual ``sqrt(w) ln(H_meas / H_model(theta))`` (real and imaginary parts),
with a weak Tikhonov term pulling the normalized parameters towards their starting values so that a
parameter the data does not determine stays put instead of wandering to a bound. Candidates are compared by
the Bayesian information criterion ``BIC = N ln(RSS/N) + k ln N`` with ``N`` real residuals and ``k`` free
parameters; parameter uncertainty is the 1-sigma of the linearized covariance ``s^2 (J^T J)^-1``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target
from orchestrator.calibration.characterize import ResidualFeatures
from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.calibration.residual import FrfData, log_ratio

REGULARIZATION = 1e-3   # weight of the prior rows relative to one data point
MAX_STARTS = 4


@dataclass(frozen=True)
class FitResult:
    """A fitted candidate on one target."""

    candidate: str
    target: str
    values: Mapping[str, float]
    sigma: Mapping[str, float]
    units: Mapping[str, str]
    nominal: Mapping[str, float | None]
    rss: float
    n: int
    k: int
    bic: float
    error: float
    spec: LoopSpec | None
    message: str = ""
    physical: Mapping[str, float] | None = None  # values as the user reads them (signed model parameters)


def bic(rss: float, n: int, k: int) -> float:
    """Bayesian information criterion of a least-squares fit."""
    return n * np.log(max(rss, 1e-300) / n) + k * np.log(n)


def weighted_residual_vector(data: FrfData, model_H: np.ndarray) -> np.ndarray:
    """Real residual vector (2 n_f n_ch,) of the weighted complex log ratio."""
    r = np.sqrt(data.weights()) * log_ratio(data.H, model_H)
    return np.concatenate([r.real.ravel(), r.imag.ravel()])


def _to_u(p: ParameterSpec, value: float) -> float:
    return np.log(value) if p.log else value


def _from_u(p: ParameterSpec, u: float) -> float:
    return float(np.exp(u)) if p.log else float(u)


def fit_candidate(candidate: Candidate, spec: LoopSpec, target: Target, data: FrfData,
                  features: ResidualFeatures, *, start: Mapping[str, float] | None = None,
                  only_start: bool = False) -> FitResult:
    """Fit ``candidate`` at ``target``: best of a few starts (``start`` first, if given; alone if
    ``only_start``, as for a refit on part of the data)."""
    params = candidate.parameters(spec, target, features)
    lower = np.array([_to_u(p, p.lower) for p in params])
    upper = np.array([_to_u(p, p.upper) for p in params])
    span = np.where(upper > lower, upper - lower, 1.0)
    n_points = 2 * data.H.size

    def model_of(u):
        values = {p.name: _from_u(p, ui) for p, ui in zip(params, u, strict=True)}
        return values, candidate.apply(spec, target, values)

    best = None
    starts = list(itertools.islice(itertools.product(*[p.initial for p in params]), MAX_STARTS))
    if start:
        starts.insert(0, tuple(start[p.name] for p in params))
        if only_start:
            starts = starts[:1]
    for start in starts:
        u0 = np.clip(np.array([_to_u(p, v) for p, v in zip(params, start, strict=True)]), lower + 1e-9 * span,
                     upper - 1e-9 * span)

        def fun(u, u0=u0):
            _, s = model_of(u)
            try:
                r = weighted_residual_vector(data, s.frf(data.frequency_hz, list(data.channels)))
            except (np.linalg.LinAlgError, ValueError):
                return np.full(n_points + len(u), 1e3)
            if not np.all(np.isfinite(r)):
                return np.full(n_points + len(u), 1e3)
            prior = np.sqrt(REGULARIZATION) * (u - u0) / span
            return np.concatenate([r, prior])

        sol = least_squares(fun, u0, bounds=(lower, upper), x_scale=span, xtol=1e-10, ftol=1e-10,
                            max_nfev=60 * len(params))
        rss = float(np.sum(sol.fun[:n_points] ** 2))
        if best is None or rss < best[0]:
            best = (rss, sol)
    rss, sol = best
    values, new_spec = model_of(sol.x)
    k = len(params)
    sigma = _sigmas(params, sol, rss, n_points, values)
    return FitResult(candidate.name, target.label, values, sigma, {p.name: p.unit for p in params},
                     {p.name: p.nominal for p in params}, rss, n_points, k, bic(rss, n_points, k),
                     float(np.sqrt(rss / data.H.size)), new_spec,
                     physical=candidate.physical(spec, target, values))


def _sigmas(params, sol, rss, n, values) -> dict[str, float]:
    J = sol.jac[:n]
    k = len(params)
    dof = max(n - k, 1)
    try:
        cov = np.linalg.inv(J.T @ J) * rss / dof
    except np.linalg.LinAlgError:
        return {p.name: float("inf") for p in params}
    out = {}
    for i, p in enumerate(params):
        su = float(np.sqrt(max(cov[i, i], 0.0)))
        out[p.name] = values[p.name] * su if p.log else su
    return out
