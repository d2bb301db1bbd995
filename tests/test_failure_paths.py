"""Failure reports that can be trusted (issue #31, items 1 and 2).

A bound crossing is found at its time and named on every path: the
slowly growing oscillator ``x'' - 2a x' + x = 0`` from ``x = 1`` crosses
``bound`` where the exact solution first does (its envelope grows like
``e^{a t}``); before the fix the compiled path's 64 samples of an interval
missed the peaks and handed the run on as "the solver stopped" (t = 2588
for a crossing at 6931). And the Python path keeps a budget whenever it
runs: a stall fails in seconds with the compiled path's words, a
``max_step`` no budget allows is refused before the first step.
"""

import time
import warnings

import control as ct
import numpy as np
import pytest
from scipy.optimize import brentq

from avscctl import simulate
from avscctl.simulation import SimulationError, sampled
from avscctl.simulation.backends import FALLBACK_BUDGET, budget_spent

PERIOD = 2 * np.pi

# the probe's cases: (a, bound), crossing near ln(bound) / a
CASES = [(1e-4, 2.0), (1e-3, 100.0)]

# tight enough that the integration error moves the crossing by less than
# 0.05 s (at rtol 1e-6 the trajectory's own amplitude error, 4e-3 at
# t = 7000, moves it by 40 s: the solver's answer, not the search's)
TIGHT = dict(rtol=1e-10, atol=1e-12)


def oscillator(a, inputs=0):
    # x'' - 2a x' + x = 0 (with an input u on x'' for the sampled loop)
    if inputs:
        return ct.nlsys(lambda t, x, u, p: [x[1], 2 * a * x[1] - x[0]
                                            + u[0]],
                        lambda t, x, u, p: x[:1], inputs=["u"],
                        outputs=["y"], states=2, name="osc")
    return ct.nlsys(lambda t, x, u, p: [x[1], 2 * a * x[1] - x[0]], None,
                    inputs=0, states=2, name="osc")


def exact_crossing(a, bound):
    """The first time max(|x|, |x'|) of the exact solution exceeds
    `bound`: x = e^{at} (cos wt - a/w sin wt), x' = -e^{at} sin(wt) / w,
    w = sqrt(1 - a^2); a root of the closed form (brentq)."""
    w = np.sqrt(1 - a * a)

    def excess(t):
        t = np.asarray(t, dtype=float)
        x = np.exp(a * t) * (np.cos(w * t) - a / w * np.sin(w * t))
        v = -np.exp(a * t) * np.sin(w * t) / w
        return np.maximum(np.abs(x), np.abs(v)) - bound

    # no peak reaches the bound before the envelope e^{at} / w does
    start = np.log(bound * w) / a - PERIOD
    grid = np.arange(start, start + 3 * PERIOD, 1e-3)
    k = int(np.argmax(excess(grid) > 0))
    assert k > 0
    return brentq(excess, grid[k - 1], grid[k], xtol=1e-10)


def crossing(sys, T, X0, bound, **kwargs):
    """The SimulationError of a run that crosses, and its wall time."""
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(SimulationError) as info:
            simulate(sys, T, X0=X0, bound=bound, **kwargs)
    return info.value, time.perf_counter() - start


def test_the_exact_crossings_of_the_probe():
    # (against the envelope's own time, ln(bound w) / a)
    assert exact_crossing(1e-4, 2.0) == pytest.approx(6931.9148, abs=1e-3)
    assert exact_crossing(1e-3, 100.0) == pytest.approx(4605.5486, abs=1e-3)


# --- 1. the crossing, at its time, named, on every path ---------------------

@pytest.mark.slow
@pytest.mark.parametrize("a, bound, points", [
    (*CASES[0], 11), (*CASES[1], 11),       # the probe's two cases
    (*CASES[1], 2), (*CASES[1], 1001)])     # one interval; many
