"""Analytic closed-loop analyses of an SSP system, on the loop model :func:`loop_from_system` builds.

Every analysis works on a :class:`~orchestrator.calibration.loop_model.LoopSpec`: the discrete model of
the co-simulated loop (same parameter objects as the FMUs, the master's coupling delays), with system
inputs/outputs added where the analysis needs them. Nothing here knows which example it runs on: the
connectors to excite and to read are arguments.

- :mod:`orchestrator.analysis.loop` — load a system's loop at its declared step and coupling scheme,
  frequency grids up to the controller's Nyquist frequency.
- :mod:`orchestrator.analysis.sensitivity` — ISO 14839-3 input sensitivity per injection point.
- :mod:`orchestrator.analysis.compliance` — displacement per disturbance force.
- :mod:`orchestrator.analysis.unbalance` — synchronous unbalance response over speed, with the
  displacement and actuator-load limit checks of :mod:`orchestrator.iso14839`.
"""

from orchestrator.analysis.compliance import ComplianceResult, analytic_compliance
from orchestrator.analysis.loop import frequency_grid, nyquist_hz, system_loop
from orchestrator.analysis.sensitivity import CommandPath, analytic_sensitivity, command_path
from orchestrator.analysis.unbalance import UnbalanceResult, unbalance_response

__all__ = [
    "CommandPath",
    "ComplianceResult",
    "UnbalanceResult",
    "analytic_compliance",
    "analytic_sensitivity",
    "command_path",
    "frequency_grid",
    "nyquist_hz",
    "system_loop",
    "unbalance_response",
]
