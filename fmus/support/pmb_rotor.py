"""The PMB rotor of seed 000 (Marth et al.) as a linear frequency-domain model: modes and unbalance response.

Bodies and DOFs. A rigid rotor (mass ``m_r``, polar/diametral inertia ``J_p``/``J_d``, centre of mass at
``z_r``) floats on magnetic springs (two PMBs, the AMB and the motor) around a stator; the stator is a rigid
body (total mass ``m_s`` and diametral inertia ``J_s`` about its centre of mass, which is the origin of the
axial coordinate ``z``, pointing up) carrying a flexible upper shaft clamped at ``root_z``, whose bending is a
Ritz cubic ``u(xi) = q1 xi^2 + q2 xi^3`` (``xi = (z - root_z)/L``; the constant and linear terms are the
rigid stator motion, seed Section 4). Two viscoelastic rings connect the stator to the fixed housing.

Complex coordinates (seed eqs. 18-19). The system is axisymmetric, so the two lateral planes combine into
``r = x + j y`` and slopes ``phi = dx/dz + j dy/dz``; a forward circular whirl is ``exp(+j w t)``, a backward one
``exp(-j w t)``. DOF vector (all complex)::

    z = [x_r, phi_r, x_s, phi_s, q1, q2]        [m, rad, m, rad, m, m]

``x_r`` is the rotor centre of mass, ``x_s`` the stator centre of mass; the lateral displacement at station
``z`` is ``x_r + (z - z_r) phi_r`` on the rotor and ``x_s + z phi_s + u(xi)`` on the stator.

Equations. ``M z'' + (D - j Omega G) z' + K z + sum_rings K_ring(s) z = f``, where ``G`` holds ``J_p`` at the
rotor slope (spin ``Omega`` > 0 about +z; forward whirl is stiffened) and ``D`` the shaft's declared
structural damping (stiffness-proportional). Each ring's stiffness is ``g E*(s, T)`` of its material
(:mod:`fmus.support.element`) in translation and tilt at its station, with ``E*(s) = E0 + sum E_n s tau_n /
(1 + s tau_n)``. Mass coupling between the rigid stator and the shaft bending follows from the kinetic energy
of the shaft and the tip mass (upper PMB stator ring, a point mass as in the seed); their rigid-body share is
part of ``m_s`` and ``J_s``, so the rigid remainder must stay positive (checked).

Method. Unbalance response: direct solve of ``Z(j Omega) z = f`` with the exact frequency-dependent ring
stiffness at the spin frequency (synchronous forward whirl). Modes: the rings' Maxwell states
(``element_state_space``: the seed's inner states, eq. 22-23) are appended to the first-order form, so the
eigenvalues are exact for the Prony law with no iteration on frequency; the mechanical modes are the ``2 n``
eigenvalues with the largest imaginary part magnitude (the others are nearly real relaxation modes).

Unbalance ``U`` [kg m] at rotor station ``z_u``, phase ``p``: ``f = U Omega^2 exp(j p) [1, z_u - z_r, 0...]``.
Relative deflection in a PMB plane = |rotor minus stator| displacement there = orbit radius [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from fmus.errors import DefinitionError
from fmus.support.element import ViscoelasticSupport, element_state_space

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
DOF_NAMES = ("x_r", "phi_r", "x_s", "phi_s", "q1", "q2")
_GAUSS = np.polynomial.legendre.leggauss(8)  # exact for the degree <= 15 polynomials integrated here


@dataclass(frozen=True)
class RigidRotor:
    """Rigid rotor.

    Attributes
    ----------
    mass : float
        ``m_r`` [kg].
    polar_inertia, diametral_inertia : float
        ``J_p``, ``J_d`` about the centre of mass [kg m^2].
    z_cm : float
        Axial position of the centre of mass [m] (stator frame, origin at the stator centre of mass).
    """

    mass: float
    polar_inertia: float
    diametral_inertia: float
    z_cm: float


@dataclass(frozen=True)
class FlexibleShaft:
    """Upper stator shaft, a uniform tube clamped to the rigid stator at ``root_z`` (Ritz cubic).

    Attributes
    ----------
    root_z, length : float
        Clamp station and length [m]; the tip is at ``root_z + length``.
    outer_diameter, inner_diameter : float
        [m] (inner 0 for a solid shaft).
    youngs_modulus, density : float
        [Pa], [kg/m^3].
    tip_mass : float
        Point mass at the tip [kg] (the upper PMB stator ring).
    damping_ratio : float
        Structural damping ratio of the clamped first bending mode [-], applied stiffness-proportionally.
    """

    root_z: float
    length: float
    outer_diameter: float
    inner_diameter: float
    youngs_modulus: float
    density: float
    tip_mass: float
    damping_ratio: float = 0.0

    @property
    def area(self) -> float:
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4.0

    @property
    def second_moment(self) -> float:
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 64.0

    @property
    def beam_mass(self) -> float:
        """Distributed mass ``rho A L`` [kg]."""
        return self.density * self.area * self.length

    def shapes(self, z) -> tuple[np.ndarray, np.ndarray]:
        """Ritz shapes and their slopes at stations ``z`` [m]: ``(phi (2, ...), dphi/dz (2, ...))``.

        Zero below the root (the rigid part); ``xi`` is clipped to 1 above the tip.
        """
        z = np.asarray(z, dtype=float)
        xi = np.clip((z - self.root_z) / self.length, 0.0, 1.0)
        phi = np.stack([xi**2, xi**3])
        dphi = np.stack([2 * xi, 3 * xi**2]) / self.length
        return phi, dphi

    def stiffness(self) -> np.ndarray:
        """``EI/L^3 [[4, 6], [6, 12]]`` [N/m] for ``(q1, q2)``: ``int EI u''^2`` of the cubic."""
        return self.youngs_modulus * self.second_moment / self.length**3 * np.array([[4.0, 6.0], [6.0, 12.0]])

    def mass_integrals(self) -> dict[str, np.ndarray]:
        """Integrals over shaft + tip mass: ``m`` [kg], ``s`` = first moment [kg m], ``j`` [kg m^2],
        ``c_x`` (2,) = int phi dm, ``c_phi`` (2,) = int z phi dm, ``m_qq`` (2, 2) = int phi phi^T dm."""
        xg, wg = _GAUSS
        xi = 0.5 * (xg + 1.0)
        w = 0.5 * wg * self.density * self.area * self.length
        z = self.root_z + self.length * xi
        phi = np.stack([xi**2, xi**3])
        tip_z = self.root_z + self.length
        tip = np.array([1.0, 1.0])
        return {
            "m": w.sum() + self.tip_mass,
            "s": (w * z).sum() + self.tip_mass * tip_z,
            "j": (w * z**2).sum() + self.tip_mass * tip_z**2,
            "c_x": phi @ w + self.tip_mass * tip,
            "c_phi": phi @ (w * z) + self.tip_mass * tip_z * tip,
            "m_qq": (phi * w) @ phi.T + self.tip_mass * np.outer(tip, tip),
        }

    def clamped_first_mode_omega(self) -> float:
        """First bending angular frequency of the shaft clamped at the root (Ritz cubic) [rad/s]."""
        mi = self.mass_integrals()
        lam = np.linalg.eigvals(np.linalg.solve(mi["m_qq"], self.stiffness()))
        return float(np.sqrt(np.min(lam.real)))


@dataclass(frozen=True)
class Stator:
    """Stator: rigid body (totals, including the shaft) plus an optional flexible shaft.

    Attributes
    ----------
    mass : float
        ``m_s`` [kg], everything that moves with the stator (AMB and motor stators lumped here, as in the
        seed).
    diametral_inertia : float
        ``J_s`` about the stator centre of mass (``z = 0``) [kg m^2].
    shaft : FlexibleShaft or None
        None -> fully rigid stator (the Ritz coordinates are then dropped).
    """

    mass: float
    diametral_inertia: float
    shaft: FlexibleShaft | None = None

    def __post_init__(self):
        if self.shaft is None:
            return
        mi = self.shaft.mass_integrals()
        rest_m = self.mass - mi["m"]
        rest_j = self.diametral_inertia - mi["j"] - (mi["s"] ** 2 / rest_m if rest_m > 0 else 0.0)
        # the rigid remainder (stator minus shaft and tip) must be a real body with the CoM at z = 0
        if rest_m <= 0 or rest_j <= 0:
            raise DefinitionError(
                None,
                "stator.shaft",
                f"shaft + tip ({mi['m']:.4g} kg, {mi['j']:.3g} kg m^2 about the stator CoM) leave no "
                f"positive rigid remainder of the stator ({self.mass:.4g} kg, {self.diametral_inertia:.3g} "
                "kg m^2)",
            )


@dataclass(frozen=True)
class MagneticSpring:
    """Radial spring between rotor and stator at station ``z`` [m]; ``stiffness`` [N/m] (< 0 destabilizes)."""

    name: str
    stiffness: float
    z: float


@dataclass(frozen=True)
class RingMount:
    """A viscoelastic ring between stator (at station ``z`` [m]) and housing, at ``temperature`` [K].

    Attributes
    ----------
    name : str
    support : ViscoelasticSupport
    z : float
    temperature : float
    """

    name: str
    support: ViscoelasticSupport
    z: float
    temperature: float


@dataclass(frozen=True)
class PmbSystem:
    """The linear rotor-stator-housing system.

    Attributes
    ----------
    rotor : RigidRotor
    stator : Stator
    springs : tuple of MagneticSpring
    rings : tuple of RingMount
    planes : tuple of (str, float)
        Stations where relative deflections are reported (the PMB planes) [m].
    fixed_stator : bool
        Ground the stator (drop its DOFs): the rotor on its magnetic springs alone.
    """

    rotor: RigidRotor
    stator: Stator
    springs: tuple[MagneticSpring, ...]
    rings: tuple[RingMount, ...] = ()
    planes: tuple[tuple[str, float], ...] = ()
    fixed_stator: bool = False

    @property
    def dofs(self) -> tuple[str, ...]:
        """Names of the active DOFs (see module docstring)."""
        if self.fixed_stator:
            return DOF_NAMES[:2]
        return DOF_NAMES if self.stator.shaft is not None else DOF_NAMES[:4]

    def with_rings(self, **temperatures: float) -> PmbSystem:
        """Copy with ring temperatures [K] changed by ring name, e.g. ``with_rings(upper=310.15)``."""
        rings = tuple(replace(r, temperature=temperatures.get(r.name, r.temperature)) for r in self.rings)
        return replace(self, rings=rings)


@dataclass(frozen=True)
class Unbalance:
    """Point unbalance on the rotor: ``amount`` [kg m] at station ``z`` [m], angle ``phase`` [rad]."""

    name: str
    amount: float
    z: float
    phase: float = 0.0


# ----------------------------------------------------------------------------------------------- assembly
def rotor_row(system: PmbSystem, z: float) -> np.ndarray:
    """Displacement of the rotor at station ``z`` [m] as a row over the active DOFs."""
    b = np.zeros(len(system.dofs))
    b[:2] = (1.0, z - system.rotor.z_cm)
    return b


def stator_row(system: PmbSystem, z: float, *, slope: bool = False) -> np.ndarray:
    """Displacement (or, with ``slope``, the slope) of the stator at station ``z`` as a row over the DOFs."""
    b = np.zeros(len(system.dofs))
    if system.fixed_stator:
        return b
    b[2:4] = (0.0, 1.0) if slope else (1.0, z)
    if system.stator.shaft is not None:
        phi, dphi = system.stator.shaft.shapes(z)
        b[4:6] = dphi if slope else phi
    return b


def mass_matrix(system: PmbSystem) -> np.ndarray:
    """``M`` [kg, kg m^2, ...] over the active DOFs."""
    n = len(system.dofs)
    m = np.zeros((n, n))
    r = system.rotor
    m[0, 0], m[1, 1] = r.mass, r.diametral_inertia
    if system.fixed_stator:
        return m
    s = system.stator
    m[2, 2], m[3, 3] = s.mass, s.diametral_inertia
    if s.shaft is not None:
        mi = s.shaft.mass_integrals()
        m[2, 4:6] = m[4:6, 2] = mi["c_x"]
        m[3, 4:6] = m[4:6, 3] = mi["c_phi"]
        m[4:6, 4:6] = mi["m_qq"]
    return m


def gyroscopic_matrix(system: PmbSystem) -> np.ndarray:
    """``G`` with ``J_p`` at the rotor slope [kg m^2]; enters as ``-j Omega G z'``."""
    g = np.zeros((len(system.dofs),) * 2)
    g[1, 1] = system.rotor.polar_inertia
    return g