def test_the_compiled_path_finds_the_exact_crossing(a, bound, points):
    # 11 points: the probe's "solver stopped" at 2588; 2: one interval
    # over the whole horizon, more steps than CVODES' budget of an
    # interval before the crossing
    T = np.linspace(0, 1e4, points)
    err, wall = crossing(oscillator(a), T, [1.0, 0.0], bound,
                         backend="casadi", **TIGHT)
    assert "reached the bound" in str(err) and f"<= {bound:g}" in str(err)
    assert "solver stopped" not in str(err)
    # measured: 6931.915 and 4605.549 (exact 6931.9148, 4605.5486)
    assert err.time == pytest.approx(exact_crossing(a, bound), abs=0.05)
    # the partial response, up to the last time point before the crossing
    assert err.response.backend == "casadi"
    assert err.time - 1e4 / (points - 1) <= err.response.time[-1] <= err.time
    assert wall < 30


@pytest.mark.slow
@pytest.mark.parametrize("a, bound", CASES)
def test_the_python_path_finds_the_crossing_within_a_fraction_of_a_period(
        a, bound):
    err, wall = crossing(oscillator(a), np.linspace(0, 1e4, 11), [1.0, 0.0],
                         bound, backend="python", **TIGHT)
    assert "reached the bound" in str(err)
    assert "solver stopped" not in str(err)
    # measured: 1.6 s late on both (the envelope is checked at LSODA's
    # evaluations, every 16th: a peak that pokes out for 0.02 s between
    # them is missed, and the next one, a quarter period on, is named)
    assert abs(err.time - exact_crossing(a, bound)) < 0.3 * PERIOD
    assert err.response.backend == "python"
    assert wall < 30


@pytest.mark.slow
def test_auto_names_the_bound_at_the_default_tolerances():
    # the probe as it was run: CVODES at rtol 1e-6, 11 points; the run
    # stays on the compiled path (no fall-back that spends the Python
    # path's budget at t = 2588; the second case: the compiled-path tests)
    for a, bound in CASES[:1]:
        err, wall = crossing(oscillator(a), np.linspace(0, 1e4, 11),
                             [1.0, 0.0], bound)
        assert "reached the bound" in str(err), str(err)
        assert err.response.backend == "casadi"
        # the trajectory at rtol 1e-6 loses 0.4 % of its amplitude by
        # t = 7000: its own crossing is 40 to 70 s late (a = 1e-4; by the
        # search's restarts) or 5 s (a = 1e-3)
        assert 0 < err.time - exact_crossing(a, bound) < 100
        assert wall < 10


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["casadi", "python"])
def test_a_sampled_loop_finds_the_crossing_in_its_period(backend):
    # the oscillator beside a sampled gain of 0 (its exact solution is the
    # continuous one): the compiled path's map is guarded, the period it
    # stops in stepped again and the crossing found in it
    a, bound = CASES[1]
    gain = ct.nlsys(None, lambda t, x, u, p: [0.0 * u[0]], inputs=["y"],
                    outputs=["u"], dt=1.0, name="ctrl")
    loop = ct.interconnect([oscillator(a, inputs=1), sampled(gain)],
                           inputs=[], outlist=["osc.y"], outputs=["y"],
                           name="hybrid")
    err, wall = crossing(loop, np.linspace(0, 1e4, 1001), [1.0, 0.0, 0.0],
                         bound, backend=backend, **TIGHT)
    assert "state 'osc_x[0]' reached the bound |osc_x[0]| <= 100" in str(err)
    # measured: 4605.549 (compiled), 4605.550 (Python)
    assert err.time == pytest.approx(exact_crossing(a, bound), abs=0.05)
    assert err.response.backend == backend
    assert err.response.time[-1] == pytest.approx(4600.0)
    assert wall < 30


def test_a_blow_up_past_the_bound_is_still_the_crossing():
    # x' = x^2 from 1: 10 at t = 0.9, infinite at 1 (the search brackets
    # the first guarded evaluation outside, then steps past it widened)
    blow = ct.nlsys(lambda t, x, u, p: x ** 2, None, inputs=0, states=1,
                    name="blow")
    for points in (2, 201):
        err, _ = crossing(blow, np.linspace(0, 2, points), 1.0, 10.0,
                          backend="casadi")
        assert "reached the bound |x[0]| <= 10" in str(err)
        assert err.time == pytest.approx(0.9, abs=1e-4)   # (rtol 1e-6)


# --- 2. the Python path's budget, whenever it runs ---------------------------

