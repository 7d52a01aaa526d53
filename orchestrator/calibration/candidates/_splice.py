"""Shared machinery of candidates that splice a signal-path effect FMU (fmus/effects) into the loop.

Two paths are found by the tags of the components at their ends, never by names:

- ``sensor``: the connections into the inputs of the component tagged ``sensor_gain`` (the controller)
  from another component (the rotor's sensor outputs);
- ``actuator``: the connections from the component tagged ``sensor_gain`` into the component tagged
  ``actuator_current_gain`` (the controller's commands to the amplifier).

A path's channels are its connections, sorted by destination variable (at most two: the effect FMUs have two
channels). The effect is spliced once per path and effect kind, as component ``<path>_path_<kind>``
(:meth:`LoopSpec.with_splice`); a second effect of another kind on the same path is spliced after the
first, closer to the destination. Splicing needs Gauss-Seidel coupling: under Jacobi a spliced component
adds a communication step of delay to the path, so these candidates offer no target there.
"""

from __future__ import annotations

from types import MappingProxyType

from orchestrator.calibration.candidates import Target
from orchestrator.calibration.effect_providers import EFFECTS, INPUTS, OUTPUTS, EffectBuilder
from orchestrator.calibration.loop_model import ComponentModel, LoopSpec

PATHS = ("sensor", "actuator")
PATH_WORDS = {"sensor": "sensor path", "actuator": "actuator command path"}


def spliceable(spec) -> bool:
    """A Gauss-Seidel :class:`LoopSpec` (other calibration models, e.g. the PMB one, have no wiring)."""
    return isinstance(spec, LoopSpec) and spec.algorithm == "gauss_seidel"


def _ends(spec: LoopSpec, path: str) -> tuple[set, set]:
    """(source components, destination components) of ``path``."""
    ctl = {c.name for c, _, _ in spec.tagged("sensor_gain")}
    if path == "sensor":
        return {c.name for c in spec.components} - ctl, ctl
    return ctl, {c.name for c, _, _ in spec.tagged("actuator_current_gain")}


def path_connections(spec: LoopSpec, path: str) -> list:
    """The connections that carry ``path`` into its destination, sorted by destination variable."""
    src, dst = _ends(spec, path)
    prefix = f"{path}_path_"
    found = [c for c in spec.connections
             if c.dst[0] in dst and (c.src[0] in src or c.src[0].startswith(prefix)) and c.src[0] != c.dst[0]]
    return sorted(found, key=lambda c: c.dst)[:len(INPUTS)]


def channel_label(spec: LoopSpec, path: str, j: int) -> str:
    c = path_connections(spec, path)[j]
    return f"{PATH_WORDS[path]} into {c.dst[0]}.{c.dst[1]}"


def channel_targets(spec: LoopSpec, path: str, *, common: bool = False) -> list[Target]:
    """One target per channel of ``path`` (plus one for every channel with one value if ``common``)."""
    if not spliceable(spec):
        return []
    conns = path_connections(spec, path)
    targets = [Target(channel_label(spec, path, j), {"path": path, "channels": (j,)}) for j in range(len(conns))]
    if common and len(conns) > 1:
        targets.append(Target(f"{PATH_WORDS[path]}, every channel (common value)",
                              {"path": path, "channels": tuple(range(len(conns)))}))
    return targets


def component_name(path: str, kind: str) -> str:
    return f"{path}_path_{kind}"


def ensure_spliced(spec: LoopSpec, path: str, kind: str) -> tuple[LoopSpec, str]:
    """``spec`` with effect ``kind`` spliced into ``path`` (if not already), and the component's name."""
    name = component_name(path, kind)
    if any(c.name == name for c in spec.components):
        return spec, name
    conns = path_connections(spec, path)
    comp = ComponentModel(name, kind, MappingProxyType(dict(EFFECTS[kind][0])), EffectBuilder(kind),
                          metadata=MappingProxyType({"spliced_into": PATH_WORDS[path]}))
    return spec.with_splice(comp, conns, inputs=INPUTS[:len(conns)], outputs=OUTPUTS[:len(conns)]), name


def set_values(spec: LoopSpec, path: str, kind: str, values: dict) -> LoopSpec:
    """Splice ``kind`` into ``path`` if needed and set its parameters ``values`` ({name: value})."""
    spec, name = ensure_spliced(spec, path, kind)
    for param, v in values.items():
        spec = spec.with_parameter(name, param, float(v))
    return spec
