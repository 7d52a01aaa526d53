"""The reference's viscoelastic support: the SSP parameter values reach the generalized Maxwell model.

Closed form at the reference temperature (shift factor 1): the force on the stator per relative radial
displacement is ``-g_r (E0 + sum_n E_n j w tau_n / (1 + j w tau_n))``, with the Prony terms read here
straight from the example's .ssv values and ``g_r`` the ring's radial factor.
"""

import numpy as np

from fmus.support.ring import RingGeometry
from orchestrator.master import load_system
from orchestrator.reference.from_system import _description, _input_starts, _parameters, _support_block


def test_support_block_is_the_prony_stiffness_of_the_ssv_values(built_examples):
    with load_system(built_examples / "pmb_viscoelastic") as system:
        comp = system.structure.component("upper_ring")
        _, ins, outs, starts = _description(comp.source)
        params = _parameters(comp, system.structure, starts)
        block = _support_block("upper_ring", params, ins, outs, _input_starts(comp.source))
    p = {k: float(v) for k, v in params.items() if k.startswith(("modulus_", "relaxation_time_", "equilibrium",
                                                                  "outer", "inner", "height", "reference_t",
                                                                  "temperature"))}
    assert p["temperature"] == p["reference_temperature"]
    terms = [(p[f"modulus_{i}"], p[f"relaxation_time_{i}"]) for i in range(1, 17) if p.get(f"modulus_{i}", 0) > 0]
    assert len(terms) >= 5
    g_r = RingGeometry(p["outer_diameter"], p["inner_diameter"], p["height"]).radial_factor
    f = np.array([0.1, 3.0, 100.0, 2000.0, 5e4])
    w = 2 * np.pi * f
    expected = -g_r * (p["equilibrium_modulus"] + sum(e * 1j * w * t / (1 + 1j * w * t) for e, t in terms))
    A, B, C, D = block.A, block.B, block.C, block.D
    jx, iF = block.inputs.index("x"), block.outputs.index("Fx")
    got = np.array([C[iF] @ np.linalg.solve(1j * wk * np.eye(len(A)) - A, B[:, jx]) + D[iF, jx] for wk in w])
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    # the velocity inputs do not enter; x does not drive the y force
    assert not np.any(B[:, block.inputs.index("vx")]) and not np.any(D[block.outputs.index("Fy"), jx])
