"""FMI 2.0 co-simulation adapter of :mod:`fmus.controller` (four channels, fixed at build time).

Variables (``k`` = 1..4): inputs ``ch_k.y`` [m] measured displacement, ``ch_k.exc`` [V] excitation added
to the control voltage; outputs ``ch_k.u`` [V] control voltage, ``ch_k.v`` [V] sensor signal ``k_s y``;
parameters: every field of :class:`~fmus.controller.parameters.ControllerParameters` (``law`` is a
string holding JSON or TOML; all parameters must be set before initialization ends).

Timing: the sampled-data convention of :mod:`fmus.controller.sampled` (samples at ``t0 + k Ts`` taken in
``doStep`` from the inputs set before it, excitation sampled with them, DAC delayed by
``computation_delay Ts + extra_delay``, ``ch_k.u`` = that signal averaged over the step just taken).
Direct feedthrough (declared in ModelStructure): ``ch_k.u`` depends on no input (setting inputs never
changes it: a master may step the controller before its sources); ``ch_k.v`` depends on ``ch_k.y``.
The modelDescription carries the VendorAnnotation ``<Tool name="org.rotorcosim"><SampledData/></Tool>``
(fmus/build.py) so that the project's master steps it first under Gauss-Seidel.

Errors (fmi2Error, one logged line naming the parameter): ``sample_period`` not finite or <= 0,
``computation_delay`` not 0 or 1, ``extra_delay`` negative, not finite or > 10 ``sample_period``, a
communication step <= 0.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from fmus.controller.parameters import N_CHANNELS, ControllerParameters
from fmus.controller.sampled import SampledController
from fmus.errors import RotorcosimError
from fmus.fmi_variables import DeclaredVariables

PARAMETERS = {
    "sample_period": (Real, "s", "controller sampling period"),
    "sensor_gain": (Real, "V/m", "displacement sensor gain"),
    "quantization": (Boolean, None, "apply ADC/DAC range clipping and quantization"),
    "adc_bits": (Integer, None, "ADC resolution [bit]"),
    "adc_range": (Real, "V", "ADC full scale (+/-)"),
    "dac_bits": (Integer, None, "DAC resolution [bit]"),
    "dac_range": (Real, "V", "DAC full scale (+/-)"),
    "computation_delay": (Integer, None, "0: DAC output at the sample; 1: one sample later"),
    "extra_delay": (Real, "s", "further delay of the DAC output (0 .. 10 sample_period)"),
    "law": (String, None, "control law specification, JSON or TOML (docs/fmus.md)"),
}


class ControllerFmu(DeclaredVariables, Fmi2Slave):
    """Sampled AMB controller: displacements and excitations in, control voltages and sensor signals out."""

    author = "rotorcosim"
    description = (
        "Sampled AMB controller (sensor gain, ADC/DAC, PID/filters/notch/lead-lag/modal/state-space laws)"
    )
    #: Written into modelDescription.xml as ``<Tool name="org.rotorcosim"><SampledData/></Tool>``.
    sampled_data = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_declarations()
        defaults = ControllerParameters()
        self._params = {f.name: getattr(defaults, f.name) for f in fields(ControllerParameters)}
        self._y = np.zeros(N_CHANNELS)
        self._exc = np.zeros(N_CHANNELS)
        self._model: SampledController | None = None
        self._start_time = 0.0
        self._out = np.zeros(N_CHANNELS)

        for name, (kind, unit, text) in PARAMETERS.items():
            self.register_variable(
                kind(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=text,
                    getter=lambda n=name: self._params[n],
                    setter=lambda v, n=name: self._set_param(n, v),
                ),
                nested=False,
            )
            if unit:
                self.fmi_units[name] = unit
        for k in range(N_CHANNELS):
            c = f"ch_{k + 1}"
            self._real(
                f"{c}.y",
                "m",
                f"measured rotor displacement, channel {k + 1}",
                Fmi2Causality.input,
                getter=lambda k=k: float(self._y[k]),
                setter=lambda v, k=k: self._set_input(self._y, k, v),
            )
            self._real(
                f"{c}.exc",
                "V",
                f"excitation added to the control voltage, channel {k + 1}",
                Fmi2Causality.input,
                getter=lambda k=k: float(self._exc[k]),
                setter=lambda v, k=k: self._set_input(self._exc, k, v),
            )
        for k in range(N_CHANNELS):
            c = f"ch_{k + 1}"
            self._real(
                f"{c}.u",
                "V",
                f"control voltage, channel {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._outputs()[k]),
                depends=[],
            )
            self._real(
                f"{c}.v",
                "V",
                f"sensor signal k_s y, channel {k + 1}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._params["sensor_gain"] * self._y[k]),
                depends=[f"{c}.y"],
            )
        self._check_interface()

    def _set_param(self, name, value):
        self._params[name] = value
        self._model = None

    def _set_input(self, array, k, value):
        array[k] = value  # never changes ch_k.u (no direct feedthrough)

    def _ensure(self) -> SampledController:
        if self._model is None:
            try:
                self._model = SampledController(
                    ControllerParameters.from_fmu_parameters(self._params), start_time=self._start_time
                )
            except RotorcosimError as exc:  # pythonfmu drops an exception's text: log it, then fail
                self.log(f"controller FMU: {exc}", Fmi2Status.error)
                raise
            # The model reads the slave's input arrays in place: no copy per step.
            self._model.y = self._y
            self._model.exc = self._exc
            self._out = np.zeros(N_CHANNELS)
        return self._model

    def _outputs(self) -> np.ndarray:
        # The command of the last step (0 before the first): read without building the model, so that an
        # invalid parameter is reported once, by exitInitializationMode, with its logged reason.
        return self._out

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)
        self._model = None
        self._out = np.zeros(N_CHANNELS)

    def exit_initialization_mode(self):
        self._ensure()

    def do_step(self, current_time: float, step_size: float) -> bool:
        model = self._ensure()
        try:
            model.do_step(current_time, step_size)
        except RotorcosimError as exc:
            self.log(f"controller FMU: {exc} at t = {current_time:g} s", Fmi2Status.error)
            raise
        self._out = model.outputs()
        return True
