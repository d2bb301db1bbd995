"""`avscctl.derivative` and `avscctl.outputs`: the package's own evaluation
of a system at a point, held to python-control's (a second method: its
fixed-point sweeps over every block)."""

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.scenarios import scenario
from avscctl.simulation.evaluation import Evaluation


@pytest.mark.parametrize("name", ["cstr-dsc", "third-order-coupled",
                                  "shaft-dsc-avsc", "cstr-dsc-output"])
def test_a_loop_at_random_points_is_python_controls(name):
    loop = scenario(name).system
    ev = Evaluation(loop)
    rng = np.random.default_rng(3)
    x0 = scenario(name).initial_state
    for _ in range(5):
        x = x0 + 0.1 * rng.standard_normal(x0.size)
        t = float(rng.uniform(0, 5))
        u = np.zeros(loop.ninputs)
        np.testing.assert_allclose(ev.derivative(t, x, u),
                                   loop.dynamics(t, x, u), rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(ev.outputs(t, x, u),
                                   loop.output(t, x, u), rtol=1e-12,
                                   atol=1e-12)


def test_params_are_the_calls_over_the_defaults():
    # a first-order lag with a gain parameter: dx = (k u - x) / tau
    lag = ct.nlsys(lambda t, x, u, p: (p["k"] * u[0] - x[0]) / p["tau"],
                   lambda t, x, u, p: x, inputs=1, outputs=1, states=1,
                   params={"k": 2.0, "tau": 0.5}, name="lag")
    assert avscctl.derivative(lag, 0.0, [1.0], [3.0]) == pytest.approx(10.0)
    assert avscctl.derivative(lag, 0.0, [1.0], [3.0],
                              params={"k": 1.0}) == pytest.approx(4.0)
    assert avscctl.outputs(lag, 0.0, [1.5], [0.0]) == pytest.approx(1.5)


def test_a_point_of_the_wrong_size_names_the_counts():
    loop = scenario("cstr-dsc").system
    with pytest.raises(ValueError, match=r"has 5 state\(s\) and 0 input"):
        avscctl.derivative(loop, 0.0, [0.0, 1.0])
