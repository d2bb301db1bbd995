"""avscctl.simulate: the fused simulator against python-control and closed forms."""

import importlib
import time
import warnings

import control as ct
import numpy as np
import pytest
import scipy.integrate

from avscctl.controllers import coupled, decoupled, dsc
from avscctl.loop import closed_loop, initial_state
from avscctl.plants import cstr
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid
from avscctl.scenarios import scenario, scenario_names
from avscctl.namespaces import FLOATS, casadi_available
from avscctl.simulation import SimulationError, simulate
from avscctl.simulation.plan import Plan as _Plan

_drivers = importlib.import_module("avscctl.simulation.drivers")
_plan_module = importlib.import_module("avscctl.simulation.plan")

N1 = RBFNetwork.grid([0, 0], [1, 1], 5, 0.5)
T_SHORT = np.linspace(0.0, 5.0, 101)     # short horizon: fast tests
TIGHT = dict(rtol=1e-8, atol=1e-10)


def make_loop(kind):
    """The CSTR loops of the brief: DSC, decoupled and coupled designs."""
    ref = sinusoid(0.1, 0.5, offset=0.4472, order=1)
    if kind == "dsc":
        n2 = RBFNetwork.grid([0, 0], [5, 5], 5, 1.5)
        design = dsc([N1, n2], k=2, gamma=0.5, sigma=0.05, delta=0.05,
                     tau=0.02)
    else:
        n2 = RBFNetwork.grid([-1] * 4, [3] * 4, 3, 1.5)
        factory = decoupled if kind == "decoupled" else coupled
        design = factory([N1, n2], k=2, gamma=0.5, sigma=0.05, delta=0.05)
    loop = closed_loop(cstr(), design, ref)
    return loop, initial_state(loop, [0.3, 1.5])


# Horizon of the comparisons at rtol 1e-8: the backstepping loops get
# expensive for python-control past 2 s (35 s of LSODA work for 5 s).
HORIZON = {"dsc": 5.0, "decoupled": 2.0, "coupled": 2.0}


@pytest.fixture(scope="module", params=list(HORIZON))
def loop_x0(request):
    return make_loop(request.param) + (
        np.linspace(0.0, HORIZON[request.param], 101),)


@pytest.fixture(scope="module")
def dsc_loop():
    return make_loop("dsc")


def blow_up():
    # x' = x^2 from x(0) = 1: x = 1 / (1 - t), infinite at t = 1
    return ct.nlsys(lambda t, x, u, p: x ** 2, None, inputs=0, states=1,
                    name="blow")


# --- agreement with python-control -------------------------------------

#: The paths of simulate: compiled where CasADi is installed, and Python.
SIM_BACKENDS = ["python"] + (["casadi"] if casadi_available() else [])


def _outputs_at_states(loop, resp, backend):
    """simulate's outputs are python-control's outputs at its states: to
    rounding on the Python path (the same block functions); to 1e-8 of
    each signal's range on the compiled path (the trace sums in another
    order, and the high-gain u amplifies rounding)."""
    loop._update_params(None)
    u0 = np.zeros(loop.ninputs)
    expected = np.column_stack([loop.output(t, x, u0) for t, x in
                                zip(resp.time, resp.states.T)])
    if backend == "python":
        np.testing.assert_allclose(resp.outputs, expected, rtol=1e-12,
                                   atol=1e-12)
    else:
        scale = np.max(np.abs(expected), axis=1, keepdims=True) + 1e-12
        assert np.all(np.abs(resp.outputs - expected) <= 1e-8 * scale)


@pytest.mark.parametrize("backend", SIM_BACKENDS)
@pytest.mark.slow
def test_loops_match_input_output_response(loop_x0, backend):
    loop, X0, T = loop_x0
    fast = simulate(loop, T, X0=X0, backend=backend, **TIGHT)
    assert fast.backend == backend
    ref = ct.input_output_response(loop, T, 0, X0,
                                   solve_ivp_method="LSODA",
                                   solve_ivp_kwargs=TIGHT)
    # Same ODE at rtol 1e-8, by LSODA driven differently (point to point,
    # step by step) or by CVODES: the states are each up to 2e-6 of their
    # range off the exact solution (against Radau at 1e-12, measured), so
    # they agree to 1e-5 of it
    scale = np.max(np.abs(ref.states), axis=1, keepdims=True)
    assert np.all(np.abs(fast.states - ref.states) <= 1e-5 * scale)
    # (Compared with ref.outputs directly, the high-gain u would amplify
    # the state difference: 2e-4 of its range, and so it is off the exact u.)
    _outputs_at_states(loop, fast, backend)
    np.testing.assert_array_equal(fast.time, T)
    assert fast.success and ref.success


# Half a second of each (the fast transients of the start: the filters,
# observers and adaptation at their quickest); the costliest for
# python-control at rtol 1e-8 shorter
EVERY_HORIZON = {"shaft4-dsc": 0.03}   # python-control: 0.9 s (0.1: 11 s)


