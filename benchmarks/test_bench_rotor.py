"""Speed of the FE rotor against ROSS on the same 100-element rotor.

Cases: assemble + modes at one speed; a 100-speed Campbell diagram (12 modes). The ROSS times are taken
in the same run; the ratio is printed and stored in ``benchmark.extra_info``.
"""

import time

import numpy as np
import pytest

from fmus.rotor._threads import single_thread_blas
from fmus.rotor.assembly import ShaftElements, assemble
from fmus.rotor.campbell import campbell
from fmus.rotor.elements import Disk, bearing
from fmus.rotor.modal import modes

rs = pytest.importorskip("ross")

N_EL, L, D, E, G, RHO = 100, 2.0, 0.06, 211e9, 81.2e9, 7810.0
SPEEDS = np.linspace(0, 10000, 100) * np.pi / 30
DISKS = [(30, 0.3, 0.05), (70, 0.3, 0.05)]
BEARINGS = [(5, 1e8, 1e3), (95, 1e8, 1e3)]


def ours():
    n = N_EL
    sh = ShaftElements(
        np.full(n, L / n),
        np.full(n, D),
        np.zeros(n),
        np.full(n, E),
        np.full(n, G),
        np.full(n, RHO),
        np.full(n, E / (2 * G) - 1),
        np.full(n, D),
    )
    return assemble(
        sh,
        disks=[
            Disk.from_geometry(nd, outer_d=od, inner_d=D, thickness=w, density=RHO) for nd, od, w in DISKS
        ],
        connections=[bearing(nd, kxx=k, kyy=k, cxx=c, cyy=c) for nd, k, c in BEARINGS],
    )


def ross_rotor():
    steel = rs.Material(name="bench_steel", rho=RHO, E=E, G_s=G)
    return rs.Rotor(
        [rs.ShaftElement(L=L / N_EL, idl=0.0, odl=D, material=steel) for _ in range(N_EL)],
        [rs.DiskElement.from_geometry(n=nd, material=steel, width=w, i_d=D, o_d=od) for nd, od, w in DISKS],
        [rs.BearingElement(n=nd, kxx=k, cxx=c) for nd, k, c in BEARINGS],
    )


def _time(fn, repeat=1):
    t = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t) / repeat


def test_bench_assemble_and_modes(benchmark):
    res = benchmark(lambda: modes(ours(), 3000 * np.pi / 30))
    t_ours = _time(lambda: modes(ours(), 3000 * np.pi / 30), repeat=3)

    # ROSS caches results per rotor object: build a fresh rotor inside every timed call (assembly is
    # timed on our side too).
    def ross_once():
        ross_rotor().run_modal(speed=3000 * np.pi / 30, num_modes=24)

    t_default = _time(ross_once)
    with single_thread_blas():
        t_single = _time(ross_once)
    t_ross = min(t_default, t_single)  # compare with ROSS at its best thread setting
    ratio = t_ross / t_ours  # own timer: works with --benchmark-disable too
    benchmark.extra_info.update(ross_s=t_ross, speedup=ratio)
    print(
        f"\nassemble+modes: ours {t_ours * 1e3:.1f} ms, ROSS run_modal {t_default * 1e3:.1f} ms "
        f"(1 BLAS thread: {t_single * 1e3:.1f} ms), ratio {ratio:.1f}x"
    )
    assert res.frequency_hz.size > 10
    t_fast = _time(lambda: modes(ours(), 3000 * np.pi / 30, n_modes=12), repeat=3)
    print(f"assemble+lowest 12 modes (Ritz basis): ours {t_fast * 1e3:.1f} ms, ratio {t_ross / t_fast:.1f}x")
    benchmark.extra_info.update(ritz_s=t_fast, ritz_speedup=t_ross / t_fast)


def test_bench_campbell_100_speeds(benchmark):
    m = ours()
    res = benchmark.pedantic(lambda: campbell(m, SPEEDS, n_modes=12), rounds=3, iterations=1)
    t_ours = _time(lambda: campbell(m, SPEEDS, n_modes=12))
    # ROSS with its default BLAS threading is very slow on a loaded 2-core machine (236 s measured for
    # 100 speeds); time it on 10 speeds (x 10) and the full 100 speeds with one BLAS thread, and compare
    # with the faster of the two. Fresh rotor objects: ROSS caches modal results per rotor.
    r10, r100 = ross_rotor(), ross_rotor()
    t_default = 10 * _time(lambda: r10.run_campbell(SPEEDS[::10], frequencies=12))
    with single_thread_blas():
        t_single = _time(lambda: r100.run_campbell(SPEEDS, frequencies=12))
    r = r100
    t_ross = min(t_default, t_single)
    ratio = t_ross / t_ours  # own timer: works with --benchmark-disable too
    benchmark.extra_info.update(ross_s=t_ross, speedup=ratio)
    print(
        f"\ncampbell 100 speeds: ours {t_ours:.3f} s, ROSS {t_default:.3f} s (10 speeds x 10), "
        f"{t_single:.3f} s with 1 BLAS thread; ratio {ratio:.1f}x"
    )
    # same physics: first forward/backward pair at the top speed agrees with ROSS within 0.5 %
    ross_wd = np.sort(r.run_modal(speed=SPEEDS[-1], num_modes=24).wd / (2 * np.pi))
    ross_wd = ross_wd[ross_wd > 1.0]
    np.testing.assert_allclose(res.frequency_hz[-1, :2], ross_wd[:2], rtol=5e-3)
