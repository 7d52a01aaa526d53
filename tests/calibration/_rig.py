"""The "rig" of the undeclared-effect tests: examples/hmbtr with the tests' own signal-path FMU
(fmu_sources/RigSignalPath.py) spliced into its sensor or actuator command path.

The calibration under test never sees this FMU or its parameters: it gets a dataset made from the rig and
the nominal examples/hmbtr. The rig's FRFs come from its analytic loop, where the test FMU (no provider)
is identified by co-simulating it alone (orchestrator.identified_provider), or from a co-simulated
experiment.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np

from orchestrator.dataset import write_dataset
from orchestrator.frf import FrfEstimate
from orchestrator.linear_providers import loop_from_system
from orchestrator.linear_system import frequency_response
from orchestrator.master import load_system

SOURCES = Path(__file__).parent / "fmu_sources"
ORCH_CONFTEST = Path(__file__).resolve().parents[1] / "orchestrator" / "conftest.py"
H = 2e-4  # the controller's sample period (time series are sampled at the system's step)
FREQ = np.geomspace(5.0, 1000.0, 90)
#: path -> (the rig component's name, the connections it is spliced into: (src element, src connector,
#: dst element, dst connector) per channel)
PATHS = {
    "sensor": ("rig_sensor", (("rotor", "sensor_DE.x", "controller", "ch_1.y"),
                              ("rotor", "sensor_NDE.x", "controller", "ch_2.y")), "m"),
    "actuator": ("rig_actuator", (("controller", "ch_1.u", "amplifier", "axis_1.u"),
                                  ("controller", "ch_2.u", "amplifier", "axis_2.u")), "V"),
}


def build_rig_fmu(out: Path) -> Path:
    """Build RigSignalPath.fmu with pythonfmu, in a child process (an FMU built in the process that then
    instantiates it twice misbehaves under pythonfmu 0.7: the second instance saw a stale module)."""
    import subprocess
    import sys

    code = f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import _rig; _rig._build({str(out)!r})"
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=300)
    return Path(out) / "RigSignalPath.fmu"


def _build(out) -> Path:
    from pythonfmu import FmuBuilder

    out = Path(out)

    spec = importlib.util.spec_from_file_location("_h8_orch_conftest", ORCH_CONFTEST)
    helper = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(helper)
    script = SOURCES / "RigSignalPath.py"
    built = Path(FmuBuilder.build_FMU(script, dest=out / "raw"))
    cls = helper._model_class(script)
    target = out / "RigSignalPath.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = helper._patch_description(data, cls.UNITS, cls.DEPENDENCIES)
            dst.writestr(info, data)
    return target


def make_rig(example: Path, out: Path, fmu: Path, paths=("sensor",)) -> Path:
    """Copy ``example`` (examples/hmbtr, FMUs built) to ``out`` with a RigSignalPath in each of ``paths``."""
    shutil.copytree(example, out)
    shutil.copy(fmu, out / "resources" / fmu.name)
    ssd_path = out / "SystemStructure.ssd"
    ssd = ssd_path.read_text()
    names = []
    for path in paths:
        name, conns, unit = PATHS[path]
        names.append(name)
        ports = "".join(f'<ssd:Connector name="{p}_{j + 1}" kind="{k}"><ssc:Real unit="{unit}"/></ssd:Connector>'
                        for j in range(2) for p, k in (("u", "input"), ("y", "output")))
        ssd = ssd.replace("</ssd:Elements>", f'<ssd:Component name="{name}" source="resources/{fmu.name}">'
                          f"<ssd:Connectors>{ports}</ssd:Connectors></ssd:Component>\n    </ssd:Elements>")
        for j, (se, sc, de, dc) in enumerate(conns):
            old = (f'<ssd:Connection startElement="{se}" startConnector="{sc}" endElement="{de}" '
                   f'endConnector="{dc}"/>')
            assert old in ssd, old
            ssd = ssd.replace(old, f'<ssd:Connection startElement="{se}" startConnector="{sc}" endElement="{name}" '
                                   f'endConnector="u_{j + 1}"/><ssd:Connection startElement="{name}" '
                                   f'startConnector="y_{j + 1}" endElement="{de}" endConnector="{dc}"/>')
    # The rig's blocks step just before the component they feed (the physical order of the signal), in the
    # example's own order (declared, or the master's default).
    found = re.search(r'<rc:Step [^>]*?order="([^"]*)"', ssd)
    if found:
        order = found.group(1).split()
    else:
        system = load_system(example)
        from orchestrator.master import execution_order

        order = list(execution_order(system))
        system.close()
    for name in names:
        dst = PATHS["sensor" if name == "rig_sensor" else "actuator"][1][0][2]
        order.insert(order.index(dst), name)
    ssd = re.sub(r'(<rc:Step [^>]*?) order="[^"]*"', r"\1", ssd)
    ssd, count = re.subn(r'(<rc:Step size="[^"]+" algorithm="gauss-seidel")', rf'\1 order="{" ".join(order)}"',
                         ssd)
    assert count == 1
    ssd_path.write_text(ssd)
    return out


def rig_frf(rig: Path, truth: dict):
    """FRFs (n_f, n_out, 2) exc_DE_x, exc_NDE_x -> outputs of the rig with parameter values ``truth``, at the
    system's declared communication step (the one ``calibrate`` uses)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the IdentifiedModelWarning for the rig FMU: expected here
        system = load_system(rig, overrides=truth)
        try:
            h = system.structure.step_size or H
            ss = loop_from_system(system, step_size=h, algorithm="gauss_seidel").state_space()
        finally:
            system.close()
    cols = [list(ss.input_labels).index(n) for n in ("exc_DE_x", "exc_NDE_x")]
    return frequency_response(ss, FREQ)[:, :, cols], tuple(ss.output_labels)


def noisy_dataset(Hm, outputs, out: Path, *, noise=0.01, seed=0, coherence=0.98) -> Path:
    """``Hm`` with complex relative noise ``noise`` (RMS), written as an FRF dataset."""
    rng = np.random.default_rng(seed)
    Hn = Hm * (1 + noise * (rng.normal(size=Hm.shape) + 1j * rng.normal(size=Hm.shape)) / np.sqrt(2))
    est = FrfEstimate(FREQ, Hn, np.full(Hm.shape, coherence), ("exc_DE_x", "exc_NDE_x"), outputs, units="V/V",
                      kind="multisine")
    write_dataset(out, est, system="hmbtr", description="rig with undeclared effects")
    return out
