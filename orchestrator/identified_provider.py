"""Linear model of an FMU that has no provider, identified by co-simulating it alone.

The analytic loop (:mod:`orchestrator.linear_providers`) needs every component's discrete linear model at the
communication step ``h``. For an FMU of a kind the project does not know (a third-party FMU) this module
measures that model instead of deriving it: it runs the FMU alone through FMPy, exactly as the master drives it
(inputs set at ``t_k``, ``fmi2DoStep`` from ``t_k`` over ``h``, outputs read after the step), and realizes a
state space from the responses.

Method
------
1. **Operating point.** Every identified input is held at its initial value (the SSP's value for it if
   the system sets one, else the FMU's start value, else 0) and the outputs are recorded for ``n_steps``
   steps: the *unexcited run*. Every other run is reported minus this one, so the model is the
   linearization about the FMU's initial operating point (a drifting but linear FMU is identified exactly).
2. **Pulses.** Each input ``j`` in turn gets a one-step pulse of amplitude ``a_j`` at ``t_0``; the output
   deviations divided by ``a_j`` are the Markov parameters ``g_k = C A^(k-1) B`` of the read-after-step map
   ``u_k -> y_(k+1)``. ``a_j`` is ``relative_amplitude`` times the input's declared ``nominal``, else
   ``|start|``, else 1 (the FMI default nominal).
3. **Linearity and time invariance.** The same input gets a pulse of ``-a_j / 2`` one step later; its
   scaled, shifted response must equal the first to ``linearity_tol`` (per channel, RMS of the difference
   over the record relative to the RMS of the channel, so that a persistent small error such as a
   converter's quantization counts as much as one at the peak). Failing that, ``a_j`` is divided by 10, up
   to ``amplitude_reductions`` times (a smooth nonlinearity's error falls with the amplitude), and the FMU is
   refused if it is still not linear (a relay, a dead zone, a quantizer, an actuator without bias) or not
   time-invariant at ``h`` (a component sampling at another period than ``h``).
4. **Realization.** Eigensystem Realization Algorithm (Ho-Kalman with a balanced SVD truncation) on the
   block Hankel matrix of the Markov parameters, inputs scaled by ``a_j`` and outputs by their peak
   deviation so that the singular values compare channels of different units. python-control's
   ``control.eigensys_realization`` does the ERA (no home-made SVD realization); the order is the number of
   Hankel singular values above ``max(singular_value_tol, measured nonlinearity)`` times the largest.
5. **Validation.** A separate run drives every input at once with a short random-sign sequence of
   amplitude ``a_j / 2`` and lets it ring out over ``2 n_steps``: the identified model must reproduce it to
   ``fit_tol`` (per output, relative to its peak). This checks superposition across inputs and the
   extrapolation beyond the record the realization saw. The identified poles must be stable
   (``|z| <= 1 + 1e-6``: integrators are accepted).

Form of the result
------------------
The :class:`~orchestrator.linear_system.DiscreteComponent` has ``D = 0``: what the master reads after the step
from ``t_k`` is ``y_(k+1) = C x_(k+1)`` with ``x_(k+1) = A x_k + B u_k``, whose first Markov parameter
``C B`` holds the provider form's ``C B + D`` (direct feedthrough of an input held over the step, or the
held output of a sampled component). The input-output map the master sees is the same operator, so the
Jacobi and Gauss-Seidel interconnections of :mod:`orchestrator.linear_system` stay exact: no feedthrough
or held-output convention has to be assumed, because the FMU is sampled in the very form the master uses.

Identifications are cached per (FMU file content, parameter values, ``h``, variables, settings).
"""

from __future__ import annotations

import functools
import hashlib
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orchestrator.errors import WiringError
from orchestrator.linear_system import DiscreteComponent

__all__ = ["IdentificationError", "IdentifiedModelWarning", "Identification", "identify_fmu", "component_frf",
           "IdentifiedBuilder"]

