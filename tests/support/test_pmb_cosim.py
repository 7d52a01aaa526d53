"""The PMB rotor of seed 000 as an SSP co-simulation (structure FMU + two ring support FMUs) against
:mod:`fmus.support.pmb_rotor`, the frequency-domain model of the same system.toml.

Tolerances:

- the ring-free structure model closed with the rings' ``k*(s)`` in the frequency domain is the same linear
  algebra as ``pmb_rotor`` (1e-9 relative);
- co-simulation, Gauss-Seidel at ``h = 2e-5 s``: the structure holds the ring forces of ``t`` over the step
  ``[t, t + h]`` (zero-order hold), an O(h) coupling error. The exact discrete-time analysis of that scheme
  (docs/validation_notes/pmb_viscoelastic.md) puts it at <= 0.6 % on the steady 1X deflection away from the
  resonances and from the off-plane dip near 27,300 rpm (there up to 4.8 %, outside the speeds tested here); the
  run-up adds its quasi-steady error (< 0.3 % this far from the rigid-body modes) and the unbalance force,
  sampled at the communication points and held, lags by half a step (``Omega h / 2`` = 1.1 deg at 300 Hz).
  Measured here: 0.86 % and 1.7 deg at most. Hence 1.5 % on amplitudes, 2.5 deg on phase, 1.5 % of the peak
  on a free-decay time history (measured 0.5-1.0 %).

The co-simulations run with single-threaded BLAS: after ``build_all`` has imported every slave, OpenBLAS runs
2 threads, and on the 2-core box the 36 x 36 mat-vecs and step re-discretizations of a run-up then take ~17x
longer (4.8 ms instead of 0.27 ms per macro step, measured).
"""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from fmus.rotor._threads import single_thread_blas
from fmus.support.pmb_rotor import (
    RPM,
    Unbalance,
    dynamic_stiffness,
    load_system,
    load_unbalances,
    mass_matrix,
    rotor_row,
    state_matrix,
    stator_row,
    unbalance_force,
    unbalance_response,
)
from fmus.support.pmb_structure import close_rings, load_structure_model, structure_model

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pmb_viscoelastic"
SYSTEM = EXAMPLE / "system.toml"
H = 2e-5  # s, the SSD's step


def _rotating(h_matrix, model, ext, unb, plane, speed):
    """Complex 1X amplitudes (x, y) at ``plane`` for the rotating force ``U W^2 (cos, sin)`` of ``unb``."""
    f = unb.amount * speed**2
    jx, jy = ext.index(f"{unb.name}.Fx"), ext.index(f"{unb.name}.Fy")
    ix, iy = model.output_index(f"{plane}.x"), model.output_index(f"{plane}.y")
    # Fx = Re(F e^{j theta}), Fy = Re(-j F e^{j theta})
    return (h_matrix[ix, jx] - 1j * h_matrix[ix, jy]) * f, (h_matrix[iy, jx] - 1j * h_matrix[iy, jy]) * f


@pytest.mark.parametrize("parameter_set", ["design", "verification"])
def test_structure_closed_with_the_rings_is_the_frequency_domain_model(parameter_set):
    """Rings fed back as -k*(j W) on the structure's ring connectors: the unbalance response of every case in
    both PMB planes equals pmb_rotor's direct solve, forward whirl only (|y| = |x|, y lags x by 90 deg)."""
    system = load_system(SYSTEM, parameter_set=parameter_set)
    model = load_structure_model(SYSTEM, parameter_set=parameter_set)
    ext = [n for n in model.inputs if not n.rsplit(".", 1)[0].endswith("_ring")]
    for rpm in (600.0, 2500.0, 6000.0, 18000.0, 30000.0):
        w = rpm * RPM
        hm = close_rings(model, system, 1j * w, w)
        for unb in load_unbalances(SYSTEM, parameter_set=parameter_set):
            z = np.linalg.solve(dynamic_stiffness(system, 1j * w, w), unbalance_force(system, unb, w))
            for plane, zp in system.planes:
                ref = (rotor_row(system, zp) - stator_row(system, zp)) @ z
                ax, ay = _rotating(hm, model, ext, unb, plane, w)
                np.testing.assert_allclose(ax, ref, rtol=1e-9)
                np.testing.assert_allclose(ay, -1j * ref, rtol=1e-9)