@pytest.mark.parametrize("name", scenario_names())
@pytest.mark.slow
def test_every_scenario_matches_input_output_response(name):
    sc = scenario(name)
    T = np.linspace(0.0, EVERY_HORIZON.get(name, 0.5), 101)
    loop, X0 = sc.system, sc.initial_state
    theirs = ct.input_output_response(loop, T, 0, X0,
                                      solve_ivp_method="LSODA",
                                      solve_ivp_kwargs=TIGHT)
    scale = np.max(np.abs(theirs.states), axis=1, keepdims=True)
    for backend in SIM_BACKENDS:
        ours = simulate(loop, T, X0=X0, backend=backend, **TIGHT)
        assert ours.backend == backend
        assert ours.output_labels == theirs.output_labels
        # measured: at most 6e-6 of a state's range (shaft-dsc); states
        # that barely move (the far masses of a long shaft in its first
        # second) to 10x the absolute tolerance
        assert np.all(np.abs(ours.states - theirs.states)
                      <= 2e-5 * scale + 10 * TIGHT["atol"]), backend
        _outputs_at_states(loop, ours, backend)


def test_fused_rhs_equals_python_control_rhs(loop_x0):
    # Second method: python-control's fixed-point evaluation of the loop
    loop, X0, _ = loop_x0
    loop._update_params(None)
    plan = _Plan(loop, loop.ninputs)
    rng = np.random.default_rng(7)
    u = np.zeros(loop.ninputs)
    for _ in range(5):
        x = X0 + 0.2 * rng.standard_normal(X0.size)
        t = rng.uniform(0.0, 10.0)
        np.testing.assert_allclose(plan.rhs(t, x, u), loop._rhs(t, x, u),
                                   rtol=1e-12, atol=1e-12)


def test_plan_orders_plant_before_controller(dsc_loop):
    loop, _ = dsc_loop
    loop._update_params(None)
    plan = _Plan(loop, 0)
    feed = {blk.name: blk.feedthrough for blk in plan.order}
    # blocks.py: steps and filter outputs use their inputs; the plant's
    # outputs are its state; the reference has no inputs
    assert feed == {"ref": False, "plant": False, "step1": True,
                    "filter1": True, "step2": True}
    names = [blk.name for blk in plan.order]
    assert names.index("step1") < names.index("filter1") < names.index(
        "step2")


def test_response_has_python_control_labels(dsc_loop):
    loop, X0 = dsc_loop
    T = T_SHORT[:11]
    fast = simulate(loop, T, X0=X0)
    ref = ct.input_output_response(loop, T, 0, X0)
    for attr in ("output_labels", "state_labels", "input_labels", "title",
                 "sysname"):
        assert getattr(fast, attr) == getattr(ref, attr), attr
    assert list(fast.to_pandas().columns) == list(ref.to_pandas().columns)
    assert fast.message is None
    t, y, x = simulate(loop, T, X0=X0, return_states=True)
    assert y.shape == (loop.noutputs, T.size)
    assert x.shape == (loop.nstates, T.size)
    assert simulate(loop, T, X0=X0, transpose=True).outputs.shape == \
        (T.size, loop.noutputs)


def test_params_override_like_python_control(dsc_loop):
    loop, X0 = dsc_loop
    T = T_SHORT[:21]
    params = {"plant_Da": 0.08, "step1_k": 3.0}
    fast = simulate(loop, T, X0=X0, params=params, **TIGHT)
    ref = ct.input_output_response(loop, T, 0, X0, params=params,
                                   solve_ivp_method="LSODA",
                                   solve_ivp_kwargs=TIGHT)
    np.testing.assert_allclose(fast.states, ref.states, rtol=1e-6, atol=1e-8)
    # python-control semantics: params last for one call only
    base = simulate(loop, T, X0=X0, **TIGHT)
    again = simulate(loop, T, X0=X0, **TIGHT)
    np.testing.assert_array_equal(base.states, again.states)
    assert np.max(np.abs(base.states - fast.states)) > 1e-4


@pytest.mark.parametrize("value, match", [
    ([1.0, 2.0], r"params\['step1_k'\] must be a number, as block 'step1'"),
    (lambda t: 2.0, r"params\['step1_k'\] must be finite numbers, got the "
                    r"function <lambda>: .* give it as an input"),
])
def test_law_params_of_another_form_are_refused(dsc_loop, value, match):
    # a gain of the package's laws is a number: a list or a callable is
    # refused by name before any run (it failed with a TypeError inside)
    loop, X0 = dsc_loop
    for backend in ("auto", "python"):
        with pytest.raises(ValueError, match=match):
            simulate(loop, T_SHORT[:3], X0=X0, params={"step1_k": value},
                     backend=backend)


