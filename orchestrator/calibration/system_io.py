"""Calibration's contact with files: a measured dataset in, the augmented SSP system out.

The augmented system is a copy of the original system folder (SSD, parameter files and ``resources/``)
with one more parameter file, ``calibrated.ssv``, bound last at system level so that its values win: the
identified parameters as an ordinary SSP parameter set that ``rotorcosim run``, libcosim or any SSP tool
loads like any other. Effects spliced into connections (:class:`~.loop_model.Splice`) add their effect FMU
(``resources/<kind>.fmu``, built if the system has none), its component and rerouted connections to the SSD,
and the Gauss-Seidel order the analytic model assumed (``<rc:Step order="..."/>``).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from lxml import etree

from orchestrator.calibration.loop_model import LoopSpec, ParameterChange, Splice
from orchestrator.calibration.residual import FrfData
from orchestrator.errors import DatasetError, SspError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
RC_NS = "urn:rotorcosim"
STEP_ANNOTATION = "org.rotorcosim.step"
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


def frf_data_from_timeseries(dataset, *, step_size: float, inputs, outputs, segments: int = 8) -> FrfData:
    """H1 FRFs (and coherence) of a time-series dataset, one excited input per file.

    Each file (channel) must hold ``time_s``, one system input that carries the excitation (the channel's
    ``input``, or the only system input column that varies) and the system outputs. The H1 estimate uses Welch
    averaging over ``segments`` Hann segments (scipy.signal), on the bins below the Nyquist frequency of the
    model's communication step; the sample period must equal that step.

    Raises
    ------
    DatasetError
        Wrong sample period, no or several excited inputs in a file, files on different grids.
    """
    from orchestrator.frf import h1_estimate

    H, coh, chans, grid = [], [], [], None
    for c in dataset.channels:
        file = Path(dataset.path) / c.file
        dt = np.diff(c.time_s)
        if not np.allclose(dt, step_size, rtol=1e-6, atol=0):
            raise DatasetError(f"{file}: column time_s: sample period {dt.mean():g} s differs from the model's "
                               f"communication step {step_size:g} s")
        excited = [c.input] if c.input else [n for n in inputs if n in c.columns and np.ptp(c.columns[n]) > 0]
        if len(excited) != 1:
            raise DatasetError(f"{file}: needs exactly one excited system input per file, found {excited or 'none'}")
        u = c.columns[excited[0]]
        nper = max(16, len(u) // segments)
        for out in outputs:
            if out not in c.columns:
                continue
            f, h, g = h1_estimate(u, c.columns[out], fs=1.0 / step_size, nperseg=nper)
            keep = (f > 0) & (f < 0.5 / step_size)
            if grid is None:
                grid = f[keep]
            elif grid.shape != f[keep].shape or not np.allclose(grid, f[keep]):
                raise DatasetError(f"{file}: column time_s: record length differs from the other files'")
            H.append(h[keep])
            coh.append(g[keep])
            chans.append((excited[0], out))
    if not chans:
        raise DatasetError(f"{dataset.path}: no system output column in any file")
    return FrfData(grid, np.stack(H, axis=1), np.stack(coh, axis=1), tuple(chans))


def timeseries_residual(spec: LoopSpec, dataset, *, step_size: float, inputs, outputs) -> dict:
    """Time-domain residual of ``spec`` against each file: RMS and its spectrum per output.

    The model is driven with the file's measured system inputs (the analytic loop, from rest). Returns
    ``{file: {output: {"rms": float, "relative_rms": float, "frequency_hz": ..., "psd": ...}}}``.
    """
    import control
    from scipy import signal

    ss = spec.state_space()
    ins, outs = list(ss.input_labels), list(ss.output_labels)
    result = {}
    for c in dataset.channels:
        U = np.zeros((len(ins), len(c.time_s)))
        for name in inputs:
            if name in c.columns and name in ins:
                U[ins.index(name)] = c.columns[name]
        _, Y = control.forced_response(ss, T=np.arange(len(c.time_s)) * step_size, U=U)
        per = {}
        for out in outputs:
            if out in c.columns and out in outs:
                r = c.columns[out] - Y[outs.index(out)]
                f, psd = signal.welch(r, fs=1.0 / step_size, nperseg=min(len(r), 1024))
                ref = np.sqrt(np.mean(c.columns[out] ** 2)) or 1.0
                rms = float(np.sqrt(np.mean(r ** 2)))
                per[out] = {"rms": rms, "relative_rms": rms / ref, "frequency_hz": f, "psd": psd}
        result[c.file] = per
    return result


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
    ssd = out_dir / Path(system_ssd).name
    splices = [ch for ch in spec.changes if isinstance(ch, Splice)]
    if splices:
        _write_splices(ssd, out_dir, splices, spec)
    _bind_last(ssd)
    return out_dir


def effect_fmu(kind: str, resources: Path) -> Path:
    """``resources/<kind>.fmu``: the effect FMU of model ``kind``, built there if the folder lacks it."""
    path = Path(resources) / f"{kind}.fmu"
    if not path.is_file():
        from fmus.build import build_fmu

        path = build_fmu(f"effects.{kind}", resources)
    return path


def _write_splices(ssd: Path, out_dir: Path, splices, spec: LoopSpec) -> None:
    """Add each spliced effect component to ``ssd``, reroute its connections and declare the GS order."""
    ns = {"ssd": SSD_NS, "ssc": SSC_NS}
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_blank_text=False)
    tree = etree.parse(str(ssd), parser)
    system = tree.getroot().find(f"{{{SSD_NS}}}System")
    elements = system.find(f"{{{SSD_NS}}}Elements")
    connections = system.find(f"{{{SSD_NS}}}Connections")

    def unit_of(comp: str, conn: str) -> str | None:
        for c in elements.iterfind(f"ssd:Component[@name='{comp}']/ssd:Connectors/ssd:Connector", ns):
            if c.get("name") == conn:
                real = c.find("ssc:Real", ns)
                return None if real is None else real.get("unit")
        return None

    for sp in splices:
        fmu = effect_fmu(sp.kind, out_dir / "resources")
        comp = etree.SubElement(elements, f"{{{SSD_NS}}}Component", name=sp.component,
                                source=f"resources/{fmu.name}")
        comp.text, comp.tail = "\n        ", "\n    "
        block = etree.SubElement(comp, f"{{{SSD_NS}}}Connectors")
        for j, c in enumerate(sp.connections):
            unit = unit_of(*c.dst)
            for name, kind in ((f"in_{j + 1}", "input"), (f"out_{j + 1}", "output")):
                el = etree.SubElement(block, f"{{{SSD_NS}}}Connector", name=name, kind=kind)
                real = etree.SubElement(el, f"{{{SSC_NS}}}Real")
                if unit:
                    real.set("unit", unit)
            found = None
            for el in connections.iterfind("ssd:Connection", ns):
                if ((el.get("startElement"), el.get("startConnector")) == c.src
                        and (el.get("endElement"), el.get("endConnector")) == c.dst):
                    found = el
                    break
            if found is None:
                raise SspError(f"{ssd}: no connection {c.src[0]}.{c.src[1]} -> {c.dst[0]}.{c.dst[1]} to splice "
                               f"{sp.component} into")
            found.set("endElement", sp.component)
            found.set("endConnector", f"in_{j + 1}")
            new = etree.Element(f"{{{SSD_NS}}}Connection", startElement=sp.component,
                                startConnector=f"out_{j + 1}", endElement=c.dst[0], endConnector=c.dst[1])
            found.addnext(new)
            new.tail = found.tail
    _declare_order(tree, spec)
    tree.write(str(ssd), xml_declaration=True, encoding="UTF-8")


def _declare_order(tree, spec: LoopSpec) -> None:
    """Write the loop's Gauss-Seidel order into the SSD's rotorcosim step annotation (order="a b c"), so that
    every spliced component steps just before the component it feeds, as the analytic model assumes."""
    root = tree.getroot()
    de = root.find(f"{{{SSD_NS}}}DefaultExperiment")
    if de is None:
        de = etree.SubElement(root, f"{{{SSD_NS}}}DefaultExperiment")
    anns = de.find(f"{{{SSD_NS}}}Annotations")
    if anns is None:
        anns = etree.SubElement(de, f"{{{SSD_NS}}}Annotations")
    step = None
    for ann in anns.iterfind(f"{{{SSC_NS}}}Annotation"):
        if ann.get("type") == STEP_ANNOTATION:
            step = next((c for c in ann if isinstance(c.tag, str)), None)
    if step is None:
        ann = etree.SubElement(anns, f"{{{SSC_NS}}}Annotation", type=STEP_ANNOTATION)
        step = etree.SubElement(ann, f"{{{RC_NS}}}Step", size=repr(spec.step_size), algorithm="gauss-seidel")
    step.set("order", " ".join(spec.order))
