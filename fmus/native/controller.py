"""Native (C) controller FMU: the designs python-control makes from control laws, for ``c/controller.c``.

The law (``law`` string) and ``sample_period`` decide the discrete state space, which only Python can
design (:mod:`fmus.controller.laws`). A native controller FMU therefore carries one or more precomputed
designs in its resources, each keyed by the exact law strings it answers to and its sample period; at
``fmi2ExitInitializationMode`` the C code picks the design whose key equals the parameter values and
refuses other laws (``fmi2Error`` naming ``law``). The designs come from the default law plus every law
and sample period found in the given ``.ssv`` files / SSDs (every combination that designs), see
:func:`build_native_controller`.

Every other parameter stays a free FMI parameter, ``sensor_gain`` included: the two places where a
design depends on it (``gain_units = "A/m"``: the law times ``1 / (k_a k_s)``; the modal
``kx_compensation``: ``D - k_x / (k_a k_i k_s) T T_s^-1``) are stored without it and applied in C, in
the operation order of :mod:`fmus.controller.laws`. :func:`design_matrices` is the same reconstruction
in numpy; the exporter checks it against :func:`~fmus.controller.laws.controller_discrete_ss` at several
sensor gains before writing a design.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from fmus.controller.laws import controller_channels, controller_discrete_ss, restoring_law
from fmus.controller.modal import transformation
from fmus.controller.parameters import ControllerParameters, parse_law
from fmus.errors import DefinitionError

#: Sensor gains [V/m] at which a design's reconstruction is checked against python-control's.
_CHECK_GAINS = (8000.0, 1234.5, 3.0e4)
_LAW_KINDS = ("siso", "modal", "state_space")
MAX_KEYS = 64  # controller.c's limit of law strings per design
KIND = "controller"


@dataclass(frozen=True)
class Design:
    """One precomputed controller design (sensor_gain-free parts of the restoring law ``G``).

    Attributes
    ----------
    keys : tuple of str
        The exact ``law`` strings this design answers to.
    sample_period : float
        ``Ts`` [s].
    channels : tuple of int
        Channels (1-based) the law reads and drives, ``m`` of them.
    A, B, C, D : ndarray
        ``G`` without the feedback sign and without the ``k_s``-dependent factors: (n, n), (n, m), (m, n),
        (m, m).
    comp : tuple of float or None
        ``(k_x [N/m], k_a [A/V], k_i [N/A])`` of a modal ``kx_compensation``.
    comp_T, comp_Tsinv : ndarray or None
        ``T`` and ``T_s^-1`` (2, 2) of the compensation.
    am_ka : float or None
        ``amplifier_gain`` [A/V] of ``gain_units = "A/m"``.
    """

    keys: tuple[str, ...]
    sample_period: float
    channels: tuple[int, ...]
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    comp: tuple[float, float, float] | None = None
    comp_T: np.ndarray | None = None
    comp_Tsinv: np.ndarray | None = None
    am_ka: float | None = None


def _canonical(spec: dict) -> str:
    return json.dumps(spec, sort_keys=True, separators=(",", ":"))


def _group_key(law: str) -> str:
    """What identifies a law across spellings: its canonical JSON (the text itself if JSON cannot hold it)."""
    try:
        return _canonical(parse_law(law))
    except TypeError:
        return law


def _law_keys(law: str, spec: dict) -> set[str]:
    """The strings a design answers to: the text as found, ``json.dumps`` of it and its canonical JSON."""
    keys = {law}
    try:
        keys |= {json.dumps(spec), _canonical(spec)}
    except TypeError:  # a TOML value JSON cannot hold (dates): only the text itself
        pass
    return keys


def _matrices(g) -> tuple[np.ndarray, ...]:
    return tuple(
        np.array(mat, dtype=float).reshape(shape)
        for mat, shape in (
            (g.A, (g.nstates, g.nstates)),
            (g.B, (g.nstates, g.ninputs)),
            (g.C, (g.noutputs, g.nstates)),
            (g.D, (g.noutputs, g.ninputs)),
        )
    )


def design(law: str, sample_period: float, *, keys=()) -> Design:
    """The design of ``law`` at ``sample_period`` [s]; ``DefinitionError`` if it cannot be designed or
    its sensor-gain dependence is not the one :mod:`fmus.controller.laws` states."""
    params = ControllerParameters(law=law, sample_period=float(sample_period))  # validates the law
    spec = params.law_spec()
    base = dict(spec)
    comp = T = Tsinv = am_ka = None
    if spec["kind"] == "modal" and spec.get("kx_compensation"):
        c = base.pop("kx_compensation")
        comp = (float(c["k_x"]), float(c["k_a"]), float(c["k_i"]))
        T = transformation(*spec["amb_distances"])
        Tsinv = np.linalg.inv(transformation(*spec["sensor_distances"]))
    if spec.get("gain_units", "V/V") == "A/m":
        am_ka = float(spec["amplifier_gain"])
    base["gain_units"] = "V/V"
    g = restoring_law(ControllerParameters(law=json.dumps(base), sample_period=float(sample_period)))
    A, B, C, D = _matrices(g)
    d = Design(
        keys=tuple(sorted(set(keys) | _law_keys(law, spec))),
        sample_period=float(sample_period),
        channels=tuple(controller_channels(params)),
        A=A,
        B=B,
        C=C,
        D=D,
        comp=comp,
        comp_T=T,
        comp_Tsinv=Tsinv,
        am_ka=am_ka,
    )
    if len(d.keys) > MAX_KEYS:
        raise DefinitionError(None, "law", f"more than {MAX_KEYS} spellings of one law")
    for ks in _CHECK_GAINS:
        want = controller_discrete_ss(ControllerParameters(law=law, sample_period=d.sample_period, sensor_gain=ks))
        got = design_matrices(d, ks)
        for name, a, b in zip(("Ad", "Bd", "Cd", "Dd"), got, want[:4], strict=True):
            scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-300)
            if a.shape != b.shape or (a.size and float(np.max(np.abs(a - b))) > 1e-13 * scale):
                raise DefinitionError(
                    None, "law", f"the native controller cannot reproduce {name} of this law at sensor_gain {ks}"
                )
    return d


def design_matrices(d: Design, sensor_gain: float) -> tuple[np.ndarray, ...]:
    """``(Ad, Bd, Cd, Dd)`` of design ``d`` at ``sensor_gain`` [V/m], in controller.c's operation order."""
    B, D = d.B.copy(), d.D.copy()
    if d.comp is not None:
        k_x, k_a, k_i = d.comp
        D = D - ((k_x / (k_a * k_i * sensor_gain)) * d.comp_T) @ d.comp_Tsinv
    if d.am_ka is not None:
        s = 1.0 / (d.am_ka * sensor_gain)
        B, D = B * s, D * s
    return d.A.copy(), B, -d.C, -D