log = logging.getLogger(__name__)

#: Poles with ``|z|`` above this are unstable (an integrator's ``|z| = 1`` passes).
STABILITY_MARGIN = 1e-6
#: Largest number of rows (and of columns) of the block Hankel matrix handed to the ERA's SVD.
MAX_HANKEL = 400
#: Steps of random-sign excitation at the start of the validation run.
VALIDATION_PULSES = 8

_CACHE: dict = {}


class IdentificationError(WiringError):
    """An FMU without a provider cannot be identified: not linear at the test amplitude, unstable, poor fit."""


class IdentifiedModelWarning(UserWarning):
    """A component's linear model was identified by co-simulation (its FMU has no provider)."""


@dataclass(frozen=True)
class Identification:
    """An identified linear model of one FMU at the communication step ``h``.

    Attributes
    ----------
    component : DiscreteComponent
        ``A (r, r)``, ``B (r, m)``, ``C (p, r)``, ``D = 0 (p, m)`` in read-after-step form (module docstring).
    order : int
        ``r``, the realized state dimension.
    singular_values : ndarray
        Hankel singular values of the scaled Markov parameters, divided by the largest (descending).
    fit_error : float
        Largest per-output error of the model on the validation run, relative to that output's peak [1].
    linearity_error : float
        Largest per-channel deviation between the two pulse amplitudes (sign, size and one step of time
        shift apart), relative to the channel's peak [1].
    amplitudes : dict
        Input name -> pulse amplitude used [input unit].
    step_size : float
        ``h`` [s].
    n_steps : int
        Length of each pulse record (the validation run is twice as long).
    model_name : str
        The FMU's modelName.
    """

    component: DiscreteComponent
    order: int
    singular_values: np.ndarray
    fit_error: float
    linearity_error: float
    amplitudes: dict
    step_size: float
    n_steps: int
    model_name: str = ""

    def describe(self) -> str:
        """One line for people: order, fit error, nonlinearity."""
        return (f"identified by co-simulation at h = {self.step_size:g} s: order {self.order}, "
                f"fit error {self.fit_error:.2g}, nonlinearity {self.linearity_error:.2g}")

    def summary(self) -> dict:
        """JSON-friendly summary (no matrices)."""
        return {"model_name": self.model_name, "order": self.order, "fit_error": self.fit_error,
                "linearity_error": self.linearity_error, "step_size": self.step_size, "n_steps": self.n_steps,
                "amplitudes": dict(self.amplitudes)}


# ------------------------------------------------------------------------------------------- helpers
@functools.lru_cache(maxsize=64)
def _digest(path: Path, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _file_digest(fmu: Path) -> str:
    st = fmu.stat()
    return _digest(fmu, st.st_mtime_ns, st.st_size)


def _value(pv):
    return getattr(pv, "value", pv)


def _parameter_values(parameters: Mapping) -> dict:
    """``{name: ParameterValue}`` as :class:`orchestrator.fmu.FmuInstance` takes them (plain values wrapped)."""
    from orchestrator.ssp import ParameterValue

    out = {}
    for name, v in (parameters or {}).items():
        out[name] = v if isinstance(v, ParameterValue) else ParameterValue(name, v, origin="identification")
    return out


@functools.lru_cache(maxsize=64)
def _nominals(fmu: Path, mtime_ns: int) -> dict:
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    return {v.name: v.nominal for v in md.modelVariables if getattr(v, "nominal", None) is not None}


def component_frf(component: DiscreteComponent, frequency_hz, step_size: float) -> np.ndarray:
    """FRF of a read-after-step component, ``C (zI - A)^-1 B + D z^-1`` at ``z = exp(j 2 pi f h)``.

    Parameters
    ----------
    component : DiscreteComponent
    frequency_hz : array_like
        Frequencies [Hz], shape (n_f,).
    step_size : float
        ``h`` [s].

    Returns
    -------
    ndarray, complex, shape (n_f, p, m)
        Output units per input unit.
    """
    z = np.exp(1j * 2 * np.pi * np.asarray(frequency_hz, float) * step_size)
    A, B, C, D = (np.asarray(m, float) for m in (component.A, component.B, component.C, component.D))
    n = A.shape[0]
    if n:
        M = z[:, None, None] * np.eye(n) - A
        X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(z), *B.shape)))
        H = C @ X
    else:
        H = np.zeros((len(z), *D.shape), complex)
    return H + D[None] / z[:, None, None]


