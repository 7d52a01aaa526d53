"""Physical equivalence and convergence of the co-simulated HMBTR loop (issue 16, item 4).

1. A pure transport delay ``d`` in the sensor path (a delay FMU of this test's own making, spliced into a
   copy of examples/hmbtr between rotor and controller) and the controller's ``extra_delay = d`` are the
   same physical loop: a scalar delay commutes around a linear loop, so the closed-loop poles must agree.
   Checked on the co-simulation's analytic model (the delay FMU is identified by co-simulating it alone),
   which is first checked against the co-simulation itself. With ``d`` a whole number of steps both loops
   are the same discrete system, so the poles agree to rounding (asserted 1e-9; the issue asks 1 %).
   ``d = 0`` is the plain example on both sides (no FMU), nothing to compare: the smallest case is one step.
2. Jacobi and Gauss-Seidel converge to the sampled-data reference (:mod:`orchestrator.reference`) as the
   step shrinks. Gauss-Seidel in the example's order (controller, amplifier, rotor) with the rotor driven
   by the amplifier's step-average force ``axis_k.F_mean`` converges at SECOND order: the rotor receives
   the exact impulse of the force over the step it integrates; what is left is the force's shape inside
   the step and the displacement held in the amplifier (O(h^2)). (Before F_mean, with the force held at
   its start value, it was first order; the test asserted 1 then.) Jacobi converges at first order: the
   rotor integrates each step with the amplifier's output of the step before (a one-step lag, O(h)).
"""

import re
import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree
from scipy.optimize import linear_sum_assignment

from orchestrator.linear_providers import loop_from_system
from orchestrator.master import load_system, simulate
from orchestrator.reference import continuous_poles, reference_from_system

SOURCE = Path(__file__).parents[1] / "reference" / "fmu_sources" / "TransportDelay.py"
TS = 2e-4
H = TS / 4   # d = 50, 100, 200 us are 1, 2, 4 steps
LINEAR = {"amplifier.force_law": "linear", "amplifier.coil_current_min": -3.75, "controller.quantization": False}


def _build_delay_fmu(out: Path) -> Path:
    """pythonfmu build of the delay FMU, with units and its (empty) output dependencies declared."""
    from pythonfmu import FmuBuilder

    built = Path(FmuBuilder.build_FMU(SOURCE, dest=out / "raw"))
    target = out / "TransportDelay.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                root = etree.fromstring(data)
                for v in root.find("ModelVariables").findall("ScalarVariable"):
                    if v.get("name", "").split("_")[0] in ("in", "out"):
                        v[0].set("unit", "m")
                for unknown in root.find("ModelStructure/Outputs"):
                    unknown.set("dependencies", "")
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            dst.writestr(info, data)
    return target


@pytest.fixture(scope="module")
def delayed_hmbtr(built_examples, tmp_path_factory) -> Path:
    """examples/hmbtr with the delay FMU between rotor sensors and controller inputs, stepped at H right
    after the controller (before the rotor: it holds the inputs of the start of its step, as the FMI rule
    says), every other component in the example's own order."""
    root = tmp_path_factory.mktemp("delayed") / "hmbtr"
    shutil.copytree(built_examples / "hmbtr", root)
    shutil.copy(_build_delay_fmu(tmp_path_factory.mktemp("delay_fmu")), root / "resources")
    ssd = root / "SystemStructure.ssd"
    text = ssd.read_text()
    conns = "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:Real unit="m"/></ssd:Connector>'
                    for n, k in (("in_1", "input"), ("in_2", "input"), ("out_1", "output"), ("out_2", "output")))
    comp = (f'<ssd:Component name="delay" source="resources/TransportDelay.fmu"><ssd:Connectors>{conns}'
            "</ssd:Connectors></ssd:Component>\n    </ssd:Elements>")
    text = text.replace("</ssd:Elements>", comp, 1)
    for k, station in ((1, "sensor_DE.x"), (2, "sensor_NDE.x")):
        old = (f'<ssd:Connection startElement="rotor" startConnector="{station}" endElement="controller" '
               f'endConnector="ch_{k}.y"/>')
        assert old in text
        text = text.replace(old, f'<ssd:Connection startElement="rotor" startConnector="{station}" '
                                 f'endElement="delay" endConnector="in_{k}"/>'
                                 f'<ssd:Connection startElement="delay" startConnector="out_{k}" '
                                 f'endElement="controller" endConnector="ch_{k}.y"/>')
    with load_system(built_examples / "hmbtr") as plain:
        from orchestrator.master import execution_order

        order = [c for c in execution_order(plain) if c != "controller"]
    step = f'<rc:Step size="{H!r}" algorithm="gauss-seidel" order="controller delay {" ".join(order)}"/>'
    text, n = re.subn(r"<rc:Step size=[^>]*/>(?=</ssc:Annotation>\s*</ssd:Annotations>\s*</ssd:DefaultExperiment)",
                      step, text)
    assert n == 1
    ssd.write_text(text)
    return root


