"""A one-axis AMB-like loop with exactly known parameters, for testing calibration logic.

Plant: m x'' = k_i i + k_x x (negative stiffness k_x > 0), ZOH at h. Controller: PD on g x with an
optional fractional extra delay, excitation e added to its output. Output: the sensor signal g x.
"""

from types import MappingProxyType

import numpy as np

from fmus.rotor.linear import zoh_discretize
from orchestrator.calibration.loop_model import ComponentModel, LoopSpec
from orchestrator.linear_system import DiscreteComponent, LinearConnection, held_output_form

H = 2e-4


def plant_builder(p, h):
    m, ki, kx = p["mass"], p["k_i"], p["k_x"]
    A = np.array([[0.0, 1.0], [kx / m, -p["damping"] / m]])
    B = np.array([[0.0], [ki / m]])
    Ad, Bd = zoh_discretize(A, B, h)
    return DiscreteComponent("plant", Ad, Bd, np.array([[1.0, 0.0]]), np.zeros((1, 1)), ("i",), ("x",))


def controller_builder(p, h):
    g, kp, kd, tau = p["sensor_gain"], p["kp"], p["kd"], p["extra_delay"]
    # PD on y = g x:  v_k = -(kp y_k + kd (y_k - y_{k-1}) / h), then a delay of n + a samples.
    n = int(tau // h)
    a = tau / h - n
    L = n + 2  # shift register of past v
    # state: [y_{k-1}, v_{k-1}, ..., v_{k-L}]
    nx = 1 + L
    A, B, C, D = np.zeros((nx, nx)), np.zeros((nx, 1)), np.zeros((1, nx)), np.zeros((1, 1))
    dv_dy, dv_dyprev = -(kp + kd / h) * g, kd / h  # the stored y_{k-1} already carries g
    # v_k = dv_dy * x_k + dv_dyprev' * y_{k-1}, stored y is g x
    B[0, 0] = g
    # new v_{k} goes into slot 1; slots shift
    A[1, 0], B[1, 0] = dv_dyprev, dv_dy
    for j in range(2, nx):
        A[j, j - 1] = 1.0
    # output u_k = (1 - a) v_{k-n} + a v_{k-n-1}; v_k itself is not a state yet at time k
    def put(lag, w):
        if lag == 0:
            C[0, 0] += w * dv_dyprev
            D[0, 0] += w * dv_dy
        else:
            C[0, lag] += w
    put(n, 1 - a)
    put(n + 1, a)
    A2, B2, C2, D2 = held_output_form(A, B, C, D)
    return DiscreteComponent("ctrl", A2, B2, C2, D2, ("x",), ("i",))


def nominal_spec():
    plant = ComponentModel("plant", "toy_plant",
                           MappingProxyType({"mass": 4.0, "k_i": 40.0, "k_x": 3.0e4, "damping": 5.0}),
                           plant_builder,
                           tags={"actuator_negative_stiffness": "k_x", "actuator_current_gain": "k_i"},
                           metadata={"rotor_mass": 4.0})
    ctrl = ComponentModel("ctrl", "toy_ctrl",
                          MappingProxyType({"sensor_gain": 8000.0, "kp": 0.3, "kd": 8e-4, "extra_delay": 0.0}),
                          controller_builder, tags={"sensor_gain": "sensor_gain", "extra_delay": "extra_delay"})
    conns = (LinearConnection(("plant", "x"), ("ctrl", "x")), LinearConnection(("ctrl", "i"), ("plant", "i")))
    return LoopSpec((plant, ctrl), conns, {"exc": ((("plant", "i"), 1.0),)},
                    {"y": (("plant", "x"), 8000.0)}, H)
