"""Inputs given as arrays on the compiled path (issue 24).

python-control reads an input array as samples at the time points, linear
between them. The compiled path integrates that input exactly: affine in
time on each piece, CVODES stopping at the knots (where the slope changes)
and nowhere else, so the trajectory does not depend on the other time
points. The references are independent of the package: python-control's
`input_output_response`, the matrix exponential of the LTI system driven
by a ramp (exact for an input linear on an interval), and closed forms of a
first-order lag.
"""

import warnings

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

import avscctl
from avscctl import simulation
from avscctl.simulation import (CompiledPathWarning, SimulationError,
                                compiled, sampled)
from avscctl.simulation.inputs import PiecewiseLinear

pytest.importorskip("casadi")

TIGHT = dict(rtol=1e-10, atol=1e-12)


@pytest.fixture(autouse=True)
def fresh_messages(monkeypatch):
    # each test sees the fall-back messages afresh (they are said once)
    monkeypatch.setattr(simulation.backends, "_said", set())


def random_lti(seed, ninputs=2):
    """A random stable 4-state LTI system (reproducible)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((4, 4))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(4)
    return ct.ss(A, rng.standard_normal((4, ninputs)),
                 rng.standard_normal((2, 4)), np.zeros((2, ninputs)),
                 name="lti")


def exact_states(sys, T, U, x0):
    """The states of an LTI system at T for U linear between them: on each
    interval ``[x, u, s]' = [A x + B u, s, 0]``, one matrix exponential."""
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    n, m = B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n], M[:n, n:n + m], M[n:n + m, n + m:] = A, B, np.eye(m)
    X = [np.asarray(x0, dtype=float)]
    for k in range(T.size - 1):
        h = T[k + 1] - T[k]
        slope = (U[:, k + 1] - U[:, k]) / h
        X.append((expm(M * h) @ np.concatenate([X[-1], U[:, k], slope]))[:n])
    return np.array(X).T


def lag(a):
    # x' = -a x + u
    return ct.nlsys(lambda t, x, u, p: -a * x + u, None, inputs=1, states=1,
                    name="lag")


# --- against independent references ----------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_array_input_gives_the_exact_lti_response(seed):
    rng = np.random.default_rng(100 + seed)
    sys = random_lti(seed)
    T = np.sort(np.concatenate([[0.0, 10.0], rng.uniform(0, 10, 40)]))
    U = rng.standard_normal((2, T.size))
    x0 = rng.standard_normal(4)
    resp = avscctl.simulate(sys, T, U, x0, backend="casadi",
                            return_states=True, **TIGHT)
    assert resp.backend == "casadi"
    exact = exact_states(sys, T, U, x0)
    assert np.max(np.abs(resp.states - exact)) <= 1e-8 * np.ptp(exact)
    # and python-control's own simulation of the same call
    theirs = ct.input_output_response(sys, T, U, x0,
                                      solve_ivp_kwargs=TIGHT)
    np.testing.assert_allclose(resp.outputs, theirs.outputs, rtol=0,
                               atol=1e-7 * np.ptp(theirs.outputs))
    np.testing.assert_array_equal(resp.inputs, theirs.inputs)


@pytest.mark.slow
def test_array_input_to_a_nonlinear_loop_matches_input_output_response():
    # a pendulum with a PD law on a reference given as an array
    pend = ct.nlsys(lambda t, x, u, p: [x[1], -np.sin(x[0]) - 0.2 * x[1]
                                        + u[0]],
                    lambda t, x, u, p: [x[0]], inputs=["tau"],
                    outputs=["theta"], states=2, name="pend")
    pd = ct.nlsys(None, lambda t, x, u, p: [4.0 * (u[0] - u[1])],
                  inputs=["r", "theta"], outputs=["tau"], name="pd")
    loop = ct.interconnect([pend, pd], inplist=["pd.r"], inputs=["r"],
                           outlist=["pend.theta", "pd.tau"],
                           outputs=["theta", "tau"], name="arm")
    T = np.linspace(0, 8, 161)
    r = np.where(T < 2, 0.0, 1.0) * np.minimum(1.0, (T - 2) / 3) + \
        0.3 * np.sin(2 * T)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        ours = avscctl.simulate(loop, T, r, [0.1, 0.0], **TIGHT)
    theirs = ct.input_output_response(loop, T, r, [0.1, 0.0],
                                      solve_ivp_kwargs=TIGHT)
    assert ours.backend == "casadi"
    np.testing.assert_allclose(ours.outputs, theirs.outputs, rtol=0,
                               atol=1e-7 * np.ptp(theirs.outputs))


