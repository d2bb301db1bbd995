"""The compiled path of simulate: which loops take it, fall-backs, reuse of
the trace across parameters, exact linearisation, and the README's result
tables at their full horizons."""

import sys
import warnings

import numpy as np
import pytest

import control as ct

import avscctl
from avscctl import simulation
from avscctl.controllers import dsc
from avscctl.plants import pure_feedback
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid
from avscctl.scenarios.linearization import linearize_scenario
from avscctl.simulation import (CompiledPathWarning, TraceMismatchWarning,
                                compiled)

casadi = pytest.importorskip("casadi")


@pytest.fixture(autouse=True)
def fresh_messages(monkeypatch):
    # each test sees the fall-back messages afresh (they are said once)
    monkeypatch.setattr(simulation.backends, "_said", set())


def _readme_design():
    return dsc([RBFNetwork.grid([-1.5, -1.5], [1.5, 1.5], 5, 1.0),
                RBFNetwork.grid([-2, -2], [2, 2], 5, 1.5)],
               k=3.0, gamma=0.5, sigma=0.05, delta=0.05, tau=0.01)


def _run_user_plant(f2, backend="auto"):
    plant = pure_feedback([lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5, f2])
    loop = avscctl.closed_loop(plant, _readme_design(),
                               sinusoid(0.5, 1.0, order=1))
    return avscctl.simulate(loop, np.linspace(0, 10, 501),
                            X0=avscctl.initial_state(loop, [0.2, 0.0]),
                            backend=backend, rtol=1e-9, atol=1e-11)


@pytest.mark.slow
def test_user_plant_written_with_numpy_takes_the_compiled_path():
    # the README's plant, with a numpy ufunc: it traces as written
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        fast = _run_user_plant(lambda xb, u: np.sin(xb[0]) * xb[1] + u
                               + u ** 3 / 7)
    assert fast.backend == "casadi"
    slow = _run_user_plant(lambda xb, u: np.sin(xb[0]) * xb[1] + u
                           + u ** 3 / 7, backend="python")
    scale = np.max(np.abs(slow.states), axis=1, keepdims=True)
    assert np.all(np.abs(fast.states - slow.states) <= 1e-5 * scale)


def _branching(xb, u):
    # a Python `if` on a state: runs on numbers, not on symbols
    if xb[0] > 0:
        return xb[0] * xb[1] + u + u ** 3 / 7
    return -xb[0] * xb[1] + u + u ** 3 / 7


@pytest.mark.slow
def test_branching_user_plant_falls_back_naming_the_block():
    with pytest.warns(CompiledPathWarning) as said:
        slow = _run_user_plant(_branching)
    assert slow.backend == "python"
    messages = [str(w.message) for w in said]
    assert len(messages) == 1 and "\n" not in messages[0]
    assert "block 'plant'" in messages[0] and "Python path" in messages[0]
    # said once: the second run is silent
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        _run_user_plant(_branching)
    # the same answer as the branch-free form |x1| x2 on the compiled path
    fast = _run_user_plant(lambda xb, u: abs(xb[0]) * xb[1] + u + u ** 3 / 7)
    assert fast.backend == "casadi"
    scale = np.max(np.abs(slow.states), axis=1, keepdims=True)
    assert np.all(np.abs(fast.states - slow.states) <= 1e-5 * scale)
    with pytest.raises(ValueError, match="block 'plant'"):
        _run_user_plant(_branching, backend="casadi")


def test_python_path_runs_where_casadi_cannot_be_imported(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)     # import fails
    monkeypatch.setattr(compiled, "_cache", type(compiled._cache)())
    sc = avscctl.scenario("cstr-dsc").with_horizon(2.0)
    with pytest.warns(CompiledPathWarning, match="CasADi is not installed"):
        resp = avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state)
    assert resp.backend == "python" and resp.success
    with pytest.raises(ImportError, match="pip install casadi"):
        avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state,
                         backend="casadi")
    lin = avscctl.linearize(sc.system.plant, ([0.4472, 2.752], [0.0]))
    assert lin.method == "central"


