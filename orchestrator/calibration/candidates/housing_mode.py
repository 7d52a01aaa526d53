"""A substructure (housing, pedestal) mode under a bearing: a mass-spring-damper the bearing acts on.

The component that owns the bearing declares dormant pedestal parameters ``<prefix>.mass``
[kg], ``<prefix>.frequency_hz`` [Hz] and ``<prefix>.damping_ratio`` [1] under the tag ``pedestal@<station>``;
a mass of zero means a rigid housing. Starting frequencies are the residual's poles and peaks.
"""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target, register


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

    def apply(self, spec, target, values):
        comp, prefix = target.data["component"], target.data["prefix"]
        for key in ("frequency_hz", "mass", "damping_ratio"):
            spec = spec.with_parameter(comp, f"{prefix}.{key}", values[key])
        return spec