class _Runner:
    """One FMU instance driven like the master drives it; reset (fmi2Reset) between runs.

    pythonfmu instances are never freed (see :meth:`orchestrator.fmu.FmuInstance.free`): one instance serves
    every run of an identification and is reset in between.
    """

    def __init__(self, fmu: Path, name: str, parameters: dict, inputs, outputs, step_size: float):
        from orchestrator.fmu import FmuInstance, Port, read_description

        desc = read_description(fmu, component=name)
        self.name, self.h = name, float(step_size)
        for var_name, causality in [(v, "input") for v in inputs] + [(v, "output") for v in outputs]:
            var = desc.variable(var_name, component=name)
            if var.causality != causality or var.type != "Real":
                raise IdentificationError(
                    f"component {name!r}: variable {var_name!r} is {var.type} {var.causality}; identification "
                    f"needs Real {causality}s")
        self.description = desc
        self.inst = FmuInstance(desc, name, parameters=parameters)
        self.in_port = Port("Real", [desc.variables[v] for v in inputs])
        self.out_port = Port("Real", [desc.variables[v] for v in outputs])
        u0 = []
        for v in inputs:
            if v in parameters:
                u0.append(float(_value(parameters[v])))
            else:
                start = desc.variables[v].start
                u0.append(0.0 if start in (None, "") else float(start))
        self.u0 = np.array(u0, float)
        self.runs = 0
        self._alive = False

    def run(self, du: np.ndarray) -> np.ndarray:
        """Outputs ``(n + 1, p)`` read at ``t_0 .. t_n`` with inputs ``u0 + du[k]`` set at ``t_k``; du (n, m)."""
        inst, pin, pout, h = self.inst, self.in_port, self.out_port, self.h
        if self._alive:
            inst.reset()
        inst.setup(0.0)
        self._alive = True
        pin.values[:] = self.u0
        inst.write(pin)
        inst.exit_initialization()
        n = du.shape[0]
        Y = np.empty((n + 1, pout.n))
        inst.read(pout)
        Y[0] = pout.values
        u0 = self.u0
        for k in range(n):
            pin.values[:] = u0 + du[k]
            inst.write(pin)
            inst.step(k * h, h)
            inst.read(pout)
            Y[k + 1] = pout.values
        self.runs += 1
        return Y

    def close(self) -> None:
        try:
            if self._alive:
                self.inst.terminate()
        finally:
            self.inst.free()
            self._alive = False


