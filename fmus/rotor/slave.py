"""FMI 2.0 co-simulation adapter of a :class:`fmus.rotor.linear.LinearRotorModel`.

The rotor definition is baked into the FMU at build time as ``resources/rotor_model.npz`` (written by
:func:`save_model_npz`), so the FMU stands alone. Variables follow the model's names:

- inputs: every model input ``"<station>.Fx"`` / ``"<station>.Fy"`` [N] (plus ``"<station>.Fx_ext"`` external
  forces added to them); ``speed`` [rad/s]; the base (frame) motion ``base.ax|ay|az`` [m/s2] (acceleration of
  the frame origin, the rotor axis at z = 0), ``base.wx|wy|wz`` [rad/s], ``base.alphax|alphay|alphaz``
  [rad/s2] and gravity in the frame ``base.gx|gy|gz`` [m/s2], all in rotor axes (z the spin axis), and
  reserved support reactions ``support_1.Fx`` ... ``support_2.Fy`` [N];
- outputs: every model output (``"<station>.x"`` [m], ``"<station>.vx"`` [m/s], ...), relative to the frame;
  direct feedthrough only where ``D`` has a non-zero entry;
- parameters: ``initial.<station>.x`` [m] initial displacement of every displacement output (the state
  starts as the minimum-norm state with those displacements and zero velocity outputs); ``base.g0x|g0y|g0z``
  [m/s2] the static gravity in the frame, whose sag is the equilibrium the outputs are measured from (so the
  rotor responds to ``g - g0``); the declared validity of the base motion ``base.max_acceleration`` [m/s2],
  ``base.max_angular_velocity`` [rad/s], ``base.max_angular_acceleration`` [rad/s2] (an input beyond it is an
  error naming the input); dormant modifications (pedestals, added masses, modal damping).

Integration: the model without frame rotation steps by the exact zero-order hold over the communication
step (``zoh_discretize``), cached per ``(speed, step size)``; doStep is one in-place mat-vec pair. The
frame-translation, angular-acceleration and gravity loads are model inputs and stay exact. When the frame
rotates (``w`` or ``alphaz`` non-zero) the state matrix gains the time-varying terms ``dA`` of
:mod:`fmus.rotor.moving_base` (Coriolis, parametric stiffness) and the forcing their products with the
spin; the step integrates ``x' = A x + [dA x + b]`` with the second-order exponential Runge-Kutta scheme
ETDRK2 (Cox and Matthews 2002): exact for the constant part ``A``, second order in ``dA``, with
``phi_1, phi_2`` of ``A h`` from one cached block exponential. A step with ``h ||dA|| > 0.1`` is refused
(integrator accuracy; reduce the step).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status

from fmus.fmi_variables import DeclaredVariables
from fmus.rotor import moving_base
from fmus.rotor.linear import LinearRotorModel, etdrk2_correction, phi_matrices, zoh_discretize
from fmus.rotor.modifications import apply_modifications, modification_parameters
from fmus.rotor.moving_base import MovingBaseTerms

MODEL_FILE = "rotor_model.npz"
_ETD_LIMIT = 0.1  # largest h ||dA||_inf accepted by the ETDRK2 step
BASE_INPUTS = [
    ("base.ax", "m/s2", "base linear acceleration along x"),
    ("base.ay", "m/s2", "base linear acceleration along y"),
    ("base.az", "m/s2", "base linear acceleration along z (spin axis)"),
    ("base.wx", "rad/s", "base angular velocity about x"),
    ("base.wy", "rad/s", "base angular velocity about y"),
    ("base.wz", "rad/s", "base angular velocity about z"),
    ("base.alphax", "rad/s2", "base angular acceleration about x"),
    ("base.alphay", "rad/s2", "base angular acceleration about y"),
    ("base.alphaz", "rad/s2", "base angular acceleration about z"),
    ("base.gx", "m/s2", "gravity along x in the base frame"),
    ("base.gy", "m/s2", "gravity along y in the base frame"),
    ("base.gz", "m/s2", "gravity along z in the base frame"),
] + [
    (f"support_{k}.F{d}", "N", f"support reaction force {k} along {d} (reserved)")
    for k in (1, 2)
    for d in "xy"
]
_BASE_INDEX = {name: k for k, (name, _, _) in enumerate(BASE_INPUTS)}
BASE_PARAMETERS = [
    ("base.g0x", 0.0, "m/s2", "static gravity along x in the base frame (its sag is the equilibrium)"),
    ("base.g0y", 0.0, "m/s2", "static gravity along y in the base frame (its sag is the equilibrium)"),
    ("base.g0z", 0.0, "m/s2", "static gravity along z in the base frame (its sag is the equilibrium)"),
    ("base.max_acceleration", 200.0, "m/s2", "declared validity: largest |base.a*| and |base.g* - base.g0*|"),
    ("base.max_angular_velocity", 10.0, "rad/s", "declared validity: largest |base.w*|"),
    ("base.max_angular_acceleration", 1000.0, "rad/s2", "declared validity: largest |base.alpha*|"),
]
_LIMIT_OF = {"a": "base.max_acceleration", "g": "base.max_acceleration", "w": "base.max_angular_velocity",
             "alpha": "base.max_angular_acceleration"}
_CACHE_SIZE = 32


def save_model_npz(model: LinearRotorModel, path) -> Path:
    """Write ``model`` to ``path`` (.npz) for baking into an FMU's resources."""
    path = Path(path)
    np.savez(
        path,
        A0=model.A0,
        A1=model.A1,
        B=model.B,
        C=model.C,
        D=model.D,
        inputs=np.array(model.inputs, dtype=str),
        outputs=np.array(model.outputs, dtype=str),
        description=np.array(model.description),
        # Station positions etc. travel with the model (pedestal grouping uses them).
        metadata=np.array(json.dumps(model.metadata, default=str)),
        **_base_arrays(model.base),
    )
    return path


