"""The PMB rotor of ``examples/pmb_viscoelastic`` as a model calibration can edit.

The PMB system is defined by a ``system.toml`` (not an SSP: it is a frequency-domain model,
:mod:`fmus.support.pmb_rotor`), and measured by unbalance run-ups: the complex relative rotor-stator response
in each PMB plane against speed. :class:`PmbCalibrationModel` offers what the calibration loop asks of a
:class:`~orchestrator.calibration.loop_model.LoopSpec` — components with tagged parameters,
``with_parameter``, ``frf(frequencies, channels)`` — with channels ``(unbalance case, plane)`` and the speed
[Hz] in place of the frequency. Its parameters are those a ``system.toml`` parameter set declares:

- component ``pmb``, ``pmb_stiffness_scale`` [1] (tag ``magnet_stiffness``): factor on every PMB spring;
- components ``ring_<name>``, ``temperature`` [K] (tag ``support_temperature``): a ring's temperature.

The augmented model is the same file with one more parameter set, ``calibrated``.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from orchestrator.calibration.loop_model import ParameterChange
from orchestrator.calibration.residual import FrfData
from orchestrator.errors import DatasetError

RPM = 2 * np.pi / 60


@functools.lru_cache(maxsize=8)
def _base(system_file: str, parameter_set: str):
    """The system and its unbalance cases as the file defines them (read once: fits evaluate thousands of times)."""
    from fmus.support.pmb_rotor import load_system, load_unbalances

    return (load_system(system_file, parameter_set=parameter_set),
            {u.name: u for u in load_unbalances(system_file, parameter_set=parameter_set)})


@dataclass(frozen=True)
class _Component:
    name: str
    kind: str
    parameters: Mapping
    tags: Mapping[str, str]
    metadata: Mapping = field(default_factory=dict)


@dataclass(frozen=True)
class PmbCalibrationModel:
    """A ``system.toml`` parameter set plus the parameter values calibration changed."""

    system_file: str
    parameter_set: str
    values: Mapping[str, float]
    changes: tuple = ()

    @classmethod
    def load(cls, system_file, *, parameter_set: str) -> PmbCalibrationModel:
        base, _ = _base(str(system_file), parameter_set)
        values = {"pmb.pmb_stiffness_scale": 1.0}
        values.update({f"ring_{r.name}.temperature": float(r.temperature) for r in base.rings})
        return cls(str(system_file), parameter_set, MappingProxyType(values))

    @property
    def components(self) -> tuple[_Component, ...]:
        comps: dict[str, dict] = {}
        for key, v in self.values.items():
            comp, param = key.split(".", 1)
            comps.setdefault(comp, {})[param] = v
        out = []
        for name, params in comps.items():
            tag = "magnet_stiffness" if name == "pmb" else "support_temperature"
            out.append(_Component(name, "pmb_system", MappingProxyType(params), {tag: next(iter(params))}))
        return tuple(out)

    def component(self, name: str) -> _Component:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"PMB model has no component {name!r}")

    def tagged(self, tag: str):
        return [(c, "", p) for c in self.components for t, p in c.tags.items() if t == tag]

    def with_parameter(self, component: str, parameter: str, value: float) -> PmbCalibrationModel:
        key = f"{component}.{parameter}"
        values = dict(self.values)
        old = values[key]
        values[key] = float(value)
        return replace(self, values=MappingProxyType(values),
                       changes=self.changes + (ParameterChange(component, parameter, old, float(value)),))

    def system(self):
        """The :class:`~fmus.support.pmb_rotor.PmbSystem` with the current values."""
        base, _ = _base(self.system_file, self.parameter_set)
        scale = self.values["pmb.pmb_stiffness_scale"]
        planes = {n for n, _ in base.planes}
        springs = tuple(replace(s, stiffness=s.stiffness * scale) if s.name in planes else s for s in base.springs)
        rings = tuple(replace(r, temperature=self.values[f"ring_{r.name}.temperature"]) for r in base.rings)
        return replace(base, springs=springs, rings=rings)

    def frf(self, frequency_hz, channels) -> np.ndarray:
        """Complex relative response [m] (n_speeds, n_ch) for channels ``(unbalance case, plane)``."""
        from fmus.support.pmb_rotor import dynamic_stiffness, rotor_row, stator_row, unbalance_force

        system = self.system()
        cases = _base(self.system_file, self.parameter_set)[1]
        planes = dict(system.planes)
        w = np.asarray(frequency_hz, float) * 2 * np.pi
        out = np.empty((len(w), len(channels)), complex)
        for name in {c[0] for c in channels}:
            q = np.array([np.linalg.solve(dynamic_stiffness(system, 1j * wk, wk),
                                          unbalance_force(system, cases[name], wk)) for wk in w])
            for j, (case, plane) in enumerate(channels):
                if case == name:
                    out[:, j] = q @ (rotor_row(system, planes[plane]) - stator_row(system, planes[plane]))
        return out


def frf_data_from_unbalance(dataset, model: PmbCalibrationModel) -> FrfData:
    """Measured unbalance run-ups (complex relative response per plane) as :class:`FrfData` on speed [Hz]."""
    cases = set(_base(model.system_file, model.parameter_set)[1])
    planes = {n for n, _ in model.system().planes}
    first = dataset.channels[0]
    H, chans = [], []
    for c in dataset.channels:
        file = Path(dataset.path) / c.file
        if c.input not in cases:
            raise DatasetError(f"{file}: channel input {c.input!r} is not an unbalance case of the parameter set "
                               f"(cases: {sorted(cases)})")
        if c.output not in planes:
            raise DatasetError(f"{file}: channel output {c.output!r} is not a PMB plane (planes: {sorted(planes)})")
        if c.speed_hz.shape != first.speed_hz.shape or not np.allclose(c.speed_hz, first.speed_hz):
            raise DatasetError(f"{file}: column speed_hz: grid differs from that of {first.file}")
        H.append(c.amplitude_m * np.exp(1j * np.radians(c.phase_deg)))
        chans.append((c.input, c.output))
    Hs = np.stack(H, axis=1)
    return FrfData(np.asarray(first.speed_hz, float), Hs, np.ones(Hs.shape), tuple(chans))


def write_calibrated_parameter_set(model: PmbCalibrationModel, out_dir, *, note: str) -> Path:
    """Copy the system folder to ``out_dir`` with a ``calibrated`` parameter set appended to system.toml."""
    import shutil

    src = Path(model.system_file)
    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    shutil.copytree(src.parent, out_dir, ignore=shutil.ignore_patterns("reproduce*.toml", "__pycache__"))
    text = (out_dir / src.name).read_text()
    base = re.search(rf"\[parameter_sets\.{re.escape(model.parameter_set)}\]\n(.*?)(?=\n\[|\Z)", text, re.S)
    lines = [ln for ln in (base.group(1).splitlines() if base else [])
             if ln.strip() and not ln.lstrip().startswith(("pmb_stiffness_scale", "ring_temperatures"))]
    temps = ", ".join(f"{k.split('.')[0][5:]} = {v!r}" for k, v in model.values.items() if k.startswith("ring_"))
    block = [f"\n# {note}", "[parameter_sets.calibrated]", *lines,
             f"pmb_stiffness_scale = {model.values['pmb.pmb_stiffness_scale']!r}",
             f"ring_temperatures = {{ {temps} }}", ""]
    (out_dir / src.name).write_text(text.rstrip("\n") + "\n" + "\n".join(block))
    return out_dir / src.name
