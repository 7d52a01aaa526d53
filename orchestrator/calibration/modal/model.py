"""The FE rotor as an editable file, its modes at the dataset's speeds, the pairing and the residual.

The rotor is kept as the parsed contents of its TOML file (:class:`RotorFile`), in the file's own units, and
every candidate edits those contents; the model is rebuilt through the same loader as a file
(:func:`fmus.rotor.definition.fe_rotor_from_data`), so what is fitted is exactly what the written,
augmented file gives when reloaded.

Pairing (:func:`predict`):

- with mode shapes (every measured mode has components at named stations): per speed, the model modes of the
  measured kind are compared by the modal assurance criterion ``MAC = |phi_m^H phi_a|^2 / (|phi_m|^2
  |phi_a|^2)`` on the ``x`` components at those stations, and paired one to one maximizing the total MAC;
- without: by order within each group of equal speed, kind and (at speed, when given) whirl: the ``i``-th
  lowest measured mode with the ``i``-th lowest model mode of the group, or the model mode of rank
  ``order`` when the dataset gives it (a critical speed measured alone at its speed).

Model modes with a damping ratio above 0.5 (no resonance peak, e.g. modes dominated by journal-bearing
damping) are never partners, as they are never critical speeds in :mod:`fmus.rotor.campbell`.
Repeated roots (the two planes of an axisymmetric rotor at standstill, equal within 1e-6) count as one
model mode. Residual: ``(f_model - f_meas) / sigma_f`` per mode, plus ``(zeta_model - zeta_meas) / sigma_zeta``
where damping was measured; ``chi^2`` is its sum of squares.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from fmus.errors import DefinitionError
from fmus.rotor.definition import FORCE_UNITS, LENGTH_UNITS, MASS_UNITS, fe_rotor_from_data
from fmus.rotor.modal import classify, dof_group_shares, first_order_eig, whirl_indices
from orchestrator.calibration.modal.dataset import ModalDataset

RPM = 2 * np.pi / 60
REPEATED = 1e-6
MAX_PAIR_ZETA = 0.5  # more damped model modes show no resonance peak: never partners (as in campbell)


@dataclass
class RotorFile:
    """Parsed contents of an FE rotor file (``data``, file units) and the size of those units in SI."""

    path: str
    data: dict
    length: float = 1.0
    mass: float = 1.0
    force: float = 1.0

    @classmethod
    def load(cls, path) -> RotorFile:
        from fmus.rotor.definition import _read_toml

        data = _read_toml(path)
        if data.get("kind") != "fe":
            raise DefinitionError(path, "kind", "model updating needs an FE rotor file (kind = 'fe')")
        u = data.get("units", {}) if isinstance(data.get("units", {}), dict) else {}
        rf = cls(str(path), data, LENGTH_UNITS.get(u.get("length", "m"), 1.0),
                 MASS_UNITS.get(u.get("mass", "kg"), 1.0), FORCE_UNITS.get(u.get("force", "N"), 1.0))
        rf.definition()  # validates
        return rf

    def copy(self) -> RotorFile:
        return RotorFile(self.path, copy.deepcopy(self.data), self.length, self.mass, self.force)

    def definition(self):
        return fe_rotor_from_data(self.data, self.path)

    def section_nodes(self) -> list[tuple[int, int]]:
        """First and last node of every ``[[shaft]]`` section."""
        out, n = [], 0
        for s in self.data.get("shaft", []):
            ne = int(s.get("n_elements", 1))
            out.append((n, n + ne))
            n += ne
        return out


@dataclass(frozen=True)
class PairedMode:
    """A measured mode and its model partner (NaN/None when unpaired)."""

    index: int
    frequency_hz: float
    damping_ratio: float
    whirl: str
    mac: float | None = None
    model_rank: int | None = None


@dataclass(frozen=True)
class Prediction:
    """Model modes paired with the data; ``residual`` is the weighted vector, ``chi2`` its squared norm."""

    paired: tuple[PairedMode, ...]
    residual: np.ndarray
    chi2: float
    method: str
    mac_matrix: dict = field(default_factory=dict)  # speed_rpm -> (measured x model MAC, model freqs)
    n_rigid: int = 0


GROUPS = {"lateral": (0, 1, 2, 3), "axial": (4,), "torsion": (5,)}  # DOF positions within a node (6 DOF)


def _decoupled_blocks(model, D, K, kinds):
    """DOF indices of the lateral / axial / torsion groups holding ``kinds``, when the 6-DOF model's matrices
    do not couple those groups with the others (then their modes are exactly the blocks' modes); else None."""
    if kinds is None or len(model.dof_names) != 6 or set(kinds) >= set(GROUPS):
        return None
    pos = np.arange(model.n_dofs) % 6
    inside = np.isin(pos, [q for k in kinds for q in GROUPS[k]])
    for A in (model.M, D, K):
        if np.any(A[np.ix_(inside, ~inside)]) or np.any(A[np.ix_(~inside, inside)]):
            return None
    return [np.flatnonzero(np.isin(pos, GROUPS[k])) for k in sorted(set(kinds))]


def solve_modes(model, speed: float, keep_shapes: bool = False, kinds=None):
    """Modes of the FE ``model`` at ``speed`` [rad/s] (the caller limits BLAS threads once for the whole
    updating run, see :func:`orchestrator.calibration.modal.update.update`).

    ``kinds`` (e.g. ``{"lateral"}``): only modes of those kinds are needed. When the 6-DOF model does not
    couple the lateral, axial and torsion DOF groups (checked on the matrices), only the needed groups are
    solved (exactly the same modes, several times faster); the shapes are returned at full size, zero
    outside the group. Otherwise (or ``kinds`` None) the full problem is solved.
    """
    M, C, G, K = model.matrices(speed)
    D = C + speed * G
    blocks = _decoupled_blocks(model, D, K, kinds)
    if blocks is None:
        lam, vec = _eig(M, C, D, K, speed)
    else:
        parts = [_eig(M[np.ix_(b, b)], C[np.ix_(b, b)], D[np.ix_(b, b)], K[np.ix_(b, b)], speed) for b in blocks]
        lam = np.concatenate([p[0] for p in parts])
        vec = np.zeros((model.n_dofs, lam.size), complex)
        c = 0
        for b, (lb, vb) in zip(blocks, parts, strict=True):
            vec[b, c:c + lb.size] = vb
            c += lb.size
    ix = np.arange(model.n_nodes) * len(model.dof_names)
    return classify(lam, whirl_index=whirl_indices(vec[ix], vec[ix + 1]), shapes=vec if keep_shapes else None,
                    shares=dof_group_shares(model, vec))


def _eig(M, C, D, K, speed):
    if speed == 0 and not np.any(C) and np.array_equal(K, K.T):
        # undamped and symmetric at standstill: the symmetric problem, same modes, several times faster
        w2, phi = sla.eigh(K, M, check_finite=False)
        w = np.sqrt(np.where(w2 > 1e-9 * max(w2.max(), 1.0), w2, 0.0))
        return np.concatenate([1j * w, -1j * w]), np.hstack([phi, phi]).astype(complex)
    return first_order_eig(M, D, K)


def _station_x_rows(model, stations):
    return np.array([model.dof(model.station_node(s), "x") for s in stations])


def _dedupe(res, xrows=None):
    """Indices of the model modes with repeated roots merged: of each group, the member with the most ``x``
    content (``xrows``: the x DOFs), so that shapes compare with x-direction measurements."""
    keep = []
    f = res.frequency_hz
    for i in range(f.size):
        if keep and abs(f[i] - f[keep[-1]]) <= REPEATED * max(f[i], 1e-12) and res.kind[i] == res.kind[keep[-1]]:
            if xrows is not None and res.shapes is not None:
                if np.linalg.norm(res.shapes[xrows, i]) > np.linalg.norm(res.shapes[xrows, keep[-1]]):
                    keep[-1] = i
            continue
        keep.append(i)
    return np.array(keep, int)


class ReducedModes:
    """Ritz-reduced eigensolver for models near a reference model (many candidate evaluations per round).

    Basis, per evaluated model: the reference's lowest undamped modes (symmetric part of ``K`` at standstill)
    plus, for every DOF where the evaluated model's matrices differ from the reference's, the static
    attachment vector ``(K_s + s M)^-1 e_j`` (``s = (2 pi f_max)^2`` makes it regular for free rotors). A
    local change (a section, a bearing, a disk) is then represented to high order, and the reduced problem
    is ``2 (r + |changed DOFs|)`` first-order states instead of ``2 n``.

    The basis size is checked when the solver is made: the reduced modes of the reference itself must give
    the full solve's residual within ``tol`` (in units of the data's sigma); the basis grows until they do,
    and the solver declines (``ok`` False) when it would not be much smaller than the full problem. Only
    the screening and the fitting iterations use it; every reported fit is solved in full.
    """

    def __init__(self, rf: RotorFile, data: ModalDataset, reference: Prediction, *, tol: float = 0.01):
        self.ok = False
        try:
            self._build(rf, data, reference, tol)
        except (sla.LinAlgError, ValueError):  # e.g. a singular mass matrix: the full solve is used
            self.ok = False

    def _build(self, rf, data, reference, tol):
        self.model0 = rf.definition().model()
        self.speeds = sorted({m.speed_rpm for m in data.modes})
        M0, _, _, K0 = self.model0.matrices(0.0)
        Ks = 0.5 * (K0 + K0.T)
        w2, phi = sla.eigh(Ks, M0, check_finite=False)
        f = np.sqrt(np.abs(w2)) / (2 * np.pi)
        fmax = max(m.frequency_hz for m in data.modes)
        self.mats0 = {sp: self.model0.matrices(sp * RPM) for sp in self.speeds}
        # DOFs where the reference itself departs from the undamped standstill problem the modes come from
        # (speed-dependent bearing coefficients, dampers): their attachment vectors are always in the basis
        self.base = {}
        for sp, (_, C, _, K) in self.mats0.items():
            d = (K != Ks) | (C != 0)
            dofs = d.any(0) | d.any(1)
            self.base[sp] = dofs if dofs.sum() <= 0.2 * K0.shape[0] else np.zeros(K0.shape[0], bool)
        self.cho = sla.cho_factor(Ks + (2 * np.pi * fmax) ** 2 * M0, check_finite=False)
        self.ok = False
        self._own = (None, None)
        n = self.model0.n_dofs
        r = int(np.searchsorted(f, 3 * fmax)) + 2 * len(data.modes) + 8
        while r < 0.4 * n:
            self.phi = phi[:, :r]
            self.ok = True
            p = predict(rf, data, model=self.model0, solver=self)
            if p.residual.shape == reference.residual.shape and np.max(np.abs(p.residual - reference.residual)) < tol:
                return
            self.ok = False
            r *= 2

    def solve(self, model, speed_rpm: float, keep_shapes: bool, kinds):
        """Modes of ``model`` (same DOFs as the reference) at ``speed_rpm`` [rpm] in the reduced basis, as
        :func:`solve_modes` returns them (shapes at full size); ``kinds`` is accepted for the same call and not
        needed (the reduced problem is small whatever the groups)."""
        M, C, G, K = model.matrices(speed_rpm * RPM)
        M0, C0, G0, K0 = self.mats0[speed_rpm]
        speed = speed_rpm * RPM
        base = self.base[speed_rpm]
        diff = np.zeros_like(base)
        for A, B in ((M, M0), (C, C0), (G, G0), (K, K0)):
            d = A != B
            diff |= d.any(0) | d.any(1)
        r = self.phi.shape[1]
        if (diff & ~base).sum() <= r:  # a local change: attachment vectors at the changed DOFs
            E = np.zeros((M.shape[0], int((diff | base).sum())))
            E[np.flatnonzero(diff | base), np.arange(E.shape[1])] = 1.0
            T = np.hstack([self.phi, sla.cho_solve(self.cho, E)])
        else:  # a spread-out change: the model's own lowest undamped modes (symmetric, partial solve)
            if self._own[0] is not model:
                Ms, _, _, Ks = model.matrices(0.0)
                self._own = (model, sla.eigh(0.5 * (Ks + Ks.T), Ms, subset_by_index=[0, r - 1],
                                             check_finite=False)[1])
            E = np.zeros((M.shape[0], int(base.sum())))
            E[np.flatnonzero(base), np.arange(E.shape[1])] = 1.0
            T = np.hstack([self._own[1], sla.cho_solve(self.cho, E)])
        Q = np.linalg.qr(T)[0]
        Mr, Cr, Gr, Kr = (Q.T @ A @ Q for A in (M, C, G, K))
        Mr = 0.5 * (Mr + Mr.T)
        if np.array_equal(K, K.T):
            Kr = 0.5 * (Kr + Kr.T)
        if speed == 0 and not np.any(C) and np.array_equal(K, K.T):
            lam, vr = _eig(Mr, np.zeros_like(Mr), np.zeros_like(Mr), Kr, 0.0)
        else:
            lam, vr = first_order_eig(Mr, Cr + speed * Gr, Kr)
        vec = Q @ vr
        ix = np.arange(model.n_nodes) * len(model.dof_names)
        return classify(lam, whirl_index=whirl_indices(vec[ix], vec[ix + 1]),
                        shapes=vec if keep_shapes else None, shares=dof_group_shares(model, vec))


def predict(rf: RotorFile, data: ModalDataset, *, model=None, solver: ReducedModes | None = None) -> Prediction:
    """Model modes at the dataset's speeds, paired with the measured ones (see the module docstring).

    ``solver``: a :class:`ReducedModes` around a nearby reference model (its ``ok`` True) solves the modes in
    a reduced basis; else (or for a model of another size) the full problem is solved."""
    if model is None:
        d = rf.definition()
        try:
            model = d.model()
        except ValueError as exc:
            raise DefinitionError(rf.path, None, str(exc)) from None
    use_mac = data.has_shapes
    stations = sorted({s for m in data.modes for s in m.shape})
    rows = _station_x_rows(model, stations) if use_mac else None
    paired: list[PairedMode | None] = [None] * len(data.modes)
    macs = {}
    n_rigid = 0
    for speed in sorted({m.speed_rpm for m in data.modes}):
        if solver is not None and solver.ok and model.n_dofs == solver.model0.n_dofs:
            res = solver.solve(model, speed, True, {m.kind for m in data.modes})
        else:
            res = solve_modes(model, speed * RPM, keep_shapes=True, kinds={m.kind for m in data.modes})
        if speed == 0:
            n_rigid = res.n_rigid
        keep = _dedupe(res, np.arange(model.n_nodes) * len(model.dof_names))
        idx_meas = [i for i, m in enumerate(data.modes) if m.speed_rpm == speed]
        for kind in {data.modes[i].kind for i in idx_meas}:
            ok = [res.kind[j] == kind and res.damping_ratio[j] <= MAX_PAIR_ZETA for j in keep]
            cand = keep[np.array(ok, bool)] if keep.size else keep
            group = [i for i in idx_meas if data.modes[i].kind == kind]
            if use_mac:
                _pair_mac(data, res, cand, group, rows, stations, paired, macs, speed)
            else:
                _pair_order(data, res, cand, group, speed, paired)
    r = []
    for i, m in enumerate(data.modes):
        p = paired[i]
        if p is None:
            paired[i] = p = PairedMode(i, np.nan, np.nan, "none")
        r.append((p.frequency_hz - m.frequency_hz) / m.uncertainty_hz if np.isfinite(p.frequency_hz) else 1e3)
        if m.damping_ratio is not None:
            z = p.damping_ratio
            r.append((z - m.damping_ratio) / m.damping_uncertainty if np.isfinite(z) else 1e3)
    r = np.array(r)
    return Prediction(tuple(paired), r, float(r @ r), "MAC" if use_mac else "order", macs, n_rigid)


def _pair_mac(data, res, cand, group, rows, stations, paired, macs, speed):
    if cand.size == 0:
        return
    cand = cand[: 2 * len(group) + 6]  # the partners are among the low modes; keeps the MAC matrix readable
    meas = np.array([[data.modes[i].shape.get(s, 0.0) for s in stations] for i in group]).T  # (st, g)
    model_x = res.shapes[np.ix_(rows, cand)]  # (st, c)
    num = np.abs(meas.T @ model_x) ** 2
    den = np.outer(np.sum(meas**2, 0), np.sum(np.abs(model_x) ** 2, 0))
    mac = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
    # prefer MAC; a small frequency term breaks ties between modes of equal shape (e.g. FW/BW pairs)
    fm = np.array([data.modes[i].frequency_hz for i in group])
    dist = np.abs(np.log(res.frequency_hz[cand][None, :] / fm[:, None]))
    r, c = linear_sum_assignment(-(mac - 0.05 * np.minimum(dist, 1.0)))
    for a, b in zip(r, c, strict=True):
        j = cand[b]
        paired[group[a]] = PairedMode(group[a], float(res.frequency_hz[j]), float(res.damping_ratio[j]),
                                      res.whirl[j], float(mac[a, b]), int(b) + 1)
    macs[speed] = (mac, res.frequency_hz[cand], [group[a] for a in range(len(group))])


def _pair_order(data, res, cand, group, speed, paired):
    by_whirl = {}
    for i in group:
        w = data.modes[i].whirl if speed > 0 and data.modes[i].whirl in ("forward", "backward") else None
        by_whirl.setdefault(w, []).append(i)
    for w, members in by_whirl.items():
        sel = cand if w is None else cand[np.array([res.whirl[j] == w for j in cand], bool)]
        members = sorted(members, key=lambda i: data.modes[i].frequency_hz)
        explicit = [i for i in members if data.modes[i].order]
        rank = 0
        for i in members:
            o = data.modes[i].order
            if i in explicit:
                k = o - 1
            else:
                k = rank
                rank += 1
            if k < sel.size:
                j = sel[k]
                paired[i] = PairedMode(i, float(res.frequency_hz[j]), float(res.damping_ratio[j]), res.whirl[j],
                                       None, k + 1)


def check_compatible(rf: RotorFile, data: ModalDataset) -> None:
    """One-line errors for a dataset that cannot belong to this rotor (stations, support condition)."""
    d = rf.definition()
    for i, ch in enumerate(data.frf):
        for key in ("force", "response"):
            if getattr(ch, key) not in d.stations:
                known = ", ".join(d.stations) or "none"
                raise DefinitionError(data.file, f"frf[{i}].{key}",
                                      f"station {getattr(ch, key)!r} not in the rotor {rf.path} (stations: {known})")
    for i, m in enumerate(data.modes):
        for s in m.shape:
            if s not in d.stations:
                known = ", ".join(d.stations) or "none"
                raise DefinitionError(data.file, f"modes[{i}].shape.{s}",
                                      f"station not in the rotor {rf.path} (stations: {known})")
    model = d.model()
    res = solve_modes(model, 0.0)
    if data.condition == "free-free" and res.n_rigid == 0:
        raise DefinitionError(data.file, "condition", f"a free-free dataset, but the rotor {rf.path} is supported "
                              "(no rigid-body modes): give the rotor without its bearings")
    if data.condition == "supported" and res.n_rigid > 0 and any(m.kind == "lateral" for m in data.modes):
        raise DefinitionError(data.file, "condition", f"a supported dataset, but the rotor {rf.path} has "
                              f"{res.n_rigid} rigid-body modes (no bearings)")
