"""Operating points, linearisation, steps and modal analysis."""

import control as ct
import numpy as np
import pytest
import scipy.optimize

import avscctl
from avscctl.analysis import OperatingPointError
from avscctl.plants import cstr, pure_feedback, shafting

# Uppal, Ray and Poore (1974), Da = 0.072, gamma = 20, B = 8, beta = 0.3:
# three steady states of the open loop at u = 0 (conversion x1).
URP_X1 = (0.1440, 0.4472, 0.7646)
GUESSES = ([0.1, 0.8], [0.45, 2.7], [0.77, 5.0])


def cstr_steady_x1_by_bisection():
    # Second method: x2 = B x1 / (1 + beta) reduces the steady state to one
    # scalar equation g(x1) = 0, solved by Brent's method on brackets.
    def g(x1):
        x2 = 8 * x1 / 1.3
        return -x1 + 0.072 * (1 - x1) * np.exp(x2 / (1 + x2 / 20))
    return [scipy.optimize.brentq(g, a, b, xtol=1e-14)
            for a, b in ((0.05, 0.3), (0.3, 0.6), (0.6, 0.95))]


def cstr_jacobian(x1, x2):
    # exact A of the CSTR: r = Da (1-x1) exp(x2/(1+x2/g))
    r = 0.072 * (1 - x1) * np.exp(x2 / (1 + x2 / 20))
    r1, r2 = -r / (1 - x1), r / (1 + x2 / 20) ** 2
    return np.array([[-1 + r1, r2], [8 * r1, -1.3 + 8 * r2]])


def test_cstr_three_steady_states():
    plant = cstr()
    reference = cstr_steady_x1_by_bisection()
    for guess, urp, ref in zip(GUESSES, URP_X1, reference):
        op = avscctl.operating_point(plant, guess, [0.0])
        assert op.states[0] == pytest.approx(urp, abs=1e-4)
        assert op.states[0] == pytest.approx(ref, abs=1e-10)
        assert op.states[1] == pytest.approx(8 * ref / 1.3, abs=1e-9)


def test_middle_steady_state_is_a_saddle():
    plant = cstr()
    op = avscctl.operating_point(plant, GUESSES[1], [0.0])
    eigs = np.linalg.eigvals(avscctl.linearize(plant, op).A)
    assert np.sum(eigs.real > 0) == 1
    assert max(eigs.real) == pytest.approx(0.49, abs=0.01)
    np.testing.assert_allclose(np.sort(eigs.real), np.sort(np.linalg.eigvals(
        cstr_jacobian(*op.states)).real), rtol=1e-9)
    for guess in (GUESSES[0], GUESSES[2]):
        op = avscctl.operating_point(plant, guess, [0.0])
        assert np.all(np.linalg.eigvals(
            avscctl.linearize(plant, op).A).real < 0)


def test_central_difference_beats_forward_difference():
    plant = cstr()
    op = avscctl.operating_point(plant, GUESSES[1], [0.0])
    exact = cstr_jacobian(*op.states)
    central = avscctl.linearize(plant, op).A
    forward = avscctl.linearize(plant, op, method="forward").A
    pc = ct.linearize(plant, op).A          # python-control: forward, 1e-6
    err = {k: np.max(np.abs(v - exact)) for k, v in
           dict(central=central, forward=forward, pc=pc).items()}
    assert err["central"] < 1e-8
    assert err["central"] < err["forward"] and err["central"] < err["pc"]
    assert err["pc"] > 1e-7
    lin = avscctl.linearize(plant, op)
    np.testing.assert_allclose(lin.B, [[0.0], [0.3]], atol=1e-10)
    assert lin.output_labels == ["y", "x[0]", "x[1]"]


def test_operating_point_with_output_fixed_solves_for_input():
    # hold the conversion at 0.5: the required coolant input, checked by
    # substituting back into the equations
    plant = cstr()
    op = avscctl.operating_point(plant, [0.5, 3.0], [0.0],
                                 y0=[0.5, np.nan, np.nan])
    assert op.states[0] == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(plant.dynamics(0, op.states, op.inputs), 0,
                               atol=1e-9)


def test_no_equilibrium_raises_instead_of_returning_none():
    # x' = x^2 + 1 + u has no equilibrium at u = 0
    plant = pure_feedback([lambda xb, u: xb[0] ** 2 + 1 + u])
    with pytest.raises(OperatingPointError, match="no operating point"):
        avscctl.operating_point(plant, [0.0], [0.0])


def test_levenberg_marquardt_where_the_hybrid_method_leaves_the_domain():
    # x' = sqrt(x) - 0.5 + u: from x = 3 Powell's hybrid method steps to
    # x < 0 (NaN) and stops; Levenberg-Marquardt finds x = 0.25
    plant = pure_feedback([lambda xb, u: np.sqrt(xb[0]) - 0.5 + u])
    with np.errstate(invalid="ignore"):
        hybr = ct.find_operating_point(plant, [3.0], [0.0],
                                       return_result=True)
    assert not hybr.result.success
    op = avscctl.operating_point(plant, [3.0], [0.0])
    assert op.states[0] == pytest.approx(0.25, abs=1e-10)
    # no root at all: both methods named in the error
    plant = pure_feedback([lambda xb, u: xb[0] ** 2 + 1 + u])
    with pytest.raises(OperatingPointError, match="hybr: .*; lm: "):
        avscctl.operating_point(plant, [0.0], [0.0])


