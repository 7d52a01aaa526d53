"""ISO 14839-3 sensitivity of each injection point of an SSP system, on its analytic loop.

Definition (``docs/experiments.md``): with the perturbation ``e`` added to the controller's output,
``u = -K y + e``, the sensitivity of channel ``j`` is the total command per injected perturbation,
``S_i[j, j] = u_j / e_j`` with every loop closed. On an SSP system that is the transfer from the system
input ``exc_j`` to the command the perturbation is added to.

Rule to find that command (generic, no connector names are hard-coded): a system input drives component
inputs; the one that is an *excitation input* ``<comp>.<prefix>.exc`` has the command output
``<comp>.<prefix>.u`` on the same component (the controller FMU's ``ch_k.exc`` -> ``ch_k.u``, whose value
is ``DAC(w) + exc``). A system input that drives no ``*.exc`` input, several of them, or whose component
has no matching ``.u`` output is refused with :class:`~orchestrator.errors.WiringError`.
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
from orchestrator.errors import WiringError
from orchestrator.iso14839 import SensitivityReport, sensitivity_report

EXC_SUFFIX, COMMAND_SUFFIX = "exc", "u"


@dataclass(frozen=True)
class CommandPath:
    """Where a system input is injected and which command it perturbs.

    Attributes
    ----------
    system_input : str
    excitation : (component, variable)
        The ``*.exc`` input the system input drives.
    command : (component, variable)
        The ``*.u`` output the excitation is added to.
    """

    system_input: str
    excitation: tuple[str, str]
    command: tuple[str, str]


def command_path(loop: LoopSpec, system_input: str) -> CommandPath:
    """The :class:`CommandPath` of ``system_input`` by the module's rule.

    Raises
    ------
    WiringError
        Unknown system input, no or several ``*.exc`` targets, no matching ``*.u`` output.
    """
    if system_input not in loop.system_inputs:
        raise WiringError(f"system has no input {system_input!r} (has: {', '.join(loop.system_inputs)})")
    targets = [ref for ref, _ in loop.system_inputs[system_input] if ref[1].rsplit(".", 1)[-1] == EXC_SUFFIX]
    if len(targets) != 1:
        driven = ", ".join(f"{c}.{v}" for (c, v), _ in loop.system_inputs[system_input])
        raise WiringError(
            f"system input {system_input!r} must drive exactly one '*.{EXC_SUFFIX}' input "
            f"to define a sensitivity; it drives {driven}"
        )
    comp, var = targets[0]
    prefix = var.rsplit(".", 1)[0] if "." in var else ""
    command = (comp, f"{prefix}.{COMMAND_SUFFIX}" if prefix else COMMAND_SUFFIX)
    try:
        check_variable(loop, command, "output")
    except WiringError as exc:
        raise WiringError(f"system input {system_input!r} drives {comp}.{var} but {exc}") from None
    return CommandPath(system_input, (comp, var), command)


def excitation_inputs(loop: LoopSpec) -> list[str]:
    """System inputs that drive an ``*.exc`` input, in the system's order."""
    return [
        name
        for name, refs in loop.system_inputs.items()
        if any(ref[1].rsplit(".", 1)[-1] == EXC_SUFFIX for ref, _ in refs)
    ]


def analytic_sensitivity(
    loop: LoopSpec,
    *,
    inputs: list[str] | None = None,
    frequency_hz=None,
    points: int = 12000,
    require_stable: bool = True,
) -> SensitivityReport:
    """Input sensitivity ``u_j / e_j`` of every injection point, graded by ISO 14839-3.

    Parameters
    ----------
    loop : LoopSpec
        The analytic loop (:func:`orchestrator.analysis.system_loop`).
    inputs : list of str, keyword-only
        System inputs to grade; default every input that drives a ``*.exc`` input.
    frequency_hz : (n_f,) array_like, keyword-only
        Frequencies [Hz]; default :func:`~orchestrator.analysis.loop.frequency_grid` up to the loop's
        Nyquist frequency with ``points`` points, refined around each peak.
    require_stable : bool, keyword-only
        Refuse an unstable loop (default), whose FRF describes no steady state.

    Returns
    -------
    SensitivityReport
        Channels named after the system inputs; ``S`` is dimensionless (V/V).

    Raises
    ------
    WiringError
        An input without a command path (module docstring).
    RotorcosimError
        The loop is unstable and ``require_stable``.
    """
    if require_stable:
        check_stable(loop, "the sensitivity")
    names = list(inputs) if inputs is not None else excitation_inputs(loop)
    if not names:
        raise WiringError("system has no input that drives a '*.exc' excitation input")
    paths = [command_path(loop, n) for n in names]
    outs = {f"command[{p.system_input}]": (p.command, 1.0) for p in paths}
    evaluate = frf_function(with_outputs(loop, outs), [(p.system_input, f"command[{p.system_input}]") for p in paths])
    if frequency_hz is None:
        f = frequency_grid(nyquist_hz(loop), points=points)
        f, S = refine_peaks(evaluate, f, evaluate(f))
    else:
        f = np.asarray(frequency_hz, float)
        S = evaluate(f)
    return sensitivity_report(f, S, names)
