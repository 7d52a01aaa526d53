"""The analytic linear model of a co-simulated loop, with the coupling delays of the master.

Each component contributes a discrete-time linear model at the communication step ``h`` in *FMU
read-after-step form*: if ``u_k`` are the inputs set before the step from ``t_k`` to ``t_{k+1}``, then ::

    x_{k+1} = A x_k + B u_k
    y_{k+1} = C x_{k+1} + D u_k          (the outputs the master reads after that step)

The Jacobi master (see ``docs/master.md``) reads every output at ``t_k``, sets every input from them, then
steps every component. With ``w_k = u_{k-1}`` (kept only for components whose ``D`` is non-zero) the whole
loop is the single discrete state space ::

    z = [x_1..x_n, w_1..w_m]
    y_k  = Cz z_k                         (component outputs read at t_k)
    u_k  = P y_k + E e_k                  (connections with their linear factors; e = system inputs)
    z_{k+1} = (Az + Bz P Cz) z_k + Bz E e_k
    s_k  = Q y_k = Q Cz z_k               (system outputs recorded at t_k)

so the co-simulated trajectory and this model must agree to rounding: any difference is a bug in one of
them, not a modelling error.

Periodic components. A sampled component stepped at ``h = Ts / N`` (the controller, sampling every N-th
macro step) is *N-periodic*: its matrices depend on the phase ``j = n mod N`` of the step from ``t_n``
(:attr:`DiscreteComponent.phases`). The loop is then the periodic system
``z_{n+1} = A_j z_n + B_j e_n``, ``s_n = C_j z_n + D_j e_n`` (:class:`PeriodicSystem`, phase 0 at the
start time). Its response to ``e_n = exp(i w n h)`` is ``exp(i w n h) q_{n mod N}`` in steady state: a
fundamental at ``w`` plus aliases at ``w + 2 pi m / Ts``. The FRF this module returns is the
**fundamental harmonic of the h-rate record**, ``mean_j q_j`` -- what a stepped sine identified from the
co-simulation's records at the macro step measures. It is exactly the FRF of the time-invariant average of
the N phase-shifted copies of the system, realized with N state slots (slot j holds the copy about to take
a phase-j step): :meth:`PeriodicSystem.averaged`, a plain discrete state space at ``dt = h`` that the
FRF code below evaluates unchanged. Poles are those of the lifted map over one period (the monodromy
``A_{N-1} ... A_0``, at ``Ts``), given at the macro step as principal N-th roots
(:meth:`PeriodicSystem.poles`; frequencies within +-1/(2 Ts)). With N = 1 all of this is the plain LTI
model. Connection offsets shift the operating point only and are ignored here (they do
not change an FRF); :func:`interconnect_jacobi` says so by refusing them unless ``ignore_offsets=True``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from orchestrator.errors import WiringError


@dataclass(frozen=True)
class DiscreteComponent:
    """One component's linear model at the communication step, in read-after-step form.

    Attributes
    ----------
    name : str
        Component name as in the SSP.
    A, B, C, D : ndarray
        ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)`` matrices (module docstring).
    inputs, outputs : tuple of str
        Variable names, in the order of the columns of B / rows of C.
    phases : tuple of (A, B, C, D), optional
        For an N-periodic component (a sampled controller at ``h = Ts / N``): the matrices of the step of
        phase ``j = n mod N``, ``j = 0..N-1`` (``A, B, C, D`` above are phase 0). Empty: time-invariant.
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    phases: tuple = ()

    @property
    def period(self) -> int:
        """Number of macro steps after which the matrices repeat (1: time-invariant)."""
        return max(len(self.phases), 1)

    def phase(self, j: int):
        """``(A, B, C, D)`` of the step of phase ``j`` (any integer, taken modulo the period)."""
        if not self.phases:
            return self.A, self.B, self.C, self.D
        return self.phases[j % len(self.phases)]


@dataclass(frozen=True)
class LinearConnection:
    """``dst = factor * src + offset`` between two component variables (offset ignored by FRFs)."""

    src: tuple[str, str]
    dst: tuple[str, str]
    factor: float = 1.0
    offset: float = 0.0