def _era(G: np.ndarray, tol: float, max_order: int | None):
    """ERA of scaled Markov parameters ``G (p, m, N)`` (``G[..., k]`` = response k + 1 steps after the pulse).

    Returns ``(A, B, C, normalized singular values)``; order = singular values above ``tol`` x the largest.
    The realization is python-control's ``eigensys_realization`` (maintained; scipy has no ERA); only the
    singular values that choose the order are computed here, on the same block Hankel matrix.
    """
    import control

    p, m, N = G.shape
    if not np.any(G):
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), np.zeros(0)
    rows = max(1, min(N // 2, MAX_HANKEL // max(p, 1)))
    cols = max(1, min(N - rows, MAX_HANKEL // max(m, 1)))
    hankel = np.block([[G[:, :, i + j] for j in range(cols)] for i in range(rows)])  # (p rows, m cols)
    s = np.linalg.svd(hankel, compute_uv=False)
    s = s / s[0]
    r = int(np.sum(s > tol))
    if max_order is not None:
        r = min(r, int(max_order))
    YY = np.concatenate([np.zeros((p, m, 1)), G], axis=2)  # YY[..., 0] = D = 0
    sys, _ = control.eigensys_realization(YY, r, m=rows, n=cols)
    return np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), s


def _simulate(A, B, C, du: np.ndarray) -> np.ndarray:
    """Deviations ``(n + 1, p)`` of the read-after-step model for input deviations ``du (n, m)``."""
    n = du.shape[0]
    Y = np.zeros((n + 1, C.shape[0]))
    if A.shape[0] == 0:
        return Y
    x = np.zeros(A.shape[0])
    for k in range(n):
        x = A @ x + B @ du[k]
        Y[k + 1] = C @ x
    return Y


# --------------------------------------------------------------------------------------------- main
def identify_fmu(
    fmu,
    parameters: Mapping | None,
    step_size: float,
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    name: str = "component",
    n_steps: int = 256,
    relative_amplitude: float = 1e-3,
    amplitudes: Mapping[str, float] | None = None,
    amplitude_reductions: int = 4,
    linearity_tol: float = 1e-4,
    fit_tol: float = 1e-3,
    singular_value_tol: float = 1e-8,
    max_order: int | None = None,
) -> Identification:
    """Identify the discrete linear model of ``fmu`` at step ``step_size`` by co-simulating it alone.

    Parameters
    ----------
    fmu : path-like
        The ``.fmu`` file (FMI 2.0 co-simulation).
    parameters : mapping or None
        ``{variable: value or ParameterValue}`` as the SSP resolves them (applied as start values; a value
        given for an input is its operating point).
    step_size : float
        Communication step ``h`` [s].
    inputs, outputs : sequence of str, optional
        Real inputs to excite and Real outputs to record (default: all of the FMU's). Inputs not listed
        stay at their start values, as in a co-simulation that leaves them unconnected.
    name : str
        Component name (error messages, the returned component's name).
    n_steps : int
        Record length of each pulse run [steps]; the realization uses all of them.
    relative_amplitude : float
        Pulse amplitude relative to each input's nominal (or ``|start|``, or 1) [1].
    amplitudes : mapping, optional
        Explicit pulse amplitudes per input [input unit] (override ``relative_amplitude``).
    amplitude_reductions : int
        How many times an amplitude is divided by 10 when an input fails the linearity check.
    linearity_tol : float
        Accepted relative deviation between the two pulse amplitudes (module docstring, step 3).
    fit_tol : float
        Accepted relative error of the model on the validation run (step 5).
    singular_value_tol : float
        Smallest relative Hankel singular value kept (the threshold is at least the measured nonlinearity).
    max_order : int, optional
        Upper bound on the realized order.

    Returns
    -------
    Identification

    Raises
    ------
    IdentificationError
        Non-Real variables, nonlinear or time-varying at every tested amplitude, unstable, or a fit worse
        than ``fit_tol``; the message names the component in one line.
    FmuError
        The FMU cannot be loaded or fails while stepping.
    """
    from fmpy import read_model_description

    from orchestrator.fmu import read_description

    fmu = Path(fmu).resolve()
    h = float(step_size)
    read_description(fmu, component=name)  # FmuError naming the component (missing file, not FMI 2.0 CS, ...)
    md = read_model_description(str(fmu), validate=False)
    inputs = tuple(inputs) if inputs is not None else tuple(
        v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    outputs = tuple(outputs) if outputs is not None else tuple(
        v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    params = _parameter_values(parameters or {})
    settings = (n_steps, relative_amplitude, tuple(sorted((amplitudes or {}).items())), amplitude_reductions,
                linearity_tol, fit_tol, singular_value_tol, max_order)
    key = (_file_digest(fmu), tuple(sorted((k, repr(_value(v))) for k, v in params.items())), h, inputs,
           outputs, settings)
    hit = _CACHE.get(key)
    if hit is not None:
        from dataclasses import replace

        return replace(hit, component=replace(hit.component, name=name))
    if n_steps < 8:
        raise IdentificationError(f"component {name!r}: n_steps = {n_steps}; identification needs at least 8")

    runner = _Runner(fmu, name, params, inputs, outputs, h)
    try:
        result = _identify(runner, md.modelName, fmu, inputs, outputs, n_steps, relative_amplitude,
                           dict(amplitudes or {}), amplitude_reductions, linearity_tol, fit_tol,
                           singular_value_tol, max_order)
    finally:
        runner.close()
    _CACHE[key] = result
    log.info("component %r (%s): %s", name, md.modelName, result.describe())
    return result


def _identify(runner: _Runner, model_name, fmu, inputs, outputs, N, rel_amp, explicit, reductions, lin_tol,
              fit_tol, sv_tol, max_order) -> Identification:
    name, h = runner.name, runner.h
    m, p = len(inputs), len(outputs)
    nominals = _nominals(fmu, fmu.stat().st_mtime_ns)
    a0 = np.empty(m)
    for j, v in enumerate(inputs):
        if v in explicit:
            a0[j] = float(explicit[v])
        else:
            nominal = nominals.get(v)
            scale = abs(float(nominal)) if nominal not in (None, "") else abs(runner.u0[j])
            a0[j] = rel_amp * (scale if scale > 0 else 1.0)
    base = runner.run(np.zeros((2 * N, m)))
    if not np.all(np.isfinite(base)):
        raise IdentificationError(f"component {name!r}: non-finite outputs in the unexcited run")
    level = np.zeros(m, int)
    g_plus = np.zeros((p, m, N))
    dev = np.zeros(m)
    g_minus_diff = np.zeros((m, p))
    pending = list(range(m))
    while pending:
        for j in pending:
            a = a0[j] * 10.0 ** -level[j]
            du = np.zeros((N, m))
            du[0, j] = a
            g_plus[:, j, :] = ((runner.run(du) - base[:N + 1]) / a)[1:].T
            du[0, j], du[1, j] = 0.0, -0.5 * a
            y2 = (runner.run(du) - base[:N + 1]) / (-0.5 * a)
            # Same response one step later: compare g_plus[k] with y2[k + 1]; before the pulse y2 must be 0.
            # RMS over the record, so that a persistent small error (quantization) counts as much as a peak.
            diff = np.sqrt(((g_plus[:, j, :N - 1] - y2[2:].T) ** 2).sum(axis=1) + (y2[:2] ** 2).sum(axis=0))
            g_minus_diff[j] = diff
        pending = []
        scale = np.sqrt((g_plus ** 2).sum(axis=2)) * a0[None, :]    # (p, m) channel RMS at the nominal amplitude
        for j in range(m):
            denom = np.maximum(scale[:, j], 1e-6 * scale.max(axis=1)) if p else scale[:, j]
            denom = np.where(denom > 0, denom, 1.0)   # an output no input moves: nothing to compare
            dev[j] = float(np.max(g_minus_diff[j] * a0[j] / denom)) if p else 0.0
            if not np.isfinite(dev[j]) or dev[j] > lin_tol:
                if level[j] >= reductions:
                    worst = outputs[int(np.argmax(g_minus_diff[j] * a0[j] / denom))] if p else "?"
                    a = a0[j] * 10.0 ** -level[j]
                    raise IdentificationError(
                        f"component {name!r} ({model_name}): not linear time-invariant about its initial "
                        f"operating point: the response of {worst!r} to a pulse on {inputs[j]!r} changes by "
                        f"{100 * dev[j]:.3g} % (RMS) between pulses of {a:+.3g} and {-0.5 * a:+.3g} one step apart "
                        f"(tolerance {100 * lin_tol:g} %, after {reductions} tenfold amplitude reductions)")
                level[j] += 1
                pending.append(j)
    amplitudes = a0 * 10.0 ** -level
    lin_err = float(dev.max()) if m else 0.0

    # Realization on scaled channels: inputs per a0, outputs per their peak deviation.
    scale = _output_scale(g_plus, a0)
    sy = np.where(scale > 0, scale, 1.0)
    G = g_plus * a0[None, :, None] / sy[:, None, None]
    A, Bs, Cs, s = _era(G, max(sv_tol, lin_err), max_order)
    B = Bs / a0[None, :] if A.shape[0] else np.zeros((0, m))
    C = sy[:, None] * Cs if A.shape[0] else np.zeros((p, 0))
    r = A.shape[0]
    if r:
        rho = float(np.abs(np.linalg.eigvals(A)).max())
        if rho > 1.0 + STABILITY_MARGIN:
            raise IdentificationError(
                f"component {name!r} ({model_name}): unstable by itself (identified pole |z| = {rho:.6g} at "
                f"h = {h:g} s); identification by co-simulating it alone needs a stable FMU")

    # Validation: every input at once, random signs, then ring-out over 2 N steps.
    rng = np.random.default_rng(20261214)
    du = np.zeros((2 * N, m))
    k = min(VALIDATION_PULSES, N)
    du[:k] = 0.5 * amplitudes[None, :] * rng.choice([-1.0, 1.0], size=(k, m))
    y_meas = runner.run(du) - base
    y_model = _simulate(A, B, C, du)
    peak = np.abs(y_meas).max(axis=0)
    responding = scale > 0
    err = np.abs(y_meas - y_model).max(axis=0) / np.where(peak > 0, peak, 1.0)
    fit_err = float(err[responding].max()) if np.any(responding) else 0.0
    if not np.isfinite(fit_err) or fit_err > fit_tol:
        worst = outputs[int(np.argmax(np.where(responding, err, -1.0)))]
        raise IdentificationError(
            f"component {name!r} ({model_name}): identified model (order {r}) misses a validation run by "
            f"{fit_err:.2g} at {worst!r} (tolerance {fit_tol:g}): not linear time-invariant across inputs at "
            f"step {h:g} s, or slower than the {N}-step record")
    comp = DiscreteComponent(name, A, B, C, np.zeros((p, m)), tuple(inputs), tuple(outputs))
    return Identification(comp, r, s, fit_err, lin_err, dict(zip(inputs, amplitudes.tolist(), strict=True)),
                          h, N, model_name)


def _output_scale(g_plus: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Largest deviation of each output over all inputs at the nominal amplitudes, shape (p,)."""
    if g_plus.size == 0:
        return np.zeros(g_plus.shape[0])
    return (np.abs(g_plus) * a0[None, :, None]).max(axis=(1, 2))


# ------------------------------------------------------------------------------------ loop builder
@dataclass(frozen=True, eq=False)
class IdentifiedBuilder:
    """``build(parameters, h) -> DiscreteComponent`` of an identified component, for the loop model.

    Holds the identification made at ``step_size`` (so Dask workers need no FMU); another step identifies
    again (cached). Picklable and hashable by its identification key.
    """

    fmu: Path
    name: str
    parameters: tuple  # ((variable, value), ...) as identified
    inputs: tuple
    outputs: tuple
    step_size: float
    identification: Identification = field(repr=False, compare=False)

    def __call__(self, parameters, h):
        if float(h) == self.step_size:
            return self.identification.component
        return identify_fmu(self.fmu, dict(self.parameters), h, inputs=self.inputs, outputs=self.outputs,
                            name=self.name).component

    def _key(self):
        return (str(self.fmu), self.name, self.parameters, self.inputs, self.outputs, self.step_size)

    def __eq__(self, other):
        return isinstance(other, IdentifiedBuilder) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())
