"""libcosim (libcosimpy) loads and steps the native rotor; the result is the exact ZOH response.

Run in a subprocess: a crash in native code must fail the test, not kill pytest.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from fmus.rotor import load_linear_model
from fmus.rotor.linear import zoh_discretize

ROOT = Path(__file__).resolve().parents[2]  # the repository (not from conftest: other folders have one)

H_NS, N_STEPS, SPEED, FORCE = 200_000, 50, 200.0, 1.0

SCRIPT = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size={h})
    rotor = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="rotor"))
    vr = {{v.name.decode(): v.reference for v in ex.slave_variables(rotor)}}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.real_initial_value(rotor, vr["AMB_DE.Fx"], {f})
    ex.real_initial_value(rotor, vr["speed"], {w})
    ex.simulate_until({n} * {h})
    names = json.loads(sys.argv[2])
    print("RESULT" + json.dumps(obs.last_real_values(rotor, [vr[n] for n in names])))
""").format(h=H_NS, n=N_STEPS, f=FORCE, w=SPEED)


def test_libcosim_steps_the_native_rotor(native_rotor):
    m = load_linear_model(ROOT / "examples/hmbtr/rotor.toml")
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(native_rotor), json.dumps(list(m.outputs))],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    y = np.array(json.loads(proc.stdout.split("RESULT", 1)[1]))
    Ad, Bd = zoh_discretize(m.A(SPEED), m.B, H_NS * 1e-9)
    x, u = np.zeros(m.n_states), np.zeros(len(m.inputs))
    u[m.inputs.index("AMB_DE.Fx")] = FORCE
    for _ in range(N_STEPS):
        x = Ad @ x + Bd @ u
    ref = m.C @ x + m.D @ u
    assert np.abs(ref).max() > 1e-7
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
