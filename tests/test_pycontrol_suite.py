"""python-control 0.10.2's own tests and examples through `simulate`.

Each case is one that failed through `simulate` and passes with python-
control (``benchmarks/pycontrol_suite.py`` runs the whole suite both
ways): its arguments as python-control's tests give them, its words and
error types, equivalent loops equal, and the examples' parameters (a
boolean switch of an estimator, a block reading ``params.get('m', 1600.)``)
passed on as python-control passes them.
"""

import itertools
import warnings

import control as ct
import control.optimal as opt
import numpy as np
import pytest

import avscctl
from avscctl import simulate
from avscctl.simulation import CompiledPathWarning
from avscctl.simulation.arguments import SMALL_STATES, TIGHT, default_tolerances


def _lag():
    return ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1,
                    name="lag")


# --- rtol >= 1 (python-control's stochsys tests) ---------------------------

def test_rtol_of_one_with_a_solve_ivp_method_as_solve_ivp():
    # stochsys_test.test_indices: RK45 at rtol = atol = 1, max_step 0.01
    T = np.linspace(0, 2, 21)
    options = dict(solve_ivp_kwargs={"method": "RK45", "max_step": 0.01,
                                     "atol": 1, "rtol": 1})
    ours = simulate(_lag(), T, 1.0, 0.0, **options)
    theirs = ct.input_output_response(_lag(), T, 1.0, 0.0, **options)
    assert ours.backend == "python"
    np.testing.assert_allclose(ours.states, theirs.states, rtol=1e-6)
    # CVODES at rtol >= 1 stays refused (it returned zeros as a success)
    for method in (None, "cvodes"):
        with pytest.raises(ValueError, match=r"rtol must be < 1 for CVODES"
                                             r".* a solve_ivp method"):
            simulate(_lag(), T, 1.0, 0.0, method=method, rtol=10.0)


# --- python-control's words and error types -------------------------------

def test_python_controls_words_for_arguments_it_refuses():
    T = np.linspace(0, 1, 10)
    lti = ct.rss(2, 1, 1)
    # timeresp_test.test_timeresp_aliases
    with pytest.raises(TypeError, match=r"multiple values for parameter "
                                        r"`initial_state` \(via X0\)"):
        simulate(lti, T, 1, [1, 2], X0=[1, 1])
    # iosys_test.test_input_output_broadcasting: a piece of the wrong length
    two = ct.nlsys(lambda t, x, u, p: -x + u[:2], None, inputs=3, states=2,
                   name="two")
    with pytest.raises(ValueError, match=r"Input element 1 has inconsistent "
                                         r"shape: U\[1\] has shape \(2, 9\)"):
        simulate(two, T, (np.ones(10), np.ones((2, 9))), [0, 0])
    # iosys_test.test_find_size: a RuntimeError, as python-control's
    wrong = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x[:1],
                     inputs=2, states=2, outputs=2, name="wrong")
    with pytest.raises(RuntimeError, match=r"inconsistent size of outputs; "
                                           r"system specified 2, output "
                                           r"function returned 1"):
        simulate(wrong, T, [0, 1], X0=[0, 0])


def test_a_failed_run_in_python_controls_words_under_drop_in():
    # phaseplot_test.test_phaseplane_errors: phase_plane_plot warns
    # "initial_state=..., " + the message, and its test matches python-
    # control's "solve_ivp failed"; x' = sqrt(1 - t) is NaN after t = 1
    escape = ct.nlsys(lambda t, x, u, p: np.sqrt(1.0 - t) + 0 * x, None,
                      states=1, inputs=0, name="escape")
    T = np.linspace(0, 2, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CompiledPathWarning)
        with avscctl.drop_in():
            said = ct.input_output_response(escape, T, X0=[1.0],
                                            ignore_errors=True).message
        own = simulate(escape, T, X0=[1.0], ignore_errors=True).message
    assert said.startswith("solve_ivp failed: simulation of 'escape' "
                           "failed at t = ")
    # outside drop_in the message is the package's own
    assert own == said[len("solve_ivp failed: "):]


# --- equivalent loops equal -----------------------------------------------

