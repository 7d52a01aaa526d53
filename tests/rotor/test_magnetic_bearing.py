"""Magnetic-bearing element (fmus/rotor/magnetic_bearing.py): exact augmented modes vs closed forms and ROSS.

Closed form: a mass ``m`` at each end of a massless shaft element and one AMB under the first (rotations are
massless: the shaft only follows the masses, so the AMB's node moves on its own bearing, the other node is a
free body). Each AMB axis obeys ``m s^2 + K_b(s) = 0``, i.e. ``(m s^2 + k_x) den(s) + k_i k_a k_s num(s) = 0``
(+ ``k_i k_a k_s kd s den`` for an ideal derivative): its roots are every non-zero eigenvalue of the rotor with
the controller states. (With an AMB under both masses the two nodes' identical roots are found to ~1e-6
only, and single roots to 1e-9..2e-8: the massless, undamped rotations are algebraic coordinates, which
limits the QZ solve of the pencil; real shafts have rotary inertia, see the residual test below, 1e-12.)
"""

import dataclasses
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.rotor import load_linear_model, load_rotor
from fmus.rotor.assembly import ShaftElements, assemble
from fmus.rotor.campbell import campbell
from fmus.rotor.elements import PointMass
from fmus.rotor.magnetic_bearing import MagneticBearing
from fmus.rotor.modal import modes

E, G = 211e9, 81.2e9
KI, KX, KS, KA = 200.0, -8e5, 1e4, 1.5  # N/A, N/m, V/m, A/V
MASS = 10.0  # kg per node


def _two_mass_rotor(ambs):
    sh = ShaftElements(np.array([0.3]), np.array([0.05]), np.zeros(1), np.array([E]), np.array([G]),
                       np.zeros(1), np.array([E / (2 * G) - 1]), np.array([0.05]))
    return assemble(sh, point_masses=[PointMass(0, MASS), PointMass(1, MASS)], magnetic_bearings=ambs)


def _amb(node=0, **pid):
    return MagneticBearing.pid(node, current_gain=KI, position_stiffness=KX, sensor_gain=KS, amplifier_gain=KA,
                               **pid)


def _closed_form_roots(num, den, kd=0.0):
    g = KI * KA * KS
    p = np.polyadd(np.polymul([MASS, 0.0, KX], den), g * np.asarray(num, float))
    if kd:
        p = np.polyadd(p, g * kd * np.polymul([1.0, 0.0], den))
    return np.roots(p)


def _all_eigenvalues(model):
    res = modes(model, 0.0)
    osc = np.concatenate([res.eigenvalues, res.overdamped])
    return np.concatenate([osc, osc.conj(), res.real_eigenvalues])


@pytest.mark.parametrize(
    "pid, num, den",
    [
        # PD with derivative filter: kp + kd s / (tf s + 1)
        ({"kp": 1.0, "kd": 2e-3, "tf": 1e-4}, [1e-4 * 1.0 + 2e-3, 1.0], [1e-4, 1.0]),
        # PID with filter: (kp s (tf s + 1) + ki (tf s + 1) + kd s^2) / (s (tf s + 1))
        ({"kp": 1.0, "ki": 40.0, "kd": 2e-3, "tf": 1e-4},
         [1e-4 + 2e-3, 1.0 + 40.0 * 1e-4, 40.0], [1e-4, 1.0, 0.0]),
    ],
)
def test_amb_rotor_poles_are_the_closed_form_loop_roots(pid, num, den):
    model = _two_mass_rotor([_amb(**pid)])
    roots = _closed_form_roots(num, den)
    lam = _all_eigenvalues(model)
    assert lam.size == 2 * roots.size  # x and y, each with its own controller states; the free mass: zeros
    for r in roots:  # every root twice
        d = np.sort(np.abs(lam - r))
        assert d[1] <= 1e-7 * abs(r) and d[2] > 1e-6 * abs(r)  # measured 1e-9..2e-8 (see docstring)


