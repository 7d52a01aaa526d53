"""Runners for the ship-mounted rotor under active control (seed 001, Soni et al. 2019).

``ship_actuator_check``: what the Table II actuator numbers imply through the push-pull force law.
``ship_seakeeping``: one control law co-simulated with the ship FMU in a sea state (examples/ship_rotor/
SystemStructure.ssd), optionally with the disk unbalance; max and RMS of the disk's radial response and of the
control current magnitude over the record after a settling time. ``ship_periodic_base``: the same loop with a
prescribed periodic pitch or roll of the base (periodic_base.ssd, rotation about the rotor frame origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.errors import FmuStepError
from orchestrator.runners import runner

RPM = 2 * np.pi / 60
G = 9.81


@runner("ship_actuator_check")
def ship_actuator_check(example_dir: Path, *, turns: float = 800, pole_area: float = 5e-4, bias_current: float = 5.0,
                        current_gain: float = 355.43, position_stiffness: float = 0.89e6) -> dict:
    """Air gap and pole geometry implied by Table II's k_i, k_x (push-pull law ``k_x/k_i = i_b/g0``).

    Returns the implied gap [mm], the force-law k_i [N/A] at that gap with poles on the axis and at 45 degrees,
    and the factor ``eta cos(theta)`` that reproduces the table's k_i exactly.
    """
    from fmus.amplifier.actuator import MU0

    g0 = bias_current * current_gain / position_stiffness
    c_axis = MU0 * turns**2 * pole_area
    k_i_axis = c_axis * bias_current / g0**2
    return {"implied_gap_mm": g0 * 1e3, "k_i_poles_on_axis": k_i_axis,
            "k_i_poles_at_45deg": k_i_axis * np.cos(np.pi / 4), "eta_cos_theta": current_gain / k_i_axis,
            "linear_range_x_mm": 0.1 * g0 * 1e3, "linear_range_current_a": 0.1 * bias_current}


@dataclass(frozen=True)
class _Stats:
    max_response_mm: float
    rms_response_mm: float
    max_current_a: float
    rms_current_a: float

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _stats(result, t, settle_s: float) -> _Stats:
    keep = t >= settle_s
    r = np.hypot(np.asarray(result["disk_x"]), np.asarray(result["disk_y"]))[keep]
    i = np.hypot(np.asarray(result["current_x"]), np.asarray(result["current_y"]))[keep]
    return _Stats(float(r.max() * 1e3), float(np.sqrt(np.mean(r**2)) * 1e3), float(i.max()),
                  float(np.sqrt(np.mean(i**2))))


def _is_native(fmu: Path) -> bool:
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        return b'generationTool="rotorcosim native"' in z.read("modelDescription.xml")


def _with_native_controller(ssd: Path, law: str, sample_period: float, tmp: Path) -> Path:
    """``ssd`` in a copy of its folder whose native controller FMU holds ``law`` at ``sample_period``.

    A native controller carries its discrete designs, made at build time for the sample periods the example
    files declare; the runner samples the laws at other periods (``step_s``), so it designs them here. A
    pythonfmu controller designs any law at run time and is used as it is."""
    import shutil

    from fmus.native.controller import build_native_controller
    from orchestrator.master import load_system

    folder = ssd.parent if ssd.suffix == ".ssd" else ssd
    fmu = folder / "resources" / "controller.fmu"
    if not fmu.is_file() or not _is_native(fmu):
        return ssd
    with load_system(ssd, parameter_set=f"law_{law}") as system:
        law_text = getattr(system.structure.parameters["controller"]["law"], "value", None)
    copy = Path(shutil.copytree(folder, tmp / folder.name, ignore=shutil.ignore_patterns("experiments", "*.csv")))
    build_native_controller(copy / "resources", laws=[(law_text, sample_period)], ssp_files=())
    return copy / ssd.name if ssd.suffix == ".ssd" else copy


def _run(ssd: Path, law: str, *, duration_s: float, step_s: float | None, inputs: dict):
    """Co-simulate ``law`` on ``ssd`` for ``duration_s`` at ``step_s`` (controller sampled at the same step) or the
    SSD's own step; ``inputs`` are constants or functions of the time array."""
    import tempfile

    from orchestrator.master import load_system, simulate

    overrides = {"controller.sample_period": step_s} if step_s else None
    with tempfile.TemporaryDirectory(prefix="rotorcosim_ship_") as tmp:
        if step_s:
            ssd = _with_native_controller(ssd, law, step_s, Path(tmp))
        system = load_system(ssd, parameter_set=f"law_{law}", overrides=overrides)
        try:
            h = step_s or system.structure.step_size
            n = int(round(duration_s / h))
            t = np.arange(n + 1) * h
            res = simulate(system, stop_time=n * h, step_size=h, algorithm="gauss_seidel",
                           inputs={k: (v(t) if callable(v) else np.full_like(t, v)) for k, v in inputs.items()},
                           progress=True)
        finally:
            system.close()
    if res.stopped_early:
        raise FmuStepError(res.stopped_early)
    return res, t, h