def stiffness_matrix(system: PmbSystem) -> np.ndarray:
    """Frequency-independent ``K``: magnetic springs (rotor minus stator) and shaft bending [N/m, ...]."""
    n = len(system.dofs)
    k = np.zeros((n, n))
    for sp in system.springs:
        b = rotor_row(system, sp.z) - stator_row(system, sp.z)
        k += sp.stiffness * np.outer(b, b)
    if not system.fixed_stator and system.stator.shaft is not None:
        k[4:6, 4:6] += system.stator.shaft.stiffness()
    return k


def damping_matrix(system: PmbSystem) -> np.ndarray:
    """Viscous ``D`` of the shaft: ``beta K_shaft`` with ``beta = 2 zeta / omega_clamped`` [N s/m, ...]."""
    n = len(system.dofs)
    d = np.zeros((n, n))
    shaft = system.stator.shaft
    if not system.fixed_stator and shaft is not None and shaft.damping_ratio > 0:
        d[4:6, 4:6] = 2 * shaft.damping_ratio / shaft.clamped_first_mode_omega() * shaft.stiffness()
    return d


def _ring_rows(system: PmbSystem, ring: RingMount) -> np.ndarray:
    """(2, n): the ring's relative translation and tilt (stator minus fixed housing)."""
    return np.stack([stator_row(system, ring.z), stator_row(system, ring.z, slope=True)])


