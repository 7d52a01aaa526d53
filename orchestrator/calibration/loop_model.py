"""The linear loop that calibration edits: components with parameters, connections, system connectors.

A :class:`LoopSpec` is immutable; every edit returns a new spec and appends a :class:`ParameterChange` to
``changes``, so the edits can be written back to the SSP system as ``.ssv`` values after the fit.

Effects that are physically new parts of a component (a housing mode under a bearing, an accelerometer's
mass, a computation delay) are *dormant parameters* of that component (a pedestal of zero mass is rigid, an
added mass of zero is absent). Effects of no component (a sensor's lag or delay, crosstalk) are small
effect components *spliced* into connections (:meth:`LoopSpec.with_splice`, recorded as :class:`Splice`),
only under Gauss-Seidel coupling, where a pass-through stepped just before its destination changes nothing
(under Jacobi it would add a communication step of delay to the path).

Each component carries a *builder* ``build(parameters, step_size) -> DiscreteComponent`` (read-after-step
form, see :mod:`orchestrator.linear_system`) and a mapping of *tags* to parameter names: a tag says what a
parameter means physically (``"actuator_negative_stiffness"``, ``"sensor_gain"``, ...). Candidates find
their targets by tag, so they apply to any component whose provider declares the tag.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from orchestrator.linear_system import (
    DiscreteComponent,
    LinearConnection,
    interconnect_gauss_seidel,
    interconnect_jacobi,
)

Builder = Callable[[Mapping, float], DiscreteComponent]
_LINEAR_CACHE: dict = {}


@dataclass(frozen=True)
class ComponentModel:
    """A component of the loop: its parameters and how to build its linear model from them."""

    name: str
    kind: str
    parameters: Mapping
    build: Builder
    tags: Mapping[str, str] = field(default_factory=dict)
    metadata: Mapping = field(default_factory=dict)

    def linear(self, step_size: float) -> DiscreteComponent:
        """The component's discrete model at ``step_size`` (cached: a fit changes one component at a time)."""
        key = (self.build, tuple(sorted((k, repr(v)) for k, v in self.parameters.items())), step_size)
        comp = _LINEAR_CACHE.get(key)
        if comp is None:
            if len(_LINEAR_CACHE) > 512:
                _LINEAR_CACHE.clear()
            comp = _LINEAR_CACHE[key] = self.build(self.parameters, step_size)
        return replace(comp, name=self.name)


@dataclass(frozen=True)
class ParameterChange:
    component: str
    parameter: str
    old: float
    new: float


@dataclass(frozen=True)
class Splice:
    """A component spliced into connections: ``connections[j]`` now runs ``src -> in_(j+1)``,
    ``out_(j+1) -> dst`` through ``component`` (an FMU of model ``kind``), placed just before ``before`` in the
    Gauss-Seidel order. Recorded in :attr:`LoopSpec.changes` so the augmented SSP can be written."""

    component: str
    kind: str
    connections: tuple[LinearConnection, ...]
    before: str


