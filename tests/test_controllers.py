"""AVSC designs as data and blocks (methods.md sections 3-4)."""

import dataclasses

import numpy as np
import pytest

from avscctl.controllers import (AVSCDesign, Step, coupled, decoupled,
                                 default_nn_inputs, dsc, filter_block)
from avscctl.loop import closed_loop, initial_state
from avscctl.plants import cstr, third_order
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid
from avscctl.smooth import nu

Z1 = RBFNetwork.grid([0, 0], [1, 1], 5, 0.5)
Z2_BS = RBFNetwork.grid([-1] * 4, [3] * 4, 3, 1.5)
Z2_DSC = RBFNetwork.grid([0, 0], [5, 5], 5, 1.5)
GAINS = dict(k=2.0, gamma=0.5, sigma=0.05, delta=0.05)


def cstr_loop(kind, **extra):
    if kind == "dsc":
        design = dsc([Z1, Z2_DSC], tau=0.02, **GAINS, **extra)
    else:
        design = (decoupled if kind == "decoupled" else coupled)(
            [Z1, Z2_BS], **GAINS, **extra)
    return closed_loop(cstr(), design, sinusoid(0.1, 0.5, offset=0.4472,
                                                order=1))


def test_default_network_inputs_follow_methods():
    assert default_nn_inputs("decoupled", 3) == [
        ("x[0]", "yd[1]"), ("x[0]", "x[1]", "psi[0]", "yd[0]"),
        ("x[0]", "x[1]", "x[2]", "psi[0]", "psi[1]", "yd[0]")]
    assert default_nn_inputs("dsc", 3, integral=True) == [
        ("x[0]", "yd[1]", "e"), ("x[0]", "x[1]"), ("x[0]", "x[1]", "x[2]")]