def test_callable_params_of_a_user_block_as_python_control():
    # python-control passes any value on to the user's function: so do we,
    # on the Python path (a callable is no symbol), with its answer
    def rhs(t, x, u, p):
        k = p["k"](t) if callable(p["k"]) else p["k"]
        return [-k * x[0]]

    lag = ct.nlsys(rhs, None, inputs=0, states=1, params={"k": 1.0},
                   name="lag_callable")
    T = np.linspace(0.0, 1.0, 11)
    gain = {"k": lambda t: 2.0 + t}
    with pytest.warns(UserWarning, match="'k' is not a number"):
        got = simulate(lag, T, X0=[1.0], params=gain, **TIGHT)
    assert got.backend == "python"
    # x' = -(2 + t) x: x = exp(-2 t - t^2 / 2)
    np.testing.assert_allclose(got.states[0], np.exp(-2 * T - T ** 2 / 2),
                               rtol=1e-7)
    # the number again: the compiled path, the plain exponential
    plain = simulate(lag, T, X0=[1.0], params={"k": 2.0}, **TIGHT)
    np.testing.assert_allclose(plain.states[0], np.exp(-2 * T), rtol=1e-7)


def test_runs_are_deterministic(dsc_loop):
    loop, X0 = dsc_loop
    a = simulate(loop, T_SHORT, X0=X0)
    b = simulate(loop, T_SHORT, X0=X0)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.outputs, b.outputs)


# --- linear systems ----------------------------------------------------


def test_first_order_lag_closed_form():
    # x' = -2 x + u, u = 1, x(0) = 0: x = (1 - exp(-2 t)) / 2
    lag = ct.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]], name="lag")
    T = np.linspace(0.0, 3.0, 31)
    resp = simulate(lag, T, X0=0.0, U=1.0, **TIGHT)
    np.testing.assert_allclose(resp.outputs, (1 - np.exp(-2 * T)) / 2,
                               atol=1e-8)


def test_state_space_with_input_matches_forced_response():
    # Second method: forced_response (matrix exponential, same linear
    # interpolation of U between samples)
    sys = ct.ss([[-1.0, 2.0], [-2.0, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]],
                [[0.5]], name="osc")
    T = np.linspace(0.0, 6.0, 121)
    U = np.sin(1.3 * T)
    resp = simulate(sys, T, X0=[1.0, -0.5], U=U, **TIGHT)
    ref = ct.forced_response(sys, T, U, [1.0, -0.5])
    np.testing.assert_allclose(resp.states, ref.states, atol=1e-7)
    np.testing.assert_allclose(resp.outputs, ref.outputs, atol=1e-7)
    np.testing.assert_allclose(resp.inputs, U)     # SISO: squeezed


def test_interconnected_state_space_blocks():
    # G = 1/(s+1) under unity feedback with gain 2: y' = -3 y + 2 r, so for
    # r = 1 from rest y = 2/3 (1 - exp(-3 t))
    G = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs="u", outputs="y",
              name="G")
    K = ct.ss([], [], [], [[2.0]], inputs="e", outputs="u", name="K")
    err = ct.summing_junction(["r", "-y"], "e", name="sum")
    loop = ct.interconnect([G, K, err], inplist="r", outlist="y")
    T = np.linspace(0.0, 2.0, 41)
    resp = simulate(loop, T, X0=0.0, U=1.0, **TIGHT)
    np.testing.assert_allclose(resp.outputs, 2 / 3 * (1 - np.exp(-3 * T)),
                               atol=1e-8)
    ref = ct.forced_response(loop, T, np.ones_like(T), 0.0)
    np.testing.assert_allclose(resp.outputs, ref.outputs, atol=1e-7)


def test_connections_with_gains():
    # K.u <- r - G.y through the maps' gains (no summing block): same loop
    G = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name="G")
    K = ct.ss([], [], [], [[2.0]], name="K")
    loop = ct.interconnect([G, K], connections=[["G.u", "K.y"],
                                                ["K.u", "-G.y"]],
                           inplist=["K.u"], outlist=["G.y", "-K.u"])
    T = np.linspace(0.0, 2.0, 41)
    resp = simulate(loop, T, X0=0.0, U=1.0, **TIGHT)
    y = 2 / 3 * (1 - np.exp(-3 * T))
    np.testing.assert_allclose(resp.outputs[0], y, atol=1e-8)
    # second output: minus the input of K, -(1 - y)
    np.testing.assert_allclose(resp.outputs[1], y - 1, atol=1e-8)


def test_block_returning_column_vectors():
    # python-control reshapes what a block returns; simulate must too
    lag = ct.nlsys(lambda t, x, u, p: np.array([[-x[0] + u[0]]]),
                   lambda t, x, u, p: np.array([[x[0]], [2 * x[0]]]),
                   inputs="u", outputs=["y", "y2"], states=1, name="lag")
    k = gain("k", -1.0, "y", "u")
    loop = ct.interconnect([lag, k], inplist=[], outlist=["y", "y2"])
    T = np.linspace(0.0, 1.0, 11)
    resp = simulate(loop, T, X0=1.0, **TIGHT)
    # y' = -2 y from y(0) = 1, y2 = 2 y
    np.testing.assert_allclose(resp.outputs, [np.exp(-2 * T),
                                              2 * np.exp(-2 * T)], atol=1e-8)