def _band_poles(z: np.ndarray, dt: float) -> np.ndarray:
    """Complex poles (upper half) of natural frequency 5 Hz - 1 kHz, as s [rad/s]."""
    z = z[np.abs(z) > 1e-9]
    s = np.log(z.astype(complex)) / dt
    f = np.abs(s) / (2 * np.pi)
    return s[(s.imag > 0) & (f >= 5.0) & (f <= 1000.0)]


def _paired_distance(target: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Relative s-plane distance of each target pole to its partner (minimum-cost assignment)."""
    cost = np.abs(target[:, None] - candidates[None, :]) / np.abs(target)[:, None]
    rows, cols = linear_sum_assignment(cost)
    return cost[rows, cols]


def _poles(path, overrides, algorithm="gauss_seidel", step=H):
    with load_system(path, overrides={**LINEAR, **overrides}) as system, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the delay FMU has no provider: identified, and said so
        return _band_poles(loop_from_system(system, step_size=step, algorithm=algorithm).poles(), step)


def test_delay_fmu_loop_model_equals_its_cosimulation(delayed_hmbtr):
    """The analytic model with the identified delay FMU reproduces the co-simulation (so the pole
    comparison below is about the co-simulation)."""
    overrides = {**LINEAR, "delay.steps": 2}
    with load_system(delayed_hmbtr, overrides=overrides) as system, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        n = 400
        t = np.arange(n + 1) * H
        exc = 0.1 * (t >= 5 * H)
        cosim = simulate(system, stop_time=n * H, step_size=H, algorithm="gauss_seidel",
                         inputs={"exc_NDE_x": lambda tt: 0.1 * (tt >= 5 * H - 1e-12)})
        ps = loop_from_system(system, step_size=H, algorithm="gauss_seidel").periodic_system()
        U = np.zeros((len(ps.inputs), n + 1))
        U[list(ps.inputs).index("exc_NDE_x")] = exc
        y = ps.simulate(U)
    for k, name in enumerate(ps.outputs):
        ref = y[k]
        assert np.abs(ref).max() > 1e-3, name
        assert np.sqrt(np.mean((cosim[name] - ref) ** 2)) < 1e-8 * np.sqrt(np.mean(ref ** 2)), name


@pytest.mark.parametrize("d", [50e-6, 100e-6, 200e-6])
def test_sensor_transport_delay_equals_controller_extra_delay(built_examples, delayed_hmbtr, d):
    """Poles of (sensor delay d, extra_delay 0) and (no sensor delay, extra_delay d) within 1 %."""
    via_controller = _poles(built_examples / "hmbtr", {"controller.extra_delay": d})
    via_sensor = _poles(delayed_hmbtr, {"delay.steps": int(round(d / H))})
    dist = _paired_distance(via_controller, via_sensor)
    print(f"d = {d * 1e6:.0f} us: {len(dist)} poles 5 Hz-1 kHz, worst relative shift {dist.max():.2e}")
    assert len(dist) == len(via_controller) >= 8
    assert dist.max() < 1e-9


@pytest.mark.parametrize("algorithm, order", [("gauss_seidel", 2), ("jacobi", 1)])
def test_schemes_converge_to_the_reference(built_examples, algorithm, order):
    """Worst relative pole distance to the reference at h = Ts/N, N = 4, 8, 16: falls as h^order
    (module docstring: second order for Gauss-Seidel with the step-average force, first for Jacobi)."""
    with load_system(built_examples / "hmbtr", overrides=LINEAR) as system:
        ref = _band_poles(np.exp(continuous_poles(reference_from_system(system)) * TS), TS)
    errors = []
    for n in (4, 8, 16):
        errors.append(_paired_distance(ref, _poles(built_examples / "hmbtr", {}, algorithm, TS / n)).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"{algorithm}: worst pole distance {[f'{e:.3e}' for e in errors]} at N = 4, 8, 16; "
          f"observed order {[f'{p:.2f}' for p in orders]}")
    assert errors[-1] < errors[0]
    assert np.all((orders > order - 0.2) & (orders < order + 0.25))
