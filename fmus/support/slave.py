"""FMI 2.0 co-simulation slave of the viscoelastic ring support: a thin adapter over
:class:`fmus.support.element.ViscoelasticElement`.

Variables (SI):

- parameters (fixed): ring ``outer_diameter``, ``inner_diameter``, ``height`` [m]; material
  ``equilibrium_modulus`` [Pa], ``modulus_1..16`` [Pa], ``relaxation_time_1..16`` [s] (terms with zero modulus
  are unused), ``reference_temperature`` / ``glass_transition_temperature`` [K], ``kinetic_factor`` (bool),
  ``shift_law`` (0 = WLF, 1 = Arrhenius), ``wlf_c1`` [-], ``wlf_c2`` [K], ``activation_energy`` [J/mol],
  ``temperature_min`` / ``temperature_max`` [K] (fitted master-curve range; a warning is logged outside).
  Start values: the example Shore A40 butyl of :mod:`fmus.support.catalog` in the seed 000 ring
  (36/23 mm, 10 mm).
- inputs: relative motion stator minus housing ``x, y`` [m], ``tilt_x, tilt_y`` [rad], ``vx, vy`` [m/s],
  ``tilt_rate_x, tilt_rate_y`` [rad/s]; damper ``temperature`` [K].
- outputs: forces on the stator ``Fx, Fy`` [N] and moments ``Mx, My`` [N m]. They depend directly on the
  displacement and velocity inputs of their direction (instantaneous stiffness; see :meth:`forces`).

Time stepping. ``do_step(t, h)`` integrates the internal Maxwell states exactly for the cubic Hermite
interpolation between the inputs of the previous step and the inputs present at the call, which it takes as
the values at ``t + h``; the outputs then use the current displacement. This is exact (to the Hermite
interpolation, O(h^4)) under the project's Gauss-Seidel master, which sets a component's inputs from outputs
already advanced to ``t + h`` (the outputs declare direct dependence on the displacement and velocity inputs
so that Gauss-Seidel steps this FMU after its sources). Under Jacobi the inputs of ``t`` are used as the end
values, i.e. the element sees its input one macro step late -- the delay Jacobi puts on every connection
anyway -- and stays self-consistent (instantaneous and memory parts of the force see the same input).
A temperature change takes effect from the step in which it is first present. The internal states start
relaxed at the initial displacement (the support has been at rest there).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from fmus.errors import DefinitionError
from fmus.fmi_variables import DeclaredVariables
from fmus.support.catalog import butyl_shore_a40
from fmus.support.element import ViscoelasticElement, ViscoelasticSupport
from fmus.support.material import MasterCurveRangeWarning, Material
from fmus.support.prony import PronySeries
from fmus.support.ring import RingGeometry
from fmus.support.temperature import ArrheniusShift, WLFShift

MAX_TERMS = 16
_DISPLACEMENTS = ("x", "y", "tilt_x", "tilt_y")
_VELOCITIES = ("vx", "vy", "tilt_rate_x", "tilt_rate_y")
_OUTPUTS = ("Fx", "Fy", "Mx", "My")


def _units() -> dict:
    u = {
        "outer_diameter": "m",
        "inner_diameter": "m",
        "height": "m",
        "equilibrium_modulus": "Pa",
        "reference_temperature": "K",
        "glass_transition_temperature": "K",
        "wlf_c1": "1",
        "wlf_c2": "K",
        "activation_energy": "J/mol",
        "temperature_min": "K",
        "temperature_max": "K",
        "temperature": "K",
        "x": "m",
        "y": "m",
        "tilt_x": "rad",
        "tilt_y": "rad",
        "vx": "m/s",
        "vy": "m/s",
        "tilt_rate_x": "rad/s",
        "tilt_rate_y": "rad/s",
        "Fx": "N",
        "Fy": "N",
        "Mx": "N.m",
        "My": "N.m",
    }
    for i in range(1, MAX_TERMS + 1):
        u[f"modulus_{i}"] = "Pa"
        u[f"relaxation_time_{i}"] = "s"
    return u


class ViscoelasticSupportSlave(DeclaredVariables, Fmi2Slave):
    """Viscoelastic ring damper (generalized Maxwell, temperature shift) between stator and housing."""

    author = "rotorcosim"
    description = (
        "Viscoelastic ring support: generalized Maxwell (Prony) material with WLF/Arrhenius "
        "temperature shift; relative stator-housing motion in, forces and moments on the stator out"
    )
    UNITS = _units()
    DEPENDENCIES = {
        out: (disp, vel) for out, disp, vel in zip(_OUTPUTS, _DISPLACEMENTS, _VELOCITIES, strict=True)
    }

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # read by fmus/build.py when it completes modelDescription.xml (units, output dependencies)
        self.fmi_units = dict(self.UNITS)
        self.fmi_dependencies = {out: list(deps) for out, deps in self.DEPENDENCIES.items()}
        self.fmu_description = self.description
        mat = butyl_shore_a40()
        self.outer_diameter, self.inner_diameter, self.height = 0.036, 0.023, 0.010  # seed 000 Table 1/3
        self.equilibrium_modulus = float(mat.prony.equilibrium_modulus)
        for i in range(1, MAX_TERMS + 1):
            on = i <= mat.prony.n_terms
            setattr(self, f"modulus_{i}", float(mat.prony.moduli[i - 1]) if on else 0.0)
            setattr(self, f"relaxation_time_{i}", float(mat.prony.relaxation_times[i - 1]) if on else 1.0)
        self.reference_temperature = float(mat.reference_temperature)
        self.glass_transition_temperature = float(mat.glass_transition_temperature)
        self.kinetic_factor = bool(mat.use_kinetic_factor)
        self.shift_law = 0
        self.wlf_c1, self.wlf_c2 = float(mat.shift.c1), float(mat.shift.c2)
        self.activation_energy = 1.0e5
        self.temperature_min, self.temperature_max = (float(v) for v in mat.temperature_range)
        for name in _DISPLACEMENTS + _VELOCITIES:
            setattr(self, name, 0.0)
        self.temperature = float(mat.reference_temperature)
        self._element: ViscoelasticElement | None = None
        self._cache = None

        par = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
        reg = self.register_variable
        reg(Real("outer_diameter", description="outer diameter D of the elastomer ring", **par))
        reg(Real("inner_diameter", description="inner diameter d of the elastomer ring, d < D", **par))
        reg(Real("height", description="height h between the bonded faces of the ring, > 0", **par))
        reg(
            Real(
                "equilibrium_modulus",
                description="Prony equilibrium modulus E0 at the reference temperature",
                **par,
            )
        )
        for i in range(1, MAX_TERMS + 1):
            reg(Real(f"modulus_{i}", description=f"Prony modulus E_{i} (0 = term unused)", **par))
            reg(
                Real(
                    f"relaxation_time_{i}", description=f"Prony relaxation time tau_{i} = d_{i}/E_{i}", **par
                )
            )
        reg(Real("reference_temperature", description="reference temperature of the master curve", **par))
        reg(Real("glass_transition_temperature", description="glass transition temperature T_g", **par))
        reg(
            Boolean("kinetic_factor", description="scale moduli by T/T_ref above T_g (kinetic theory)", **par)
        )
        reg(Integer("shift_law", description="temperature shift law: 0 = WLF, 1 = Arrhenius", **par))
        reg(Real("wlf_c1", description="WLF constant C1 [-]", **par))
        reg(Real("wlf_c2", description="WLF constant C2", **par))
        reg(Real("activation_energy", description="Arrhenius activation energy", **par))
        reg(
            Real(
                "temperature_min", description="lower end of the fitted master-curve temperature range", **par
            )
        )
        reg(
            Real(
                "temperature_max", description="upper end of the fitted master-curve temperature range", **par
            )
        )
        inp = {"causality": Fmi2Causality.input, "variability": Fmi2Variability.continuous}
        for name, what in zip(
            _DISPLACEMENTS,
            ("x displacement", "y displacement", "rotation about x", "rotation about y"),
            strict=True,
        ):
            reg(Real(name, description=f"relative {what}, stator minus housing", **inp))
        for name, what in zip(
            _VELOCITIES,
            ("x velocity", "y velocity", "rotation rate about x", "rotation rate about y"),
            strict=True,
        ):
            reg(Real(name, description=f"relative {what}, stator minus housing", **inp))
        reg(Real("temperature", description="damper (elastomer) temperature", **inp))
        out = {"causality": Fmi2Causality.output, "variability": Fmi2Variability.continuous}
        for k, (name, what) in enumerate(
            zip(_OUTPUTS, ("force x", "force y", "moment about x", "moment about y"), strict=True)
        ):
            reg(
                Real(
                    name,
                    description=f"support {what} acting on the stator (opposite on the housing)",
                    getter=lambda k=k: self._output(k),
                    **out,
                )
            )
        self._check_interface()  # refuse an FMU built for other variables (stale build)

    # -- model construction -------------------------------------------------------------------------------
    def support(self) -> ViscoelasticSupport:
        """The :class:`ViscoelasticSupport` the current parameter values describe (validated)."""
        where = f"FMU instance {self.instance_name}"
        moduli, times = [], []
        for i in range(1, MAX_TERMS + 1):
            e, t = getattr(self, f"modulus_{i}"), getattr(self, f"relaxation_time_{i}")
            if not (math.isfinite(e) and e >= 0):
                raise DefinitionError(
                    where, f"modulus_{i}", f"Prony modulus must be finite and >= 0 Pa, got {e}"
                )
            if e > 0:
                if not (math.isfinite(t) and t > 0):
                    raise DefinitionError(
                        where, f"relaxation_time_{i}", f"relaxation time must be finite and > 0 s, got {t}"
                    )
                moduli.append(e)
                times.append(t)
        prony = PronySeries.from_values(self.equilibrium_modulus, moduli, times, file=where, field="prony")
        for name in (
            "reference_temperature",
            "glass_transition_temperature",
            "temperature_min",
            "temperature_max",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise DefinitionError(where, name, f"absolute temperature must be > 0 K, got {v}")
        if self.shift_law == 0:
            if not (self.wlf_c1 > 0 and self.wlf_c2 > 0):
                raise DefinitionError(
                    where, "wlf_c1", f"WLF constants must be > 0, got C1={self.wlf_c1}, C2={self.wlf_c2}"
                )
            shift = WLFShift(self.wlf_c1, self.wlf_c2, self.reference_temperature)
        elif self.shift_law == 1:
            if not self.activation_energy > 0:
                raise DefinitionError(
                    where, "activation_energy", f"must be > 0 J/mol, got {self.activation_energy}"
                )
            shift = ArrheniusShift(self.activation_energy, self.reference_temperature)
        else:
            raise DefinitionError(
                where, "shift_law", f"expected 0 (WLF) or 1 (Arrhenius), got {self.shift_law}"
            )
        if not self.temperature_min < self.temperature_max:
            raise DefinitionError(where, "temperature_min", "temperature_min must be below temperature_max")
        material = Material(
            name=self.instance_name,
            prony=prony,
            shift=shift,
            glass_transition_temperature=self.glass_transition_temperature,
            use_kinetic_factor=bool(self.kinetic_factor),
            temperature_range=(self.temperature_min, self.temperature_max),
        )
        geometry = RingGeometry.from_values(
            self.outer_diameter, self.inner_diameter, self.height, file=where, field="ring"
        )
        return ViscoelasticSupport(material, geometry)

    # -- FMI ----------------------------------------------------------------------------------------------
    def exit_initialization_mode(self):
        self._element = None
        self._element = self._with_fmu_log(
            lambda: ViscoelasticElement(self.support(), temperature=self.temperature)
        )
        self._element.relax(self._displacement())
        self._last = (self._displacement(), self._velocity())  # input values the state is integrated to

    def _with_fmu_log(self, action):
        """Run ``action`` turning master-curve range warnings into FMU log messages."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MasterCurveRangeWarning)
            result = action()
        for w in caught:
            self.log(str(w.message), Fmi2Status.warning)
        return result

    def _displacement(self) -> np.ndarray:
        return np.array([self.x, self.y, self.tilt_x, self.tilt_y], dtype=float)

    def _velocity(self) -> np.ndarray:
        return np.array([self.vx, self.vy, self.tilt_rate_x, self.tilt_rate_y], dtype=float)

    def forces(self) -> np.ndarray:
        """Outputs ``(Fx, Fy, Mx, My)`` [N, N, N m, N m] from the current displacement inputs and the
        internal states, shape (4,)."""
        if self._element is None:
            return np.zeros(4)
        u = self._displacement()
        if self._cache is None or not np.array_equal(self._cache[0], u):
            self._cache = (u, self._element.forces(u))
        return self._cache[1]

    def _output(self, k: int) -> float:
        return float(self.forces()[k])

    def do_step(self, current_time, step_size):
        """Integrate ``[t, t + h]`` exactly for the cubic Hermite input from the values of the previous step
        to the inputs present now, which are taken as the values at ``t + h`` (see the module docstring)."""
        u, v = self._displacement(), self._velocity()
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v)) and math.isfinite(self.temperature)):
            self.log(
                f"non-finite input at t={current_time}: displacement {u}, velocity {v}, "
                f"temperature {self.temperature}",
                Fmi2Status.error,
            )
            return False
        el = self._element
        if self.temperature != el.temperature:
            self._with_fmu_log(lambda: el.set_temperature(self.temperature))
        el.advance(*self._last, u, v, float(step_size))
        self._last = (u, v)
        self._cache = None
        return True