def test_source_without_states():
    ref = sinusoid(0.1, 0.5, offset=0.4472, order=1)
    T = np.linspace(0.0, 4.0, 9)
    resp = simulate(ref, T)
    np.testing.assert_allclose(resp.outputs[0], 0.4472 + 0.1 * np.sin(0.5 * T))
    np.testing.assert_allclose(resp.outputs[1], 0.05 * np.cos(0.5 * T))


# --- algebraic loops and feedthrough -----------------------------------


def gain(name, k, inp, out):
    return ct.nlsys(None, lambda t, x, u, p: k * u, inputs=inp, outputs=out,
                    name=name)


def test_algebraic_loop_names_both_blocks():
    a, b = gain("a", 0.5, "p", "q"), gain("b", 0.5, "q", "p")
    loop = ct.interconnect([a, b], inplist=[], outlist=["p"])
    with pytest.raises(ValueError,
                       match=r"algebraic loop through blocks "
                             r"(a -> b -> a|b -> a -> b)"):
        simulate(loop, [0.0, 1.0])


def test_direct_feedthrough_attribute_is_honoured():
    # x' = -x + u, y = x: no feedthrough, so a loop with a gain is fine ...
    lag = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x,
                   inputs="u", outputs="y", states=1, name="lag")
    k = gain("k", -1.0, "y", "u")
    loop = ct.interconnect([lag, k], inplist=[], outlist=["y"])
    T = np.linspace(0.0, 1.0, 11)
    # y' = -2 y from y(0) = 1
    np.testing.assert_allclose(simulate(loop, T, X0=1.0, **TIGHT).outputs[0],
                               np.exp(-2 * T), atol=1e-8)
    # ... unless the block says its output uses its input
    lag.direct_feedthrough = True
    loop = ct.interconnect([lag, k], inplist=[], outlist=["y"])
    with pytest.raises(ValueError, match="algebraic loop through blocks"):
        simulate(loop, T, X0=1.0)


# --- failures ----------------------------------------------------------


@pytest.mark.parametrize("backend", SIM_BACKENDS)
@pytest.mark.slow
def test_blow_up_raises_with_time_and_partial_response(backend):
    T = np.linspace(0.0, 2.0, 201)
    with np.errstate(over="ignore"):
        with pytest.raises(SimulationError) as info:
            simulate(blow_up(), T, X0=1.0, backend=backend)
    err = info.value
    # exact blow-up time t = 1 (x = 1 / (1 - t))
    assert err.time == pytest.approx(1.0, abs=1e-3)
    assert f"t = {err.time:.6g}" in str(err)
    assert "'blow'" in str(err) and "'x[0]'" in str(err)
    resp = err.response
    assert not resp.success and resp.message == str(err)
    assert resp.time[-1] < 1.0 and resp.time[-1] >= 0.95
    assert np.all(np.isfinite(resp.states))
    # the partial response follows x = 1 / (1 - t) (CVODES: 2e-3 off at
    # t = 0.99, x = 100)
    np.testing.assert_allclose(resp.states[0], 1 / (1 - resp.time),
                               rtol=1e-3 if backend == "python" else 5e-3)


@pytest.mark.parametrize("method", ["RK45", "BDF"])
@pytest.mark.slow
def test_blow_up_other_solvers(method):
    with np.errstate(over="ignore"):
        with pytest.raises(SimulationError) as info:
            simulate(blow_up(), np.linspace(0.0, 2.0, 201), X0=1.0,
                     method=method)
    assert info.value.time == pytest.approx(1.0, abs=1e-3)
    assert info.value.response.time[-1] <= info.value.time


def failing_lsoda(times):
    """`scipy.integrate.ode` whose LSODA reports a stop (istate -5, repeated
    convergence failures) on reaching the times in `times`, once each.
    Such stops are rare and hard to provoke on purpose."""
    pending = list(times)

    class Failing(scipy.integrate.ode):
        def integrate(self, t, *args, **kwargs):
            y = super().integrate(t, *args, **kwargs)
            if pending and t >= pending[0]:
                pending.pop(0)
                self._integrator.success, self._integrator.istate = 0, -5
            return y
    return Failing


LAG = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name="lag")


def test_lsoda_restarts_once_after_a_stop(monkeypatch):
    monkeypatch.setattr(_drivers, "ode", failing_lsoda([0.6]))
    T = np.linspace(0.0, 1.0, 11)
    resp = simulate(LAG, T, X0=1.0, backend="python")
    assert resp.success and resp.solver_restarts == (0.5,)
    np.testing.assert_allclose(resp.states[0], np.exp(-T), rtol=1e-5)
    assert simulate(LAG, T, X0=1.0, backend="python").solver_restarts == ()


