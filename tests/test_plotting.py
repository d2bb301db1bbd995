"""Plots of responses: avscctl.plot and python-control's resp.plot()."""

import re
import subprocess
import sys

import matplotlib
import numpy as np
import pytest

import avscctl

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def runs():
    return {name: avscctl.scenario(name).with_horizon(1.0).run()
            for name in ("cstr-dsc", "shaft-dsc", "third-order-decoupled")}


def test_overview_shows_output_reference_error_control_adaptation(runs):
    fig = avscctl.plot(runs["cstr-dsc"].response)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["y, yd[0]", "e", "u", "psi[0], psi[1]"]
    # the first axis draws y and the reference against time
    line = fig.axes[0].get_lines()[0]
    resp = runs["cstr-dsc"].response
    np.testing.assert_array_equal(line.get_xdata(), resp.time)
    np.testing.assert_array_equal(
        line.get_ydata(), avscctl.metrics.signal(resp, "y"))
    shaft = avscctl.plot(runs["shaft-dsc"].response)
    assert [ax.get_ylabel() for ax in shaft.axes][0] == "y, yd[1]"
    assert shaft.axes[-1].get_ylabel().startswith("W_norm[")


def test_chosen_signals_and_bad_names(runs):
    resp = runs["third-order-decoupled"].response
    fig = avscctl.plot(resp, [["x[0]", "x[1]"], "u"], title="mine")
    assert [ax.get_ylabel() for ax in fig.axes] == ["x[0], x[1]", "u"]
    assert fig._suptitle.get_text() == "mine"
    with pytest.raises(ValueError, match=re.escape(
            "the response has no output(s) ['speed']")):
        avscctl.plot(resp, ["u", "speed"])
    with pytest.raises(ValueError, match="output names or lists"):
        avscctl.plot(resp, [[]])


@pytest.mark.slow
def test_python_controls_own_plot_works_on_every_kind_of_loop(runs):
    import matplotlib.pyplot as plt
    for result in runs.values():
        out = result.response.plot()
        assert len(out.axes.ravel()) == len(result.response.output_labels)
    # a loop with an input (a setpoint) plots its input too
    from avscctl.reference import setpoint
    sc = avscctl.scenario("cstr-dsc")
    loop = avscctl.closed_loop(sc.system.plant, sc.design, setpoint(order=1))
    T = np.linspace(0, 0.5, 51)
    resp = avscctl.simulate(loop, T, X0=avscctl.initial_state(loop, sc.x0),
                            U=0.45)
    out = resp.plot()
    assert out.axes.shape[0] == loop.noutputs + loop.ninputs
    plt.close("all")


@pytest.mark.slow
def test_the_readme_snippet_runs_and_prints(tmp_path):
    import pathlib
    readme = (pathlib.Path(__file__).parents[1] / "README.md").read_text()
    code = readme.split("## Using it\n\n```python\n")[1].split("```")[0]
    code = code.replace("np.linspace(0, 20, 1001)", "np.linspace(0, 2, 101)")
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == "casadi"
    assert "yd[0]" in done.stdout and "inside" in done.stdout
    assert (tmp_path / "overview.png").stat().st_size > 0