def ring_stiffness(ring: RingMount, s) -> np.ndarray:
    """``(k_translation, k_tilt)`` = ``g E*(s, T)`` at complex Laplace variable(s) ``s`` [1/s], shape (2, ...).

    ``E*(s) = E0 + sum E_n s tau_n / (1 + s tau_n)``; on ``s = j w`` this is ``complex_stiffness``.
    """
    p = ring.support.material.at_temperature(ring.temperature)
    s = np.asarray(s, dtype=complex)
    st = s[..., None] * p.relaxation_times
    e = p.equilibrium_modulus + np.sum(p.moduli * st / (1.0 + st), axis=-1)
    g = ring.support.factors
    return np.stack([g[0] * e, g[2] * e])


def dynamic_stiffness(system: PmbSystem, s: complex, speed: float) -> np.ndarray:
    """``Z(s) = s^2 M + s (D - j Omega G) + K + sum_rings R^T diag(k(s)) R`` at spin ``speed`` [rad/s]."""
    z = (
        s**2 * mass_matrix(system)
        + s * (damping_matrix(system) - 1j * speed * gyroscopic_matrix(system))
        + stiffness_matrix(system)
    ).astype(complex)
    if not system.fixed_stator:
        for ring in system.rings:
            rows = _ring_rows(system, ring)
            z += rows.T @ (ring_stiffness(ring, s)[:, None] * rows)
    return z