@pytest.mark.slow
def test_one_trace_serves_every_parameter_value():
    # a sweep builds a new loop for every run: one trace per structure
    from avscctl.config import apply_overrides
    base = avscctl.scenario("cstr-dsc").with_horizon(5.0)
    other = apply_overrides(base, {"design.k": 4.0, "plant.Da": 0.08})
    first = compiled.compile_loop(base.system)
    assert compiled.compile_loop(other.system) is first
    for sc in (base, other):
        fast = avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state,
                                backend="casadi", rtol=1e-9, atol=1e-11)
        slow = avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state,
                                backend="python", rtol=1e-9, atol=1e-11)
        scale = np.max(np.abs(slow.states), axis=1, keepdims=True)
        assert np.all(np.abs(fast.states - slow.states) <= 1e-5 * scale)
    # and the gains did change the run
    e = [avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state)
         .outputs[2] for sc in (base, other)]
    assert np.max(np.abs(e[0] - e[1])) > 1e-3


def test_time_varying_input_takes_the_compiled_path():
    # (it fell back to the Python path, said; now the input is linear per
    # interval in the trace: tests/test_compiled_inputs.py)
    import control as ct
    lag = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0]], None, inputs=1,
                   states=1, name="lag_nl")
    T = np.linspace(0, 1, 11)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        resp = avscctl.simulate(lag, T, X0=0.0, U=np.sin(T))
    assert resp.backend == "casadi"
    ref = avscctl.simulate(lag, T, X0=0.0, U=np.sin(T), backend="python",
                           rtol=1e-10, atol=1e-12)
    # (CVODES restarted at each knot: about 2e-6 at the default rtol 1e-6)
    np.testing.assert_allclose(resp.states, ref.states, atol=1e-5)


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="RK45"), "solve_ivp method"),
])
def test_compiled_path_refuses_python_only_options(kwargs, match):
    sc = avscctl.scenario("cstr-dsc").with_horizon(1.0)
    with pytest.raises(ValueError, match=match):
        avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state,
                         backend="casadi", **kwargs)


def test_unknown_backend_is_refused():
    sc = avscctl.scenario("cstr-dsc").with_horizon(1.0)
    with pytest.raises(ValueError, match="backend must be one of"):
        avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state,
                         backend="jax")


# --- exact linearisation ---------------------------------------------------

def _relative(A, B):
    return np.max(np.abs(A - B)) / np.max(np.abs(B))


@pytest.mark.parametrize("name", ["cstr-dsc", "third-order-dsc",
                                  "third-order-decoupled"])
def test_exact_linearisation_equals_central_differences(name):
    # at the CSTR saddle and the third-order origin (linearize_scenario
    # settles the loop and polishes the equilibrium)
    lin = linearize_scenario(avscctl.scenario(name))
    # (the polished third-order origin can come out as subnormal numbers,
    # ~1e-316, whose signs pick one side of the |.| kinks there: the exact
    # Jacobian is then one-sided, the central difference the mean)
    x = np.where(np.abs(lin.states) < 1e-300, 0.0, lin.states)
    u = lin.inputs
    exact = avscctl.linearize(lin.system, (x, u), method="exact")
    central = avscctl.linearize(lin.system, (x, u), method="central")
    assert exact.method == "exact" and central.method == "central"
    for M in "AB":
        assert _relative(getattr(exact, M), getattr(central, M)) < 1e-6, M
    # the outputs hold u, whose high gain amplifies the differences'
    # truncation error (1.8e-6 at the CSTR saddle): it halves with eps
    # (O(eps^2)), toward the exact Jacobian
    finer = avscctl.linearize(lin.system, (x, u), method="central",
                              eps=3e-6)
    for M in "CD":
        err, err_finer = (_relative(getattr(exact, M), getattr(c, M))
                          for c in (central, finer))
        assert err < 1e-5 and (err < 1e-9 or err_finer < err / 2), M


