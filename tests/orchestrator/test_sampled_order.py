"""Gauss-Seidel order with sampled-data components (stepped first) and an explicit SSD order."""

import pytest
from _ssp_helpers import GAIN_IO, component, connection, connector, write_ssd
from numpy.testing import assert_array_equal

from orchestrator.errors import SspError
from orchestrator.master import execution_order, is_sampled, load_system, simulate

H = 0.125
STEP = '<rc:Step size="0.125"/>'


def _chain(tmp_path, fmus, *, sampled_acc=None, order=None):
    acc = component("acc", fmus["Accumulator"], GAIN_IO)
    if sampled_acc is not None:
        acc = acc.replace("</ssd:Component>", '<ssd:Annotations><ssc:Annotation type="org.rotorcosim.step">'
                          f'<rc:Step sampled="{sampled_acc}"/></ssc:Annotation></ssd:Annotations></ssd:Component>')
    path = write_ssd(tmp_path, [
        acc, component("g", fmus["Gain"], GAIN_IO), component("src", fmus["Ramp"], [connector("y", "output")]),
    ], [connection("src.y", "g.u"), connection("g.y", "acc.u")], step=H, stop=1.0)
    if order is not None:
        text = path.read_text().replace('<rc:Step size="0.125"/>', f'<rc:Step size="0.125" order="{order}"/>')
        path.write_text(text)
    return path


def test_a_component_declared_sampled_in_the_ssd_steps_first(tmp_path, fmus):
    system = load_system(_chain(tmp_path / "s", fmus, sampled_acc="true"))
    assert is_sampled(system, "acc") and not is_sampled(system, "g")
    assert execution_order(system) == ("acc", "src", "g")
    plain = load_system(_chain(tmp_path / "p", fmus, sampled_acc="false"))
    assert execution_order(plain) == ("src", "g", "acc")


def test_sampled_first_means_the_inputs_of_the_step_start(tmp_path, fmus):
    """acc first: over [t_n, t_{n+1}] it integrates g's output of t_n (the upstream step not yet taken),
    i.e. the same trace as the Jacobi hand-over on that connection: acc.u(t_n) = g.y(t_n)."""
    system = load_system(_chain(tmp_path / "s", fmus, sampled_acc="true"))
    r = simulate(system, stop_time=1.0, step_size=H, algorithm="gauss_seidel", record=["g.y", "acc.u", "acc.y"])
    assert_array_equal(r["acc.u"], r["g.y"])  # row n: the values at t_n
    acc = [0.0]
    for u in r["g.y"][:-1]:
        acc.append(acc[-1] + H * u)
    assert_array_equal(r["acc.y"], acc)


def test_explicit_order_is_used_as_declared(tmp_path, fmus):
    system = load_system(_chain(tmp_path / "o", fmus, order="g acc src"))
    assert execution_order(system) == ("g", "acc", "src")


@pytest.mark.parametrize("order", ["g acc", "g acc src src", "g acc nope"])
def test_an_order_that_does_not_name_every_component_once_is_refused(tmp_path, fmus, order):
    path = _chain(tmp_path / "bad", fmus, order=order)
    with pytest.raises(SspError, match=r"SystemStructure\.ssd:\d+: order .* must name every component once"):
        load_system(path)


def test_a_bad_sampled_value_is_refused(tmp_path, fmus):
    with pytest.raises(SspError, match="sampled='maybe' is not true or false"):
        load_system(_chain(tmp_path / "bad", fmus, sampled_acc="maybe"))


def test_the_controller_fmu_declares_itself_sampled(built_examples):
    system = load_system(built_examples / "hmbtr")
    try:
        assert [c for c in system.components if is_sampled(system, c)] == ["controller"]
        # and its commands have no direct feedthrough (ModelStructure dependencies="")
        ft = system.descriptions["controller"].feedthrough
        assert all(not ft[f"ch_{k}.u"] for k in range(1, 5)) and ft["ch_1.v"] == {"ch_1.y"}
    finally:
        system.close()
