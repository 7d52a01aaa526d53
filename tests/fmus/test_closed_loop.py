"""Rotor + controller + amplifier FMUs coupled in FMPy reproduce the discrete closed loop built from the
same parameter objects (the analytic-vs-co-simulation contract, with the co-simulation's own hold).

The FMPy loop follows the controller's sampled-data convention (fmus/controller/sampled.py): the
controller steps first from the rotor output of the step's start, its command (no feedthrough) is the DAC
signal the amplifier is handed over the step; the amplifier's force then drives the rotor's step."""

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from numpy.testing import assert_allclose

from fmus.amplifier import AmplifierParameters, linear_gains
from fmus.controller import ControllerParameters, controller_discrete_ss
from fmus.rotor.linear import zoh_discretize

TS = 2e-4
N = 150
X0 = 2e-6  # initial DE displacement [m]; small enough that no current limit is reached


class _Fmu:
    def __init__(self, path, name, where, start=None):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(path), unzipdir=str(where / name)),  # the test's tmp_path
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for k, v in (start or {}).items():
            if isinstance(v, str):
                self.s.setString([self.vr[k]], [v])
            elif isinstance(v, bool):
                self.s.setBoolean([self.vr[k]], [v])
            else:
                self.s.setReal([self.vr[k]], [v])
        self.s.exitInitializationMode()

    def set(self, names, values):
        self.s.setReal([self.vr[n] for n in names], list(values))

    def get(self, names):
        return np.array(self.s.getReal([self.vr[n] for n in names]))

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


@pytest.mark.parametrize("n_sub", [1, 4])
def test_gauss_seidel_coupling_equals_the_discrete_closed_loop(built_fmus, rotor_model, n_sub, tmp_path):
    """Controller first (the sampled-data convention), then amplifier, then rotor, at h = Ts / n_sub."""
    # Bidirectional coil currents so that the loop stays linear (no clipping at zero coil current).
    amp_p = AmplifierParameters(force_law="linear", coil_current_min=-3.75)
    ctl_p = ControllerParameters(quantization=False)
    h = TS / n_sub
    n_steps = N * n_sub if n_sub == 1 else 2 * N
    rotor = _Fmu(built_fmus["rotor"], "rotor", tmp_path, {"initial.AMB_DE.x": X0})
    ctl = _Fmu(built_fmus["controller"], "ctl", tmp_path, {"quantization": False})
    amp = _Fmu(built_fmus["amplifier"], "amp", tmp_path, {"force_law": "linear", "coil_current_min": -3.75})
    x_names, f_names = ["AMB_DE.x", "AMB_NDE.x"], ["AMB_DE.Fx", "AMB_NDE.Fx"]
    cosim = []
    for k in range(n_steps):
        t = k * h
        x = rotor.get(x_names)
        cosim.append(x)
        ctl.set(["ch_1.y", "ch_2.y"], x)
        ctl.s.doStep(t, h)
        u = ctl.get(["ch_1.u", "ch_2.u"])   # the DAC signal over [t, t + h]
        amp.set(["axis_1.u", "axis_2.u", "axis_1.x", "axis_2.x"], [*u, *x])
        amp.s.doStep(t, h)
        rotor.set(f_names, amp.get(["axis_1.F", "axis_2.F"]))
        rotor.s.doStep(t, h)
    for fmu in (rotor, ctl, amp):
        fmu.close()

    # The same loop from the parameter objects: exact ZOH rotor and amplifier, the controller's (Ad..Dd)
    # sampling every n_sub-th step and its command held.
    Ad, Bd, Cd, Dd, _ = controller_discrete_ss(ctl_p)
    k_i, k_x = linear_gains(amp_p)
    Ar, Br = zoh_discretize(rotor_model.A(0.0), rotor_model.B, h)
    decay = math.exp(-2 * math.pi * amp_p.bandwidth_hz * h)
    xr, xc, ic = (
        np.linalg.lstsq(rotor_model.C, [X0, 0, 0, 0], rcond=None)[0],
        np.zeros(Ad.shape[0]),
        np.zeros(2),
    )
    ref = []
    for k in range(n_steps):
        x = rotor_model.C[:2] @ xr
        ref.append(x)
        if k % n_sub == 0:
            v = ctl_p.sensor_gain * x
            c = Cd @ xc + Dd @ v
            xc = Ad @ xc + Bd @ v
        ic = decay * ic + (1 - decay) * amp_p.amplifier_gain * c
        f = k_i * ic - k_x * x       # the amplifier's force after its step, at the x it was handed
        xr = Ar @ xr + Br @ f
    assert_allclose(np.array(cosim), np.array(ref), rtol=1e-9, atol=1e-16)
    assert np.abs(np.array(ref)).max() > 0.5 * X0  # the loop did something