def test_ring_connectors_are_reciprocal_and_the_free_structure_matches_the_complex_model():
    """Forces/moments in and displacements/tilts out at the ring stations pair up (Maxwell-Betti: the
    receptance between them is symmetric at standstill, which fails if a tilt or moment sign is off), and the
    eigenvalues of the real two-plane model are those of pmb_rotor's ring-free complex model and their
    conjugates."""
    system = load_system(SYSTEM)
    model = structure_model(system)
    rings = [r.name for r in system.rings]
    ins = [model.input_index(f"{r}_ring.{leaf}") for r in rings for leaf in ("Fx", "Fy", "Mx", "My")]
    outs = [model.output_index(f"{r}_ring.{leaf}") for r in rings for leaf in ("x", "y", "tilt_x", "tilt_y")]
    s = 2 * np.pi * 30.0  # a real Laplace variable: the receptance is real and must be symmetric
    g = model.C @ np.linalg.solve(s * np.eye(model.n_states) - model.A(0.0), model.B)
    g = g[np.ix_(outs, ins)]
    np.testing.assert_allclose(g, g.T, rtol=1e-9, atol=1e-12 * np.abs(g).max())
    assert np.all(np.diag(g) > 0)  # a force or moment moves its own station its own way

    free = replace(system, rings=())
    w = 20000 * RPM
    a_c, _ = state_matrix(free, w)
    lam_c = np.linalg.eigvals(a_c)
    expected = np.concatenate([lam_c, lam_c.conj()])
    got = np.linalg.eigvals(model.A(w))
    scale = np.abs(expected).max()
    for lam in expected:
        assert np.min(np.abs(got - lam)) < 1e-7 * scale


