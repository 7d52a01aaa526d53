"""Bad sampled-data timing at run time (issue 16): one line naming the component, the parameter and what to change,
exit status 2, before any FMU runs.

- A macro step that does not divide the controller's ``sample_period`` is refused by the master
  (:func:`orchestrator.master.check_sampled_steps`) before it instantiates a single FMU; the steps it proposes
  are the ``Ts / N`` on either side of the one given, and each of them is accepted.
- A component with a step multiple has no analytic loop model (check-coupling, calibrate): said, with what to
  change.
- A computation delay the controller cannot have (``computation_delay`` other than 0 or 1 samples, or an
  ``extra_delay`` beyond 10 periods) is refused by the controller FMU itself at initialization, before the
  first step: the run writes no results.
"""

import re

import pytest

from orchestrator import master as master_module
from orchestrator.cli import main
from orchestrator.master import Master, check_sampled_steps, load_system

TS = 2e-4  # s, examples/hmbtr's controller sample_period (parameters.ssv)


def _run(capsys, *argv):
    code = main(["run", *map(str, argv)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("step", "stop", "proposed"), [(7e-5, 0.0105, (1e-4, TS / 3)), (1e-3, 0.01, (TS,)),
                                                        (3e-4, 0.0105, (TS,))])
def test_step_that_does_not_divide_the_period_stops_before_any_fmu(built_examples, capsys, tmp_path, step, stop,
                                                                   proposed):
    out = tmp_path / "r.csv"
    code, err = _run(capsys, built_examples / "hmbtr", "--step", step, "--stop-time", stop, "--out", out)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "controller.sample_period" in err and f"does not divide the sampling period Ts = {TS:g} s" in err
    said = re.search(r"use a step Ts/N: (.*) s \(or change controller\.sample_period\)", err)
    assert said, err
    got = [float(x) for x in said.group(1).split(" or ")]
    assert got == pytest.approx(list(proposed), rel=1e-5)
    assert not out.exists()
    with load_system(built_examples / "hmbtr") as system:
        for h in got:  # what it proposes is accepted
            n = TS / h
            assert abs(n - round(n)) < 1e-4
            check_sampled_steps(system, TS / round(n))


def test_refused_before_an_fmu_is_instantiated(built_examples, monkeypatch):
    made = []

    class Spy:
        def __init__(self, *a, **k):
            made.append(a)
            raise AssertionError("an FMU was instantiated")

    monkeypatch.setattr(master_module, "FmuInstance", Spy)
    with load_system(built_examples / "hmbtr") as system:
        with pytest.raises(master_module.DefinitionError, match=r"controller\.sample_period: the macro step 7e-05 s"):
            Master(system, step_size=7e-5, algorithm="gauss_seidel")
        assert made == []
        for n in (1, 2, 3, 4, 5, 8):  # every Ts / N passes the check (and only then are FMUs made)
            with pytest.raises(AssertionError, match="an FMU was instantiated"):
                Master(system, step_size=TS / n, algorithm="gauss_seidel")
    assert len(made) == 6


@pytest.mark.parametrize("build", ["built_examples", "native_examples"])
@pytest.mark.parametrize(("param", "value", "said"), [
    ("computation_delay", "2", r"computation_delay: must be 0 or 1"),
    ("extra_delay", f"{11 * TS!r}", r"extra_delay: must be (a finite number in \[0, )?(at most )?10 sample.period"),
])
def test_a_delay_the_controller_cannot_have_stops_the_run_at_initialization(request, capsys, tmp_path, build,
                                                                          param, value, said):
    """Both builds of the controller (pythonfmu; native, what ``rotorcosim build-fmus`` installs)."""
    examples = request.getfixturevalue(build)
    out = tmp_path / "r.csv"
    code, err = _run(capsys, examples / "hmbtr", "--stop-time", "0.001", "--param", f"controller.{param}={value}",
                     "--out", out)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "component 'controller'" in err and re.search(said, err) and "at t=0 s" in err, err
    assert "no results were written" in err


def test_analytic_model_of_a_multirate_system_says_what_to_change(built_examples):
    """The ship FMU of ship_rotor/SystemStructure.ssd steps every 50 macro steps: no analytic loop model."""
    from orchestrator.errors import WiringError
    from orchestrator.linear_providers import loop_from_system

    with load_system(built_examples / "ship_rotor") as system:
        with pytest.raises(WiringError, match=r"component 'ship': step multiple 50; .*\(remove its rc:Step multiple\)"):
            loop_from_system(system, step_size=1e-4, algorithm="gauss_seidel")
