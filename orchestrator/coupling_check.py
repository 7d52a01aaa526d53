"""How far a co-simulation scheme and step are from the physics: FRF and pole errors against the reference.

The co-simulation side is the analytic model of the co-simulation (:func:`orchestrator.linear_providers.
loop_from_system`, which reproduces the co-simulated trajectory to rounding in the linear regime): its
frequency response at the communication step, and its poles as continuous equivalents ``ln(z) / dt``. The
physics side is the sampled-data reference (:mod:`orchestrator.reference`): continuous plant, exact
sampling, hold and delay, none of the co-simulation's coupling code.

System inputs (external forces, base motion, excitations) are defined by the master at its communication
points only, and the master defines how they are applied: Jacobi holds ``q(t_n)`` over
``[t_n, t_{n+1})``, Gauss-Seidel ``q(t_{n+1})`` (it sets the system inputs of ``t_{n+1}`` before the
components step). That is a property of the experiment signal, not coupling error, so the reference is
built with the system inputs *held over the macro step* ``h`` being checked, at the value the declared
scheme applies (:meth:`~orchestrator.reference.SampledDataLoop.held`: the factor
``(1 - e^{-jwh}) / (jwh)`` on their continuous path, the held input in the sampled feedback, and
``e^{jwh}`` on every path for Gauss-Seidel). Likewise the co-simulation's outputs exist at the
communication points only, so the reference's FRF is that of the physical outputs *sampled at the
communication points* (:func:`~orchestrator.reference.sampled_data.record_response`: the fundamental of
``z(t_n)``, which holds the aliases that fold onto ``w`` at that sampling), with a pass-through output read
after its FMU's step (the controller's ``ch_k.v``) recorded one step late as the master records it
(:func:`record_lags`). What is left in the comparison is the coupling of the components with one another:
a system of one FMU that integrates exactly shows no error at all.

Per channel (system input -> system output, where the reference has a path): the largest ``|dB|`` and
``|deg|`` error of ``H_cosim / H_ref`` over a log grid from ``fmin`` to ``fmax`` (refined around the
reference's lightly damped poles, where a small pole shift makes the largest error), and where it peaks.
Poles: every complex reference pole with natural frequency in ``[fmin, fmax]`` is paired with a co-simulation
pole (minimum-cost assignment on the relative distance in the s-plane); the shift is reported as the relative
change of natural frequency and the change of damping ratio. A configuration *passes* when every channel is
within ``tolerance_db`` and ``tolerance_deg`` and every paired pole within ``pole_rel`` and ``pole_zeta``.

An unstable reference loop (a growing pole, ``zeta < 0``: e.g. examples/hmbtr_fe's third bending mode under
its 5 kHz controller) has no steady state, so its "FRF" is the formal transfer function evaluated on the
unit circle (both sides compute it the same way, from the same kind of lifted / periodic model). The check
then means the same thing mathematically, and the *pole shifts* are what it says about the physics: the
growing pole's frequency and (negative) damping ratio reproduced within the tolerances. The criterion is
unchanged; the report flags the case (``reference_stable``, ``reference_growing_poles``, ``cosim_stable``
and a ``note``) so that a pass is never read as a stable loop.
"""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from fmus.errors import RotorcosimError
from fmus.rotor._threads import single_thread_blas
from orchestrator.reference import (
    continuous_inputs,
    continuous_poles,
    record_response,
    reference_from_system,
    spectral_radius,
)

#: Step divisors tried by :func:`largest_passing_step` (h = Ts / N).
DIVISORS = (1, 2, 4, 5, 8, 10, 16, 20)
SCHEMES = ("jacobi", "gauss_seidel")


class CouplingCheckError(RotorcosimError):
    """The coupling error cannot be computed for this system, step or scheme."""


@dataclass(frozen=True)
class Tolerances:
    db: float = 0.5
    deg: float = 3.0
    pole_rel: float = 0.01
    pole_zeta: float = 0.002
    fmin: float = 5.0
    fmax: float = 1000.0


