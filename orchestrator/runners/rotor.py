"""Seed-reproduction runners of the rotor model: ``rotor_modes`` and ``rotor_campbell``.

Both take ``rotor`` (a file relative to the example folder) and optional, declared model variants:
``free_free = true`` drops every bearing/support/coupling; ``bearing_stiffness = {NAME = k}`` replaces the
named bearings by isotropic springs ``k`` [N/m]; ``full_stiffness = true`` uses every shaft section's
outer diameter for stiffness (instead of its ``stiffness_diameter``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError
from fmus.rotor import as_model, campbell, load_rotor, modes
from fmus.rotor.definition import RotorDefinition
from fmus.rotor.elements import bearing
from orchestrator.runners import runner

RPM = 2 * np.pi / 60


def _model(example_dir, rotor, *, free_free=False, bearing_stiffness=None, full_stiffness=False):
    path = Path(example_dir) / rotor
    d = load_rotor(path)
    if not isinstance(d, RotorDefinition):
        if free_free or bearing_stiffness or full_stiffness:
            raise DefinitionError(path, None, "model variants apply to FE rotor files only")
        return as_model(d)
    if full_stiffness:
        d = replace(d, shaft=replace(d.shaft, stiffness_outer_d=d.shaft.outer_d))
    cons = () if free_free else d.connections
    if bearing_stiffness:
        names = {c.name for c in cons}
        for name in bearing_stiffness:
            if name not in names:
                raise DefinitionError(path, f"bearings.{name}", "no bearing of that name to replace")
        cons = tuple(
            bearing(c.node, kxx=bearing_stiffness[c.name], kyy=bearing_stiffness[c.name], name=c.name)
            if c.name in bearing_stiffness
            else c
            for c in cons
        )
    return as_model(replace(d, connections=cons))


@runner("rotor_modes")
def run_modes(example_dir: Path, *, rotor: str, speed_rpm: float = 0.0, **variants) -> dict:
    """Modes at ``speed_rpm``: all, and split into lateral (``bending_hz``), ``axial_hz``, ``torsion_hz``."""
    res = modes(_model(example_dir, rotor, **variants), speed_rpm * RPM)
    kind = np.array(res.kind)
    out = {
        "frequencies_hz": res.frequency_hz.tolist(),
        "damping_ratios": res.damping_ratio.tolist(),
        "whirl": list(res.whirl),
        "kind": list(res.kind),
        "eigenvalues_real": res.eigenvalues.real.tolist(),
        "eigenvalues_imag": res.eigenvalues.imag.tolist(),
        "n_rigid": res.n_rigid,
    }
    for k, name in (("lateral", "bending"), ("axial", "axial"), ("torsion", "torsion")):
        out[f"{name}_hz"] = res.frequency_hz[kind == k].tolist()
        out[f"{name}_damping_pct"] = (100 * res.damping_ratio[kind == k]).tolist()
    return out


@runner("rotor_campbell")
def run_campbell(
    example_dir: Path, *, rotor: str, speeds_rpm=(0.0, 10000.0, 101), n_modes: int = 12, **variants
) -> dict:
    """Critical speeds over ``speeds_rpm = [start, stop, count]``; forward, backward and both sorted."""
    a, b, n = speeds_rpm
    res = campbell(_model(example_dir, rotor, **variants), np.linspace(a, b, int(n)) * RPM, n_modes=n_modes)
    return {
        "critical_speeds_rpm": res.critical_speeds_rpm.tolist(),
        "backward_crossings_rpm": res.backward_crossings_rpm.tolist(),
        "all_crossings_rpm": np.sort(
            np.concatenate([res.critical_speeds_rpm, res.backward_crossings_rpm])
        ).tolist(),
    }
