"""``rotorcosim demo`` — the flagship demo: the HMBTR rig from rotor model to closed-loop identification.

1. Campbell diagram of the finite-element HMBTR rotor (thesis Tables 13 and 2) with its critical speeds.
2. Build the subsystem FMUs (native C where a kind has one) and install them into the examples.
3. Co-simulate the levitation transient of the HMBTR closed loop (rotor, amplifiers, 5 kHz PID controller).
4. Identify the closed-loop FRF matrix by multisine in co-simulation, beside the analytic loop model.

Everything lands in ``--out`` (PNG plots, CSV, JSON) and the summary says where.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def register(sub):
    p = sub.add_parser("demo", help="flagship demo: HMBTR rotor analysis, FMUs, closed loop, identification")
    p.add_argument("--out", default="build/demo", help="output folder (default build/demo)")
    p.add_argument("--examples", default=str(ROOT / "examples"), help="examples folder")
    p.set_defaults(func=run)
    return p


def _step(log, text):
    log.append(text)
    print(f"[demo] {text}", file=sys.stderr, flush=True)  # progress; stdout stays the result (--json)


def run(args) -> dict:
    import numpy as np

    from fmus.build import build_all
    from fmus.rotor import campbell
    from fmus.rotor.plot import plot_campbell
    from orchestrator.examples import install_fmus
    from orchestrator.experiments import load_experiment
    from orchestrator.experiments.identify import identify
    from orchestrator.frf import model_frf
    from orchestrator.linear_providers import loop_from_system
    from orchestrator.master import SystemSimulator, load_system, simulate
    from orchestrator.plot_frf import plot_frf
    from orchestrator.plot_results import plot_result

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    examples = Path(args.examples)
    hmbtr = examples / "hmbtr"
    log: list[str] = []
    t0 = time.perf_counter()

    _step(log, "1/4 Campbell diagram of the FE rotor (examples/hmbtr/rotor_fe.toml), 0-20000 rpm")
    res = campbell(str(hmbtr / "rotor_fe.toml"), np.linspace(0, 20000, 41) * 2 * np.pi / 60)
    plot_campbell(res, out / "campbell.png", title="HMBTR FE rotor (Tables 13 + 2)")
    crit = [round(float(c)) for c in res.critical_speeds_rpm]

    _step(log, "2/4 building the FMUs (native C where a kind has one) and installing them into the examples")
    built = build_all(out / "fmus", native=True)
    install_fmus(out / "fmus", examples, native=True)

    sim = SystemSimulator(str(hmbtr), algorithm="gauss_seidel")
    h = sim.step_size  # the SSD's declared step: controller period / 4 (docs/master.md)
    _step(log, f"3/4 co-simulating the levitation transient (Gauss-Seidel, {1e6 * h:g} us, 0.5 s)")
    system = load_system(hmbtr, parameter_set="levitation")
    try:
        r = simulate(system, stop_time=0.5, step_size=h, algorithm="gauss_seidel",
                     result_file=str(out / "levitation.csv"))
    finally:
        system.close()
    plot_result(r, out / "levitation.png")
    final_um = [float(abs(r[n][-1]) / 8000.0 * 1e6) for n in ("y_DE_x", "y_NDE_x")]

    _step(log, "4/4 closed-loop multisine identification (2 x 2 FRF matrix) vs the analytic loop")
    exp = load_experiment(hmbtr / "experiments" / "multisine.toml")
    est, dataset = identify(exp, sim, out / "multisine_dataset", scheduler="serial", progress=True)
    system = load_system(hmbtr)
    try:
        ss = loop_from_system(system, step_size=exp.step_size, algorithm="gauss_seidel").state_space()
    finally:
        system.close()
    model = model_frf(ss, est.frequency_hz, inputs=list(ss.input_labels), outputs=list(ss.output_labels))
    plot_frf(est, out / "bode.png", model=model, title="HMBTR closed loop: co-simulated multisine vs analytic")

    summary = {
        "critical_speeds_rpm": crit,
        "fmus": [str(p) for p in built],
        "levitation_final_offset_um": final_um,
        "dataset": str(dataset),
        "plots": [str(out / n) for n in ("campbell.png", "levitation.png", "bode.png")],
        "wall_time_s": time.perf_counter() - t0,
    }
    (out / "demo.json").write_text(json.dumps(summary, indent=2))
    summary["summary"] = "\n".join(log + [
        f"critical speeds of the FE rotor: {crit} rpm",
        f"levitated: final offsets {final_um[0]:.2f} / {final_um[1]:.2f} um (DE / NDE)",
        f"plots: {', '.join(summary['plots'])}",
        f"done in {summary['wall_time_s']:.0f} s; results in {out}",
    ])
    return summary
