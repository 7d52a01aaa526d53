"""Seed-reproduction runner of FE model updating from modal data: ``fe_updating``.

Runs the updater (:func:`orchestrator.calibration.modal.update.update`, the same as ``rotorcosim calibrate
ROTOR.toml --data DATASET``) on an example's FE rotor file and a modal dataset, and returns the model's paired
frequencies before and after, the effects found and the verdict, for ``reproduce.toml`` rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError
from orchestrator.runners import runner

SUPPORT_KEYS = ("bearings", "supports", "rotational_springs", "reduction")


def _describe(acc) -> str:
    f = acc.fit
    vals = ", ".join(f"{k} = {v:.3g} {f.units.get(k, '')}".rstrip() for k, v in f.values.items())
    return f"{f.candidate} at {f.target}" + (f" ({vals})" if vals else "")


@runner("fe_updating")
def run_fe_updating(example_dir: Path, *, rotor: str, data: str, free_free: bool = False,
                    max_effects: int = 3) -> dict:
    """Update ``rotor`` (FE rotor file) against the modal dataset ``data`` (both relative to the example).

    Parameters
    ----------
    rotor, data : str
        Rotor file and modal dataset, relative to ``example_dir``.
    free_free : bool
        Drop the rotor's bearings, supports, rotational springs and reduction first (a free-free test).
    max_effects : int
        At most this many effects are added.

    Returns
    -------
    dict
        ``before_hz`` / ``after_hz`` (model partner of each measured mode [Hz]), ``before_error_pct`` /
        ``after_error_pct``, ``chi2_before``, ``chi2_after``, ``noise_floor``, ``effects`` (one string, "none"
        when nothing was accepted), ``status``, ``verdict``; ``notes`` per key.
    """
    from orchestrator.calibration.modal.dataset import read_modal_dataset
    from orchestrator.calibration.modal.model import RotorFile, check_compatible
    from orchestrator.calibration.modal.update import update

    example_dir = Path(example_dir)
    rf = RotorFile.load(example_dir / rotor)
    if free_free:
        rf = rf.copy()
        for k in SUPPORT_KEYS:
            rf.data.pop(k, None)
        rf.definition()
    ds = read_modal_dataset(example_dir / data)
    check_compatible(rf, ds)
    if max_effects < 0:
        raise DefinitionError(example_dir / "reproduce.toml", "args.max_effects", "must be >= 0")
    res = update(rf, ds, max_effects=int(max_effects))
    meas = np.array([m.frequency_hz for m in ds.modes])
    before = np.array([p.frequency_hz for p in res.before.paired])
    after = np.array([p.frequency_hz for p in res.after.paired])
    effects = "; ".join(_describe(a) for a in res.accepted) or "none"
    notes = {"effects": res.verdict}
    for a in res.accepted:
        if a.alternatives:
            notes["effects"] += (f"; {a.fit.candidate} cannot be told apart from "
                                 + ", ".join(f"{c} at {t}" for c, t, _ in a.alternatives[:3]))
    return {
        "measured_hz": meas.tolist(),
        "before_hz": before.tolist(),
        "after_hz": after.tolist(),
        "before_error_pct": (100 * (before / meas - 1)).tolist(),
        "after_error_pct": (100 * (after / meas - 1)).tolist(),
        "chi2_before": float(res.before.chi2),
        "chi2_after": float(res.after.chi2),
        "noise_floor": float(res.floor_after),
        "effects": effects,
        "n_effects": len(res.accepted),
        "status": res.status,
        "verdict": res.verdict,
        "labels": [m.label for m in ds.modes],
        "notes": notes,
    }