def test_lsoda_stop_after_a_restart_keeps_the_points_reached(monkeypatch):
    # stops on the way to t = 0.6, and again after the restart from 0.5
    monkeypatch.setattr(_drivers, "ode", failing_lsoda([0.6, 0.6]))
    T = np.linspace(0.0, 1.0, 11)
    with pytest.raises(SimulationError, match=r"the solver stopped: Repeated "
                       r"convergence failures.*also after a restart at "
                       r"t = 0\.5\)") as info:
        simulate(LAG, T, X0=1.0, backend="python")
    resp = info.value.response
    np.testing.assert_array_equal(resp.time, T[:6])     # up to t = 0.5
    np.testing.assert_allclose(resp.states[0], np.exp(-T[:6]), rtol=1e-5)
    assert info.value.time == pytest.approx(0.6, abs=0.1)


def test_blas_threads_limited_during_the_solve_only():
    from threadpoolctl import threadpool_info

    def blas_threads():
        return {lib["num_threads"] for lib in threadpool_info()
                if lib["user_api"] == "blas"}

    seen = []

    def lag(t, x, u, p):
        seen.append(blas_threads())
        return -x

    sys = ct.nlsys(lag, None, inputs=0, states=1, name="lag")
    before = blas_threads()
    # (the Python path's LSODA: CVODES does not call BLAS)
    simulate(sys, [0.0, 1.0], X0=1.0, backend="python")
    # the last call is the solver's (the first probes the function's shape)
    assert seen[-1] == {1} and blas_threads() == before
    seen.clear()
    simulate(sys, [0.0, 1.0], X0=1.0, blas_threads=None, backend="python")
    assert set(map(frozenset, seen)) == {frozenset(before)}


def test_lsoda_does_not_evaluate_past_the_last_time_point():
    # LSODA's default task steps past the last output time and
    # interpolates back; the system is not defined beyond the horizon
    times = []

    def lag(t, x, u, p):
        times.append(t)
        return -x

    sys = ct.nlsys(lag, None, inputs=0, states=1, name="lag")
    T = np.linspace(0.0, 1.234, 7)
    resp = simulate(sys, T, X0=1.0, backend="python")
    assert max(times) == T[-1]
    np.testing.assert_allclose(resp.states[0], np.exp(-T), rtol=1e-5)


@pytest.mark.slow
def test_ignore_errors_returns_partial_response():
    with np.errstate(over="ignore"):
        resp = simulate(blow_up(), np.linspace(0.0, 2.0, 201), X0=1.0,
                        ignore_errors=True)
    assert resp.success is False
    assert "failed at t = " in resp.message
    assert resp.time[-1] < 1.0


def test_bound_stops_and_names_the_state():
    T = np.linspace(0.0, 2.0, 201)
    with pytest.raises(SimulationError, match=r"state 'x\[0\]' reached the "
                                              r"bound") as info:
        simulate(blow_up(), T, X0=1.0, bound=10.0)
    # 1 / (1 - t) = 10 at t = 0.9
    assert info.value.time == pytest.approx(0.9, abs=1e-4)
    assert info.value.response.time[-1] <= 0.9


def test_non_finite_output_names_block_and_signal():
    # x = exp(-t); y = log(x - 0.5) is NaN from t = ln 2 = 0.693 on
    sys = ct.nlsys(lambda t, x, u, p: -x, lambda t, x, u, p: np.log(x - 0.5),
                   inputs=0, outputs="y", states=1, name="logger")
    T = np.linspace(0.0, 1.0, 11)
    with np.errstate(invalid="ignore"):
        with pytest.raises(SimulationError,
                           match=r"block 'logger': output 'y'") as info:
            simulate(sys, T, X0=1.0)
    # first time point after ln 2
    assert info.value.time == pytest.approx(0.7)
    np.testing.assert_allclose(info.value.response.time, T[:7])


# --- argument checks and docs ------------------------------------------


def test_docstrings_have_numpydoc_sections():
    for section in ("Parameters", "Returns", "Raises", "Examples"):
        assert f"{section}\n    {'-' * len(section)}" in simulate.__doc__
    assert "Attributes\n    ----------" in SimulationError.__doc__


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(T=[0.0, 2.0, 1.0]), ValueError, "T must be strictly increasing"),
    (dict(T=[0.0]), ValueError, "T must hold at least 2 time points"),
    (dict(T=[0.0, np.nan]), ValueError, "T must be finite"),
    (dict(X0=[1.0, 2.0]), ValueError, r"X0 \(initial_state\): inconsistent "
     "information to determine size of X0; expected 1 values, received 2"),
    (dict(X0=np.nan), ValueError, "X0 must be finite"),
    (dict(rtol=0.0), ValueError, "rtol must be > 0"),
    (dict(rtol=1e-18), ValueError, r"rtol must be >= 2.22e-14 \(100 machine"),
    (dict(atol=-1.0), ValueError, "atol must be > 0"),
    (dict(max_step=0.0), ValueError, "max_step must be > 0"),
    (dict(method="Euler"), ValueError, "method must be None, one of"),
    (dict(U=[1.0, 2.0, 3.0]), ValueError, "U must be a scalar, a vector"),
    (dict(bound=0.5), ValueError, "X0 must lie within the bound"),
    (dict(params=[1.0]), TypeError, "params must be a dict"),
    (dict(blas_threads=0), ValueError, "blas_threads must be >= 1"),
    (dict(blas_threads=1.5), TypeError, "blas_threads must be an integer"),
    (dict(solver="LSODA"), TypeError, "unrecognized keyword"),
    (dict(T=[0.0, 1.0], timepts=[0.0, 2.0]), TypeError, "timepts twice"),
    (dict(solve_ivp_kwargs={"first_step": 0.1}), ValueError,
     "first_step.*is not supported by simulate"),
    (dict(method="RK45", solve_ivp_method="LSODA"), ValueError,
     "method is given more than once"),
    (dict(evaluation_times=[0.5, 2.0]), ValueError, "within timepts"),
])
def test_bad_arguments(kwargs, error, match):
    lag = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name="lag")
    args = dict(T=[0.0, 1.0], X0=1.0) | kwargs
    with pytest.raises(error, match=match):
        simulate(lag, **args)


