"""The calibration loop: stop at the noise floor; add an effect only when the evidence says it is there.

1. Residual of the current model against the data; the noise floor (:mod:`.noise`: declared, from coherence
   and averages, or from the scatter between lines); if the residual is at the floor (:mod:`.verdict`),
   stop.
2. Every candidate of the library at every target it finds is fitted (:func:`.fit.fit_candidate`), in
   parallel through Dask when a scheduler is given or ``parallel=True``.
3. The fits are examined in order of BIC: one is accepted if it lowers the BIC by more than
   ``min_delta_bic`` and passes the tests of :mod:`.evidence` (significance against the floor, plausibility,
   held-out lines, and ``accept`` for time series); a failed one is recorded as rejected and the next is
   examined. Fits as good as the accepted one (BIC within :data:`EQUIVALENT_BIC`) are kept as alternatives.
4. After each acceptance, refit all accepted effects jointly from their fitted values; repeat until the
   floor is reached, no candidate passes or ``max_effects`` are found; end with the verdict.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from orchestrator.calibration import evidence
from orchestrator.calibration.candidates import Candidate, Target, library
from orchestrator.calibration.characterize import ResidualFeatures, characterize, frequency_shift
from orchestrator.calibration.fit import FitResult, bic, fit_candidate
from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.calibration.noise import NoiseFloor, from_scatter
from orchestrator.calibration.residual import FrfData, Residual, residual
from orchestrator.calibration.verdict import Verdict, assess

MAX_TRIES = 6  # candidates of a round examined (best BIC first) before the round gives up
EQUIVALENT_BIC = 2.0  # fits of other candidates this close to the accepted one are indistinguishable from it


@dataclass(frozen=True)
class AcceptedEffect:
    fit: FitResult                 # jointly refitted with the effects accepted after it (final values)
    features_before: ResidualFeatures
    ranking: tuple[tuple[str, str, float], ...]  # (candidate, target, BIC) of all fits in that round
    evidence: str
    at_acceptance: FitResult | None = None  # the fit as it was accepted, before any joint refit
    checks: tuple[str, ...] = ()   # the tests it passed (significance, held-out lines, ...)
    # Other effects the data cannot tell from this one (BIC within EQUIVALENT_BIC): the FRFs measured from
    # these inputs to these outputs are the same for both (e.g. a delay in the sensor path and in the command
    # path of one loop), so the place is undetermined; their fitted values are kept.
    alternatives: tuple[FitResult, ...] = ()


@dataclass(frozen=True)
class Rejection:
    """A candidate that ranked well but failed a test: why it was not added."""

    candidate: str
    target: str
    reason: str
    values: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class CalibrationResult:
    """What calibration found: the effects, the error before and after, the final model and the verdict."""

    error_before: float
    error_after: float
    effects: tuple[AcceptedEffect, ...]
    residual_before: Residual
    residual_after: Residual
    spec: LoopSpec
    rounds: tuple[tuple[tuple[str, str, float], ...], ...] = field(default=())
    noise_floor: NoiseFloor | None = None
    verdict: Verdict | None = None
    rejected: tuple[Rejection, ...] = ()
    stop_reason: str = ""


@contextmanager
def _local_client():
    """A LocalCluster client whose shutdown chatter stays off stderr.

    At close, Dask's nanny logs "Worker process still alive after ... seconds, killing" for every worker
    still busy in numpy: harmless (the fits are done), but it reads like a failure. Those loggers are set to
    ERROR while the cluster lives.
    """
    from dask.distributed import Client, LocalCluster

    names = ("distributed.nanny", "distributed.worker", "distributed.scheduler", "distributed.core")
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.ERROR)
    try:
        with LocalCluster(n_workers=min(2, os.cpu_count() or 1), threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cluster, Client(cluster) as client:
            yield client
    finally:
        for n, level in saved.items():
            logging.getLogger(n).setLevel(level)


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
    from orchestrator.bundle import bundles_for_files
    from orchestrator.sweep import map_points

    # The FMUs the linear models read travel to workers that do not share this file system.
    fmus = {c.build.fmu for _, spec, *_ in jobs for c in spec.components if hasattr(c.build, "fmu")}
    return map_points(_fit_job, jobs, scheduler=scheduler, progress=progress,
                      bundles=lambda: bundles_for_files(fmus))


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
              scheduler: str | None = None, progress: bool = False, noise: NoiseFloor | None = None,
              accept: Callable[[LoopSpec, LoopSpec], tuple[bool, str]] | None = None) -> CalibrationResult:
    """Find the effects that ``spec`` lacks to explain ``data``; see the module docstring.

    Parameters
    ----------
    noise : NoiseFloor, optional
        What the data can resolve (declared in the dataset); default: estimated from the scatter between
        neighbouring lines of the residual (:func:`.noise.from_scatter`), re-estimated after each effect.
    accept : callable, optional
        ``accept(candidate_spec, current_spec) -> (passed, text)``: one more test an effect must pass (the
        time-series path: the time-domain residual must fall).
    """
    candidates = library() if candidates is None else candidates
    if parallel and scheduler is None:
        # One LocalCluster for every round, instead of one per round (seconds of start-up each).
        with _local_client() as client:
            return calibrate(spec, data, candidates=candidates, max_effects=max_effects,
                             min_delta_bic=min_delta_bic, parallel=True, scheduler=client, progress=progress,
                             noise=noise, accept=accept)
    channels = list(data.channels)
    current = spec
    res0 = residual(data, current.frf(data.frequency_hz, channels))
    res = res0
    floor = noise if noise is not None else from_scatter(res0)
    n = 2 * data.H.size
    current_bic = bic(res.error ** 2 * data.H.size, n, 0)
    accepted: list[tuple[Candidate, Target, AcceptedEffect]] = []
    rejected: list[Rejection] = []
    rounds = []
    k_total = 0
    stop = f"--max-effects {max_effects} reached"
    while len(accepted) < max_effects:
        verdict = assess(res, floor, n_effects=len(accepted))
        if verdict.at_floor:
            stop = "the residual is at the noise floor"
            break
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
        chosen = None
        chi2_now = floor.chi2(res.log_ratio)
        stop = "no candidate passes the tests"
        for best in [f for f in fits if np.isfinite(f.bic)][:MAX_TRIES]:
            if best.bic + k_total * np.log(n) > current_bic - min_delta_bic:
                stop = stop if rejected else f"no candidate lowers the BIC by more than {min_delta_bic:g}"
                break
            cand = next(c for c in candidates if c.name == best.candidate)
            target = next(t for t in cand.targets(current) if t.label == best.target)
            checks = _examine(cand, current, target, data, best, feats, floor, chi2_now, len(fits), accept)
            if isinstance(checks, str):
                rejected.append(Rejection(best.candidate, best.target, checks, dict(best.physical or best.values)))
                continue
            chosen = (best, cand, target, checks)
            break
        if chosen is None:
            break
        best, cand, target, checks = chosen
        second = next((f for f in fits if (f.candidate, f.target) != (best.candidate, best.target)), None)
        try:
            shift = frequency_shift(current, data)
        except Exception:  # noqa: BLE001 - evidence only; a model that cannot be evaluated there has none
            shift = None
        alternatives = tuple(f for f in fits if f.candidate != best.candidate and np.isfinite(f.bic)
                             and abs(f.bic - best.bic) <= EQUIVALENT_BIC)
        text = _evidence(best, current_bic, feats, second, shift)
        if alternatives:
            text += (" Indistinguishable from " + ", ".join(
                f"{f.candidate} at {f.target} (delta BIC {f.bic - best.bic:+.1f}; "
                + ", ".join(f"{k} = {v:.4g}" for k, v in (f.physical or f.values).items()) + ")"
                for f in alternatives) + ": these data cannot tell them apart.")
        effect = AcceptedEffect(best, feats, ranking, text, at_acceptance=best, checks=tuple(checks),
                                alternatives=alternatives)
        accepted.append((cand, target, effect))
        k_total += best.k
        current = best.spec
        if len(accepted) > 1:
            # Effects fitted one after the other absorb part of each other; refit them together before
            # looking for another, so that the next round sees the residual of the best joint model.
            current, accepted = _refine_jointly(spec, data, accepted)
        res = residual(data, current.frf(data.frequency_hz, channels))
        current_bic = bic(res.error ** 2 * data.H.size, n, k_total)
        if noise is None:
            floor = from_scatter(res)
    verdict = assess(res, floor, n_effects=len(accepted))
    return CalibrationResult(res0.error, res.error, tuple(a[2] for a in accepted), res0, res, current,
                             tuple(rounds), noise_floor=floor, verdict=verdict, rejected=tuple(rejected),
                             stop_reason=stop)


def _examine(cand, current, target, data, fit, feats, floor, chi2_now, n_fits, accept) -> list[str] | str:
    """The tests of :mod:`.evidence` (cheapest first): the passed ones' texts, or why it failed."""
    chi2_fit = floor.chi2(evidence.log_ratio(data.H, fit.spec.frf(data.frequency_hz, list(data.channels))))
    sig = evidence.significance(chi2_now, chi2_fit, fit.k, floor, n_fits)
    if not sig.passed:
        return f"not significant against the noise floor: {sig.text}"
    why = evidence.at_bound(cand, current, target, feats, fit) or cand.implausible(current, target, fit.values, data)
    if why:
        return f"implausible: {why}"
    cv = evidence.cross_validate(cand, current, target, data, fit, feats, floor)
    if not cv.passed:
        return f"no improvement on held-out lines: {cv.text}"
    checks = [sig.text, cv.text]
    if accept is not None:
        ok, text = accept(fit.spec, current)
        if not ok:
            return text
        checks.append(text)
    return checks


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
            effects[i] = (cand, target, replace(eff, fit=fit, at_acceptance=eff.at_acceptance or eff.fit))
    final = spec
    for cand, target, eff in effects:
        final = cand.apply(final, target, eff.fit.values)
    return final, effects
