"""An extra time delay in the loop (computation, converters, filters nobody modelled)."""

from orchestrator.calibration.candidates import Candidate, ParameterSpec, Target, register


@register
class TimeDelay(Candidate):
    name = "time_delay"
    changes = "an extra delay in a component's output path (parameter tagged extra_delay)"

    def targets(self, spec):
        return [Target(f"{c.name}.{p}", {"component": c.name, "parameter": p})
                for c, _, p in spec.tagged("extra_delay")]

    def parameters(self, spec, target, features):
        h = spec.step_size
        guess = max(float(max(features.delay_s.max(), 0.0)), 0.1 * h)
        nominal = float(spec.component(target.data["component"]).parameters[target.data["parameter"]])
        return [ParameterSpec("delay", "s", (nominal + guess, nominal + 0.5 * h, nominal + 2 * h),
                              0.0, nominal + 20 * h, log=False, nominal=nominal)]

    def apply(self, spec, target, values):
        return spec.with_parameter(target.data["component"], target.data["parameter"], values["delay"])
