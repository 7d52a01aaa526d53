"""Simplified ship hull: wall-sided, flat-bottomed, with elliptic waterline ends; its mesh and mass data.

Frame (used by every module of :mod:`fmus.ship`): origin at midship on the calm waterline, ``x`` forward
(towards the bow), ``y`` to port, ``z`` up; the free surface is ``z = 0``. The six rigid-body DOFs are, in
this order, surge, sway, heave [m] along ``x, y, z`` and roll, pitch, yaw [rad] about ``x, y, z`` through
the centre of gravity.

Geometry. The hull is a parallel midbody of length ``L_m`` and rectangular section ``B x T`` closed by two
elliptic ends of length ``L_e`` (half-breadth ``b(x) = B/2 cos(phi)`` at ``x = +-(L_m/2 + L_e sin(phi))``),
with vertical sides, a flat bottom and a flat deck at ``z = D - T``. Being wall-sided with a flat bottom,
its block coefficient equals its waterplane coefficient, ``C_B = A_wp / (L B)``, and ``L_e`` is solved so
that the *discretized* waterplane polygon has exactly the requested ``C_B`` (the relation is linear in
``L_e`` for fixed angular stations).

Only one quarter (``x >= 0, y >= 0``) is meshed for the BEM (the hull is symmetric about ``xOz`` and
``yOz``); :func:`full_hull_surface` mirrors it into the whole closed surface that :func:`check_closed`
verifies before anything is computed on it.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class HullParticulars:
    """Main particulars of the hull and of its loading (SI units).

    Attributes
    ----------
    length_pp : float
        Length between perpendiculars L [m].
    breadth : float
        Moulded breadth B [m].
    draft : float
        Draft T [m].
    block_coefficient : float
        C_B = displaced volume / (L B T) [-], in (pi/4 + small, 1).
    depth : float
        Moulded depth D [m] (only closes the mesh above the waterline).
    gm_transverse : float
        Stated transverse metacentric height GM_T [m]; fixes the height of the centre of gravity.
    roll_gyration_radius, pitch_gyration_radius, yaw_gyration_radius : float
        Radii of gyration about the centre of gravity [m].
    rho : float
        Water density [kg/m^3].
    g : float
        Gravity [m/s^2].
    """

    length_pp: float
    breadth: float
    draft: float
    block_coefficient: float
    depth: float
    gm_transverse: float
    roll_gyration_radius: float
    pitch_gyration_radius: float
    yaw_gyration_radius: float
    rho: float = 1025.0
    g: float = 9.81


@dataclass(frozen=True)
class MeshResolution:
    """Panel counts of the quarter-hull mesh.

    Attributes
    ----------
    n_midbody : int
        Panels along the half parallel midbody (``0 <= x <= L_m/2``).
    n_end : int
        Panels along one elliptic end (equal arc length along the waterline ellipse).
    n_bottom : int
        Panels across the half-bottom (and half-deck).
    n_side : int
        Panels down the side, from the waterline to the bottom.
    """

    n_midbody: int = 9
    n_end: int = 10
    n_bottom: int = 4
    n_side: int = 3


@dataclass(frozen=True)
class HullSurface:
    """A polygonal surface: vertices (n, 3) [m] and faces as lists of 3 or 4 vertex indices."""

    vertices: np.ndarray
    faces: tuple[tuple[int, ...], ...]


def _field(table: dict, key: str, file, section: str):
    if key not in table:
        raise DefinitionError(file, f"{section}.{key}", "missing")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DefinitionError(file, f"{section}.{key}", f"must be a finite number, got {value!r}")
    return value


def load_hull_definition(path) -> tuple[HullParticulars, MeshResolution, dict]:
    """Read a hull definition TOML (sections ``[hull]``, ``[loading]``, ``[mesh]``, ``[bem]``).

    Returns
    -------
    particulars : HullParticulars
    resolution : MeshResolution
    bem : dict
        The raw ``[bem]`` table (frequency grid and headings, read by :mod:`fmus.ship.hydrodb`).
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise DefinitionError(path, None, f"cannot read hull definition: {exc}") from exc
    hull, loading = data.get("hull", {}), data.get("loading", {})
    mesh, bem = data.get("mesh", {}), data.get("bem", {})
    p = HullParticulars(
        length_pp=_field(hull, "length_pp", path, "hull"),
        breadth=_field(hull, "breadth", path, "hull"),
        draft=_field(hull, "draft", path, "hull"),
        block_coefficient=_field(hull, "block_coefficient", path, "hull"),
        depth=_field(hull, "depth", path, "hull"),
        gm_transverse=_field(loading, "gm_transverse", path, "loading"),
        roll_gyration_radius=_field(loading, "roll_gyration_radius", path, "loading"),
        pitch_gyration_radius=_field(loading, "pitch_gyration_radius", path, "loading"),
        yaw_gyration_radius=_field(loading, "yaw_gyration_radius", path, "loading"),
        rho=_field(loading, "rho", path, "loading") if "rho" in loading else 1025.0,
        g=_field(loading, "g", path, "loading") if "g" in loading else 9.81,
    )
    res = MeshResolution(**{k: int(_field(mesh, k, path, "mesh")) for k in
                            ("n_midbody", "n_end", "n_bottom", "n_side") if k in mesh})
    validate_particulars(p, file=path)
    return p, res, bem