def test_small_step_matches_linear_step():
    # a step of 1e-4 about the stable low state agrees with the step of the
    # linearisation (a second method) in gain, rise and settling time
    plant = cstr()
    op = avscctl.operating_point(plant, GUESSES[0], [0.0])
    du = 1e-4
    step = avscctl.step_about(plant, op, du, T=30.0, n_points=3001)
    lin = avscctl.linearize(plant, op)
    t = step.response.time
    ylin = ct.step_response(lin, t, input=0, output=0).outputs * du
    np.testing.assert_allclose(step.response.outputs[0] - op.states[0], ylin,
                               atol=1e-4 * du * 50)
    info = ct.step_info(lin[0, 0], t)
    assert step.metrics["gain"] == pytest.approx(
        float(lin[0, 0].dcgain()), rel=2e-3)
    assert step.metrics["RiseTime"] == pytest.approx(info["RiseTime"], rel=0.02)
    assert step.metrics["SettlingTime"] == pytest.approx(
        info["SettlingTime"], rel=0.02)
    assert list(step.to_pandas().columns)[:2] == ["RiseTime", "SettlingTime"]


def test_step_about_bad_arguments():
    plant = cstr()
    op = ([0.144, 0.886], [0.0])
    with pytest.raises(ValueError, match="du must be non-zero"):
        avscctl.step_about(plant, op, 0.0, 10.0)
    with pytest.raises(ValueError, match="T must be > 0"):
        avscctl.step_about(plant, op, 0.1, -1.0)
    with pytest.raises(ValueError, match="output 'z' is not one of"):
        avscctl.step_about(plant, op, 0.1, 1.0, output="z")
    with pytest.raises(ValueError, match="input index must be < 1"):
        avscctl.step_about(plant, op, 0.1, 1.0, input=3)


def test_two_mass_natural_frequency():
    J1, J2, k = 0.5, 1.0, 50.0
    w = avscctl.natural_frequencies(inertias=[J1, J2], stiffness=[k])
    assert w == pytest.approx([np.sqrt(k * (J1 + J2) / (J1 * J2))], rel=1e-12)
    assert avscctl.natural_frequencies(shafting()) == pytest.approx(w)


@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_equal_mass_chain_matches_free_free_closed_form(n):
    # free-free chain of n equal masses m and springs k:
    # w_r = 2 sqrt(k/m) sin(r pi / (2n)), r = 1..n-1
    m, k = 0.7, 30.0
    w = avscctl.natural_frequencies(inertias=[m] * n, stiffness=k)
    r = np.arange(1, n)
    np.testing.assert_allclose(w, 2 * np.sqrt(k / m) * np.sin(r * np.pi / (2 * n)),
                               rtol=1e-10)


def test_mode_shapes_and_linearised_plant_agree():
    plant = shafting(4, load=None, friction=None, damping=0.0)
    w, V = avscctl.natural_frequencies(plant, modes=True)
    assert np.all(np.diff(w) > 0) and V.shape == (4, 3)
    # J-orthogonal to each other and to the rigid-body mode
    M = V.T @ np.diag(plant.inertias) @ V
    np.testing.assert_allclose(M - np.diag(np.diag(M)), 0, atol=1e-12)
    np.testing.assert_allclose(plant.inertias @ V, 0, atol=1e-12)
    # second method: eigenvalues +-i w of the linearised undamped chain
    eigs = np.linalg.eigvals(avscctl.linearize(plant, (np.zeros(8), [0.0])).A)
    imag = np.sort(eigs.imag[eigs.imag > 1e-6])
    np.testing.assert_allclose(imag, w, rtol=1e-8)


def test_natural_frequencies_bad_arguments():
    with pytest.raises(TypeError, match="needs shaft, or inertias"):
        avscctl.natural_frequencies(inertias=[1.0, 1.0])
    with pytest.raises(ValueError, match="inertias must be > 0"):
        avscctl.natural_frequencies(inertias=[1.0, 0.0], stiffness=[1.0])
    with pytest.raises(ValueError, match="stiffness must have length 2"):
        avscctl.natural_frequencies(inertias=[1.0] * 3, stiffness=[1.0] * 3)
    with pytest.raises(TypeError, match="shaft must be a ShaftingPlant"):
        avscctl.natural_frequencies(cstr())


@pytest.mark.parametrize("call, error, match", [
    (lambda p: avscctl.operating_point(p, [0.1], [0.0]), ValueError,
     "x0 must have length 2"),
    (lambda p: avscctl.operating_point(p, [np.nan, 0.8], [0.0]), ValueError,
     "x0 must be finite"),
    (lambda p: avscctl.operating_point(p, [0.1, np.inf], [0.0]), ValueError,
     "x0 must be finite"),
    (lambda p: avscctl.operating_point(p, [0.1, 0.8], [0.0, 1.0]), ValueError,
     "u0 must have length 1"),
    (lambda p: avscctl.operating_point(p, [0.1, 0.8], x_guess=1), TypeError,
     "unexpected keyword argument 'x_guess'"),
    (lambda p: avscctl.linearize(p, ([0.1, 0.8], [0.0]), method="spline"),
     ValueError, "method must be None, 'exact', 'central' or 'forward'"),
    (lambda p: avscctl.linearize(p, ([0.1, 0.8], [0.0]), eps=0), ValueError,
     "eps must be > 0"),
    (lambda p: avscctl.linearize(p, 3.0), TypeError, "op must be"),
    (lambda p: avscctl.linearize(p, ([0.1, 0.8, 0.2], [0.0])), ValueError,
     "op.states must have length 2"),
])
def test_analysis_bad_arguments(call, error, match):
    with pytest.raises(error, match=match):
        call(cstr())
