"""Parameters of one power-amplifier + radial AMB actuator axis (push-pull electromagnet pair).

One frozen dataclass is the single source of truth: the FMU slave, the linear models
(:func:`fmus.amplifier.current_loop.amplifier_ss`) and the analytic closed-loop model are built from the
same object. The FMU parameter names are exactly the field names, so an SSP ``.ssv`` parameter set maps
onto :meth:`AmplifierParameters.from_fmu_parameters` one to one.

Sign convention (stated once for the package): coil 1 sits on the ``+x`` side of the rotor, coil 2 on
the ``-x`` side; a positive control voltage raises the coil-1 current (``i_1 = i_b + i_c``) and lowers
the coil-2 current (``i_2 = i_b - i_c``), so a positive control current pulls the rotor towards ``+x``.
A positive force pushes the rotor in ``+x``. The linearized law is ``F = k_i i_c - k_x x`` with the
thesis' sign: ``k_x < 0`` (negative stiffness: a rotor displaced towards ``+x`` is pulled further
towards ``+x``).

All values are SI. The HMBTR defaults are converted from the thesis' inch units once, visibly, in
:meth:`AmplifierParameters.hmbtr_radial`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from fmus.errors import DefinitionError

INCH = 0.0254  # m per inch
LBF = 4.4482216152605  # N per lbf

FORCE_LAWS = ("nonlinear", "linear")


def _is_number(v) -> bool:
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


@dataclass(frozen=True)
class AmplifierParameters:
    """One amplifier-actuator axis.

    Attributes
    ----------
    amplifier_gain : float
        Transconductance ``k_a`` [A/V] from control voltage to control current.
    bandwidth_hz : float
        First-order current-loop bandwidth [Hz] (thesis eq. 21: 1350 Hz radial).
    coil_current_max : float
        Upper limit of each coil current [A] (the smaller of amplifier peak 10 A and actuator peak 3.75 A).
    coil_current_min : float
        Lower limit of each coil current [A]. 0 models unidirectional coil currents, the usual AMB practice
        (a reversed current would still attract).
    supply_voltage : float
        Amplifier supply voltage [V]; bounds the coil voltage, hence the current slew rate.
    coil_inductance : float
        Inductance of one coil [H]; 0 means "compute from the magnetic circuit",
        ``L = mu0 N^2 A_g / (2 g0 + l / mu_r)``.
    coil_resistance : float
        Resistance of one coil [Ohm] (an assumption for the HMBTR: 24 AWG, ~11 m of wire).
    bias_current : float
        Bias current ``i_b`` of each coil [A].
    air_gap : float
        Nominal air gap ``g0`` [m].
    turns : float
        Coil turns ``N`` per electromagnet [-].
    pole_area : float
        Pole face area ``A_g`` of one pole [m^2].
    relative_permeability : float
        Iron relative permeability ``mu_r`` [-].
    iron_path_length : float
        Mean magnetic path length in iron ``l`` [m].
    derating : float
        Correction coefficient ``eta`` for fringing and leakage [-] (0.8 radial, 0.9 thrust);
        multiplies the force.
    pole_angle : float
        Angle between a pole's axis and the actuator axis [rad]; the force is multiplied by
        ``cos(pole_angle)``. 0 reproduces the thesis' eq. 16 as written.
    force_law : str
        ``"nonlinear"`` (push-pull law, eq. 17) or ``"linear"`` (``F = k_i i_c - k_x x``, eq. 18).
    current_gain : float
        Override of ``k_i`` [N/A] used by the linear law; 0 means "compute from the force law" (eq. 19).
    position_stiffness : float
        Override of ``k_x`` [N/m] (negative) used by the linear law; 0 means "compute" (eq. 20).
    """

    amplifier_gain: float = 0.6
    bandwidth_hz: float = 1350.0
    coil_current_max: float = 3.75
    coil_current_min: float = 0.0
    supply_voltage: float = 90.0
    coil_inductance: float = 0.0
    coil_resistance: float = 1.0
    bias_current: float = 0.5
    air_gap: float = 0.03 * INCH
    turns: float = 218.0
    pole_area: float = 0.30 * 0.616 * INCH**2
    relative_permeability: float = 1000.0
    iron_path_length: float = 3.1 * INCH
    derating: float = 0.8
    pole_angle: float = 0.0
    force_law: str = "nonlinear"
    current_gain: float = 0.0
    position_stiffness: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            if f.name == "force_law":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise DefinitionError(None, f.name, f"must be a finite number, got {value!r}")
        positive = (
            "amplifier_gain",
            "bandwidth_hz",
            "coil_current_max",
            "supply_voltage",
            "air_gap",
            "turns",
            "pole_area",
            "relative_permeability",
            "derating",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise DefinitionError(None, name, f"must be > 0, got {getattr(self, name)!r}")
        for name in ("coil_inductance", "coil_resistance", "bias_current", "iron_path_length"):
            if getattr(self, name) < 0:
                raise DefinitionError(None, name, f"must be >= 0, got {getattr(self, name)!r}")
        if not self.coil_current_min <= self.bias_current <= self.coil_current_max:
            raise DefinitionError(
                None,
                "bias_current",
                f"{self.bias_current} A lies outside the coil "
                f"current range [{self.coil_current_min}, {self.coil_current_max}] A",
            )
        if self.force_law not in FORCE_LAWS:
            raise DefinitionError(None, "force_law", f"must be one of {FORCE_LAWS}, got {self.force_law!r}")
        if self.position_stiffness > 0:
            raise DefinitionError(
                None,
                "position_stiffness",
                f"k_x is negative (F = k_i i - k_x x); got {self.position_stiffness} N/m",
            )

    @classmethod
    def from_dict(cls, d: dict, *, file=None) -> AmplifierParameters:
        """Build from a mapping of field names (unknown names are an error naming ``file``)."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise DefinitionError(file, unknown[0], f"unknown amplifier parameter; known: {sorted(names)}")
        try:
            values = {k: (str(v) if k == "force_law" else float(v)) for k, v in d.items()}
        except (TypeError, ValueError):
            bad = next(k for k, v in d.items() if k != "force_law" and not _is_number(v))
            raise DefinitionError(file, bad, f"must be a number, got {d[bad]!r}") from None
        try:
            return cls(**values)
        except DefinitionError as exc:
            raise DefinitionError(file, exc.field, exc.message) from None

    from_fmu_parameters = from_dict

    def to_dict(self) -> dict:
        return asdict(self)

    def with_(self, **changes) -> AmplifierParameters:
        return replace(self, **changes)

    @classmethod
    def hmbtr_radial(cls) -> AmplifierParameters:
        """HMBTR radial actuator with the implemented 0.5 A bias (thesis Tables 4, 7, 16; eqs. 16-22).

        Pole area: the thesis gives no ``A_g``; we take leg width x stator length of Table 16,
        0.30 in x 0.616 in. Iron path: not given for the radial actuator; 3.1 in estimated from the
        Table 16 geometry (two legs of ~0.67 in, back-iron arc of ~1.3 in between two of eight poles, rotor
        arc ~0.5 in). Coil resistance 1 Ohm is an assumption (not in the seed).
        """
        return cls(
            amplifier_gain=0.6,  # A/V, thesis Sect. 3.3.1
            bandwidth_hz=1350.0,  # Hz, eq. 21
            coil_current_max=3.75,  # A, Table 4 actuator peak (amplifier peak is 10 A)
            coil_current_min=0.0,
            supply_voltage=90.0,  # V, Copley JSP-090-10
            bias_current=0.5,  # A, Table 7 implemented (1.2 A specified)
            air_gap=0.03 * INCH,  # Table 16
            turns=218.0,  # Table 4
            pole_area=(0.30 * INCH) * (0.616 * INCH),  # leg width x stator length, Table 16
            relative_permeability=1000.0,  # Table 4
            iron_path_length=3.1 * INCH,  # estimate, see docstring
            derating=0.8,  # eta radial, Sect. 3.3
        )
