"""System identification in co-simulation on examples/hmbtr agrees with the analytic closed loop.

Criterion of issue 4: within 0.5 dB and 3 degrees wherever coherence > 0.95, 5 Hz .. 1 kHz. Linear regime
(linear force law, bidirectional coil currents, ideal converters), Gauss-Seidel at the experiments' step
(the SSD's declared step, half the controller period).
"""

import dataclasses

import numpy as np

from orchestrator.experiments import load_experiment, run_experiment
from orchestrator.frf import compare_frf, model_frf
from orchestrator.linear_providers import loop_from_system
from orchestrator.master import SystemSimulator, load_system

LINEAR = (("amplifier.coil_current_min", -3.75), ("amplifier.force_law", "linear"),
          ("controller.quantization", False))


def _identified_vs_model(examples, experiment, step_size=None, **changes):
    exp = load_experiment(examples / "hmbtr" / "experiments" / experiment)
    if step_size is not None:
        exp = dataclasses.replace(exp, step_size=step_size)
    if changes:
        exp = dataclasses.replace(exp, settings=dataclasses.replace(exp.settings, **changes))
    sim = SystemSimulator(str(examples / "hmbtr"), overrides=LINEAR, algorithm="gauss_seidel")
    est = run_experiment(exp, sim, scheduler="serial", progress=False)
    system = load_system(examples / "hmbtr", overrides=dict(LINEAR))
    ss = loop_from_system(system, step_size=exp.step_size, algorithm="gauss_seidel").state_space()
    system.close()
    model = model_frf(ss, est.frequency_hz, inputs=list(ss.input_labels), outputs=list(ss.output_labels))
    return est, compare_frf(est, model, coherence_min=0.95)


def test_stepped_sine_matches_analytic_closed_loop(built_examples):
    f = np.geomspace(5.0, 1000.0, 9)
    est, cmp = _identified_vs_model(built_examples, "stepped_sine.toml", frequencies_hz=f)
    assert cmp.coherent_share > 0.9
    assert cmp.within(db=0.5, deg=3.0), (cmp.max_error_db, cmp.max_error_deg)


def test_multisine_matches_analytic_closed_loop(built_examples):
    est, cmp = _identified_vs_model(built_examples, "multisine.toml")
    assert est.frequency_hz.min() <= 5.0 + 1e-9 and est.frequency_hz.max() >= 990.0
    assert cmp.coherent_share > 0.9
    assert cmp.within(db=0.5, deg=3.0), (cmp.max_error_db, cmp.max_error_deg)


def test_plant_recovered_from_closed_loop_multisine_matches_open_loop_model(built_examples):
    """G = (I - T_ye K)^-1 T_ye from the co-simulated closed-loop multisine and the controller's FRF
    equals the analytic loop without the controller (rotor + amplifier + sensor gain), 0.5 dB / 3 deg."""
    from orchestrator.frf import FrfEstimate, plant_from_closed_loop
    from orchestrator.open_loop import controller_frf, plant_loop

    # At the controller period (h = Ts) the controller is time-invariant at the macro step and has an FRF
    # of its own; at Ts/N it is N-periodic and the loop does not split into two LTI blocks.
    h = 2e-4
    est, _ = _identified_vs_model(built_examples, "multisine.toml", step_size=h)
    system = load_system(built_examples / "hmbtr", overrides=dict(LINEAR))
    spec = loop_from_system(system, step_size=h, algorithm="gauss_seidel")
    system.close()
    ks = float(spec.component("controller").parameters["sensor_gain"])
    K = controller_frf(spec, "controller", est.frequency_hz, inputs=["ch_1.y", "ch_2.y"],
                       outputs=["ch_1.u", "ch_2.u"], input_scale=ks)      # sensor volts -> command volts
    T = est.H[:, [est.outputs.index("y_DE_x"), est.outputs.index("y_NDE_x")]][
        :, :, [est.inputs.index("exc_DE_x"), est.inputs.index("exc_NDE_x")]]
    G = plant_from_closed_loop(T, -K)   # our law carries its restoring sign: u = K y + e
    # In the loop the controller (stepped first) hands the amplifier, for the step from t_k, the command it
    # computed from y(t_k); plant_loop's command inputs are Gauss-Seidel system inputs, handed for that step
    # at their t_{k+1} value. The loop's plant is therefore plant_loop's one step later: z G.
    G = G * np.exp(2j * np.pi * est.frequency_hz * h)[:, None, None]
    recovered = FrfEstimate(est.frequency_hz, G, est.coherence, ("exc_DE_x", "exc_NDE_x"),
                            ("y_DE_x", "y_NDE_x"), kind="recovered")
    plant = plant_loop(spec, "controller", commands={"exc_DE_x": "ch_1.u", "exc_NDE_x": "ch_2.u"},
                       measurements={"y_DE_x": ("ch_1.y", ks), "y_NDE_x": ("ch_2.y", ks)}).state_space()
    model = model_frf(plant, est.frequency_hz, inputs=list(plant.input_labels),
                      outputs=list(plant.output_labels))
    cmp = compare_frf(recovered, model, coherence_min=0.95)
    assert cmp.coherent_share > 0.9
    assert cmp.within(db=0.5, deg=3.0), (cmp.max_error_db, cmp.max_error_deg)


def test_impact_hammer_compliance_matches_analytic_closed_loop(built_examples):
    """Half-sine hits at the NDE bearing station through the rotor FMU's external-force input."""
    est, cmp = _identified_vs_model(built_examples, "impact.toml")
    band = (est.frequency_hz >= 5.0) & (est.frequency_hz <= 1000.0)
    assert cmp.mask[band].mean() > 0.9
    assert cmp.within(db=0.5, deg=3.0), (cmp.max_error_db, cmp.max_error_deg)


def test_runup_with_standard_unbalance_follows_the_analytic_unbalance_response(built_examples):
    """0.03 oz in at the NDE bearing station, 10 -> 200 Hz in 20 s: the tracked 1X response equals
    m e Omega^2 times the analytic loop's compliance (F_NDE_x -> y) away from the first bending mode, where a
    run-up (not a steady state) lags."""
    from orchestrator.linear_system import frequency_response

    exp = load_experiment(built_examples / "hmbtr" / "experiments" / "runup.toml")
    sim = SystemSimulator(str(built_examples / "hmbtr"), overrides=LINEAR, algorithm="gauss_seidel")
    resp = run_experiment(exp, sim, scheduler="serial", progress=False)
    system = load_system(built_examples / "hmbtr", overrides=dict(LINEAR))
    ss = loop_from_system(system, step_size=exp.step_size, algorithm="gauss_seidel").state_space()
    system.close()
    f = resp.speed_hz
    H = frequency_response(ss, f)[:, :, list(ss.input_labels).index("F_NDE_x")]
    me = 0.03 * 0.0283495 * 0.0254  # oz in -> kg m
    model = np.abs(H) * me * (2 * np.pi * f)[:, None] ** 2
    away = (np.abs(f - 111.4) > 20.0) & (f > 20.0)
    for i, out in enumerate(resp.outputs):
        k = list(ss.output_labels).index(out)
        np.testing.assert_allclose(resp.amplitude_m[away, i], model[away, k], rtol=0.05)
