"""The thesis studies of chapters 2-4 and their qualitative claims.

Numbers come from methods.md sections 7-8: tracking error after the
transient below 0.01 on both plants; large gains (k 5, gamma 2, delta and
sigma 0.01) about 5x below normal gains; integral action (k_I = 1) about 10x
smaller steady error on the CSTR.
"""

import dataclasses

import numpy as np
import pytest

import avscctl
from avscctl.controllers import coupled, decoupled, dsc
from avscctl.loop import closed_loop, initial_state
from avscctl.metrics import signal, tracking_metrics
from avscctl.plants import cstr, pure_feedback
from avscctl.rbf import RBFNetwork
from avscctl.reference import setpoint, sinusoid
from avscctl.scenarios import scenario, scenario_names

# every test reads whole scenario runs
pytestmark = pytest.mark.slow

CSTR_SADDLE_X1 = 0.4472     # Uppal-Ray-Poore middle steady state at u = 0
CHAPTERS_2_TO_4 = [n for n in scenario_names()
                   if scenario(n).plant != "shafting"]


@pytest.fixture(scope="module")
def results():
    return {name: scenario(name).run() for name in CHAPTERS_2_TO_4}


@pytest.mark.parametrize("name", CHAPTERS_2_TO_4)
@pytest.mark.slow
def test_scenario_runs_bounded_and_tracks(results, name):
    r = results[name]
    sc = r.scenario
    assert r.response.time[-1] == pytest.approx(sc.horizon)
    outputs = np.asarray(r.response.outputs)
    assert np.all(np.isfinite(outputs))
    for i in range(sc.design.order):
        assert np.max(np.abs(signal(r.response, f"x[{i}]"))) < 20
    # Lemma 2.2.4: psi_i(0) >= 0 keeps psi_i >= 0
    assert r.metrics["min_psi"] >= -1e-9
    # (the third-order plant from y alone: issue 25 asks below 0.02, the
    # observer's lag on y'' costs the rest)
    tol = 0.02 if sc.observer and sc.plant == "third_order" else 0.01
    assert r.metrics["max_abs_error"] < tol, r.metrics


def test_large_gains_give_smaller_error_and_larger_effort(results):
    normal = results["cstr-coupled"].metrics
    large = results["cstr-coupled-large-gains"].metrics
    assert large["max_abs_error"] * 3 <= normal["max_abs_error"]
    assert large["rms_error"] * 3 <= normal["rms_error"]
    assert large["control_energy"] > normal["control_energy"]
    assert large["max_abs_u"] > normal["max_abs_u"]


@pytest.mark.parametrize("plain, integral", [
    ("cstr-coupled", "cstr-coupled-integral"), ("cstr-dsc", "cstr-dsc-integral")])
def test_integral_action_reduces_steady_error(results, plain, integral):
    assert (results[integral].metrics["rms_error"] * 5
            <= results[plain].metrics["rms_error"])
    assert (results[integral].metrics["max_abs_error"] * 5
            <= results[plain].metrics["max_abs_error"])


@pytest.mark.parametrize("plant", ["cstr", "third-order"])
def test_dsc_uses_fewer_network_inputs_and_nodes(plant):
    dsc_design = scenario(f"{plant}-dsc").design
    bs_design = scenario(f"{plant}-decoupled").design
    assert dsc_design.n_nodes < bs_design.n_nodes
    assert dsc_design.n_nn_inputs < bs_design.n_nn_inputs
    for a, b in zip(dsc_design.steps, bs_design.steps):
        assert a.network.n_inputs <= b.network.n_inputs


@pytest.mark.parametrize("name, horizon, n_points", [
    ("cstr-dsc", 10.0, 20001), ("third-order-dsc", 4.0, 40001)])