def _base_arrays(base: MovingBaseTerms | None) -> dict:
    if base is None:
        return {}
    return {"base_state_names": np.array(list(base.state), dtype=str),
            "base_state": np.stack(list(base.state.values())),
            "base_forcing_names": np.array(list(base.forcing), dtype=str),
            "base_forcing": np.stack(list(base.forcing.values()))}


def _base_from_npz(z) -> MovingBaseTerms | None:
    if "base_state" not in z.files:
        return None
    return MovingBaseTerms(dict(zip((str(s) for s in z["base_state_names"]), z["base_state"], strict=True)),
                           dict(zip((str(s) for s in z["base_forcing_names"]), z["base_forcing"], strict=True)))


def load_model_npz(path) -> LinearRotorModel:
    """Read a model written by :func:`save_model_npz`."""
    with np.load(path, allow_pickle=False) as z:
        return LinearRotorModel(
            A0=z["A0"],
            A1=z["A1"],
            B=z["B"],
            C=z["C"],
            D=z["D"],
            inputs=tuple(str(s) for s in z["inputs"]),
            outputs=tuple(str(s) for s in z["outputs"]),
            description=str(z["description"]),
            metadata=json.loads(str(z["metadata"])) if "metadata" in z.files else {},
            base=_base_from_npz(z),
        )


def _unit(name: str) -> str:
    leaf = name.rsplit(".", 1)[-1]
    if leaf.startswith("F"):
        return "N"
    if leaf.startswith("M"):  # moment input, e.g. "<station>.Mx"
        return "N.m"
    if leaf.startswith("tilt_rate"):  # "<station>.tilt_rate_x"
        return "rad/s"
    if leaf.startswith("tilt"):  # "<station>.tilt_x"
        return "rad"
    if leaf.startswith("vtheta"):  # torsion rate of a 6-DOF model, "<station>.vtheta_z"
        return "rad/s"
    if leaf.startswith("theta"):  # torsion angle, "<station>.theta_z"
        return "rad"
    if leaf.startswith("v"):
        return "m/s"
    return "m"


