"""Seed-reproduction runner of the HMBTR closed loop with the FE rotor: ``hmbtr_fe_compliance``.

examples/hmbtr_fe is examples/hmbtr with the FE rotor (Table 13 shaft, free-free, laminated stacks at their
full section; its rotor.toml header) in place of the Appendix B modal model, and a force input and a
displacement output at the test article, where the thesis measured the compliance. The runner reports the
analytic loop's stability under the system's own coupling (Gauss-Seidel, h = Ts/4, the faithful
sampled-data timing) and, when stable, the closed-loop compliance at the test article beside the Appendix B
model's compliance at AMB_NDE (its nearest force station, orchestrator/runners/hmbtr.py).

The runner works on a temporary copy of the example: FMUs already in its resources/ are used, missing ones
built natively. ``third_mode_damping`` (a variant, never the example's file): the FE rotor's
stiffness-proportional damping scaled so that its third bending mode has this damping ratio, the rotor FMU
rebuilt (native) in the copy.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError
from orchestrator.runners import runner

FE_STATIONS = ("test_article", "AMB_NDE", "AMB_DE")


def _third_bending(rotor_toml: Path):
    """(frequency [Hz], damping ratio) of the third flexible lateral mode of the FE rotor at standstill."""
    from fmus.rotor import load_rotor, modes
    from fmus.rotor.definition import RotorDefinition

    d = load_rotor(rotor_toml)
    if not isinstance(d, RotorDefinition):
        raise DefinitionError(rotor_toml, "kind", "hmbtr_fe_compliance needs an FE rotor file")
    res = modes(d.model(), 0.0)
    f, z = res.frequency_hz, res.damping_ratio
    keep = [0]
    for i in range(1, f.size):  # the two planes of a repeated root count once
        if abs(f[i] - f[keep[-1]]) > 1e-6 * f[i]:
            keep.append(i)
    return float(f[keep[2]]), float(z[keep[2]])


def _ready_copy(example_dir: Path, tmp: Path) -> Path:
    """A copy of the example with every FMU its SSD references in resources/: those already built are
    copied, missing ones built natively (the rotor from the example's rotor.toml)."""
    from fmus.build import build_any
    from orchestrator.examples import referenced_fmus

    copy = tmp / example_dir.name
    shutil.copytree(example_dir, copy)
    (copy / "resources").mkdir(exist_ok=True)
    for name in referenced_fmus(copy):
        if not (copy / "resources" / f"{name}.fmu").is_file():
            kw = {"rotor_definition": copy / "rotor.toml", "name": name} if name.endswith("_rotor") else {}
            built = build_any("rotor" if name.endswith("_rotor") else name, tmp / "build", native=True, **kw)
            shutil.copy2(built, copy / "resources" / built.name)
    return copy


def _variant(example_dir: Path, tmp: Path, zeta: float) -> Path:
    """A copy of the example whose rotor FMU has the third bending mode at damping ratio ``zeta``."""
    import tomllib

    import tomli_w

    from fmus.build import build_any

    if not 0 < zeta < 0.2:
        raise DefinitionError(example_dir / "reproduce.toml", "args.third_mode_damping",
                              f"must be in (0, 0.2), got {zeta!r}")
    rotor = example_dir / "rotor.toml"
    _, z0 = _third_bending(rotor)
    data = tomllib.loads(rotor.read_text())
    for sec in data["shaft"]:
        if not sec.get("damping_beta"):
            raise DefinitionError(rotor, "shaft.damping_beta", "the variant scales every section's damping_beta")
        sec["damping_beta"] = sec["damping_beta"] * zeta / z0  # zeta of a mode is proportional to beta
    copy = _ready_copy(example_dir, tmp)
    (copy / "rotor.toml").write_text(tomli_w.dumps(data))
    built = build_any("rotor", tmp / "variant", native=True, rotor_definition=copy / "rotor.toml",
                      name="hmbtr_fe_rotor")
    shutil.copy2(built, copy / "resources" / built.name)
    return copy


def _stability(loop) -> dict:
    from orchestrator.analysis.loop import dominant_pole

    rho, f = dominant_pole(loop)
    return {"spectral_radius_per_step": rho, "dominant_pole_hz": f, "stable": bool(rho < 1.0),
            "stable_answer": "yes" if rho < 1.0 else "no",
            # continuous-time equivalent damping ratio of the dominant pole (negative: growing)
            "dominant_pole_damping": float(-np.log(rho) / loop.step_size / np.hypot(
                np.log(rho) / loop.step_size, 2 * np.pi * f)) if f > 0 else None}


@runner("hmbtr_fe_compliance")
def run_hmbtr_fe(example_dir: Path, *, appendix_b: str = "../hmbtr", third_mode_damping: float | None = None) -> dict:
    """Stability and compliance of the FE-rotor HMBTR loop; Appendix B's compliance at AMB_NDE beside it.

    Returns
    -------
    dict
        ``third_bending_hz``, ``third_bending_damping`` (of the rotor used), ``fe`` (stability: spectral
        radius per step, dominant pole [Hz], its equivalent damping ratio; when stable ``compliance_peak_um_per_n``
        and ``compliance_peak_frequency_hz`` per output station for the force at the test article and at
        AMB_NDE), ``appendix_b`` (the same at AMB_NDE, force at AMB_NDE).
    """
    from orchestrator.analysis.compliance import analytic_compliance
    from orchestrator.analysis.loop import system_loop

    example_dir = Path(example_dir)
    with tempfile.TemporaryDirectory(prefix="hmbtr_fe_") as tmp:
        system = (_ready_copy(example_dir, Path(tmp)) if third_mode_damping is None
                  else _variant(example_dir, Path(tmp), float(third_mode_damping)))
        f3, z3 = _third_bending(system / "rotor.toml")
        loop = system_loop(system)
        fe = _stability(loop)
        if fe["stable"]:
            disp = {s: ("rotor", f"{s}.x") for s in FE_STATIONS}
            for force in ("test_article", "AMB_NDE"):
                c = analytic_compliance(loop, force_input=("rotor", f"{force}.Fx"), displacement_outputs=disp)
                fe[f"force_{force}"] = {
                    "compliance_peak_um_per_n": {s: 1e6 * float(p) for s, p in zip(FE_STATIONS, c.peak, strict=True)},
                    "compliance_peak_frequency_hz": {s: float(f) for s, f in
                                                     zip(FE_STATIONS, c.peak_frequency_hz, strict=True)},
                }
    ab_loop = system_loop(example_dir / appendix_b)
    ab = _stability(ab_loop)
    if ab["stable"]:
        c = analytic_compliance(ab_loop, force_input=("rotor", "AMB_NDE.Fx"),
                                displacement_outputs={"AMB_NDE": ("rotor", "AMB_NDE.x")})
        ab["compliance_peak_um_per_n"] = 1e6 * float(c.peak[0])
        ab["compliance_peak_frequency_hz"] = float(c.peak_frequency_hz[0])
    return {"third_bending_hz": f3, "third_bending_damping": z3, "fe": fe, "appendix_b": ab}
