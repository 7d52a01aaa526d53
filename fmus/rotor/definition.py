"""Rotor definition files (TOML): loading and validation. The format is documented in ``docs/rotor.md``.

Two kinds:

- ``kind = "fe"``: shaft sections, materials, disks, point masses, bearings, supports/couplings,
  rotational springs, named stations and a ``[reduction]`` table; gives a :class:`RotorDefinition`.
- ``kind = "modal"``: a modal state space in source units with the SI conversion factors; gives a
  :class:`~fmus.rotor.modal_import.ModalStateSpace`.

Lengths, masses and forces of an FE file may be written in the units named in ``[units]`` (``length``:
m, mm, in; ``mass``: kg, g, lb; ``force``: N, lbf); the loader converts them to SI once. Materials are
always SI (Pa, kg/m^3). Every bad value raises :class:`fmus.errors.DefinitionError` naming the file and
the dotted field (``shaft[2].length``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError
from fmus.rotor.assembly import RotorModel, ShaftElements, assemble
from fmus.rotor.elements import (
    EXTRAPOLATIONS,
    INTERPOLATIONS,
    RPM,
    Connection,
    Disk,
    PointMass,
    bearing,
    diagonal_connection,
)
from fmus.rotor.magnetic_bearing import MagneticBearing
from fmus.rotor.modal_import import ModalStateSpace
from fmus.rotor.timoshenko import AXIAL_TORSION_DOFS, LATERAL_DOFS

MAX_FILE_BYTES = 10_000_000  # refused up front: a rotor file is a few kB
MAX_MAGNITUDE = 1e20  # largest number accepted in any field (stiffnesses of rigid links are ~1e12-1e15)
MAX_INTEGER = 100_000
MAX_ELEMENTS = 1000  # shaft elements in total
MAX_YOUNGS_MODULUS = 1.5e12  # Pa; diamond is 1.2e12
MAX_LENGTH = 1000.0  # m, any length or diameter after unit conversion
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "in": 0.0254}
MASS_UNITS = {"kg": 1.0, "g": 1e-3, "lb": 0.45359237}
FORCE_UNITS = {"N": 1.0, "lbf": 4.4482216152605}
ROTATIONAL_DOFS = ("theta_x", "theta_y", "theta_z")


@dataclass(frozen=True)
class ReductionSpec:
    """The ``[reduction]`` table: stations used as inputs/outputs and the reduced size.

    ``method`` is "modal" (truncation to ``n_modes`` undamped modes, rigid-body modes included) or
    "guyan" (static condensation to the lateral DOFs of the input/output stations). ``speed_rpm`` is the
    speed at which speed-dependent coefficients are frozen. ``planar`` keeps only the ``x`` channels.
    """

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    n_modes: int = 10
    method: str = "modal"
    speed_rpm: float = 0.0
    planar: bool = False


@dataclass(frozen=True)
class RotorDefinition:
    """A validated FE rotor definition in SI units; :meth:`model` assembles it."""

    file: str
    name: str
    shaft: ShaftElements
    disks: tuple[Disk, ...]
    point_masses: tuple[PointMass, ...]
    connections: tuple[Connection, ...]
    stations: dict
    six_dof: bool
    shear: bool
    rotary_inertia: bool
    reduction: ReductionSpec | None
    description: str = ""
    metadata: dict = field(default_factory=dict)
    magnetic_bearings: tuple[MagneticBearing, ...] = ()

    def model(self) -> RotorModel:
        return assemble(
            self.shaft,
            disks=self.disks,
            point_masses=self.point_masses,
            connections=self.connections,
            magnetic_bearings=self.magnetic_bearings,
            stations=self.stations,
            six_dof=self.six_dof,
            shear=self.shear,
            rotary_inertia=self.rotary_inertia,
            name=self.name,
        )

    @property
    def node_z(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.shaft.length)])


class _Table:
    """Field access with validation on one TOML table; records used keys to reject unknown ones."""

    def __init__(self, file, where, data):
        self.file, self.where = file, where
        if not isinstance(data, dict):
            raise DefinitionError(file, where, f"must be a table, got {type(data).__name__}")
        self.data = data
        self.used = set()

    def _path(self, name):
        return f"{self.where}.{name}" if self.where else name

    def error(self, name, message):
        return DefinitionError(self.file, self._path(name), message)

    def has(self, name):
        return name in self.data

    def raw(self, name, default=None, *, required=False):
        self.used.add(name)
        if name not in self.data:
            if required:
                raise self.error(name, "missing required field")
            return default
        return self.data[name]

    def number(self, name, default=None, *, required=False, positive=False, nonneg=False):
        v = self.raw(name, default, required=required)
        if v is None:
            return None
        return self._num(name, v, positive=positive, nonneg=nonneg)

    def _num(self, name, v, *, positive=False, nonneg=False):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(name, f"must be a number, got {v!r}")
        if isinstance(v, int) and abs(v) > MAX_MAGNITUDE:
            raise self.error(name, f"number too large ({len(str(abs(v)))} digits)")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(name, f"must be finite, got {v}")
        if abs(v) > MAX_MAGNITUDE:
            raise self.error(name, f"implausibly large ({v:g}; at most {MAX_MAGNITUDE:g} in any unit)")
        if positive and v <= 0:
            raise self.error(name, f"must be > 0, got {v:g}")
        if nonneg and v < 0:
            raise self.error(name, f"must be >= 0, got {v:g}")
        return v

    def numbers(self, name, default=None, *, required=False):
        """A number or a list of numbers, as a 1-D array."""
        v = self.raw(name, default, required=required)
        if v is None:
            return None
        vals = v if isinstance(v, list) else [v]
        return np.array(
            [self._num(f"{name}[{i}]" if isinstance(v, list) else name, x) for i, x in enumerate(vals)]
        )

    def matrix(self, name, *, required=True):
        v = self.raw(name, required=required)
        if not isinstance(v, list) or not v or not all(isinstance(r, list) for r in v):
            raise self.error(name, "must be a list of rows (list of lists of numbers)")
        if len({len(r) for r in v}) != 1:
            raise self.error(name, "rows have different lengths")
        return np.array(
            [[self._num(f"{name}[{i}][{j}]", x) for j, x in enumerate(r)] for i, r in enumerate(v)]
        )

    def string(self, name, default=None, *, required=False, choices=None):
        v = self.raw(name, default, required=required)
        if v is None:
            return None
        if not isinstance(v, str):
            raise self.error(name, f"must be a string, got {v!r}")
        if choices and v not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}; got {v!r}")
        return v

    def strings(self, name, default=(), *, required=False):
        v = self.raw(name, default, required=required)
        if not isinstance(v, (list, tuple)) or not all(isinstance(s, str) for s in v):
            raise self.error(name, "must be a list of strings")
        return tuple(v)

    def boolean(self, name, default):
        v = self.raw(name, default)
        if not isinstance(v, bool):
            raise self.error(name, f"must be true or false, got {v!r}")
        return v

    def integer(self, name, default=None, *, required=False, minimum=None):
        v = self.raw(name, default, required=required)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(name, f"must be an integer, got {v!r}")
        if minimum is not None and v < minimum:
            raise self.error(name, f"must be >= {minimum}, got {v}")
        if abs(v) > MAX_INTEGER:
            raise self.error(name, f"must be <= {MAX_INTEGER}, got a {len(str(abs(v)))}-digit number")
        return v

    def table(self, name, *, required=False):
        v = self.raw(name, None, required=required)
        return None if v is None else _Table(self.file, self._path(name), v)

    def array_of_tables(self, name):
        v = self.raw(name, [])
        if not isinstance(v, list):
            raise self.error(name, "must be an array of tables ([[...]])")
        return [_Table(self.file, f"{self._path(name)}[{i}]", t) for i, t in enumerate(v)]

    def finish(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.error(
                unknown[0], f"unknown key {unknown[0]!r} (allowed: {', '.join(sorted(self.used))})"
            )


def _read_toml(path):
    path = Path(path)
    if path.is_dir():
        raise DefinitionError(path, None, "is a directory, not a rotor file")
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise DefinitionError(path, None, "file not found") from None
    if size > MAX_FILE_BYTES:
        raise DefinitionError(path, None, f"file of {size / 1e6:.0f} MB refused (a rotor file is at most "
                              f"{MAX_FILE_BYTES // 1_000_000} MB)")
    try:
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8")
    except FileNotFoundError:
        raise DefinitionError(path, None, "file not found") from None
    except UnicodeDecodeError as exc:
        raise DefinitionError(path, None, f"not a UTF-8 text file (byte {exc.start}: binary, or another "
                              "encoding such as latin-1; save it as UTF-8)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DefinitionError(path, None, f"invalid TOML: {exc}") from None
    except RecursionError:
        raise DefinitionError(path, None, "invalid TOML: nesting too deep") from None


def load_rotor(path) -> RotorDefinition | ModalStateSpace:
    """Load and validate a rotor definition file.

    Returns a :class:`RotorDefinition` for ``kind = "fe"`` and a
    :class:`~fmus.rotor.modal_import.ModalStateSpace` for ``kind = "modal"``.
    """
    path = Path(path)
    root = _Table(str(path), "", _read_toml(path))
    kind = root.string("kind", required=True, choices=("fe", "modal"))
    return _load_fe(root) if kind == "fe" else _load_modal(root)


def fe_rotor_from_data(data: dict, file: str) -> RotorDefinition:
    """Validate an already parsed ``kind = "fe"`` rotor table (as :func:`load_rotor` reads a file).

    For tools that edit a rotor file's contents (model updating) and need exactly what reloading the
    edited file would give.
    """
    root = _Table(str(file), "", data)
    if root.string("kind", required=True, choices=("fe", "modal")) != "fe":
        raise root.error("kind", "must be 'fe' here")
    return _load_fe(root)


def _load_modal(root: _Table) -> ModalStateSpace:
    name = root.string("name", "")
    description = root.string("description", "")
    metadata = root.raw("metadata", {})
    units = root.table("units", required=True)
    f2n = units.number("force_to_newton", required=True, positive=True)
    l2m = units.number("length_to_metre", required=True, positive=True)
    units.finish()
    m = root.table("modal", required=True)
    k = m.numbers("stiffness", required=True)
    c = m.numbers("damping", required=True)
    if c.size != k.size:
        raise m.error("damping", f"has {c.size} entries, stiffness has {k.size}")
    if (k < 0).any():
        raise m.error("stiffness", "modal stiffness must be >= 0")
    inputs = m.strings("inputs", required=True)
    outputs = m.strings("outputs", required=True)
    B = m.matrix("input_shapes")
    C = m.matrix("output_shapes")
    gyro = m.matrix("gyroscopic") if m.has("gyroscopic") else None
    m.finish()
    if B.shape != (k.size, len(inputs)):
        raise root.error(
            "modal.input_shapes", f"must be {k.size} rows x {len(inputs)} columns, got {B.shape}"
        )
    if C.shape != (len(outputs), k.size):
        raise root.error(
            "modal.output_shapes", f"must be {len(outputs)} rows x {k.size} columns, got {C.shape}"
        )
    for i, s in enumerate(inputs):
        if not s.endswith((".Fx", ".Fy")):
            raise root.error(f"modal.inputs[{i}]", f"input {s!r} must be named '<station>.Fx' or '.Fy'")
    for i, s in enumerate(outputs):
        if not s.endswith((".x", ".y")):
            raise root.error(f"modal.outputs[{i}]", f"output {s!r} must be named '<station>.x' or '.y'")
    root.finish()
    return ModalStateSpace(k, c, B, C, inputs, outputs, f2n, l2m, gyro, name, description, dict(metadata))


def _diameter_pair(t: _Table, key: str, *, required: bool) -> tuple[float, float]:
    """A section diameter as ``(left, right)`` in file units: a number (uniform) or ``[left, right]``."""
    v = t.raw(key, None, required=required)
    if v is None:
        return 0.0, 0.0
    if isinstance(v, list):
        if len(v) != 2:
            raise t.error(key, f"must be a number or [left, right] (two numbers), got {len(v)} values")
        pair = tuple(t._num(f"{key}[{i}]", x) for i, x in enumerate(v))
    else:
        pair = (t._num(key, v),) * 2
    for i, x in enumerate(pair):
        name = f"{key}[{i}]" if isinstance(v, list) else key
        if key == "outer_diameter" and x <= 0:
            raise t.error(name, f"must be > 0, got {x:g}")
        if x < 0:
            raise t.error(name, f"must be >= 0, got {x:g}")
    return pair


def _magnetic_bearing(t: _Table, node: int, fu: float, lu: float) -> MagneticBearing:
    """A ``[[magnetic_bearings]]`` table (docs/rotor.md): actuator gains and a PID or a transfer function."""
    name = t.string("name", "")
    k_i = t.number("current_gain", required=True, positive=True) * fu  # [N/A]
    k_x = t.number("position_stiffness", required=True) * fu / lu  # [N/m]
    if k_x > 0:
        raise t.error("position_stiffness", f"must be <= 0 (the negative stiffness k_x of F = k_i i - k_x x), "
                      f"got {k_x:g} N/m")
    k_s = t.number("sensor_gain", 1.0, positive=True) / lu  # [V/m]
    k_a = t.number("amplifier_gain", 1.0, positive=True)  # [A/V]
    if t.has("pid") == t.has("controller"):
        raise t.error("pid", "give exactly one of pid = {kp, ki, kd, tf} or controller = {numerator, "
                      "denominator}")
    if t.has("pid"):
        p = t.table("pid")
        gains = {k: p.number(k, 0.0) for k in ("kp", "ki", "kd")}
        tf = p.number("tf", 0.0, nonneg=True)
        p.finish()
        if not any(gains.values()):
            raise p.error("kp", "the PID has no gain (give kp, ki and/or kd)")
        amb = MagneticBearing.pid(node, current_gain=k_i, position_stiffness=k_x, sensor_gain=k_s,
                                  amplifier_gain=k_a, tf=tf, name=name, **gains)
    else:
        c = t.table("controller")
        num = c.numbers("numerator", required=True)
        den = c.numbers("denominator", required=True)
        c.finish()
        num, den = np.trim_zeros(num, "f"), np.trim_zeros(den, "f")
        if den.size == 0:
            raise c.error("denominator", "is zero")
        if num.size == 0:
            raise c.error("numerator", "is zero (no control: the magnet alone is unstable)")
        if num.size > den.size:
            raise c.error("numerator", f"improper transfer function: numerator degree {num.size - 1} > "
                          f"denominator degree {den.size - 1} (add the roll-off poles of the real controller)")
        if den.size > 21:
            raise c.error("denominator", f"degree {den.size - 1}; at most 20")
        amb = MagneticBearing(node, k_i, k_x, k_s, k_a, tuple(num.tolist()), tuple(den.tolist()), 0.0, name)
    t.finish()
    return amb


def _unit(units, name, table, default):
    if units is None:
        return table[default]
    u = units.string(name, default, choices=tuple(table))
    return table[u]


def _load_fe(root: _Table) -> RotorDefinition:
    file = root.file
    name = root.string("name", "")
    description = root.string("description", "")
    metadata = root.raw("metadata", {})
    dofs_per_node = root.integer("dofs_per_node", 4)
    if dofs_per_node not in (4, 6):
        raise root.error("dofs_per_node", f"must be 4 or 6, got {dofs_per_node}")
    six = dofs_per_node == 6
    dof_names = LATERAL_DOFS + (AXIAL_TORSION_DOFS if six else ())
    units = root.table("units")
    lu = _unit(units, "length", LENGTH_UNITS, "m")
    mu = _unit(units, "mass", MASS_UNITS, "kg")
    fu = _unit(units, "force", FORCE_UNITS, "N")
    if units:
        units.finish()
    opts = root.table("options")
    shear = opts.boolean("shear", True) if opts else True
    rot = opts.boolean("rotary_inertia", True) if opts else True
    if opts:
        opts.finish()

    materials = {}
    for t in root.array_of_tables("materials"):
        mname = t.string("name", required=True)
        if mname in materials:
            raise t.error("name", f"duplicate material name {mname!r} (each name once)")
        E = t.number("youngs_modulus", required=True, positive=True)
        if E > MAX_YOUNGS_MODULUS:
            raise t.error("youngs_modulus", f"{E:g} Pa is not a material (at most {MAX_YOUNGS_MODULUS:g} Pa)")
        rho = t.number("density", required=True, nonneg=True)
        nu = t.number("poisson", None)
        Gm = t.number("shear_modulus", None, positive=True)
        if nu is None and Gm is None:
            raise t.error("poisson", "missing required field (give poisson or shear_modulus)")
        if nu is not None and Gm is not None and abs(E / (2 * Gm) - 1 - nu) > 1e-3:
            raise t.error("shear_modulus", f"inconsistent with youngs_modulus and poisson: E / (2 (1 + nu)) = "
                          f"{E / (2 * (1 + nu)):g} Pa, given {Gm:g} Pa (give one of them)")
        if nu is None:
            nu = E / (2 * Gm) - 1
        if Gm is None:
            Gm = E / (2 * (1 + nu))
        if not -1 < nu < 0.5:
            raise t.error("poisson", f"must be in (-1, 0.5), got {nu:g}")
        t.finish()
        materials[mname] = (E, Gm, rho, nu)
    if not materials:
        raise root.error("materials", "missing required field (at least one [[materials]] table)")

    cols = {k: [] for k in ("length", "outer_d", "inner_d", "E", "G", "density", "poisson", "stiff_d", "alpha",
                            "beta", "outer_d_r", "inner_d_r")}
    sections = root.array_of_tables("shaft")
    if not sections:
        raise root.error("shaft", "missing required field (at least one [[shaft]] section)")
    for t in sections:
        L = t.number("length", required=True, positive=True) * lu
        od_l, od_r = _diameter_pair(t, "outer_diameter", required=True)
        id_l, id_r = _diameter_pair(t, "inner_diameter", required=False)
        od_l, od_r, id_l, id_r = od_l * lu, od_r * lu, id_l * lu, id_r * lu
        tapered = od_l != od_r or id_l != id_r
        if tapered and t.has("stiffness_diameter"):
            raise t.error("stiffness_diameter", "is not available on a tapered section (outer_diameter or "
                          "inner_diameter given as [left, right]); split it into uniform sections")
        do, di = od_l, id_l
        ks = t.number("stiffness_diameter", None, positive=True)
        ks = do if ks is None else ks * lu
        for key, val in (("length", L), ("outer_diameter", max(od_l, od_r)), ("stiffness_diameter", ks)):
            if val > MAX_LENGTH:
                raise t.error(key, f"{val:g} m is not a rotor dimension (at most {MAX_LENGTH:g} m)")
        if tapered:
            for end, o, i in (("left", od_l, id_l), ("right", od_r, id_r)):
                if i >= o:
                    raise t.error("inner_diameter", f"must be smaller than the outer diameter at the {end} end "
                                  f"({i:g} >= {o:g} m)")
        elif di >= min(do, ks):
            raise t.error("inner_diameter", f"must be smaller than the outer diameter ({di:g} >= {do:g} m)")
        matname = t.string("material", required=True)
        if matname not in materials:
            raise t.error("material", f"unknown material {matname!r}; defined: {', '.join(materials)}")
        ne = t.integer("n_elements", 1, minimum=1)
        t.string("name", "")
        alpha = t.number("damping_alpha", 0.0, nonneg=True)  # [1/s], SI whatever [units] says
        beta = t.number("damping_beta", 0.0, nonneg=True)  # [s]
        t.finish()
        E, Gm, rho, nu = materials[matname]
        for k, v in zip(cols, (L / ne, do, di, E, Gm, rho, nu, ks, alpha, beta, do, di), strict=True):
            cols[k].extend([v] * ne)
        if tapered:
            # the section's elements share the linear variation: element e spans xi = e/ne .. (e+1)/ne
            xi = np.arange(ne + 1) / ne
            od, idm = od_l + (od_r - od_l) * xi, id_l + (id_r - id_l) * xi
            for k, v in (("outer_d", od[:-1]), ("outer_d_r", od[1:]), ("inner_d", idm[:-1]),
                         ("inner_d_r", idm[1:]), ("stiff_d", od[:-1])):
                cols[k][-ne:] = v.tolist()
    if len(cols["length"]) > MAX_ELEMENTS:
        raise root.error("shaft", f"{len(cols['length'])} elements in total; at most {MAX_ELEMENTS} (dense "
                         "matrices: memory grows with the square)")
    arr = {k: np.array(v) for k, v in cols.items()}
    shaft = ShaftElements(
        arr["length"],
        arr["outer_d"],
        arr["inner_d"],
        arr["E"],
        arr["G"],
        arr["density"],
        arr["poisson"],
        arr["stiff_d"],
        arr["alpha"] if arr["alpha"].any() else None,
        arr["beta"] if arr["beta"].any() else None,
        *((arr["outer_d_r"], arr["inner_d_r"]) if (arr["outer_d_r"] != arr["outer_d"]).any()
          or (arr["inner_d_r"] != arr["inner_d"]).any() else (None, None)),
    )
    node_z = np.concatenate([[0.0], np.cumsum(shaft.length)])
    n_nodes = node_z.size

    def node_of(t: _Table, key="node", pos_key="position", *, required=True):
        if t.has(key) and t.has(pos_key):
            raise t.error(pos_key, f"give either {key} or {pos_key}, not both")
        if t.has(key):
            n = t.integer(key)
            if not 0 <= n < n_nodes:
                raise t.error(key, f"node {n} does not exist (the rotor has nodes 0..{n_nodes - 1})")
            return n
        if t.has(pos_key):
            z = t.number(pos_key) * lu
            j = int(np.argmin(np.abs(node_z - z)))
            if abs(node_z[j] - z) > 1e-6 * max(1.0, node_z[-1]):
                raise t.error(
                    pos_key,
                    f"position {z:g} m is not at a node (nearest node {j} at "
                    f"{node_z[j]:g} m); split the shaft sections there",
                )
            return j
        if required:
            raise t.error(key, f"missing required field ({key} or {pos_key})")
        return None

    disks = []
    for t in root.array_of_tables("disks"):
        n = node_of(t)
        dname = t.string("name", "")
        if t.has("mass"):
            mass = t.number("mass", positive=True) * mu
            Id = t.number("Id", required=True, nonneg=True) * mu * lu**2
            Ip = t.number("Ip", required=True, nonneg=True) * mu * lu**2
            disks.append(Disk(n, mass, Id, Ip, dname))
        else:
            do = t.number("outer_diameter", required=True, positive=True) * lu
            di = t.number("inner_diameter", 0.0, nonneg=True) * lu
            th = t.number("thickness", required=True, positive=True) * lu
            if di >= do:
                raise t.error("inner_diameter", f"must be smaller than outer_diameter ({di:g} >= {do:g} m)")
            if max(do, th) > MAX_LENGTH:
                raise t.error("outer_diameter", f"not a disk dimension (at most {MAX_LENGTH:g} m)")
            matname = t.string("material", required=True)
            if matname not in materials:
                raise t.error("material", f"unknown material {matname!r}")
            disks.append(
                Disk.from_geometry(
                    n, outer_d=do, inner_d=di, thickness=th, density=materials[matname][2], name=dname
                )
            )
        t.finish()

    pms = []
    for t in root.array_of_tables("point_masses"):
        n = node_of(t)
        pms.append(PointMass(n, t.number("mass", required=True, positive=True) * mu, t.string("name", "")))
        t.finish()

    cons = []
    kt, ct = fu / lu, fu / lu  # N/m and N s/m per file unit
    for t in root.array_of_tables("bearings"):
        n = node_of(t)
        n2 = node_of(t, "node2", "position2", required=False)
        if n2 == n:
            raise t.error("node2", f"is the bearing's own node {n} (omit node2 for a bearing to ground)")
        sp = t.numbers("speeds_rpm", None)
        if sp is not None and sp.size == 0:
            raise t.error("speeds_rpm", "is an empty list (omit it for constant coefficients)")
        coef = {}
        for key in ("kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy"):
            v = t.numbers(key, None, required=key in ("kxx", "kyy"))
            if v is not None and v.size == 0:
                raise t.error(key, "is an empty list")
            coef[key] = np.zeros(1) if v is None else v * (kt if key[0] == "k" else ct)
            if v is not None and v.size > 1 and (sp is None or v.size != sp.size):
                raise t.error(key, f"has {v.size} values; speeds_rpm must list as many speeds")
        if sp is not None and (np.diff(sp) <= 0).any():
            raise t.error("speeds_rpm", "must be strictly increasing")
        interp = t.string("interpolation", "linear", choices=INTERPOLATIONS)
        extrap = t.string("extrapolation", "clamp", choices=EXTRAPOLATIONS)
        if sp is None:
            for key in ("interpolation", "extrapolation"):
                if t.has(key):
                    raise t.error(key, "applies to a speed table only (give speeds_rpm)")
        cons.append(
            bearing(n, node2=n2, speeds=None if sp is None else sp * RPM, name=t.string("name", ""),
                    interpolation=interp, extrapolation=extrap, source=(file, t.where), **coef)
        )
        t.finish()

    def per_dof(t, key):
        sub = t.table(key)
        if sub is None:
            return {}
        out = {}
        for d in list(sub.data):
            if d not in dof_names:
                raise sub.error(
                    d, f"unknown DOF {d!r} (this {dofs_per_node}-DOF model has {', '.join(dof_names)})"
                )
            scale = fu * lu if d in ROTATIONAL_DOFS else fu / lu
            out[d] = sub.number(d, nonneg=True) * scale
        sub.finish()
        return out

    ambs = [_magnetic_bearing(t, node_of(t), fu, lu) for t in root.array_of_tables("magnetic_bearings")]

    for t in root.array_of_tables("supports"):
        n = node_of(t)
        n2 = node_of(t, "node2", "position2", required=False)
        if n2 == n:
            raise t.error("node2", f"is the support's own node {n} (omit node2 for a support to ground)")
        k = per_dof(t, "stiffness")
        c = per_dof(t, "damping")
        if not k and not c:
            raise t.error("stiffness", "missing required field (stiffness and/or damping per DOF)")
        kind = t.string("kind", "support", choices=("support", "coupling"))
        cons.append(diagonal_connection(n, k, c, node2=n2, kind=kind, name=t.string("name", "")))
        t.finish()

    for t in root.array_of_tables("rotational_springs"):
        n = node_of(t)
        k = t.number("stiffness", required=True, nonneg=True) * fu * lu
        c = t.number("damping", 0.0, nonneg=True) * fu * lu
        cons.append(
            diagonal_connection(
                n,
                {"theta_x": k, "theta_y": k},
                {"theta_x": c, "theta_y": c},
                kind="rotational_spring",
                name=t.string("name", ""),
            )
        )
        t.finish()

    stations = {}
    st = root.table("stations")
    if st is not None:
        for sname in list(st.data):
            v = st.data[sname]
            sub = _Table(file, f"stations.{sname}", v if isinstance(v, dict) else {"node": v})
            stations[sname] = node_of(sub)
            sub.finish()
            st.used.add(sname)

    red = None
    rt = root.table("reduction")
    if rt is not None:
        inputs = rt.strings("inputs", required=True)
        outputs = rt.strings("outputs", required=True)
        for key, names in (("inputs", inputs), ("outputs", outputs)):
            for i, s in enumerate(names):
                if s not in stations:
                    raise rt.error(
                        f"{key}[{i}]", f"unknown station {s!r}; stations: {', '.join(stations) or 'none'}"
                    )
        red = ReductionSpec(
            inputs,
            outputs,
            rt.integer("n_modes", 10, minimum=1),
            rt.string("method", "modal", choices=("modal", "guyan")),
            rt.number("speed_rpm", 0.0, nonneg=True),
            rt.boolean("planar", False),
        )
        rt.finish()
    root.finish()
    return RotorDefinition(
        file,
        name,
        shaft,
        tuple(disks),
        tuple(pms),
        tuple(cons),
        stations,
        six,
        shear,
        rot,
        red,
        description,
        dict(metadata),
        tuple(ambs),
    )