def test_bad_systems():
    with pytest.raises(TypeError, match="sys must be a python-control"):
        simulate(lambda t, x: -x, [0.0, 1.0])
    with pytest.raises(TypeError, match="control.ss"):
        simulate(ct.tf([1], [1, 1]), [0.0, 1.0])
    # discrete time is simulated now (tests/test_sampled.py), on its period
    with pytest.raises(ValueError, match="Time steps `T` must be equal to "
                       "sampling time .* the sample period dt = 0.1"):
        simulate(ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt=0.1),
                 [0.0, 1.0])


def test_package_exports():
    import avscctl
    assert avscctl.simulate is simulate
    assert avscctl.SimulationError is SimulationError
    assert avscctl.simulation.SimulationError is SimulationError
    assert issubclass(SimulationError, RuntimeError)


# --- fast paths: the blocks' own functions, faster --------------------

FAST_SCENARIOS = ["cstr-dsc", "cstr-dsc-integral", "cstr-coupled",
                  "cstr-coupled-integral", "cstr-decoupled",
                  "third-order-dsc"]


def scenario_loop(name, **design_changes):
    import dataclasses

    from avscctl.scenarios import scenario
    sc = scenario(name)
    if design_changes:
        sc = sc.replace(design=dataclasses.replace(sc.design,
                                                   **design_changes))
    return sc.system, sc.initial_state


def random_point(blk, rng):
    return (rng.uniform(0.0, 10.0), rng.uniform(-1.0, 2.0, blk.nstates),
            rng.uniform(-1.0, 2.0, blk.ninputs))


@pytest.mark.parametrize("name", FAST_SCENARIOS)
@pytest.mark.parametrize("smooth", ["rational", "tanh"])
def test_fast_laws_equal_block_functions(name, smooth):
    # fast_law (floats, math) against the functions python-control calls,
    # bit for bit: simulate and input_output_response integrate one ODE
    loop, _ = scenario_loop(name, smooth=smooth)
    blocks = [b for b in loop.syslist if hasattr(b, "fast_law")]
    assert {b.name for b in blocks} >= {"plant", "step1", "step2"}
    rng = np.random.default_rng(3)
    for blk in blocks:
        for _ in range(5):
            t, x, u = random_point(blk, rng)
            y, dx = blk.fast_law(t, x.tolist(), u.tolist(), blk.params)
            np.testing.assert_array_equal(y, blk.output(t, x, u))
            np.testing.assert_array_equal(dx, blk.dynamics(t, x, u))
            if blk.name == "plant":             # no feedthrough: u None
                y0, none = blk.fast_law(t, x.tolist(), None, blk.params)
                assert none is None
                np.testing.assert_array_equal(y0, y)


@pytest.mark.parametrize("name", FAST_SCENARIOS)
def test_vectorized_outputs_equal_pointwise(name):
    loop, _ = scenario_loop(name)
    blocks = [b for b in loop.syslist
              if getattr(b, "vectorized_output", False)]
    assert len(blocks) >= 3
    rng = np.random.default_rng(4)
    T = np.sort(rng.uniform(0.0, 10.0, 7))
    for blk in blocks:
        X = rng.uniform(-1.0, 2.0, (blk.nstates, T.size))
        U = rng.uniform(-1.0, 2.0, (blk.ninputs, T.size))
        Y = np.asarray(blk.outfcn(T, X, U, blk.params))
        for k in range(T.size):
            np.testing.assert_allclose(Y[:, k],
                                       blk.output(T[k], X[:, k], U[:, k]),
                                       rtol=1e-14, atol=1e-15)


def test_plant_rhs_falls_back_to_numpy_where_floats_raise():
    # x2 just below -gamma0: x2 / (1 + x2/gamma0) = +4e8, math.exp raises
    # OverflowError where numpy gives inf; at x2 = -gamma0, 1/0
    plant = cstr()
    with np.errstate(all="ignore"):
        dx = plant.dynamics(0.0, [0.5, -20.000001], [0.0])
        assert dx[0] == np.inf
        dx = plant.dynamics(0.0, [0.5, -20.0], [0.0])
        np.testing.assert_allclose(dx, [-0.5, 1.3 * 20.0])  # rate 0