def test_exact_linearisation_of_the_third_order_origin():
    # at the origin with psi = 0 the decoupled loop is its linear part,
    # s^3 + 2 s^2 + 6 s + 18, and -gamma sigma three times (README)
    lin = linearize_scenario(avscctl.scenario("third-order-decoupled"))
    exact = avscctl.linearize(lin.system, (lin.states, lin.inputs))
    assert exact.method == "exact" and lin.linear.method == "exact"
    eig = np.sort_complex(np.linalg.eigvals(exact.A))
    expected = np.sort_complex(np.concatenate(
        [np.roots([1, 2, 6, 18]), [-0.025] * 3]))
    np.testing.assert_allclose(eig, expected, atol=1e-6)


def test_exact_linearisation_refuses_a_loop_that_does_not_trace():
    plant = pure_feedback([lambda xb, x2: xb[0] + x2, _branching])
    with pytest.raises(ValueError, match="method 'exact' cannot.*'plant'"):
        avscctl.linearize(plant, ([0.1, 0.2], [0.0]), method="exact")
    assert avscctl.linearize(plant, ([0.1, 0.2], [0.0])).method == "central"


# --- the README's result tables, at their full horizons ------------------

#: max error after the transient and peak |u| of the README tables
#: (chapters 2-5), measured with `avscctl reproduce`.
README_RESULTS = {
    "third-order-decoupled": (0.0062, 11.1),
    "third-order-coupled": (0.0062, 11.6),
    "third-order-dsc": (0.0062, 12.7),
    "cstr-decoupled": (0.0056, 136.7),
    "cstr-coupled": (0.0057, 96.3),
    "cstr-coupled-large-gains": (0.0010, 1139.2),
    "cstr-coupled-integral": (0.0006, 247.7),
    "cstr-dsc": (0.0057, 103.7),
    "cstr-dsc-integral": (0.0006, 236.2),
    "shaft-open-loop": (0.628, 30.0),
    "shaft-pi": (0.064, 27.4),
    "shaft-decoupled": (0.016, 41.1),
    "shaft-decoupled-avsc": (0.023, 27.4),
    "shaft-dsc": (0.026, 27.4),
    "shaft-dsc-avsc": (0.026, 27.4),
    "shaft4-open-loop": (0.166, 30.0),
    "shaft4-pi": (0.066, 29.8),
    "shaft4-dsc": (0.106, 68.7),
}


@pytest.mark.parametrize("name", sorted(README_RESULTS))
@pytest.mark.slow
def test_readme_results_hold_at_full_horizon(name):
    error, peak_u = README_RESULTS[name]
    m = avscctl.scenario(name).run().metrics
    assert m["max_abs_error"] == pytest.approx(error, rel=0.1)
    assert m["max_abs_u"] == pytest.approx(peak_u, rel=0.1)


def test_math_functions_on_signals_get_a_hint_to_use_numpy():
    import math
    plant = pure_feedback([lambda xb, x2: math.sin(xb[0]) + x2,
                           lambda xb, u: u])
    loop = avscctl.closed_loop(plant, dsc(
        [RBFNetwork.grid([-1.5, -1.5], [1.5, 1.5], 5, 1.0),
         RBFNetwork.grid([-2, -2], [2, 2], 5, 1.5)], k=3.0, gamma=0.5,
        sigma=0.05, delta=0.05, tau=0.01), sinusoid(0.5, 1.0, order=1))
    with pytest.raises(ValueError, match=r"math.sin.*np.sin"):
        avscctl.simulate(loop, np.linspace(0, 1, 11),
                         X0=avscctl.initial_state(loop, [0.2, 0.0]),
                         backend="casadi")


