"""A substructure (housing, pedestal) mode under a bearing: a mass-spring-damper the bearing acts on.

The component that owns the bearing declares dormant pedestal parameters ``<prefix>.mass``
[kg], ``<prefix>.frequency_hz`` [Hz] and ``<prefix>.damping_ratio`` [1] under the tag ``pedestal@<station>``;
a mass of zero means a rigid housing. Starting frequencies are the residual's poles and peaks.

Plausibility: a housing heavier than :data:`MAX_MASS_RATIO` times the rotor's modal mass at the bearing
(metadata ``rotor_mass``), a mode outside the measured band, or a mode where the mean coherence is below
:data:`MIN_COHERENCE` is not credible: a stand-in for something else, or a fit of noise.
"""

import numpy as np

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target, register

MAX_MASS_RATIO = 20.0
MIN_COHERENCE = 0.5


@register
class HousingMode(Candidate):
    name = "housing_mode"
    changes = "adds a pedestal (housing) mode under a bearing station (parameters tagged pedestal@STATION)"

    def targets(self, spec):
        return [Target(f"{c.name} pedestal at {station}", {"component": c.name, "prefix": prefix})
                for c, station, prefix in spec.tagged("pedestal")]

    def parameters(self, spec, target, features):
        comp = spec.component(target.data["component"])
        mass_ref = float(comp.metadata.get("rotor_mass", 10.0))
        f_lo = float(comp.metadata.get("pedestal_min_hz", 1.0))
        f_hi = float(comp.metadata.get("pedestal_max_hz", 5000.0))
        guesses = tuple(dict.fromkeys(round(f, 3) for f in (*features.resonances_hz, *features.peak_hz)
                                      if f_lo < f < f_hi))[:3] or (100.0,)
        return [
            ParameterSpec("frequency_hz", "Hz", guesses, f_lo, f_hi),
            ParameterSpec("mass", "kg", (mass_ref,), 1e-3 * mass_ref, 1e3 * mass_ref),
            ParameterSpec("damping_ratio", "1", (0.05,), 1e-3, 0.5),
        ]

    def implausible(self, spec, target, values, data):
        m_ref = float(spec.component(target.data["component"]).metadata.get("rotor_mass", 10.0))
        fn, mass, zeta = values["frequency_hz"], values["mass"], values["damping_ratio"]
        if mass > MAX_MASS_RATIO * m_ref:
            return (f"housing mass {mass:.4g} kg exceeds {MAX_MASS_RATIO:g} times the rotor's modal mass at the "
                    f"bearing ({m_ref:.3g} kg)")
        f = data.frequency_hz
        if not f.min() <= fn <= f.max():
            return f"mode at {fn:.4g} Hz outside the measured band {f.min():.4g}-{f.max():.4g} Hz"
        near = np.abs(f / fn - 1.0) <= max(0.03, 2.0 * zeta)
        if not near.any():
            near = np.abs(f - fn) == np.abs(f - fn).min()
        g2 = float(np.mean(data.coherence[near]))
        if g2 < MIN_COHERENCE:
            return f"mode at {fn:.4g} Hz where the coherence is poor (mean {g2:.2f} < {MIN_COHERENCE})"
        return None

    def apply(self, spec, target, values):
        comp, prefix = target.data["component"], target.data["prefix"]
        for key in ("frequency_hz", "mass", "damping_ratio"):
            spec = spec.with_parameter(comp, f"{prefix}.{key}", values[key])
        return spec
