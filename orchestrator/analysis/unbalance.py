"""Synchronous unbalance response of the closed loop over speed, with the design-limit checks.

A rotating unbalance ``m e`` [kg m] at speed ``Omega`` [rad/s] is a force of amplitude ``m e Omega^2``
turning with the rotor. For a model that is isotropic and does not depend on speed (the planar HMBTR
Appendix B model: one plane, no gyroscopic matrix) the forward-whirl 1X amplitude in each lateral
direction is the planar response ``|H(Omega)| m e Omega^2``, with ``H`` the closed-loop FRF from the force
input at the unbalance plane at the frequency ``Omega / 2 pi``. A speed-dependent model is rebuilt at each
speed when ``speed_parameter`` names the component parameter [rad/s] that sets it.

Limits (thesis eqs. 27-28, :mod:`orchestrator.iso14839`): displacement below ``fraction * C_min``; the
actuator load (force amplitude each actuator applies in reaction) and the unbalance force itself below
the actuator's peak load capacity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.analysis.compliance import FORCE_INPUT, compliance_loop
from orchestrator.analysis.loop import check_stable, check_variable, frf_function
from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.iso14839 import LimitCheck, actuator_load_check, unbalance_force, unbalance_response_check

#: 1 oz in [kg m]: 0.028349523125 kg x 0.0254 m.
OZ_IN = 0.028349523125 * 0.0254


@dataclass(frozen=True, eq=False)
class UnbalanceResult:
    """Unbalance response over speed and its limit checks.

    Attributes
    ----------
    speed_hz : (n,) ndarray
        Spin speed [rev/s].
    force_n : (n,) ndarray
        Unbalance force amplitude ``m e Omega^2`` [N].
    displacement_m : (n, n_out) complex ndarray
        1X displacement [m] at each output.
    actuator_force_n : (n, n_act) complex ndarray
        1X force [N] of each actuator.
    outputs, actuators : tuple of str
    unbalance_kg_m : float
    displacement_check, load_check, force_check : LimitCheck
        Displacement against ``fraction C_min``; actuator load and the unbalance force itself against
        the peak load capacity.
    """

    speed_hz: np.ndarray
    force_n: np.ndarray
    displacement_m: np.ndarray
    actuator_force_n: np.ndarray
    outputs: tuple[str, ...]
    actuators: tuple[str, ...]
    unbalance_kg_m: float
    displacement_check: LimitCheck
    load_check: LimitCheck
    force_check: LimitCheck

    def amplitude_at(self, speed_hz: float) -> np.ndarray:
        """``|displacement|`` [m] per output at ``speed_hz``, linearly interpolated."""
        amp = np.abs(self.displacement_m)
        return np.array([np.interp(speed_hz, self.speed_hz, amp[:, j]) for j in range(amp.shape[1])])

    def as_dict(self) -> dict:
        def check(c: LimitCheck):
            return {
                "quantity": c.quantity,
                "limit": c.limit,
                "passed": c.passed,
                "channels": [
                    {"channel": n, "peak": float(p), "peak_speed_hz": float(s), "margin": float(m)}
                    for n, p, s, m in zip(c.channels, c.peak, c.peak_speed_hz, c.margin, strict=True)
                ],
            }

        return {
            "unbalance_kg_m": self.unbalance_kg_m,
            "displacement": check(self.displacement_check),
            "actuator_load": check(self.load_check),
            "unbalance_force": check(self.force_check),
        }


def unbalance_response(
    loop: LoopSpec,
    *,
    speed_hz,
    unbalance_kg_m: float,
    force_input: tuple[str, str],
    displacement_outputs: dict[str, tuple[str, str]],
    actuator_outputs: dict[str, tuple[str, str]],
    clearance_min_m: float,
    peak_capacity_n: float,
    fraction: float = 0.3,
    speed_parameter: tuple[str, str] | None = None,
    require_stable: bool = True,
) -> UnbalanceResult:
    """1X response to ``unbalance_kg_m`` over ``speed_hz`` and its checks.

    Parameters
    ----------
    loop : LoopSpec
    speed_hz : (n,) array_like
        Spin speeds [rev/s], > 0.
    unbalance_kg_m : float, keyword-only
        ``m e`` [kg m] (0.03 oz in = ``0.03 * OZ_IN``).
    force_input : (component, variable), keyword-only
        Rotor force input [N] of the unbalance plane.
    displacement_outputs, actuator_outputs : dict, keyword-only
        Name -> (component, variable) of displacements [m] and actuator forces [N].
    clearance_min_m, fraction : float, keyword-only
        Displacement limit ``fraction * clearance_min_m`` [m].
    peak_capacity_n : float, keyword-only
        Actuator peak load capacity [N].
    speed_parameter : (component, parameter), keyword-only
        Parameter [rad/s] that makes the model speed dependent; ``None``: one loop for all speeds.
    require_stable : bool, keyword-only
        Refuse an unstable loop (default; with ``speed_parameter`` checked at every speed).
    """
    speed = np.asarray(speed_hz, float)
    if speed.ndim != 1 or speed.size == 0 or np.any(speed <= 0):
        raise ValueError("speed_hz must be a non-empty 1-D array of speeds > 0")
    for ref in actuator_outputs.values():
        check_variable(loop, tuple(ref), "output")
    # Internal output names: a displacement and an actuator may share a station name.
    outs = {
        **{f"x:{k}": v for k, v in displacement_outputs.items()},
        **{f"F:{k}": v for k, v in actuator_outputs.items()},
    }
    names = list(outs)

    def frf(spec, f):
        if require_stable:
            check_stable(spec, "the unbalance response")
        spec = compliance_loop(spec, force_input=force_input, displacement_outputs=outs)
        return frf_function(spec, [(FORCE_INPUT, n) for n in names])(f)

    if speed_parameter is None:
        H = frf(loop, speed)
    else:
        comp, par = speed_parameter
        H = np.concatenate([frf(loop.with_parameter(comp, par, 2 * np.pi * s), np.array([s])) for s in speed])
    force = unbalance_force(speed, unbalance_kg_m=unbalance_kg_m)
    response = H * force[:, None]
    nd = len(displacement_outputs)
    disp, act = response[:, :nd], response[:, nd:]
    return UnbalanceResult(
        speed,
        force,
        disp,
        act,
        tuple(displacement_outputs),
        tuple(actuator_outputs),
        float(unbalance_kg_m),
        unbalance_response_check(
            speed, disp, clearance_min_m=clearance_min_m, fraction=fraction, channels=list(displacement_outputs)
        ),
        actuator_load_check(speed, act, peak_capacity_n=peak_capacity_n, channels=list(actuator_outputs)),
        actuator_load_check(speed, force, peak_capacity_n=peak_capacity_n, channels=["unbalance force"]),
    )
