"""simulate for every call python-control documents for
input_output_response: lists of systems, evaluation times of discrete and
continuous systems, its warnings and words, and its own callers
(control.optimal) with simulate in its place."""

import math
import warnings

import control as ct
import control.optimal as opt
import numpy as np
import pytest

from avscctl import simulate
from avscctl.simulation.backends import CompiledPathWarning

LAG = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name="lag")
OSC = ct.ss([[0, 1], [-1, -0.1]], [[0], [1]], np.eye(2), 0, name="osc")


def test_a_list_of_systems_gives_a_time_response_list():
    other = ct.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]], name="fast")
    T = np.linspace(0, 2, 21)
    ours = simulate([LAG, other], T, 1.0)
    theirs = ct.input_output_response([LAG, other], T, 1.0)
    assert isinstance(ours, ct.TimeResponseList) and len(ours) == 2
    assert [r.sysname for r in ours] == ["lag", "fast"]
    for r, a in zip(ours, (1.0, 2.0)):
        np.testing.assert_allclose(r.outputs, (1 - np.exp(-a * T)) / a,
                                   atol=1e-9)          # the exact answer
    assert all(np.array_equal(r.time, s.time) for r, s in zip(ours, theirs))


def test_continuous_t_eval_none_gives_the_solver_steps():
    # python-control returns solve_ivp's own steps (RK45, its tolerances);
    # so do we, with our values there
    ours = simulate(LAG, [0.0, 2.0], 1.0, t_eval=None)
    theirs = ct.input_output_response(LAG, [0.0, 2.0], 1.0, t_eval=None)
    np.testing.assert_array_equal(ours.time, theirs.time)
    np.testing.assert_allclose(ours.outputs, 1 - np.exp(-ours.time),
                               atol=1e-9)


def test_t_eval_in_solve_ivp_kwargs_as_python_control():
    T = np.linspace(0, 2, 5)
    times = np.array([0.5, 1.0, 1.7])
    ours = simulate(LAG, T, 1.0, solve_ivp_kwargs={"t_eval": times})
    np.testing.assert_array_equal(ours.time, times)
    with pytest.raises(ValueError, match="t_eval specified more than once"):
        simulate(LAG, T, 1.0, t_eval=times, solve_ivp_kwargs={"t_eval": times})


@pytest.mark.parametrize("t_eval", ["T", "array", None])
def test_discrete_evaluation_times_as_python_control(t_eval):
    sysd = ct.ss([[0.9, 0.1], [0.0, 0.7]], [[0.0], [0.1]], [[1.0, 0.0]],
                 [[0.0]], dt=0.1, name="d")
    T = np.arange(0, 1.01, 0.1)
    U = np.sin(T)
    times = {"T": "T", "array": T.copy(), None: None}[t_eval]
    ours = simulate(sysd, T, U, [1.0, 0.0], t_eval=times)
    theirs = ct.input_output_response(sysd, T, U, [1.0, 0.0], t_eval=times)
    np.testing.assert_array_equal(ours.time, theirs.time)
    np.testing.assert_allclose(ours.outputs, theirs.outputs, rtol=1e-14)
    np.testing.assert_allclose(ours.states, theirs.states, rtol=1e-14)