def _blocks(components, connections, system_inputs, system_outputs, ignore_offsets):
    """Stacked component matrices and the interconnection maps ``u = P y + E e``, ``s = Q y``."""
    comp = {c.name: c for c in components}
    x_off, w_off, y_off, u_off = {}, {}, {}, {}
    nx = ny = nu = 0
    for c in components:
        x_off[c.name], y_off[c.name], u_off[c.name] = nx, ny, nu
        nx, ny, nu = nx + c.A.shape[0], ny + len(c.outputs), nu + len(c.inputs)
    nw = 0
    for c in components:
        if any(np.any(c.phase(j)[3]) for j in range(c.period)):
            w_off[c.name] = nx + nw
            nw += len(c.inputs)
    nz = nx + nw
    period = int(np.lcm.reduce([c.period for c in components])) if components else 1

    def out_index(ref):
        name, var = ref
        if name not in comp:
            raise WiringError(f"linear model: no component {name!r}")
        try:
            return y_off[name] + comp[name].outputs.index(var)
        except ValueError:
            raise WiringError(f"linear model: component {name!r} has no output {var!r}") from None

    def in_index(ref):
        name, var = ref
        if name not in comp:
            raise WiringError(f"linear model: no component {name!r}")
        try:
            return u_off[name] + comp[name].inputs.index(var)
        except ValueError:
            raise WiringError(f"linear model: component {name!r} has no input {var!r}") from None

    def stacked(j):
        Az, Bz, Cz = np.zeros((nz, nz)), np.zeros((nz, nu)), np.zeros((ny, nz))
        for c in components:
            A, B, C, D = c.phase(j)
            xs = slice(x_off[c.name], x_off[c.name] + c.A.shape[0])
            us = slice(u_off[c.name], u_off[c.name] + len(c.inputs))
            ys = slice(y_off[c.name], y_off[c.name] + len(c.outputs))
            Az[xs, xs] = A
            Bz[xs, us] = B
            Cz[ys, xs] = C
            if c.name in w_off:
                ws = slice(w_off[c.name], w_off[c.name] + len(c.inputs))
                Bz[ws, us] = np.eye(len(c.inputs))
                Cz[ys, ws] = D
        return Az, Bz, Cz

    phases = [stacked(j) for j in range(period)]
    Az, Bz, Cz = phases[0]

    P = np.zeros((nu, ny))
    for conn in connections:
        if conn.offset and not ignore_offsets:
            raise WiringError(f"linear model: connection {conn.src} -> {conn.dst} has an offset; "
                              "pass ignore_offsets=True for FRF work")
        P[in_index(conn.dst), out_index(conn.src)] += conn.factor
    names_in = list(system_inputs)
    E = np.zeros((nu, len(names_in)))
    for j, name in enumerate(names_in):
        for ref, factor in system_inputs[name]:
            E[in_index(ref), j] += factor
    names_out = list(system_outputs)
    Q = np.zeros((len(names_out), ny))
    for i, name in enumerate(names_out):
        ref, factor = system_outputs[name]
        Q[i, out_index(ref)] += factor

    return dict(Az=Az, Bz=Bz, Cz=Cz, P=P, E=E, Q=Q, names_in=names_in, names_out=names_out,
                x_off=x_off, w_off=w_off, y_off=y_off, u_off=u_off, nz=nz, comp=comp, phases=phases,
                period=period)


