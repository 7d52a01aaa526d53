"""A rotor FMU built from an FE definition uses its frame-acceleration inputs."""

from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu
from numpy.testing import assert_allclose

from fmus.build import build_fmu
from fmus.rotor import load_linear_model

SHIP_ROTOR = Path(__file__).resolve().parents[2] / "examples" / "ship_rotor" / "rotor.toml"


def test_ship_rotor_fmu_follows_its_linear_model_under_frame_acceleration(tmp_path):
    fmu = build_fmu("rotor", tmp_path, rotor_definition=SHIP_ROTOR, name="ship_rotor")
    md = read_model_description(str(fmu))
    base = next(v for v in md.modelVariables if v.name == "base.ax")
    assert base.causality == "input" and base.unit == "m/s2" and "not yet used" not in base.description
    h, n = 1e-3, 400
    inputs = np.array([(k * h, 1.0) for k in range(n + 1)], dtype=[("time", float), ("base.ax", float)])
    res = simulate_fmu(str(fmu), start_time=0.0, stop_time=n * h, step_size=h, output_interval=h, input=inputs,
                       output=["disk.x"], fmi_call_logger=None)
    # Reference: the same linear model stepped exactly (ZOH) with the same held input.
    from fmus.rotor.linear import zoh_discretize

    model = load_linear_model(SHIP_ROTOR)
    Ad, Bd = zoh_discretize(model.A0, model.B, h)
    u = np.zeros(len(model.inputs))
    u[model.input_index("base.ax")] = 1.0
    x = np.zeros(model.n_states)
    ref = []
    for _ in range(n):
        x = Ad @ x + Bd @ u
        ref.append(model.C[model.output_index("disk.x")] @ x)
    assert np.abs(ref).max() > 1e-9  # the frame acceleration moves the disk
    assert_allclose(res["disk.x"][-n:], ref, rtol=1e-8, atol=1e-15)