def test_python_control_words_and_warnings():
    T = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match=r"Parameter `U`: Wrong shape "
                       r"\(rows, columns\): \(2, 5\). Expected: \(5,\) or "
                       r"\(1, 5\)."):
        simulate(LAG, T, np.ones((2, 5)))
    with pytest.raises(TypeError, match="Parameter `U`: Wrong element data "
                       "type"):
        simulate(LAG, T, "x")
    for legacy, name in (("u", "inputs"), ("x0", "initial_state")):
        with pytest.warns(PendingDeprecationWarning,
                          match=f"alias `{legacy}` is legacy name; use "
                                f"`{name}` instead"):
            simulate(LAG, T, **{legacy: 1.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(LAG, T, U=1.0, X0=0.0)       # aliases: no warning


def test_lti_solved_exactly_on_any_grid():
    # the linear backend: the exact solution at the time points, so two
    # grids of the same piecewise-linear input agree at their common times
    rng = np.random.default_rng(4)
    A = rng.standard_normal((4, 4))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(4)
    sys4 = ct.ss(A, rng.standard_normal((4, 1)), rng.standard_normal((1, 4)),
                 0.0)
    knots = np.array([0.0, 2.5, 5.0, 7.5, 10.0])
    u_knots = np.array([0.0, 1.0, -0.5, 0.3, 0.0])
    fine = np.linspace(0.0, 10.0, 21)         # the knots among its points
    a = simulate(sys4, knots, u_knots, np.ones(4))
    b = simulate(sys4, fine, np.interp(fine, knots, u_knots), np.ones(4))
    assert a.backend == "linear" and b.backend == "linear"
    common = np.isin(fine, knots)
    np.testing.assert_allclose(b.outputs[common], a.outputs, rtol=1e-12,
                               atol=1e-12)
    # a second method: python-control at tight tolerances
    ref = ct.input_output_response(sys4, fine, np.interp(fine, knots,
                                                         u_knots),
                                   np.ones(4), solve_ivp_method="RK45",
                                   solve_ivp_kwargs=dict(rtol=1e-11,
                                                         atol=1e-13))
    np.testing.assert_allclose(b.outputs, ref.outputs, atol=1e-8)


def _shooting(sys, T, x0):
    cost = opt.quadratic_cost(sys, np.eye(2), np.eye(1))
    saved = ct.input_output_response
    ct.input_output_response = simulate          # simulate in its place
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return opt.solve_optimal_trajectory(
                sys, T, x0, cost, trajectory_method="shooting",
                print_summary=False)
    finally:
        ct.input_output_response = saved


def test_optimal_control_through_simulate_near_the_lqr_cost():
    # python-control's optimal control differences the simulation: on an
    # LTI system it now sees exact, smooth answers (its cost was 20.5 % off
    # the issue's bound with CVODES' noise in it)
    x0 = [1.0, 0.0]
    K, S, _ = ct.lqr(OSC, np.eye(2), np.eye(1))
    lqr = float(np.array(x0) @ S @ np.array(x0))
    res = _shooting(OSC, np.linspace(0, 5, 5), x0)
    assert res.cost <= 1.2 * lqr
    # discrete time: the same answer as python-control's own simulation
    sysd = ct.c2d(OSC, 0.5)
    Td = np.arange(0, 5.01, 0.5)
    ours = _shooting(sysd, Td, x0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = opt.solve_optimal_trajectory(
            sysd, Td, x0, opt.quadratic_cost(sysd, np.eye(2), np.eye(1)),
            trajectory_method="shooting", print_summary=False)
    assert ours.cost == pytest.approx(theirs.cost, rel=1e-9)


@pytest.mark.slow
def test_mpc_controller_through_simulate_as_python_control():
    # create_mpc_iosystem: a discrete-time controller that solves an
    # optimal problem (by simulating its model) at every step; the closed
    # loop with simulate in python-control's place gives its answer
    sysd = ct.c2d(OSC, 0.2)
    plant = ct.ss(sysd.A, sysd.B, sysd.C, sysd.D, 0.2, name="plant",
                  inputs="u", outputs=["y0", "y1"], states=2)
    cost = opt.quadratic_cost(plant, np.eye(2), 0.1 * np.eye(1))
    mpc = opt.create_mpc_iosystem(
        plant, np.arange(0, 1.01, 0.2), cost,
        [opt.input_range_constraint(plant, -1, 1)], name="mpc")
    loop = ct.interconnect([plant, mpc], inputs=[], outputs=["y0", "y1", "u"],
                           name="loop")
    T = np.arange(0, 4.01, 0.2)
    X0 = np.concatenate([[1.0, 0.0], np.zeros(loop.nstates - 2)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = ct.input_output_response(loop, T, 0, X0)
        saved = ct.input_output_response
        ct.input_output_response = simulate
        try:
            ours = simulate(loop, T, 0, X0)
        finally:
            ct.input_output_response = saved
    np.testing.assert_allclose(ours.outputs, theirs.outputs, atol=1e-10)
    assert np.max(np.abs(ours.outputs[2])) <= 1.0 + 1e-9   # the constraint


def test_drop_in_reaches_python_controls_own_callers():
    import importlib

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import avscctl
    from avscctl import _pycontrol
    osc = ct.nlsys(lambda t, x, u, p: [x[1], -x[0] - 0.5 * x[1] + u[0]],
                   None, inputs=1, states=2, outputs=2, name="osc_nl")
    T = np.linspace(0, 5, 51)
    homes = [importlib.import_module(m) for m in _pycontrol.IOR_HOMES]
    before = [m.input_output_response for m in homes]

    def lines(plot):
        return [ln.get_xydata() for ax in np.ravel(plot.axes)
                for ln in ax.get_lines()]

    theirs_plot = lines(ct.phase_plane_plot(osc, [-1, 1, -1, 1], 1.0,
                                            plot_streamlines=True))
    plt.close("all")
    with avscctl.drop_in():
        assert all(m.input_output_response is simulate for m in homes)
        forced = ct.forced_response(osc, T, np.ones(T.size), [0, 0])
        ours_plot = lines(ct.phase_plane_plot(osc, [-1, 1, -1, 1], 1.0,
                                              plot_streamlines=True))
        plt.close("all")
    assert [m.input_output_response for m in homes] == before
    # forced_response of an nlsys went through simulate: its response
    # says so, and gives x'' + 0.5 x' + x = 1 from rest
    assert forced.backend == "casadi"
    w = np.sqrt(1 - 0.0625)
    exact = 1 - np.exp(-0.25 * T) * (np.cos(w * T) + 0.25 / w * np.sin(w * T))
    np.testing.assert_allclose(forced.outputs[0], exact, atol=1e-5)
    # the phase portrait: the same streamlines to the plot's resolution
    assert len(ours_plot) == len(theirs_plot) > 0
    for a, b in zip(ours_plot, theirs_plot):
        if a.shape == b.shape and a.size:
            assert np.max(np.abs(a - b)) < 0.05
    # restored after an exception too
    with pytest.raises(RuntimeError), avscctl.drop_in():
        raise RuntimeError("inside")
    assert [m.input_output_response for m in homes] == before


def test_collocation_through_drop_in_as_python_control():
    # collocation evaluates the dynamics, not the simulation: the same
    # answer under drop_in (python-control has no discrete collocation)
    import avscctl
    T = np.linspace(0, 5, 11)
    cost = opt.quadratic_cost(OSC, np.eye(2), np.eye(1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = opt.solve_optimal_trajectory(
            OSC, T, [1.0, 0.0], cost, trajectory_method="collocation",
            print_summary=False)
        with avscctl.drop_in():
            ours = opt.solve_optimal_trajectory(
                OSC, T, [1.0, 0.0], cost, trajectory_method="collocation",
                print_summary=False)
    assert ours.success and ours.cost == pytest.approx(theirs.cost,
                                                       rel=1e-12)
    K, S, _ = ct.lqr(OSC, np.eye(2), np.eye(1))
    assert ours.cost <= 1.2 * float(S[0, 0])          # x0 = [1, 0]


def test_a_complex_parameter_takes_the_python_path_and_says_so():
    # (it raised TypeError from float() on the compiled path's check, with
    # backend="auto" too); python-control takes complex parameters (the
    # steering example's poles)
    blk = ct.nlsys(lambda t, x, u, p: [-abs(p["pole"]) * x[0] + u[0]], None,
                   inputs=1, outputs=1, states=1, params={"pole": -1 + 1j},
                   name="b")
    T = np.linspace(0, 5, 51)
    with pytest.warns(CompiledPathWarning, match="'pole' is complex"):
        resp = simulate(blk, T, 1.0)
    ref = ct.input_output_response(blk, T, 1.0, solve_ivp_kwargs=dict(
        rtol=1e-10, atol=1e-12))
    np.testing.assert_allclose(resp.outputs, ref.outputs, atol=1e-6)
    # a real value given at the call traces; a complex one at the call of
    # a loop traced with a real one takes the Python path as well
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        simulate(blk, T, 1.0, params={"pole": -2.0})
    with pytest.warns(CompiledPathWarning, match="pole"):
        simulate(blk, T, 1.0, params={"pole": -2.0 + 1j})


@pytest.mark.slow
def test_numpy_array_idioms_of_a_users_block_trace():
    # python-control's examples unpack signal vectors (``x, y, theta =
    # x``) and reshape a state into a matrix (``x[6:].reshape(6, 6)``, row
    # major): on a CasADi column the first raises and the second is column
    # major; the block is traced on an array of scalar symbols then (it took
    # the Python path before). Compared with input_output_response.
    def plant_update(t, x, u, params):
        position, speed = x                              # unpacking
        return np.array([speed, -2.0 * position - 0.3 * speed + u[0]])

    def plant_output(t, x, u, params):
        position, speed = x
        return np.array([position])

    def covariance_update(t, x, u, params):
        P = x.reshape(2, 2)                              # row major
        A = np.array([[0.0, 1.0], [-1.0, -0.5 - 0.1 * u[0]]])
        return (A @ P + P @ A.T + np.diag([0.0, 1.0])).reshape(-1)

    plant = ct.nlsys(plant_update, plant_output, inputs=["u"],
                     outputs=["y"], states=2, name="plant")
    cov = ct.nlsys(covariance_update, lambda t, x, u, p: x[:1],
                   inputs=["y"], outputs=["p0"], states=4, name="cov")
    # a feedback through the unpacking output: its feedthrough is read on
    # the scalar symbols too (no output depends on u)
    ctrl = ct.nlsys(None, lambda t, x, u, p: np.array([-u[0] + u[1]]),
                    inputs=["y", "r"], outputs=["u"], name="ctrl")
    loop = ct.interconnect([plant, cov, ctrl], inputs=["r"],
                           outputs=["y", "p0"])
    T = np.linspace(0, 5, 201)
    U = np.sin(T)
    X0 = [0.1, 0.0, 1.0, 0.2, 0.3, 0.5]        # P(0) not symmetric
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        resp = simulate(loop, T, U, X0, rtol=1e-10, atol=1e-12)
    assert resp.backend == "casadi"
    ref = ct.input_output_response(loop, T, U, X0, solve_ivp_method="LSODA",
                                   solve_ivp_kwargs=dict(rtol=1e-10,
                                                         atol=1e-12))
    np.testing.assert_allclose(resp.outputs, ref.outputs, atol=1e-7)


@pytest.mark.parametrize("output", [
    # float() of a symbol is NaN in CasADi: the block read as without
    # feedthrough, both paths ran it before its input (outputs 0)
    lambda t, x, u, p: [2 * np.asarray(u, dtype=float)[0]],
    lambda t, x, u, p: [2 * math.sin(u[0]) + 2 * u[0] - 2 * math.sin(u[0])],
])
def test_a_block_that_floats_a_signal_is_run_as_python_control_runs_it(
        output):
    stat = ct.nlsys(None, output, inputs=["r"], outputs=["v"], name="stat")
    lag = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0]], None, inputs=["v"],
                   outputs=["y"], states=1, name="lag")
    loop = ct.interconnect([stat, lag], inputs=["r"], outputs=["y"])
    T = np.linspace(0, 2, 5)
    ref = ct.input_output_response(loop, T, 1.0, solve_ivp_kwargs=dict(
        rtol=1e-10, atol=1e-12)).outputs
    with pytest.warns(CompiledPathWarning):
        auto = simulate(loop, T, 1.0, rtol=1e-10, atol=1e-12)
    python = simulate(loop, T, 1.0, backend="python", rtol=1e-10,
                      atol=1e-12)
    for resp in (auto, python):
        np.testing.assert_allclose(resp.outputs, ref, atol=1e-8)
    assert ref[-1] > 1.7                       # 2 (1 - exp(-2))


def test_the_trace_check_covers_the_outputs():
    # SX.reshape((2, 2)) is column major: an output that traces but
    # computes another matrix than numpy's is caught at the outputs (only
    # the derivative was checked)
    blk = ct.nlsys(lambda t, x, u, p: -x + u[0],
                   lambda t, x, u, p: x.reshape((2, 2)) @ np.array([1.0, 0]),
                   inputs=1, outputs=2, states=4, name="b")
    T = np.linspace(0, 1, 3)
    X0 = [1.0, 2.0, 3.0, 4.0]
    with pytest.warns(CompiledPathWarning, match="on the output 'y\\[1\\]'"):
        resp = simulate(blk, T, 0.0, X0, rtol=1e-10, atol=1e-12)
    ref = ct.input_output_response(blk, T, 0.0, X0, solve_ivp_kwargs=dict(
        rtol=1e-10, atol=1e-12))
    np.testing.assert_allclose(resp.outputs, ref.outputs, atol=1e-8)