def test_ideal_pd_is_a_damper_and_transfer_function_form_is_the_same_controller(tmp_path):
    kp, kd = 1.0, 2e-3
    ideal = _two_mass_rotor([_amb(kp=kp, kd=kd)])
    assert ideal.n_controller_states == 0  # tf = 0: velocity feedback, no state
    g = KI * KA * KS
    wn, c = np.sqrt((g * kp + KX) / MASS), g * kd
    expect = -c / (2 * MASS) + 1j * np.sqrt(wn**2 - (c / (2 * MASS)) ** 2)
    assert_allclose(modes(ideal, 0.0).eigenvalues, np.full(2, expect), rtol=1e-10)
    # a lead-lag written as a transfer function in the file: same poles as the closed form
    num, den = [3e-3, 1.0], [2e-4, 1.0]
    p = tmp_path / "amb.toml"
    p.write_text(f"""kind = "fe"
[[materials]]
name = "s"
youngs_modulus = {E}
shear_modulus = {G}
density = 0.0
[[shaft]]
length = 0.3
outer_diameter = 0.05
material = "s"
[[point_masses]]
node = 0
mass = {MASS}
[[point_masses]]
node = 1
mass = {MASS}
[[magnetic_bearings]]
node = 0
current_gain = {KI}
position_stiffness = {KX}
sensor_gain = {KS}
amplifier_gain = {KA}
controller = {{numerator = {num}, denominator = {den}}}
""")
    lam = _all_eigenvalues(load_rotor(p).model())
    for r in _closed_form_roots(num, den):
        assert np.sort(np.abs(lam - r))[1] <= 1e-7 * abs(r)


def test_receptance_through_an_amb_is_the_closed_form_dynamic_stiffness():
    from fmus.rotor.frf import receptance

    model = _two_mass_rotor([_amb(kp=1.0, ki=40.0, kd=2e-3, tf=1e-4)])
    model = dataclasses.replace(model, stations={"A": 0})
    f = np.array([5.0, 40.0, 300.0])
    H = receptance(model, f, inputs=["A.Fx"], outputs=["A.x"]).H[:, 0, 0]
    w = 2 * np.pi * f
    assert_allclose(H, 1 / (model.magnetic_bearings[0].dynamic_stiffness(1j * w) - MASS * w**2), rtol=1e-10)


def test_every_eigenvalue_of_a_real_amb_rotor_makes_its_dynamic_stiffness_singular():
    """``Z(s) = M s^2 + (C + Omega G) s + K + sum K_b(s) (x x^T + y y^T)`` with the closed-form ``K_b(s)`` of
    the controller's transfer function: singular at each eigenvalue, and as many eigenvalues as its
    determinant's degree (2 n_node_dofs + controller states)."""
    sh = ShaftElements(np.full(6, 0.1), np.full(6, 0.05), np.zeros(6), np.full(6, E), np.full(6, G),
                       np.full(6, 7810.0), np.full(6, E / (2 * G) - 1), np.full(6, 0.05))
    from fmus.rotor.elements import Disk

    ambs = [_amb(1, kp=1.0, ki=30.0, kd=2e-3, tf=1e-4), _amb(5, kp=1.2, kd=3e-3, tf=2e-4)]
    mech = assemble(sh, disks=[Disk(3, 12.0, 0.05, 0.09)])
    model = assemble(sh, disks=[Disk(3, 12.0, 0.05, 0.09)], magnetic_bearings=ambs)
    assert model.n_controller_states == 2 * (2 + 1)
    w = 8000 * np.pi / 30
    M, C, G_, K = mech.matrices(w)
    res = modes(model, w)
    lam = np.concatenate([res.eigenvalues, res.eigenvalues.conj(), res.overdamped, res.overdamped.conj(),
                          res.real_eigenvalues])
    assert lam.size + 2 * res.n_rigid == 2 * mech.n_dofs + model.n_controller_states
    worst = 0.0
    for s in lam:
        Z = M * s**2 + (C + w * G_) * s + K
        for a in ambs:
            for d in ("x", "y"):
                i = mech.dof(a.node, d)
                Z[i, i] += a.dynamic_stiffness(s)
        sv = np.linalg.svd(Z, compute_uv=False)
        worst = max(worst, sv[-1] / sv[0])
    assert worst < 1e-12