def test_a_reused_trace_is_checked_against_the_float_law():
    # two plants named by the same key but with other constants (a copied
    # example with a coefficient changed): the second must not run on the
    # first one's trace
    def plant(c):
        return pure_feedback([lambda xb, x2: -c * xb[0] + x2,
                              lambda xb, u: u], key="same-key")
    T = np.linspace(0, 1, 11)
    for c in (0.05, 2.0):
        sys = plant(c)
        got = avscctl.simulate(sys, T, X0=[1.0, 0.0], backend="casadi")
        ref = avscctl.simulate(sys, T, X0=[1.0, 0.0], backend="python",
                               rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(got.states, ref.states, rtol=1e-5,
                                   atol=1e-7)
    # a parameter the block reads but does not declare, given later
    lag = ct.nlsys(lambda t, x, u, p: -p.get("k", 1.0) * x, None, inputs=0,
                   states=1, name="lag")
    first = avscctl.simulate(lag, T, X0=1.0, backend="casadi")
    # (k is not a symbol of the trace: the Python path, said, not the
    # stale trace; k is a name the block reads, so no "no block" warning)
    with pytest.warns(TraceMismatchWarning, match="trace disagrees"):
        second = avscctl.simulate(lag, T, X0=1.0, params={"k": 5.0})
    assert second.backend == "python"
    np.testing.assert_allclose(first.states[0, -1], np.exp(-1.0), rtol=1e-5)
    np.testing.assert_allclose(second.states[0, -1], np.exp(-5.0), rtol=1e-4)


SCALE = 1.0          # a module-level constant a user's law reads


def test_trace_reuse_never_changes_an_answer():
    # loops that differ only in what a trace key cannot see: a closed-over
    # constant, a global, an undeclared parameter and a shared key; every
    # compiled answer equals the Python path's
    global SCALE
    T = np.linspace(0, 1, 11)

    def closed(c):
        return pure_feedback([lambda xb, x2: -c * xb[0] + x2,
                              lambda xb, u: -xb[1] + u], key="one-key")

    def from_global():
        return pure_feedback([lambda xb, x2: -SCALE * xb[0] + x2,
                              lambda xb, u: -xb[1] + u], key="one-key")

    def undeclared():
        return ct.nlsys(lambda t, x, u, p: [-p.get("k", 1.0) * x[0]], None,
                        inputs=0, states=1, name="lag")

    runs = [(closed(c), {}) for c in (0.1, 1.0, 3.0)]
    for value in (0.5, 2.5):
        SCALE = value
        runs.append((from_global(), {}))
    SCALE = 1.0
    runs += [(undeclared(), {}), (undeclared(), {"k": 4.0})]
    for system, params in runs:
        x0 = [1.0] * system.nstates
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            got = avscctl.simulate(system, T, X0=x0, params=params or None)
            ref = avscctl.simulate(system, T, X0=x0, params=params or None,
                                   backend="python", rtol=1e-10,
                                   atol=1e-12)
        np.testing.assert_allclose(got.states, ref.states, rtol=1e-5,
                                   atol=1e-7)


def test_a_parameter_read_but_not_declared_is_said_in_words():
    # python-control's inverted-pendulum example reads params['m'] given to
    # the interconnection only: the trace cannot hold it; the fall-back
    # says so in words (was the bare key: "block 'invpend': 'm'")
    blk = ct.nlsys(lambda t, x, u, p: [-p["m"] * x[0] + u[0]],
                   lambda t, x, u, p: x, inputs=["u"], outputs=["y"],
                   states=1, name="invpend")
    loop = ct.interconnect([blk], inputs=["u"], outputs=["y"],
                           params={"m": 2.0}, name="loop")
    T = np.linspace(0, 1, 11)
    with pytest.warns(CompiledPathWarning,
                      match=r"block 'invpend': it reads params\['m'\], "
                            r"which it does not declare"):
        resp = avscctl.simulate(loop, T, 1.0, [1.0])
    assert resp.backend == "python"
    # x' = -2 x + 1 from x = 1
    np.testing.assert_allclose(resp.states[0], 0.5 + 0.5 * np.exp(-2 * T),
                               rtol=1e-6)
