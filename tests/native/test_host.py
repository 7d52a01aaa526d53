"""A C host with no Python in the process (fmus/native/c/host.c) runs the native rotor under ``env -i``.

Checks: 20 of 20 runs exit 0; inside each run re-instantiation, two instances at once and reset reproduce
the first run exactly (host.c's own checks); the outputs equal FMPy's on the same FMU and inputs.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
from twin import host_args, host_run, host_runs_agree, outputs_of, run

from fmus.native import compile as cc

N_STEPS, H = 300, 2e-4


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("host") / "host"
    cmd = [sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-linux-gnu.2.17", "-std=c99", "-O2", "-Wall",
           "-Wextra", "-Werror", f"-I{cc.C_DIR}", "-o", str(exe), str(cc.C_DIR / "host.c"), "-ldl", "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


def _host_args(host, fmu, folder):
    outs = outputs_of(fmu)
    return host_args(host, fmu, folder, input_name="AMB_DE.Fx", outputs=outs, n_steps=N_STEPS, h=H), outs


def test_native_rotor_runs_in_a_c_host_with_an_empty_environment(host, native_rotor, tmp_path):
    # a space in the path: the resource URI is percent-encoded
    args, outs = _host_args(host, native_rotor, tmp_path / "my fmu")
    results = [host_runs_agree(args)]
    schedule = [{"AMB_DE.Fx": 10.0 * np.sin(0.05 * k)} for k in range(N_STEPS)]
    ref = run(native_rotor, schedule, outs, h=H)[-1]
    assert np.abs(ref).max() > 1e-7
    np.testing.assert_allclose(results[0], ref, rtol=1e-14, atol=1e-14 * np.abs(ref).max())


def test_sources_rebuild_with_the_documented_command(host, native_rotor, tmp_path):
    """docs/fmus.md's rebuild line, with the system's C compiler when there is one (else Zig's)."""
    folder = tmp_path / "fmu"
    args, _ = _host_args(host, native_rotor, folder)
    shipped = host_run(args)
    src = folder / "sources"
    compiler = [shutil.which("cc")] if shutil.which("cc") else [sys.executable, "-m", "ziglang", "cc"]
    lib = tmp_path / "hmbtr_rotor.so"
    subprocess.run([*compiler, "-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-o", str(lib),
                    str(src / "fmi2_glue.c"), str(src / "statespace.c"), "-lm"], check=True, capture_output=True)
    args[3] = str(lib)
    np.testing.assert_allclose(host_run(args), shipped, rtol=1e-12, atol=1e-12 * np.abs(shipped).max())