def state_matrix(system: PmbSystem, speed: float) -> tuple[np.ndarray, int]:
    """First-order matrix ``A`` of ``[z, z', ring states]`` (complex) and the mechanical DOF count ``n``.

    Ring states are the Maxwell dashpot displacements of :func:`element_state_space` (translation block x,
    tilt block tilt_x; the isotropic ring acts alike on both planes, so one block per complex coordinate).
    """
    m, n = mass_matrix(system), len(system.dofs)
    minv = np.linalg.inv(m)
    blocks, couple_in, couple_out = [], [], []
    k_total = stiffness_matrix(system).astype(complex)
    for ring in () if system.fixed_stator else system.rings:
        a, b, c, d = element_state_space(ring.support, ring.temperature)
        nt = a.shape[0] // 4
        sel = np.r_[0:nt, 2 * nt : 3 * nt]  # x and tilt_x dashpot states
        rows = _ring_rows(system, ring)
        a2, b2, c2 = a[np.ix_(sel, sel)], b[np.ix_(sel, [0, 2])], c[np.ix_([0, 2], sel)]
        d2 = d[np.ix_([0, 2], [0, 2])]
        k_total -= rows.T @ d2 @ rows  # instantaneous spring: force D u, D = -g E_inf
        blocks.append(a2)
        couple_in.append(b2 @ rows)  # q' = A q + B u
        couple_out.append(rows.T @ c2)  # generalized force R^T C q
    nq = sum(bl.shape[0] for bl in blocks)
    big = np.zeros((2 * n + nq, 2 * n + nq), dtype=complex)
    big[:n, n : 2 * n] = np.eye(n)
    big[n : 2 * n, :n] = -minv @ k_total
    big[n : 2 * n, n : 2 * n] = -minv @ (damping_matrix(system) - 1j * speed * gyroscopic_matrix(system))
    i = 2 * n
    for a2, bin_, cout in zip(blocks, couple_in, couple_out, strict=True):
        j = i + a2.shape[0]
        big[i:j, i:j] = a2
        big[i:j, :n] = bin_
        big[n : 2 * n, i:j] = minv @ cout
        i = j
    return big, n


