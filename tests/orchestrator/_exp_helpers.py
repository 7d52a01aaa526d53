"""Known linear test systems for the experiment, FRF and ISO 14839 tests.

A 2x2 MIMO plant with two lightly damped modes (80 Hz, zeta 0.02; 310 Hz, zeta 0.01), zero-order-hold
discretized at FS and followed by a one-sample delay, under a decentralized discrete PD controller with
a derivative low-pass (Tustin). The excitation ``e`` is added to the controller output: ``u = -K y + e``.
Every FRF the tests compare against is python-control's evaluation of these systems at
``z = exp(j w / FS)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from orchestrator.experiments import DiscreteLtiSimulator

FS = 8000.0
H = 1.0 / FS
MODES_HZ = (80.0, 310.0)
ZETAS = (0.02, 0.01)
SHAPES = np.array([[1.0, 0.8], [1.0, -0.6]])  # rows: dof (actuator = sensor, collocated), cols: mode
KP, KD, TAU = 0.6, 4e-4, 1.0 / (2 * np.pi * 2000.0)


def plant_continuous() -> control.StateSpace:
    """2x2 modal plant G(s) = sum_r phi_r phi_r^T w1^2 / (s^2 + 2 z w s + w^2); DC gain of order 1."""
    w1 = 2 * np.pi * MODES_HZ[0]
    terms = []
    for r, (f, z) in enumerate(zip(MODES_HZ, ZETAS, strict=True)):
        w = 2 * np.pi * f
        phi = SHAPES[:, r : r + 1]
        A = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
        B = np.vstack([np.zeros((1, 2)), w1**2 * phi.T])
        C = np.hstack([phi, np.zeros((2, 1))])
        terms.append(control.ss(A, B, C, np.zeros((2, 2))))
    return terms[0] + terms[1]


def plant() -> control.StateSpace:
    """Discrete plant: ZOH at FS with a one-sample input delay (z^-1 on each input)."""
    Gd = control.c2d(plant_continuous(), H, method="zoh")
    delay = control.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)), H)
    return Gd * delay


def controller(gain: float = 1.0) -> control.StateSpace:
    """Decentralized PD with derivative low-pass, K(s) = kp + kd s / (tau s + 1), Tustin at FS."""
    k = control.tf([KD + KP * TAU, KP], [TAU, 1.0])
    kd = control.c2d(control.ss(k), H, method="tustin")
    return gain * control.append(kd, kd)


def closed_loop(plant_sys=None, ctrl=None) -> control.StateSpace:
    """T_ye = (I + G K)^-1 G, by python-control's feedback (the analytic reference)."""
    return control.feedback(plant_sys or plant(), ctrl or controller(), sign=-1)


def closed_loop_simulator(
    *, gain: float = 1.0, noise: float = 0.0, seed: int = 0, extra_inputs=()
) -> DiscreteLtiSimulator:
    """Closed loop assembled by hand in state space; inputs e1, e2; outputs y1, y2 and commands u1, u2.

    ``u = e - (Ck xk + Dk y)``, ``y = Cg xg`` (Dg = 0 thanks to the delay). ``extra_inputs`` drive nothing
    (e.g. a speed connector for a run-up).
    """
    G, K = plant(), controller(gain)
    Ag, Bg, Cg = (np.asarray(m) for m in (G.A, G.B, G.C))
    Ak, Bk, Ck, Dk = (np.asarray(m) for m in (K.A, K.B, K.C, K.D))
    assert np.allclose(np.asarray(G.D), 0.0)
    nk = Ak.shape[0]
    A = np.block([[Ag - Bg @ Dk @ Cg, -Bg @ Ck], [Bk @ Cg, Ak]])
    B = np.vstack([Bg, np.zeros((nk, 2))])
    C = np.block([[Cg, np.zeros((2, nk))], [-Dk @ Cg, -Ck]])
    D = np.vstack([np.zeros((2, 2)), np.eye(2)])
    n_x = len(extra_inputs)
    B = np.hstack([B, np.zeros((B.shape[0], n_x))])
    D = np.hstack([D, np.zeros((4, n_x))])
    return DiscreteLtiSimulator(
        A,
        B,
        C,
        D,
        H,
        ("e1", "e2", *extra_inputs),
        ("y1", "y2", "u1", "u2"),
        output_noise_rms=noise,
        seed=seed,
    )