@dataclass(frozen=True)
class ChannelError:
    input: str
    output: str
    worst_db: float
    worst_db_hz: float
    worst_deg: float
    worst_deg_hz: float
    passed: bool


@dataclass(frozen=True)
class PoleShift:
    reference_hz: float
    reference_zeta: float
    cosim_hz: float
    cosim_zeta: float
    rel_frequency_shift: float
    zeta_change: float
    passed: bool


@dataclass(frozen=True)
class CouplingReport:
    """Result of one scheme and step (module docstring); ``error_db`` / ``error_deg`` are (n_f, n_ch)."""

    algorithm: str
    step_size: float
    sample_period: float | None
    frequency_hz: np.ndarray
    channels: tuple[ChannelError, ...]
    poles: tuple[PoleShift, ...]
    reference_spectral_radius: float | None  # per controller period
    cosim_spectral_radius: float  # per controller period (per step without a controller)
    tolerances: Tolerances
    error_db: np.ndarray = field(repr=False)
    error_deg: np.ndarray = field(repr=False)
    held_inputs: tuple[str, ...] = ()  # continuous system inputs, held over the step in the reference
    digital_inputs: tuple[str, ...] = ()  # system inputs only the controller samples
    lagged_outputs: tuple[str, ...] = ()  # pass-through outputs recorded one step late (record_lags)
    identified: dict = field(default_factory=dict)  # components identified by co-simulation (no provider)
    growing: tuple[tuple[float, float], ...] = ()  # reference poles growing: (frequency [Hz], zeta < 0)
    cosim_growing: int = 0  # number of growing co-simulation poles

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.channels) and all(p.passed for p in self.poles)

    @property
    def stability_note(self) -> str:
        """For an unstable reference: what the comparison means then (module docstring), else ``""``."""
        if not self.growing:
            return ""
        poles = ", ".join(f"{f:.1f} Hz (zeta {z:+.4f})" for f, z in self.growing)
        return (f"the reference loop is UNSTABLE (growing poles {poles}; co-simulation: "
                f"{'unstable' if self.cosim_growing else 'STABLE'}): no steady state exists, so the FRFs compared "
                "are the formal transfer functions on the unit circle; the pole shifts are the physical check")

    def to_dict(self) -> dict:
        return {
            "algorithm": self.algorithm,
            "step_size": self.step_size,
            "sample_period": self.sample_period,
            "passed": self.passed,
            "system_inputs": {
                "treatment": "held over the macro step",
                "hold_s": self.step_size,
                "value_held": ("q(t_{n+1}) over [t_n, t_n + h)" if input_value_at(self.algorithm) == "end"
                               else "q(t_n) over [t_n, t_n + h)"),
                "why": "the master defines a system input at its communication points and holds it over the "
                       "step; the reference applies the same held input to the continuous plant",
                "held": list(self.held_inputs),
                "digital": list(self.digital_inputs),
            },
            "system_outputs": {
                "treatment": "sampled at the communication points, as the master records them",
                "recorded_one_step_late": list(self.lagged_outputs),
            },
            "identified_components": dict(self.identified),
            "note": "; ".join(n for n in (
                (f"components {', '.join(sorted(self.identified))} have no linear provider: the co-simulation "
                 "side uses a model identified by co-simulating them, so the errors include that "
                 "identification's error, not only the coupling's") if self.identified else "",
                self.stability_note) if n),
            "reference_stable": not self.growing,
            "reference_growing_poles": [{"frequency_hz": f, "zeta": z} for f, z in self.growing],
            "cosim_stable": not self.cosim_growing,
            "reference_spectral_radius": self.reference_spectral_radius,
            "cosim_spectral_radius": self.cosim_spectral_radius,
            "channels": [asdict(c) for c in self.channels],
            "poles": [asdict(p) for p in self.poles],
            "worst_db": max((c.worst_db for c in self.channels), default=0.0),
            "worst_deg": max((c.worst_deg for c in self.channels), default=0.0),
            "worst_pole_rel_shift": max((p.rel_frequency_shift for p in self.poles), default=0.0),
            "worst_pole_zeta_change": max((abs(p.zeta_change) for p in self.poles), default=0.0),
        }


