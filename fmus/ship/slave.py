"""FMI 2.0 co-simulation adapter of :mod:`fmus.ship`: a VLCC in a sea state, base motion at a mount point.

Parameters (fixed): ``sea_state`` ("regular" | "irregular"), ``wave_amplitude`` [m] and ``wave_frequency``
[rad/s] (regular), ``hs`` [m], ``tp`` [s], ``gamma`` [1], ``seed``, ``n_components`` (irregular, JONSWAP),
``heading`` [rad] (direction the waves travel to; pi = head seas), ``roll_damping_ratio`` [1],
``mount_point.x/y/z`` [m] (ship frame: x forward, y port, z up from midship on the waterline); ``max_angle``
[rad] the declared small-angle validity (a step whose roll, pitch or yaw exceeds it is discarded with a logged
error naming the angle).

Outputs (no inputs): ``surge, sway, heave`` [m], ``roll, pitch, yaw`` [rad] at the centre of gravity, with
``_v`` (velocity) and ``_a`` (acceleration) suffixes; ``mount.ax/ay/az`` [m/s2] kinematic linear
acceleration, ``mount.wx/wy/wz`` [rad/s] angular velocity, ``mount.alphax/y/z`` [rad/s2] angular
acceleration, ``mount.dx/dy/dz`` [m] displacement of the mount point (small-angle kinematics, no gravity:
see :mod:`fmus.ship.kinematics`), ``mount.gx/gy/gz`` [m/s2] gravity in ship axes (first order in roll and
pitch); ``wave.elevation`` [m] at midship.

The hydrodynamic database travels as a resource file (``RESOURCE_FILES``) and is read from
``self.resources``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from fmus.errors import DefinitionError
from fmus.fmi_variables import DeclaredVariables
from fmus.ship.hull import DOF_NAMES
from fmus.ship.hydrodb import load_hydrodb
from fmus.ship.kinematics import gravity_in_ship_axes, mount_point_motion
from fmus.ship.seakeeping import Seakeeping, SeakeepingOptions, SeakeepingStepper
from fmus.ship.waves import JonswapSea, RegularWave

_HYDRODB = Path(__file__).resolve().parents[2] / "examples" / "ship_rotor" / "hydro" / "vlcc_hydrodb.nc"
RESOURCE_FILES = [_HYDRODB]

_REALS = {  # name: (start, unit, description)
    "wave_amplitude": (1.0, "m", "regular wave amplitude"),
    "wave_frequency": (0.5, "rad/s", "regular wave frequency (within the database range 0.1-1.1 rad/s)"),
    "hs": (4.0, "m", "significant wave height of the JONSWAP sea"),
    "tp": (10.0, "s", "peak period of the JONSWAP sea"),
    "gamma": (3.3, "1", "JONSWAP peak enhancement factor"),
    "heading": (math.pi, "rad", "direction the waves travel to: 0 following, pi/2 beam from starboard, "
                                "pi head seas"),
    "roll_damping_ratio": (0.05, "1", "linear viscous roll damping, fraction of critical"),
    "mount_point.x": (-150.0, "m", "mount point, forward of midship (default: engine room aft)"),
    "mount_point.y": (0.0, "m", "mount point, to port of the centreline"),
    "mount_point.z": (-5.0, "m", "mount point, above the calm waterline"),
    "max_angle": (0.35, "rad", "declared validity of the linear (small-angle) seakeeping: largest |roll|, |pitch|, "
                               "|yaw|; beyond it the step is refused"),
}
_OUT_UNITS = {"surge": "m", "sway": "m", "heave": "m", "roll": "rad", "pitch": "rad", "yaw": "rad"}


class ShipFmu(DeclaredVariables, Fmi2Slave):
    """6-DOF seakeeping of a VLCC (Cummins' equation) driven by a regular or JONSWAP sea."""

    author = "rotorcosim"
    description = ("VLCC seakeeping (Capytaine BEM database, Cummins equation with fitted radiation "
                   "memory), base motion at a mount point")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_declarations()
        self._p = {k: v[0] for k, v in _REALS.items()}
        self._p.update(sea_state="regular", seed=0, n_components=200)
        self._out = np.zeros(6 * 3 + 15 + 1)
        self._names: list[str] = []
        self._stepper: SeakeepingStepper | None = None
        self._start_time = 0.0

        self.register_variable(String(
            "sea_state", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description="'regular' (wave_amplitude, wave_frequency) or 'irregular' (JONSWAP hs, tp, gamma, "
                        "seed)",
            getter=lambda: self._p["sea_state"], setter=lambda v: self._set("sea_state", v)))
        for name in ("seed", "n_components"):
            text = ("seed of the random wave phases" if name == "seed" else "number of JONSWAP components")
            self.register_variable(Integer(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed, description=text,
                getter=lambda n=name: int(self._p[n]), setter=lambda v, n=name: self._set(n, int(v))),
                nested=False)
        for name, (_, unit, text) in _REALS.items():
            self.register_variable(Real(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed, description=text,
                getter=lambda n=name: float(self._p[n]), setter=lambda v, n=name: self._set(n, float(v))),
                nested=False)
            self.fmi_units[name] = unit

        outputs = []
        for dof in DOF_NAMES:
            u = _OUT_UNITS[dof]
            outputs += [(dof, u, f"{dof} at the centre of gravity"),
                        (f"{dof}_v", f"{u}/s", f"{dof} velocity"),
                        (f"{dof}_a", f"{u}/s2", f"{dof} acceleration")]
        for ax in "xyz":
            outputs.append((f"mount.a{ax}", "m/s2", f"mount point linear acceleration along {ax} "
                            "(kinematic, no gravity)"))
        for ax in "xyz":
            outputs.append((f"mount.w{ax}", "rad/s", f"angular velocity about {ax}"))
        for ax in "xyz":
            outputs.append((f"mount.alpha{ax}", "rad/s2", f"angular acceleration about {ax}"))
        for ax in "xyz":
            outputs.append((f"mount.d{ax}", "m", f"mount point displacement along {ax}"))
        for ax in "xyz":
            outputs.append((f"mount.g{ax}", "m/s2", f"gravity along ship axis {ax} (small angles)"))
        outputs.append(("wave.elevation", "m", "incident wave elevation at midship"))
        for idx, (name, unit, text) in enumerate(outputs):
            self.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                        description=text, getter=lambda i=idx: float(self._out[i])),
                                   nested=False)
            self.fmi_units[name] = unit
            self.fmi_dependencies[name] = []
            self._names.append(name)
        self._check_interface()

    def _set(self, name, value):
        self._p[name] = value
        self._stepper = None  # fixed parameters: rebuilt when initialization ends

    # ------------------------------------------------------------------ model construction
    def _database_path(self) -> Path:
        if self.resources:
            candidate = Path(self.resources) / _HYDRODB.name
            if candidate.is_file():
                return candidate
        return _HYDRODB

    def _sea(self, db):
        mode = str(self._p["sea_state"]).strip().lower()
        if mode == "regular":
            return RegularWave(self._p["wave_amplitude"], self._p["wave_frequency"],
                               self._p["heading"]).components(omega_range=db.omega_range)
        if mode == "irregular":
            return JonswapSea(self._p["hs"], self._p["tp"], self._p["heading"], gamma=self._p["gamma"],
                              seed=int(self._p["seed"]), n_components=int(self._p["n_components"])
                              ).components(omega_range=db.omega_range)
        raise DefinitionError(None, "sea_state", f"must be 'regular' or 'irregular', got {mode!r}")

    def _build(self):
        db = load_hydrodb(self._database_path())
        options = SeakeepingOptions(roll_damping_ratio=float(self._p["roll_damping_ratio"]))
        model = Seakeeping(db, options=options)
        self._mount = np.array([self._p["mount_point.x"], self._p["mount_point.y"], self._p["mount_point.z"]])
        self._stepper = SeakeepingStepper(model, self._sea(db), start_time=self._start_time)
        self._update_outputs(self._stepper.motion())

    def _update_outputs(self, motion):
        o = self._out
        o[0:18:3], o[1:18:3], o[2:18:3] = motion.position, motion.velocity, motion.acceleration
        m = mount_point_motion(motion, self._mount, self._stepper.model.db.centre_of_gravity)
        o[18:21], o[21:24], o[24:27], o[27:30] = (m.acceleration, m.angular_velocity, m.angular_acceleration,
                                                  m.displacement)
        o[30:33] = gravity_in_ship_axes(motion.position[3], motion.position[4], g=self._stepper.model.db.g)
        o[33] = self._stepper.waves.elevation(self._stepper.time)

    # ------------------------------------------------------------------ FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        self._build()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._stepper is None:
            self._build()
        motion = self._stepper.step(current_time + step_size)
        angles = np.abs(motion.position[3:])
        if angles.max() > self._p["max_angle"]:
            k = int(np.argmax(angles))
            # pythonfmu drops an exception's text: log it and discard the step (the master quotes the log)
            self.log(f"ship FMU: {DOF_NAMES[3 + k]} = {motion.position[3 + k]:.3g} rad at t = "
                     f"{current_time + step_size:g} s is beyond the declared validity max_angle = "
                     f"{self._p['max_angle']:g} rad of the linear seakeeping model", Fmi2Status.error)
            return False
        self._update_outputs(motion)
        return True
