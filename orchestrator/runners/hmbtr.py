"""Seed-reproduction runners of the HMBTR control designs (thesis Sect. 4.1-4.5): ``hmbtr_control`` (SISO
vs modal: sensitivity, compliance, unbalance, load), ``hmbtr_sensitivity`` (design variants: notch shape,
actuator gains, computation delay), ``hmbtr_reference`` (the same variants on the exact sampled-data
reference) and ``hmbtr_continuous`` (the same design as a continuous, delay-free loop: evidence).

The first two run the analyses of :mod:`orchestrator.analysis` on the analytic loops of SSP systems given relative
to the example folder (default: the SISO PID system ``.`` = examples/hmbtr and the modal system
``../hmbtr_modal``), so their numbers are those of the co-simulated loops as the systems declare them
(Gauss-Seidel at 50 us, 5 kHz controller with faithful sampled-data timing). ``hmbtr_reference`` uses none of
the co-simulation's coupling code (:mod:`orchestrator.reference`, docs/validation_notes/hmbtr_timing.md).

Variants are given as runner arguments, never by editing the example: ``gains = "magnetic circuit"`` (the
actuator's k_i, k_x from eqs. 19-20 with the project's estimated pole area, the reading before Table 8's
measured gains; a modal law's ``kx_compensation`` follows, it compensates that very stiffness), ``notch =
{depth_db, damping}`` (every notch's shape), ``add_notch`` (a notch block appended to every chain),
``remove_notch`` (frequency [Hz] of the notches to drop), ``overrides`` (SSP parameters such as
``controller.computation_delay``).

Physical choices, stated once (the thesis is silent or the model cannot do better):

- Force at the test article: the Appendix B modal model has force inputs only at the two AMBs, so the
  disturbance (compliance) and the unbalance act at the nearest force station, ``AMB_NDE`` (the test
  article sits 4.2 in further out on the overhang, examples/hmbtr/rotor_fe.toml). ``force_station``
  changes it.
- Displacements "at the DE AMB and the NDE AMB" (Sect. 4.5.2): the rotor outputs ``AMB_DE.x``,
  ``AMB_NDE.x``.
- Unbalance: 0.03 oz in (eq. 27) over 1-250 Hz (60-15,000 rpm, the operating speed of the windage estimate), planar and
  speed-independent model (no gyroscopic matrix in Appendix B); limits 0.3 C_min with C_min = 0.015 in
  (eq. 28) and 20 lbf peak load (Table 4).
- "At the first bending frequency": at the first flexible mode of the rotor model (``rotor.toml``,
  111.4 Hz), and the maximum within +-20 % of it (the closed-loop resonance moves).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from orchestrator.analysis import analytic_compliance, analytic_sensitivity, system_loop, unbalance_response
from orchestrator.analysis.loop import dominant_pole, nyquist_hz
from orchestrator.analysis.unbalance import OZ_IN
from orchestrator.runners import runner

IN, LBF = 0.0254, 4.4482216152605
C_MIN_M = 0.015 * IN
PEAK_LOAD_N = 20.0 * LBF
STATIONS = ("AMB_DE", "AMB_NDE")
AXES = {"AMB_DE": ("amplifier", "axis_1.F"), "AMB_NDE": ("amplifier", "axis_2.F")}


def _first_bending_hz(example_dir: Path, rotor: str) -> float:
    from fmus.rotor import modes

    return float(modes(example_dir / rotor, 0.0).frequency_hz[0])


def _law_component(loop) -> str:
    for c in loop.components:
        if "law" in c.parameters:
            return c.name
    raise KeyError("the loop has no component with a 'law' parameter")


def _chains(law: dict):
    """Every block chain of a law spec (lists, edited in place by the callers)."""
    if law.get("kind") == "modal":
        return [law.setdefault("translation", []), law.setdefault("tilt", [])]
    chains = list(law.get("channel_blocks", {}).values())
    if "blocks" in law:
        chains.append(law["blocks"])
    return chains


def law_variant(
    law_text: str, *, notch: dict | None = None, add_notch: dict | None = None, remove_notch: float | None = None,
    kx_compensation: dict | None = None,
) -> str:
    """The law with the notches at ``remove_notch`` [Hz] dropped, every notch's ``depth_db``/``damping`` set
    from ``notch``, ``add_notch`` (a notch block's fields) appended to every chain, and a modal law's
    ``kx_compensation`` fields updated from ``kx_compensation``. Returns JSON."""
    law = json.loads(law_text)
    for chain in _chains(law):
        if remove_notch is not None:
            chain[:] = [b for b in chain if not (b.get("type") == "notch"
                                                 and abs(float(b["frequency_hz"]) - remove_notch) < 1e-9)]
        if notch:
            for block in chain:
                if block.get("type") == "notch":
                    block.update(notch)
        if add_notch:
            chain.append({"type": "notch", **add_notch})
    if kx_compensation and law.get("kx_compensation"):
        law["kx_compensation"] = {**law["kx_compensation"], **kx_compensation}
    return json.dumps(law)


def magnetic_circuit_gains(amplifier_parameters: dict) -> tuple[float, float]:
    """``(k_i [N/A], k_x [N/m])`` of the push-pull force law (eqs. 19-20) for an amplifier's SSP parameters
    (the FMU's defaults for the rest: the project's estimated pole area and iron path)."""
    from fmus.amplifier.actuator import theoretical_gains
    from fmus.amplifier.parameters import AmplifierParameters

    skip = ("force_law", "current_gain", "position_stiffness")
    p = AmplifierParameters.from_dict({k: v for k, v in amplifier_parameters.items() if k not in skip})
    return theoretical_gains(p)


def variant_overrides(
    path: Path, *, gains: str | None = None, notch=None, add_notch=None, remove_notch=None, overrides=None
) -> dict:
    """SSP overrides that turn the system at ``path`` into a design variant (see the module docstring)."""
    from orchestrator.master import load_system

    ov = dict(overrides or {})
    if gains not in (None, "magnetic circuit"):
        from fmus.errors import DefinitionError

        raise DefinitionError(None, "args.gains", f"must be 'magnetic circuit' or omitted, got {gains!r}")
    if not (gains or notch or add_notch or remove_notch is not None):
        return ov
    with load_system(path, overrides=ov) as system:
        params = {c: {k: getattr(v, "value", v) for k, v in d.items()} for c, d in system.structure.parameters.items()}
    comp = next(c for c, d in params.items() if "law" in d)
    comp_gains = None
    if gains:
        k_i, k_x = magnetic_circuit_gains(params.get("amplifier", {}))
        ov.update({"amplifier.force_law": "linear", "amplifier.current_gain": k_i,
                   "amplifier.position_stiffness": k_x})
        comp_gains = {"k_i": k_i, "k_x": k_x}
    ov[f"{comp}.law"] = law_variant(params[comp]["law"], notch=copy.deepcopy(notch), add_notch=add_notch,
                                    remove_notch=remove_notch, kx_compensation=comp_gains)
    return ov


def _variant_loop(example_dir: Path, system: str, **variant):
    return system_loop(example_dir / system, overrides=variant_overrides(example_dir / system, **variant))


def _peak_note(channels, peaks, freqs, zone) -> str:
    per = ", ".join(f"{c.removeprefix('exc_').removesuffix('_x')} {p:.3g} at {f:.0f} Hz"
                    for c, p, f in zip(channels, peaks, freqs, strict=True))
    return f"{per}; zone {zone}"


def _sensitivity(loop) -> dict:
    rho_step, f_pole = dominant_pole(loop)
    # The loop's poles are per communication step h; per controller sample Ts = 0.5 / Nyquist they are
    # raised to Ts / h, the measure of the sampled-data reference and of the earlier h = Ts loops.
    rho = rho_step ** (0.5 / nyquist_hz(loop) / loop.step_size)
    out = {"spectral_radius": rho, "spectral_radius_per_step": rho_step, "dominant_pole_hz": f_pole,
           "stable": rho_step < 1.0}
    if rho_step >= 1.0:  # no steady state: no sensitivity, no zone
        note = f"unstable: spectral radius {rho:.5f} per controller sample, pole at {f_pole:.0f} Hz"
        return {**out, "peak": None, "peak_max": None, "peak_frequency_hz": None, "zone": "unstable",
                "summary": note}
    r = analytic_sensitivity(loop)
    return {
        **out,
        "channels": list(r.channels),
        "peak": r.peak.tolist(),
        "peak_max": float(r.peak.max()),
        "peak_frequency_hz": r.peak_frequency_hz.tolist(),
        "zone": r.zone,
        "summary": _peak_note(r.channels, r.peak, r.peak_frequency_hz, r.zone),
    }


def _design(loop, *, force_station: str, speeds_hz: np.ndarray, bending_hz: float) -> dict:
    disp = {s: ("rotor", f"{s}.x") for s in STATIONS}
    force = ("rotor", f"{force_station}.Fx")
    comp = analytic_compliance(loop, force_input=force, displacement_outputs=disp)
    unb = unbalance_response(
        loop,
        speed_hz=speeds_hz,
        unbalance_kg_m=0.03 * OZ_IN,
        force_input=force,
        displacement_outputs=disp,
        actuator_outputs=AXES,
        clearance_min_m=C_MIN_M,
        peak_capacity_n=PEAK_LOAD_N,
    )
    amp = np.abs(unb.displacement_m)
    band = (speeds_hz >= 0.8 * bending_hz) & (speeds_hz <= 1.2 * bending_hz)
    at_bending = unb.amplitude_at(bending_hz)
    d, a, fc = unb.displacement_check, unb.load_check, unb.force_check
    return {
        "sensitivity": _sensitivity(loop),
        "compliance_peak_um_per_n": {s: 1e6 * float(p) for s, p in zip(STATIONS, comp.peak, strict=True)},
        "compliance_peak_frequency_hz": {s: float(f) for s, f in zip(STATIONS, comp.peak_frequency_hz, strict=True)},
        "unbalance": {
            "at_first_bending_um": {s: 1e6 * float(v) for s, v in zip(STATIONS, at_bending, strict=True)},
            "max_near_first_bending_um": {
                s: 1e6 * float(v) for s, v in zip(STATIONS, amp[band].max(axis=0), strict=True)
            },
            "peak_um": {s: 1e6 * float(v) for s, v in zip(STATIONS, d.peak, strict=True)},
            "peak_speed_hz": {s: float(v) for s, v in zip(STATIONS, d.peak_speed_hz, strict=True)},
            "limit_um": 1e6 * d.limit,
            "within_limit": "yes" if d.passed else "no",
        },
        "actuator_load": {
            "peak_n": {s: float(v) for s, v in zip(STATIONS, a.peak, strict=True)},
            "peak_speed_hz": {s: float(v) for s, v in zip(STATIONS, a.peak_speed_hz, strict=True)},
            "unbalance_force_max_n": float(fc.peak[0]),
            "limit_n": a.limit,
            "within_limit": "yes" if (a.passed and fc.passed) else "no",
        },
    }


def _reduction_pct(siso: float, modal: float) -> float:
    return 100.0 * (1.0 - modal / siso)


@runner("hmbtr_control")
def run_control(
    example_dir: Path,
    *,
    siso: str = ".",
    modal: str = "../hmbtr_modal",
    rotor: str = "rotor.toml",
    force_station: str = "AMB_NDE",
    speeds_hz=(1.0, 250.0, 1000),
) -> dict:
    """SISO PID vs modal design: sensitivity, compliance, unbalance response and actuator load (Sect. 4.5.2).

    ``speeds_hz = [start, stop, count]`` [Hz]; the first bending frequency is added to the speeds.
    Reductions are ``100 (1 - modal / siso)`` [%].
    """
    example_dir = Path(example_dir)
    bending = _first_bending_hz(example_dir, rotor)
    a, b, n = speeds_hz
    speeds = np.unique(np.append(np.linspace(a, b, int(n)), bending))
    designs = {
        name: _design(
            system_loop(example_dir / path), force_station=force_station, speeds_hz=speeds, bending_hz=bending
        )
        for name, path in (("siso", siso), ("modal", modal))
    }
    s, m = designs["siso"], designs["modal"]
    reduction = {}
    for st in STATIONS:
        reduction[f"compliance_peak_{st}"] = _reduction_pct(
            s["compliance_peak_um_per_n"][st], m["compliance_peak_um_per_n"][st]
        )
        reduction[f"unbalance_first_bending_{st}"] = _reduction_pct(
            s["unbalance"]["at_first_bending_um"][st], m["unbalance"]["at_first_bending_um"][st]
        )
        reduction[f"unbalance_near_first_bending_{st}"] = _reduction_pct(
            s["unbalance"]["max_near_first_bending_um"][st], m["unbalance"]["max_near_first_bending_um"][st]
        )
    ratio_de = m["compliance_peak_um_per_n"]["AMB_DE"] / s["compliance_peak_um_per_n"]["AMB_DE"]
    comp_at = {k: designs[k]["compliance_peak_frequency_hz"]["AMB_NDE"] for k in designs}
    unb_note = (
        f"at {bending:.1f} Hz; max within +-20 %: {reduction['unbalance_near_first_bending_AMB_NDE']:.0f} % (NDE), "
        f"{reduction['unbalance_near_first_bending_AMB_DE']:.0f} % (DE)"
    )
    comp_note = (
        f"force at {force_station} (no test-article station in Appendix B); "
        f"DE: {reduction['compliance_peak_AMB_DE']:.0f} %; NDE peaks at {comp_at['siso']:.3g} Hz (SISO), "
        f"{comp_at['modal']:.3g} Hz (modal)"
    )
    return {
        **designs,
        "first_bending_hz": bending,
        "force_station": force_station,
        "reduction_pct": reduction,
        "compliance_de_modal_greater": "yes" if ratio_de > 1 else "no",
        "notes": {
            "reduction_pct.unbalance_first_bending_AMB_NDE": unb_note,
            "reduction_pct.compliance_peak_AMB_NDE": comp_note,
            "siso.sensitivity.peak_max": s["sensitivity"]["summary"],
            "modal.sensitivity.peak_max": m["sensitivity"]["summary"],
            "siso.unbalance.peak_um.AMB_NDE": f"at {s['unbalance']['peak_speed_hz']['AMB_NDE']:.1f} Hz",
            "modal.unbalance.peak_um.AMB_NDE": f"at {m['unbalance']['peak_speed_hz']['AMB_NDE']:.1f} Hz",
        },
    }


@runner("hmbtr_sensitivity")
def run_sensitivity(example_dir: Path, *, system: str = ".", **variant) -> dict:
    """Peak sensitivity of one design variant of the co-simulated loop (``gains``, ``notch``, ``add_notch``,
    ``remove_notch``, ``overrides``: module docstring). An unstable variant reports its spectral radius and
    ``zone = "unstable"``; the row notes carry the per-channel peaks or the unstable pole."""
    path = Path(example_dir) / system
    ov = variant_overrides(path, **variant)
    out = _sensitivity(system_loop(path, overrides=ov))
    note = out["summary"]
    if variant.get("gains"):
        out["k_i"], out["k_x"] = ov["amplifier.current_gain"], ov["amplifier.position_stiffness"]
        note = f"k_i {out['k_i']:.4g} N/A, k_x {out['k_x']:.4g} N/m; {note}"
    out["notes"] = {k: note for k in ("peak_max", "zone", "spectral_radius")}
    return out


@runner("hmbtr_reference")
def run_reference(example_dir: Path, *, system: str = ".", points: int = 3000, **variant) -> dict:
    """Stability and peak input sensitivity of a design variant on the exact sampled-data reference
    (:func:`orchestrator.reference.timing_study.evaluate`: ADC at the sample, command held from the sample
    plus the computation delay, continuous rotor and amplifier, no communication step). ``points``: linear
    grid to the controller's Nyquist frequency before the peaks are refined."""
    from orchestrator.master import load_system
    from orchestrator.reference.timing_study import evaluate

    path = Path(example_dir) / system
    with load_system(path, overrides=variant_overrides(path, **variant)) as s:
        r = evaluate(s, system, points=points)
    out = {"spectral_radius": r.spectral_radius, "stable": r.stable, "least_damped_hz": r.least_damped_hz,
           "least_damped_zeta": r.least_damped_zeta}
    pole = f"least damped pole {r.least_damped_hz:.0f} Hz at damping {r.least_damped_zeta:+.4f}"
    if not r.stable:
        note = f"unstable: spectral radius {r.spectral_radius:.5f}; {pole}"
        return {**out, "peak_max": None, "zone": "unstable", "notes": {"peak_max": note, "spectral_radius": note}}
    k = int(np.argmax(r.peaks))
    peaks = " / ".join(f"{p:.3g} at {f:.0f} Hz" for p, f in zip(r.peaks, r.peak_hz, strict=True))
    note = f"DE / NDE {peaks}; zones {'/'.join(r.zones)}; {pole}"
    return {**out, "peak": list(r.peaks), "peak_max": float(r.peaks[k]), "zone": r.zones[k],
            "notes": {"peak_max": note, "spectral_radius": note}}


# ------------------------------------------------------------------------------ continuous-time evidence
def _continuous_plant(rotor_model, *, k_i, k_x, k_a, bandwidth_hz, k_s):
    """Control volts [DE, NDE] -> sensor volts, continuous and delay-free: first-order amplifier, actuator
    ``F = k_i i_c - k_x x_AMB`` closed around the rotor (negative stiffness inside the plant)."""
    import control

    A, B, C = rotor_model.A(0.0), np.asarray(rotor_model.B), np.asarray(rotor_model.C)
    rows = [rotor_model.outputs.index(f"{s}.x") for s in ("sensor_DE", "sensor_NDE", "AMB_DE", "AMB_NDE")]
    cols = [rotor_model.inputs.index(f"{s}.Fx") for s in STATIONS]
    Cs, Ca, Bf = C[rows[:2]], C[rows[2:]], B[:, cols]
    n, wa = A.shape[0], 2 * np.pi * bandwidth_hz
    # States [rotor; i_c]: x' = (A - k_x Bf Ca) x + k_i Bf i_c, i_c' = wa (k_a u - i_c), v = k_s Cs x.
    Ap = np.block([[A - k_x * Bf @ Ca, k_i * Bf], [np.zeros((2, n)), -wa * np.eye(2)]])
    Bp = np.vstack([np.zeros((n, 2)), wa * k_a * np.eye(2)])
    Cp = np.hstack([k_s * Cs, np.zeros((2, 2))])
    return control.ss(Ap, Bp, Cp, np.zeros((2, 2)))


def _closed_loop_poles(P, K) -> np.ndarray:
    """Poles of ``u = -K v``, ``v = P u`` (P strictly proper), assembled explicitly."""
    Ap, Bp, Cp = (np.asarray(m, float) for m in (P.A, P.B, P.C))
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    A = np.block([[Ap - Bp @ Dk @ Cp, -Bp @ Ck], [Bk @ Cp, Ak]])
    return np.linalg.eigvals(A)


def _continuous_law(law: dict, *, k_s: float, sample_period: float):
    """The restoring law (sensor volts -> control volts, ``u = -K v``) before discretization."""
    import control

    from fmus.controller.blocks import chain_continuous
    from fmus.controller.modal import compensation_gain, transformation

    if law["kind"] == "siso":
        per = law.get("channel_blocks", {})
        chains = [per.get(str(c), law.get("blocks", [])) for c in law["channels"]]
        return control.append(*[control.ss(chain_continuous(ch, sample_period)) for ch in chains])
    T, Ts = transformation(*law["amb_distances"]), transformation(*law["sensor_distances"])
    gm = control.append(
        control.ss(chain_continuous(law.get("translation", []), sample_period)),
        control.ss(chain_continuous(law.get("tilt", []), sample_period)),
    )
    Ti, Tsi = np.linalg.inv(T).T, np.linalg.inv(Ts)
    D = Ti @ np.asarray(gm.D) @ Tsi
    comp = law.get("kx_compensation")
    if comp:
        D = D - compensation_gain(comp["k_x"], comp["k_a"], comp["k_i"], k_s, T, Ts)
    return control.ss(gm.A, np.asarray(gm.B) @ Tsi, Ti @ np.asarray(gm.C), D)


def _continuous_frf(sys, frequency_hz):
    """``C (sI - A)^-1 B + D`` at ``s = j 2 pi f`` (n_f, p, m), one batched solve."""
    A, B, C, D = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    s = 2j * np.pi * np.asarray(frequency_hz)
    X = np.linalg.solve(
        s[:, None, None] * np.eye(A.shape[0]) - A, np.broadcast_to(B.astype(complex), (len(s), *B.shape))
    )
    return C @ X + D


def continuous_sensitivity(
    example_dir: Path, *, system: str = ".", rotor: str = "rotor.toml", frequency_hz=None, **variant
):
    """``(frequency_hz, S (n_f, 2, 2), closed-loop poles [rad/s])`` of a design analysed as a continuous,
    delay-free loop: the law, amplifier gains and sensor gain of the system's analytic loop and the rotor
    model its FMU is built from, without sampling, ZOH or coupling delay. Input sensitivity
    ``(I + K P)^-1``; default grid as the discrete analysis (to the controller's Nyquist frequency).
    ``variant``: a design variant (module docstring)."""
    from fmus.rotor import load_linear_model
    from orchestrator.analysis.loop import frequency_grid

    example_dir = Path(example_dir)
    loop = _variant_loop(example_dir, system, **variant)
    ctl, amp = loop.component(_law_component(loop)).parameters, loop.component("amplifier").parameters
    law = json.loads(ctl["law"])
    k_s = float(ctl["sensor_gain"])
    P = _continuous_plant(
        load_linear_model(example_dir / rotor),
        k_i=float(amp["current_gain"]),
        k_x=float(amp["position_stiffness"]),
        k_a=float(amp["amplifier_gain"]),
        bandwidth_hz=float(amp["bandwidth_hz"]),
        k_s=k_s,
    )
    K = _continuous_law(law, k_s=k_s, sample_period=float(ctl["sample_period"]))
    f = frequency_grid(0.5 / float(ctl["sample_period"])) if frequency_hz is None else np.asarray(frequency_hz)
    L = _continuous_frf(K, f) @ _continuous_frf(P, f)
    return f, np.linalg.inv(np.eye(2)[None] + L), _closed_loop_poles(P, K)


@runner("hmbtr_continuous")
def run_continuous(example_dir: Path, *, system: str = ".", rotor: str = "rotor.toml", **variant) -> dict:
    """Stability and peak sensitivity of :func:`continuous_sensitivity` (evidence for the thesis' numbers,
    which behave like a continuous, delay-free design model; not the co-simulated loop)."""
    from orchestrator.iso14839 import sensitivity_report

    f, S, poles = continuous_sensitivity(example_dir, system=system, rotor=rotor, **variant)
    worst = poles[np.argmax(poles.real)]
    out = {"max_pole_real": float(worst.real), "stable": "stable" if worst.real < 0 else "unstable"}
    if worst.real >= 0:
        note = f"unstable: pole {worst.real:+.1f} {worst.imag:+.0f}j rad/s"
        return {**out, "peak_max": None, "peak": None, "notes": {"peak_max": note}}
    r = sensitivity_report(f, S, ["exc_DE_x", "exc_NDE_x"])
    return {
        **out,
        "peak": r.peak.tolist(),
        "peak_max": float(r.peak.max()),
        "peak_frequency_hz": r.peak_frequency_hz.tolist(),
        "zone": r.zone,
        "notes": {"peak_max": _peak_note(r.channels, r.peak, r.peak_frequency_hz, r.zone)},
    }
