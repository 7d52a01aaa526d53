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


def frf_data_from_timeseries(dataset, *, step_size: float, inputs, outputs, segments: int = 8,
                             period: int = 1) -> tuple[FrfData, int]:
    """Fundamental-harmonic FRFs (and their coherence) of a time-series dataset, one excited input per file,
    and the number of averages behind them.

    Each file (channel) must hold ``time_s``, one system input that carries the excitation (the channel's
    ``input``, or the only system input column that varies) and the system outputs; its first sample is a
    step of phase 0 of the loop's period (a co-simulation's record from its start). The estimate
    (:func:`orchestrator.calibration.harmonic_h1.harmonic_h1`) averages ``2 segments - 1`` half-overlapping
    Hann segments and, for a loop that is ``period``-periodic at the record rate (a sampled controller at
    ``h = Ts / period``), takes the input at the frequencies the controller's sampling folds onto each line
    as further regressors, so that it estimates the fundamental harmonic the analytic model computes; lines
    below the Nyquist frequency of the model's communication step, which the sample period must equal.
    A file whose input repeats exactly (a multisine of ``identify --time-series``; at least 3 periods) is
    instead taken over whole periods after the transient, on the lines it excites
    (:func:`~orchestrator.calibration.harmonic_h1.periodic_h1`); the averages are then its periods, else the
    Welch segments' effective number (``(2 segments - 1) / (1 + 2 * 0.167^2)``, Welch 1967).

    Raises
    ------
    DatasetError
        Wrong sample period, no or several excited inputs in a file, files on different grids.
    """
    from orchestrator.calibration.harmonic_h1 import harmonic_h1, input_period, periodic_h1, segment_length

    H, coh, chans, grid, averages = [], [], [], None, []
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
        P = input_period(u, period)
        if P is None:
            nper = segment_length(len(u), segments, period)
            if len(u) < nper or (len(u) - nper) // (nper // 2) + 1 <= period:
                raise DatasetError(f"{file}: column time_s: {len(u)} samples are too few for {segments} "
                                   f"segments of a loop of period {period} steps")
            averages.append(int((2 * segments - 1) / (1 + 2 * 0.167 ** 2)))
        for out in outputs:
            if out not in c.columns:
                continue
            if P is None:
                f, h, g = harmonic_h1(u, c.columns[out], fs=1.0 / step_size, nperseg=nper, period=period)
            else:
                f, h, g, k = periodic_h1(u, c.columns[out], fs=1.0 / step_size, input_period=P, period=period)
                averages.append(k)
            if grid is None:
                grid = f
            elif grid.shape != f.shape or not np.allclose(grid, f):
                raise DatasetError(f"{file}: column time_s: its lines (record length, or excitation period and "
                                   "lines) differ from the other files'")
            H.append(h)
            coh.append(g)
            chans.append((excited[0], out))
    if not chans:
        raise DatasetError(f"{dataset.path}: no system output column in any file")
    if len(grid) < MIN_POINTS:
        raise DatasetError(f"{dataset.path}: {len(grid)} usable lines, calibration needs >= {MIN_POINTS}")
    return FrfData(grid, np.stack(H, axis=1), np.stack(coh, axis=1), tuple(chans)), min(averages)


def timeseries_residual(spec: LoopSpec, dataset, *, step_size: float, inputs, outputs) -> dict:
    """Time-domain residual of ``spec`` against each file: RMS and its spectrum per output.

    The model is the loop's exact time response (:meth:`LoopSpec.periodic_system`, the h-rate periodic
    model, equal to the co-simulation to rounding; from rest, the first sample a step of phase 0) driven
    with the file's measured system inputs. Returns
    ``{file: {output: {"rms": float, "relative_rms": float, "frequency_hz": ..., "psd": ...}}}``.
    """
    from scipy import signal

    psys = spec.periodic_system()
    ins, outs = list(psys.inputs), list(psys.outputs)
    result = {}
    for c in dataset.channels:
        U = np.zeros((len(ins), len(c.time_s)))
        for name in inputs:
            if name in c.columns and name in ins:
                U[ins.index(name)] = c.columns[name]
        Y = psys.simulate(U)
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
