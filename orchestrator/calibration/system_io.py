"""Calibration's contact with files: a measured dataset in, the augmented SSP system out.

The augmented system is a copy of the original system folder (SSD, parameter files and ``resources/``)
with one more parameter file, ``calibrated.ssv``, bound last at system level so that its values win: the
identified parameters as an ordinary SSP parameter set that ``rotorcosim run``, libcosim or any SSP tool
loads like any other.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from lxml import etree

from orchestrator.calibration.loop_model import LoopSpec, ParameterChange
from orchestrator.calibration.residual import FrfData
from orchestrator.errors import DatasetError, SspError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
CALIBRATED_SSV = "calibrated.ssv"
MIN_POINTS = 8

# Parameters that must accompany a changed one for the FMU to use it (the amplifier applies explicit
# k_i / k_x only with its linear force law).
COMPANIONS = {
    ("amplifier", "current_gain"): {"force_law": "linear"},
    ("amplifier", "position_stiffness"): {"force_law": "linear"},
}


def frf_data_from_dataset(dataset, *, step_size: float) -> FrfData:
    """The FRF channels of ``dataset`` (:class:`orchestrator.dataset.Dataset`) on one grid.

    Raises
    ------
    DatasetError
        Not an FRF dataset, channels on different grids, too few points, or frequencies at or above the
        Nyquist frequency of the communication step (the co-simulated experiment cannot produce them).
    """
    if dataset.kind != "frf":
        raise DatasetError(f"{dataset.path}: calibration needs an 'frf' dataset, this one is {dataset.kind!r}")
    first = dataset.channels[0]
    f = np.asarray(first.frequency_hz, float)
    nyquist = 0.5 / step_size
    H, coh, chans = [], [], []
    for c in dataset.channels:
        file = Path(dataset.path) / c.file
        if c.frequency_hz.shape != f.shape or not np.allclose(c.frequency_hz, f, rtol=1e-9, atol=0):
            raise DatasetError(f"{file}: column frequency_hz: grid differs from that of {first.file}")
        if len(f) < MIN_POINTS:
            raise DatasetError(f"{file}: column frequency_hz: {len(f)} points, calibration needs >= {MIN_POINTS}")
        if f.max() >= nyquist:
            raise DatasetError(f"{file}: column frequency_hz: {f.max():g} Hz is at or above the Nyquist "
                               f"frequency {nyquist:g} Hz of the model's communication step {step_size:g} s")
        H.append(np.asarray(c.H, complex))
        g = np.asarray(c.coherence, float)
        coh.append(np.where(np.isnan(g), 1.0, g))
        chans.append((c.input, c.output))
    return FrfData(f, np.stack(H, axis=1), np.stack(coh, axis=1), tuple(chans))


def final_values(spec: LoopSpec) -> dict[tuple[str, str], float]:
    """The last value of every parameter a spec's changes touched."""
    out: dict[tuple[str, str], float] = {}
    for ch in spec.changes:
        if isinstance(ch, ParameterChange):
            out[(ch.component, ch.parameter)] = ch.new
    return out


def _ssv_text(values: dict[tuple[str, str], object], note: str) -> str:
    rows = []
    for (comp, name), v in sorted(values.items()):
        if isinstance(v, str):
            rows.append(f'    <ssv:Parameter name="{comp}.{name}"><ssv:String value={quoteattr(v)}/></ssv:Parameter>')
        else:
            rows.append(f'    <ssv:Parameter name="{comp}.{name}"><ssv:Real value="{float(v)!r}"/></ssv:Parameter>')
    note = note.replace("--", "- -")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f"<!-- {note} -->\n"
            '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
            'version="1.0" name="calibrated">\n  <ssv:Parameters>\n' + "\n".join(rows) +
            "\n  </ssv:Parameters>\n</ssv:ParameterSet>\n")


def _bind_last(ssd: Path) -> None:
    """Append a system-level ParameterBinding to ``calibrated.ssv`` (after any existing one)."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_blank_text=False)
    tree = etree.parse(str(ssd), parser)
    system = tree.getroot().find(f"{{{SSD_NS}}}System")
    if system is None:
        raise SspError(f"{ssd}: no ssd:System element")
    bindings = system.find(f"{{{SSD_NS}}}ParameterBindings")
    if bindings is None:
        bindings = etree.Element(f"{{{SSD_NS}}}ParameterBindings")
        # Schema order inside ssd:System: Connectors, ParameterBindings, Elements, ...
        after = system.find(f"{{{SSD_NS}}}Connectors")
        system.insert(0 if after is None else system.index(after) + 1, bindings)
    for b in bindings:
        if b.get("source") == CALIBRATED_SSV:
            return
    etree.SubElement(bindings, f"{{{SSD_NS}}}ParameterBinding", source=CALIBRATED_SSV)
    tree.write(str(ssd), xml_declaration=True, encoding="UTF-8")


def write_augmented_system(system_ssd: Path, out_dir: Path, spec: LoopSpec, *, note: str) -> Path:
    """Copy the system folder of ``system_ssd`` to ``out_dir`` with the calibrated parameters bound.

    Returns the directory of the augmented system (load it with ``rotorcosim run DIR``).
    """
    src = Path(system_ssd).parent
    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    shutil.copytree(src, out_dir, ignore=shutil.ignore_patterns("reproduce*.toml", "__pycache__"))
    values: dict[tuple[str, str], object] = dict(final_values(spec))
    kinds = {c.name: c.kind for c in spec.components}
    for (comp, name) in list(values):
        values.update({(comp, k): v for k, v in COMPANIONS.get((kinds.get(comp), name), {}).items()})
    (out_dir / CALIBRATED_SSV).write_text(_ssv_text(values, note))
    _bind_last(out_dir / Path(system_ssd).name)
    return out_dir
