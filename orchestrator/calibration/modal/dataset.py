"""Modal datasets: measured natural frequencies (with uncertainty), optional damping, whirl, speed and
mode-shape components at named stations, or impact-test FRFs from which those are extracted
(:mod:`orchestrator.calibration.modal.frf`; format in docs/data-formats.md, "Modal datasets").

A dataset is a TOML file (or a directory holding ``dataset.toml``) with ``kind = "modal_data"`` (not
``"modal"``, which is a modal state-space rotor file). Every bad value is a one-line
:class:`~fmus.errors.DefinitionError` naming the file and the field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from fmus.errors import DefinitionError

WHIRLS = ("forward", "backward", "none")
KINDS = ("lateral", "axial", "torsion")
CONDITIONS = ("free-free", "supported")
MAX_BYTES = 5_000_000


@dataclass(frozen=True)
class MeasuredMode:
    """One measured mode.

    Attributes
    ----------
    frequency_hz, uncertainty_hz : float
        Damped natural frequency and its 1-sigma uncertainty [Hz].
    speed_rpm : float
        Spin speed of the measurement [rpm].
    damping_ratio, damping_uncertainty : float or None
        Damping ratio and its 1-sigma uncertainty [-], if measured.
    whirl : str or None
        "forward", "backward" or "none" (planar), if known.
    kind : str
        "lateral" (default), "axial" or "torsion".
    shape : dict
        Station name -> real mode-shape component (x direction, any scale); empty if not measured.
    label : str
    order : int or None
        Rank of the partner among the model's modes of this kind (and whirl) at this speed, 1 = lowest, when
        pairing by order cannot infer it (a critical speed measured alone at its speed).
    """

    frequency_hz: float
    uncertainty_hz: float
    speed_rpm: float = 0.0
    damping_ratio: float | None = None
    damping_uncertainty: float | None = None
    whirl: str | None = None
    kind: str = "lateral"
    shape: dict = field(default_factory=dict)
    label: str = ""
    order: int | None = None


@dataclass(frozen=True)
class ModalDataset:
    """A modal test: ``condition`` "free-free" or "supported", the modes, where it came from."""

    file: str
    name: str
    condition: str
    modes: tuple[MeasuredMode, ...]
    description: str = ""
    frf: tuple = ()  # FrfChannel, when the modes were extracted from impact-test FRFs
    extracted: tuple = ()  # ExtractedMode per mode (damping, band) in that case

    @property
    def has_shapes(self) -> bool:
        return all(m.shape for m in self.modes)


def _num(file, where, v, *, positive=False, nonneg=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise DefinitionError(file, where, f"must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v) or abs(v) > 1e15:
        raise DefinitionError(file, where, f"must be a finite number of sensible size, got {v:g}")
    if positive and v <= 0:
        raise DefinitionError(file, where, f"must be > 0, got {v:g}")
    if nonneg and v < 0:
        raise DefinitionError(file, where, f"must be >= 0, got {v:g}")
    return v


def read_modal_dataset(path) -> ModalDataset:
    """Read and validate a modal dataset file (or directory with ``dataset.toml``)."""
    p = Path(path)
    if p.is_dir():
        p = p / "dataset.toml"
    file = str(p)
    if not p.is_file():
        raise DefinitionError(file, None, "file not found")
    if p.stat().st_size > MAX_BYTES:
        raise DefinitionError(file, None, f"file larger than {MAX_BYTES // 1_000_000} MB; not a modal dataset")
    try:
        data = tomllib.loads(p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise DefinitionError(file, None, "not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise DefinitionError(file, None, f"invalid TOML: {exc}") from None
    if data.get("kind") != "modal_data":
        hint = " (that is a rotor file)" if data.get("kind") in ("fe", "modal") else ""
        raise DefinitionError(file, "kind",
                              f"must be 'modal_data' for a modal dataset, got {data.get('kind')!r}{hint}")
    allowed = {"kind", "name", "description", "condition", "speed_rpm", "modes", "source", "frf"}
    for k in data:
        if k not in allowed:
            raise DefinitionError(file, k, f"unknown key (allowed: {', '.join(sorted(allowed))})")
    condition = data.get("condition", "supported")
    if condition not in CONDITIONS:
        raise DefinitionError(file, "condition", f"must be one of {', '.join(CONDITIONS)}, got {condition!r}")
    speed0 = _num(file, "speed_rpm", data.get("speed_rpm", 0.0), nonneg=True)
    if "frf" in data:
        if "modes" in data:
            raise DefinitionError(file, "frf", "give [[modes]] or [[frf]] channels, not both")
        return _from_frf(file, p.parent, data, condition, speed0)
    raw = data.get("modes")
    if not isinstance(raw, list) or not raw:
        raise DefinitionError(file, "modes", "missing required field (at least one [[modes]] table)")
    modes = []
    keys = {"frequency_hz", "uncertainty_hz", "uncertainty_pct", "speed_rpm", "damping_ratio",
            "damping_uncertainty", "whirl", "kind", "shape", "label", "order"}
    for i, m in enumerate(raw):
        w = f"modes[{i}]"
        if not isinstance(m, dict):
            raise DefinitionError(file, w, "must be a table")
        for k in m:
            if k not in keys:
                raise DefinitionError(file, f"{w}.{k}", f"unknown key (allowed: {', '.join(sorted(keys))})")
        if "frequency_hz" not in m:
            raise DefinitionError(file, f"{w}.frequency_hz", "missing required field")
        f = _num(file, f"{w}.frequency_hz", m["frequency_hz"], positive=True)
        if "uncertainty_hz" in m:
            u = _num(file, f"{w}.uncertainty_hz", m["uncertainty_hz"])
            if u <= 0:
                raise DefinitionError(file, f"{w}.uncertainty_hz", f"must be > 0, got {u:g}")
        elif "uncertainty_pct" in m:
            u = _num(file, f"{w}.uncertainty_pct", m["uncertainty_pct"])
            if u <= 0:
                raise DefinitionError(file, f"{w}.uncertainty_pct", f"must be > 0, got {u:g}")
            u = u / 100 * f
        else:
            raise DefinitionError(file, f"{w}.uncertainty_hz", "missing required field (or uncertainty_pct)")
        zeta = m.get("damping_ratio")
        zu = m.get("damping_uncertainty")
        if zeta is not None:
            zeta = _num(file, f"{w}.damping_ratio", zeta, nonneg=True)
            if zeta >= 1:
                raise DefinitionError(file, f"{w}.damping_ratio", f"must be < 1 (an oscillating mode), got {zeta:g}")
            if zu is None:
                raise DefinitionError(file, f"{w}.damping_uncertainty", "missing (required with damping_ratio)")
            zu = _num(file, f"{w}.damping_uncertainty", zu)
            if zu <= 0:
                raise DefinitionError(file, f"{w}.damping_uncertainty", f"must be > 0, got {zu:g}")
        elif zu is not None:
            raise DefinitionError(file, f"{w}.damping_uncertainty", "given without damping_ratio")
        whirl = m.get("whirl")
        if whirl is not None and whirl not in WHIRLS:
            raise DefinitionError(file, f"{w}.whirl", f"must be one of {', '.join(WHIRLS)}, got {whirl!r}")
        kind = m.get("kind", "lateral")
        if kind not in KINDS:
            raise DefinitionError(file, f"{w}.kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
        shape = m.get("shape", {})
        if not isinstance(shape, dict):
            raise DefinitionError(file, f"{w}.shape", "must be a table {station = component}")
        shape = {str(s): _num(file, f"{w}.shape.{s}", v) for s, v in shape.items()}
        if shape and not any(shape.values()):
            raise DefinitionError(file, f"{w}.shape", "all components are zero")
        sp = _num(file, f"{w}.speed_rpm", m.get("speed_rpm", speed0), nonneg=True)
        label = m.get("label", f"mode {i + 1}")
        if not isinstance(label, str):
            raise DefinitionError(file, f"{w}.label", "must be a string")
        order = m.get("order")
        if order is not None and (isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 1000):
            raise DefinitionError(file, f"{w}.order", f"must be an integer 1..1000, got {order!r}")
        modes.append(MeasuredMode(f, u, sp, zeta, zu, whirl, kind, shape, label, order))
    with_shape = [bool(m.shape) for m in modes]
    if any(with_shape) and not all(with_shape):
        i = with_shape.index(False)
        raise DefinitionError(file, f"modes[{i}].shape", "missing: give shapes for every mode or for none")
    if condition == "free-free" and any(m.speed_rpm for m in modes):
        i = next(j for j, m in enumerate(modes) if m.speed_rpm)
        raise DefinitionError(file, f"modes[{i}].speed_rpm", "a free-free test is at standstill (0 rpm)")
    name = data.get("name", p.stem)
    return ModalDataset(file, str(name), condition, tuple(modes), str(data.get("description", "")))


def _from_frf(file, base, data, condition, speed):
    """A dataset of ``[[frf]]`` channels: the modes extracted from them (:mod:`.frf`)."""
    from orchestrator.calibration.modal.frf import extract_modes, read_channels

    if condition == "free-free" and speed:
        raise DefinitionError(file, "speed_rpm", "a free-free test is at standstill (0 rpm)")
    channels = read_channels(file, base, data["frf"])
    found = extract_modes(channels)
    if not found:
        raise DefinitionError(file, "frf", "no resonance found in the FRFs (no peak above the noise)")
    modes = tuple(MeasuredMode(e.frequency_hz, e.uncertainty_hz, speed, shape=e.shape,
                               label=f"FRF peak {i + 1} (zeta {100 * e.damping_ratio:.2g} %)")
                  for i, e in enumerate(found))
    name = data.get("name", Path(file).parent.name)
    return ModalDataset(file, str(name), condition, modes, str(data.get("description", "")), channels, found)