def coulomb():
    # x'' = -x - 0.5 sign(x'): it sticks at t = 2 pi (|x| < 0.5 there),
    # where the sign chatters at the solver's scale
    return ct.nlsys(lambda t, x, u, p: [x[1], -x[0] - 0.5 * np.sign(x[1])],
                    None, inputs=0, states=2, name="coulomb")


@pytest.mark.parametrize("backend", ["python", "casadi", "auto"])
def test_a_max_step_no_budget_allows_is_refused_at_once(backend):
    # 1e-7 over 10 s in 100 intervals: 1e6 steps between two time points
    # (the Python path ran for 303 s and returned success)
    lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1,
                   name="lag")
    start = time.perf_counter()
    with pytest.raises(SimulationError, match="the run is refused") as info:
        simulate(lag, np.linspace(0, 10, 101), 1.0, 0.0, backend=backend,
                 max_step=1e-7)
    assert time.perf_counter() - start < 2
    err = info.value
    assert err.time == 0.0 and err.response.time.tolist() == [0.0]
    # names the option that raises the budget, and max_step
    assert "max_step = 1e-07 asks for 1e+06 steps between t = 0 and 0.1" \
        in str(err)
    assert "more time points, timepts, raise the budget" in str(err)
    budget = ("budget of 50000 derivative evaluations"
              if backend != "casadi" else "budget of 100000 CVODES steps")
    assert budget in str(err)
    # more time points: within the budget (1e4 steps an interval)
    short = simulate(lag, np.linspace(0, 0.01, 11), 1.0, 0.0,
                     backend=backend, max_step=1e-7)
    assert short.success


def test_a_law_that_stalls_fails_in_seconds_on_the_python_path():
    # (it had not answered after 189 s)
    T = np.linspace(0, 10, 1001)
    start = time.perf_counter()
    with pytest.raises(SimulationError) as info:
        simulate(coulomb(), T, X0=[2.0, 0.0], backend="python")
    wall = time.perf_counter() - start
    err = info.value
    # the compiled path's words, with the Python path's budget
    assert budget_spent("LSODA", f"{FALLBACK_BUDGET} derivative "
                        f"evaluations") in str(err)
    assert "np.tanh(v / eps)" in str(err)
    # where it sticks, and the response up to there
    assert err.time == pytest.approx(2 * np.pi, abs=0.01)
    assert err.response.time[-1] == pytest.approx(6.28)
    assert wall < 10


@pytest.mark.slow
def test_the_compiled_path_says_its_budget_in_the_same_words():
    with pytest.raises(SimulationError) as info:
        simulate(coulomb(), np.linspace(0, 10, 1001), X0=[2.0, 0.0],
                 backend="casadi")
    assert budget_spent("CVODES", "100000 steps") in str(info.value)
    # one sentence for both paths, the solver and its budget aside
    python = budget_spent("LSODA", "50000 derivative evaluations")
    compiled = budget_spent("CVODES", "100000 steps")
    assert python.split("between two time points")[1] == \
        compiled.split("between two time points")[1]


@pytest.mark.slow
def test_the_fall_back_keeps_a_budget_and_fails_in_seconds():
    # auto: CVODES spends its budget at the stick, the Python path takes
    # over within its own
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        resp = simulate(coulomb(), np.linspace(0, 10, 1001), X0=[2.0, 0.0],
                        ignore_errors=True)
    # measured: 3.9 s alone (CVODES 2.2 s, its locating included; LSODA
    # 1.6 s), 20 s with the simulation tests beside it on two cores
    assert time.perf_counter() - start < 40
    assert not resp.success and resp.backend == "python"
    assert "derivative evaluations) between two time points" in resp.message
    assert any("Python path, CVODES stopped" in str(w.message)
               for w in said)


@pytest.mark.slow
def test_a_long_run_has_the_budget_of_its_horizon():
    # 1600 periods on 2 time points: LSODA needs 2e5 evaluations, more
    # than one interval's budget; the horizon counts as 100 intervals
    resp = simulate(oscillator(1e-4), [0.0, 1e4], X0=[1.0, 0.0],
                    backend="python")
    assert resp.success
    w = np.sqrt(1 - 1e-8)
    x_end = np.exp(1.0) * (np.cos(w * 1e4) - 1e-4 / w * np.sin(w * 1e4))
    assert resp.states[0, -1] == pytest.approx(x_end, abs=0.05)
