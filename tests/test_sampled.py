"""Discrete-time systems and sampled-data (hybrid) loops in simulate."""

import control as ct
import numpy as np
import pandas as pd
import pytest

from avscctl import simulate
from avscctl.simulation import sampled

RK = dict(solve_ivp_method="RK45", solve_ivp_kwargs=dict(rtol=1e-11,
                                                         atol=1e-13))


# --- discrete-time python-control systems: python-control's answer --------

def _discrete_loop(dt=0.1):
    plant = ct.nlsys(lambda t, x, u, p: [0.9 * x[0] + 0.2 * np.sin(x[0])
                                         + 0.1 * u[0]],
                     lambda t, x, u, p: [x[0]], inputs=["u"], outputs=["y"],
                     states=1, dt=dt, name="plant")
    ctrl = ct.nlsys(lambda t, x, u, p: [x[0] + (u[0] - u[1])],
                    lambda t, x, u, p: [0.5 * (u[0] - u[1]) + 0.05 * x[0]],
                    inputs=["r", "y"], outputs=["u"], states=1, dt=dt,
                    name="ctrl")
    return ct.interconnect([plant, ctrl], inplist=["ctrl.r"], inputs=["r"],
                           outlist=["plant.y", "ctrl.u"],
                           outputs=["y", "u"], dt=dt, name="dloop")


def test_discrete_time_systems_give_python_controls_answer_exactly():
    T = np.arange(0, 10.05, 0.1)
    r = np.sin(0.3 * T)
    loop = _discrete_loop()
    ours = simulate(loop, T, r, [0.2, 0.0])
    theirs = ct.input_output_response(loop, T, r, [0.2, 0.0])
    np.testing.assert_array_equal(ours.outputs, theirs.outputs)
    np.testing.assert_array_equal(ours.states, theirs.states)
    ss = ct.ss([[0.5, 0.1], [0.0, 0.8]], [[0.0], [1.0]], [[1.0, 0.0]],
               [[0.0]], dt=0.1)
    np.testing.assert_array_equal(
        simulate(ss, T, 1.0, [1.0, 0.0]).outputs,
        ct.input_output_response(ss, T, 1.0, [1.0, 0.0]).outputs)
    with pytest.raises(ValueError, match="must be equal to sampling time "
                       ".*the sample period"):
        simulate(loop, np.arange(0, 1, 0.05), 0.0, 0.0)


# --- a continuous plant with a sampled controller ---------------------------

def _plant(a=-0.5, b=2.0):
    # x' = a x + b u, y = x
    return ct.nlsys(lambda t, x, u, p: [a * x[0] + b * u[0]],
                    lambda t, x, u, p: [x[0]], inputs=["u"], outputs=["y"],
                    states=1, name="plant")


def _hybrid(controller):
    return ct.interconnect([_plant(), controller], inplist=["ctrl.r"],
                           inputs=["r"], outlist=["plant.y", "ctrl.u"],
                           outputs=["y", "u"], name="hybrid")