def open_loop_simulator(*, extra_inputs=(), noise: float = 0.0, seed: int = 0) -> DiscreteLtiSimulator:
    """The discrete plant alone; inputs f1, f2 (+ ``extra_inputs`` that drive nothing, e.g. a speed)."""
    G = plant()
    B = np.hstack([np.asarray(G.B), np.zeros((G.nstates, len(extra_inputs)))])
    D = np.hstack([np.asarray(G.D), np.zeros((2, len(extra_inputs)))])
    return DiscreteLtiSimulator(
        np.asarray(G.A),
        B,
        np.asarray(G.C),
        D,
        H,
        ("f1", "f2", *extra_inputs),
        ("y1", "y2"),
        output_noise_rms=noise,
        seed=seed,
    )


def frf(system, frequency_hz) -> np.ndarray:
    """Analytic FRF (n_f, n_out, n_in) of a discrete python-control system at z = exp(j w H)."""
    w = 2 * np.pi * np.asarray(frequency_hz, float)
    return np.moveaxis(np.asarray(control.frequency_response(system, w, squeeze=False).complex), -1, 0)


def db_deg_errors(H_est, H_ref):
    """Magnitude error [dB] and phase error [deg, wrapped to +-180] of an estimate against a reference."""
    ratio = np.asarray(H_est) / np.asarray(H_ref)
    return 20 * np.log10(np.abs(ratio)), np.degrees(np.angle(ratio))


@dataclass(frozen=True)
class DivergesAbove:
    """Wraps a simulator; runs whose excitation is faster than ``limit_hz`` get an output growing as e^(40 t).

    Stands in for a loop that goes unstable when excited above some frequency (e.g. saturation).
    """

    sim: DiscreteLtiSimulator
    limit_hz: float

    @property
    def inputs(self):
        return self.sim.inputs

    @property
    def outputs(self):
        return self.sim.outputs

    def __call__(self, inputs, *, step_size, n_steps, outputs):
        result = self.sim(inputs, step_size=step_size, n_steps=n_steps, outputs=outputs)
        u = next(iter(inputs.values()))
        crossings = np.count_nonzero(np.diff(np.signbit(u)))
        if crossings / (2 * n_steps * step_size) > self.limit_hz:
            growth = np.exp(40.0 * step_size * np.arange(n_steps + 1))  # 40 1/s, stays finite
            return {k: v * growth for k, v in result.items()}
        return result


MULTISINE_CL = f"""
[experiment]
kind = "multisine"
inputs = ["e1", "e2"]
outputs = ["y1", "y2", "u1", "u2"]
amplitude = 0.1
step_size = {H!r}

[multisine]
f_min_hz = 5.0
f_max_hz = 1000.0
frequency_resolution_hz = 5.0
settle_periods = 1
periods = 2
"""


def closed_loop_multisine():
    """Noise-free closed-loop multisine, 5..1000 Hz every 5 Hz; outputs y1, y2 and the commands u1, u2."""
    from orchestrator.experiments import parse_experiment, run_experiment

    return run_experiment(
        parse_experiment(MULTISINE_CL), closed_loop_simulator(), scheduler="serial", progress=False
    )


def split_y_u(est):
    """(T_ye (n_f, 2, 2), T_ue (n_f, 2, 2)) of an estimate whose outputs are y1, y2, u1, u2."""
    return est.H[:, :2, :], est.H[:, 2:, :]


@dataclass(frozen=True)
class Drifting:
    """Wraps a simulator and adds ``offset + rate * t`` to every output (a level drifting at ``rate`` /s)."""

    sim: DiscreteLtiSimulator
    rate: float
    offset: float = 0.0

    @property
    def inputs(self):
        return self.sim.inputs

    @property
    def outputs(self):
        return self.sim.outputs

    def __call__(self, inputs, *, step_size, n_steps, outputs):
        result = self.sim(inputs, step_size=step_size, n_steps=n_steps, outputs=outputs)
        ramp = self.offset + self.rate * step_size * np.arange(n_steps + 1)
        return {k: v + ramp for k, v in result.items()}