def test_equivalent_coefficients_and_rotor_modes_match_ross():
    rs = pytest.importorskip("ross")
    kw = {"g0": 1e-3, "i0": 1.0, "ag": 1e-4, "nw": 200, "k_amp": KA, "k_sense": KS}
    w = np.logspace(1, 4, 13)
    ross_amb = rs.MagneticBearingElement(n=0, kp_pid=1.0, ki_pid=20.0, kd_pid=2e-3, n_f=5000.0, frequency=w, **kw)
    ours = MagneticBearing.pid(0, current_gain=ross_amb.ki, position_stiffness=ross_amb.ks, sensor_gain=KS,
                               amplifier_gain=KA, kp=1.0, ki=20.0, kd=2e-3, tf=1 / 5000.0)
    k, c = ours.equivalent(w)
    assert_allclose(k, ross_amb.kxx, rtol=1e-10)
    assert_allclose(c, ross_amb.cxx, rtol=1e-10)
    # rotor level: a PD with a filter far above the modes (n_f = 1e12 rad/s) is frequency-independent in
    # ROSS (its equivalent k, c, read at frequency = speed and linearly interpolated in its table: a lower
    # n_f makes that interpolation visible at 1e-5); ours with the ideal derivative (tf = 0) is that damper
    steel = rs.Material(name="amb_steel", rho=7810.0, E=E, G_s=G)
    el = [rs.ShaftElement(L=0.1, idl=0.0, odl=0.05, material=steel) for _ in range(6)]
    pd = {"kp_pid": 1.0, "kd_pid": 2e-3, "n_f": 1e12}
    rotor = rs.Rotor(el, [rs.DiskElement(n=3, m=12.0, Id=0.05, Ip=0.09)],
                     [rs.MagneticBearingElement(n=j, frequency=np.array([1.0, 1e4]), **pd, **kw) for j in (1, 5)])
    sh = ShaftElements(np.full(6, 0.1), np.full(6, 0.05), np.zeros(6), np.full(6, E), np.full(6, G),
                       np.full(6, 7810.0), np.full(6, E / (2 * G) - 1), np.full(6, 0.05))
    from fmus.rotor.elements import Disk

    model = assemble(sh, disks=[Disk(3, 12.0, 0.05, 0.09)], magnetic_bearings=[
        MagneticBearing.pid(j, current_gain=ross_amb.ki, position_stiffness=ross_amb.ks, sensor_gain=KS,
                            amplifier_gain=KA, kp=1.0, kd=2e-3) for j in (1, 5)])
    for rpm in (0.0, 6000.0):
        s = rpm * np.pi / 30
        lam = np.linalg.eigvals(rotor.A(speed=s))
        theirs = lam[lam.imag > 1.0]
        mine = modes(model, s).eigenvalues[:6]
        nearest = theirs[np.argmin(np.abs(theirs[None, :] - mine[:, None]), axis=1)]
        assert_allclose(mine, nearest, rtol=1e-6)


