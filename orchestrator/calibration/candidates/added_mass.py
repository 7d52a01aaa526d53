"""A mass added at a rotor station (an accelerometer, a balancing weight, a forgotten collar)."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target, register


@register
class AddedMass(Candidate):
    name = "added_mass"
    changes = "adds a point mass at a rotor station (parameter tagged added_mass@STATION)"

    def targets(self, spec):
        return [Target(f"{c.name} mass at {station}", {"component": c.name, "parameter": p})
                for c, station, p in spec.tagged("added_mass")]

    def parameters(self, spec, target, features):
        comp = spec.component(target.data["component"])
        m = float(comp.metadata.get("rotor_mass", 1.0))
        nominal = float(comp.parameters[target.data["parameter"]])
        return [ParameterSpec("mass", "kg", (nominal + 0.02 * m, nominal + 0.1 * m), 1e-4 * m, m,
                              nominal=nominal)]

    def apply(self, spec, target, values):
        return spec.with_parameter(target.data["component"], target.data["parameter"], values["mass"])
