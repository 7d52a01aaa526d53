"""FMI 2.0 co-simulation adapter of a :class:`fmus.rotor.linear.LinearRotorModel`.

The rotor definition is baked into the FMU at build time as ``resources/rotor_model.npz`` (written by
:func:`save_model_npz`), so the FMU stands alone. Variables follow the model's names:

- inputs: every model input ``"<station>.Fx"`` / ``"<station>.Fy"`` [N]; ``speed`` [rad/s]; base motion
  ``base.ax|ay|az`` [m/s2], ``base.wx|wy|wz`` [rad/s], ``base.alphax|alphay|alphaz`` [rad/s2] and support
  reactions ``support_1.Fx`` ... ``support_2.Fy`` [N] (declared for the moving-base and support work;
  not yet used by the linear model: the contract has no base-motion input matrix);
- outputs: every model output (``"<station>.x"`` [m], ``"<station>.vx"`` [m/s], ...); direct feedthrough
  only where ``D`` has a non-zero entry;
- parameters: ``initial.<station>.x`` [m] initial displacement of every displacement output (the state
  starts as the minimum-norm state with those displacements and zero velocity outputs).

Integration: exact zero-order hold over the communication step (``zoh_discretize``), cached per
``(speed, step size)``; doStep is one in-place mat-vec pair.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability

from fmus.fmi_variables import DeclaredVariables
from fmus.rotor.linear import LinearRotorModel, zoh_discretize
from fmus.rotor.modifications import apply_modifications, modification_parameters

MODEL_FILE = "rotor_model.npz"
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
] + [
    (f"support_{k}.F{d}", "N", f"support reaction force {k} along {d} (reserved)")
    for k in (1, 2)
    for d in "xy"
]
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
    )
    return path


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
        )


def _unit(name: str) -> str:
    leaf = name.rsplit(".", 1)[-1]
    if leaf.startswith("F"):
        return "N"
    if leaf.startswith("v"):
        return "m/s"
    return "m"


class RotorFmu(DeclaredVariables, Fmi2Slave):
    """Linear rotor (state space, speed-dependent gyroscopics) with force inputs at stations."""

    author = "rotorcosim"
    description = "Linear rotor model x' = (A0 + speed A1) x + B u, y = C x + D u; exact ZOH per step"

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
        self._speed = 0.0
        self._dirty = True
        self._cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._Ad = self._Bd = None
        self._key = None
        self._disp = [k for k, name in enumerate(m.outputs) if _unit(name) == "m"]
        self._x0_disp = np.zeros(len(self._disp))

        base_meta = {name: (unit, text) for name, unit, text in BASE_INPUTS}
        # Two inputs per force: the bearing's (wired to the actuator) and an external one (disturbance,
        # impact hammer, unbalance) at the same station; the model sees their sum, self._u.
        self._u_main = np.zeros(n_in)
        self._u_ext = np.zeros(n_in)
        for k, name in enumerate(m.inputs):
            unit, text = base_meta.get(name, (_unit(name), f"force on the rotor at {name.rsplit('.', 1)[0]}"))
            self._real(
                name,
                unit,
                text,
                Fmi2Causality.input,
                getter=lambda k=k: float(self._u_main[k]),
                setter=lambda v, k=k: self._set_u(k, v),
            )
            if name.rsplit(".", 1)[-1] in ("Fx", "Fy"):
                self._real(
                    f"{name}_ext",
                    "N",
                    f"external force at {name.rsplit('.', 1)[0]} (disturbance, impact, unbalance), added to {name}",
                    Fmi2Causality.input,
                    getter=lambda k=k: float(self._u_ext[k]),
                    setter=lambda v, k=k: self._set_u_ext(k, v),
                )
        self._real(
            "speed",
            "rad/s",
            "spin speed",
            Fmi2Causality.input,
            getter=lambda: self._speed,
            setter=self._set_speed,
        )
        for k, (name, unit, text) in enumerate(BASE_INPUTS):
            if name in m.inputs:  # the model uses it (frame translation of an FE rotor): registered above
                continue
            self._real(
                name,
                unit,
                text + " (declared, not yet used by the linear model)",
                Fmi2Causality.input,
                getter=lambda k=k: float(self._base[k]),
                setter=lambda v, k=k: self._base.__setitem__(k, v),
            )
        D = np.asarray(m.D)
        for k, name in enumerate(m.outputs):
            deps = [m.inputs[j] for j in range(n_in) if D[k, j] != 0.0]
            self._real(
                name,
                _unit(name),
                f"rotor output {name}",
                Fmi2Causality.output,
                getter=lambda k=k: float(self._outputs()[k]),
                depends=deps,
            )
        for j, k in enumerate(self._disp):
            name = m.outputs[k]
            self._real(
                f"initial.{name}",
                "m",
                f"initial value of {name}",
                Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                getter=lambda j=j: float(self._x0_disp[j]),
                setter=lambda v, j=j: self._set_x0(j, v),
            )
        self._register_modifications()
        self._check_interface()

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
        self._key = None
        self._mods_dirty = False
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

    def do_step(self, current_time: float, step_size: float) -> bool:
        Ad, Bd = self._matrices(step_size)
        np.matmul(Ad, self._x, out=self._tmp)
        np.matmul(Bd, self._u, out=self._tmp_u)
        self._tmp += self._tmp_u
        self._x, self._tmp = self._tmp, self._x
        self._dirty = True
        return True