def test_step_law_falls_back_to_numpy_where_floats_raise():
    # |z| psi beta + delta = 0 (a negative psi): nu = -1/0 is -inf with
    # numpy, ZeroDivisionError with floats
    loop, _ = scenario_loop("cstr-dsc")
    step = [b for b in loop.syslist if b.name == "step2"][0]
    p = dict(step.params, step2_delta=1.0)
    u = [1.0, 0.0, 0.0, 0.3, 1.0]          # x[1], omega, omega_dot, Z
    beta = step.fast_law(0.0, [0.0], u, p)[1][0] / (0.5 * 1.0)
    psi = -1.0 / beta                       # |z| psi beta + delta = 0
    with np.errstate(all="ignore"):
        y, dx = step.fast_law(0.0, [psi], u, p)
    assert y[1] == -np.inf                  # alpha = u
    assert np.isfinite(dx[0])


def test_plan_uses_fast_laws(dsc_loop):
    loop, _ = dsc_loop
    loop._update_params(None)
    plan = _Plan(loop, 0)
    fast = {blk.name for blk in plan.blocks if blk.law is not None}
    assert fast == {"ref", "plant", "step1", "filter1", "step2"}
    vectorized = {blk.name for blk in plan.blocks if blk.vectorized}
    assert vectorized == {"ref", "plant", "step1", "filter1", "step2"}


def test_user_fast_law_is_used_and_checked():
    calls = []

    def law(t, x, u, p):
        calls.append(t)
        return [x[0]], None if u is None else [-x[0] + u[0]]

    lag = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x,
                   inputs="u", outputs="y", states=1, name="lag")
    lag.fast_law = law
    loop = ct.interconnect([lag, gain("k", -1.0, "y", "u")], inplist=[],
                           outlist=["y"])
    T = np.linspace(0.0, 1.0, 11)
    resp = simulate(loop, T, X0=1.0, backend="python", **TIGHT)
    np.testing.assert_allclose(resp.outputs[0], np.exp(-2 * T), atol=1e-8)
    assert calls                            # the law, not the functions
    lag.fast_law = lambda t, x, u, p: ([x[0]], [0.0, 0.0])   # 2 for 1 state
    with pytest.raises(ValueError, match="block 'lag' returned the wrong "
                       "number .* 1 output.* and 1 state"):
        simulate(loop, T, X0=1.0, backend="python")


def test_basis_evaluations_agree_bit_for_bit():
    # the four evaluations of the basis (and the fused beta) do the same
    # operations; second method: the formula (2.13) by numpy, to rounding
    from avscctl.rbf import beta_from_basis
    rng = np.random.default_rng(6)
    for q in (1, 2, 3, 6, 9):
        net = RBFNetwork.grid([0] * q, [1] * q, 3 if q < 7 else 2,
                              rng.uniform(0.3, 1.0, q))
        for _ in range(10):
            Z = rng.uniform(-1.0, 2.0, q)
            S = net.basis(Z)
            np.testing.assert_array_equal(net.basis_on(Z, FLOATS), S)
            np.testing.assert_array_equal(net._basis_batch(Z[None])[0], S)
            np.testing.assert_allclose(
                S, np.exp(-(((Z - net.centers) / net.width) ** 2).sum(1)),
                rtol=1e-13)
            for form in ("sum", "norm"):
                assert FLOATS.beta(net, Z.tolist(), 0.01, form) == \
                    float(beta_from_basis(S, 0.01, form))
        batch = rng.uniform(-1.0, 2.0, (4, 3, q))
        np.testing.assert_array_equal(net.basis(batch)[1, 2],
                                      net.basis(batch[1, 2]))


def test_source_blocks_are_evaluated_once_per_time(monkeypatch):
    # a block without states or inputs depends on t only: LSODA's repeated
    # times (Newton iterations, Jacobian columns) reuse its output
    times, rhs_times = [], []

    def source(t, x, u, p):
        times.append(t)
        return [np.sin(t)]

    rhs = _Plan.rhs

    def counting(self, t, x, u):
        rhs_times.append(t)
        return rhs(self, t, x, u)

    monkeypatch.setattr(_Plan, "rhs", counting)
    src = ct.nlsys(None, source, inputs=0, outputs="r", name="src")
    lag = ct.nlsys(lambda t, x, u, p: -50.0 * (x - u), None, inputs="r",
                   outputs="y", states=1, name="lag")   # stiff: Newton
    loop = ct.interconnect([src, lag], inplist=[], outlist=["y"])
    T = np.linspace(0.0, 2.0, 21)
    resp = simulate(loop, T, X0=0.0, backend="python", **TIGHT)
    during = [t for t in times[:len(times) - T.size] if t != 0.0]
    calls = [t for t in rhs_times if t != 0.0]
    assert len(set(calls)) < len(calls)                 # times repeat ...
    assert len(during) == sum(a != b for a, b in zip(calls, [None] + calls))
    ref = ct.input_output_response(loop, T, 0, 0.0, solve_ivp_method="LSODA",
                                   solve_ivp_kwargs=TIGHT)
    # (LSODA point to point: the same solver, equal to the tolerance)
    np.testing.assert_allclose(resp.outputs, ref.outputs, rtol=1e-7,
                               atol=1e-9)