def test_design_is_frozen_data_with_counts():
    d = dsc([Z1, Z2_DSC], tau=0.02, **GAINS)
    assert d.order == 2 and d.kind == "dsc" and d.tau == (0.02,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.epsilon = 1.0
    b = decoupled([Z1, Z2_BS], **GAINS)
    assert (b.n_networks, b.n_nodes, b.n_nn_inputs) == (2, 25 + 81, 6)
    assert (d.n_networks, d.n_nodes, d.n_nn_inputs) == (2, 50, 4)
    assert d == dsc([Z1, Z2_DSC], tau=0.02, **GAINS)


def test_dsc_blocks_form_a_chain():
    d = dsc([Z1, Z2_DSC], tau=0.02, **GAINS)
    names = [b.name for b in d.blocks()]
    assert names == ["step1", "filter1", "step2"]
    step1, filt, step2 = d.blocks()
    assert step1.output_labels == ["z[0]", "alpha[0]", "psi[0]", "e"]
    assert filt.input_labels == ["alpha[0]"]
    assert step2.input_labels[:3] == ["x[1]", "omega[0]", "omega_dot[0]"]
    assert step2.output_labels == ["z[1]", "u", "psi[1]"]
    assert step1.params == {"step1_k": 2.0, "step1_gamma": 0.5,
                            "step1_sigma": 0.05, "step1_delta": 0.05}


def test_step_law_matches_equations():
    # one evaluation of step 2 of coupled backstepping against the formulas
    d = coupled([Z1, Z2_BS], **GAINS)
    step2 = d.blocks()[1]
    assert step2.input_labels == ["x[1]", "alpha[0]", "z[0]", "x[0]",
                                  "psi[0]", "yd[0]"]
    x2, a1, z1, x1, psi1, yd = 2.0, 1.2, 0.05, 0.4, 0.3, 0.45
    psi2 = 0.7
    beta = Z2_BS.beta([x1, x2, psi1, yd], 0.01) * (1 + np.sqrt(z1**2 + 0.01))
    z2 = x2 - a1
    u = [x2, a1, z1, x1, psi1, yd]
    out = step2.output(0.0, [psi2], u)
    np.testing.assert_allclose(out, [z2, -2 * z2 + nu(z2, psi2, beta, 0.05),
                                     psi2])
    dpsi = step2.dynamics(0.0, [psi2], u)
    np.testing.assert_allclose(dpsi, [0.5 * (abs(z2) * beta - 0.05 * psi2)])


def test_integral_action_state_and_surface():
    d = dsc([RBFNetwork.grid([0, 0, 0], [1, 1, 0], [5, 5, 1], 0.5), Z2_DSC],
            tau=0.02, integral_gain=1.0, **GAINS)
    step1 = d.blocks()[0]
    assert step1.state_labels == ["psi[0]", "int_e"]
    x1, yd, yd1, psi, xi = 0.5, 0.45, 0.01, 0.2, 0.3
    z, alpha, psi_out, e = step1.output(0.0, [psi, xi], [x1, yd, yd1])
    assert e == pytest.approx(0.05) and z == pytest.approx(0.05 + 1.0 * 0.3)
    np.testing.assert_allclose(step1.dynamics(0.0, [psi, xi], [x1, yd, yd1])[1],
                               e)


def test_filter_block():
    f = filter_block(0, 0.02)
    np.testing.assert_allclose(f.dynamics(0, [1.0], [2.0]), [50.0])
    np.testing.assert_allclose(f.output(0, [1.0], [2.0]), [1.0, 50.0, -1.0])


def test_closed_loop_exposes_named_signals():
    loop = cstr_loop("dsc")
    for sig in ["y", "x[0]", "x[1]", "e", "z[0]", "z[1]", "alpha[0]", "u",
                "psi[0]", "psi[1]", "omega[0]", "y_filt[0]", "yd[0]"]:
        assert sig in loop.output_labels
    assert loop.ninputs == 0
    assert loop.design.loop_outputs(loop.plant) == loop.output_labels


def test_initial_filter_state_equals_alpha():
    loop = cstr_loop("dsc")
    X0 = initial_state(loop, [0.3, 1.5])
    out = loop.output(0.0, X0, [])
    idx = loop.output_index
    assert out[idx["omega[0]"]] == pytest.approx(out[idx["alpha[0]"]])
    assert out[idx["y_filt[0]"]] == pytest.approx(0.0, abs=1e-15)
    X0b = initial_state(loop, [0.3, 1.5])
    np.testing.assert_array_equal(X0, X0b)


def test_third_order_dsc_filters_resolved_in_order():
    nets = [RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0),
            RBFNetwork.grid([-2] * 2, [2] * 2, 5, 1.5),
            RBFNetwork.grid([-3] * 3, [3] * 3, 4, 2.0)]
    loop = closed_loop(third_order(), dsc(nets, tau=(0.01, 0.001), k=3,
                                          gamma=0.5, sigma=0.05, delta=0.05),
                       sinusoid(0.5, 1.0, order=1))
    X0 = initial_state(loop, [0.2, 0.0, 0.0])
    out = loop.output(0.0, X0, [])
    idx = loop.output_index
    for i in range(2):
        assert out[idx[f"y_filt[{i}]"]] == pytest.approx(0.0, abs=1e-12)
        assert out[idx[f"omega_dot[{i}]"]] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("change, error, match", [
    (dict(k=0.0), ValueError, "step 1: k must be > 0"),
    (dict(k=[2.0, -1.0]), ValueError, "step 2: k must be > 0"),
    (dict(gamma=-0.5), ValueError, "gamma must be > 0"),
    (dict(sigma=0.0), ValueError, "sigma must be > 0"),
    (dict(delta=np.nan), ValueError, "delta must be finite"),
    (dict(k=[1.0, 2.0, 3.0]), ValueError, "k must have length 2"),
    (dict(psi0=-1.0), ValueError, "psi0 must be >= 0"),
    (dict(tau=0.0), ValueError, "tau must be > 0"),
    (dict(tau=[0.01, 0.02]), ValueError, "tau must have length 1"),
    (dict(epsilon=0.0), ValueError, "epsilon must be > 0"),
    (dict(integral_gain=-1.0), ValueError, "integral_gain must be > 0"),
    (dict(smooth="sign"), ValueError, "smooth must be one of"),
    (dict(beta_form="max"), ValueError, "beta_form must be one of"),
    (dict(nn_inputs=[("x[0]",), ("x[0]", "x[1]")]), ValueError,
     r"step 1: network has 2 input\(s\) but nn_inputs names 1"),
    (dict(nn_inputs=[("x[0]", "z[0]"), ("x[0]", "x[1]")]), ValueError,
     r"steps\[0\].nn_inputs names \['z\[0\]'\]"),
    (dict(nn_inputs=[("x[0]", "yd[1]")]), ValueError,
     "nn_inputs must hold 2 entries"),
    (dict(gains=1.0), TypeError, "unexpected keyword argument 'gains'"),
])
def test_bad_design_arguments(change, error, match):
    kwargs = dict(GAINS, tau=0.02)
    kwargs.update(change)
    with pytest.raises(error, match=match):
        dsc([Z1, Z2_DSC], **kwargs)