def _unbalance(speed: float, unbalance_g_mm: float) -> dict:
    f = unbalance_g_mm * 1e-6 * speed**2
    return {"unbalance_Fx": lambda t: f * np.cos(speed * t), "unbalance_Fy": lambda t: f * np.sin(speed * t)}


@runner("ship_seakeeping")
def ship_seakeeping(example_dir: Path, *, law: str, duration_s: float = 40.0, settle_s: float = 10.0,
                    step_s: float | None = None, speed_rpm: float = 1000.0, unbalance_g_mm: float = 0.0) -> dict:
    """Co-simulate law ``law`` (pd, pid, te, fe) in the example's sea state; statistics after ``settle_s``.

    ``step_s`` overrides the communication step and controller period: sampled at the example's 1e-4 s the
    PD law of Table VII (k_i kd = 0.95 MN s/m) and the FE/MRPID law (mid-band gain k1 + k2 + k2 c1/c2 =
    30,800 A/m, 11 MN/m) are unstable; under the faithful sampled-data timing PD needs Ts <= 1e-5 s,
    FE/MRPID 2e-5 s (tests/orchestrator/test_ship_rotor.py).
    """
    speed = speed_rpm * RPM
    inputs = {"speed": speed, **(_unbalance(speed, unbalance_g_mm) if unbalance_g_mm else {})}
    res, t, h = _run(Path(example_dir), law, duration_s=duration_s, step_s=step_s, inputs=inputs)
    stats = _stats(res, t, settle_s)
    out = stats.as_dict()
    out.update({"step_s": h, "record_s": duration_s - settle_s,
                "current_over_linear_range": stats.max_current_a / 0.5})
    if unbalance_g_mm:
        from orchestrator.analysis.base_excitation import line_amplitudes

        # a cubic in t takes the slow base motion out of the fit of the 1X line
        amp = line_amplitudes(t, np.asarray(res["disk_x"]), [speed / (2 * np.pi)], settle_s=settle_s, trend_order=3)
        out["unbalance_1x_mm"] = float(amp[0]) * 1e3
    return out



@runner("ship_periodic_base")
def ship_periodic_base(example_dir: Path, *, law: str, motion: str, amplitude_rad: float = 0.1,
                       frequency_rad_s: float = 5.0, duration_s: float = 10.0, settle_s: float = 4.0,
                       step_s: float | None = None, speed_rpm: float = 1000.0) -> dict:
    """Periodic ``motion`` ("pitch" or "roll") of the base, angle ``A sin(w t)`` about the rotor frame origin.

    Ship pitch is a rotation about the rotor's x axis (across the shaft), ship roll about its z axis (the
    shaft); gravity turns with the base (the rotor sees its change: ``-g roll`` across the shaft for roll,
    along the shaft for pitch).
    """
    A, w = amplitude_rad, frequency_rad_s
    axis = {"pitch": "x", "roll": "z"}[motion]
    inputs = {"speed": speed_rpm * RPM,
              f"base_w{axis}": lambda t: A * w * np.cos(w * t),
              f"base_alpha{axis}": lambda t: -A * w**2 * np.sin(w * t)}
    if motion == "roll":
        inputs["base_gx"] = lambda t: -G * A * np.sin(w * t)
    else:
        inputs["base_gz"] = lambda t: G * A * np.sin(w * t)
    inputs["base_gy"] = -G
    res, t, _ = _run(Path(example_dir) / "periodic_base.ssd", law, duration_s=duration_s, step_s=step_s,
                     inputs=inputs)
    return _stats(res, t, settle_s).as_dict()


@runner("ship_gain_study")
def ship_gain_study(example_dir: Path, *, samples: int = 128, span: float = 4.0, duration_s: float = 25.0,
                    settle_s: float = 5.0, scheduler: str | None = None) -> dict:
    """The eqs. 26-27 Pareto study per law (orchestrator/studies/gain_design.py): chosen gains and objectives
    beside those of the Table VII gains, and the ranking of the laws at their chosen points."""
    from orchestrator.studies.gain_design import build_loop, run_study

    loop = build_loop(Path(example_dir), duration_s=duration_s, settle_s=settle_s)
    out = {}
    for law in ("pd", "pid", "te", "fe"):
        st = run_study(loop, law, samples=samples, span=span, scheduler=scheduler, progress=True)
        out[law] = {"gains": dict(zip(st.names, st.gains[st.chosen].tolist(), strict=True)),
                    "J1": float(st.objectives[st.chosen, 0]), "J2": float(st.objectives[st.chosen, 1]),
                    "J1_table_vii": float(st.reference[0]), "J2_table_vii": float(st.reference[1]),
                    "pareto_size": int(st.pareto.sum())}
    out["lowest_product"] = min(("pd", "pid", "te", "fe"), key=lambda k: out[k]["J1"] * out[k]["J2"])
    return out
