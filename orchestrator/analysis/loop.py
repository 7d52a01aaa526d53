"""The analytic loop of an SSP system as the analyses use it, and their frequency grids.

Frequencies in Hz (``frequency_hz``), times in s. The loop is the discrete model of the co-simulation at
the system's communication step (:func:`orchestrator.linear_providers.loop_from_system`), so every FRF
here is defined up to the Nyquist frequency of the slowest sampled part of the loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from orchestrator.calibration.loop_model import LoopSpec
from orchestrator.errors import RotorcosimError, WiringError
from orchestrator.linear_system import frequency_response


def system_loop(
    path,
    *,
    parameter_set: str | None = None,
    overrides=None,
    step_size: float | None = None,
    algorithm: str | None = None,
) -> LoopSpec:
    """The analytic loop of the SSP system at ``path``.

    Parameters
    ----------
    path : path-like
        SSP system (directory, ``.ssd`` or ``.ssp``).
    parameter_set, overrides : keyword-only
        As :func:`orchestrator.master.load_system`.
    step_size : float, keyword-only
        Communication step [s]; default the system's declared step (``rc:Step`` annotation).
    algorithm : "jacobi" or "gauss_seidel", keyword-only
        Default the system's declared scheme, else Jacobi (as ``rotorcosim run``).

    Raises
    ------
    WiringError
        No step size given or declared, or a component without a linear model.
    """
    from orchestrator.linear_providers import loop_from_system
    from orchestrator.master import load_system

    system = load_system(path, parameter_set=parameter_set, overrides=overrides)
    try:
        h = step_size or system.structure.step_size
        if not h:
            raise WiringError(f"{path}: no step size declared (rc:Step annotation); give step_size")
        scheme = (algorithm or system.structure.algorithm or "jacobi").replace("-", "_")
        loop = loop_from_system(system, step_size=float(h), algorithm=scheme)
        # Build every component's model while the FMU files certainly exist (an .ssp archive is
        # extracted to a temporary folder that closing the system removes); the builders cache them.
        loop.state_space()
    finally:
        system.close()
    return loop


def nyquist_hz(loop: LoopSpec) -> float:
    """Nyquist frequency [Hz] of the loop: of its communication step and of every sampled component.

    A component is sampled when it has a ``sample_period`` parameter [s] (the controller FMU).
    """
    f = 0.5 / loop.step_size
    for c in loop.components:
        ts = c.parameters.get("sample_period")
        if ts:
            f = min(f, 0.5 / float(ts))
    return f


def frequency_grid(f_max_hz: float, *, f_min_hz: float = 0.5, points: int = 12000) -> np.ndarray:
    """Grid [Hz] from ``f_min_hz`` to just below ``f_max_hz``: ``points`` linear points plus a third as many
    logarithmic ones (the linear part resolves lightly damped peaks at high frequency, the logarithmic
    part the low-frequency end)."""
    if not 0 < f_min_hz < f_max_hz:
        raise ValueError(f"need 0 < f_min_hz < f_max_hz, got {f_min_hz}, {f_max_hz}")
    top = f_max_hz * (1 - 1e-6)  # the Nyquist point itself: a discrete FRF is real there, no information
    lin = np.linspace(f_min_hz, top, points)
    log = np.geomspace(f_min_hz, top, max(points // 3, 2))
    return np.unique(np.concatenate([lin, log]))


def with_outputs(loop: LoopSpec, outputs: dict, inputs: dict | None = None) -> LoopSpec:
    """``loop`` with other system outputs (name -> ``((component, variable), factor)``) and, when given,
    other system inputs (name -> ``[((component, variable), factor), ...]``)."""
    new_inputs = loop.system_inputs if inputs is None else {k: tuple(v) for k, v in inputs.items()}
    return replace(loop, system_outputs=dict(outputs), system_inputs=new_inputs)


def check_variable(loop: LoopSpec, ref: tuple[str, str], kind: str) -> None:
    """Raise :class:`WiringError` unless ``ref = (component, variable)`` is an ``kind`` ('input' or
    'output') of the loop's component."""
    comp, var = ref
    try:
        model = loop.component(comp).linear(loop.step_size)
    except KeyError:
        raise WiringError(
            f"linear model: no component {comp!r} (has: {', '.join(c.name for c in loop.components)})"
        ) from None
    names = model.inputs if kind == "input" else model.outputs
    if var not in names:
        raise WiringError(f"linear model: component {comp!r} has no {kind} {var!r} (has: {', '.join(names)})")


def refine_peaks(
    evaluate: Callable[[np.ndarray], np.ndarray],
    frequency_hz: np.ndarray,
    H: np.ndarray,
    *,
    rounds: int = 2,
    points: int = 41,
) -> tuple[np.ndarray, np.ndarray]:
    """Add points around the peak of every column of ``H`` (n_f, n_ch) so the peak is resolved to
    ``(grid spacing) / points**rounds``. ``evaluate(f)`` returns the FRF (len(f), n_ch) at ``f``."""
    f, H = np.asarray(frequency_hz, float), np.asarray(H)
    for _ in range(rounds):
        extra = []
        for j in range(H.shape[1]):
            k = int(np.argmax(np.abs(H[:, j])))
            lo, hi = f[max(k - 1, 0)], f[min(k + 1, len(f) - 1)]
            if hi > lo:
                extra.append(np.linspace(lo, hi, points))
        if not extra:
            break
        fx = np.setdiff1d(np.unique(np.concatenate(extra)), f)
        if fx.size == 0:
            break
        f = np.concatenate([f, fx])
        H = np.concatenate([H, evaluate(fx)])
        order = np.argsort(f)
        f, H = f[order], H[order]
    return f, H


def frf_function(loop: LoopSpec, pairs: list[tuple[str, str]]) -> Callable[[np.ndarray], np.ndarray]:
    """``f -> FRF (len(f), n_pairs)`` of ``loop`` for ``pairs = [(system input, system output)]``; the state
    space is assembled once."""
    ss = loop.state_space()
    ins, outs = list(ss.input_labels), list(ss.output_labels)
    idx = [(outs.index(o), ins.index(i)) for i, o in pairs]

    def evaluate(frequency_hz):
        h = frequency_response(ss, np.asarray(frequency_hz, float))
        return np.stack([h[:, o, i] for o, i in idx], axis=1)

    return evaluate


def spectral_radius(loop: LoopSpec) -> float:
    """Largest eigenvalue modulus of the discrete closed loop (< 1: asymptotically stable)."""
    return float(np.abs(loop.poles()).max())


def dominant_pole(loop: LoopSpec) -> tuple[float, float]:
    """``(modulus, frequency_hz)`` of the discrete closed loop's largest eigenvalue."""
    ev = loop.poles()  # lifted over a sampled component's period: no aliased copies
    z = ev[np.argmax(np.abs(ev))]
    return float(abs(z)), float(abs(np.angle(z)) / (2 * np.pi * loop.step_size))


def check_stable(loop: LoopSpec, what: str = "the analysis") -> None:
    """Raise :class:`RotorcosimError` when the closed loop is not asymptotically stable: a closed-loop FRF
    (sensitivity, compliance) of an unstable loop describes no steady state."""
    rho, f = dominant_pole(loop)
    if rho >= 1.0:
        raise RotorcosimError(
            f"the analytic closed loop is unstable (spectral radius {rho:.5f}, pole at "
            f"{f:.1f} Hz): {what} is not defined"
        )
