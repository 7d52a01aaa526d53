"""Linear providers of the signal-path effect FMUs (fmus/effects), for the analytic loop model.

Registered in :data:`orchestrator.linear_providers.PROVIDERS` under the FMUs' model names
(``gain_matrix``, ``first_order_lag``, ``transport_delay``), so that a system holding one (an augmented
system written by ``calibrate``, a rig model) gets its exact discrete model, from the same functions the
slaves step (:mod:`fmus.effects.signal`). :class:`EffectBuilder` is also what the splicing candidates put
into a :class:`~orchestrator.calibration.loop_model.LoopSpec` before any FMU file exists.
"""

from __future__ import annotations

from collections.abc import Mapping

from fmus.effects import signal
from orchestrator.linear_providers import PROVIDERS, Provider
from orchestrator.linear_system import DiscreteComponent

INPUTS = tuple(f"in_{j + 1}" for j in range(signal.N_CHANNELS))
OUTPUTS = tuple(f"out_{j + 1}" for j in range(signal.N_CHANNELS))

#: FMU model name -> (parameter defaults, matrices(params, h)).
EFFECTS = {
    "gain_matrix": ({"g_11": 1.0, "g_12": 0.0, "g_21": 0.0, "g_22": 1.0},
                    lambda p, h: signal.gain_matrix([[p["g_11"], p["g_12"]], [p["g_21"], p["g_22"]]])),
    "first_order_lag": ({"time_constant_1": 0.0, "time_constant_2": 0.0},
                        lambda p, h: signal.first_order_lag([p["time_constant_1"], p["time_constant_2"]], h)),
    "transport_delay": ({"delay_1": 0.0, "delay_2": 0.0},
                        lambda p, h: signal.transport_delay([p["delay_1"], p["delay_2"]], h)),
}


class EffectBuilder:
    """``build(parameters, h[, fmu]) -> DiscreteComponent`` of effect ``kind`` (picklable, hashable)."""

    def __init__(self, kind: str):
        if kind not in EFFECTS:
            raise KeyError(f"unknown effect FMU kind {kind!r}; known: {sorted(EFFECTS)}")
        self.kind = kind

    def __call__(self, params: Mapping, h: float, fmu=None) -> DiscreteComponent:
        defaults, matrices = EFFECTS[self.kind]
        p = {**defaults, **{k: float(v) for k, v in params.items() if k in defaults}}
        A, B, C, D = matrices(p, h)
        return DiscreteComponent(self.kind, A, B, C, D, INPUTS, OUTPUTS)

    def __eq__(self, other):
        return isinstance(other, EffectBuilder) and other.kind == self.kind

    def __hash__(self):
        return hash(("EffectBuilder", self.kind))


class _Resolve:
    def __init__(self, kind):
        self.kind = kind

    def __call__(self, params, fmu):
        return {**EFFECTS[self.kind][0], **dict(params)}


def _none(params, fmu):
    return {}


for _kind in EFFECTS:
    PROVIDERS[_kind] = Provider(EffectBuilder(_kind), _none, _none, _Resolve(_kind))