def test_amb_rotor_campbell_and_cli_state_the_controller(tmp_path, capsys):
    from orchestrator.cli import main

    p = tmp_path / "amb.toml"
    p.write_text("""kind = "fe"
[[materials]]
name = "s"
youngs_modulus = 211e9
density = 7810
poisson = 0.3
[[shaft]]
length = 0.6
outer_diameter = 0.05
material = "s"
n_elements = 6
[[disks]]
node = 3
mass = 12.0
Id = 0.05
Ip = 0.09
[[magnetic_bearings]]
node = 1
name = "AMB_DE"
current_gain = 200.0
position_stiffness = -8e5
sensor_gain = 1e4
pid = {kp = 1.0, kd = 2e-3, tf = 1e-4}
[[magnetic_bearings]]
node = 5
current_gain = 200.0
position_stiffness = -8e5
sensor_gain = 1e4
pid = {kp = 1.0, kd = 2e-3, tf = 1e-4}
[stations]
DE = 1
[reduction]
inputs = ["DE"]
outputs = ["DE"]
""")
    model = load_rotor(p).model()
    assert model.n_controller_states == 4  # one filter state per axis and bearing
    speeds = np.array([0.0, 3000.0, 6000.0]) * np.pi / 30
    cb = campbell(model, speeds, n_modes=4)
    assert cb.solver == "full"
    for i, s in enumerate(speeds):  # the tracks are modes of the full augmented system
        f = modes(model, s).frequency_hz
        assert np.all(np.min(np.abs(f[None, :] - cb.frequency_hz[i][:, None]), axis=1) <= 1e-9 * f.max())
    assert main(["modes", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [a["controller_states"] for a in out["magnetic_bearings"]] == [2, 2]
    assert out["magnetic_bearings"][0]["name"] == "AMB_DE"
    # not reduced to an FMU model: the controller and amplifier FMUs are the bearing in co-simulation
    with pytest.raises(DefinitionError, match="reduction: a rotor with"):
        load_linear_model(p)


AMB_HEAD = """kind = "fe"
[[materials]]
name = "s"
youngs_modulus = 211e9
density = 7810
poisson = 0.3
[[shaft]]
length = 0.3
outer_diameter = 0.05
material = "s"
[[magnetic_bearings]]
node = 0
current_gain = 200.0
"""


@pytest.mark.parametrize(
    "body, field, message",
    [
        ("position_stiffness = 8e5\npid = {kp = 1.0}", "magnetic_bearings[0].position_stiffness", "<= 0"),
        ("position_stiffness = -8e5\ncontroller = {numerator = [1e-3, 1.0, 0.0], denominator = [1e-4, 1.0]}",
         "magnetic_bearings[0].controller.numerator", "improper"),
        ("position_stiffness = -8e5", "magnetic_bearings[0].pid", "exactly one"),
        ("position_stiffness = -8e5\npid = {kp = 1.0}\ncontroller = {numerator = [1.0], denominator = [1.0]}",
         "magnetic_bearings[0].pid", "exactly one"),
        ("position_stiffness = -8e5\ncontroller = {numerator = [1.0], denominator = [0.0, 0.0]}",
         "magnetic_bearings[0].controller.denominator", "is zero"),
        ("position_stiffness = -8e5\npid = {kp = 1.0, kd = 1e-3, tf = -1e-4}", "magnetic_bearings[0].pid.tf",
         ">= 0"),
        ("position_stiffness = -8e5\npid = {kp = 1.0, kq = 2.0}", "magnetic_bearings[0].pid.kq", "unknown key"),
        ("position_stiffness = -8e5\nsensor_gain = 0.0\npid = {kp = 1.0}", "magnetic_bearings[0].sensor_gain",
         "> 0"),
        ("position_stiffness = -8e5\npid = {tf = 1e-4}", "magnetic_bearings[0].pid.kp", "no gain"),
        ("pid = {kp = 1.0}", "magnetic_bearings[0].position_stiffness", "missing required field"),
    ],
)
def test_bad_magnetic_bearing_is_refused_with_file_and_field(tmp_path, body, field, message):
    p = tmp_path / "bad.toml"
    p.write_text(AMB_HEAD + body + "\n")
    with pytest.raises(DefinitionError) as exc:
        load_rotor(p)
    assert exc.value.field == field and message in exc.value.message and str(p) in str(exc.value)
