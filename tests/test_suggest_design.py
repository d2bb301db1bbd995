"""`avscctl.rules.suggest_design`: a checked design from a plant's own
equations (issue 21). Bounds, not exact figures; short horizons."""

import warnings

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.controllers import AVSCDesign
from avscctl.metrics import tracking_metrics
from avscctl.plants import pure_feedback
from avscctl.plants.literature import flexible_joint
from avscctl.reference import setpoint, sinusoid
from avscctl.rules import (DesignCheckError, hidden_gains, suggest,
                           suggest_design)


def readme_plant(signs=None):
    return pure_feedback([lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5,
                          lambda xb, u: xb[0] * xb[1] + u + u ** 3 / 7],
                         signs=signs)


def negative_plant():
    # the README plant with step 2 driven the other way: g_2 <= -1
    return pure_feedback([lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5,
                          lambda xb, u: xb[0] * xb[1] - u - u ** 3 / 7])


def run(plant, design, horizon=10.0):
    ref = sinusoid(0.5, 1.0, order=1)
    loop = avscctl.closed_loop(plant, design, ref)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, np.linspace(0, horizon, 1001),
                                X0=avscctl.initial_state(
                                    loop, [0.0] * plant.order),
                                ignore_errors=True)
    assert resp.success, resp.message
    return tracking_metrics(resp, transient=5.0)


@pytest.mark.parametrize("plant, kind, integral", [
    (readme_plant(), "dsc", False), (readme_plant(), "decoupled", True),
    (readme_plant(), "coupled", False), (flexible_joint(), "dsc", False),
    (flexible_joint(), "dsc", True)])
def test_the_suggested_design_tracks_within_the_target(plant, kind,
                                                       integral):
    s = suggest(plant, sinusoid(0.5, 1.0, order=1), kind,
                integral=integral, horizon=10.0)
    assert isinstance(s.design, AVSCDesign) and s.design.kind == kind
    assert (s.design.integral_gain is not None) == integral
    # stable at rest, bounded: the checks ran
    assert all(v < 0 for v in s.checks["rest_eigenvalue"].values())
    assert s.checks["run"] == "bounded"
    # the speeds ladder; each filter faster than the step it feeds
    assert np.all(np.diff(s.speeds) > 0)
    if kind == "dsc":
        assert np.all(1 / np.array(s.design.tau) > np.array(s.speeds[1:]))
    m = run(plant, s.design)
    assert m["max_abs_error"] < 0.04 * 0.5
    # adaptation on: psi_1 moved
    assert m["final_psi[0]"] > 1e-3


def test_flexible_joint_hidden_gains_are_read_from_its_equations():
    s = suggest(flexible_joint(), sinusoid(0.5, 1.0, order=1), "dsc",
                horizon=5.0, check=False)
    np.testing.assert_allclose(np.array(s.hidden_gains),
                               [[1, 1], [40, 40], [1, 1], [1, 1]], rtol=1e-9)
    # k_i = Lambda_i / ((1 + share) |g_i|): step 2's is 40 times smaller
    k = [step.k for step in s.design.steps]
    assert k[1] == pytest.approx(s.speeds[1] / 80)
    assert s.reasons and s.seconds > 0


def test_hidden_gains_exact_and_by_differences_agree():
    from avscctl.rules import _difference_gains
    X = np.array([[0.3, -0.2], [1.0, 0.5]])
    U = np.array([0.4, -1.0])
    exact = hidden_gains(readme_plant(), X, U)
    # g_1 = 1 + 3 x2^2 / 5, g_2 = 1 + 3 u^2 / 7
    np.testing.assert_allclose(exact, np.column_stack(
        [1 + 3 * X[:, 1] ** 2 / 5, 1 + 3 * U ** 2 / 7]), rtol=1e-12)
    np.testing.assert_allclose(_difference_gains(readme_plant(), X, U),
                               exact, rtol=1e-7)


def test_a_negative_hidden_gain_is_found_and_followed():
    s = suggest(negative_plant(), sinusoid(0.5, 1.0, order=1), "dsc",
                horizon=10.0)
    assert s.signs == (1, -1) and s.design.signs == (1, -1)
    assert run(negative_plant(), s.design)["max_abs_error"] < 0.02
    # a plant that states its signs gets the same design
    stated = suggest_design(pure_feedback(negative_plant().functions,
                                          signs=(1, -1)),
                            sinusoid(0.5, 1.0, order=1), horizon=10.0)
    assert stated.signs == (1, -1)


def test_bad_kind_plant_and_reference_are_refused():
    ref = sinusoid(0.5, 1.0, order=1)
    with pytest.raises(ValueError, match="kind must be one of"):
        suggest_design(readme_plant(), ref, "pid")
    with pytest.raises(TypeError, match="must be a PureFeedbackPlant"):
        suggest_design(ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1,
                                states=1, name="plant"), ref)
    with pytest.raises(TypeError, match="without inputs or states"):
        suggest_design(readme_plant(), setpoint(order=1))
    with pytest.raises(ValueError, match="ratio must be > 1"):
        suggest_design(readme_plant(), ref, ratio=1.0)


def test_a_gain_that_changes_sign_is_named():
    # g_1 = 2 x2: zero at rest
    plant = pure_feedback([lambda xb, x2: x2 * x2, lambda xb, u: u])
    with pytest.raises(ValueError, match="g_1 = df_1/dx_2 changes sign"):
        suggest_design(plant, sinusoid(0.5, 1.0, order=1))


def test_a_failing_check_says_which_and_why():
    # measured: DSC on the levitated ball, whose current rests at 6.26 A,
    # is unstable at rest (an innermost mode at about 1.2e3 + 5e3j 1/s)
    from avscctl.plants.literature import magnetic_levitation
    with pytest.raises(DesignCheckError,
                       match=r"check 'stable at rest' failed .* eigenvalue "
                             r".*plant_x\[2\]"):
        suggest_design(magnetic_levitation(),
                       sinusoid(0.01, 1.0, offset=0.05, order=1),
                       x0=[0.05, 0.0, 6.2642], horizon=5.0)