def validate_particulars(p: HullParticulars, *, file=None) -> None:
    """Raise :class:`DefinitionError` naming the field if the particulars cannot describe this hull form."""
    for name in ("length_pp", "breadth", "draft", "depth", "gm_transverse", "roll_gyration_radius",
                 "pitch_gyration_radius", "yaw_gyration_radius", "rho", "g"):
        if not getattr(p, name) > 0:
            raise DefinitionError(file, name, f"must be > 0, got {getattr(p, name)!r}")
    if p.depth <= p.draft:
        raise DefinitionError(file, "depth", f"must exceed the draft {p.draft} m, got {p.depth}")
    # Elliptic ends of full length L/2 give the fullest-bodied lower bound C_B = pi/4.
    if not (math.pi / 4 < p.block_coefficient < 1.0):
        raise DefinitionError(file, "block_coefficient",
                              f"this hull form needs pi/4 < C_B < 1, got {p.block_coefficient}")


def _end_stations(n_end: int, aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """Stations of a unit-length elliptic end: (s, b), s = sin(phi) in [0, 1], b = cos(phi) in [1, 0].

    The angles are equally spaced in arc length of the ellipse ``(L_e sin phi, B/2 cos phi)`` of axis
    ratio ``aspect = (B/2) / L_e``, so panels keep a similar size round the bilge of the waterline.
    """
    phi_f = np.linspace(0.0, np.pi / 2, 2001)
    ds = np.hypot(np.cos(phi_f), aspect * np.sin(phi_f))
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(phi_f))])
    phi = np.interp(np.linspace(0.0, arc[-1], n_end + 1), arc, phi_f)
    s, b = np.sin(phi), np.cos(phi)
    s[-1], b[-1] = 1.0, 0.0  # exact tip
    return s, b


def _end_aspect(p: HullParticulars) -> float:
    """(B/2) / L_e of the continuous elliptic end with the requested C_B (station spacing only)."""
    return (p.breadth / 2) / (p.length_pp * (1.0 - p.block_coefficient) / (2.0 * (1.0 - np.pi / 4)))


def end_length(p: HullParticulars, res: MeshResolution) -> float:
    """Length L_e [m] of each elliptic end such that the meshed waterplane has exactly ``C_B L B``.

    The polygonal end of unit length and unit half-breadth has area ``a_n`` (trapezoid rule on the
    stations), so ``A_wp = B (L - 2 L_e) + 2 B L_e a_n`` and ``L_e = L (1 - C_B) / (2 (1 - a_n))``.
    """
    s, b = _end_stations(res.n_end, _end_aspect(p))
    a_n = float(np.sum(0.5 * (b[1:] + b[:-1]) * np.diff(s)))
    le = p.length_pp * (1.0 - p.block_coefficient) / (2.0 * (1.0 - a_n))
    if le > p.length_pp / 2:
        raise DefinitionError(None, "block_coefficient", f"C_B {p.block_coefficient} needs ends longer "
                              "than half the ship with this mesh")
    return le


