"""Outputs of modal updating: the augmented rotor TOML, ``report.md``, ``updating.json`` (plots in
:mod:`.plot`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import tomli_w

from orchestrator.calibration.modal.dataset import ModalDataset
from orchestrator.calibration.modal.update import UpdateResult


def write_augmented_rotor(result: UpdateResult, path: Path, *, source: str, dataset: str) -> Path:
    """The updated rotor file: the original contents with every change applied, listed in a comment header
    and in ``[[metadata.model_updating]]`` (field, before, after, why, evidence)."""
    data = result.rf.copy().data
    meta = data.setdefault("metadata", {})
    records = []
    lines = [f"# Updated from {source} by `rotorcosim calibrate` against the modal dataset {dataset}.",
             f"# Verdict: {result.verdict}",
             "# Every change below is a named effect with its evidence (chi-square / F test against the data's",
             "# uncertainty); the original file is otherwise unchanged (its comments are not carried over).", "#"]
    for a in result.accepted:
        f = a.fit
        vals = ", ".join(f"{k} = {v:.5g} {f.units.get(k, '')}".rstrip() for k, v in f.values.items()) or "discrete"
        lines.append(f"# effect: {f.candidate} at {f.target} ({vals}); chi2 {a.chi2_before:.4g} -> {f.chi2:.4g}, "
                     f"p = {a.p_value:.2g} over {a.n_tested} fits")
        for c in f.changes:
            lines.append(f"#   {c.field}: {c.before} -> {c.after} [{c.unit}]  ({c.note})")
            records.append({"effect": f.candidate, "target": f.target, "field": c.field, "before": str(c.before),
                            "after": str(c.after), "unit": c.unit, "note": c.note,
                            "p_value": float(a.p_value)})
        if a.alternatives:
            lines.append("#   cannot be told apart from: " + "; ".join(f"{c} at {t}" for c, t, _ in a.alternatives[:4]))
    if not result.accepted:
        lines.append("# No change: no effect of the library is supported by the data.")
    meta["model_updating"] = records
    text = "\n".join(lines) + "\n\n" + tomli_w.dumps(data)
    path = Path(path)
    path.write_text(text)
    return path


def _rows(result: UpdateResult, data: ModalDataset):
    out = []
    for i, m in enumerate(data.modes):
        b, a = result.before.paired[i], result.after.paired[i]
        out.append({
            "label": m.label, "speed_rpm": m.speed_rpm, "kind": m.kind, "whirl_measured": m.whirl,
            "measured_hz": m.frequency_hz, "uncertainty_hz": m.uncertainty_hz,
            "model_before_hz": _f(b.frequency_hz), "model_after_hz": _f(a.frequency_hz),
            "error_before_pct": _f(100 * (b.frequency_hz / m.frequency_hz - 1)),
            "error_after_pct": _f(100 * (a.frequency_hz / m.frequency_hz - 1)),
            "whirl_model": a.whirl, "mac_before": b.mac, "mac_after": a.mac, "model_rank": a.model_rank,
            "damping_measured": m.damping_ratio, "damping_before": _f(b.damping_ratio),
            "damping_after": _f(a.damping_ratio),
        })
    return out


def _f(x):
    return None if x is None or not np.isfinite(x) else float(x)


def result_json(result: UpdateResult, data: ModalDataset, **extra) -> dict:
    return {
        "kind": "modal_updating",
        "pairing": result.pairing,
        "n_residuals": result.n_residuals,
        "chi2_before": result.before.chi2,
        "chi2_after": result.after.chi2,
        "noise_floor_before": result.floor_before,
        "noise_floor_after": result.floor_after,
        "modes": _rows(result, data),
        "frf_channels": [{"force": c.force, "response": c.response, "quantity": c.quantity, "file": c.file}
                         for c in data.frf],
        "extracted_modes": [{"frequency_hz": e.frequency_hz, "uncertainty_hz": e.uncertainty_hz,
                             "damping_ratio": e.damping_ratio, "band_hz": list(e.band_hz),
                             "reduced_chi2": e.reduced_chi2, "shape": e.shape} for e in data.extracted],
        "effects": [{"type": a.fit.candidate, "target": a.fit.target, "values": a.fit.values, "units": a.fit.units,
                     "nominal": a.fit.nominal, "chi2_before": a.chi2_before, "chi2_after": a.fit.chi2,
                     "p_value": a.p_value, "n_fits_tested": a.n_tested,
                     "changes": [vars(c) | {"before": str(c.before), "after": str(c.after)} for c in a.fit.changes],
                     "indistinguishable_from": [{"type": c, "target": t, "chi2": x} for c, t, x in a.alternatives]}
                    for a in result.accepted],
        "rejected": [{"type": c, "target": t, "reason": r} for c, t, r in result.rejected],
        "rounds": [[{"type": c, "target": t, "chi2": x} for c, t, x in r[:10]] for r in result.rounds],
        "notes": list(result.notes),
        "status": result.status,
        "residual_left": result.residual_left,
        **extra,
        "verdict": result.verdict,
    }


def write_report(result: UpdateResult, data: ModalDataset, out: Path, *, rotor: str, dataset: str,
                 augmented: Path, plots: dict) -> Path:
    rows = _rows(result, data)
    L = [f"# Modal updating of `{rotor}` against `{dataset}`", "",
         f"Dataset: {data.name} ({data.condition}, {len(data.modes)} modes). Pairing: by "
         + ("MAC of the measured mode shapes (x components at the stations)" if result.pairing == "MAC"
            else "order within each speed, kind and whirl (no mode shapes in the dataset)") + ".", "",
         *([f"Modes extracted from {len(data.frf)} impact-test FRF channels (force at "
            f"{', '.join(sorted({c.force for c in data.frf}))}; one mode plus residual terms fitted per peak, "
            "natural frequency and its 1-sigma from the fit; damping reported in the labels, not compared).", ""]
           if data.frf else []),
         f"chi2 (weighted residual, {result.n_residuals} terms): {result.before.chi2:.4g} before, "
         f"{result.after.chi2:.4g} after; 95 % noise floor {result.floor_before:.4g} / {result.floor_after:.4g}.", "",
         "| mode | speed [rpm] | measured [Hz] | model before [Hz] | error | model after [Hz] | error | whirl | MAC |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        def f(x, fmt="{:.2f}"):
            return "-" if x is None else fmt.format(x)
        L.append(f"| {r['label']} | {r['speed_rpm']:g} | {r['measured_hz']:.2f} ± {r['uncertainty_hz']:.2g} | "
                 f"{f(r['model_before_hz'])} | {f(r['error_before_pct'], '{:+.2f} %')} | {f(r['model_after_hz'])} | "
                 f"{f(r['error_after_pct'], '{:+.2f} %')} | {r['whirl_model']} | {f(r['mac_after'], '{:.3f}')} |")
    L += ["", "## Effects added", ""]
    if not result.accepted:
        L.append("None.")
    for a in result.accepted:
        fit = a.fit
        vals = ", ".join(f"{k} = {v:.5g} {fit.units.get(k, '')}".rstrip() for k, v in fit.values.items()) or "discrete"
        L.append(f"- **{fit.candidate}** at {fit.target}: {vals}; chi2 {a.chi2_before:.4g} -> {fit.chi2:.4g}, "
                 f"p = {a.p_value:.2g} (Bonferroni over {a.n_tested} fits)")
        for c in fit.changes:
            L.append(f"  - `{c.field}`: {c.before} -> {c.after} ({c.note})")
        if a.alternatives:
            L.append("  - cannot be told apart (within chi2 + 4): " + "; ".join(
                f"{c} at {t} (chi2 {x:.4g})" for c, t, x in a.alternatives[:6]))
    if result.rejected:
        L += ["", "## Examined and not added", ""]
        L += [f"- {c} at {t}: {r}" for c, t, r in result.rejected]
    L += ["", f"Augmented rotor: `{augmented}`.", ""]
    for name, p in plots.items():
        L.append(f"![{name}]({Path(p).name})")
    L += ["", "## Verdict", "", result.verdict, ""]
    path = Path(out) / "report.md"
    path.write_text("\n".join(L))
    return path


def write_json(payload: dict, out: Path) -> Path:
    path = Path(out) / "updating.json"
    path.write_text(json.dumps(payload, indent=2, default=float))
    return path
