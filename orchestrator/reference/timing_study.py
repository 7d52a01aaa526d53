"""The HMBTR parameter readings under faithful sampled-data timing (docs/validation_notes/hmbtr_timing.md).

For each reading (actuator gains, notch depth/width, computation delay) of an HMBTR example, on the
sampled-data reference (:mod:`orchestrator.reference`): spectral radius and least damped poles of the lifted
loop, peak input sensitivity per injection point (excitation added to the command at the sample -> that
command, at the sample instants, up to the controller's Nyquist frequency) and its ISO 14839-3 zone.
Nothing is tuned: every reading is a value the thesis states or a declared choice where it is silent.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from fmus.amplifier.parameters import INCH, LBF
from orchestrator.iso14839 import sensitivity_zone
from orchestrator.reference.from_system import reference_from_system
from orchestrator.reference.sampled_data import continuous_poles, digital_response, spectral_radius

#: Actuator-gain readings [N/A], [N/m]; None = the magnetic circuit (fmus.amplifier.theoretical_gains).
GAIN_READINGS = {
    "magnetic circuit": None,
    "Table 8 measured": (0.59 * LBF, -2.6 * LBF / INCH),
    "Table 8 theory": (0.57 * LBF, -9.03 * LBF / INCH),
}


@dataclass(frozen=True)
class ReadingResult:
    label: str
    spectral_radius: float
    least_damped_hz: float
    least_damped_zeta: float
    peaks: tuple[float, ...]
    peak_hz: tuple[float, ...]
    zones: tuple[str, ...]

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def gain_overrides(reading: str) -> dict:
    """SSP overrides of the amplifier for a gain reading (linear force law with the stated gains)."""
    g = GAIN_READINGS[reading]
    if g is None:
        return {}
    return {"amplifier.force_law": "linear", "amplifier.current_gain": g[0], "amplifier.position_stiffness": g[1]}


def with_notches(law: dict, depth_db: float | None, width: float | None, *, frequencies=None) -> dict:
    """``law`` with every notch's depth/width replaced (``None`` keeps it); ``frequencies`` adds notches
    (Hz) to every chain of a modal law (the thesis' 478 Hz notch)."""
    law = json.loads(json.dumps(law))

    def fix(blocks):
        for b in blocks:
            if b.get("type") == "notch":
                if depth_db is not None:
                    b["depth_db"] = depth_db
                if width is not None:
                    b["damping"] = width
        return blocks

    chains = list(law.get("channel_blocks", {}).values()) + [law[k] for k in ("blocks", "translation", "tilt")
                                                              if k in law]
    for chain in chains:
        for f in frequencies or ():
            chain.append({"type": "notch", "frequency_hz": f})
        fix(chain)
    return law


def evaluate(system, label: str, *, points: int = 4000) -> ReadingResult:
    """Stability, least damped pole and peak input sensitivity of one configured system."""
    ref = reference_from_system(system)
    rho = spectral_radius(ref)
    s = continuous_poles(ref)
    s = s[(s.imag > 2 * np.pi * 1.0)]
    zeta = -s.real / np.abs(s)
    k = int(np.argmin(zeta))
    # Injection points: system inputs that drive a controller excitation ch_k.exc; their command is ch_k.u.
    exc, cmd_of = [], []
    for i in range(len(ref.plant.inputs)):
        slots = [ref.plant.sampled[r] for r in np.flatnonzero(ref.plant.Drq[:, i])]
        targets = [v for v in slots if v.endswith(".exc")]
        if len(targets) == 1 and targets[0][:-4] + ".u" in ref.plant.commands:
            exc.append(i)
            cmd_of.append(ref.plant.commands.index(targets[0][:-4] + ".u"))
    nyq = 0.5 / ref.controller.Ts
    f = np.linspace(1.0, nyq * (1 - 1e-6), points)
    S = np.abs(digital_response(ref, f, exc))
    peaks, where = [], []
    for j, (i, c) in enumerate(zip(exc, cmd_of, strict=True)):
        mag = S[:, c, j]
        fk = f[int(np.argmax(mag))]
        df = f[1] - f[0]
        for _ in range(3):  # refine around the peak: resonances of zeta ~ 1e-3 are ~1 Hz wide
            fl = np.linspace(max(fk - 2 * df, 0.5), min(fk + 2 * df, nyq * (1 - 1e-9)), 201)
            ml = np.abs(digital_response(ref, fl, [i]))[:, c, 0]
            fk, df = fl[int(np.argmax(ml))], fl[1] - fl[0]
        peaks.append(float(ml.max()))
        where.append(float(fk))
    zones = tuple(sensitivity_zone(p) if np.isfinite(p) else "D" for p in peaks)
    return ReadingResult(label, rho, float(abs(s[k]) / (2 * np.pi)), float(zeta[k]), tuple(peaks), tuple(where),
                         zones)


#: Notch readings (depth [dB], width z_p) of the study; None keeps the example's own.
NOTCH_READINGS = (None, (-20.0, 0.05), (-40.0, 0.2), (-40.0, 0.5), (-10.0, 0.2), (-6.0, 0.05), (-3.0, 0.2))
#: The modal example has no notch; the thesis' 478 Hz notch is added with these (depth, width).
MODAL_NOTCH_READINGS = (None, (-20.0, 0.2), (-10.0, 0.2), (-40.0, 0.2), (-20.0, 0.05), (-6.0, 0.05), (-3.0, 0.2))


def study(example, *, points: int = 3000):
    """Every (gain reading, notch reading, computation delay 0/1) of an HMBTR example directory.

    For a modal law the notch reading adds the thesis' 478 Hz notch to both chains, and the law's
    ``kx_compensation`` follows the gain reading (it is the same physical k_x, k_i). Yields
    ``(gain, notch, delay, ReadingResult)``.
    """
    from orchestrator.master import load_system

    with load_system(example) as base:
        law0 = json.loads(getattr(base.structure.parameters["controller"]["law"], "value",
                                  base.structure.parameters["controller"]["law"]))
    modal = law0.get("kind") == "modal"
    for gain, g in GAIN_READINGS.items():
        for notch in (MODAL_NOTCH_READINGS if modal else NOTCH_READINGS):
            if modal:
                law = with_notches(law0, *(notch or (None, None)), frequencies=[478.0] if notch else None)
                if g is not None and "kx_compensation" in law:
                    law["kx_compensation"] = {**law["kx_compensation"], "k_i": g[0], "k_x": g[1]}
            else:
                law = with_notches(law0, *(notch or (None, None)))
            for delay in (0, 1):
                ov = {**gain_overrides(gain), "controller.computation_delay": delay,
                      "controller.law": json.dumps(law)}
                with load_system(example, overrides=ov) as system:
                    yield gain, notch, delay, evaluate(system, f"{gain} {notch} {delay}", points=points)


def markdown_table(rows) -> str:
    """The rows of :func:`study` as a markdown table (sensitivities only for stable loops)."""
    lines = ["| gains | notch (dB, z_p) | delay | spectral radius | least damped | peak S DE / NDE | zones |",
             "|---|---|---|---|---|---|---|"]
    for gain, notch, delay, r in rows:
        n = "as declared" if notch is None else f"{notch[0]:g}, {notch[1]:g}"
        if r.stable:
            s = " / ".join(f"{p:.2f} @{f:.0f} Hz" for p, f in zip(r.peaks, r.peak_hz, strict=True))
            z = "/".join(r.zones)
        else:
            s, z = "unstable", "-"
        lines.append(f"| {gain} | {n} | {delay} | {r.spectral_radius:.5f} | {r.least_damped_hz:.1f} Hz, "
                     f"{r.least_damped_zeta:+.4f} | {s} | {z} |")
    return "\n".join(lines)


if __name__ == "__main__":  # python -m orchestrator.reference.timing_study EXAMPLE_DIR
    import sys

    print(markdown_table(study(sys.argv[1])))