def test_a_ramp_through_a_first_order_lag_is_the_closed_form():
    a, c = 2.0, 0.7
    # u = c t on the two end points alone, and on a non-uniform grid
    for T in (np.array([0.0, 5.0]), np.geomspace(1, 6, 23) - 1):
        resp = avscctl.simulate(lag(a), T, c * T, 0.0, backend="casadi",
                                **TIGHT)
        x = c / a * (T - (1 - np.exp(-a * T)) / a)
        assert resp.backend == "casadi"
        np.testing.assert_allclose(resp.states[0], x, rtol=0, atol=1e-9)


def test_a_ramp_then_a_hold_is_the_closed_form_past_the_knot():
    # u = c t up to t1, then c t1: past t1 the lag relaxes to c t1 / a
    a, c, t1 = 1.5, 2.0, 1.3
    T = np.array([0.0, t1, 2.0, 3.5, 6.0])
    resp = avscctl.simulate(lag(a), T, c * np.minimum(T, t1), 0.0,
                            backend="casadi", **TIGHT)
    x1 = c / a * (t1 - (1 - np.exp(-a * t1)) / a)
    x = np.where(T <= t1, c / a * (T - (1 - np.exp(-a * T)) / a),
                 c * t1 / a + (x1 - c * t1 / a) * np.exp(-a * (T - t1)))
    np.testing.assert_allclose(resp.states[0], x, rtol=0, atol=1e-9)


def test_idas_and_a_finite_max_step_take_the_array_input_too():
    rng = np.random.default_rng(5)
    sys = random_lti(3)
    T = np.linspace(0, 6, 25)
    U = rng.standard_normal((2, T.size))
    exact = exact_states(sys, T, U, np.zeros(4))
    for options in (dict(method="idas"), dict(max_step=0.05)):
        resp = avscctl.simulate(sys, T, U, 0.0, backend="casadi",
                                return_states=True, **TIGHT, **options)
        assert np.max(np.abs(resp.states - exact)) <= 1e-7 * np.ptp(exact)


@pytest.mark.skipif(not compiled.jit_works(), reason="no C compiler")
def test_jit_takes_the_array_input():
    T = np.linspace(0, 3, 31)
    fast = avscctl.simulate(lag(1.0), T, np.sin(T), 0.0, backend="casadi",
                            jit=True, **TIGHT)
    plain = avscctl.simulate(lag(1.0), T, np.sin(T), 0.0, backend="casadi",
                             **TIGHT)
    np.testing.assert_allclose(fast.states, plain.states, rtol=0,
                               atol=1e-12)


# --- the path taken and the trace -------------------------------------------

def test_an_array_input_stays_on_the_compiled_path_without_a_warning():
    # a nonlinear system ("auto" solves a StateSpace one exactly instead)
    lti = random_lti(0)
    A, B = np.asarray(lti.A), np.asarray(lti.B)
    sys = ct.nlsys(lambda t, x, u, p: A @ x + B @ u + 0.1 * np.sin(x),
                   None, inputs=2, states=4, name="nl")
    T = np.linspace(0, 5, 51)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        resp = avscctl.simulate(sys, T, [np.sin(T), np.cos(3 * T)], 0.0)
    assert resp.backend == "casadi" and resp.success