def quarter_hull_surface(p: HullParticulars, res: MeshResolution) -> HullSurface:
    """Mesh of the quarter ``x >= 0, y >= 0`` of the closed hull, outward normals.

    The girth at each station runs from the keel centreline across the bottom, up the side through the
    waterline (a vertex row lies exactly on ``z = 0`` so clipping creates no slivers) to the deck edge and
    back across the deck to the centreline. At the stem, where the half-breadth is zero, quads that lose a
    vertex become triangles.
    """
    le = end_length(p, res)
    half_mid = p.length_pp / 2 - le
    xs_mid = np.linspace(0.0, half_mid, res.n_midbody + 1)
    s, b = _end_stations(res.n_end, _end_aspect(p))
    xs = np.concatenate([xs_mid, half_mid + le * s[1:]])
    half_b = np.concatenate([np.full(xs_mid.size, p.breadth / 2), p.breadth / 2 * b[1:]])

    t, free = p.draft, p.depth - p.draft
    # girth parameter: (y fraction of half-breadth, z) pairs
    u = np.linspace(0.0, 1.0, res.n_bottom + 1)
    girth = [(ui, -t) for ui in u]
    girth += [(1.0, z) for z in np.linspace(-t, 0.0, res.n_side + 1)[1:]]
    girth += [(1.0, free)]
    girth += [(ui, free) for ui in u[::-1][1:]]

    index: dict[tuple, int] = {}
    verts: list[tuple[float, float, float]] = []

    def vid(x, y, z):
        key = (round(x, 6), round(y, 6), round(z, 6))
        if key not in index:
            index[key] = len(verts)
            verts.append((x, y, z))
        return index[key]

    grid = [[vid(x, f * hb, z) for (f, z) in girth] for x, hb in zip(xs, half_b, strict=True)]
    faces = []
    for i in range(len(xs) - 1):
        for j in range(len(girth) - 1):
            # Ordered so that the normal points out of the hull (checked by the signed volume).
            quad = (grid[i][j], grid[i][j + 1], grid[i + 1][j + 1], grid[i + 1][j])
            uniq = tuple(dict.fromkeys(quad))
            if len(uniq) >= 3:
                faces.append(uniq)
    return HullSurface(np.array(verts, dtype=float), tuple(faces))


def _mirror(surface: HullSurface, axis: int) -> HullSurface:
    """Join a surface with its mirror image about the plane ``coordinate[axis] = 0`` (orientation kept)."""
    v = surface.vertices
    vm = v.copy()
    vm[:, axis] *= -1.0
    n = len(v)
    faces = list(surface.faces) + [tuple(n + k for k in f[::-1]) for f in surface.faces]
    allv = np.vstack([v, vm])
    # weld vertices lying on the mirror plane
    keys = np.round(allv, 6)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    remap = first[inverse]
    welded = tuple(tuple(dict.fromkeys(int(remap[k]) for k in f)) for f in faces)
    welded = tuple(f for f in welded if len(f) >= 3)
    used = np.unique(np.concatenate([np.array(f) for f in welded]))
    new = -np.ones(len(allv), dtype=int)
    new[used] = np.arange(used.size)
    return HullSurface(allv[used], tuple(tuple(int(new[k]) for k in f) for f in welded))


def full_hull_surface(p: HullParticulars, res: MeshResolution) -> HullSurface:
    """The whole closed hull surface (quarter mirrored about ``xOz`` then ``yOz``)."""
    return _mirror(_mirror(quarter_hull_surface(p, res), axis=1), axis=0)


def enclosed_volume(surface: HullSurface) -> float:
    """Signed volume [m^3] enclosed by a closed surface (divergence theorem; > 0 for outward normals)."""
    v = surface.vertices
    vol = 0.0
    for f in surface.faces:
        a = v[f[0]]
        for k in range(1, len(f) - 1):  # fan triangulation
            vol += np.dot(a, np.cross(v[f[k]], v[f[k + 1]])) / 6.0
    return float(vol)


def check_closed(surface: HullSurface, *, file=None, field: str = "mesh") -> None:
    """Raise :class:`DefinitionError` unless the surface is closed, consistently oriented and outward.

    Closed: every edge is shared by exactly two faces, traversed in opposite directions (a watertight,
    orientable 2-manifold). Outward: the enclosed volume by the divergence theorem is positive. BEM
    hydrostatics and the waterline integrals silently go wrong on a mesh with holes, so this is checked
    before any computation.
    """
    if len(surface.faces) == 0:
        raise DefinitionError(file, field, "hull mesh has no faces")
    directed: dict[tuple[int, int], int] = {}
    for f in surface.faces:
        for a, b in zip(f, f[1:] + f[:1], strict=True):
            directed[(a, b)] = directed.get((a, b), 0) + 1
    bad_multi = [e for e, c in directed.items() if c > 1]
    if bad_multi:
        raise DefinitionError(file, field, f"hull mesh is not consistently oriented: edge {bad_multi[0]} "
                              f"is traversed {directed[bad_multi[0]]} times in the same direction")
    open_edges = [e for e in directed if (e[1], e[0]) not in directed]
    if open_edges:
        a, b = open_edges[0]
        pa, pb = surface.vertices[a], surface.vertices[b]
        raise DefinitionError(file, field, f"hull mesh is not closed: {len(open_edges)} open edge(s), e.g. "
                              f"from {np.round(pa, 3).tolist()} to {np.round(pb, 3).tolist()} m")
    if enclosed_volume(surface) <= 0:
        raise DefinitionError(file, field, "hull mesh normals point inwards (negative enclosed volume)")


