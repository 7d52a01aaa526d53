"""The viscoelastic ring support's exact step map: the discrete linear model of what its FMU does per step.

:class:`~fmus.support.element.ViscoelasticElement` advances its Maxwell states over a step of length ``h``
exactly for the cubic Hermite input through the relative displacement and velocity at both ends of the
step, ``(u0, v0)`` (the inputs of the previous step, which the FMU keeps) and ``(u1, v1)`` (the inputs
present at the step), and the forces then use the internal states and the current displacement. At fixed
temperature that map is linear, so the FMU's step is exactly ::

    s_{k+1} = A s_k + B w_k,      F_{k+1} = C s_{k+1} + D w_k

with the state ``s = [q (4 N, direction-major: x q_1..q_N, y ..., tilt_x ..., tilt_y ...), u0 (4), v0 (4)]``
[m, m, rad, rad; m/s, m/s, rad/s, rad/s], the input ``w = [u (4), v (4)]`` (directions ``x, y, tilt_x,
tilt_y``) and the output ``F = (Fx, Fy, Mx, My)`` on the stator [N, N, N m, N m]. The coefficients are the
element's own (obtained from :meth:`ViscoelasticElement.propagate` on unit states and inputs, which the map
is linear in), so this model and the stepped element agree to rounding.
"""

from __future__ import annotations

import numpy as np

from fmus.support.element import ViscoelasticElement

N_DIRECTIONS = 4


def step_model(element: ViscoelasticElement, step_size: float):
    """Read-after-step matrices of one step of ``element`` at its current temperature (module docstring).

    Parameters
    ----------
    element : ViscoelasticElement
        The element (its states are not used or changed).
    step_size : float
        ``h`` > 0 [s].

    Returns
    -------
    A : (4 N + 8, 4 N + 8) ndarray
    B : (4 N + 8, 8) ndarray
    C : (4, 4 N + 8) ndarray
        ``g E_n`` on the Maxwell states [N/m or N m/rad].
    D : (4, 8) ndarray
        ``-g (E0 + sum E_n)`` on the displacement inputs, zero on the velocities.
    """
    h = float(step_size)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"step size must be a finite number > 0 s, got {step_size!r}")
    nt = element.prony.n_terms
    nd = N_DIRECTIONS
    nq = nd * nt
    ones, zeros = np.ones(nd), np.zeros(nd)
    saved = element.q
    try:
        # The step is linear in (q, u0, v0, u1, v1) and acts per direction and term: propagate each unit part.
        element.q = np.ones((nd, nt))
        a = element.propagate(zeros, zeros, zeros, zeros, h)
        element.q = np.zeros((nd, nt))
        c_u0, c_v0, c_u1, c_v1 = (element.propagate(*(ones if i == k else zeros for i in range(4)), h)
                                  for k in range(4))
    finally:
        element.q = saved
    A = np.zeros((nq + 2 * nd, nq + 2 * nd))
    B = np.zeros((nq + 2 * nd, 2 * nd))
    A[:nq, :nq] = np.diag(a.ravel())
    for d in range(nd):
        rows = slice(d * nt, (d + 1) * nt)
        A[rows, nq + d] = c_u0[d]
        A[rows, nq + nd + d] = c_v0[d]
        B[rows, d] = c_u1[d]
        B[rows, nd + d] = c_v1[d]
    # the inputs of this step are the start values of the next
    B[nq:, :] = np.eye(2 * nd)
    C = np.zeros((nd, nq + 2 * nd))
    for d in range(nd):
        C[d, d * nt:(d + 1) * nt] = element.term_stiffness[d]
    D = np.zeros((nd, 2 * nd))
    D[:, :nd] = -np.diag(element.instantaneous_stiffness)
    return A, B, C, D
