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
them, not a modelling error. Connection offsets shift the operating point only and are ignored here (they do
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
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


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
        if np.any(c.D):
            w_off[c.name] = nx + nw
            nw += len(c.inputs)
    nz = nx + nw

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

    Az, Bz, Cz = np.zeros((nz, nz)), np.zeros((nz, nu)), np.zeros((ny, nz))
    for c in components:
        xs = slice(x_off[c.name], x_off[c.name] + c.A.shape[0])
        us = slice(u_off[c.name], u_off[c.name] + len(c.inputs))
        ys = slice(y_off[c.name], y_off[c.name] + len(c.outputs))
        Az[xs, xs] = c.A
        Bz[xs, us] = c.B
        Cz[ys, xs] = c.C
        if c.name in w_off:
            ws = slice(w_off[c.name], w_off[c.name] + len(c.inputs))
            Bz[ws, us] = np.eye(len(c.inputs))
            Cz[ys, ws] = c.D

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
                x_off=x_off, w_off=w_off, y_off=y_off, u_off=u_off, nz=nz, comp=comp)


def interconnect_jacobi(
    components: list[DiscreteComponent],
    connections: list[LinearConnection],
    *,
    system_inputs: dict[str, list[tuple[tuple[str, str], float]]],
    system_outputs: dict[str, tuple[tuple[str, str], float]],
    step_size: float,
    ignore_offsets: bool = False,
) -> control.StateSpace:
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

    Returns
    -------
    control.StateSpace
        Inputs named after ``system_inputs``, outputs after ``system_outputs``.
    """
    b = _blocks(components, connections, system_inputs, system_outputs, ignore_offsets)
    Az, Bz, Cz, P, E, Q = (b[k] for k in ("Az", "Bz", "Cz", "P", "E", "Q"))
    names_in, names_out = b["names_in"], b["names_out"]
    A = Az + Bz @ P @ Cz
    B = Bz @ E
    C = Q @ Cz
    D = np.zeros((len(names_out), len(names_in)))
    return control.ss(A, B, C, D, step_size, inputs=names_in, outputs=names_out)


def frequency_response(sys: control.StateSpace, frequency_hz: np.ndarray) -> np.ndarray:
    """FRF of a discrete state space at ``frequency_hz`` [Hz]. Returns (n_f, n_out, n_in) complex.

    Solves ``(z I - A) X = B`` once per frequency with ``z = exp(j 2 pi f dt)``: cheaper than forming the
    transfer function, and exact for the state space as built.
    """
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    z = np.exp(1j * 2 * np.pi * np.asarray(frequency_hz, dtype=float) * sys.dt)
    return _frf_matrices(A, B, C, D, z)


def _frf_matrices(A, B, C, D, z) -> np.ndarray:
    """``C (z I - A)^-1 B + D`` for every ``z``; (n_z, p, m).

    Calibration evaluates this thousands of times, so it diagonalizes ``A`` once (``C V diag(1/(z - lam))
    V^-1 B``) and checks the result against a direct solve at three frequencies; if the eigenvector basis
    is too ill-conditioned for that (defective ``A``: the shift registers of sampled components have
    repeated zero poles) it falls back to one batched LAPACK solve over all frequencies.
    """
    def direct(zz):
        M = zz[:, None, None] * np.eye(A.shape[0]) - A
        X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(zz), *B.shape)))
        return C @ X + D

    lam, V = np.linalg.eig(A)
    try:
        WB = np.linalg.solve(V, B)
    except np.linalg.LinAlgError:
        return direct(z)
    H = ((C @ V)[None, :, :] / (z[:, None, None] - lam[None, None, :])) @ WB + D
    probe = np.unique(np.linspace(0, len(z) - 1, 3).astype(int))
    ref = direct(z[probe])
    if np.abs(H[probe] - ref).max() > 1e-7 * max(np.abs(ref).max(), 1e-300):
        return direct(z)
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
) -> control.StateSpace:
    """The closed loop as one discrete state space with the Gauss-Seidel master's timing.

    The master steps the components in ``order``; each sets its inputs just before its own step from the
    outputs already advanced to ``t_{k+1}`` (components earlier in the order) or still at ``t_k`` (later
    ones), and system inputs of ``t_{k+1}``. Composing the components' read-after-step maps in that order
    gives ``z_{k+1} = F z_k + G e_{k+1}`` and ``s_k = Q Cz z_k``; with ``z^_k = z_k - G e_k`` that is the
    standard form ``(F, F G, Q Cz, Q Cz G)`` returned here. Same arguments as :func:`interconnect_jacobi`.
    """
    b = _blocks(components, connections, system_inputs, system_outputs, ignore_offsets)
    Az, Bz, Cz, P, E, Q, nz = (b[k] for k in ("Az", "Bz", "Cz", "P", "E", "Q", "nz"))
    comp, x_off, w_off, y_off, u_off = (b[k] for k in ("comp", "x_off", "w_off", "y_off", "u_off"))
    ne = E.shape[1]
    # Linear maps of (z_k, e_{k+1}) -> quantities, as matrices with nz + ne columns.
    Y = np.hstack([Cz, np.zeros((Cz.shape[0], ne))])
    Znew = np.hstack([np.eye(nz), np.zeros((nz, ne))])
    for name in order:
        c = comp[name]
        nx, nu, ny = c.A.shape[0], len(c.inputs), len(c.outputs)
        xs = slice(x_off[name], x_off[name] + nx)
        us = slice(u_off[name], u_off[name] + nu)
        ys = slice(y_off[name], y_off[name] + ny)
        U = P[us] @ Y + np.hstack([np.zeros((nu, nz)), E[us]])
        X = c.A @ Znew[xs] + c.B @ U
        Znew[xs] = X
        Y[ys] = c.C @ X + c.D @ U
        if name in w_off:
            Znew[w_off[name]:w_off[name] + nu] = U
    F, G = Znew[:, :nz], Znew[:, nz:]
    C = Q @ Cz
    return control.ss(F, F @ G, C, C @ G, step_size, inputs=b["names_in"], outputs=b["names_out"])
