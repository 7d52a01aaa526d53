"""The viscoelastic ring support's linear provider (orchestrator/support_provider.py) is the FMU's own step.

1. Both builds of the support FMU (pythonfmu and native C), driven through FMPy with one random input
   sequence (displacements and velocities of all four directions, not derived from one another: the Hermite
   step takes them as independent end values), give the provider's read-after-step outputs to 1e-12 of
   the force scale, at a non-reference temperature and with non-default parameters (Arrhenius shift, ring
   height), so the parameter path is exercised. The memory (Maxwell) part is checked to matter: the purely
   instantaneous force differs by far more.
2. In the loop: examples/pmb_viscoelastic's analytic model (structure + two ring providers, Gauss-Seidel)
   reproduces the co-simulation of the SSP system to rounding, and no component is identified.
"""

import warnings

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestrator.linear_providers import PROVIDERS, loop_from_system
from orchestrator.master import load_system, simulate

H = 2e-5  # s
PARAMS = {"temperature": 318.15, "shift_law": 1, "activation_energy": 1.2e5, "height": 0.006}
MOTION = ("x", "y", "tilt_x", "tilt_y", "vx", "vy", "tilt_rate_x", "tilt_rate_y")
SCALE = {"x": 1e-4, "y": 1e-4, "tilt_x": 1e-3, "tilt_y": 1e-3, "vx": 0.05, "vy": 0.05, "tilt_rate_x": 0.5,
         "tilt_rate_y": 0.5}  # m, rad, m/s, rad/s


@pytest.fixture(scope="module")
def support_fmus(tmp_path_factory):
    from fmus.build import build_fmu
    from fmus.native.support import build_native_support

    out = tmp_path_factory.mktemp("support_fmus")
    return {"pythonfmu": build_fmu("support", out / "py"), "native": build_native_support(out / "native")}


def _drive(fmu, tmp_path, inputs: dict, n: int) -> np.ndarray:
    """Outputs (n, 4) read after each of ``n`` steps of ``fmu`` with ``inputs[name][k]`` set before step k."""
    unzip = extract(str(fmu), unzipdir=str(tmp_path / "unzipped"))
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="ring")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr[k] for k in ("temperature", "activation_energy", "height")],
                      [PARAMS[k] for k in ("temperature", "activation_energy", "height")])
        slave.setInteger([vr["shift_law"]], [PARAMS["shift_law"]])
        slave.exitInitializationMode()
        out = []
        for k in range(n):
            slave.setReal([vr[m] for m in MOTION], [inputs[m][k] for m in MOTION])
            slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)  # raises on error
            out.append(slave.getReal([vr[o] for o in ("Fx", "Fy", "Mx", "My")]))
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(out)


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
def test_provider_steps_like_the_fmu(support_fmus, tmp_path, build):
    fmu = support_fmus[build]
    model = PROVIDERS["support"].build(PROVIDERS["support"].resolve(PARAMS, fmu), H, fmu)
    assert model.outputs == ("Fx", "Fy", "Mx", "My")
    assert not np.any(model.B[:, model.inputs.index("temperature")])
    rng = np.random.default_rng(11)
    n = 300
    inputs = {m: SCALE[m] * rng.uniform(-1.0, 1.0, n) for m in MOTION}
    s = np.zeros(model.A.shape[0])
    lin = []
    for k in range(n):
        w = np.array([inputs[m][k] if m in inputs else 0.0 for m in model.inputs])
        s = model.A @ s + model.B @ w
        lin.append(model.C @ s + model.D @ w)
    lin = np.array(lin)
    got = _drive(fmu, tmp_path, inputs, n)
    scale = np.abs(lin).max(axis=0)  # per output: forces [N] and moments [N m] differ by 2-3 decades
    elastic = np.array([model.D @ [inputs[m][k] if m in inputs else 0.0 for m in model.inputs] for k in range(n)])
    assert np.all(np.abs(elastic - lin).max(axis=0) > 0.02 * scale)  # the Maxwell states carry real force
    err = np.abs(got - lin).max(axis=0) / scale
    assert np.all(err < 1e-12), err  # measured 4e-16 - 7e-16 (both builds)


def test_pmb_loop_model_reproduces_the_cosimulation(built_examples):
    """Structure at standstill, a force step at the top station, Gauss-Seidel in the declared order at
    2e-5 s for 400 steps (8 ms: the 470 Hz stator mode rings about 4 periods, the rings' memory acts)."""
    n = 400
    with load_system(built_examples / "pmb_viscoelastic") as system, warnings.catch_warnings():
        warnings.simplefilter("error")  # an identified component would warn
        spec = loop_from_system(system, step_size=H, algorithm="gauss_seidel")
        assert {c.kind for c in spec.components} == {"rotor", "support"}
        ps = spec.periodic_system()
        cosim = simulate(system, stop_time=n * H, step_size=H, algorithm="gauss_seidel",
                         inputs={"top_Fx": lambda tt: 1.0 * (tt >= 5 * H - 1e-12)})
    U = np.zeros((len(ps.inputs), n + 1))
    U[list(ps.inputs).index("top_Fx")] = 1.0 * (np.arange(n + 1) >= 5)
    y = ps.simulate(U)
    for k, name in enumerate(ps.outputs):
        ref = y[k]
        if name.endswith("_y"):
            assert np.abs(ref).max() < 1e-15, name  # x force, no spin: nothing in y
            continue
        assert np.abs(ref).max() > 1e-7, name
        assert np.abs(cosim[name] - ref).max() < 1e-9 * np.abs(ref).max(), name