@dataclass(frozen=True)
class HullHydrostatics:
    """Closed-form hydrostatics of the meshed hull (wall-sided, so exact for the polygon).

    Attributes
    ----------
    displaced_volume : float  [m^3]
    mass : float
        Ship mass = rho * displaced volume [kg] (free-floating equilibrium).
    waterplane_area : float  [m^2]
    kb : float
        Height of the centre of buoyancy above the keel [m].
    bm_transverse, bm_longitudinal : float
        Metacentric radii I_T / V, I_L / V [m].
    kg : float
        Height of the centre of gravity above the keel from the stated GM_T [m].
    gm_longitudinal : float  [m]
    centre_of_gravity : (3,) ndarray
        In the ship frame [m].
    """

    displaced_volume: float
    mass: float
    waterplane_area: float
    kb: float
    bm_transverse: float
    bm_longitudinal: float
    kg: float
    gm_longitudinal: float
    centre_of_gravity: np.ndarray


def waterline_polygon(p: HullParticulars, res: MeshResolution) -> np.ndarray:
    """Closed waterline polygon (k, 2) [m] in the (x, y) plane, counter-clockwise."""
    q = quarter_hull_surface(p, res)
    v = q.vertices
    on_wl = v[(np.abs(v[:, 2]) < 1e-9) & (v[:, 1] > 1e-9)]
    on_wl = on_wl[np.argsort(on_wl[:, 0])]
    tip = v[(np.abs(v[:, 2]) < 1e-9) & (np.abs(v[:, 1]) < 1e-9)]
    quarter = np.vstack([on_wl[:, :2], tip[:, :2][np.argmax(tip[:, 0])][None]])
    # quarter goes from midship (x=0, y=B/2) to the stem (x=L/2, y=0); mirror into the full polygon
    q1 = quarter[::-1]                          # stem -> midship, port side forward part (y > 0)
    q2 = np.column_stack([-quarter[1:, 0], quarter[1:, 1]])   # midship -> stern, port side
    q3 = np.column_stack([-q1[1:, 0], -q1[1:, 1]])            # stern -> midship, starboard
    q4 = np.column_stack([quarter[1:-1, 0], -quarter[1:-1, 1]])  # midship -> stem, starboard
    return np.vstack([q1, q2, q3, q4])


def hull_hydrostatics(p: HullParticulars, res: MeshResolution) -> HullHydrostatics:
    """Displacement, waterplane and metacentric data of the meshed hull; KG from the stated GM_T."""
    poly = waterline_polygon(p, res)
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * np.sum(cross)
    # second moments of the polygon about the x axis (I_T) and the y axis (I_L), centroid at the origin
    i_x = np.sum(cross * (y**2 + y * yn + yn**2)) / 12.0
    i_y = np.sum(cross * (x**2 + x * xn + xn**2)) / 12.0
    vol = area * p.draft          # wall-sided, flat bottom
    kb = p.draft / 2
    bm_t, bm_l = i_x / vol, i_y / vol
    kg = kb + bm_t - p.gm_transverse
    cog = np.array([0.0, 0.0, kg - p.draft])
    return HullHydrostatics(vol, p.rho * vol, area, kb, bm_t, bm_l, kg, kb + bm_l - kg, cog)


def rigid_body_mass_matrix(p: HullParticulars, hs: HullHydrostatics) -> np.ndarray:
    """6x6 rigid-body mass matrix about the centre of gravity [kg, kg m^2] (diagonal: port-starboard and
    fore-aft symmetric mass distribution, products of inertia neglected)."""
    m = hs.mass
    return np.diag([m, m, m, m * p.roll_gyration_radius**2, m * p.pitch_gyration_radius**2,
                    m * p.yaw_gyration_radius**2])


def hydrostatic_stiffness(p: HullParticulars, hs: HullHydrostatics) -> np.ndarray:
    """6x6 hydrostatic + gravity restoring matrix about the centre of gravity [N/m, N/rad, N m/rad].

    ``C33 = rho g A_wp``, ``C44 = rho g V GM_T``, ``C55 = rho g V GM_L``; ``C35 = 0`` because the waterplane
    of this fore-aft symmetric hull has its centroid at midship, right above the centre of gravity.
    """
    c = np.zeros((6, 6))
    rg = p.rho * p.g
    c[2, 2] = rg * hs.waterplane_area
    c[3, 3] = rg * hs.displaced_volume * p.gm_transverse
    c[4, 4] = rg * hs.displaced_volume * hs.gm_longitudinal
    return c
