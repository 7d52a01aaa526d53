"""``rotorcosim calibrate ROTOR.toml --data MODAL_DATASET --out DIR``: the modal-updating path of the
``calibrate`` command (dispatched there when the system argument is an FE rotor file)."""

from __future__ import annotations

import tomllib
from pathlib import Path


def is_rotor_file(path) -> bool:
    """True for a TOML file with ``kind = "fe"`` (a rotor definition, not a system)."""
    p = Path(path)
    if p.suffix != ".toml" or not p.is_file() or p.stat().st_size > 50_000_000:
        return False
    try:
        return tomllib.loads(p.read_bytes().decode("utf-8")).get("kind") == "fe"
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def run_modal(args) -> dict:
    from orchestrator.calibration.modal.model import RotorFile, predict
    from orchestrator.calibration.modal.plot import plot_frequencies, plot_mac
    from orchestrator.calibration.modal.report import (
        result_json,
        write_augmented_rotor,
        write_json,
        write_report,
    )
    from orchestrator.calibration.modal.update import load_inputs, update

    rf, data = load_inputs(args.system, args.data)
    result = update(rf, data, max_effects=max(int(args.max_effects), 0))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    augmented = write_augmented_rotor(result, out / f"{Path(args.system).stem}_updated.toml", source=str(args.system),
                                      dataset=str(args.data))
    # what a user reloads is what was fitted: the chi2 of the written file
    reloaded = predict(RotorFile.load(augmented), data).chi2
    plots = {"frequencies": plot_frequencies(result, data, out / "frequencies.png")}
    mac = plot_mac(result, data, out / "mac.png")
    if mac:
        plots["mac"] = mac
    report = write_report(result, data, out, rotor=str(args.system), dataset=str(args.data), augmented=augmented,
                          plots=plots)
    payload = result_json(result, data, rotor=str(args.system), dataset=str(args.data),
                          augmented_rotor=str(augmented), chi2_after_reloaded=reloaded, report=str(report),
                          plots={k: str(v) for k, v in plots.items()})
    write_json(payload, out)
    found = ", ".join(f"{e['type']} ({e['target']})" for e in payload["effects"]) or "no effect found"
    payload["summary"] = (f"chi2 {result.before.chi2:.4g} -> {result.after.chi2:.4g} ({result.pairing} pairing): "
                          f"{found}\nverdict: {result.verdict}\nreport: {report}\nupdated rotor: {augmented}")
    return payload