def frequency_grid(reference_poles: np.ndarray, fmin: float, fmax: float, points: int = 400) -> np.ndarray:
    """Log grid from ``fmin`` to ``fmax`` [Hz] plus points across each lightly damped reference resonance
    (``f_n (1 + k zeta)``, ``k`` in -3..3), where the FRF error of a shifted pole is largest."""
    f = np.geomspace(fmin, fmax, points)
    extra = []
    for s in reference_poles:
        wn = abs(s)
        if s.imag <= 0 or wn == 0:
            continue
        zeta = -s.real / wn
        fn = wn / (2 * np.pi)
        if abs(zeta) < 0.2 and fmin <= fn <= fmax:  # a growing pole (zeta < 0) is as narrow as a decaying one
            extra.extend(fn * (1 + k * max(abs(zeta), 1e-4)) for k in np.linspace(-3, 3, 25))
    f = np.unique(np.concatenate([f, np.clip(extra, fmin, fmax)])) if extra else f
    return f


def _db_deg(ratio: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return 20 * np.log10(np.abs(ratio)), np.degrees(np.angle(ratio))


def cosim_model(system, step_size: float, algorithm: str):
    """The analytic model of the co-simulation at ``step_size`` [s] with ``algorithm``: ``(ss, poles,
    identified)``, the N-periodic system of the co-simulation (:class:`orchestrator.linear_system.
    PeriodicSystem`), its poles as macro-step eigenvalues (``dt = h``) and ``{component: summary}`` of the
    components that have no linear provider and were identified by co-simulation (the comparison then
    includes that identification's error, not only the coupling's)."""
    from orchestrator.linear_providers import loop_from_system

    try:
        loop = loop_from_system(system, step_size=step_size, algorithm=algorithm)
        identified = {c.name: c.metadata["identified"] for c in loop.components
                      if "identified" in (c.metadata or {})}
        return loop.periodic_system(), loop.poles(), identified
    except RotorcosimError as exc:
        raise CouplingCheckError(f"no analytic model of the co-simulation at h = {step_size:g} s "
                                 f"({algorithm}): {exc}") from None


def periodic_frf(ps, frequency_hz) -> np.ndarray:
    """Fundamental harmonic of the h-rate record of an N-periodic system for ``e_n = E e^{j w n h}``.

    The steady state is ``z_n = Z_{n mod N} e^{j w n h}`` with ``Z_{j+1} = r (A_j Z_j + B_j E)``,
    ``r = e^{-j w h}``, ``Z_N = Z_0``; the record's component at ``w`` is the phase average
    ``(1/N) sum_j (C_j Z_j + D_j) E``. This equals the FRF of ``PeriodicSystem.averaged()`` but costs one
    ``(nz, nz)`` solve per frequency instead of one of size ``N nz``. Returns (n_f, n_out, n_in).
    """
    phases = ps.phases
    N = len(phases)
    nz, ne = phases[0][1].shape
    r = np.exp(-1j * 2 * np.pi * np.asarray(frequency_hz, float) * ps.dt)  # (n_f,)
    # Frequency-independent products: Pi_j = A_{j-1} ... A_0, R_i = A_{N-1} ... A_{i+1} B_i and the output
    # terms G_j = C_j Pi_j, T_{j,i} = C_j A_{j-1} ... A_{i+1} B_i (i < j), so that Z_j = r^j Pi_j Z_0 +
    # sum_{i<j} r^{j-i} A_{j-1}..A_{i+1} B_i and Z_0 = (I - r^N Pi_N)^-1 sum_i r^{N-i} R_i.
    Pi = [np.eye(nz)]
    for A, _, _, _ in phases:
        Pi.append(A @ Pi[-1])
    G = [C @ Pi[j] for j, (_, _, C, _) in enumerate(phases)]
    chains = [np.asarray(B, float) for _, B, _, _ in phases]  # A_{j-1}..A_{i+1} B_i for the current j
    acc_T = np.zeros((len(r), phases[0][2].shape[0], ne), dtype=complex)
    for j in range(N):
        C = phases[j][2]
        for i in range(j):
            acc_T += r[:, None, None] ** (j - i) * (C @ chains[i])[None]
        A = phases[j][0]
        chains = [A @ ch if i < j else ch for i, ch in enumerate(chains)]
    # now chains[i] = A_{N-1} .. A_{i+1} B_i = R_i
    rhs = sum(r[:, None, None] ** (N - i) * chains[i][None] for i in range(N))
    Z0 = np.linalg.solve(np.eye(nz)[None] - r[:, None, None] ** N * Pi[N][None], rhs)
    out = acc_T + sum(r[:, None, None] ** j * (G[j][None] @ Z0) for j in range(N))
    out = out + sum(D for _, _, _, D in phases)[None]
    return out / N


def _cosim_frf(ps, frequency_hz):
    return periodic_frf(ps, frequency_hz), list(ps.inputs), list(ps.outputs)


def _pole_shifts(ref_s: np.ndarray, cos_s: np.ndarray, tol: Tolerances) -> tuple[PoleShift, ...]:
    # Complex poles only (a real pole whose rounding left a tiny imaginary part has no damping to compare).
    targets = [s for s in ref_s if s.imag > 1e-6 * abs(s) and tol.fmin <= abs(s) / (2 * np.pi) <= tol.fmax]
    if not targets:
        return ()
    cands = cos_s[np.isfinite(cos_s)]
    cost = np.array([[abs(c - r) / abs(r) for c in cands] for r in targets])
    rows, cols = linear_sum_assignment(cost)
    out = []
    for i, j in zip(rows, cols, strict=True):
        r, c = targets[i], cands[j]
        wr, wc = abs(r), abs(c)
        zr, zc = -r.real / wr, -c.real / wc
        rel = abs(wc - wr) / wr
        dz = zc - zr
        out.append(PoleShift(float(wr / (2 * np.pi)), float(zr), float(wc / (2 * np.pi)), float(zc), float(rel),
                             float(dz), bool(rel <= tol.pole_rel and abs(dz) <= tol.pole_zeta)))
    return tuple(sorted(out, key=lambda p: p.reference_hz))


def check_coupling(system, *, step_size: float, algorithm: str, tolerances: Tolerances = Tolerances(),
                   reference=None, points: int = 400) -> CouplingReport:
    """FRF errors and pole shifts of the co-simulation of ``system`` at ``step_size`` [s] with
    ``algorithm`` against its sampled-data reference (module docstring).

    ``reference`` (a :class:`~orchestrator.reference.SampledDataLoop`) may be passed to reuse one across
    steps. Raises :class:`CouplingCheckError` (or the reference's
    :class:`~orchestrator.reference.NoLinearModelError`) when either model cannot be built.
    """
    # Hundreds of small dense solves (one per frequency): single-threaded BLAS; two threads synchronizing on
    # every small call are many times slower on a loaded machine (fmus/rotor/_threads.py).
    with single_thread_blas():
        return _check_coupling(system, step_size, algorithm, tolerances, reference, points)


def _check_coupling(system, step_size, algorithm, tolerances, reference, points) -> CouplingReport:
    algorithm = algorithm.replace("-", "_")
    ref = reference if reference is not None else reference_from_system(system)
    Ts = ref.sample_period
    check_step(step_size, ref)
    # The system inputs as the master applies them (module docstring): Gauss-Seidel sets those of t_{n+1}
    # before the components step, Jacobi hands over those of t_n.
    ref = ref.held(step_size, value_at=input_value_at(algorithm))
    lags = record_lags(system, ref, algorithm)
    ref_s = continuous_poles(ref)
    f = frequency_grid(ref_s, tolerances.fmin, tolerances.fmax, points)
    H_ref = record_response(ref, f, output_lag=[lags.get(z, 0) for z in ref.plant.outputs])
    ss, zc, identified = cosim_model(system, step_size, algorithm)
    H_cos, cin, cout = _cosim_frf(ss, f)
    channels, err_db, err_deg = [], [], []
    scale = np.abs(H_ref).max(axis=0)  # (n_z, n_q)
    row = scale.max(axis=1)  # each output's largest channel
    for j, q in enumerate(ref.plant.inputs):
        for i, z in enumerate(ref.plant.outputs):
            href = H_ref[:, i, j]
            # No path in the linear reference (e.g. speed at constant speed), or only rounding: 180 dB below
            # the output's largest channel (e.g. x -> y at standstill, 1e-13 through the matrix algebra).
            if scale[i, j] <= 1e-9 * max(row[i], 1e-300) or q not in cin or z not in cout:
                continue
            hc = H_cos[:, cout.index(z), cin.index(q)]
            with np.errstate(divide="ignore", invalid="ignore"):
                db, deg = _db_deg(hc / href)
            kd, kg = int(np.nanargmax(np.abs(db))), int(np.nanargmax(np.abs(deg)))
            wdb, wdeg = float(abs(db[kd])), float(abs(deg[kg]))
            channels.append(ChannelError(q, z, wdb, float(f[kd]), wdeg, float(f[kg]),
                                         bool(wdb <= tolerances.db and wdeg <= tolerances.deg)))
            err_db.append(db)
            err_deg.append(deg)
    zc = zc[np.abs(zc) > 1e-9]
    cos_s = np.log(zc.astype(complex)) / ss.dt  # ss: the periodic system, dt = h
    shifts = _pole_shifts(ref_s, cos_s, tolerances)
    held = continuous_inputs(ref)
    growing = tuple((float(abs(s) / (2 * np.pi)), float(-s.real / abs(s))) for s in ref_s
                    if _grows(s, ref_s) and s.imag >= 0)
    return CouplingReport(
        algorithm, float(step_size), Ts, f, tuple(channels), shifts,
        spectral_radius(ref) if Ts else None, _radius_per_period(zc, step_size, Ts), tolerances,
        np.array(err_db).T if err_db else np.zeros((len(f), 0)),
        np.array(err_deg).T if err_deg else np.zeros((len(f), 0)),
        held, tuple(q for j, q in enumerate(ref.plant.inputs) if q not in held and np.any(ref.plant.Drq[:, j])),
        tuple(z for z in ref.plant.outputs if lags.get(z)), identified, growing,
        int(sum(_grows(s, cos_s) for s in cos_s)))


def _grows(s: complex, all_s: np.ndarray) -> bool:
    """A growing pole: ``Re s`` above rounding (1e-9 of the largest pole magnitude; a free rotor's rigid-body
    poles at ``s = 0`` come out at +-1e-12)."""
    return bool(s.real > 1e-9 * max(np.abs(all_s[np.isfinite(all_s)]).max(initial=1.0), 1.0))


def input_value_at(algorithm: str) -> str:
    """Which value of a system input the master hands the components over a step: ``"end"``
    (``q(t_{n+1})``) for Gauss-Seidel, ``"start"`` (``q(t_n)``) for Jacobi (:meth:`orchestrator.master.
    Master.step`)."""
    return "end" if algorithm.replace("-", "_") == "gauss_seidel" else "start"


def record_lags(system, reference, algorithm: str) -> dict[str, int]:
    """System outputs recorded one step late: the controller's pass-through outputs ``ch_k.v``.

    The record at ``t_{n+1}`` is read after the controller's step and shows ``k_s ch_k.y`` as set before
    that step: the value of ``t_n`` with Jacobi, and with Gauss-Seidel unless the component driving
    ``ch_k.y`` steps before the controller (it then already shows ``t_{n+1}``). Returns ``{output: 1}``.
    """
    ctrls = tuple(reference.metadata.get("controllers", ()))
    if not ctrls:
        return {}
    from orchestrator.master import execution_order

    order = list(execution_order(system)) if algorithm.replace("-", "_") == "gauss_seidel" else None
    drivers = {(link.end_element, link.end_connector): link.start_element for link in system.links
               if link.end_element in ctrls}
    lags = {}
    for link in system.links:
        ctrl = link.start_element
        if ctrl not in ctrls or link.end_element is not None or not link.start_connector.endswith(".v"):
            continue
        src = drivers.get((ctrl, link.start_connector[:-2] + ".y"), ctrl)
        ahead = order is not None and (src is None or (src in order and order.index(src) < order.index(ctrl)))
        if not ahead:
            lags[link.end_connector] = 1
    return lags


def _radius_per_period(z: np.ndarray, h: float, Ts: float | None) -> float:
    """Spectral radius of macro-step eigenvalues ``z``, over one controller period (``|z|^(Ts/h)``: the
    reference's lifted radius is per period) or per step without a controller."""
    if not len(z):
        return 0.0
    rho = float(np.abs(z).max())
    return rho ** (Ts / h) if Ts else rho


def check_step(step_size: float, reference) -> None:
    """Refuse a step that is not ``Ts / N`` and a controller delay longer than its period."""
    if not np.isfinite(step_size) or step_size <= 0:
        raise CouplingCheckError(f"step {step_size!r} s must be a finite number > 0")
    Ts = reference.sample_period
    if Ts is None:
        return
    n = Ts / step_size
    if abs(n - round(n)) > 1e-9 * max(n, 1.0) or round(n) < 1:
        raise CouplingCheckError(f"step {step_size:g} s does not divide the controller period Ts = {Ts:g} s; "
                                 f"use h = Ts / N with an integer N (e.g. {Ts / max(1, round(n)):g} s)")
    delay = reference.controller.delay
    if delay > Ts * (1 + 1e-9):
        raise CouplingCheckError(
            f"controller {reference.metadata.get('controller', '')!r}: computation delay "
            f"{delay:g} s (computation_delay * Ts + extra_delay) is longer than the period Ts = {Ts:g} s; "
            "a controller that computes longer than its period is not a fixed-rate controller: "
            "lower extra_delay or computation_delay")


def candidate_steps(reference, declared: float | None, divisors=DIVISORS) -> list[float]:
    """``Ts / N`` for ``N`` in ``divisors`` (or the declared step / N without a controller), largest first."""
    base = reference.sample_period or declared
    if base is None:
        raise CouplingCheckError("no controller period and no declared step to derive candidate steps from")
    if any(int(n) != n or n < 1 for n in divisors):
        raise CouplingCheckError(f"step divisors must be integers >= 1, got {list(divisors)}")
    return [base / n for n in sorted(set(int(n) for n in divisors))]


def largest_passing_step(system, algorithm: str, *, tolerances: Tolerances = Tolerances(), reference=None,
                         declared: float | None = None, points: int = 400, divisors=DIVISORS) -> dict:
    """The largest ``h = Ts / N`` (``N`` in ``divisors``, default :data:`DIVISORS`) at which ``algorithm``
    passes.

    Returns ``{"step_size": h or None, "tried": [{"step_size", "passed", "worst_db", "worst_deg", ...}]}``;
    steps whose analytic model cannot be built are listed with their ``error``.
    """
    ref = reference if reference is not None else reference_from_system(system)
    tried, best = [], None
    for h in candidate_steps(ref, declared, divisors):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rep = check_coupling(system, step_size=h, algorithm=algorithm, tolerances=tolerances,
                                     reference=ref, points=points)
        except CouplingCheckError as exc:
            tried.append({"step_size": h, "passed": False, "error": str(exc)})
            continue
        d = rep.to_dict()
        tried.append({k: d[k] for k in ("step_size", "passed", "worst_db", "worst_deg", "worst_pole_rel_shift",
                                        "worst_pole_zeta_change", "cosim_spectral_radius")})
        if rep.passed:
            best = h
            break  # candidates are in decreasing step order
    return {"algorithm": algorithm, "step_size": best, "tried": tried}
