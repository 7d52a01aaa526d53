"""The native rotor FMU (fmus/native/c/statespace.c) against its pythonfmu twin and against scipy's expm."""

from __future__ import annotations

import ctypes
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from twin import outputs_of, relative_error, run

from fmus.native import compile as cc
from fmus.rotor import load_linear_model

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

TOL = 1e-12
N_STEPS = 400


def _schedule(rng, inputs, n=N_STEPS, speeds=(100.0, 300.0), scale=10.0):
    """Random held inputs per step; the speed switches half way (a new discretization mid-run)."""
    rows = []
    for k in range(n):
        row = {name: scale * rng.normal() for name in inputs}
        row["speed"] = speeds[0] if k < n // 2 else speeds[1]
        rows.append(row)
    return rows


PARAMETER_SETS = {
    "nominal": None,
    "pedestal+mass+damping": {"pedestal.AMB_DE.mass": 4.0, "pedestal.AMB_DE.frequency_hz": 62.0,
                              "pedestal.AMB_DE.damping_ratio": 0.03, "pedestal.AMB_NDE.mass": 1.5,
                              "added_mass.AMB_NDE": 0.3, "added_mass.AMB_DE": 0.1, "modal_damping_scale": 1.7},
    "initial displacement": {"initial.AMB_DE.x": 1e-5, "initial.sensor_NDE.x": -2e-5, "modal_damping_scale": 0.5},
}


@pytest.mark.parametrize("case", PARAMETER_SETS)
def test_hmbtr_rotor_equals_its_pythonfmu_twin(native_rotor, twin_rotor, case):
    rng = np.random.default_rng(11)
    sched = _schedule(rng, ["AMB_DE.Fx", "AMB_NDE.Fx", "AMB_DE.Fx_ext", "AMB_NDE.Fx_ext"])
    outs = outputs_of(native_rotor)
    a = run(native_rotor, sched, outs, parameters=PARAMETER_SETS[case])
    b = run(twin_rotor, sched, outs, parameters=PARAMETER_SETS[case])
    assert np.abs(b).max() > 1e-6  # the rotor moved: the comparison is not between zeros
    assert relative_error(a, b) < TOL


def test_a_pedestal_changes_the_response(native_rotor):
    """The modification parameters reach the C model (not a comparison of two unmodified runs)."""
    rng = np.random.default_rng(3)
    sched = _schedule(rng, ["AMB_DE.Fx"], n=200)
    outs = outputs_of(native_rotor)
    a = run(native_rotor, sched, outs)
    b = run(native_rotor, sched, outs, parameters={"pedestal.AMB_DE.mass": 4.0})
    assert relative_error(b, a) > 1e-3


def test_ship_rotor_with_base_inputs_equals_its_twin(native_dir, twin_dir):
    """x/y rotor with frame translation, angular acceleration and gravity inputs (B columns), 16 states."""
    from fmus.build import build_fmu
    from fmus.native.rotor import build_native_rotor

    toml = ROOT / "examples/ship_rotor/rotor.toml"
    nat = build_native_rotor(native_dir, rotor_definition=toml, name="ship_rotor", platforms=("linux64",))
    py = build_fmu("rotor", twin_dir, rotor_definition=toml, name="ship_rotor")
    rng = np.random.default_rng(5)
    sched = _schedule(rng, ["node2.Fx", "node3.Fy", "disk.Fx_ext"], speeds=(50.0, 150.0))
    for row in sched:
        row.update({"base.ax": rng.normal(), "base.ay": rng.normal(), "base.alphax": 5 * rng.normal(),
                    "base.gy": -9.81 + 0.1 * rng.normal()})
    par = {"base.g0y": -9.81}
    outs = outputs_of(nat)
    a, b = run(nat, sched, outs, parameters=par), run(py, sched, outs, parameters=par)
    assert np.abs(b).max() > 1e-9
    assert relative_error(a, b) < TOL


@pytest.fixture(scope="module")
def expm_probe(tmp_path_factory):
    """statespace.c's matrix exponential compiled into a test library (tests/native/expm_probe.c)."""
    lib = tmp_path_factory.mktemp("probe") / "probe.so"
    cmd = [sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-linux-gnu.2.17", *cc.CFLAGS,
           f"-I{cc.C_DIR}", "-o", str(lib), str(cc.C_DIR / "fmi2_glue.c"), str(HERE / "expm_probe.c"), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    dll = ctypes.CDLL(str(lib))

    def expm(a):
        a = np.ascontiguousarray(a, dtype=float).copy()
        e = np.zeros_like(a)
        assert dll.probe_expm(a.shape[0], a.ctypes.data_as(ctypes.c_void_p), e.ctypes.data_as(ctypes.c_void_p)) == 0
        return e

    return expm


def test_matrix_exponential_matches_scipy(expm_probe):
    """Random matrices over 5 decades of norm (every Pade degree) and the Van Loan block of the rotor."""
    rng = np.random.default_rng(0)
    for scale in (1e-3, 1e-2, 0.2, 0.9, 2.0, 5.0, 30.0, 300.0):
        a = rng.normal(size=(14, 14)) * scale / 14
        ref = scipy.linalg.expm(a)
        assert np.abs(expm_probe(a) - ref).max() / np.abs(ref).max() < 1e-13, scale
    m = load_linear_model(ROOT / "examples/hmbtr/rotor.toml")
    n, k = m.B.shape
    for speed, h in ((0.0, 2e-4), (300.0, 2e-4), (1000.0, 1e-3), (50.0, 1e-5)):
        aug = np.zeros((n + k, n + k))
        aug[:n, :n], aug[:n, n:] = m.A(speed) * h, m.B * h
        ref = scipy.linalg.expm(aug)
        assert np.abs(expm_probe(aug) - ref).max() / np.abs(ref).max() < 1e-13, (speed, h)


def test_pmb_structure_model_equals_its_twin(native_dir, twin_dir):
    """A rotor FMU built from a model object (examples/pmb_viscoelastic): moment inputs, 24 states, x/y.

    This model is badly conditioned for the ZOH (Van Loan block 1-norm 1.3e6 at h = 0.2 ms, undamped
    modes): scipy's expm and the C one are each 6e-13 (relative) from a long-double reference per step, so
    two correct runtimes drift apart by a few 1e-12 over 400 steps; the bound is 2e-11 here (measured 5e-12).
    """
    from fmus.build import PMB_STRUCTURES, build_fmu
    from fmus.native.rotor import build_native_rotor
    from fmus.support.pmb_structure import load_structure_model

    system, parameter_set, name = PMB_STRUCTURES[0]
    model = load_structure_model(system, parameter_set=parameter_set)
    nat = build_native_rotor(native_dir, rotor_definition=model, name=name, platforms=("linux64",))
    py = build_fmu("rotor", twin_dir, rotor_definition=model, name=name)
    rng = np.random.default_rng(9)
    sched = _schedule(rng, ["upper_ring.Fx", "lower_ring.My", "top.Fy", "bottom.Fx_ext"], speeds=(0.0, 500.0))
    par = {"pedestal.top.mass": 2.0, "pedestal.top.frequency_hz": 150.0}
    outs = outputs_of(nat)
    a, b = run(nat, sched, outs, parameters=par), run(py, sched, outs, parameters=par)
    assert np.abs(b).max() > 1e-9
    assert relative_error(a, b) < 2e-11