def test_dsc_filter_error_bounded_by_tau_times_alpha_rate(name, horizon,
                                                          n_points):
    # |y_i(t)| <= exp(-(t-T)/tau_i) |y_i(T)| + tau_i sup |alpha_i'|:
    # after T + 10 tau_i the first term is below 5e-5 |y_i(T)|
    sc = scenario(name).replace(horizon=horizon, transient=1.0,
                                n_points=n_points)
    resp = sc.run(rtol=1e-8, atol=1e-10).response
    t = resp.time
    for i, tau in enumerate(sc.design.tau):
        alpha, y = signal(resp, f"alpha[{i}]"), signal(resp, f"y_filt[{i}]")
        T = 1.0
        after = t >= T + 10 * tau
        rate = np.max(np.abs(np.gradient(alpha, t)[t >= T]))
        yT = abs(y[np.searchsorted(t, T)])
        assert np.max(np.abs(y[after])) <= tau * rate * 1.02 + 5e-5 * yT


def test_user_plant_tracked_by_all_three_designs():
    # not a thesis plant: x1' = x1 + x2 + x2^3/5, x2' = x1 x2 + u + u^3/7
    plant = pure_feedback([lambda xb, x2: xb[0] + x2 + x2**3 / 5,
                           lambda xb, u: xb[0] * xb[1] + u + u**3 / 7],
                          name="user")
    z1 = RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0)
    gains = dict(k=3.0, gamma=0.5, sigma=0.05, delta=0.05)
    designs = [
        decoupled([z1, RBFNetwork.grid([-2] * 4, [2] * 4, 3, 1.5)], **gains),
        coupled([z1, RBFNetwork.grid([-2] * 4, [2] * 4, 3, 1.5)], **gains),
        dsc([z1, RBFNetwork.grid([-2] * 2, [2] * 2, 5, 1.5)], tau=0.01,
            **gains)]
    T = np.linspace(0, 20, 1001)
    for design in designs:
        loop = closed_loop(plant, design, sinusoid(0.5, 1.0, order=1))
        resp = avscctl.simulate(loop, T, X0=initial_state(loop, [0.2, 0.0]))
        m = tracking_metrics(resp, transient=10.0)
        assert m["max_abs_error"] < 0.01, (design.kind, m)
        assert m["min_psi"] >= 0


def _saddle_loop(tau):
    design = dataclasses.replace(scenario("cstr-dsc").design, tau=(tau,))
    loop = closed_loop(cstr(), design, setpoint(order=1))
    # settle with the constant reference, then polish to the equilibrium
    op = avscctl.analysis.settle(loop, initial_state(loop, [0.3, 1.5]),
                                 [CSTR_SADDLE_X1])
    return loop, op


def test_dsc_loop_holds_the_open_loop_saddle_and_is_stable_there():
    # tau = 0.005: the filter is faster than the step-1 loop it feeds
    loop, op = _saddle_loop(0.005)
    x1 = op.states[loop.state_index["plant_x[0]"]]
    assert x1 == pytest.approx(CSTR_SADDLE_X1, abs=0.01)
    # the open loop is unstable there (one eigenvalue about +0.49) ...
    open_eigs = np.linalg.eigvals(avscctl.linearize(
        cstr(), ([x1, op.states[loop.state_index["plant_x[1]"]]],
                 [0.0])).A)
    assert max(open_eigs.real) > 0.4
    # ... the closed loop is not
    lin = avscctl.linearize(loop, op)
    assert np.all(np.linalg.eigvals(lin.A).real < 0)
    step = avscctl.step_about(loop, op, du=0.005, T=20.0, input="r",
                              output="y")
    assert step.metrics["gain"] == pytest.approx(1.0, abs=0.02)
    assert 0 < step.metrics["RiseTime"] < step.metrics["SettlingTime"] < 20


def test_slow_filter_makes_the_saddle_equilibrium_oscillatory():
    # the default tau = 0.02 is slower than the high-gain step-1 loop
    # ((psi beta)^2/delta ~ 200): linearisation predicts the small limit
    # cycle seen in simulation, a complex pair in the right half plane
    loop, op = _saddle_loop(0.02)
    eigs = np.linalg.eigvals(avscctl.linearize(loop, op).A)
    unstable = eigs[eigs.real > 0]
    assert unstable.size == 2 and np.all(np.abs(unstable.imag) > 10)


