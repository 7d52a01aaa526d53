"""A viscoelastic support runs at another temperature than assumed (its moduli and loss factor shift)."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target, register

SPAN_K = 40.0  # search +/- this much around the assumed temperature


@register
class SupportTemperature(Candidate):
    name = "support_temperature"
    changes = "the temperature of a viscoelastic support (parameter tagged support_temperature)"

    def targets(self, spec):
        return [Target(f"{c.name}.{p}", {"component": c.name, "parameter": p})
                for c, _, p in spec.tagged("support_temperature")]

    def parameters(self, spec, target, features):
        t0 = float(spec.component(target.data["component"]).parameters[target.data["parameter"]])
        return [ParameterSpec("temperature", "K", (t0 + 8.0, t0 - 8.0, t0 + 20.0), t0 - SPAN_K, t0 + SPAN_K,
                              log=False, nominal=t0)]

    def apply(self, spec, target, values):
        return spec.with_parameter(target.data["component"], target.data["parameter"], values["temperature"])
