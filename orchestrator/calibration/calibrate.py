"""The calibration loop: fit every candidate, keep the best while the information criterion improves.

1. Residual of the current model against the data; its features (:mod:`.characterize`).
2. Every candidate of the library at every target it finds is fitted (:func:`.fit.fit_candidate`), in
   parallel through Dask when a scheduler is given or ``parallel=True``.
3. The fit with the lowest BIC is accepted if it lowers the current BIC by more than ``min_delta_bic``
   (10 is "very strong evidence" on the Kass-Raftery scale); its edited spec becomes the current model.
4. After each acceptance, refit all accepted effects jointly from their fitted values; repeat until no
   candidate passes.

A dataset the model already explains within its noise stops at step 3 with no effect: fitting noise
lowers the RSS by about ``k`` noise variances, far less than the ``k ln N`` penalty.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from orchestrator.calibration.candidates import Candidate, Target, library
from orchestrator.calibration.characterize import ResidualFeatures, characterize, frequency_shift
from orchestrator.calibration.fit import FitResult, bic, fit_candidate
from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.calibration.residual import FrfData, Residual, residual


@dataclass(frozen=True)
class AcceptedEffect:
    fit: FitResult
    features_before: ResidualFeatures
    ranking: tuple[tuple[str, str, float], ...]  # (candidate, target, BIC) of all fits in that round
    evidence: str


@dataclass(frozen=True)
class CalibrationResult:
    """What calibration found: the effects, the error before and after, the final model."""

    error_before: float
    error_after: float
    effects: tuple[AcceptedEffect, ...]
    residual_before: Residual
    residual_after: Residual
    spec: LoopSpec
    rounds: tuple[tuple[tuple[str, str, float], ...], ...] = field(default=())


def _fit_job(job):
    cand, spec, target, data, feats = job
    try:
        return fit_candidate(cand, spec, target, data, feats)
    except Exception as exc:  # noqa: BLE001 - one failing candidate must not end the search
        return FitResult(cand.name, target.label, {}, {}, {}, {}, np.inf, 1, 0, np.inf, np.inf, None,
                         message=f"{type(exc).__name__}: {exc}")


def _map(jobs, *, parallel, scheduler, progress):
    if scheduler == "serial" or not (parallel or scheduler) or len(jobs) < 2:
        return [_fit_job(j) for j in jobs]
    from orchestrator.sweep import map_points

    return map_points(_fit_job, jobs, scheduler=scheduler, progress=progress)


def _evidence(fit: FitResult, bic_before: float, feats: ResidualFeatures, second: FitResult | None,
              shift: tuple[float, float] | None = None) -> str:
    vals = ", ".join(f"{k} = {v:.4g} +/- {fit.sigma.get(k, float('nan')):.2g} {fit.units.get(k, '')}"
                     for k, v in fit.values.items())
    runner = "" if second is None else (f"; next best {second.candidate} at {second.target} "
                                        f"(delta BIC {second.bic - fit.bic:+.1f})")
    shift_text = ""
    if shift is not None and shift[1] > 0.2 and abs(shift[0] - 1.0) > 0.005:
        shift_text = (f"; the data's frequencies at {shift[0]:.3f} times the model's would explain "
                      f"{100 * shift[1]:.0f} % of the log-magnitude error (a stiffness error common to the machine)")
    return (f"{fit.candidate} at {fit.target}: {vals}; BIC {bic_before:.1f} -> {fit.bic:.1f}{runner}. "
            f"Residual before: {feats.describe()}{shift_text}.")


def calibrate(spec: LoopSpec, data: FrfData, *, candidates: list[Candidate] | None = None,
              max_effects: int = 4, min_delta_bic: float = 10.0, parallel: bool = False,
              scheduler: str | None = None, progress: bool = False) -> CalibrationResult:
    """Find the effects that ``spec`` lacks to explain ``data``; see the module docstring."""
    candidates = library() if candidates is None else candidates
    if parallel and scheduler is None:
        # One LocalCluster for every round, instead of one per round (seconds of start-up each).
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=min(2, os.cpu_count() or 1), threads_per_worker=1,
                          processes=True) as cluster, Client(cluster) as client:
            return calibrate(spec, data, candidates=candidates, max_effects=max_effects,
                             min_delta_bic=min_delta_bic, parallel=True, scheduler=client, progress=progress)
    channels = list(data.channels)
    current = spec
    res0 = residual(data, current.frf(data.frequency_hz, channels))
    res = res0
    n = 2 * data.H.size
    current_bic = bic(res.error ** 2 * data.H.size, n, 0)
    accepted: list[tuple[Candidate, Target, AcceptedEffect]] = []
    rounds = []
    k_total = 0
    while len(accepted) < max_effects:
        feats = characterize(res)
        # An accepted effect is refitted jointly with the others, never added a second time.
        done = {(a[0].name, a[1].label) for a in accepted}
        jobs = [(c, current, t, data, feats) for c in candidates for t in c.targets(current)
                if (c.name, t.label) not in done]
        fits = sorted(_map(jobs, parallel=parallel, scheduler=scheduler, progress=progress),
                      key=lambda f: f.bic)
        # BIC of a fit counts only its own parameters; add those already accepted.
        ranking = tuple((f.candidate, f.target, f.bic + k_total * np.log(n)) for f in fits)
        rounds.append(ranking)
        if not fits or not np.isfinite(fits[0].bic):
            break
        best = fits[0]
        best_bic = best.bic + k_total * np.log(n)
        if best_bic > current_bic - min_delta_bic:
            break
        cand = next(c for c in candidates if c.name == best.candidate)
        target = next(t for t in cand.targets(current) if t.label == best.target)
        second = next((f for f in fits[1:] if (f.candidate, f.target) != (best.candidate, best.target)), None)
        try:
            shift = frequency_shift(current, data)
        except Exception:  # noqa: BLE001 - evidence only; a model that cannot be evaluated there has none
            shift = None
        effect = AcceptedEffect(best, feats, ranking, _evidence(best, current_bic, feats, second, shift))
        accepted.append((cand, target, effect))
        k_total += best.k
        current = best.spec
        if len(accepted) > 1:
            # Effects fitted one after the other absorb part of each other; refit them together before
            # looking for another, so that the next round sees the residual of the best joint model.
            current, accepted = _refine_jointly(spec, data, accepted)
        res = residual(data, current.frf(data.frequency_hz, channels))
        current_bic = bic(res.error ** 2 * data.H.size, n, k_total)
    return CalibrationResult(res0.error, res.error, tuple(a[2] for a in accepted), res0, res, current,
                             tuple(rounds))


def _refine_jointly(spec, data, accepted):
    """Refit every accepted effect in turn with the others in place (two sweeps of coordinate descent)."""
    from dataclasses import replace

    effects = list(accepted)
    for _ in range(2):
        for i, (cand, target, eff) in enumerate(effects):
            base = spec
            for j, (c2, t2, e2) in enumerate(effects):
                if j != i:
                    base = c2.apply(base, t2, e2.fit.values)
            feats = characterize(residual(data, base.frf(data.frequency_hz, list(data.channels))))
            fit = fit_candidate(cand, base, target, data, feats, start=eff.fit.values)
            effects[i] = (cand, target, replace(eff, fit=fit))
    final = spec
    for cand, target, eff in effects:
        final = cand.apply(final, target, eff.fit.values)
    return final, effects