def designs_for(laws, *, optional=()) -> list[Design]:
    """Designs of the default law, of every ``(law, sample_period)`` pair in ``laws`` and of every pair in
    ``optional`` that designs (a notch above that period's Nyquist frequency does not; each law of
    ``optional`` must design at one period at least). Spellings of one law share a design."""
    default = ControllerParameters()
    required = [(default.law, default.sample_period), *((str(law), float(ts)) for law, ts in laws)]
    optional = [(str(law), float(ts)) for law, ts in optional]
    groups: dict[tuple[str, float], list[str]] = {}
    for law, ts in required + optional:
        groups.setdefault((_group_key(law), ts), []).append(law)
    must = {(_group_key(law), ts) for law, ts in required}
    out, failed, designed = [], {}, set()
    for key, texts in groups.items():
        try:
            out.append(design(texts[0], key[1], keys=texts))
        except DefinitionError as exc:
            if key in must:
                raise
            failed.setdefault(key[0], exc)
            continue
        designed.add(key[0])
    for law, exc in failed.items():
        if law not in designed:
            raise DefinitionError(None, "controller.law", f"a law of the given SSP files does not design: {exc}")
    return out


def resource_arrays(designs: list[Design]) -> dict[str, object]:
    """The ``model.rcn`` arrays of ``designs`` (layout read by ``c/controller.c``)."""
    out: dict[str, object] = {"n_designs": np.array([len(designs)], dtype=np.int64)}
    for j, d in enumerate(designs):
        p = f"d{j}."
        n, m = d.A.shape[0], len(d.channels)
        out[p + "dims"] = np.array([n, m], dtype=np.int64)
        out[p + "sample_period"] = np.array([d.sample_period])
        out[p + "channels"] = np.array(d.channels, dtype=np.int64)
        for name in "ABCD":
            out[p + name] = np.ascontiguousarray(getattr(d, name), dtype=float).ravel()
        if d.comp is not None:
            out[p + "comp"] = np.array(d.comp)
            out[p + "comp_T"] = d.comp_T.ravel()
            out[p + "comp_Tsinv"] = d.comp_Tsinv.ravel()
        if d.am_ka is not None:
            out[p + "am_ka"] = np.array([d.am_ka])
        out[p + "n_keys"] = np.array([len(d.keys)], dtype=np.int64)
        for k, key in enumerate(d.keys):
            if "\0" in key:
                raise DefinitionError(None, "law", "a law string must not contain NUL")
            out[f"{p}key{k}"] = key
    return out


