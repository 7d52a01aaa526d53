"""The built FMUs run inside libcosim (libcosimpy) and survive repeated loading in one process.

Both run in a subprocess: a crash in native code must fail the test, not kill pytest.
"""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.linear import zoh_discretize

H_NS = 100_000  # 100 us in integer nanoseconds
N_STEPS = 20

LIBCOSIM_SCRIPT = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    paths = json.loads(sys.argv[1])
    ex = CosimExecution.from_step_size(step_size={h})
    idx = {{k: ex.add_local_slave(CosimLocalSlave(fmu_path=p, instance_name=k)) for k, p in paths.items()}}
    vr = {{k: {{v.name.decode(): v.reference for v in ex.slave_variables(i)}} for k, i in idx.items()}}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.real_initial_value(idx["amplifier"], vr["amplifier"]["axis_1.u"], 0.3)
    ex.real_initial_value(idx["rotor"], vr["rotor"]["AMB_DE.Fx"], 1.0)
    ex.real_initial_value(idx["rotor"], vr["rotor"]["speed"], 200.0)
    ex.real_initial_value(idx["controller"], vr["controller"]["ch_2.y"], 2e-5)
    ex.simulate_until({n} * {h})
    out = {{
        "i_c": obs.last_real_values(idx["amplifier"], [vr["amplifier"]["axis_1.i_c"]])[0],
        "x": obs.last_real_values(idx["rotor"], [vr["rotor"][n] for n in ("AMB_DE.x", "AMB_NDE.x")]),
        "v": obs.last_real_values(idx["controller"], [vr["controller"]["ch_2.v"]])[0],
    }}
    print("RESULT" + json.dumps(out))
""").format(h=H_NS, n=N_STEPS)


def _run(script, *args):
    proc = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")][-1]
    return json.loads(line[len("RESULT") :])


def test_fmus_run_in_libcosim_and_match_the_physics(built_fmus, rotor_model):
    paths = {k: str(v) for k, v in built_fmus.items()}
    res = _run(LIBCOSIM_SCRIPT, json.dumps(paths))
    h = H_NS * 1e-9
    assert_allclose(res["i_c"], 0.6 * 0.3 * (1 - np.exp(-2 * np.pi * 1350 * N_STEPS * h)), rtol=1e-12)
    Ad, Bd = zoh_discretize(rotor_model.A(200.0), rotor_model.B, h)
    x = np.zeros(4)
    for _ in range(N_STEPS):
        x = Ad @ x + Bd @ [1.0, 0.0]
    assert_allclose(res["x"], x[:2], rtol=1e-10)
    assert_allclose(res["v"], 8000.0 * 2e-5, rtol=1e-12)


REPEAT_SCRIPT = textwrap.dedent("""
    import contextlib, io, json, sys
    from fmpy import simulate_fmu
    values = []
    for _ in range(4):
        with contextlib.redirect_stdout(io.StringIO()):
            r = simulate_fmu(sys.argv[1], stop_time=1e-3, step_size=1e-4, output_interval=1e-4,
                             start_values={"bias_current": 0.7}, output=["axis_1.i_1"])
        values.append(float(r["axis_1.i_1"][-1]))
    print("RESULT" + json.dumps({"values": values, "fmus_file": sys.modules["fmus"].__file__}), flush=True)
    # Skip interpreter teardown: FMPy frees the pythonfmu instances, and pythonfmu 0.7 corrupts the heap on free
    # (docs/master.md; our master keeps instances alive). The regression tested here is the crash on reloading,
    # during the 4 runs above; the teardown crash (about 1 run in 10) is that other, known bug.
    import os
    os._exit(0)
""")


def test_the_same_fmu_loads_repeatedly_in_one_process(built_fmus):
    """Regression: pythonfmu 0.7.0 releases the entry module's namespace once per instantiation."""
    res = _run(REPEAT_SCRIPT, str(built_fmus["amplifier"]))
    assert_allclose(res["values"], [0.7] * 4, rtol=1e-12)
    # Standalone: the physics came from the FMU's own resources, not from this checkout.
    assert "/resources/fmus/" in res["fmus_file"].replace("\\", "/")
    assert not res["fmus_file"].startswith(str(Path(__file__).resolve().parents[2]))