def test_bad_networks_and_loops():
    with pytest.raises(TypeError, match="networks must be a non-empty list"):
        decoupled(Z1, **GAINS)
    with pytest.raises(TypeError, match="network must be an RBFNetwork"):
        decoupled([Z1, "grid"], **GAINS)
    with pytest.raises(ValueError, match="tau is only used by DSC"):
        AVSCDesign("decoupled", decoupled([Z1, Z2_BS], **GAINS).steps,
                   tau=(0.1,))
    with pytest.raises(ValueError, match="kind must be one of"):
        AVSCDesign("lqr", decoupled([Z1, Z2_BS], **GAINS).steps)
    three = decoupled([Z1, Z2_BS, RBFNetwork.grid([-1] * 6, [1] * 6, 2, 1.0)],
                      **GAINS)
    with pytest.raises(ValueError, match="has order 2 but the decoupled "
                                         "design is for order 3"):
        closed_loop(cstr(), three, sinusoid(order=1))
    with pytest.raises(ValueError, match=r"no block produces yd\[1\]"):
        closed_loop(cstr(), decoupled([Z1, Z2_BS], **GAINS),
                    sinusoid(order=0))
    with pytest.raises(TypeError, match="design must be an AVSCDesign, "
                                        "ShaftDesign or baseline"):
        closed_loop(cstr(), "dsc", sinusoid(order=1))
    with pytest.raises(ValueError, match="plant_x0 must have one value per "
                       "plant state, 2"):
        initial_state(cstr_loop("dsc"), [0.3])
    with pytest.raises(ValueError, match="plant_x0 must be finite"):
        initial_state(cstr_loop("dsc"), [0.3, np.nan])


def test_parameter_collisions_are_refused():
    # a plant whose block name makes its parameters collide with step 1's
    plant = cstr(name="step1")
    plant.params["step1_k"] = 1.0
    with pytest.raises(ValueError, match="parameter 'step1_k' is defined by "
                                         "blocks 'step1' and 'step1'|two "
                                         "blocks are named 'step1'"):
        closed_loop(plant, dsc([Z1, Z2_DSC], tau=0.02, **GAINS),
                    sinusoid(order=1))


def test_step_rejects_mismatched_network_directly():
    with pytest.raises(ValueError, match="network has 2 input"):
        Step(k=1, gamma=1, sigma=1, delta=1, network=Z1, nn_inputs=("x[0]",))
    with pytest.raises(TypeError, match="nn_inputs must be a sequence"):
        Step(k=1, gamma=1, sigma=1, delta=1, network=Z1, nn_inputs="x[0]")


@pytest.mark.parametrize("integral", [None, 1.0])
def test_step1_law_is_a_function_of_the_point(integral):
    # step 1 fills a reused buffer with [inputs, e]: results must not alias
    net = (Z1 if integral is None else
           RBFNetwork.grid([0, 0, 0], [1, 1, 0], [5, 5, 1], 0.5))
    step1 = dsc([net, Z2_DSC], tau=0.02, integral_gain=integral,
                **GAINS).blocks()[0]
    nx = step1.nstates
    rng = np.random.default_rng(5)
    points = [(rng.uniform(0, 1, nx), rng.uniform(0, 1, 3)) for _ in range(4)]
    first = [(step1.output(0.0, x, u), step1.dynamics(0.0, x, u))
             for x, u in points]
    for (x, u), (y, dx) in zip(points[::-1], first[::-1]):
        np.testing.assert_array_equal(step1.dynamics(0.0, x, u), dx)
        np.testing.assert_array_equal(step1.output(0.0, x, u), y)
    # against the formulas (2.13), (2.18) and the smooth term
    x, u = points[0]
    e = u[0] - u[1]
    z = e + integral * x[1] if integral else e
    Z = [u[0], u[2]] + ([e] if integral else [])
    beta = net.beta(Z, 0.01)
    np.testing.assert_allclose(
        first[0][0], [z, -2 * z + nu(z, x[0], beta, 0.05), x[0], e],
        rtol=1e-13)
