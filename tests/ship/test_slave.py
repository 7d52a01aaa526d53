"""The ship FMU slave class, driven in Python through pythonfmu's API, against the physics modules."""

import math
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.ship import slave as ship_slave
from fmus.ship.kinematics import mount_point_motion
from fmus.ship.seakeeping import Seakeeping, SeakeepingOptions, SeakeepingStepper
from fmus.ship.slave import ShipFmu
from fmus.ship.waves import JonswapSea


@pytest.fixture
def resources(tmp_path):
    """A resources folder as the FMU build makes it: the RESOURCE_FILES copied flat."""
    for p in ship_slave.RESOURCE_FILES:
        shutil.copy2(p, tmp_path / p.name)
    return tmp_path


def _instance(resources, **params):
    fmu = ShipFmu(instance_name="ship", resources=str(resources))
    vr = {v.name: k for k, v in fmu.vars.items()}
    for name, value in params.items():
        if isinstance(value, str):
            fmu.set_string([vr[name]], [value])
        elif isinstance(value, int):
            fmu.set_integer([vr[name]], [value])
        else:
            fmu.set_real([vr[name]], [value])
    fmu.setup_experiment(0.0, None, None)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    return fmu, vr


def test_resource_file_exists_and_is_small():
    assert len(ship_slave.RESOURCE_FILES) == 1
    assert ship_slave.RESOURCE_FILES[0].is_file()
    assert ship_slave.RESOURCE_FILES[0].stat().st_size < 2 * 1024**2


def test_variables_have_units_and_the_documented_names(resources):
    fmu = ShipFmu(instance_name="ship", resources=str(resources))
    names = {v.name for v in fmu.vars.values()}
    for n in ("mount.ax", "mount.ay", "mount.az", "mount.wx", "mount.wy", "mount.wz", "mount.alphax",
              "mount.alphay", "mount.alphaz", "surge", "sway", "heave", "roll", "pitch", "yaw", "heave_v",
              "pitch_a", "hs", "tp", "heading", "seed", "sea_state", "mount_point.x"):
        assert n in names
    reals = [v.name for v in fmu.vars.values() if type(v).__name__ == "Real"]
    assert set(reals) <= set(fmu.fmi_units)
    assert fmu.fmi_units["mount.alphay"] == "rad/s2" and fmu.fmi_units["heave_a"] == "m/s2"


def test_irregular_sea_outputs_match_seakeeping_and_kinematics(resources, vlcc_db):
    params = {"sea_state": "irregular", "hs": 6.0, "tp": 11.0, "heading": 2.6, "seed": 11,
              "n_components": 80, "mount_point.x": -140.0, "mount_point.y": 3.0, "mount_point.z": -2.0}
    fmu, vr = _instance(resources, **params)
    h = 0.2
    for k in range(500):
        fmu.do_step(k * h, h)
    model = Seakeeping(vlcc_db, options=SeakeepingOptions())
    waves = JonswapSea(6.0, 11.0, 2.6, seed=11, n_components=80).components(omega_range=vlcc_db.omega_range)
    stepper = SeakeepingStepper(model, waves)
    for k in range(1, 501):
        m = stepper.step(k * h)
    ref = mount_point_motion(m, [-140.0, 3.0, -2.0], vlcc_db.centre_of_gravity)
    got = lambda names: np.array(fmu.get_real([vr[n] for n in names]))  # noqa: E731
    dofs = ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    assert_allclose(got(dofs), m.position, rtol=1e-9, atol=1e-14)
    assert_allclose(got(["roll_a", "pitch_a"]), m.acceleration[3:5], rtol=1e-9, atol=1e-14)
    assert_allclose(got(["mount.ax", "mount.ay", "mount.az"]), ref.acceleration, rtol=1e-9, atol=1e-14)
    assert_allclose(got(["mount.wx", "mount.wy", "mount.wz"]), ref.angular_velocity, rtol=1e-9, atol=1e-14)
    assert_allclose(got(["mount.alphax", "mount.alphay", "mount.alphaz"]), ref.angular_acceleration,
                    rtol=1e-9, atol=1e-14)
    assert_allclose(got(["wave.elevation"])[0], waves.elevation(100.0), rtol=1e-9)
    g_ship = 9.81 * np.array([m.position[4], -m.position[3], -1])
    assert_allclose(got(["mount.gx", "mount.gy", "mount.gz"]), g_ship, rtol=1e-12)
    # a 6 m sea moves a VLCC by a measurable amount
    assert 0.05 < np.max(np.abs(got(["heave"]))) + abs(got(["pitch"])[0]) * 140


def test_regular_wave_start_time_offset(resources):
    """Time comes from the master's communication points: starting at t0 = 10 s, the wave phase too."""
    fmu = ShipFmu(instance_name="ship", resources=str(resources))
    vr = {v.name: k for k, v in fmu.vars.items()}
    fmu.setup_experiment(10.0, None, None)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    fmu.do_step(10.0, 0.5)
    assert_allclose(fmu.get_real([vr["wave.elevation"]])[0], 1.0 * math.cos(0.5 * 10.5), rtol=1e-12)


@pytest.mark.parametrize("params, match", [
    ({"sea_state": "irregular", "hs": -2.0}, "Hs: must be > 0"),
    ({"sea_state": "irregular", "tp": 0.0}, "Tp: must be > 0"),
    ({"heading": float("nan")}, "heading: must be a finite number"),
    ({"wave_frequency": 3.0}, "frequency: regular wave frequency 3 rad/s is outside"),
    ({"sea_state": "storm"}, "sea_state: must be 'regular' or 'irregular'"),
])
def test_bad_parameters_raise_definition_error(resources, params, match):
    with pytest.raises(DefinitionError, match=match):
        _instance(resources, **params)