class RotorFmu(DeclaredVariables, Fmi2Slave):
    """Linear rotor (state space, speed-dependent gyroscopics) with force inputs at stations, on a moving base."""

    author = "rotorcosim"
    description = ("Linear rotor model x' = (A0 + speed A1 + dA(base rotation)) x + B u, y = C x + D u; exact ZOH "
                   "per step, ETDRK2 when the base rotates")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_declarations()
        self.nominal_model = load_model_npz(Path(self.resources) / MODEL_FILE)
        self.model = self.nominal_model
        m = self.model
        # Dormant modifications (pedestals, added masses, modal damping): neutral until an .ssv sets them.
        self._mods = modification_parameters(m)
        self._mods_dirty = False
        # The build copies this into modelDescription.xml (pythonfmu only takes the class attribute).
        self.fmu_description = f"{self.description}. Model: {m.description}" if m.description else None
        n, n_in, n_out = m.n_states, len(m.inputs), len(m.outputs)
        self._u = np.zeros(n_in)
        self._x = np.zeros(n)
        self._tmp = np.zeros(n)
        self._tmp_u = np.zeros(n)
        self._y = np.zeros(n_out)
        self._base = np.zeros(len(BASE_INPUTS))
        self._base_par = {name: default for name, default, _, _ in BASE_PARAMETERS}
        self._speed = 0.0
        self._dirty = True
        self._rotation_dirty = False
        self._rotation = (None, None)
        self._dA_norm = 0.0
        self._base_dirty = False  # a frame-motion input or validity parameter changed: check it before the step
        self._cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._phi_cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._Ad = self._Bd = None
        self._key = None
        self._disp = [k for k, name in enumerate(m.outputs) if _unit(name) == "m"]
        self._x0_disp = np.zeros(len(self._disp))

        # Two inputs per force: the bearing's (wired to the actuator) and an external one (disturbance,
        # impact hammer, unbalance) at the same station; the model sees their sum, self._u.
        self._u_main = np.zeros(n_in)
        self._u_ext = np.zeros(n_in)
        for k, name in enumerate(m.inputs):
            if name in _BASE_INDEX:
                continue  # frame-motion channels: registered with the base inputs below
            kind = "moment" if _unit(name) == "N.m" else "force"
            self._real(name, _unit(name), f"{kind} on the rotor at {name.rsplit('.', 1)[0]}", Fmi2Causality.input,
                       getter=lambda k=k: float(self._u_main[k]), setter=lambda v, k=k: self._set_u(k, v))
            if name.rsplit(".", 1)[-1] in ("Fx", "Fy"):
                self._real(
                    f"{name}_ext",
                    "N",
                    f"external force at {name.rsplit('.', 1)[0]} (disturbance, impact, unbalance), added to {name}",
                    Fmi2Causality.input,
                    getter=lambda k=k: float(self._u_ext[k]),
                    setter=lambda v, k=k: self._set_u_ext(k, v),
                )
        self._real("speed", "rad/s", "spin speed", Fmi2Causality.input, getter=lambda: self._speed,
                   setter=self._set_speed)
        # Model input index fed by each frame-motion channel: a - (g - g0) for translations, alpha for rotations.
        self._linear_base = {name: m.inputs.index(name) for name in m.inputs if name in _BASE_INDEX}
        for k, (name, unit, text) in enumerate(BASE_INPUTS):
            self._real(name, unit, text + self._base_usage(name), Fmi2Causality.input,
                       getter=lambda k=k: float(self._base[k]), setter=lambda v, k=k: self._set_base(k, v))
        D = np.asarray(m.D)
        for k, name in enumerate(m.outputs):
            deps = [m.inputs[j] for j in range(n_in) if D[k, j] != 0.0]
            self._real(name, _unit(name), f"rotor output {name}", Fmi2Causality.output,
                       getter=lambda k=k: float(self._outputs()[k]), depends=deps)
        for j, k in enumerate(self._disp):
            name = m.outputs[k]
            self._real(f"initial.{name}", "m", f"initial value of {name}", Fmi2Causality.parameter,
                       variability=Fmi2Variability.fixed, getter=lambda j=j: float(self._x0_disp[j]),
                       setter=lambda v, j=j: self._set_x0(j, v))
        for name, _, unit, text in BASE_PARAMETERS:
            self._real(name, unit, text, Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                       getter=lambda n=name: self._base_par[n], setter=lambda v, n=name: self._set_base_par(n, v))
        self._register_modifications()
        self._check_interface()

    def _base_usage(self, name: str) -> str:
        """What the model does with frame-motion input ``name`` (for its description)."""
        m = self.model
        leaf = name.split(".", 1)[1]
        if name.startswith("support_"):
            return " (reserved)"
        if name in self._linear_base:
            return ""
        if leaf.startswith("g") and f"base.a{leaf[1:]}" in self._linear_base:
            return " (enters as -(g - g0) on the frame acceleration)"
        if m.base is not None and (leaf.startswith("w") or leaf == "alphaz"):
            return " (Coriolis, parametric stiffness, gyroscopic moment)"
        return " (declared, not used by this model)"

    def _register_modifications(self):
        texts = {"mass": ("kg", "modal mass of the pedestal (housing) under this bearing; 0 = rigid"),
                 "frequency_hz": ("Hz", "natural frequency of the pedestal on its own"),
                 "damping_ratio": ("1", "damping ratio of the pedestal")}
        for name in self._mods:
            if name.startswith("pedestal."):
                unit, text = texts[name.rsplit(".", 1)[1]]
            elif name.startswith("added_mass."):
                unit, text = "kg", "point mass added at this station (e.g. an accelerometer); 0 = none"
            else:
                unit, text = "1", "factor on the modal damping of every mode"
            self._real(name, unit, text, Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                       getter=lambda n=name: float(self._mods[n]),
                       setter=lambda v, n=name: self._set_mod(n, v))

    def _set_mod(self, name, value):
        self._mods[name] = float(value)
        self._mods_dirty = True

    def exit_initialization_mode(self):
        if self._mods_dirty:
            self._rebuild()
        return True

    def _rebuild(self):
        """Re-derive the model from the nominal one and the modification parameters; reset the state."""
        self.model = apply_modifications(self.nominal_model, self._mods)
        n = self.model.n_states
        self._x, self._tmp, self._tmp_u = np.zeros(n), np.zeros(n), np.zeros(n)
        self._cache.clear()
        self._phi_cache.clear()
        self._key = None
        self._mods_dirty = False
        self._rotation_dirty = True
        self._apply_initial_state()

    def _set_u(self, k, v):
        self._u_main[k] = v
        self._u[k] = v + self._u_ext[k]
        self._dirty = True

    def _set_u_ext(self, k, v):
        self._u_ext[k] = v
        self._u[k] = self._u_main[k] + v
        self._dirty = True

    def _set_speed(self, v):
        self._speed = float(v)
        self._rotation_dirty = True

    def _set_base(self, k, v):
        self._base[k] = v
        self._base_dirty = True
        name = BASE_INPUTS[k][0]
        leaf = name.split(".", 1)[1]
        if leaf[0] in "ag" and leaf[1:] in ("x", "y", "z"):
            self._update_translation(leaf[1:])
        elif name in self._linear_base:
            self._set_u(self._linear_base[name], v)
        if leaf[0] == "w" or leaf == "alphaz":
            self._rotation_dirty = True

    def _set_base_par(self, name, v):
        self._base_par[name] = float(v)
        self._base_dirty = True
        if name.startswith("base.g0"):
            self._update_translation(name[-1])

    def _update_translation(self, axis):
        """The model's frame-acceleration channel: the acceleration minus the gravity change, ``a - (g - g0)``."""
        j = self._linear_base.get(f"base.a{axis}")
        if j is not None:
            a, g = self._base[_BASE_INDEX[f"base.a{axis}"]], self._base[_BASE_INDEX[f"base.g{axis}"]]
            self._set_u(j, a - (g - self._base_par[f"base.g0{axis}"]))

    def _set_x0(self, j, v):
        self._x0_disp[j] = v
        self._apply_initial_state()

    def _apply_initial_state(self):
        """Minimum-norm state giving the requested displacements and zero velocity outputs."""
        C = np.asarray(self.model.C)
        target = np.zeros(C.shape[0])
        target[self._disp] = self._x0_disp
        self._x[:] = np.linalg.lstsq(C, target, rcond=None)[0]
        self._dirty = True

    def _outputs(self) -> np.ndarray:
        if self._dirty:
            np.matmul(self.model.C, self._x, out=self._y)
            self._y += self.model.D @ self._u
            self._dirty = False
        return self._y

    def _matrices(self, h: float):
        key = (self._speed, h)
        if key != self._key:
            hit = self._cache.get(key)
            if hit is None:
                if len(self._cache) >= _CACHE_SIZE:
                    self._cache.pop(next(iter(self._cache)))
                hit = zoh_discretize(self.model.A(self._speed), self.model.B, h)
                self._cache[key] = hit
            self._Ad, self._Bd = hit
            self._key = key
        return self._Ad, self._Bd

    def _phi(self, h: float):
        """``(h phi_1(A h), h phi_2(A h))`` (n, n) each, for the ETDRK2 step; cached like the ZOH matrices."""
        key = (self._speed, h)
        hit = self._phi_cache.get(key)
        if hit is None:
            if len(self._phi_cache) >= _CACHE_SIZE:
                self._phi_cache.pop(next(iter(self._phi_cache)))
            hit = phi_matrices(self.model.A(self._speed), h)
            self._phi_cache[key] = hit
        return hit

    def _rotation_terms(self):
        """``(dA, b)`` of the frame's rotation at the present inputs and speed (None where zero)."""
        if self._rotation_dirty:
            base = self.model.base
            if base is None:
                self._rotation = (None, None)
            else:
                w = self._base[[_BASE_INDEX[f"base.w{a}"] for a in "xyz"]]
                alpha = self._base[[_BASE_INDEX[f"base.alpha{a}"] for a in "xyz"]]
                c, d = moving_base.coefficients(w, alpha, self._speed)
                self._rotation = (base.state_matrix(c), base.forcing_vector(d))
            dA = self._rotation[0]
            self._dA_norm = float(np.abs(dA).sum(axis=1).max()) if dA is not None else 0.0
            self._rotation_dirty = False
        return self._rotation

    def _check_base(self, t: float, h: float) -> None:
        """Refuse frame motion beyond the declared validity or too fast for the step (one-line errors)."""
        if self._base_dirty:
            for k, (name, unit, _) in enumerate(BASE_INPUTS):
                v = self._base[k]
                if not v or name.startswith("support_"):
                    continue
                leaf = name.split(".", 1)[1]
                kind = "alpha" if leaf.startswith("alpha") else leaf[0]
                if kind == "g":
                    v = v - self._base_par[f"base.g0{leaf[1:]}"]
                limit = self._base_par[_LIMIT_OF[kind]]
                if not abs(v) <= limit:
                    raise ValueError(f"rotor FMU: input {name} = {v:g} {unit} at t = {t:g} s is beyond the declared "
                                     f"validity {_LIMIT_OF[kind]} = {limit:g} {unit}")
            self._base_dirty = False
        if h * self._dA_norm > _ETD_LIMIT:
            raise ValueError(f"rotor FMU: base rotation too fast for the step at t = {t:g} s: "
                             f"h ||dA|| = {h * self._dA_norm:.3g} > {_ETD_LIMIT} (reduce the communication step)")

    def do_step(self, current_time: float, step_size: float) -> bool:
        Ad, Bd = self._matrices(step_size)
        dA, b = self._rotation_terms()
        if self._base_dirty or dA is not None:
            try:
                self._check_base(current_time, step_size)
            except ValueError as exc:  # pythonfmu drops an exception's text: log it and discard the step
                self.log(str(exc), Fmi2Status.error)
                return False
        np.matmul(Ad, self._x, out=self._tmp)
        np.matmul(Bd, self._u, out=self._tmp_u)
        self._tmp += self._tmp_u
        if dA is not None or b is not None:
            etdrk2_correction(self._tmp, self._x, *self._phi(step_size), dA, b)
        self._x, self._tmp = self._tmp, self._x
        self._dirty = True
        return True

