"""The FMI 2.0 adapter shared by the signal-path effect slaves (one ``slave.py`` per effect).

Variables: inputs ``in_1``, ``in_2``, outputs ``out_1``, ``out_2`` (no unit: they carry the unit of the
connection the block is spliced into), each output depending directly on the inputs the model's ``D`` couples
it to; parameters as the subclass declares them (``PARAMETERS``: name, unit, default, description).
"""

from __future__ import annotations

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability

from fmus.effects.signal import N_CHANNELS, SignalBlock
from fmus.fmi_variables import DeclaredVariables


class SignalEffectSlave(DeclaredVariables, Fmi2Slave):
    """Base of the effect slaves: subclasses set ``PARAMETERS``, ``DEPENDS`` and :meth:`matrices`."""

    author = "rotorcosim"
    PARAMETERS: tuple[tuple[str, str, float, str], ...] = ()
    DEPENDS: dict[int, tuple[int, ...]] = {0: (0,), 1: (1,)}  # output j -> inputs it depends on directly

    def matrices(self, params: dict, h: float):
        raise NotImplementedError

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_declarations()
        self._params = {name: float(default) for name, _, default, _ in self.PARAMETERS}
        self._u = np.zeros(N_CHANNELS)
        self._y = None
        self._block: SignalBlock | None = None
        self._h = None
        for name, unit, _, text in self.PARAMETERS:
            self._real(name, unit, text, Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                       getter=lambda n=name: self._params[n], setter=lambda v, n=name: self._set_param(n, v))
        for j in range(N_CHANNELS):
            self._real(f"in_{j + 1}", None, f"signal in, channel {j + 1}", Fmi2Causality.input,
                       getter=lambda j=j: float(self._u[j]), setter=lambda v, j=j: self._set_input(j, v))
        for j in range(N_CHANNELS):
            self._real(f"out_{j + 1}", None, f"signal out, channel {j + 1}", Fmi2Causality.output,
                       getter=lambda j=j: float(self._output()[j]),
                       depends=[f"in_{i + 1}" for i in self.DEPENDS[j]])
        self._check_interface()

    def _set_param(self, name, value):
        self._params[name] = float(value)
        self._block = None

    def _set_input(self, j, value):
        self._u[j] = value
        if self._h is None:
            self._y = None  # before the first step the output follows the input (steady state)

    def _output(self) -> np.ndarray:
        if self._y is None:
            # Not stepped yet: the steady-state output of the current input (any step gives the same DC gain).
            block = SignalBlock(self.matrices(self._params, 1.0))
            block.settle(self._u)
            return block.output(self._u)
        return self._y

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._block is None or self._h != step_size:
            state = None if self._block is None else self._block.s
            self._block = SignalBlock(self.matrices(self._params, step_size))
            if state is None or state.shape != self._block.s.shape:
                self._block.settle(self._u)
            else:
                self._block.s = state
            self._h = step_size
        self._y = self._block.step(self._u)
        return True