def test_one_trace_and_one_integrator_serve_every_input_array(monkeypatch):
    # count the traces: the class compile_loop builds them from
    made = []

    class Counted(compiled.CompiledLoop):
        def __init__(self, *args):
            made.append(1)
            super().__init__(*args)

    monkeypatch.setattr(compiled, "CompiledLoop", Counted)
    monkeypatch.setattr(compiled, "_cache", type(compiled._cache)())
    sys = random_lti(1)
    T = np.linspace(0, 4, 41)
    rng = np.random.default_rng(0)
    runs = [avscctl.simulate(sys, T, rng.standard_normal((2, T.size)), 0.0,
                             backend="casadi") for _ in range(3)]
    assert len(made) == 1
    loop = compiled.compile_loop(sys)
    built = [k for k in loop._integrators if k[0] == T.tobytes()]
    assert len(built) == 1                      # one integrator for all U
    # the inputs did change the runs
    assert np.max(np.abs(runs[0].outputs - runs[1].outputs)) > 1e-2
    # new time points: a new integrator, not a new trace
    avscctl.simulate(sys, T[::2], rng.standard_normal((2, T[::2].size)),
                     0.0, backend="casadi")
    assert len(made) == 1


def test_a_sampled_loop_takes_an_array_input_on_the_compiled_path():
    # (it fell back to the Python path): the input affine over each
    # period, its piece of the time points, the update reading u at the
    # instant; on the sample instants and on every third of them
    plant = ct.nlsys(lambda t, x, u, p: [-0.5 * x[0] + 2.0 * u[0]
                                         + np.sin(u[1])],
                     lambda t, x, u, p: [x[0]], inputs=["u", "d"],
                     outputs=["y"], states=1, name="plant")
    gain = ct.nlsys(None, lambda t, x, u, p: [u[0] - u[1]],
                    inputs=["r", "y"], outputs=["u"], dt=0.1, name="ctrl")
    loop = ct.interconnect([plant, sampled(gain)], inputs=["r", "d"],
                           inplist=["ctrl.r", "plant.d"],
                           outlist=["plant.y", "ctrl.u"],
                           outputs=["y", "u"], name="hybrid")
    T = np.linspace(0, 6, 61)
    U = np.vstack([np.clip(T / 2, 0, 1), 0.5 * np.sin(1.3 * T)])
    for step in (1, 3):
        with warnings.catch_warnings():
            warnings.simplefilter("error", CompiledPathWarning)
            got = avscctl.simulate(loop, T[::step], U[:, ::step],
                                   [0.3, 0.0], rtol=1e-10, atol=1e-12)
        want = avscctl.simulate(loop, T[::step], U[:, ::step], [0.3, 0.0],
                                backend="python", rtol=1e-10, atol=1e-12)
        assert got.backend == "casadi"
        np.testing.assert_allclose(got.outputs, want.outputs, atol=1e-8)
    # the held u follows the reference's samples: the input did reach it
    assert np.ptp(got.outputs[1]) > 0.5


# --- the output grid --------------------------------------------------------

KNOTS = np.array([0.0, 2.5, 5.0, 7.5, 10.0])


@pytest.mark.parametrize("backend", ["casadi", "python"])
@pytest.mark.parametrize("values", [[0.0, 1.0, -0.5, 0.8, 0.2],
                                    [1.0] * 5])
def test_the_output_grid_does_not_change_the_run(backend, values):
    # the same input (piecewise linear on KNOTS) given on the knots, on a
    # uniform grid and on a non-uniform one: the same outputs at the common
    # times, well within the tolerance (python-control: to 1e-12)
    values = np.asarray(values)
    grids = [KNOTS, np.linspace(0, 10, 21),
             np.union1d(KNOTS, np.sort(np.random.default_rng(3).uniform(
                 0, 10, 37)))]
    for seed in range(3):
        sys = random_lti(seed, ninputs=1)
        runs = [avscctl.simulate(sys, T, np.interp(T, KNOTS, values), 0.0,
                                 backend=backend) for T in grids]
        assert all(r.backend == backend for r in runs)
        scale = np.ptp(runs[1].outputs)
        for T, r in zip(grids[1:], runs[1:]):
            on_knots = np.isin(T, KNOTS)
            assert np.max(np.abs(r.outputs[:, on_knots]
                                 - runs[0].outputs)) <= 1e-9 * scale