# ---- laws found in SSP files ----

def _ssv_values(path: Path) -> list[tuple[str, str, str]]:
    """``(name, type, value)`` of every parameter of an ``.ssv`` file."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise DefinitionError(path, None, f"cannot read parameter values: {exc}") from None
    out = []
    for par in root.iter():
        if par.tag.rsplit("}", 1)[-1] != "Parameter" or "name" not in par.attrib:
            continue
        for child in par:
            if "value" in child.attrib:
                out.append((par.attrib["name"], child.tag.rsplit("}", 1)[-1], child.attrib["value"]))
    return out


def _ssv_files(path: Path) -> list[Path]:
    """The files holding parameter values of ``path``: an ``.ssv`` itself; an SSD itself (inline values)
    and the ``.ssv`` files bound anywhere in it."""
    if path.suffix.lower() == ".ssv":
        return [path]
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise DefinitionError(path, None, f"cannot read the system structure: {exc}") from None
    files = [path]
    for el in root.iter():
        if el.tag.rsplit("}", 1)[-1] == "ParameterBinding" and el.attrib.get("source", "").endswith(".ssv"):
            files.append(path.parent / el.attrib["source"])
    return files


def collect_laws(paths) -> list[tuple[str, float]]:
    """``(law, sample_period)`` pairs for the laws and sample periods in ``paths`` (``.ssv``/``.ssd``).

    A controller law is a String parameter ``<component>.law`` holding a law specification
    (kind siso, modal or state_space); sample periods are Real ``<component>.sample_period``. Since an
    SSD may take its law and its period from different files, every law found is paired with every
    period found (and the default period).
    """
    laws: list[str] = []
    periods = [ControllerParameters().sample_period]
    for path in paths:
        for ssv in _ssv_files(Path(path)):
            for name, kind, value in _ssv_values(ssv):
                leaf = name.rsplit(".", 1)[-1]
                if leaf == "law" and kind == "String":
                    try:
                        spec = parse_law(value)
                    except DefinitionError:
                        continue
                    if spec.get("kind") in _LAW_KINDS and value not in laws:
                        laws.append(value)
                elif leaf == "sample_period" and kind == "Real":
                    ts = float(value)
                    if math.isfinite(ts) and ts > 0 and ts not in periods:
                        periods.append(ts)
    return [(law, ts) for law in laws for ts in periods]


def example_ssp_files() -> list[Path]:
    """The SSDs and ``.ssv`` files of the repository's ``examples/`` (what ``build-fmus`` designs)."""
    from fmus.build import REPO_ROOT

    ex = REPO_ROOT / "examples"
    return sorted(ex.glob("*/*.ssd")) + sorted(ex.glob("*/*.ssv"))


def build_native_controller(out_dir, *, name: str | None = None, laws=(), ssp_files=None, platforms=None) -> Path:
    """Build the native controller FMU into ``out_dir``; return the ``.fmu`` path.

    Parameters
    ----------
    out_dir : path-like
        Destination folder.
    name : str, optional
        modelName / file stem (default ``controller``, the key of the controller's linear provider).
    laws : iterable of (str, float)
        ``(law, sample_period [s])`` pairs to design besides the default law.
    ssp_files : iterable of path-like, optional
        ``.ssv`` files and SSDs whose controller laws and sample periods are designed too
        (:func:`collect_laws`); default :func:`example_ssp_files`, ``()`` for none.
    platforms : tuple of str, optional
        FMI platforms to compile for (default all: linux64, win64, darwin64).
    """
    import tempfile

    from fmus.build import _identifier
    from fmus.controller.slave import ControllerFmu
    from fmus.native.package import package_native_fmu

    name = _identifier(name or "controller")
    if ssp_files is None:
        ssp_files = example_ssp_files()
    designs = designs_for(laws, optional=collect_laws(ssp_files))
    with tempfile.TemporaryDirectory(prefix="rotorcosim_native_") as tmp:
        slave = ControllerFmu(instance_name="build", resources=tmp)
        kw = {} if platforms is None else {"platforms": tuple(platforms)}
        return package_native_fmu(KIND, out_dir, slave=slave, name=name, arrays=resource_arrays(designs),
                                  description=f"{ControllerFmu.description}; native, {len(designs)} designs", **kw)