def test_memo_of_blocks_across_jacobian_columns(dsc_loop):
    # LSODA's Jacobian: a base point, then one state moved at a time; the
    # blocks that state does not reach reuse their result at the base
    loop, X0 = dsc_loop
    loop._update_params(None)
    plan = _Plan(loop, 0)
    u, t, base = np.zeros(0), 1.3, X0 + 0.1
    calls = []
    step1 = [blk for blk in plan.order if blk.name == "step1"][0]
    law = step1.law
    plan_step1 = plan.order.index(step1)

    def counting(*args):
        calls.append(args[0])
        return law(*args)

    step1.law = counting
    plan.ops[plan_step1] = _plan_module._law_op(step1, "both", memo=True)
    for j in [None, *range(loop.nstates), None]:
        x = base.copy()
        if j is not None:
            x[j] += 1e-3
        np.testing.assert_allclose(plan.rhs(t, x, u), loop._rhs(t, x, u),
                                   rtol=1e-15, atol=0)
    # step1 sees its psi (state 0) and x[0] of the plant (state 3): the
    # base point and those two columns
    assert len(calls) == 3


def test_a_short_x0_on_a_loop_says_where_its_values_went():
    # python-control warns only when the last value is not zero: [0.3, 0]
    # would silently start the loop's first controller state at 0.3
    sc = scenario("cstr-dsc").with_horizon(0.2)
    with pytest.warns(UserWarning, match=r"X0 too short; padding with zeros"
                      r": 2 value\(s\) for the 5 states of 'cstr-dsc' went "
                      r"to step1_psi\[0\], filter1_omega\[0\].*"
                      r"avscctl.initial_state") as record:
        simulate(sc.system, sc.timepts, X0=[0.3, 0.0])
    assert len([w for w in record if "too short" in str(w.message)]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # a full X0 is not warned about
        simulate(sc.system, sc.timepts, X0=sc.initial_state)


def test_initial_state_names_the_plant_states_it_needs():
    sc = scenario("third-order-dsc")
    with pytest.raises(ValueError, match=r"one value per plant state, 3 "
                       r"\(x\[0\], x\[1\], x\[2\]\), got 1"):
        initial_state(sc.system, [0.1])


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(rtol=10.0), ValueError, "rtol must be < 1"),
    (dict(rtol=1.0), ValueError, "rtol must be < 1"),
    (dict(U="1"), TypeError, r"Parameter `U`: Wrong element data type"),
    (dict(U=["1"]), TypeError, r"Parameter `U`: Wrong element data type"),
    (dict(params={"a": True}), ValueError, r"params\['a'\] must be finite "
                                           r"numbers"),
])
def test_options_that_ran_silently_are_refused(kwargs, error, match):
    # (rtol = 10 returned a trajectory of zeros as a success)
    lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1,
                   name="lag")
    with pytest.raises(error, match=match), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate(lag, np.linspace(0, 1, 5), X0=0.0, **kwargs)


@pytest.mark.slow
def test_a_law_that_jumps_fails_in_seconds_with_the_fix():
    # Coulomb friction written with np.sign: CVODES spends its step budget
    # at the first stick, and the Python path its budget of evaluations
    # (it took more than 90 s before the budgets)
    coulomb = ct.nlsys(lambda t, x, u, p: [x[1], -4 * x[0] - 2.0 * np.sign(
        x[1]) + np.sin(t)], None, inputs=0, states=2, name="coulomb")
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        resp = simulate(coulomb, np.linspace(0, 20, 401), X0=[1.0, 0.0],
                        ignore_errors=True)
    assert time.perf_counter() - start < 30
    assert not resp.success and "np.tanh(v / eps)" in resp.message
    assert any("spent its step budget" in str(w.message) for w in said)


@pytest.mark.slow
def test_a_max_step_no_budget_allows_fails_in_seconds_and_says_so():
    # max_step = 1e-7 over 10 s asks for 1e8 steps: CVODES gives up, the
    # Python path spends its budget, and the message names max_step (the
    # silent fall-back took 250 s before the budgets)
    osc = ct.nlsys(lambda t, x, u, p: [x[1], -x[0] - 0.1 * x[1]], None,
                   inputs=0, states=2, name="osc")
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = simulate(osc, np.linspace(0, 10, 101), X0=[1.0, 0.0],
                        solve_ivp_kwargs=dict(max_step=1e-7),
                        ignore_errors=True)
    assert time.perf_counter() - start < 30
    assert not resp.success
    # refused before the first step, once (backends.budget_refusal)
    assert "the run is refused: max_step = 1e-07 asks for" in resp.message
    assert resp.message.count("max_step") == 1
