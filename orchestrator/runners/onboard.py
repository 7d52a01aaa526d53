"""Runner for the on-board rotor's base-translation test (seed 003, Briend et al.)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.runners import runner


@runner("onboard_base_translation")
def onboard_base_translation(example_dir: Path, *, speed_rpm: float = 1700.0, stop_time: float = 5.0,
                             settle_s: float = 3.0) -> dict:
    """Co-simulate the rotor FMU under the harmonic frame translations + unbalance; lines and agreement.

    Returns the 1X, 1.5X ("1_5X") and 2X line amplitudes [um] of the probe orbits (x and y) and the largest deviation
    of the co-simulation from the monolithic solution, relative to each signal's peak.
    """
    from fmus.rotor import load_linear_model
    from orchestrator.analysis.base_excitation import RPM, BaseExcitation, line_amplitudes, monolithic
    from orchestrator.master import load_system, simulate

    example_dir = Path(example_dir)
    system = load_system(example_dir)
    try:
        h = system.structure.step_size
        n = int(round(stop_time / h))
        t = np.arange(n + 1) * h
        exc = BaseExcitation(speed=speed_rpm * RPM)
        cosim = simulate(system, stop_time=n * h, step_size=h, inputs=exc.inputs(t))
    finally:
        system.close()
    outs = {f"{p}_{c}": f"{p}.{c}" for p in ("probe15", "probe19") for c in ("x", "y")}
    mono = monolithic(load_linear_model(example_dir / "rotor.toml"), exc, t, outs)
    deviation = max(float(np.abs(cosim[k] - mono[k]).max() / np.abs(mono[k]).max()) for k in outs)
    f1 = speed_rpm / 60.0
    lines = {}
    for k in outs:
        amps = line_amplitudes(t, cosim[k], [f1, exc.x_frequency_hz, exc.y_frequency_hz], settle_s=settle_s)
        lines[k] = {"1X": float(amps[0] * 1e6), "1_5X": float(amps[1] * 1e6), "2X": float(amps[2] * 1e6)}
    return {"lines_um": lines, "cosim_vs_monolithic": deviation}


@runner("onboard_chirp_roll")
def onboard_chirp_roll(example_dir: Path, *, speed_rpm: float = 1700.0, start_s: float = 0.0,
                       stop_s: float = 16.0) -> dict:
    """Co-simulate the Section 3.4 chirp roll (10 -> 125 Hz in 16 s, 1200 deg/s^2) and the monolithic solution.

    Returns the peak twist between the encoders (seed nodes 2 and 27) [mrad], the chirp frequency at that peak
    [Hz] beside the model's torsion modes, and the largest deviation co-simulation vs monolithic relative to the
    peak twist. ``start_s``/``stop_s`` select a window of the chirp (the roll starts from rest at ``start_s``).
    """
    from fmus.rotor import load_linear_model
    from orchestrator.analysis.base_excitation import RPM, ChirpRoll, chirp_roll_monolithic
    from orchestrator.master import load_system, simulate

    example_dir = Path(example_dir)
    chirp = ChirpRoll(speed=speed_rpm * RPM)
    system = load_system(example_dir)
    try:
        h = system.structure.step_size
        n = int(round((stop_s - start_s) / h))
        t = start_s + np.arange(n + 1) * h
        inputs = chirp.inputs(t)
        cosim = simulate(system, stop_time=n * h, step_size=h, inputs=inputs, progress=True)
    finally:
        system.close()
    twist = np.asarray(cosim["encoder27_theta_z"]) - np.asarray(cosim["encoder2_theta_z"])
    model = load_linear_model(example_dir / "rotor.toml")
    mono = chirp_roll_monolithic(model, chirp, t, {"a": "encoder27.theta_z", "b": "encoder2.theta_z"})
    twist_mono = mono["a"] - mono["b"]
    k = int(np.argmax(np.abs(twist)))
    return {"peak_twist_mrad": float(np.abs(twist[k]) * 1e3), "peak_frequency_hz": float(chirp.frequency_hz(t[k])),
            "cosim_vs_monolithic": float(np.abs(twist - twist_mono).max() / np.abs(twist_mono).max())}