@dataclass(frozen=True)
class PeriodicSystem:
    """``z_{n+1} = A_j z_n + B_j e_n``, ``s_n = C_j z_n + D_j e_n`` with ``j = n mod N`` (module docstring).

    Attributes
    ----------
    phases : tuple of (A, B, C, D)
        ``N`` tuples of ``(nz, nz)``, ``(nz, ne)``, ``(ns, nz)``, ``(ns, ne)`` arrays.
    dt : float
        Macro step ``h`` [s].
    inputs, outputs : tuple of str
        System input / output names.
    """

    phases: tuple
    dt: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    @property
    def period(self) -> int:
        return len(self.phases)

    def averaged(self) -> control.StateSpace:
        """The time-invariant average of the N phase-shifted copies, at ``dt = h``: its FRF is the
        fundamental harmonic of the h-rate record (module docstring). N = 1: the system itself."""
        N = self.period
        if N == 1:
            A, B, C, D = self.phases[0]
            return control.ss(A, B, C, D, self.dt, inputs=list(self.inputs), outputs=list(self.outputs))
        nz, ne = self.phases[0][1].shape
        ns = self.phases[0][2].shape[0]
        A, B = np.zeros((N * nz, N * nz)), np.zeros((N * nz, ne))
        C, D = np.zeros((ns, N * nz)), np.zeros((ns, ne))
        for j, (Aj, Bj, Cj, Dj) in enumerate(self.phases):
            nxt = (j + 1) % N  # the copy in slot j takes a phase-j step and moves to slot j + 1
            A[nxt * nz:(nxt + 1) * nz, j * nz:(j + 1) * nz] = Aj
            B[nxt * nz:(nxt + 1) * nz] = Bj
            C[:, j * nz:(j + 1) * nz] = Cj / N
            D += Dj / N
        ss = control.ss(A, B, C, D, self.dt, inputs=list(self.inputs), outputs=list(self.outputs))
        ss.periodic = self  # frequency_response() evaluates it from the lifted map, N times smaller
        return ss

    def frequency_response(self, frequency_hz, *, direct: bool = False) -> np.ndarray:
        """Fundamental-harmonic FRF (n_f, n_out, n_in), from the lifted map (equal to the FRF of
        :meth:`averaged`, at the cost of the period's state dimension, not N times it).

        ``direct=True`` solves the resolvent of ``M`` by LAPACK at every frequency instead of through its
        :class:`Resolvent` decomposition (the reference for tests and benchmarks; same values to ~1e-12).

        With ``z = exp(i w h)`` the steady state is ``z_n = z^n p_{n mod N}``, ``z p_{j+1} = A_j p_j + B_j``,
        so ``p_0 = (z^N I - M)^-1 sum_j z^j M_{N<-j+1} B_j`` (``M`` the monodromy) and
        ``H = mean_j (C_j p_j + D_j)`` with ``p_j`` expanded back onto ``p_0``: small per-phase matrices
        and one resolvent of ``M`` per frequency (:class:`Resolvent`: diagonalized apart from the nilpotent
        block of the delay registers).
        """
        N = self.period
        z = np.exp(1j * 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float)) * self.dt)
        nz = self.phases[0][0].shape[0]
        # Phi[j] = A_{j-1} ... A_0 (Phi[0] = I); K_j = C_j Phi[j]; L[j][i] = C_j A_{j-1}..A_{i+1} B_i.
        Phi = [np.eye(nz)]
        for A, _, _, _ in self.phases:
            Phi.append(A @ Phi[-1])
        M = Phi[N]
        tail = [None] * N  # tail[j] = A_{N-1} ... A_{j+1} B_j
        acc = np.eye(nz)
        for j in range(N - 1, -1, -1):
            tail[j] = acc @ self.phases[j][1]
            acc = acc @ self.phases[j][0]
        K = [self.phases[j][2] @ Phi[j] for j in range(N)]
        # d(z) = mean_j [D_j + sum_{i<j} z^-(j-i) C_j A_{j-1}..A_{i+1} B_i]
        d = np.zeros((len(z), *self.phases[0][3].shape), dtype=complex)
        for j in range(N):
            d += self.phases[j][3]
            prod = np.eye(nz)
            for i in range(j - 1, -1, -1):
                d += (z ** -(j - i))[:, None, None] * (self.phases[j][2] @ prod @ self.phases[i][1])
                prod = prod @ self.phases[i][0]
        d /= N
        zs = [z ** -j for j in range(N)]
        zb = [z ** j for j in range(N)]
        # Balance first (M = S Mb S^-1, S diagonal): the rotor's states span many orders of magnitude and
        # a resolvent in an unbalanced basis loses digits.
        from scipy.linalg import matrix_balance

        M, (scale, _) = matrix_balance(M, permute=False, separate=True)
        K = [k * scale[None, :] for k in K]
        tail = [t / scale[:, None] for t in tail]
        res = Resolvent(M, direct=direct)
        KW = [k @ res.W for k in K]
        WT = [res.Winv @ t for t in tail]
        cv = sum(zs[j][:, None, None] * KW[j][None] for j in range(N)) / N
        wb = sum(zb[j][:, None, None] * WT[j][None] for j in range(N))
        H = res.apply(z ** N, cv, wb) + d
        if not direct:
            # The decomposition against the direct solve at three lines (cheap at the period's state size);
            # should it ever lose digits (an ill-conditioned decoupling), solve directly.
            probe = np.unique(np.linspace(0, len(z) - 1, 3).astype(int))
            exact = Resolvent(M, direct=True)
            ref = exact.apply(z[probe] ** N, cv[probe] @ res.Winv, res.W @ wb[probe]) + d[probe]
            if np.abs(H[probe] - ref).max() > 1e-7 * max(np.abs(ref).max(), 1e-300):
                return self.frequency_response(frequency_hz, direct=True)
        return H

    def monodromy(self) -> np.ndarray:
        """``A_{N-1} ... A_1 A_0``: the state map over one period ``N h`` from phase 0."""
        M = np.eye(self.phases[0][0].shape[0])
        for A, _, _, _ in self.phases:
            M = A @ M
        return M

    def poles(self) -> np.ndarray:
        """Closed-loop poles as macro-step eigenvalues: principal N-th roots of the monodromy's."""
        mu = np.linalg.eigvals(self.monodromy())
        if self.period == 1:
            return mu
        return np.abs(mu) ** (1.0 / self.period) * np.exp(1j * np.angle(mu) / self.period)

    def simulate(self, U: np.ndarray) -> np.ndarray:
        """Outputs ``(ns, n)`` for inputs ``U`` ``(ne, n)`` from rest, step 0 of phase 0."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        z = np.zeros(self.phases[0][0].shape[0])
        out = np.empty((self.phases[0][2].shape[0], U.shape[1]))
        for n in range(U.shape[1]):
            A, B, C, D = self.phases[n % self.period]
            out[:, n] = C @ z + D @ U[:, n]
            z = A @ z + B @ U[:, n]
        return out


def interconnect_jacobi(
    components: list[DiscreteComponent],
    connections: list[LinearConnection],
    *,
    system_inputs: dict[str, list[tuple[tuple[str, str], float]]],
    system_outputs: dict[str, tuple[tuple[str, str], float]],
    step_size: float,
    ignore_offsets: bool = False,
    periodic: bool = False,
) -> control.StateSpace | PeriodicSystem:
    """Assemble the closed loop as one discrete state space with the Jacobi master's delays.

    Parameters
    ----------
    components : list of DiscreteComponent
    connections : list of LinearConnection
        Component-to-component connections.
    system_inputs : dict
        System input name -> list of ``((component, variable), factor)`` it drives.
    system_outputs : dict
        System output name -> ``((component, variable), factor)`` it reads.
    step_size : float
        Communication step ``h`` [s]; the result has ``dt = h``.
    periodic : bool, optional
        Return the :class:`PeriodicSystem` instead of its time-invariant average.

    Returns
    -------
    control.StateSpace or PeriodicSystem
        Inputs named after ``system_inputs``, outputs after ``system_outputs``. With periodic components
        the state space is :meth:`PeriodicSystem.averaged` (FRF = fundamental harmonic of the record).
    """
    b = _blocks(components, connections, system_inputs, system_outputs, ignore_offsets)
    P, E, Q = (b[k] for k in ("P", "E", "Q"))
    names_in, names_out = b["names_in"], b["names_out"]
    phases = b["phases"]
    D = np.zeros((len(names_out), len(names_in)))
    out = []
    for j, (Az, Bz, _) in enumerate(phases):
        Cz_prev = phases[j - 1][2]  # outputs at t_n were produced by the step of phase j - 1
        out.append((Az + Bz @ P @ Cz_prev, Bz @ E, Q @ Cz_prev, D))
    psys = PeriodicSystem(tuple(out), step_size, tuple(names_in), tuple(names_out))
    return psys if periodic else psys.averaged()


def frequency_response(sys: control.StateSpace, frequency_hz: np.ndarray) -> np.ndarray:
    """FRF of a discrete state space at ``frequency_hz`` [Hz]. Returns (n_f, n_out, n_in) complex.

    Solves ``(z I - A) X = B`` once per frequency with ``z = exp(j 2 pi f dt)``: cheaper than forming the
    transfer function, and exact for the state space as built.
    """
    periodic = getattr(sys, "periodic", None)
    if isinstance(periodic, PeriodicSystem) and periodic.period > 1:
        return periodic.frequency_response(frequency_hz)  # same values, without the N-fold realization
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    z = np.exp(1j * 2 * np.pi * np.asarray(frequency_hz, dtype=float) * sys.dt)
    return _frf_matrices(A, B, C, D, z)


def direct_frf(A, B, C, D, z) -> np.ndarray:
    """``C (z I - A)^-1 B + D`` by one LAPACK solve per ``z`` (the reference); (n_z, p, m) complex."""
    A, B, C, D = (np.asarray(m) for m in (A, B, C, D))
    z = np.atleast_1d(np.asarray(z, dtype=complex))
    step = max(1, int(4e6 // max(A.shape[0] ** 2, 1)))  # chunks of at most ~64 MB of (n, n) complex matrices
    out = []
    for k in range(0, len(z), step):
        Mz = z[k:k + step, None, None] * np.eye(A.shape[0]) - A
        X = np.linalg.solve(Mz, np.broadcast_to(B.astype(complex), (len(Mz), *B.shape)))
        out.append(C @ X + D)
    return np.concatenate(out) if out else np.zeros((0, *D.shape), complex)


class Resolvent:
    """``(w I - M)^-1`` at many ``w`` from one decomposition of ``M`` (n, n).

    A sampled component's delay and hold registers give ``M`` a block of exactly zero eigenvalues with
    Jordan chains (28-32 of 61 for the HMBTR loop at h = Ts/4): ``M`` is defective and an eigenvector basis
    of the whole of it is singular. So ``M`` is split on a sorted complex Schur form into the part with
    ``|lambda| > ZERO_TOL * max(1, ||M||_1)`` (``T11``, diagonalized) and the rest (``T22``, kept as a small
    triangular block), decoupled by the Sylvester equation ``T11 X - X T22 = -T12`` (their spectra are
    disjoint). Then, with ``M = W diag(lambda, T22) W^-1``, ::

        L (w I - M)^-1 R = (L W)_1 diag(1 / (w - lambda)) (W^-1 R)_1 + (L W)_2 (w I - T22)^-1 (W^-1 R)_2

    costs one small batched solve of the size of the zero block per ``w`` instead of one of size ``n``.

    Attributes
    ----------
    W, Winv : (n, n) complex ndarray
        The basis and its inverse.
    lam : (k,) complex ndarray
        The diagonalized eigenvalues.
    T22 : (n - k, n - k) complex ndarray
        The deflated (near-zero) block.
    diagonalized : bool
        False when the non-zero part's eigenvector basis is too ill-conditioned (cond > 1e8: a defective
        non-zero eigenvalue); then nothing is diagonalized and ``T22`` is the whole triangular Schur factor
        (still exact, one batched triangular-sized solve per ``w``).
    """

    ZERO_TOL = 1e-8

    def __init__(self, M: np.ndarray, *, direct: bool = False):
        from scipy.linalg import schur, solve_sylvester

        n = M.shape[0]
        if direct:  # the reference: no decomposition, one LAPACK solve of size n per w
            self.W = self.Winv = np.eye(n)
            self.lam, self.T22, self.k, self.diagonalized, self._powers = np.zeros(0), M, 0, False, None
            return
        tol = self.ZERO_TOL * max(1.0, float(np.abs(M).sum(axis=0).max(initial=0.0)))
        T, Z, k = schur(np.asarray(M, dtype=complex), output="complex", sort=lambda x: abs(x) > tol)
        T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
        X = solve_sylvester(T11, -T22, -T12) if 0 < k < n else np.zeros((k, n - k), complex)
        lam, V1 = np.linalg.eig(T11)
        try:
            V1inv = np.linalg.inv(V1)
            self.diagonalized = bool(np.linalg.cond(V1) < 1e8) if k else True
        except np.linalg.LinAlgError:
            self.diagonalized = False
        if not self.diagonalized:
            # A defective non-zero eigenvalue: no diagonal part; the whole triangular T is solved per w.
            T22, k, X, lam = T, 0, np.zeros((0, n), complex), lam[:0]
            V1 = V1inv = np.zeros((0, 0), complex)
        # W = Z [[V1, X], [0, I]]; W^-1 = [[V1^-1, -V1^-1 X], [0, I]] Z^H
        S = np.eye(n, dtype=complex)
        S[:k, :k], S[:k, k:] = V1, X
        Sinv = np.eye(n, dtype=complex)
        Sinv[:k, :k], Sinv[:k, k:] = V1inv, -V1inv @ X
        self.W, self.Winv = Z @ S, Sinv @ Z.conj().T
        self.lam, self.T22, self.k = lam, T22, k
        # The delay registers' block is nilpotent (T22^q = 0 for q of the longest register chain, 3 for
        # HMBTR): its resolvent is then a short polynomial in 1/w, exact, with no solve per w.
        self._powers = None
        if self.diagonalized and k < n:
            powers, P = [], np.eye(n - k, dtype=complex)
            while len(powers) <= n - k and np.abs(P).max() > 1e-15 * max(1.0, np.abs(T22).max()):
                powers.append(P)
                P = P @ T22
            if len(powers) <= n - k:
                self._powers = powers

    def apply(self, w: np.ndarray, LW: np.ndarray, WR: np.ndarray) -> np.ndarray:
        """``L (w I - M)^-1 R`` for every ``w`` (n_w,), given ``LW = L W`` ((n_w,) p, n) and ``WR = W^-1 R``
        ((n_w,) n, m) in this basis (a leading frequency axis where they depend on ``w``); (n_w, p, m)."""
        k = self.k
        w = np.asarray(w, dtype=complex)
        LW = np.broadcast_to(LW, (len(w), *np.shape(LW)[-2:]))
        WR = np.broadcast_to(WR, (len(w), *np.shape(WR)[-2:]))
        # einsum rather than stacked matmul: numpy's matmul leaves BLAS for broadcast (stride-0) stacks
        g = 1.0 / (w[:, None] - self.lam[None, :])
        out = np.einsum("fpi,fi,fim->fpm", LW[:, :, :k], g, WR[:, :k, :])
        if k == len(self.W):
            return out
        L2, R2 = LW[:, :, k:], WR[:, k:, :]
        if self._powers is not None:
            # nilpotent block: (w I - T22)^-1 = sum_q T22^q / w^(q+1), a finite sum
            G = sum((w ** -(q + 1))[:, None, None] * (L2 @ P) for q, P in enumerate(self._powers))
            return out + np.einsum("fpr,frm->fpm", G, R2)
        blk = w[:, None, None] * np.eye(len(self.T22)) - self.T22
        return out + np.einsum("fpr,frm->fpm", L2, np.linalg.solve(blk, np.ascontiguousarray(R2)))


def _frf_matrices(A, B, C, D, z) -> np.ndarray:
    """``C (z I - A)^-1 B + D`` for every ``z``; (n_z, p, m).

    Calibration evaluates this thousands of times, so ``A`` (balanced) is decomposed once
    (:class:`Resolvent`: diagonalized apart from its block of zero eigenvalues) and the result is checked
    against the direct solve at three frequencies; should that check ever fail, it falls back to one
    batched LAPACK solve over all frequencies (:func:`direct_frf`).
    """
    from scipy.linalg import matrix_balance

    A, B, C, D = (np.asarray(m) for m in (A, B, C, D))
    z = np.asarray(z, dtype=complex)
    if A.shape[0] == 0:
        return np.broadcast_to(D.astype(complex), (len(z), *D.shape)).copy()
    Ab, (scale, _) = matrix_balance(A, permute=False, separate=True)
    res = Resolvent(Ab)
    H = res.apply(z, (C * scale[None, :]) @ res.W, res.Winv @ (B / scale[:, None])) + D
    probe = np.unique(np.linspace(0, len(z) - 1, 3).astype(int))
    ref = direct_frf(A, B, C, D, z[probe])
    if np.abs(H[probe] - ref).max() > 1e-7 * max(np.abs(ref).max(), 1e-300):
        return direct_frf(A, B, C, D, z)
    return H


def held_output_form(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray):
    """Read-after-step form of a sampled component whose output, computed at ``t_k``, is held to ``t_{k+1}``.

    A controller stepped from ``t_k`` samples ``u_k``, outputs ``v_k = C x_k + D u_k`` and holds it; what
    the master reads after the step is ``v_k``. With ``s_{k+1} = [x_{k+1}; x_k]`` that is
    ``y_{k+1} = [0, C] s_{k+1} + D u_k``. Returns ``(A', B', C', D')`` of twice the state dimension.
    """
    n = A.shape[0]
    A2 = np.block([[A, np.zeros((n, n))], [np.eye(n), np.zeros((n, n))]])
    B2 = np.vstack([B, np.zeros_like(B)])
    C2 = np.hstack([np.zeros_like(C), C])
    return A2, B2, C2, np.asarray(D, dtype=float)


def interconnect_gauss_seidel(
    components: list[DiscreteComponent],
    connections: list[LinearConnection],
    *,
    order: list[str],
    system_inputs: dict[str, list[tuple[tuple[str, str], float]]],
    system_outputs: dict[str, tuple[tuple[str, str], float]],
    step_size: float,
    ignore_offsets: bool = False,
    periodic: bool = False,
) -> control.StateSpace | PeriodicSystem:
    """The closed loop as one discrete state space with the Gauss-Seidel master's timing.

    The master steps the components in ``order``; each sets its inputs just before its own step from the
    outputs already advanced to ``t_{k+1}`` (components earlier in the order) or still at ``t_k`` (later
    ones), and system inputs of ``t_{k+1}``. Composing the components' read-after-step maps in that order
    gives ``z_{k+1} = F z_k + G e_{k+1}`` and ``s_k = Q Cz z_k``; with ``z^_k = z_k - G e_k`` that is the
    standard form ``(F, F G, Q Cz, Q Cz G)`` returned here. Same arguments as :func:`interconnect_jacobi`.
    With periodic components each phase j has its own ``(F_j, G_j)`` and the standard form of phase j is
    ``(F_j, F_j G_{j-1}, Q Cz_{j-1}, Q Cz_{j-1} G_{j-1})``.
    """
    b = _blocks(components, connections, system_inputs, system_outputs, ignore_offsets)
    P, E, Q, nz = (b[k] for k in ("P", "E", "Q", "nz"))
    comp, x_off, w_off, y_off, u_off = (b[k] for k in ("comp", "x_off", "w_off", "y_off", "u_off"))
    phases = b["phases"]
    ne = E.shape[1]
    FG = []
    for j in range(len(phases)):
        Cz_prev = phases[j - 1][2]
        # Linear maps of (z_n, e_{n+1}) -> quantities, as matrices with nz + ne columns.
        Y = np.hstack([Cz_prev, np.zeros((Cz_prev.shape[0], ne))])
        Znew = np.hstack([np.eye(nz), np.zeros((nz, ne))])
        for name in order:
            c = comp[name]
            A, B, Cc, Dc = c.phase(j)
            nx, nu, ny = c.A.shape[0], len(c.inputs), len(c.outputs)
            xs = slice(x_off[name], x_off[name] + nx)
            us = slice(u_off[name], u_off[name] + nu)
            ys = slice(y_off[name], y_off[name] + ny)
            U = P[us] @ Y + np.hstack([np.zeros((nu, nz)), E[us]])
            X = A @ Znew[xs] + B @ U
            Znew[xs] = X
            Y[ys] = Cc @ X + Dc @ U
            if name in w_off:
                Znew[w_off[name]:w_off[name] + nu] = U
        FG.append((Znew[:, :nz], Znew[:, nz:]))
    out = []
    for j, (F, _) in enumerate(FG):
        G_prev = FG[j - 1][1]
        C = Q @ phases[j - 1][2]
        out.append((F, F @ G_prev, C, C @ G_prev))
    psys = PeriodicSystem(tuple(out), step_size, tuple(b["names_in"]), tuple(b["names_out"]))
    return psys if periodic else psys.averaged()
