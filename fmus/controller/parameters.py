"""Parameters of the sampled AMB controller: one frozen dataclass, field names = FMU parameter names.

The control law itself is data: a JSON (or TOML) document in the string field ``law`` (format in
:mod:`fmus.controller.laws`). The same object gives the FMU's behaviour and, through
:func:`fmus.controller.laws.controller_discrete_ss`, the linear model used by the analytic closed loop.

Units: displacement inputs [m] are turned into sensor volts by ``sensor_gain`` [V/m] inside the
controller; the law maps sensor volts [V] to control volts [V] (the HMBTR gains are V/V: Kp = 5 V/V
with 8000 V/m, k_a = 0.6 A/V and k_i ~ 2.6 N/A gives a bearing stiffness of ~6e4 N/m, well above
the |k_x| ~ 1.6e3 N/m it must overcome; a V/m reading would not levitate the rotor).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass, fields

from fmus.errors import DefinitionError

N_CHANNELS = 4  # fixed at build time; the law chooses which channels it uses

_HMBTR_PID_FILTERS = [
    {"type": "lowpass", "order": 2, "frequency_hz": 600.0},
    {"type": "notch", "frequency_hz": 112.0, "depth_db": -20.0, "damping": 0.2},
    {"type": "notch", "frequency_hz": 480.0, "depth_db": -20.0, "damping": 0.2},
]

#: HMBTR radial SISO PID (thesis Table 12) with its 600 Hz 2nd-order low-pass and 112/480 Hz notches;
#: channel 1 = DE_x, channel 2 = NDE_x.
HMBTR_PID_LAW = {
    "kind": "siso",
    "channels": [1, 2],
    "channel_blocks": {
        "1": [{"type": "pid", "kp": 5.0, "ki": 0.0, "kd": 0.06, "tf": 2.65e-4}, *_HMBTR_PID_FILTERS],
        "2": [{"type": "pid", "kp": 5.0, "ki": 0.5, "kd": 0.06, "tf": 2.65e-4}, *_HMBTR_PID_FILTERS],
    },
}


@dataclass(frozen=True)
class ControllerParameters:
    """Sampled controller.

    Attributes
    ----------
    sample_period : float
        Controller sampling period ``Ts`` [s] (5 kHz: 2e-4 s), independent of the communication step.
    sensor_gain : float
        Displacement sensor gain ``k_s`` [V/m] (eddy-current probes: 8000 V/m).
    quantization : bool
        Apply the ADC/DAC models (range clipping and quantization). Off: ideal converters.
    adc_bits, dac_bits : int
        Converter resolution [bit].
    adc_range, dac_range : float
        Converter full scale: signals are clipped to ``[-range, +range]`` [V].
    computation_delay : int
        0: the output of sample k appears at ``t_k``; 1: at ``t_{k+1}`` (one-sample computation delay).
    extra_delay : float
        Further delay of the control output [s], any value >= 0: the output is interpolated linearly
        between the samples ``extra_delay / Ts`` back (a delay the model lacked, found by calibration).
    law : str
        Control-law specification, JSON or TOML (see :mod:`fmus.controller.laws`).
    """

    sample_period: float = 2e-4
    sensor_gain: float = 8000.0
    quantization: bool = True
    adc_bits: int = 16
    adc_range: float = 10.0
    dac_bits: int = 16
    dac_range: float = 10.0
    computation_delay: int = 0
    extra_delay: float = 0.0
    law: str = json.dumps(HMBTR_PID_LAW)

    def __post_init__(self):
        for name in ("sample_period", "sensor_gain", "adc_range", "dac_range"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise DefinitionError(None, name, f"must be a finite number > 0, got {v!r}")
        for name in ("adc_bits", "dac_bits"):
            v = getattr(self, name)
            if int(v) != v or not 1 <= v <= 32:
                raise DefinitionError(None, name, f"must be an integer in 1..32, got {v!r}")
        if not isinstance(self.extra_delay, (int, float)) or not 0 <= self.extra_delay < math.inf:
            raise DefinitionError(None, "extra_delay", f"must be a finite number >= 0, got {self.extra_delay!r}")
        if self.computation_delay not in (0, 1):
            raise DefinitionError(
                None, "computation_delay", f"must be 0 or 1, got {self.computation_delay!r}"
            )
        # Fail early on a malformed law: build it once (milliseconds).
        from fmus.controller.laws import restoring_law

        restoring_law(self)

    def law_spec(self) -> dict:
        """The parsed law (JSON first, then TOML)."""
        return parse_law(self.law)

    @classmethod
    def from_dict(cls, d: dict, *, file=None) -> ControllerParameters:
        """Build from field names; a dict ``law`` is serialized to JSON. Unknown names are an error."""
        types = {f.name: f.type for f in fields(cls)}
        unknown = sorted(set(d) - set(types))
        if unknown:
            raise DefinitionError(file, unknown[0], f"unknown controller parameter; known: {sorted(types)}")
        values = {}
        for k, v in d.items():
            try:
                if k == "law":
                    values[k] = v if isinstance(v, str) else json.dumps(v)
                elif k == "quantization":
                    values[k] = _boolean(v)
                elif k in ("adc_bits", "dac_bits", "computation_delay"):
                    if float(v) != int(float(v)):
                        raise ValueError(v)
                    values[k] = int(float(v))
                else:
                    values[k] = float(v)
            except (TypeError, ValueError):
                raise DefinitionError(file, k, f"invalid value {v!r} ({types[k]})") from None
        try:
            return cls(**values)
        except DefinitionError as exc:
            raise DefinitionError(file, exc.field, exc.message) from None

    from_fmu_parameters = from_dict

    def to_dict(self) -> dict:
        return asdict(self)


def _boolean(v) -> bool:
    """A Boolean from an FMU/SSV value: bool, 0/1, or the strings true/false (any case)."""
    if isinstance(v, str):
        if v.strip().lower() in ("true", "1"):
            return True
        if v.strip().lower() in ("false", "0"):
            return False
        raise ValueError(v)
    return bool(v)


def parse_law(text: str) -> dict:
    """Parse a law specification string (JSON or TOML) into a dict; ``DefinitionError`` on failure."""
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as json_exc:
        try:
            spec = tomllib.loads(text)
        except tomllib.TOMLDecodeError as toml_exc:
            raise DefinitionError(None, "law", f"neither JSON ({json_exc}) nor TOML ({toml_exc})") from None
    if not isinstance(spec, dict) or "kind" not in spec:
        raise DefinitionError(None, "law", "must be a table with a 'kind' key (siso, modal, state_space)")
    return spec
