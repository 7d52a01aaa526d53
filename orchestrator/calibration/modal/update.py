"""The updating loop: fit every candidate at every target, add the most significant while the evidence holds.

Evidence rules (the data's uncertainties are 1-sigma and independent, so the weighted residual's ``chi^2``
is chi-square distributed when the model is right):

1. Noise floor: the model explains the data when ``chi^2 <= chi2_0.95(N - k)`` (``N`` residuals, ``k``
   parameters added so far). The loop stops there.
2. Significance: a fitted candidate lowers ``chi^2`` by ``Delta``; under "this effect is absent" ``Delta`` is
   ``chi2(k_c)`` distributed (``k_c`` its parameters; a discrete candidate counts as 1). It is significant
   when ``p = P(chi2(k_c) > Delta)`` times the number of candidate fits tried in that round (Bonferroni) is
   below ``alpha`` (default 1e-3). When the fitted model still leaves a residual above the noise floor, the
   data's variance alone does not describe it, and the F-test of ``Delta / k_c`` against the residual left per
   degree of freedom is used instead (an effect that removes a sliver of a large misfit is not evidence).
3. Plausibility: a fit that ends on a plausibility bound of its parameters is not credible: rejected (the
   next best is examined).
4. Ambiguity: other candidates whose fit is within ``Delta chi^2 = 4`` (two standard deviations) of the
   accepted one explain the data as well: reported as "cannot be told apart".

Ranking: by ``chi^2 + k ln N`` (the BIC with known variances), so of two fits that explain the data
equally the one with fewer parameters is examined first.

Search: every candidate at every target is first screened (one Gauss-Newton step from its starting values,
:func:`screen_candidate`); the best ``TOP_FULL`` continuous ones are then fitted in full (bounded least
squares, :func:`fit_candidate`); discrete candidates are evaluated as they are, and the best ``PAIR_TOP`` of
them also in pairs of different elements (two parameters in the test). Effects are added one per round on top
of the previous ones. Screening and fitting iterations solve the modes in a reduced basis around the
round's model (:class:`~orchestrator.calibration.modal.model.ReducedModes`: the model's undamped modes plus
attachment vectors at the DOFs a candidate changes, checked against the full solve when made); every fit
fitted in full and every accepted effect is solved in full, so the reported ``chi^2`` are exact.

Verdicts: "explained to the noise floor" (effects added and ``chi^2`` at the floor), "partly explained"
(effects added, residual left), "no effect found" (nothing significant; with "residual left" when
``chi^2`` is above the floor).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from itertools import combinations

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2 as chi2_dist
from scipy.stats import f as f_dist

from fmus.errors import DefinitionError, RotorcosimError
from orchestrator.calibration.modal.candidates import ModalCandidate, Target, library
from orchestrator.calibration.modal.dataset import ModalDataset
from orchestrator.calibration.modal.model import Prediction, ReducedModes, RotorFile, predict

ALPHA = 1e-3
AMBIGUOUS_DCHI2 = 4.0
FLOOR_LEVEL = 0.95
TOP_FULL = 4  # candidates fitted in full per round (the best by the screen)
PAIR_TOP = 4  # the best discrete changes of a round also tried in pairs
BOUND_MARGIN = 0.01  # a value within 1 % of the (log) span of a bound counts as "at the bound"


@dataclass(frozen=True)
class Fit:
    candidate: str
    target: str
    values: dict
    units: dict
    nominal: dict
    chi2: float
    k: int
    rf: RotorFile | None
    changes: tuple = ()
    at_bound: tuple[str, ...] = ()
    prediction: Prediction | None = None


@dataclass(frozen=True)
class Accepted:
    fit: Fit
    chi2_before: float
    p_value: float
    n_tested: int
    alternatives: tuple[tuple[str, str, float], ...]


@dataclass(frozen=True)
class UpdateResult:
    before: Prediction
    after: Prediction
    accepted: tuple[Accepted, ...]
    rejected: tuple[tuple[str, str, str], ...]
    rounds: tuple[tuple[tuple[str, str, float], ...], ...]
    rf: RotorFile
    n_residuals: int
    floor_before: float
    floor_after: float
    verdict: str
    status: str
    residual_left: bool
    pairing: str
    notes: tuple[str, ...] = field(default=())


def _u(p, v):
    return np.log(v) if p.log else v


def _v(p, u):
    return float(np.exp(u)) if p.log else float(u)


def fit_candidate(cand: ModalCandidate, target: Target, rf: RotorFile, data: ModalDataset,
                  solver: ReducedModes | None = None) -> Fit:
    """Best fit of ``cand`` at ``target`` (bounded least squares on the weighted residual; the iterations in
    ``solver``'s reduced basis when given, the returned fit solved in full)."""
    d = rf.definition()
    params = cand.parameters(rf, d, target)
    if not params:
        try:
            new, changes = cand.apply(rf, target, {})
            pred = predict(new, data, solver=solver)
        except (RotorcosimError, ValueError, np.linalg.LinAlgError):
            return Fit(cand.name, target.label, {}, {}, {}, np.inf, 1, None)
        return Fit(cand.name, target.label, {}, {}, {}, pred.chi2, 1, new, tuple(changes), (), pred)
    lo = np.array([_u(p, p.lower) for p in params])
    hi = np.array([_u(p, p.upper) for p in params])
    n_res = None

    def fun(u):
        nonlocal n_res
        vals = {p.name: _v(p, x) for p, x in zip(params, u, strict=True)}
        try:
            r = predict(cand.apply(rf, target, vals)[0], data, solver=solver).residual
        except (RotorcosimError, ValueError, np.linalg.LinAlgError):
            return np.full(n_res or len(data.modes), 1e3)
        n_res = r.size
        return r

    best = None
    starts = [tuple(p.initial[min(j, len(p.initial) - 1)] for p in params)
              for j in range(max(len(p.initial) for p in params))]
    for start in starts[:2]:
        u0 = np.clip([_u(p, v) for p, v in zip(params, start, strict=True)], lo + 1e-9 * (hi - lo),
                     hi - 1e-9 * (hi - lo))
        try:
            sol = least_squares(fun, u0, bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-6, xtol=1e-8,
                                ftol=1e-10, max_nfev=25 * len(params))
        except ValueError:
            continue
        c = float(sol.fun @ sol.fun)
        if best is None or c < best[0]:
            best = (c, sol.x)
        at_bound = np.any(np.minimum(sol.x - lo, hi - sol.x) < BOUND_MARGIN * (hi - lo))
        if not at_bound and c <= n_res:  # at the noise level from this start: no need for another
            break
    if best is None:
        return Fit(cand.name, target.label, {}, {}, {}, np.inf, len(params), None)
    vals = {p.name: _v(p, x) for p, x in zip(params, best[1], strict=True)}
    new, changes = cand.apply(rf, target, vals)
    pred = predict(new, data)
    span = hi - lo
    at = tuple(p.name for p, x, a, b, s in zip(params, best[1], lo, hi, span, strict=True)
               if min(x - a, b - x) < BOUND_MARGIN * s)
    return Fit(cand.name, target.label, vals, {p.name: p.unit for p in params},
               {p.name: p.nominal for p in params}, pred.chi2, len(params), new, tuple(changes), at, pred)


def screen_candidate(cand: ModalCandidate, target: Target, rf: RotorFile, data: ModalDataset,
                     solver: ReducedModes | None = None) -> Fit:
    """Cheap first look: one Gauss-Newton step from the starting values (finite-difference Jacobian in the
    fitted coordinates), clipped to the bounds, and the ``chi^2`` there (``k + 2`` model evaluations, in
    ``solver``'s reduced basis when given)."""
    d = rf.definition()
    params = cand.parameters(rf, d, target)
    if not params:
        return fit_candidate(cand, target, rf, data, solver)
    lo = np.array([_u(p, p.lower) for p in params])
    hi = np.array([_u(p, p.upper) for p in params])
    span = hi - lo

    def res(u):
        vals = {p.name: _v(p, x) for p, x in zip(params, u, strict=True)}
        new, changes = cand.apply(rf, target, vals)
        pred = predict(new, data, solver=solver)
        return vals, new, changes, pred

    try:
        u0 = np.clip([_u(p, p.initial[0]) for p in params], lo + 1e-9 * span, hi - 1e-9 * span)
        _, _, _, p0 = res(u0)
        J = np.empty((p0.residual.size, len(params)))
        for j in range(len(params)):
            h = 1e-3 * span[j]
            u = u0.copy()
            u[j] += h
            J[:, j] = (res(u)[3].residual - p0.residual) / h
        step = np.linalg.lstsq(J, -p0.residual, rcond=None)[0]
        u1 = np.clip(u0 + step, lo, hi)
        vals, new, changes, p1 = res(u1)
    except (RotorcosimError, ValueError, np.linalg.LinAlgError):
        return Fit(cand.name, target.label, {}, {}, {}, np.inf, len(params), None)
    at = tuple(p.name for p, x, a, b, sp in zip(params, u1, lo, hi, span, strict=True)
               if min(x - a, b - x) < BOUND_MARGIN * sp)
    return Fit(cand.name, target.label, vals, {p.name: p.unit for p in params},
               {p.name: p.nominal for p in params}, p1.chi2, len(params), new, tuple(changes), at, p1)


def _pairs(fits, lib, targets, data, solver):
    """Pairs of the best ``PAIR_TOP`` discrete changes of different elements, applied together (e.g. both
    bearings one node inward: each alone may be beaten by a continuous stand-in, the pair not); a pair counts
    as two parameters in the evidence test."""
    cands = {c.name: c for c in lib}
    best = [f for f in fits if not f.values and f.rf is not None and cands[f.candidate].discrete][:PAIR_TOP]
    out = []
    for a, b in combinations(best, 2):
        ta, tb = targets[(a.candidate, a.target)], targets[(b.candidate, b.target)]
        if _element(ta) == _element(tb):
            continue
        try:
            rf, changes = cands[b.candidate].apply(a.rf, tb, {})
            pred = predict(rf, data, solver=solver)
        except (RotorcosimError, ValueError, np.linalg.LinAlgError):
            continue
        out.append(Fit(f"{a.candidate} + {b.candidate}", f"{a.target}; {b.target}", {}, {}, {}, pred.chi2, 2, rf,
                       tuple(a.changes) + tuple(changes), (), pred))
    return out


def _element(target):
    d = target.data
    return (d.get("table"), d.get("index")) if "table" in d else id(target)


def _significance(chi2_before, fit, n, k_total):
    """p-value of the improvement: chi-square test when the fitted model is at the noise floor, else the
    F-test of the improvement against the residual left (the variance is then not the data's alone)."""
    delta = max(chi2_before - fit.chi2, 0.0)
    dof = n - k_total - fit.k
    if fit.chi2 <= chi2_dist.ppf(FLOOR_LEVEL, max(dof, 1)):
        return float(chi2_dist.sf(delta, fit.k)), "chi-square"
    if dof <= 0:
        return 1.0, "F (no degrees of freedom left)"
    F = (delta / fit.k) / (fit.chi2 / dof)
    return float(f_dist.sf(F, fit.k, dof)), "F"


def update(rf: RotorFile, data: ModalDataset, *, max_effects: int = 3, alpha: float = ALPHA,
           candidates: list[ModalCandidate] | None = None) -> UpdateResult:
    """Trace the residual between ``rf``'s modes and ``data`` to effects of the library (module docstring)."""
    from fmus.rotor._threads import single_thread_blas

    with single_thread_blas():  # thousands of small eigenproblems
        return _update(rf, data, max_effects, alpha, candidates)


def _update(rf, data, max_effects, alpha, candidates):
    lib = candidates if candidates is not None else library()
    before = predict(rf, data)
    n = before.residual.size
    current, pred = rf, before
    accepted, rejected, rounds, notes = [], [], [], []
    k_total = 0
    while len(accepted) < max_effects:
        if pred.chi2 <= chi2_dist.ppf(FLOOR_LEVEL, max(n - k_total, 1)):
            break
        d = current.definition()
        # screening and fitting iterations in a reduced basis around this round's model (checked there)
        solver = ReducedModes(current, data, pred)
        fits = [screen_candidate(c, t, current, data, solver) for c in lib for t in c.targets(current, d)]
        fits = [f for f in fits if np.isfinite(f.chi2)]
        fits.sort(key=lambda f: f.chi2)
        # the best continuous ones by the screen are fitted in full
        cands = {c.name: c for c in lib}
        targets = {(c.name, t.label): t for c in lib for t in c.targets(current, d)}
        full = []
        for f in fits:
            if len(full) >= TOP_FULL:
                break
            if f.values:
                full.append(fit_candidate(cands[f.candidate], targets[(f.candidate, f.target)], current, data,
                                          solver))
        keys = {(f.candidate, f.target) for f in full}
        fits += _pairs(fits, lib, targets, data, solver)
        # ranked by chi2 + k ln N (BIC with known variance): of two equal fits, the one with fewer parameters
        fits = sorted([f for f in full if np.isfinite(f.chi2)] + [f for f in fits if (f.candidate, f.target)
                                                                 not in keys], key=lambda f: f.chi2 + f.k * np.log(n))
        rounds.append(tuple((f.candidate, f.target, f.chi2) for f in fits))
        n_tested = max(len(fits), 1)
        chosen = None
        for f in fits:
            p, test = _significance(pred.chi2, f, n, k_total)
            if p * n_tested >= alpha:
                rejected.append((f.candidate, f.target, f"not significant ({test} test): chi2 {pred.chi2:.4g} -> "
                                 f"{f.chi2:.4g}, p = {p:.2g} x {n_tested} fits >= {alpha:g}"))
                break
            if f.at_bound:
                rejected.append((f.candidate, f.target, "implausible: " + ", ".join(
                    f"{name} = {f.values[name]:.4g} at its plausibility bound" for name in f.at_bound)))
                continue
            if (f.candidate, f.target) not in keys:  # screened or discrete: its chi2 solved in full
                full_pred = predict(f.rf, data)
                f = replace(f, chi2=full_pred.chi2, prediction=full_pred)
                p, test = _significance(pred.chi2, f, n, k_total)
                if p * n_tested >= alpha:
                    continue
            chosen = (f, p)
            break
        if chosen is None:
            break
        f, p = chosen
        alts = tuple((g.candidate, g.target, g.chi2) for g in fits
                     if g is not f and g.chi2 <= f.chi2 + AMBIGUOUS_DCHI2 and not g.at_bound)
        accepted.append(Accepted(f, pred.chi2, p, n_tested, alts))
        current, pred = f.rf, f.prediction
        k_total += f.k
    floor_before = float(chi2_dist.ppf(FLOOR_LEVEL, n))
    floor_after = float(chi2_dist.ppf(FLOOR_LEVEL, max(n - k_total, 1)))
    left = pred.chi2 > floor_after
    names = ", ".join(f"{a.fit.candidate} at {a.fit.target}" for a in accepted)
    if accepted and not left:
        status = "explained"
        verdict = f"explained to the noise floor by {names} (chi2 {pred.chi2:.3g} <= {floor_after:.3g})"
    elif accepted:
        status = "partly explained"
        verdict = (f"partly explained: {names} lowers chi2 {before.chi2:.3g} -> {pred.chi2:.3g}; residual left "
                   f"(noise floor {floor_after:.3g})")
    elif left:
        status = "no effect found"
        verdict = (f"no effect found: no candidate of the library is significant; residual left unexplained "
                   f"(chi2 {pred.chi2:.3g} > 95 % noise floor {floor_after:.3g}, p = "
                   f"{chi2_dist.sf(pred.chi2, max(n - k_total, 1)):.2g})")
    else:
        status = "no effect found"
        verdict = (f"no effect found: the model agrees with the data within its uncertainty (chi2 {pred.chi2:.3g} "
                   f"<= {floor_after:.3g})")
    for a in accepted:
        if a.alternatives:
            notes.append(f"{a.fit.candidate} at {a.fit.target} cannot be told apart from: " + "; ".join(
                f"{c} at {t} (chi2 {x:.3g})" for c, t, x in a.alternatives[:5]))
    return UpdateResult(before, pred, tuple(accepted), tuple(rejected), tuple(rounds), current, n, floor_before,
                        floor_after, verdict, status, bool(left), before.method, tuple(notes))


def load_inputs(rotor_path, dataset_path):
    """Rotor file and dataset, checked against each other (one-line errors)."""
    from orchestrator.calibration.modal.dataset import read_modal_dataset
    from orchestrator.calibration.modal.model import check_compatible

    data = read_modal_dataset(dataset_path)
    rf = RotorFile.load(rotor_path)
    check_compatible(rf, data)
    return rf, data


__all__ = ["DefinitionError", "UpdateResult", "fit_candidate", "load_inputs", "update"]