# ----------------------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class ModeSet:
    """Mechanical modes at one spin speed, sorted by frequency.

    Attributes
    ----------
    speed_rpm : float
    eigenvalues : (2n,) complex ndarray
        ``lambda = -delta + j w`` [1/s]; ``Im > 0`` forward whirl, ``Im < 0`` backward (complex coordinates).
    frequency_hz : (2n,) ndarray
        ``|Im lambda| / 2 pi`` [Hz].
    damping_ratio : (2n,) ndarray
        ``-Re lambda / |lambda|`` [-].
    whirl : tuple of str
        ``forward`` / ``backward``.
    shapes : (2n, n) complex ndarray
        Mechanical part of the eigenvectors, normalized to unit largest displacement-DOF entry.
    energy_share : (2n, 3) ndarray
        Kinetic-energy fractions (rotor, rigid stator, stator bending) [-].
    rotor_pivot_z, stator_pivot_z : (2n,) ndarray
        Station where the body's displacement vanishes, ``Re(z_cm - x/phi)`` [m] (inf = pure translation).
    descriptions : tuple of str
    """

    speed_rpm: float
    eigenvalues: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    whirl: tuple[str, ...]
    shapes: np.ndarray
    energy_share: np.ndarray
    rotor_pivot_z: np.ndarray
    stator_pivot_z: np.ndarray
    descriptions: tuple[str, ...]

    def forward(self) -> np.ndarray:
        """Indices of the forward modes."""
        return np.flatnonzero(np.array(self.whirl) == "forward")


