"""Cut a closed loop at its controller: the plant the controller sees and the controller's own FRF.

Closed-loop identification (the HMBTR thesis's set-up) measures ``T_ye`` from a perturbation ``e`` added to
the controller output to the sensors. With the controller FRF ``K`` the plant follows as
``G = (I - T_ye K)^-1 T_ye`` for ``u = -K y + e`` (:func:`orchestrator.frf.plant_from_closed_loop`). For the
result to be the plant of the *co-simulated* loop, ``G`` and ``K`` must carry the master's timing:

- :func:`plant_loop` is the analytic loop without the controller, its command inputs driven as system inputs
  and the signals it read as system outputs, in the same Gauss-Seidel order;
- :func:`controller_frf` is the controller's FRF under Gauss-Seidel, where a component stepped after its
  upstream reads the upstream's outputs of the same communication point: from its read-after-step model
  ``x_{k+1} = A x_k + B s_{k+1}``, ``y_{k+1} = C x_{k+1} + D s_{k+1}`` it is ``z C (zI - A)^-1 B + D``.

Only Gauss-Seidel is supported: under Jacobi the delays of the cut connections would have to be assigned to
one side or the other, and the split would stop being unique.
"""

from __future__ import annotations

import numpy as np

from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.errors import WiringError


def _check_gs(spec: LoopSpec) -> None:
    if spec.algorithm != "gauss_seidel":
        raise WiringError("open-loop split: the loop must use the Gauss-Seidel scheme")


def plant_loop(spec: LoopSpec, controller: str, *, commands: dict[str, str],
               measurements: dict[str, tuple[str, float]]) -> LoopSpec:
    """The loop without ``controller``.

    Parameters
    ----------
    commands : dict
        New system input name -> the controller output it replaces (e.g. ``{"u_DE": "ch_1.u"}``); it drives
        every destination that output drove.
    measurements : dict
        System output name -> ``(controller input, factor)`` whose source it reads (e.g.
        ``{"y_DE_x": ("ch_1.y", 8000.0)}``: the sensor volts the controller sees).
    """
    _check_gs(spec)
    comps = tuple(c for c in spec.components if c.name != controller)
    if len(comps) == len(spec.components):
        raise WiringError(f"open-loop split: no component {controller!r}")
    conns = tuple(c for c in spec.connections if controller not in (c.src[0], c.dst[0]))
    sys_in = {}
    for name, out in commands.items():
        dests = [((c.dst[0], c.dst[1]), c.factor) for c in spec.connections_from(controller, out)]
        if not dests:
            raise WiringError(f"open-loop split: {controller}.{out} drives nothing")
        sys_in[name] = tuple(dests)
    sys_out = {}
    for name, (inp, factor) in measurements.items():
        src = spec.connections_to(controller, inp)
        if len(src) != 1:
            raise WiringError(f"open-loop split: {controller}.{inp} must have exactly one source")
        sys_out[name] = (src[0].src, src[0].factor * factor)
    return LoopSpec(comps, conns, sys_in, sys_out, spec.step_size, algorithm=spec.algorithm,
                    order=tuple(o for o in spec.order if o != controller))


def controller_frf(spec: LoopSpec, controller: str, frequency_hz, *, inputs: list[str],
                   outputs: list[str], input_scale: float = 1.0) -> np.ndarray:
    """FRF (n_f, n_out, n_in) of ``controller`` under Gauss-Seidel, from ``inputs`` to ``outputs``.

    ``input_scale`` divides the inputs (e.g. the sensor gain, to express the FRF per sensor volt when the
    controller's inputs are displacements). The restoring sign of the law is included.
    """
    _check_gs(spec)
    c = spec.component(controller).linear(spec.step_size)
    if c.period > 1:
        raise WiringError(f"open-loop split: controller {controller!r} samples every {c.period} communication "
                          "steps (periodic, no FRF of its own at this step); use a step equal to its period")
    cols = [c.inputs.index(n) for n in inputs]
    rows = [c.outputs.index(n) for n in outputs]
    A, B, C, D = c.A, c.B[:, cols] / input_scale, c.C[rows], c.D[np.ix_(rows, cols)] / input_scale
    z = np.exp(1j * 2 * np.pi * np.asarray(frequency_hz, float) * spec.step_size)
    eye = np.eye(A.shape[0])
    return np.stack([zk * C @ np.linalg.solve(zk * eye - A, B) + D for zk in z])