def test_the_knots_are_where_the_slope_changes():
    T = np.linspace(0, 10, 41)
    U = np.vstack([np.interp(T, KNOTS, [0, 1, -0.5, 0.8, 0.2]),
                   np.full(T.size, 2.0)])
    u = PiecewiseLinear(T, U)
    np.testing.assert_array_equal(u.stops, [2.5, 5.0, 7.5])
    # each interval's piece: identical columns within a piece
    assert np.unique(u.controls(), axis=1).shape[1] == 4
    t = np.linspace(-1, 11, 97)
    np.testing.assert_allclose(np.array([u.at(s) for s in t]).T, u(t),
                               rtol=0, atol=1e-14)
    assert PiecewiseLinear(T, np.ones((1, T.size))).constant
    # a sampled curve has a knot at every inner point
    assert PiecewiseLinear(T, np.sin(T)[None]).stops.size == T.size - 2


# --- the envelope and failures -----------------------------------------------

def test_the_envelope_stops_a_loop_driven_to_diverge_by_an_array_input():
    # x' = x + u, u = c t from 0: x = c (e^t - 1 - t), |x| = 10 at t*
    c = 0.5
    unstable = ct.nlsys(lambda t, x, u, p: x + u, None, inputs=1, states=1,
                        name="unstable")
    T = np.linspace(0, 6, 61)
    t_star = 3.0
    for _ in range(50):                       # Newton on c (e^t - 1 - t)
        t_star -= (c * (np.exp(t_star) - 1 - t_star) - 10) / (
            c * (np.exp(t_star) - 1))
    # the compiled path interpolates the crossing; the Python path checks
    # every few derivative calls and keeps a time point outside
    for backend, late in (("casadi", 2e-3), ("python", 0.1)):
        with pytest.raises(SimulationError,
                           match=r"state 'x\[0\]' reached the bound") as info:
            avscctl.simulate(unstable, T, c * T, 0.0, bound=10.0,
                             backend=backend)
        assert t_star - 2e-3 <= info.value.time <= t_star + late, backend
        assert info.value.response.backend == backend
        assert info.value.response.time[-1] <= t_star + 0.1


def test_adams_is_the_compiled_non_stiff_method():
    # method="adams": CVODES' Adams-Moulton with fixed-point iteration, on
    # the compiled path, the same answer as BDF and the Python path to the
    # tolerance; on a sampled loop too (the period's integrator)
    blk = ct.nlsys(lambda t, x, u, p: [x[1], -np.sin(x[0]) - 0.2 * x[1]
                                       + u[0]], None, inputs=1, outputs=2,
                   states=2, name="pendulum")
    T = np.linspace(0, 20, 401)
    U = np.sin(1.3 * T) * (T > 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        adams = avscctl.simulate(blk, T, U, [0.5, 0], method="adams", rtol=1e-9,
                         atol=1e-11)
        bdf = avscctl.simulate(blk, T, U, [0.5, 0], rtol=1e-9, atol=1e-11)
    ref = avscctl.simulate(blk, T, U, [0.5, 0], backend="python", rtol=1e-11,
                   atol=1e-13)
    assert adams.backend == "casadi"
    np.testing.assert_allclose(adams.outputs, ref.outputs, atol=1e-6)
    np.testing.assert_allclose(bdf.outputs, ref.outputs, atol=1e-6)
    assert np.max(np.abs(adams.outputs - bdf.outputs)) > 0   # another method
    # a PD law sampled every 10 ms on the pendulum: one CasADi map of
    # periods, each integrated by the method asked for
    from avscctl.simulation import SampledBlock
    pd = SampledBlock(law=lambda t, x, u, p, m: ([-4.0 * u[0] - 2.0 * u[1]],
                                                 []),
                      dt=0.01, inputs=["y[0]", "y[1]"], outputs=["u[0]"],
                      name="pd")
    loop = ct.interconnect([blk, pd], inputs=[], outlist=["pendulum.y[0]"],
                           outputs=["theta"])
    Ts = np.arange(0, 5.0 + 1e-9, 0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        a = avscctl.simulate(loop, Ts, X0=[0.5, 0, 0], method="adams",
                             rtol=1e-10, atol=1e-12)
        b = avscctl.simulate(loop, Ts, X0=[0.5, 0, 0], rtol=1e-10,
                             atol=1e-12)
    assert a.backend == b.backend == "casadi"
    np.testing.assert_allclose(a.outputs, b.outputs, atol=1e-7)
    assert np.any(a.outputs != b.outputs)       # (each its own method)