@dataclass(frozen=True)
class UnbalanceResponse:
    """Synchronous unbalance response over speed.

    Attributes
    ----------
    speeds_rpm : (S,) ndarray
    unbalance : Unbalance
    dofs : (S, n) complex ndarray
        Complex DOF amplitudes (module docstring) [m, rad, ...].
    relative : dict[str, (S,) ndarray]
        Orbit radius of rotor minus stator per plane [m].
    absolute_rotor : dict[str, (S,) ndarray]
        Orbit radius of the rotor per plane [m].
    """

    speeds_rpm: np.ndarray
    unbalance: Unbalance
    dofs: np.ndarray
    relative: dict = field(default_factory=dict)
    absolute_rotor: dict = field(default_factory=dict)

    def maximum(self, *, absolute: bool = False) -> tuple[float, str, float]:
        """``(max amplitude [m], plane, speed [rpm])`` over all planes and speeds."""
        data = self.absolute_rotor if absolute else self.relative
        best = max(((float(v.max()), k, float(self.speeds_rpm[int(v.argmax())])) for k, v in data.items()))
        return best


# ----------------------------------------------------------------------------------------------- analyses
def _pivot(x: complex, phi: complex, z_cm: float) -> float:
    if abs(x) == 0 and abs(phi) == 0:
        return math.nan
    if abs(phi) < 1e-12 * abs(x):
        return math.inf
    return float((z_cm - x / phi).real)


def _describe(share, rotor_pivot, stator_pivot, system) -> str:
    if share[2] > 0.5:
        return f"stator shaft bends (semibeam bending; {100 * share[2]:.0f} % of kinetic energy in bending)"

    def body(name, pivot, z_ref):
        if not math.isfinite(pivot) or abs(pivot - z_ref) > 1.0:
            return f"{name} translates"
        return f"{name} tilts about z = {1e3 * pivot:+.0f} mm"

    parts = [body("rotor", rotor_pivot, system.rotor.z_cm)]
    if not system.fixed_stator:
        parts.append(body("stator", stator_pivot, 0.0))
    near = [name for name, zp in system.planes if math.isfinite(rotor_pivot) and abs(rotor_pivot - zp) < 0.03]
    if near:
        parts[0] += f" (near {near[0]})"
    if share[2] > 0.2:  # mixed: the stator tilts on its rings while the thin shaft bends
        parts.append(f"stator shaft bends ({100 * share[2]:.0f} % of kinetic energy in bending)")
    return "; ".join(parts)


def modes(system: PmbSystem, speed_rpm: float) -> ModeSet:
    """Complex modes of the speed-dependent system with the exact Prony rings (state-space form).

    Parameters
    ----------
    system : PmbSystem
    speed_rpm : float
        Spin speed [rpm].

    Returns
    -------
    ModeSet
        The ``2 n`` mechanical modes (n = mechanical DOFs), forward and backward.
    """
    speed = speed_rpm * RPM
    a, n = state_matrix(system, speed)
    lam, vec = np.linalg.eig(a)
    keep = np.argsort(-np.abs(lam.imag))[: 2 * n]
    keep = keep[np.argsort(np.abs(lam[keep].imag))]
    lam, vec = lam[keep], vec[:n, keep].T
    m = mass_matrix(system)
    shapes, shares, rp, sp, desc = [], [], [], [], []
    groups = (slice(0, 2), slice(2, 4), slice(4, 6))
    for v in vec:
        peak = v[np.argmax(np.abs(v))]
        v = v / peak if peak != 0 else v  # a decoupled internal state has no mechanical part
        t = np.array([np.real(np.conj(v[g]) @ (m[g, g] @ v[g])) for g in groups])
        share = t / t.sum() if t.sum() > 0 else np.full(3, np.nan)
        r_piv = _pivot(v[0], v[1], system.rotor.z_cm)
        s_piv = _pivot(v[2], v[3], 0.0) if n >= 4 else math.nan
        shapes.append(v)
        shares.append(share)
        rp.append(r_piv)
        sp.append(s_piv)
        desc.append(_describe(share, r_piv, s_piv, system))
    return ModeSet(
        speed_rpm=float(speed_rpm),
        eigenvalues=lam,
        frequency_hz=np.abs(lam.imag) / (2 * math.pi),
        damping_ratio=-lam.real / np.abs(lam),
        whirl=tuple("forward" if w > 0 else "backward" for w in lam.imag),
        shapes=np.array(shapes),
        energy_share=np.array(shares),
        rotor_pivot_z=np.array(rp),
        stator_pivot_z=np.array(sp),
        descriptions=tuple(desc),
    )


