"""Property-based tests over random gains, grids and initial states, and a
configuration that diverges."""

import dataclasses

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import avscctl
from avscctl.controllers import dsc
from avscctl.metrics import signal
from avscctl.rbf import RBFNetwork
from avscctl.scenarios import scenario

SETTINGS = dict(max_examples=12, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

gains = st.fixed_dictionaries(dict(
    k=st.floats(1.0, 5.0), gamma=st.floats(0.1, 2.0),
    sigma=st.floats(0.01, 0.5), delta=st.floats(0.02, 0.5)))


def cstr_dsc(g, nodes, tau):
    design = dsc([RBFNetwork.grid([0, 0], [1, 1], nodes, 0.5),
                  RBFNetwork.grid([0, 0], [5, 5], nodes, 1.5)], tau=tau, **g)
    return scenario("cstr-dsc").replace(design=design, horizon=3.0,
                                        transient=1.5, n_points=601)


@settings(**SETTINGS)
@given(g=gains, nodes=st.integers(2, 6), tau=st.floats(0.005, 0.03),
       x0=st.tuples(st.floats(0.2, 0.6), st.floats(0.5, 3.0)))
def test_psi_never_negative_and_filter_error_bounded(g, nodes, tau, x0):
    sc = cstr_dsc(g, nodes, tau).replace(x0=x0)
    resp = sc.run(rtol=1e-8, atol=1e-10).response
    assert np.all(np.isfinite(resp.outputs))
    # Lemma 2.2.4: psi_i(0) = 0 and sigma-modification keep psi_i >= 0
    for i in range(2):
        assert np.min(signal(resp, f"psi[{i}]")) >= -1e-9
    # linear filter from y(0) = 0: |y(t)| <= tau sup |alpha'| (2% slack for
    # the finite-difference estimate of alpha' on the output grid)
    t, alpha = resp.time, signal(resp, "alpha[0]")
    rate = np.max(np.abs(np.gradient(alpha, t)))
    assert np.max(np.abs(signal(resp, "y_filt[0]"))) <= 1.02 * tau * rate + 1e-6


@settings(**{**SETTINGS, "max_examples": 4})
@given(g=gains, nodes=st.integers(2, 5))
@pytest.mark.slow
def test_simulate_agrees_with_input_output_response(g, nodes):
    sc = cstr_dsc(g, nodes, 0.02).replace(horizon=1.0, transient=0.5,
                                          n_points=101)
    ours = sc.run(rtol=1e-9, atol=1e-11).response
    theirs = ct.input_output_response(
        sc.system, sc.timepts, 0.0, sc.initial_state, solve_ivp_method="LSODA",
        solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-11))
    np.testing.assert_allclose(ours.states, theirs.states, rtol=1e-5,
                               atol=1e-7)


@settings(**{**SETTINGS, "max_examples": 5})
@given(g=gains, seed=st.integers(0, 2**16))
def test_results_are_deterministic(g, seed):
    x0 = tuple(np.random.default_rng(seed).uniform([0.2, 0.5], [0.6, 3.0]))
    sc = cstr_dsc(g, 3, 0.02).replace(x0=x0, horizon=1.0, transient=0.5)
    a, b = sc.run().response, sc.replace().run().response
    np.testing.assert_array_equal(a.states, b.states)


def test_near_zero_gains_let_the_unstable_open_loop_escape():
    # third-order plant: x1' = x1 + ... is unstable; with gains 1e-4 the
    # controller cannot hold it and the state leaves the bound
    base = scenario("third-order-dsc")
    steps = tuple(dataclasses.replace(s, k=1e-4, gamma=1e-4)
                  for s in base.design.steps)
    sc = base.replace(design=dataclasses.replace(base.design, steps=steps),
                      x0=(0.5, 0.5, 0.5))
    with pytest.raises(avscctl.SimulationError) as info:
        sc.run(bound=1e3)
    err = info.value
    assert isinstance(err, RuntimeError)
    assert "reached the bound" in str(err) and "plant_x[" in str(err)
    partial = err.response
    assert 0 < partial.time[-1] < sc.horizon
    assert partial.success is False
    assert np.all(np.isfinite(partial.states))
    assert err.time == pytest.approx(partial.time[-1], abs=sc.horizon / 100)
