"""Every example runs (with a short horizon where it has one)."""

import pathlib
import runpy

import numpy as np
import pytest

EXAMPLES = pathlib.Path(__file__).parents[1] / "examples"
SHORT = {"dsc_user_plant.py": dict(horizon=4.0),
         "design_from_plant.py": dict(horizon=6.0),
         "shaft_modes.py": dict(horizon=1.0),
         "sweep_on_dask.py": dict(horizon=0.5)}


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.py")),
                         ids=lambda p: p.name)
@pytest.mark.slow
def test_example_runs(path, capsys, tmp_path):
    module = runpy.run_path(str(path))
    options = dict(SHORT.get(path.name, {}))
    if path.name == "sweep_on_dask.py":
        options["out"] = tmp_path
    module["main"](**options)
    assert capsys.readouterr().out.strip()


@pytest.mark.slow
def test_examples_give_the_documented_numbers():
    eigs = runpy.run_path(str(EXAMPLES / "linearize_closed_loop.py"))["main"]()
    assert max(eigs.real) < 0
    # README, "Adding a plant or a design kind": both track to 0.0087
    example = runpy.run_path(str(EXAMPLES / "new_plant_and_kind.py"))
    errors = example["main"]()
    assert errors == pytest.approx({"dsc": 0.0087, "coupled-dsc": 0.0087,
                                    "command-filtered": 0.0086,
                                    "command-filtered, sampled 1 ms": 0.0086},
                                   abs=5e-4)
    _command_filter_is_exact(example["command_filter"])
    # README "Long shafts": the rule on a user's 12-mass line
    growth = runpy.run_path(str(EXAMPLES / "long_shaft.py"))["main"]()
    assert growth < 0
    step = runpy.run_path(str(EXAMPLES / "step_response.py"))["main"]()
    assert step.metrics["gain"] == pytest.approx(0.0922, abs=5e-4)


def _command_filter_is_exact(command_filter):
    # the example kind's block: its sampled form is the zero-order-hold
    # solution of tau^2 q'' + 2 tau q' + q = alpha (scipy's matrix
    # exponential), its law the ODE, its start the input at rest
    import scipy.linalg

    from avscctl.namespaces import FLOATS
    tau, dt, alpha = 0.02, 0.013, 0.7
    blk = command_filter(0, tau)
    p = dict(blk.params)
    w = 1 / tau
    A = np.array([[0.0, 1.0], [-w * w, -2 * w]])
    B = np.array([0.0, w * w])
    M = scipy.linalg.expm(np.block([[A, B[:, None]], [np.zeros((1, 3))]])
                          * dt)
    x = [0.3, -2.0]
    y, dx = blk.law(0.0, x, [alpha], p, FLOATS)
    np.testing.assert_allclose(dx, A @ x + B * alpha, rtol=1e-12)
    np.testing.assert_allclose(y, [0.3, -2.0, 0.3 - alpha], rtol=1e-12)
    exact = M[:2, :2] @ x + M[:2, 2] * alpha
    np.testing.assert_allclose(blk.sampled(x, [alpha], dx, dt, p, FLOATS),
                               exact, rtol=1e-10)
    assert blk.start(0.0, x, [alpha], p, FLOATS) == [alpha, 0.0]
