"""FMI 2.0 co-simulation adapter of :mod:`fmus.amplifier` (four identical amplifier-actuator axes).

Variables (``k`` = 1..4): inputs ``axis_k.u`` [V] control voltage, ``axis_k.x`` [m] rotor displacement at
the bearing; outputs ``axis_k.F`` [N] force on the rotor (direct feedthrough of ``axis_k.x`` only),
``axis_k.F_mean`` [N] that force averaged over the step just taken (the exact impulse over the step divided
by ``h``, for a consumer that holds its force input over its step; also direct feedthrough of ``axis_k.x``
only; equal to ``axis_k.F`` before the first step),
``axis_k.i_c`` [A] control current, ``axis_k.i_1``/``axis_k.i_2`` [A] coil currents; parameters: every
field of :class:`~fmus.amplifier.parameters.AmplifierParameters`, same name, same SI unit.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, String

from fmus.amplifier.amplifier_actuator import AmplifierActuator
from fmus.amplifier.parameters import AmplifierParameters
from fmus.fmi_variables import DeclaredVariables

N_AXES = 4

PARAMETER_UNITS = {
    "amplifier_gain": ("A/V", "amplifier transconductance k_a"),
    "bandwidth_hz": ("Hz", "first-order current-loop bandwidth"),
    "coil_current_max": ("A", "upper limit of each coil current"),
    "coil_current_min": ("A", "lower limit of each coil current (0: unidirectional coils)"),
    "supply_voltage": ("V", "amplifier supply voltage (bounds the coil voltage)"),
    "coil_inductance": ("H", "inductance of one coil; 0 = from the magnetic circuit"),
    "coil_resistance": ("Ohm", "resistance of one coil"),
    "bias_current": ("A", "bias current of each coil"),
    "air_gap": ("m", "nominal air gap g0"),
    "turns": ("1", "coil turns N per electromagnet"),
    "pole_area": ("m2", "pole face area A_g"),
    "relative_permeability": ("1", "iron relative permeability mu_r"),
    "iron_path_length": ("m", "mean magnetic path length in iron"),
    "derating": ("1", "force correction coefficient eta (fringing, leakage)"),
    "pole_angle": ("rad", "pole axis angle to the actuator axis (force times cos)"),
    "current_gain": ("N/A", "override of k_i for the linear law; 0 = from the force law"),
    "position_stiffness": ("N/m", "override of k_x (< 0) for the linear law; 0 = from the force law"),
}


class AmplifierActuatorFmu(DeclaredVariables, Fmi2Slave):
    """Four amplifier-actuator axes: control voltage and displacement in, force and currents out."""

    author = "rotorcosim"
    description = "Power amplifier (1st-order current loop, current/voltage limits) + push-pull AMB actuator"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = AmplifierParameters()
        self._init_declarations()
        self._params = {f.name: getattr(defaults, f.name) for f in fields(AmplifierParameters)}
        self._u = np.zeros(N_AXES)
        self._x = np.zeros(N_AXES)
        self._model: AmplifierActuator | None = None
        self._force = np.zeros(N_AXES)
        self._force_mean = np.zeros(N_AXES)
        self._mean_dirty = True
        self._dirty = True

        for name in self._params:
            if name == "force_law":
                self.register_variable(
                    String(
                        name,
                        causality=Fmi2Causality.parameter,
                        variability=Fmi2Variability.fixed,
                        description="force law: 'nonlinear' (push-pull, eq. 17) or 'linear' (k_i i - k_x x)",
                        getter=lambda n=name: self._params[n],
                        setter=lambda v, n=name: self._set_param(n, v),
                    )
                )
                continue
            unit, text = PARAMETER_UNITS[name]
            self._real(
                name,
                unit,
                text,
                Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                getter=lambda n=name: float(self._params[n]),
                setter=lambda v, n=name: self._set_param(n, v),
            )
        for k in range(N_AXES):
            a = f"axis_{k + 1}"
            self._real(
                f"{a}.u",
                "V",
                f"control voltage, axis {k + 1}",
                Fmi2Causality.input,
                getter=lambda k=k: float(self._u[k]),
                setter=lambda v, k=k: self._set_input(self._u, k, v),
            )
            self._real(
                f"{a}.x",
                "m",
                f"rotor displacement at the bearing, axis {k + 1}",
                Fmi2Causality.input,
                getter=lambda k=k: float(self._x[k]),
                setter=lambda v, k=k: self._set_input(self._x, k, v),
            )
        for k in range(N_AXES):
            a = f"axis_{k + 1}"
            self._real(
                f"{a}.F",
                "N",
                f"force on the rotor, positive towards +x, axis {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._forces()[k]),
                depends=[f"{a}.x"],
            )
            self._real(
                f"{a}.F_mean",
                "N",
                f"force on the rotor averaged over the last communication step, axis {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._mean_forces()[k]),
                depends=[f"{a}.x"],
            )
            self._real(
                f"{a}.i_c",
                "A",
                f"control current (i_1 - i_2)/2, axis {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._ensure().control_current[k]),
            )
            self._real(
                f"{a}.i_1",
                "A",
                f"current of the +x coil, axis {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._ensure().i1[k]),
            )
            self._real(
                f"{a}.i_2",
                "A",
                f"current of the -x coil, axis {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._ensure().i2[k]),
            )
        self._check_interface()

    def _set_param(self, name, value):
        self._params[name] = value
        self._model = None  # parameters are 'fixed': they only change before initialization ends

    def _set_input(self, array, k, value):
        array[k] = value
        self._dirty = self._mean_dirty = True

    def _ensure(self) -> AmplifierActuator:
        if self._model is None:
            self._model = AmplifierActuator(AmplifierParameters.from_fmu_parameters(self._params), N_AXES)
            self._dirty = self._mean_dirty = True
        return self._model

    def _forces(self) -> np.ndarray:
        model = self._ensure()
        if self._dirty:
            self._force = model.force(self._x)
            self._dirty = False
        return self._force

    def _mean_forces(self) -> np.ndarray:
        model = self._ensure()
        if self._mean_dirty:
            self._force_mean = model.mean_force(self._x)
            self._mean_dirty = False
        return self._force_mean

    def exit_initialization_mode(self):
        self._ensure()

    def do_step(self, current_time: float, step_size: float) -> bool:
        self._ensure().step(self._u, step_size)
        self._dirty = self._mean_dirty = True
        return True
