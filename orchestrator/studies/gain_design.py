"""Control-gain design of the ship-mounted rotor (seed 001, Soni et al. eqs. 26-27): a Pareto search through Dask.

Objectives, both minimized: ``J1 = (max + RMS of the disk's radial response)/air gap`` and
``J2 = (max + RMS of the control current magnitude)/bias``; the chosen point minimizes ``J1 J2`` on the front.

Evaluator (fast, so thousands of gain sets are affordable; the co-simulation is the check of it). The loop is
the example's: the rotor FMU's linear model at the spin speed, the actuator's linear law ``F = k_i i - k_x x``,
an ideal current source and the law's continuous transfer function (``i = -K(s) x`` at the actuator station,
both axes; the derivative roll-off of a law with an ideal derivative at ``ROLL_OFF_S``). The base motion is
the example's ship in its sea state (``fmus.ship`` physics at ``dt``) mapped to rotor axes as in
examples/ship_rotor/SystemStructure.ssd; it enters through the model's linear base inputs (frame acceleration
minus the gravity change, angular acceleration) and the gyroscopic moment of the pitch and yaw rates at the
given spin. The frame-rate terms that multiply the state (Coriolis, parametric stiffness, relative size
``w/omega_n`` ~ 1e-4 here) are left out: the evaluator is the linear time-invariant part of the co-simulated
model. The closed loop (rotor states, the law's states for both axes) is stepped exactly (zero-order hold at the
record's step ``dt``) from rest, as the co-simulation starts; the co-simulation holds the ship outputs over the
ship's own step, which is the same kind of hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from orchestrator.studies.pareto import pareto_mask
from orchestrator.sweep import map_points

ROLL_OFF_S = 1e-5  # derivative roll-off of the continuous evaluator (the seed's PD/PID derivatives are ideal)

#: Block type and gain names of each law, and the Table VII gains (A/m, A s/m; the reading in docs/fmus.md).
LAWS = {
    "pd": ("pid", {"kp": 2891.0, "kd": 2659.0}, {"ki": 0.0}),
    "pid": ("pid", {"kp": 2005.7, "ki": 1.3, "kd": 18.1}, {}),
    "te": ("viscoelastic3", {"k1": 2010.8, "c": 7.8, "k2": 7862.1}, {}),
    "fe": ("viscoelastic4", {"k1": 255.96, "c1": 0.46, "k2": 30540.0, "c2": 661.0}, {}),
}
LAW_LABELS = {"pd": "PD", "pid": "PID", "te": "TE/MRPD", "fe": "FE/MRPID"}


@dataclass(frozen=True)
class ShipLoop:
    """Everything a gain evaluation needs, law-independent (picklable; sent to the Dask workers once per chunk).

    Attributes
    ----------
    A : (n, n) ndarray  rotor state matrix at the spin speed [1/s]
    B_F : (n, 2) ndarray  actuator force columns (x, y) [per N]
    B_E : (n, k) ndarray  base-excitation columns, per unit of each record signal
    U : (n_t, k) ndarray  the base-excitation record (rotor axes, SI), sampled every ``dt``
    C_act, C_disk : (2, n) ndarray  actuator-station and disk displacement rows (x, y) [m]
    dt, settle_s : record step [s] and the part of it left out of the statistics [s]
    k_i, k_x, gap, bias : actuator linear law [N/A, N/m (< 0)], air gap [m], bias current [A]
    """

    A: np.ndarray
    B_F: np.ndarray
    B_E: np.ndarray
    U: np.ndarray
    C_act: np.ndarray
    C_disk: np.ndarray
    dt: float
    settle_s: float
    k_i: float
    k_x: float
    gap: float
    bias: float


@dataclass(frozen=True)
class LoopResponse:
    """Statistics of one gain set: stable flag, max/RMS radial response [m] and current magnitude [A]."""

    stable: bool
    max_response: float
    rms_response: float
    max_current: float
    rms_current: float

    def objectives(self, gap: float, bias: float) -> tuple[float, float]:
        """``(J1, J2)`` of eqs. 26-27 (inf when unstable)."""
        if not self.stable:
            return (np.inf, np.inf)
        return ((self.max_response + self.rms_response) / gap, (self.max_current + self.rms_current) / bias)


def _values(structure, component: str) -> dict:
    """Resolved SSP parameter values of one component, ``{name: value}``."""
    return {k: v.value for k, v in structure.parameters.get(component, {}).items()}


def ship_base_record(example_dir, *, duration_s: float, dt: float) -> dict[str, np.ndarray]:
    """The example ship's motion at its mount point, in rotor axes: the rotor FMU's base inputs (n,) each.

    Keys ``ax, ay`` (frame acceleration minus the gravity change) [m/s^2], ``alphax, alphay`` [rad/s^2],
    ``wx, wy`` [rad/s].
    """
    from fmus.ship.hydrodb import load_hydrodb
    from fmus.ship.kinematics import gravity_in_ship_axes, mount_point_motion
    from fmus.ship.seakeeping import Seakeeping, SeakeepingOptions, ShipMotion
    from fmus.ship.slave import _HYDRODB
    from fmus.ship.waves import JonswapSea
    from orchestrator.ssp import read_ssp

    p = _values(read_ssp(Path(example_dir)), "ship")
    db = load_hydrodb(_HYDRODB)
    model = Seakeeping(db, options=SeakeepingOptions(roll_damping_ratio=float(p.get("roll_damping_ratio", 0.05))))
    sea = JonswapSea(float(p.get("hs", 4.0)), float(p.get("tp", 10.0)), float(p.get("heading", np.pi)),
                     gamma=float(p.get("gamma", 3.3)), seed=int(p.get("seed", 0)),
                     n_components=int(p.get("n_components", 200))).components(omega_range=db.omega_range)
    n = int(round(duration_s / dt))
    sim = model.simulate(sea, step_size=dt, n_steps=n)
    mount = [float(p.get(f"mount_point.{a}", d)) for a, d in zip("xyz", (-150.0, 0.0, -5.0), strict=True)]
    rec = {k: np.empty(n + 1) for k in ("ax", "ay", "alphax", "alphay", "wx", "wy")}
    for k in range(n + 1):
        m = mount_point_motion(ShipMotion(sim["position"][k], sim["velocity"][k], sim["acceleration"][k]), mount,
                               db.centre_of_gravity)
        g = gravity_in_ship_axes(sim["position"][k, 3], sim["position"][k, 4], g=db.g)
        # rotor (x, y, z) = ship (y, z, x); static gravity -g along ship z is the equilibrium
        rec["ax"][k] = m.acceleration[1] - g[1]
        rec["ay"][k] = m.acceleration[2] - (g[2] + db.g)
        rec["alphax"][k], rec["alphay"][k] = m.angular_acceleration[1], m.angular_acceleration[2]
        rec["wx"][k], rec["wy"][k] = m.angular_velocity[1], m.angular_velocity[2]
    return rec


def build_loop(example_dir, *, duration_s: float = 25.0, settle_s: float = 5.0, dt: float = 0.01,
               speed_rpm: float = 1000.0, actuator: str = "node3", disk: str = "disk") -> ShipLoop:
    """Precompute the rotor's FRFs and the base excitation spectrum of the example (see the module docstring).

    The actuator's ``k_i``, ``k_x``, air gap and bias are the example's amplifier parameters (its SSP values).
    """
    from fmus.rotor import load_linear_model
    from orchestrator.ssp import read_ssp

    example_dir = Path(example_dir)
    amp = _values(read_ssp(example_dir), "amplifier")
    k_i, k_x = float(amp["current_gain"]), float(amp["position_stiffness"])
    gap, bias = float(amp["air_gap"]), float(amp["bias_current"])
    model = load_linear_model(example_dir / "rotor.toml")
    speed = speed_rpm * np.pi / 30
    rec = ship_base_record(example_dir, duration_s=duration_s, dt=dt)
    cols = [model.B[:, model.input_index(f"base.{key}")] for key in ("ax", "ay", "alphax", "alphay")]
    cols += [speed * model.base.forcing[term] for term in ("Omega*wx", "Omega*wy")]
    U = np.column_stack([rec[key] for key in ("ax", "ay", "alphax", "alphay", "wx", "wy")])
    return ShipLoop(model.A(speed), model.B[:, [model.input_index(f"{actuator}.F{a}") for a in "xy"]],
                    np.column_stack(cols), U, model.C[[model.output_index(f"{actuator}.{a}") for a in "xy"]],
                    model.C[[model.output_index(f"{disk}.{a}") for a in "xy"]], dt, settle_s, k_i, k_x, gap, bias)


def law_blocks(law: str, gains: dict) -> list[dict]:
    """The controller-law block list of ``law`` with ``gains`` (as in examples/ship_rotor/law_*.ssv)."""
    kind, _, fixed = LAWS[law]
    return [{"type": kind, **fixed, **{k: float(v) for k, v in gains.items()}}]


def _closed_loop(loop: ShipLoop, K):
    """State matrix (N, N), excitation columns (N, k) and output rows disk (2, N), current (2, N) of the loop.

    ``F = k_i i - k_x x_a`` and ``i = -(Cc xc + Dc x_a)`` per axis, ``xc' = Ac xc + Bc x_a``: state
    ``[rotor, law x-axis, law y-axis]``.
    """
    import control

    ss = control.tf2ss(K)
    Ac, Bc, Cc, Dc = (np.atleast_2d(np.asarray(m, float)) for m in (ss.A, ss.B, ss.C, ss.D))
    n, nc = loop.A.shape[0], Ac.shape[0]
    N = n + 2 * nc
    A = np.zeros((N, N))
    A[:n, :n] = loop.A + loop.B_F @ ((-loop.k_x - loop.k_i * Dc[0, 0]) * loop.C_act)
    cur = np.zeros((2, N))
    cur[:, :n] = -Dc[0, 0] * loop.C_act
    for a in range(2):
        sl = slice(n + a * nc, n + (a + 1) * nc)
        A[:n, sl] = -loop.k_i * np.outer(loop.B_F[:, a], Cc[0])
        A[sl, :n] = np.outer(Bc[:, 0], loop.C_act[a])
        A[sl, sl] = Ac
        cur[a, sl] = -Cc[0]
    B = np.zeros((N, loop.B_E.shape[1]))
    B[:n] = loop.B_E
    disk = np.zeros((2, N))
    disk[:, :n] = loop.C_disk
    return A, B, disk, cur


def response_series(loop: ShipLoop, law: str, gains: dict):
    """Closed-loop time series of ``law`` with ``gains``: ``(t (n_t,), disk (n_t, 2) [m], current (n_t, 2) [A])``,
    or None when the loop is unstable. Row k is at ``k dt``; the loop starts at rest."""
    from fmus.controller.blocks import chain_continuous
    from fmus.rotor.linear import zoh_discretize

    A, B, disk, cur = _closed_loop(loop, chain_continuous(law_blocks(law, gains), ROLL_OFF_S))
    if np.linalg.eigvals(A).real.max() >= 0.0:
        return None
    Ad, Bd = zoh_discretize(A, B, loop.dt)
    forced = loop.U @ Bd.T  # (n_t, N): the held excitation's contribution per step
    X = np.zeros((len(loop.U), A.shape[0]))
    for k in range(len(loop.U) - 1):
        X[k + 1] = Ad @ X[k] + forced[k]
    return np.arange(len(loop.U)) * loop.dt, X @ disk.T, X @ cur.T


def evaluate(loop: ShipLoop, law: str, gains: dict) -> LoopResponse:
    """Closed-loop statistics of ``law`` with ``gains`` on ``loop`` (after its settling time)."""
    series = response_series(loop, law, gains)
    if series is None:
        return LoopResponse(False, np.inf, np.inf, np.inf, np.inf)
    t, d, i = series
    keep = t >= loop.settle_s
    r, c = np.hypot(d[keep, 0], d[keep, 1]), np.hypot(i[keep, 0], i[keep, 1])
    return LoopResponse(True, float(r.max()), float(np.sqrt(np.mean(r**2))), float(c.max()),
                        float(np.sqrt(np.mean(c**2))))


@dataclass(frozen=True)
class GainStudy:
    """Samples of one law: gains (n, k), objectives (n, 2) (inf = unstable), Pareto mask, chosen index."""

    law: str
    names: tuple[str, ...]
    gains: np.ndarray
    objectives: np.ndarray
    pareto: np.ndarray
    chosen: int
    reference: np.ndarray


def sample_gains(law: str, n: int, *, span: float = 4.0, seed: int = 0) -> tuple[tuple[str, ...], np.ndarray]:
    """Sobol samples, log-uniform within ``[g/span, g span]`` around the Table VII gains g; (n', k)."""
    _, table, _ = LAWS[law]
    names = tuple(table)
    g = np.log(np.array([table[k] for k in names]))
    m = int(np.ceil(np.log2(max(n, 2))))
    u = qmc.Sobol(len(names), scramble=True, seed=seed).random_base2(m)
    return names, np.exp(g + (2 * u - 1) * np.log(span))


def _evaluate_chunk(job):
    loop, law, names, rows = job
    return [evaluate(loop, law, dict(zip(names, row, strict=True))).objectives(loop.gap, loop.bias) for row in rows]


def run_study(loop: ShipLoop, law: str, *, samples: int = 256, span: float = 4.0, seed: int = 0, scheduler=None,
              progress: bool = True, chunk: int = 64) -> GainStudy:
    """Sample, evaluate (Dask) and rank the gains of ``law``; the Table VII point is evaluated too."""
    names, G = sample_gains(law, samples, span=span, seed=seed)
    jobs = [(loop, law, names, G[i:i + chunk]) for i in range(0, len(G), chunk)]
    F = np.array([o for part in map_points(_evaluate_chunk, jobs, scheduler=scheduler, progress=progress,
                                           description=f"{law} gains") for o in part])
    finite = np.isfinite(F).all(axis=1)
    if not finite.any():
        raise ValueError(f"gain study {law}: no stable gain set among {len(G)} samples")
    mask = np.zeros(len(F), bool)
    mask[finite] = pareto_mask(F[finite])
    front = np.flatnonzero(mask)
    chosen = int(front[np.argmin(F[front, 0] * F[front, 1])])
    ref = np.array(evaluate(loop, law, LAWS[law][1]).objectives(loop.gap, loop.bias))
    return GainStudy(law, names, G, F, mask, chosen, ref)