@pytest.mark.parametrize("method", ["nearest", "linear"])
def test_a_gain_scheduled_loop_equals_its_state_space(method):
    # statefbk_test.test_gainsched_1d: the scheduled controller runs on the
    # Python path, the state-space loop exactly; equal to rtol 1e-7
    sys = ct.ss([[-1, 0.1], [0, -2]], [[0], [1]], np.eye(2), 0)
    K, _, _ = ct.lqr(sys, np.eye(2), np.eye(1))
    _, scheduled = ct.create_statefbk_iosystem(
        sys, ([K, K, K], [-1, 0, 1]), gainsched_indices=[0],
        gainsched_method=method)
    fixed = ct.ss(sys.A - sys.B @ K, sys.B, sys.C, 0)
    T, X0 = np.linspace(0, 10, 100), [1.1, 1.1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")     # the Python path, said
        ours = simulate(scheduled, T, 0, X0)
    exact = simulate(fixed, T, 0, X0)
    assert (ours.backend, exact.backend) == ("python", "linear")
    np.testing.assert_allclose(ours.states, exact.states, rtol=1e-7)


def test_small_systems_default_to_tight_tolerances_only_when_none_given():
    assert default_tolerances(None, None, SMALL_STATES) == TIGHT
    assert default_tolerances(None, None, SMALL_STATES + 1) == (1e-6, 1e-8)
    assert default_tolerances(1e-4, None, 2) == (1e-4, 1e-8)
    assert default_tolerances(None, 1e-5, 2) == (1e-6, 1e-5)


def test_shooting_with_an_input_guess_solves_as_python_controls():
    # optimal_test.test_optimal_doc[shooting-5-input-endpoint]: SLSQP
    # stopped ("Inequality constraints incompatible") on the gradients of
    # a run at 1e-6; it converges (not to the endpoint, as python-control)
    def update(t, x, u, params):
        phi = np.clip(u[1], -0.5, 0.5)
        return np.array([np.cos(x[2]) * u[0], np.sin(x[2]) * u[0],
                         (u[0] / 3.0) * np.tan(phi)])

    vehicle = ct.nlsys(update, lambda t, x, u, p: x, states=3, name="car",
                       inputs=("v", "phi"), outputs=("x", "y", "theta"))
    x0, xf, uf = np.array([0., -2., 0.]), np.array([100., 2., 0.]), [10, 0]
    timepts = np.linspace(0, 10, 5)
    guess = np.zeros((2, 5))
    guess[0] = (xf[0] - x0[0]) / 10
    angle = np.arctan2(xf[1] - x0[1], xf[0] - x0[0])
    guess[1, 0], guess[1, -1] = angle / 2.5, -angle / 2.5
    with warnings.catch_warnings(), avscctl.drop_in():
        warnings.simplefilter("ignore")
        result = opt.solve_optimal_trajectory(
            vehicle, timepts, x0, opt.quadratic_cost(
                vehicle, np.diag([0, 0, 0.1]), np.eye(2), x0=xf, u0=uf),
            [opt.input_range_constraint(vehicle, [8, -0.1], [12, 0.1])],
            terminal_cost=opt.quadratic_cost(vehicle, 1000 * np.eye(3), 0,
                                             x0=xf),
            initial_guess=guess, trajectory_method="shooting",
            print_summary=False)
    assert result.success


# --- the examples' parameters ---------------------------------------------

def test_an_estimator_with_a_boolean_correct_parameter():
    # kincar-fusion: python-control's estimator reads params.get('correct',
    # True); params={'correct': False} runs the predictor alone
    sys = ct.ss([[0, 1], [-1, -0.2]], [[0], [1]], [[1, 0]], 0)
    est = ct.create_estimator_iosystem(sys, np.eye(1), np.eye(1))
    T = np.linspace(0, 2, 21)
    U = [np.sin(T), np.zeros_like(T)]           # y, u
    X0 = [[0.5, 0], np.eye(2).ravel()]
    outputs = {}
    for correct in (True, False):
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)
            warnings.simplefilter("ignore", CompiledPathWarning)
            ours = simulate(est, T, U, X0, params={"correct": correct})
        theirs = ct.input_output_response(
            est, T, U, X0, params={"correct": correct},
            solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
        # (6 states: rtol 1e-6 by default)
        np.testing.assert_allclose(ours.outputs, theirs.outputs, rtol=1e-4,
                                   atol=1e-6)
        outputs[correct] = ours.outputs
    # the predictor alone is far from the corrector
    assert np.max(np.abs(outputs[True] - outputs[False])) > 0.1
    # a switch of a user's own block, declared or read, is passed on too
    switch = ct.nlsys(lambda t, x, u, p: -x if p.get("on", True) else 0 * x,
                      None, inputs=0, states=1, name="switch")
    with warnings.catch_warnings():
        # (the trace holds declared parameters only: it is checked, and
        # the Python path runs the switch)
        warnings.simplefilter("ignore", CompiledPathWarning)
        off = simulate(switch, [0, 1], X0=[1.0], params={"on": False})
    np.testing.assert_allclose(off.states[0], [1.0, 1.0])


def _motor_torque(omega, params):
    # a helper the block calls: its names are read too
    Tm, wm = params.get("Tm", 190.), params.get("omega_m", 420.)
    return np.clip(Tm * (1 - 0.4 * (omega / wm - 1) ** 2), 0, None)


def _vehicle_update(t, x, u, params):
    m = params.get("m", 1600.)
    force = 10 * u[0] * _motor_torque(10 * x[0], params)
    return [(force - 0.5 * 1.3 * 0.32 * 2.4 * x[0] * abs(x[0])) / m]


def test_a_block_reading_params_with_defaults_is_not_warned_about():
    # cruise-control: the vehicle declares no parameters and reads
    # params.get('m', 1600.); no "which no block has" warning for 'm'
    vehicle = ct.nlsys(_vehicle_update, None, inputs="u", states="v",
                       outputs="v", name="vehicle")
    ctrl = ct.nlsys(None, lambda t, x, u, p: [0.5 * (20 - u[0])],
                    inputs="v", outputs="u", name="ctrl")
    cruise = ct.interconnect([vehicle, ctrl], inputs=[], outputs="v",
                             name="cruise")
    T = np.linspace(0, 10, 11)
    params = {"m": 1000., "Tm": 150.}
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        warnings.simplefilter("ignore", CompiledPathWarning)
        ours = simulate(cruise, T, X0=[18.0], params=params)
    theirs = ct.input_output_response(
        cruise, T, X0=[18.0], params=params,
        solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    np.testing.assert_allclose(ours.outputs, theirs.outputs, rtol=1e-6)
    # a name no function reads is still said, with the near one
    with pytest.warns(UserWarning, match=r"params names \['mm'\], which no "
                                         r"block of 'cruise' has"):
        simulate(cruise, T, X0=[18.0], params={"mm": 1000.})


def test_a_reversed_phase_plot_system_reads_its_loops_names():
    # phase_plane_plot's reversed system calls the loop's update: the
    # names its blocks read are known (no warning for 'umax')
    def pend(t, x, u, params):
        umax = params.get("umax", 1)
        return [x[1], -0.5 * x[1] + np.sin(x[0] + np.clip(u[0], -umax, umax))]

    invpend = ct.nlsys(pend, states=["theta", "thdot"], inputs="tau",
                       outputs=["theta", "thdot"], name="invpend")
    ctrl = ct.nlsys(None, lambda t, x, u, p: -p.get("kp", 1) * u[0],
                    inputs="theta", outputs="tau", name="p_ctrl")
    loop = ct.interconnect([invpend, ctrl], inputs=[],
                           outputs=["theta", "thdot"], name="loop")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        warnings.simplefilter("ignore", CompiledPathWarning)
        with avscctl.drop_in():
            ct.phase_plane_plot(loop, [-1, 1, -1, 1], 1, gridspec=[2, 2],
                                params={"kp": 2, "umax": 2})
    import matplotlib.pyplot as plt
    plt.close("all")


def test_gain_points_of_python_controls_unicycle_still_run():
    # the scheduled unicycle of statefbk_test (3 states): tight defaults
    def update(t, x, u, params):
        return np.array([np.cos(x[2]) * u[0], np.sin(x[2]) * u[0], u[1]])

    unicycle = ct.nlsys(update, None, inputs=["v", "phi"],
                        outputs=["x", "y", "theta"], states=3, params={"a": 1})
    points = list(itertools.product([1, 5, 10], np.linspace(0, np.pi / 2, 4)))
    gains = [np.array(ct.lqr(unicycle.linearize([0, 0, a], [s, 0]),
                             np.eye(3), np.eye(2))[0]) for s, a in points]
    _, loop = ct.create_statefbk_iosystem(unicycle, (gains, points),
                                          gainsched_indices=[3, 2])
    T = np.linspace(0, 10, 50)
    Xd = np.vstack([10 * np.cos(T / 20 * np.pi + 1.5 * np.pi),
                    10 * np.sin(T / 20 * np.pi + 1.5 * np.pi) + 10,
                    T / 20 * np.pi])
    Ud = np.vstack([np.full_like(T, 5 * np.pi / 10), np.full_like(T, np.pi / 20)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = simulate(loop, T, [Xd, Ud], Xd[:, 0] - 0.1)
    np.testing.assert_allclose(resp.states[:, -1], Xd[:, -1], atol=1e-2,
                               rtol=1e-2)
