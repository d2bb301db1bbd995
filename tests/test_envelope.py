"""The compact set a run must stay in: a divergence is a failed run.

A plant nobody here tuned: the single-link flexible-joint robot (Spong
1987) in strict-feedback form, the hidden gain of step 2 being the joint
stiffness over the link inertia (40). The README's gains do not hold it:
the loop diverges within 0.2 s. Before the envelope, CVODES integrated it
to |y| ~ 1e9 and reported success, or stopped and handed it to a Python
solver that ran for minutes.
"""

import time
import warnings

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.controllers import dsc
from avscctl.plants.literature import flexible_joint
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid
from avscctl.simulation import CompiledPathWarning, Envelope, SimulationError
from avscctl.simulation.envelope import DEFAULT_MARGIN, design_envelope

def readme_design():
    nets = [RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0)] + [
        RBFNetwork.grid([-2] * d, [2] * d, 5 if d < 4 else 4, 1.5)
        for d in (2, 3, 4)]
    return dsc(nets, k=3.0, gamma=0.5, sigma=0.05, delta=0.05, tau=0.01)


def diverging_loop(**kwargs):
    return avscctl.closed_loop(flexible_joint(), readme_design(),
                               sinusoid(0.5, 1.0, order=1), **kwargs)


def blow_up():
    # x' = x^2 from 1: x = 1 / (1 - t), infinite at t = 1
    return ct.nlsys(lambda t, x, u, p: x ** 2, None, inputs=0, states=1,
                    name="blow")


# --- the envelope of a design -----------------------------------------------

def test_design_envelope_widens_each_grid_by_its_reach():
    env = design_envelope([(1, "x[0]", -1.5, 1.5), (2, "x[1]", 5.0, 6.0),
                           (3, "x[0]", -2.0, 2.0)])
    # reach: max(half span, |centre|); x[0] is the hull of steps 1 and 3
    assert env.bounds["x[0]"] == (-2.0 - 20.0, 2.0 + 20.0)
    assert env.bounds["x[1]"] == (5.0 - 55.0, 6.0 + 55.0)
    assert "step 2's grid [5, 6]" in env.why["x[1]"]
    assert design_envelope([]) is None
    with pytest.raises(ValueError, match="margin must be"):
        design_envelope([(1, "x", 0, 1)], margin=0)


def test_closed_loop_carries_its_design_envelope():
    loop = diverging_loop()
    # every network input of the design, its grid widened 10 times
    # (DSC: Z_1 = [x1, yd'], Z_i = [x1 .. xi])
    assert set(loop.envelope.bounds) == {"x[0]", "x[1]", "x[2]", "x[3]",
                                         "yd[1]"}
    assert loop.envelope.bounds["x[3]"] == (-2 - 2 * DEFAULT_MARGIN,
                                            2 + 2 * DEFAULT_MARGIN)
    extra = diverging_loop(envelope={"u": 1e3})
    assert extra.envelope.bounds["u"] == (-1e3, 1e3)
    assert extra.envelope.bounds["x[0]"] == loop.envelope.bounds["x[0]"]
    assert diverging_loop(envelope=False).envelope is None
    with pytest.raises(ValueError, match="neither an output nor a state"):
        diverging_loop(envelope={"speed": 3.0})
    with pytest.raises(TypeError, match="envelope must be"):
        diverging_loop(envelope=3.0)


@pytest.mark.parametrize("bounds, error, match", [
    ({"y": 0.0}, ValueError, r"bounds\['y'\] must be > 0"),
    ({"y": (2.0, 1.0)}, ValueError, "low < high"),
    ({"y": "big"}, TypeError, "a number b"),
    ([("y", 1.0)], TypeError, "bounds must be a dict"),
])
def test_bad_bounds_are_refused(bounds, error, match):
    with pytest.raises(error, match=match):
        Envelope(bounds)


# --- a divergence is a failure, found in seconds --------------------------

@pytest.mark.slow
def test_a_diverging_loop_fails_fast_naming_the_signal():
    loop = diverging_loop()
    X0 = avscctl.initial_state(loop, [0.0] * 4)
    start = time.perf_counter()
    with pytest.raises(SimulationError, match="the loop diverged") as info:
        avscctl.simulate(loop, np.linspace(0, 5, 251), X0=X0)
    wall = time.perf_counter() - start
    err = info.value
    assert "x[3]" in str(err) and "step 4's grid [-2, 2]" in str(err)
    # within 0.2 s of the start, and the partial response up to there
    assert 0.1 < err.time < 0.2
    assert err.response.success is False
    assert err.response.time[-1] <= err.time + 0.02
    # seconds, not minutes (it ran for more than 590 s before the envelope)
    assert wall < 30
    # without the envelope the same run "succeeds" with |y| ~ 1e3 or worse
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CompiledPathWarning)
        blind = avscctl.simulate(loop, np.linspace(0, 0.2, 11), X0=X0,
                                 bound=False, ignore_errors=True)
    assert np.max(np.abs(blind.outputs)) > 100


def test_the_crossing_time_is_found_on_both_paths():
    # 1 / (1 - t) = 10 at t = 0.9
    T = np.linspace(0.0, 2.0, 201)
    for backend in ("casadi", "python"):
        with pytest.raises(SimulationError,
                           match=r"state 'x\[0\]' reached the bound") as info:
            avscctl.simulate(blow_up(), T, X0=1.0, bound=10.0,
                             backend=backend)
        assert info.value.time == pytest.approx(0.9, abs=2e-3), backend
        assert info.value.response.time[-1] <= 0.9 + 0.01


def test_bounds_on_outputs_and_the_initial_point():
    lag = ct.nlsys(lambda t, x, u, p: 1.0 - x, lambda t, x, u, p: 3 * x,
                   inputs=0, outputs="y", states=1, name="lag")
    T = np.linspace(0, 5, 51)
    # y = 3 (1 - exp(-t)) passes 2 at t = ln 3 = 1.0986
    resp = avscctl.simulate(lag, T, X0=0.0, bound={"y": 2.0},
                            ignore_errors=True)
    assert not resp.success and "output 'y' reached the bound" in \
        resp.message
    assert "t = 1.09" in resp.message
    # the response up to the crossing
    assert 1.0 <= resp.time[-1] <= 1.1
    assert avscctl.simulate(lag, T, X0=0.0, bound={"y": (-1, 3.5)}).success
    with pytest.raises(ValueError, match="X0 must lie within the bound"):
        avscctl.simulate(lag, T, X0=1.0, bound={"y": 2.0})


def test_the_guard_does_not_change_a_run_inside():
    sc = avscctl.scenario("cstr-dsc").with_horizon(5.0)
    guarded = avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state)
    plain = avscctl.simulate(sc.system, sc.timepts, X0=sc.initial_state,
                             bound=False)
    assert guarded.success and guarded.backend == "casadi"
    np.testing.assert_allclose(guarded.outputs, plain.outputs, rtol=1e-9,
                               atol=1e-12)


def test_a_scenario_that_diverges_is_a_failed_run(tmp_path):
    base = avscctl.scenario("third-order-dsc")
    import dataclasses
    steps = tuple(dataclasses.replace(s, k=1e-4, gamma=1e-4)
                  for s in base.design.steps)
    sc = base.replace(design=dataclasses.replace(base.design, steps=steps),
                      x0=(0.5, 0.5, 0.5))
    start = time.perf_counter()
    with pytest.raises(SimulationError, match="the loop diverged"):
        sc.run()
    assert time.perf_counter() - start < 30
