"""The calibration report: ``report.md`` an engineer who did not run it can follow, plus its JSON form."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.calibration.calibrate import CalibrationResult
from orchestrator.calibration.candidates import library
from orchestrator.calibration.residual import ERROR_METRIC, FrfData


def result_json(result: CalibrationResult, *, augmented_system: str | None) -> dict:
    """The JSON object of DATA_FORMATS.md (plus uncertainty, nominal values and the ranking)."""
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
        })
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
        f"({100 * result.error_after / result.error_before:.1f} % of before)", "",
        "## Method", "",
        "The dataset's channels are computed on the model (the analytic linear model of the co-simulated loop,",
        "with the master's coupling delays). Every candidate effect of the library is fitted at every place it",
        "can apply by bounded, weakly regularized least squares on the complex log ratio of measured to model",
        "FRF, weighted by coherence; the fit with the lowest Bayesian information criterion is added to the",
        "model if it lowers the criterion by more than 10, all added effects are refitted together, and the",
        "search repeats. Candidates in the library:", "",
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
        lines.append("No effect found: no candidate lowers the information criterion by more than 10, i.e. the"
                     " model already explains the data within its noise.")
    for i, e in enumerate(result.effects, 1):
        f = e.fit
        lines += [f"### {i}. {f.candidate} at {f.target}", "", "| parameter | value | 1-sigma | unit | nominal |",
                  "|---|---|---|---|---|"]
        for k, v in f.values.items():
            nom = f.nominal.get(k)
            lines.append(f"| {k} | {v:.5g} | {f.sigma.get(k, float('nan')):.2g} | {f.units.get(k, '')} | "
                         f"{'' if nom is None else f'{nom:.5g}'} |")
        lines += ["", f"Evidence: {e.evidence}", "", "Ranking in that round (best 5, BIC):", ""]
        lines += [f"- {c} at {t}: {b:.1f}" for c, t, b in e.ranking[:5]]
        lines.append("")
    lines += ["## Measured vs model", "", "![overlay](overlay.png)", ""]
    if augmented_system:
        lines += ["## Augmented system", "", f"`{augmented_system}` carries the identified parameters; "
                  "`rotorcosim run` loads it like any other system.", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