def unbalance_force(system: PmbSystem, unbalance: Unbalance, speed: float) -> np.ndarray:
    """Complex generalized force of ``unbalance`` at spin ``speed`` [rad/s]: ``U Omega^2 e^{jp} [1, z_u - z_r]``."""
    return unbalance.amount * speed**2 * np.exp(1j * unbalance.phase) * rotor_row(system, unbalance.z)


def unbalance_response(system: PmbSystem, speeds_rpm, *, unbalance: Unbalance) -> UnbalanceResponse:
    """Steady synchronous response to a rotating unbalance.

    Parameters
    ----------
    system : PmbSystem
    speeds_rpm : (S,) array_like
        Spin speeds [rpm], > 0.
    unbalance : Unbalance

    Returns
    -------
    UnbalanceResponse
        Relative (rotor minus stator) and absolute rotor orbit radii in every plane of ``system.planes``.
    """
    speeds_rpm = np.asarray(speeds_rpm, dtype=float)
    out = np.empty((speeds_rpm.size, len(system.dofs)), dtype=complex)
    for i, rpm in enumerate(speeds_rpm):
        w = rpm * RPM
        out[i] = np.linalg.solve(dynamic_stiffness(system, 1j * w, w), unbalance_force(system, unbalance, w))
    rel, ab = {}, {}
    for name, zp in system.planes:
        rr = rotor_row(system, zp)
        rel[name] = np.abs(out @ (rr - stator_row(system, zp)))
        ab[name] = np.abs(out @ rr)
    return UnbalanceResponse(speeds_rpm, unbalance, out, rel, ab)


# ----------------------------------------------------------------------------------------------- loading
def _num(table: dict, key: str, file, where: str) -> float:
    if key not in table:
        raise DefinitionError(file, f"{where}.{key}", "missing required field")
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise DefinitionError(file, f"{where}.{key}", f"must be a finite number (SI), got {v!r}")
    return float(v)


