"""The simulator protocol that experiments run against, and a discrete LTI implementation of it.

A *simulator* is any picklable callable::

    sim(inputs: dict[str, ndarray], *, step_size: float, n_steps: int, outputs: list[str])
        -> dict[str, ndarray]

``inputs[name]`` holds the value of a system-level input connector at the communication points
``t_k = k * step_size``, ``k = 0..n_steps`` (length ``n_steps + 1``; held over ``[t_k, t_k+1)``); inputs not
given stay at their start values. The result maps every requested output connector to its values at the
same points (length ``n_steps + 1``). A simulator may expose ``inputs`` and ``outputs`` attributes (tuples of
connector names); experiments then check the connectors they name against them before running.

:class:`DiscreteLtiSimulator` is the monolithic reference: a discrete state space stepped exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy import signal

from orchestrator.errors import ExperimentError

__all__ = ["Simulator", "DiscreteLtiSimulator"]


class Simulator(Protocol):
    """Callable running one simulation; see the module docstring."""

    def __call__(
        self, inputs: dict[str, np.ndarray], *, step_size: float, n_steps: int, outputs: list[str]
    ) -> dict[str, np.ndarray]: ...


@dataclass(frozen=True, eq=False)
class DiscreteLtiSimulator:
    """``x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]`` with named inputs and outputs.

    Attributes
    ----------
    A, B, C, D : ndarray
        Discrete-time matrices for the sample time ``dt``.
    dt : float
        Sample time of the matrices [s]; the simulator refuses any other ``step_size``.
    inputs, outputs : tuple of str
        Connector names of the columns of ``B`` and the rows of ``C``.
    output_noise_rms : float
        Standard deviation of white noise added to every output (0 = none).
    seed : int
        Seed of the noise generator; each call draws from ``seed`` and the run's content, so repeated
        and parallel runs are reproducible.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    output_noise_rms: float = 0.0
    seed: int = 0

    @classmethod
    def from_lti(cls, system, inputs: Sequence[str], outputs: Sequence[str], **kw) -> DiscreteLtiSimulator:
        """Build from a discrete python-control system (``StateSpace`` or ``TransferFunction``)."""
        import control

        ss = control.ss(system)
        if not ss.isdtime(strict=True):
            raise ValueError("DiscreteLtiSimulator.from_lti needs a discrete-time system")
        return cls(
            np.asarray(ss.A),
            np.asarray(ss.B),
            np.asarray(ss.C),
            np.asarray(ss.D),
            float(ss.dt),
            tuple(inputs),
            tuple(outputs),
            **kw,
        )

    def linear_loop(self, step_size: float):
        """The model itself as a discrete ``control.StateSpace`` (for the experiments' settle-time rule)."""
        import control

        if not np.isclose(step_size, self.dt, rtol=1e-9, atol=0.0):
            raise ExperimentError(f"step_size {step_size} s differs from the system sample time {self.dt} s")
        return control.ss(self.A, self.B, self.C, self.D, self.dt, inputs=list(self.inputs),
                          outputs=list(self.outputs))

    def __call__(self, inputs, *, step_size, n_steps, outputs):
        if not np.isclose(step_size, self.dt, rtol=1e-9, atol=0.0):
            raise ExperimentError(f"step_size {step_size} s differs from the system sample time {self.dt} s")
        U = np.zeros((n_steps + 1, len(self.inputs)))
        for name, values in inputs.items():
            if name not in self.inputs:
                raise ExperimentError(f"unknown input connector {name!r}")
            U[:, self.inputs.index(name)] = values
        for name in outputs:
            if name not in self.outputs:
                raise ExperimentError(f"unknown output connector {name!r}")
        # An unstable loop overflows; the non-finite values are reported by the experiment, not as warnings.
        with np.errstate(over="ignore", invalid="ignore"):
            _, Y, _ = signal.dlsim((self.A, self.B, self.C, self.D, self.dt), U)
        if self.output_noise_rms > 0:
            # Seed from the run's content so that a rescheduled (recomputed) run gives the same answer.
            digest = int(np.abs(U).sum() * 1e6) % (2**32)
            rng = np.random.default_rng([self.seed, digest])
            Y = Y + rng.normal(0.0, self.output_noise_rms, Y.shape)
        return {name: Y[:, self.outputs.index(name)] for name in outputs}
