"""Closed-loop compliance: displacement [m] at chosen rotor outputs per disturbance force [N].

The disturbance is a new system input added to one rotor force input (``(component, variable)``, e.g.
``("rotor", "AMB_NDE.Fx")``) on top of whatever already drives it (the actuator force), so the compliance is
that of the rotor with every loop closed — what an impact test at that station measures. A model whose
rotor has no force input where the physical force acts (the HMBTR Appendix B model has none at the test
article) can only be probed at the nearest force station; the caller chooses and states it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.analysis.loop import (
    check_stable,
    check_variable,
    frequency_grid,
    frf_function,
    nyquist_hz,
    refine_peaks,
    with_outputs,
)
from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.frf import peak_magnitude

FORCE_INPUT = "F_disturbance"


@dataclass(frozen=True, eq=False)
class ComplianceResult:
    """Compliance FRFs of one force input.

    Attributes
    ----------
    frequency_hz : (n_f,) ndarray
    H : (n_f, n_out) complex ndarray
        Displacement per force [m/N].
    force_input : (component, variable)
    outputs : tuple of str
        Names of the displacement outputs (columns of ``H``).
    peak : (n_out,) ndarray
        ``max |H|`` [m/N].
    peak_frequency_hz : (n_out,) ndarray
    """

    frequency_hz: np.ndarray
    H: np.ndarray
    force_input: tuple[str, str]
    outputs: tuple[str, ...]
    peak: np.ndarray
    peak_frequency_hz: np.ndarray

    def as_dict(self) -> dict:
        """Peaks as plain values (m/N, Hz)."""
        return {
            "force_input": ".".join(self.force_input),
            "outputs": [
                {"output": o, "peak_m_per_n": float(p), "peak_frequency_hz": float(f)}
                for o, p, f in zip(self.outputs, self.peak, self.peak_frequency_hz, strict=True)
            ],
        }


def compliance_loop(
    loop: LoopSpec, *, force_input: tuple[str, str], displacement_outputs: dict[str, tuple[str, str]]
) -> LoopSpec:
    """``loop`` with the system input :data:`FORCE_INPUT` [N] added to ``force_input`` and the system
    outputs ``displacement_outputs`` (name -> (component, variable)) [m]."""
    check_variable(loop, tuple(force_input), "input")
    for ref in displacement_outputs.values():
        check_variable(loop, tuple(ref), "output")
    inputs = dict(loop.system_inputs)
    inputs[FORCE_INPUT] = ((tuple(force_input), 1.0),)
    outputs = {name: (tuple(ref), 1.0) for name, ref in displacement_outputs.items()}
    return with_outputs(loop, outputs, inputs)


def analytic_compliance(
    loop: LoopSpec,
    *,
    force_input: tuple[str, str],
    displacement_outputs: dict[str, tuple[str, str]],
    frequency_hz=None,
    points: int = 12000,
    require_stable: bool = True,
) -> ComplianceResult:
    """Closed-loop compliance of ``loop`` from ``force_input`` to each displacement output.

    Parameters
    ----------
    loop : LoopSpec
    force_input : (component, variable), keyword-only
        Rotor force input [N] where the disturbance acts.
    displacement_outputs : dict, keyword-only
        Output name -> (component, variable) of a displacement [m].
    frequency_hz : array_like, keyword-only
        Default: the loop's grid up to its Nyquist frequency, refined at each peak.
    require_stable : bool, keyword-only
        Refuse an unstable loop (default).
    """
    if require_stable:
        check_stable(loop, "the compliance")
    spec = compliance_loop(loop, force_input=force_input, displacement_outputs=displacement_outputs)
    names = list(displacement_outputs)
    evaluate = frf_function(spec, [(FORCE_INPUT, n) for n in names])
    if frequency_hz is None:
        f = frequency_grid(nyquist_hz(loop), points=points)
        f, H = refine_peaks(evaluate, f, evaluate(f))
    else:
        f = np.asarray(frequency_hz, float)
        H = evaluate(f)
    peak, at = peak_magnitude(f, H)
    return ComplianceResult(f, H, tuple(force_input), tuple(names), peak, at)