@dataclass(frozen=True)
class LoopSpec:
    """Linear loop: components + connections + system inputs/outputs at a communication step."""

    components: tuple[ComponentModel, ...]
    connections: tuple[LinearConnection, ...]
    system_inputs: Mapping[str, tuple[tuple[tuple[str, str], float], ...]]
    system_outputs: Mapping[str, tuple[tuple[str, str], float]]
    step_size: float
    algorithm: str = "jacobi"
    order: tuple[str, ...] = ()  # Gauss-Seidel execution order
    changes: tuple = ()

    def component(self, name: str) -> ComponentModel:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"loop has no component {name!r}")

    def tagged(self, tag: str) -> list[tuple[ComponentModel, str, str]]:
        """Every ``(component, qualifier, parameter)`` whose provider declares ``tag``.

        A tag is either plain (``"sensor_gain"``) or qualified by a location (``"pedestal@AMB_DE"``);
        ``tagged("pedestal")`` finds the qualified ones and returns their qualifier (``"AMB_DE"``).
        """
        out = []
        for c in self.components:
            for key, param in c.tags.items():
                base, _, qual = key.partition("@")
                if base == tag:
                    out.append((c, qual, param))
        return out

    def with_parameter(self, component: str, parameter: str, value: float) -> LoopSpec:
        """A new spec with ``component.parameter = value`` (recorded in ``changes``)."""
        comp = self.component(component)
        params = dict(comp.parameters)
        old = params.get(parameter)
        params[parameter] = value
        new_comp = replace(comp, parameters=MappingProxyType(params))
        comps = tuple(new_comp if c.name == component else c for c in self.components)
        change = ParameterChange(component, parameter, old, value)
        return replace(self, components=comps, changes=self.changes + (change,))

    def with_splice(self, component: ComponentModel, connections, *, inputs, outputs) -> LoopSpec:
        """A new spec with ``component`` spliced into ``connections`` (channel ``j``: ``src -> inputs[j]``
        with the connection's factor and offset, ``outputs[j] -> dst``).

        In a Gauss-Seidel loop the component steps just before the first destination, so that the
        destination reads, through it, exactly the value it read before: a pass-through component changes
        nothing. (Under Jacobi a spliced component would add a communication step: not offered.)
        """
        connections = tuple(connections)
        rerouted = set(connections)
        conns = [c for c in self.connections if c not in rerouted]
        for j, c in enumerate(connections):
            conns.append(LinearConnection(c.src, (component.name, inputs[j]), c.factor, c.offset))
            conns.append(LinearConnection((component.name, outputs[j]), c.dst))
        dsts = {c.dst[0] for c in connections}
        order = list(self.order)
        before = next((n for n in order if n in dsts), connections[0].dst[0])
        if order:
            order.insert(order.index(before), component.name)
        splice = Splice(component.name, component.kind, connections, before)
        return replace(self, components=self.components + (component,), connections=tuple(conns),
                       order=tuple(order), changes=self.changes + (splice,))

    def connections_from(self, component: str, variable: str | None = None) -> list[LinearConnection]:
        return [c for c in self.connections
                if c.src[0] == component and (variable is None or c.src[1] == variable)]

    def connections_to(self, component: str, variable: str | None = None) -> list[LinearConnection]:
        return [c for c in self.connections
                if c.dst[0] == component and (variable is None or c.dst[1] == variable)]

    def state_space(self):
        """The closed loop as one discrete python-control state space, with the master's coupling delays.

        With a sampled component at a fraction of its period (``h = Ts / N``) the loop is N-periodic; this
        is then its time-invariant average, whose FRF is the fundamental harmonic of the h-rate record
        (:mod:`orchestrator.linear_system`); use :meth:`periodic_system` to simulate it, :meth:`poles`."""
        return self.periodic_system().averaged()

    def periodic_system(self):
        """The closed loop as a :class:`~orchestrator.linear_system.PeriodicSystem` (period 1 when LTI)."""
        kw = dict(system_inputs={k: list(v) for k, v in self.system_inputs.items()},
                  system_outputs=dict(self.system_outputs), step_size=self.step_size, ignore_offsets=True,
                  periodic=True)
        comps = [c.linear(self.step_size) for c in self.components]
        if self.algorithm == "jacobi":
            return interconnect_jacobi(comps, list(self.connections), **kw)
        return interconnect_gauss_seidel(comps, list(self.connections), order=list(self.order), **kw)

    def poles(self) -> np.ndarray:
        """Closed-loop poles as eigenvalues at the macro step (lifted over the period, principal roots)."""
        return self.periodic_system().poles()

    def frf(self, frequency_hz: np.ndarray, channels: list[tuple[str, str]]) -> np.ndarray:
        """FRF of the loop for ``channels`` = [(system input, system output)]. Returns (n_f, n_ch)."""
        # From the periodic system directly (its lifted FRF equals the average's, :mod:`linear_system`),
        # without realizing the N-times larger average on every call of a fit.
        psys = self.periodic_system()
        h = psys.frequency_response(np.asarray(frequency_hz, dtype=float))
        ins, outs = list(psys.inputs), list(psys.outputs)
        return np.stack([h[:, outs.index(o), ins.index(i)] for i, o in channels], axis=1)
