"""The calibration report: ``report.md`` an engineer who did not run it can follow, plus its JSON form."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.calibration.calibrate import CalibrationResult
from orchestrator.calibration.candidates import library
from orchestrator.calibration.residual import ERROR_METRIC, FrfData


def result_json(result: CalibrationResult, *, augmented_system: str | None) -> dict:
    """The JSON object of docs/data-formats.md (plus uncertainty, nominal values, ranking and verdict).

    ``parameters`` are the jointly refitted values (the final model), ``value_at_acceptance`` the values when
    the effect was accepted (before the effects found after it were refitted with it)."""
    effects = []
    for e in result.effects:
        f = e.fit
        effects.append({
            "type": f.candidate,
            "target": f.target,
            "parameters": dict(f.physical or f.values),
            "fitted": dict(f.values),
            "uncertainty": dict(f.sigma),
            "units": dict(f.units),
            "nominal": {k: v for k, v in f.nominal.items()},
            "bic": f.bic,
            "evidence": e.evidence,
            "value_at_acceptance": dict(acc.physical or acc.values) if (acc := e.at_acceptance) else None,
            "checks": list(e.checks),
            "alternatives": [{"type": a.candidate, "target": a.target, "parameters": dict(a.physical or a.values),
                              "delta_bic": a.bic - (e.at_acceptance or f).bic} for a in e.alternatives],
        })
    floor = result.noise_floor
    return {
        "error_before": result.error_before,
        "error_after": result.error_after,
        "error_metric": ERROR_METRIC,
        "effects": effects,
        "no_effect_found": not effects,
        "augmented_system": augmented_system,
        "ranking_first_round": [{"type": c, "target": t, "bic": b} for c, t, b in
                                (result.rounds[0] if result.rounds else ())][:10],
        "identified_components": _identified(result),
        "noise_floor": None if floor is None else {"source": floor.source, "description": floor.description,
                                                   "error": result.verdict.floor_error if result.verdict else None},
        "rejected": [{"type": r.candidate, "target": r.target, "reason": r.reason, "parameters": dict(r.values)}
                     for r in result.rejected],
        "stop_reason": result.stop_reason,
        "verdict_detail": None if result.verdict is None else result.verdict.json(),
        "verdict": None if result.verdict is None else result.verdict.text,  # last: the conclusion
    }


def _identified(result: CalibrationResult) -> dict:
    """Components whose linear model was identified by co-simulation (no provider): order, fit error, ..."""
    comps = getattr(result.spec, "components", ())
    return {c.name: dict(c.metadata["identified"]) for c in comps
            if "identified" in getattr(c, "metadata", {})}


def write_report(result: CalibrationResult, data: FrfData, out_dir: str | Path, *,
                 model_before: np.ndarray, model_after: np.ndarray, system: str, dataset: str,
                 augmented_system: str | None) -> Path:
    """Write ``report.md`` and its plots into ``out_dir``; return the report's path."""
    from orchestrator.calibration.plot import plot_overlay, plot_residual

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plot_overlay(data.frequency_hz, data.H, model_before, model_after, data.channels, out / "overlay.png")
    plot_residual(result.residual_before, result.residual_after, out / "residual.png")
    lines = [
        "# Calibration report", "",
        f"- system: `{system}`", f"- data: `{dataset}` ({len(data.channels)} channels, "
        f"{len(data.frequency_hz)} frequencies, {data.frequency_hz.min():.4g}-{data.frequency_hz.max():.4g} Hz)",
        f"- error metric: {ERROR_METRIC}",
        f"- **error before: {result.error_before:.4g}; error after: {result.error_after:.4g}** "
        f"({100 * result.error_after / result.error_before:.1f} % of before)",
        f"- noise floor: {_floor_line(result)}", "",
        "## Method", "",
        "The dataset's channels are computed on the model (the analytic linear model of the co-simulated loop,",
        "with the master's coupling delays). Every candidate effect of the library is fitted at every place it",
        "can apply by bounded, weakly regularized least squares on the complex log ratio of measured to model",
        "FRF, weighted by coherence. While the residual exceeds the noise floor, the fits are taken in order of",
        "their Bayesian information criterion; one is added if it lowers the criterion by more than 10 and",
        "passes three tests: significance against the noise floor (likelihood ratio, Bonferroni over the",
        "round's fits), physical plausibility (no parameter at a bound, the candidate's own limits) and",
        "improvement on held-out lines (3-fold interleaved cross-validation). All added effects are then",
        "refitted together and the search repeats. Candidates in the library:", "",
    ]
    lines += [f"- `{c.name}`: {c.changes}" for c in library()]
    for name, info in _identified(result).items():
        lines += ["", f"Component `{name}` (FMU model `{info['model_name']}`) has no linear provider: its model was "
                  f"identified by co-simulating it alone (order {info['order']}, fit error {info['fit_error']:.2g}, "
                  f"nonlinearity {info['linearity_error']:.2g}); no candidate changes its parameters."]
    lines += ["", "## Residual before", "", "![residual](residual.png)", ""]
    if result.effects:
        lines.append(result.effects[0].features_before.describe() + ".")
    lines += ["", "## Effects found", ""]
    if not result.effects:
        lines.append(f"No effect found ({result.stop_reason or 'no candidate passes'}).")
    for i, e in enumerate(result.effects, 1):
        f = e.fit
        acc = e.at_acceptance or f
        lines += [f"### {i}. {f.candidate} at {f.target}", "",
                  "| parameter | value at acceptance | jointly refitted (final) | 1-sigma | unit | nominal |",
                  "|---|---|---|---|---|---|"]
        for k, v in f.values.items():
            nom = f.nominal.get(k)
            lines.append(f"| {k} | {acc.values.get(k, float('nan')):.5g} | {v:.5g} | "
                         f"{f.sigma.get(k, float('nan')):.2g} | {f.units.get(k, '')} | "
                         f"{'' if nom is None else f'{nom:.5g}'} |")
        lines += ["", f"Evidence: {e.evidence}", ""]
        lines += [f"- passed: {c}" for c in e.checks]
        lines += ["", "Ranking in that round (best 5, BIC):", ""]
        lines += [f"- {c} at {t}: {b:.1f}" for c, t, b in e.ranking[:5]]
        lines.append("")
    if result.rejected:
        lines += ["## Candidates rejected", "", "Ranked well by the BIC but failed a test (not added):", ""]
        lines += [f"- {r.candidate} at {r.target} ({_values(r.values)}): {r.reason}" for r in result.rejected]
        lines.append("")
    lines += ["## Measured vs model", "", "![overlay](overlay.png)", ""]
    if augmented_system:
        lines += ["## Augmented system", "", f"`{augmented_system}` carries the identified parameters; "
                  "`rotorcosim run` loads it like any other system.", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def verdict_section(result: CalibrationResult) -> str:
    """The report's last section: the one-line verdict (appended last, after any other section)."""
    if result.verdict is None:
        return ""
    v = result.verdict
    return (f"\n## Verdict\n\n**{v.text}.**\n\nError {v.error:.4g} against the noise floor's {v.floor_error:.4g} "
            f"(chi-square per degree of freedom {v.chi2_per_dof:.3g}, p = {v.p_value:.2g}; "
            f"stopped because {result.stop_reason}).\n")


def _floor_line(result: CalibrationResult) -> str:
    if result.noise_floor is None or result.verdict is None:
        return "not estimated"
    return f"error {result.verdict.floor_error:.4g}, {result.noise_floor.description}"


def _values(values) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in values.items())