def test_ssp_files_are_generated_from_system_toml():
    """SystemStructure.ssd, Verification.ssd and their .ssv ring parameters are what make_ssp.py writes."""
    spec = importlib.util.spec_from_file_location("pmb_make_ssp", EXAMPLE / "make_ssp.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for name, text in mod.files().items():
        assert (EXAMPLE / name).read_text() == text, f"{name} is stale: run examples/pmb_viscoelastic/make_ssp.py"


# ------------------------------------------------------------------------------------------ co-simulation
def _exact_response(system, speed, station_z, force):
    """pmb_rotor's exact response (its state matrix with the rings' Maxwell states, i.e. all its modes) to the
    force samples ``force`` (S,) [N] along x at rotor station ``station_z``, each held over one step ``H``
    (what the structure FMU does with an input). Returns the DOFs at the S + 1 communication points."""
    a, n = state_matrix(system, speed)
    b = np.zeros(a.shape[0], dtype=complex)
    b[n : 2 * n] = np.linalg.solve(mass_matrix(system), rotor_row(system, station_z))
    aug = np.zeros((a.shape[0] + 1,) * 2, dtype=complex)
    aug[:-1, :-1], aug[:-1, -1] = a * H, b * H
    e = expm(aug)
    phi, gam = e[:-1, :-1], e[:-1, -1]
    x = np.zeros(a.shape[0], dtype=complex)
    out = np.empty((force.size + 1, n), dtype=complex)
    out[0] = x[:n]
    for k, f in enumerate(force):
        x = phi @ x + gam * f
        out[k + 1] = x[:n]
    return out


@pytest.mark.parametrize(
    "parameter_set, ssd", [("design", "SystemStructure.ssd"), ("verification", "Verification.ssd")]
)
def test_cosimulated_free_decay_follows_the_frequency_domain_modes(built_examples, tmp_path, parameter_set, ssd):
    """A 2 N half-sine push of 4 ms (a soft hammer: its spectrum lies below ~400 Hz) at the first unbalance
    station of the configuration (design: top; verification rotor: upper balance plane), spinning at 6000 rpm,
    then free decay to 0.3 s: the relative deflection in both PMB planes (x and the gyroscopically coupled y)
    follows pmb_rotor's exact modal response (every mode of its state matrix, rings included) to 1.5 % of its
    peak; from 0.15 s on, where only the lightly damped rigid-body modes still ring (design: 41.7 Hz with
    2.3 % damping, 6 more periods), to 3 % of the remaining amplitude: a 0.5 % error in that mode's frequency
    would already put 3 % of phase error there."""
    from orchestrator.master import SystemSimulator
    from orchestrator.runners.pmb import stage_system

    if ssd == "SystemStructure.ssd":  # the example as `rotorcosim build-fmus` installs it
        path = built_examples / "pmb_viscoelastic"
    else:  # its FMU is built but only SystemStructure.ssd's are installed: stage it the same way
        path = stage_system(EXAMPLE, ssd, "system.toml", parameter_set, tmp_path)
    system = load_system(SYSTEM, parameter_set=parameter_set)
    case = load_unbalances(SYSTEM, parameter_set=parameter_set)[0]  # top / upper_plane
    speed, n_steps, n_on = 6000 * RPM, 15000, 200
    force = np.zeros(n_steps)
    force[:n_on] = 2.0 * np.sin(np.pi * (np.arange(n_on) + 0.5) / n_on)
    sim = SystemSimulator(str(path), algorithm="gauss_seidel")
    outputs = ["upper_pmb_x", "upper_pmb_y", "lower_pmb_x", "lower_pmb_y"]
    inputs = {"speed": np.full(n_steps + 1, speed), f"{case.name}_Fx": np.append(force, 0.0)}
    with single_thread_blas():
        got = sim(inputs, step_size=H, n_steps=n_steps, outputs=outputs)
    z = _exact_response(system, speed, case.z, force)
    late = slice(7500, None)
    for plane, zp in system.planes:
        ref = z @ (rotor_row(system, zp) - stator_row(system, zp))
        for part, name in ((ref.real, f"{plane}_x"), (ref.imag, f"{plane}_y")):
            peak = np.abs(part).max()
            assert peak > 1e-7  # the push moves both planes in both directions (gyroscopics couple y)
            err = np.abs(got[name] - part).max() / peak
            assert err < 0.015, f"{name}: {100 * err:.2f} % of the peak"
            late_peak = np.abs(part[late]).max()
            assert late_peak > 0.02 * peak  # still ringing
            err = np.abs(got[name][late] - part[late]).max() / late_peak
            assert err < 0.03, f"{name} after 0.15 s: {100 * err:.2f} % of the remaining amplitude"


def test_cosimulated_unbalance_runup_matches_the_frequency_domain_response(built_examples, tmp_path):
    """20 g mm at the top station, run-up 130 -> 300 Hz (7,800-18,000 rpm, above the rigid-body modes at 20,
    42, 104 Hz, the PMB planes' response falling by 1.7x and 6x) in 1 s: the tracked 1X relative deflection
    in both PMB planes equals pmb_rotor's steady unbalance response at the same speeds to 1.5 % and 2.5 deg
    (filter edges excluded: the first and last reported speed); written as an ``unbalance_response`` dataset
    it reads back as the calibration's data for the (case, plane) channels and agrees with its model."""
    from orchestrator.experiments.definition import load_experiment
    from orchestrator.experiments.runner import run_experiment
    from orchestrator.master import SystemSimulator

    exp = load_experiment(built_examples / "pmb_viscoelastic" / "experiments" / "runup_top.toml")
    settings = replace(exp.settings, speed_start_hz=130.0, speed_stop_hz=300.0, ramp_s=1.0, settle_s=0.25, points=35)
    exp = replace(exp, settings=settings, outputs=("upper_pmb_x", "upper_pmb_y", "lower_pmb_x", "lower_pmb_y"))
    assert exp.step_size == H
    sim = SystemSimulator(str(built_examples / "pmb_viscoelastic"), algorithm="gauss_seidel")
    with single_thread_blas():
        resp = run_experiment(exp, sim, scheduler="serial", progress=False)

    system = load_system(SYSTEM)
    top = {u.name: u for u in load_unbalances(SYSTEM)}["top"]
    unb = Unbalance(top.name, settings.unbalance_kg_m, top.z, top.phase)
    rpm = 60.0 * resp.speed_hz
    inner = slice(1, -1)
    for plane, zp in system.planes:
        ref = unbalance_response(system, rpm, unbalance=unb).dofs @ (rotor_row(system, zp) - stator_row(system, zp))
        for k, expected in ((resp.outputs.index(f"{plane}_x"), ref), (resp.outputs.index(f"{plane}_y"), -1j * ref)):
            a = resp.response[inner, k]
            np.testing.assert_allclose(np.abs(a), np.abs(expected[inner]), rtol=0.015)
            dphi = np.degrees(np.angle(a / expected[inner]))
            assert np.abs(dphi).max() < 2.5, f"{resp.outputs[k]}: phase off by {np.abs(dphi).max():.2f} deg"

    # the run-up as an unbalance_response dataset, read back the way `rotorcosim calibrate` reads it
    from orchestrator.calibration.pmb_model import PmbCalibrationModel, frf_data_from_unbalance
    from orchestrator.dataset import read_dataset
    from orchestrator.runners.pmb import write_unbalance_dataset

    planes = [p for p, _ in system.planes]
    write_unbalance_dataset(tmp_path / "ds", {"top": resp}, planes)
    model = PmbCalibrationModel.load(SYSTEM, parameter_set="design")
    data = frf_data_from_unbalance(read_dataset(tmp_path / "ds", min_points=8), model)
    assert data.channels == (("top", "upper_pmb"), ("top", "lower_pmb"))
    h_model = model.frf(data.frequency_hz, list(data.channels))
    # the dataset's 1X amplitude is for the experiment's 20 g mm; the model's for the case's 20 g mm too
    np.testing.assert_allclose(np.abs(data.H[inner]), np.abs(h_model[inner]), rtol=0.015)