def test_a_sampled_gain_is_exact_at_the_instants():
    a, b, K, r, h = -0.5, 2.0, 1.5, 1.0, 0.2
    gain = ct.nlsys(None, lambda t, x, u, p: [K * (u[0] - u[1])],
                    inputs=["r", "y"], outputs=["u"], dt=h, name="ctrl")
    loop = _hybrid(sampled(gain))
    T = np.arange(0, 6.0001, h)
    resp = simulate(loop, T, r, [0.3, 0.0], **RK)
    # the exact discretisation of the plant under a zero-order hold
    x, xs, us = 0.3, [], []
    for _ in T:
        u = K * (r - x)
        xs.append(x)
        us.append(u)
        x = np.exp(a * h) * x + (np.exp(a * h) - 1) / a * b * u
    np.testing.assert_allclose(resp.outputs[0], xs, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(resp.outputs[1], us, rtol=1e-9, atol=1e-12)
    # between the instants the control is held
    fine = simulate(loop, np.linspace(0, 1.0, 101), r, [0.3, 0.0], **RK)
    u = fine.outputs[1]
    np.testing.assert_array_equal(u[:20], u[0])        # held over [0, 0.2)
    assert u[20] != u[0]


@pytest.mark.slow
def test_a_hybrid_loop_converges_to_the_continuous_loop_at_rate_h():
    ki, kp = 1.0, 0.8
    # continuous PI: z' = e, u = kp e + ki z
    cont = ct.nlsys(lambda t, x, u, p: [u[0] - u[1]],
                    lambda t, x, u, p: [kp * (u[0] - u[1]) + ki * x[0]],
                    inputs=["r", "y"], outputs=["u"], states=1, name="ctrl")
    T = np.linspace(0, 8, 81)
    ref = simulate(_hybrid(cont), T, 1.0, [0.0, 0.0], **RK).outputs[0]
    errors = []
    for h in (0.02, 0.01, 0.005):
        # Euler: z_{k+1} = z_k + h e_k
        disc = ct.nlsys(lambda t, x, u, p, h=h: [x[0] + h * (u[0] - u[1])],
                        lambda t, x, u, p: [kp * (u[0] - u[1]) + ki * x[0]],
                        inputs=["r", "y"], outputs=["u"], states=1, dt=h,
                        name="ctrl")
        y = simulate(_hybrid(sampled(disc)), T, 1.0, [0.0, 0.0, 0.0],
                     **RK).outputs[0]
        errors.append(np.max(np.abs(y - ref)))
    assert errors[0] < 0.05
    rates = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(1.8 < q < 2.2 for q in rates), (errors, rates)


def test_sampled_blocks_and_their_limits():
    gain = ct.nlsys(None, lambda t, x, u, p: [u[0] - u[1]],
                    inputs=["r", "y"], outputs=["u"], dt=0.1, name="ctrl")
    blk = sampled(gain)
    assert blk.sample_period == 0.1 and blk.state_labels == ["u_held"]
    assert blk.direct_feedthrough is False
    loop = _hybrid(blk)
    # compiled on the sample instants, the same as the Python path
    on = simulate(loop, np.linspace(0, 1, 11), 1.0, [0.3, 0.0],
                  backend="casadi", rtol=1e-10, atol=1e-12)
    off = simulate(loop, np.linspace(0, 1, 11), 1.0, [0.3, 0.0],
                   backend="python", rtol=1e-10, atol=1e-12)
    assert on.backend == "casadi" and off.backend == "python"
    np.testing.assert_allclose(on.outputs, off.outputs, rtol=1e-7,
                               atol=1e-9)
    with pytest.raises(ValueError, match="not sample instants"):
        simulate(loop, [0, 0.05, 1], 1.0, [0.0, 0.0], backend="casadi")
    with pytest.raises(ValueError, match="dt is needed"):
        sampled(_plant())
    assert sampled(_plant(), 0.05).sample_period == 0.05


# --- sampled AVSC controllers ----------------------------------------------

def _sampled_run(name, dt, horizon):
    import warnings

    import avscctl
    from avscctl.metrics import tracking_metrics
    from avscctl.scenarios import scenario
    sc = scenario(name)
    sc = sc if horizon is None else sc.with_horizon(horizon)
    continuous = sc.run().metrics
    plant = sc.plant_factory(**sc.plant_params)
    ref = sc.reference_factory(**sc.reference_params)
    loop = avscctl.closed_loop(plant, sc.design, ref, dt=dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = simulate(loop, sc.timepts, X0=avscctl.initial_state(
            loop, sc.x0), rtol=1e-8, atol=1e-10)
    return sc, loop, resp, tracking_metrics(resp, transient=sc.transient), \
        continuous


@pytest.mark.parametrize("name", ["cstr-dsc", "shaft-dsc"])
@pytest.mark.slow
def test_a_sampled_avsc_loop_tracks_within_twice_the_continuous_error(name):
    # the scenario's whole run (cstr-dsc: 50 s, shaft-dsc: 10 s)
    sc, loop, resp, sampled_m, continuous = _sampled_run(name, 1e-3, None)
    assert sampled_m["max_abs_error"] < 2 * continuous["max_abs_error"]
    # (measured: within 0.3 % of the continuous error at dt = 1e-3)
    assert sampled_m["max_abs_error"] == pytest.approx(
        continuous["max_abs_error"], rel=0.05)
    assert "controller_u_held" in loop.state_labels


def test_the_controller_object_gives_the_sampled_loops_u():
    from avscctl.controllers.sampled import SampledController
    from avscctl.metrics import signal
    dt = 1e-3
    sc, loop, _, _, _ = _sampled_run("cstr-dsc", dt, 0.1)
    import avscctl
    T = np.arange(0, 0.5 + dt / 2, dt)                # the sample instants
    resp = simulate(loop, T, X0=avscctl.initial_state(loop, sc.x0),
                    rtol=1e-8, atol=1e-10)
    ctrl = sc.design.controller(dt)
    assert isinstance(ctrl, SampledController)
    us = []
    for k in range(T.size):
        meas = {s: signal(resp, s)[k] for s in ("x[0]", "x[1]")}
        ref = {s: signal(resp, s)[k] for s in ("yd[0]", "yd[1]")}
        us.append(ctrl.step(meas, ref))
    np.testing.assert_allclose(us, signal(resp, "u"), rtol=1e-12,
                               atol=1e-12)
    # reset starts again from the design's initial state
    ctrl.reset()
    assert ctrl.step({"x[0]": 0.3, "x[1]": 1.5},
                     [signal(resp, "yd[0]")[0], signal(resp, "yd[1]")[0]]) \
        == pytest.approx(us[0], rel=1e-12)
    with pytest.raises(ValueError, match="measurements lacks"):
        ctrl.step({"x[0]": 0.3}, [0.4, 0.0])


@pytest.mark.slow
def test_the_sample_period_study_finds_the_largest_period():
    from avscctl.studies.sampling import sample_period_table
    table = sample_period_table(["cstr-dsc"], periods=(1e-3, 1e-1),
                                horizon=2.0, workers=2)
    row = table.iloc[0]
    assert row["0.001"] == pytest.approx(row["continuous"], rel=0.02)
    assert np.isnan(row["0.1"])                   # diverges
    assert row["largest_2x"] == 1e-3
    # the same table run in this process
    pd.testing.assert_frame_equal(table, sample_period_table(
        ["cstr-dsc"], periods=(1e-3, 1e-1), horizon=2.0, workers=1))