def load_system(path, *, parameter_set: str = "design") -> PmbSystem:
    """Build the :class:`PmbSystem` of ``parameter_set`` from a ``system.toml`` (format: the example file).

    Parameters
    ----------
    path : path-like
        The TOML file; ring material paths are relative to it.
    parameter_set : str, keyword-only
        A table of ``[parameter_sets]``: ``rotor`` (a ``[rotors]`` name), optional ``pmb_stiffness_scale``
        (multiplies the springs marked ``pmb = true``) and ``ring_temperatures`` ({ring: K}).
    """
    import tomllib
    from pathlib import Path

    from fmus.support.material import load_material
    from fmus.support.ring import RingGeometry

    path = Path(path)
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    sets = data.get("parameter_sets", {})
    if parameter_set not in sets:
        raise DefinitionError(path, "parameter_sets", f"no parameter set {parameter_set!r} (has {sorted(sets)})")
    ps = sets[parameter_set]
    rname = ps.get("rotor")
    if rname not in data.get("rotors", {}):
        raise DefinitionError(path, f"parameter_sets.{parameter_set}.rotor", f"unknown rotor {rname!r}")
    rt = data["rotors"][rname]
    w = f"rotors.{rname}"
    rotor = RigidRotor(*(_num(rt, k, path, w) for k in ("mass", "polar_inertia", "diametral_inertia", "z_cm")))
    st = data["stator"]
    shaft = None
    if "shaft" in st:
        sh = st["shaft"]
        keys = ("root_z", "length", "outer_diameter", "inner_diameter", "youngs_modulus", "density", "tip_mass")
        shaft = FlexibleShaft(
            *(_num(sh, k, path, "stator.shaft") for k in keys),
            damping_ratio=_num(sh, "damping_ratio", path, "stator.shaft") if "damping_ratio" in sh else 0.0,
        )
    stator = Stator(_num(st, "mass", path, "stator"), _num(st, "diametral_inertia", path, "stator"), shaft)
    scale = float(ps.get("pmb_stiffness_scale", 1.0))
    springs, planes = [], []
    for i, sp in enumerate(data.get("springs", [])):
        k = _num(sp, "stiffness", path, f"springs[{i}]")
        z = _num(sp, "z", path, f"springs[{i}]")
        if sp.get("pmb", False):
            k *= scale
            planes.append((sp["name"], z))
        springs.append(MagneticSpring(sp["name"], k, z))
    temps = ps.get("ring_temperatures", {})
    rings = []
    for name, rg in data.get("rings", {}).items():
        w = f"rings.{name}"
        geo = RingGeometry.from_values(
            _num(rg, "outer_diameter", path, w),
            _num(rg, "inner_diameter", path, w),
            _num(rg, "height", path, w),
            file=path,
            field=w,
        )
        support = ViscoelasticSupport(load_material(path.parent / rg["material"]), geo)
        t = float(temps.get(name, _num(rg, "temperature", path, w)))
        rings.append(RingMount(name, support, _num(rg, "z", path, w), t))
    return PmbSystem(rotor, stator, tuple(springs), tuple(rings), tuple(planes))


def load_unbalances(path, *, parameter_set: str = "design") -> tuple[Unbalance, ...]:
    """The unbalance cases named by ``parameter_set`` in ``system.toml`` (``amount`` [kg m], ``z`` [m])."""
    import tomllib

    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    names = data["parameter_sets"][parameter_set].get("unbalances", [])
    table = data.get("unbalances", {})
    out = []
    for name in names:
        if name not in table:
            raise DefinitionError(path, f"parameter_sets.{parameter_set}.unbalances", f"unknown case {name!r}")
        u = table[name]
        w = f"unbalances.{name}"
        phase = _num(u, "phase", path, w) if "phase" in u else 0.0
        out.append(Unbalance(name, _num(u, "amount", path, w), _num(u, "z", path, w), phase))
    return tuple(out)


def peak_response(system: PmbSystem, response: UnbalanceResponse, *, absolute: bool = False):
    """Refine the maximum of a sampled run-up between the grid neighbours of its largest sample.

    A lightly damped resonance (2 % damping: half-power width ~4 % of its speed) falls between grid points;
    a bounded scalar search on the amplitude removes that sampling error.

    Returns
    -------
    (amplitude [m], plane, speed [rpm])
    """
    from scipy.optimize import minimize_scalar

    data = response.absolute_rotor if absolute else response.relative
    _, plane, at = response.maximum(absolute=absolute)
    zp = dict(system.planes)[plane]
    row = rotor_row(system, zp) - (0.0 if absolute else stator_row(system, zp))
    s = response.speeds_rpm
    i = int(np.argmax(data[plane]))
    lo, hi = s[max(i - 1, 0)], s[min(i + 1, s.size - 1)]
    if hi <= lo:
        return float(data[plane][i]), plane, float(at)

    def neg(rpm):
        w = rpm * RPM
        z = np.linalg.solve(dynamic_stiffness(system, 1j * w, w), unbalance_force(system, response.unbalance, w))
        return -abs(row @ z)

    opt = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
    if -opt.fun > data[plane][i]:
        return float(-opt.fun), plane, float(opt.x)
    return float(data[plane][i]), plane, float(at)
