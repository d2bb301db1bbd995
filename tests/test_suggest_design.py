"""`avscctl.rules.suggest_design`: a checked design from a plant's own
equations (issue 21). Bounds, not exact figures; short horizons."""

import warnings

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.controllers import AVSCDesign
from avscctl.metrics import tracking_metrics
from avscctl.plants import pure_feedback
from avscctl.plants.literature import flexible_joint
from avscctl.reference import setpoint, sinusoid
from avscctl.rules import (DesignCheckError, hidden_gains, suggest,
                           suggest_design)


def readme_plant(signs=None):
    return pure_feedback([lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5,
                          lambda xb, u: xb[0] * xb[1] + u + u ** 3 / 7],
                         signs=signs)


def negative_plant():
    # the README plant with step 2 driven the other way: g_2 <= -1
    return pure_feedback([lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5,
                          lambda xb, u: xb[0] * xb[1] - u - u ** 3 / 7])


def run(plant, design, horizon=10.0, reference=None, x0=None,
        transient=5.0, points=1001):
    """Metrics of the loop on `reference` (the suggested one), plus the
    peak |u| over the run and over its last half, and the max |e| after
    the transient against the user's 0.5 sin t (or `user`)."""
    ref = reference if reference is not None else sinusoid(0.5, 1.0,
                                                            order=1)
    loop = avscctl.closed_loop(plant, design, ref)
    x0 = [0.0] * plant.order if x0 is None else x0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, np.linspace(0, horizon, points),
                                X0=avscctl.initial_state(loop, x0),
                                ignore_errors=True)
    assert resp.success, resp.message
    m = tracking_metrics(resp, transient=transient)
    u = np.abs(resp.outputs[loop.output_index["u"]])
    m["peak_u"] = float(u.max())
    m["u_needed"] = float(u[resp.time > horizon / 2].max())
    return m


@pytest.mark.parametrize("plant, kind, integral", [
    (readme_plant(), "dsc", False), (readme_plant(), "decoupled", True),
    (readme_plant(), "coupled", False), (flexible_joint(), "dsc", False),
    (flexible_joint(), "dsc", True)])
@pytest.mark.slow
def test_the_suggested_design_tracks_within_the_target(plant, kind,
                                                       integral):
    s = suggest(plant, sinusoid(0.5, 1.0, order=1), kind,
                integral=integral, horizon=10.0)
    assert isinstance(s.design, AVSCDesign) and s.design.kind == kind
    assert (s.design.integral_gain is not None) == integral
    # stable at rest, bounded: the checks ran
    assert all(v < 0 for v in s.checks["rest_eigenvalue"].values())
    assert s.checks["run"] == "bounded"
    # the speeds ladder; each filter faster than the step it feeds
    assert np.all(np.diff(s.speeds) > 0)
    if kind == "dsc":
        assert np.all(1 / np.array(s.design.tau) > np.array(s.speeds[1:]))
    m = run(plant, s.design, reference=s.reference)
    assert m["max_abs_error"] < 0.04 * 0.5
    # adaptation on: psi_1 moved
    assert m["final_psi[0]"] > 1e-3
    # no start-up kick: the suggested reference starts at the plant's rest
    # (measured: the joint peaked at 7e3-9e3 against 1.4 without it)
    assert m["peak_u"] < 5 * m["u_needed"]


def test_flexible_joint_hidden_gains_are_read_from_its_equations():
    s = suggest(flexible_joint(), sinusoid(0.5, 1.0, order=1), "dsc",
                horizon=5.0, check=False)
    np.testing.assert_allclose(np.array(s.hidden_gains),
                               [[1, 1], [40, 40], [1, 1], [1, 1]], rtol=1e-9)
    # k_i = Lambda_i / ((1 + share) |g_i|): step 2's is 40 times smaller
    k = [step.k for step in s.design.steps]
    assert k[1] == pytest.approx(s.speeds[1] / 80)
    assert s.reasons and s.seconds > 0


def test_hidden_gains_exact_and_by_differences_agree():
    from avscctl.rules import _difference_gains
    X = np.array([[0.3, -0.2], [1.0, 0.5]])
    U = np.array([0.4, -1.0])
    exact = hidden_gains(readme_plant(), X, U)
    # g_1 = 1 + 3 x2^2 / 5, g_2 = 1 + 3 u^2 / 7
    np.testing.assert_allclose(exact, np.column_stack(
        [1 + 3 * X[:, 1] ** 2 / 5, 1 + 3 * U ** 2 / 7]), rtol=1e-12)
    np.testing.assert_allclose(_difference_gains(readme_plant(), X, U),
                               exact, rtol=1e-7)


def test_a_negative_hidden_gain_is_found_and_followed():
    s = suggest(negative_plant(), sinusoid(0.5, 1.0, order=1), "dsc",
                horizon=10.0)
    assert s.signs == (1, -1) and s.design.signs == (1, -1)
    assert run(negative_plant(), s.design,
               reference=s.reference)["max_abs_error"] < 0.02
    # a plant that states its signs gets the same design
    stated = suggest_design(pure_feedback(negative_plant().functions,
                                          signs=(1, -1)),
                            sinusoid(0.5, 1.0, order=1), horizon=10.0)
    assert stated.signs == (1, -1)


def test_bad_kind_plant_and_reference_are_refused():
    ref = sinusoid(0.5, 1.0, order=1)
    with pytest.raises(ValueError, match="kind must be one of"):
        suggest_design(readme_plant(), ref, "pid")
    with pytest.raises(TypeError, match="must be a PureFeedbackPlant"):
        suggest_design(ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1,
                                states=1, name="plant"), ref)
    with pytest.raises(TypeError, match="without inputs or states"):
        suggest_design(readme_plant(), setpoint(order=1))
    with pytest.raises(ValueError, match="ratio must be > 1"):
        suggest_design(readme_plant(), ref, ratio=1.0)


def test_a_gain_that_changes_sign_is_named():
    # g_1 = 2 x2: zero at rest
    plant = pure_feedback([lambda xb, x2: x2 * x2, lambda xb, u: u])
    with pytest.raises(ValueError, match="g_1 = df_1/dx_2 changes sign"):
        suggest_design(plant, sinusoid(0.5, 1.0, order=1))


@pytest.mark.slow
def test_a_failing_check_says_which_and_why():
    # measured: a smooth term 50 times the feedback at rest (share=50)
    # drives the joint's motor speed out of its grid's envelope in 1.3 s
    with pytest.raises(DesignCheckError,
                       match=r"check 'run stays bounded' failed over 5 s: .*"
                             r"x\[3\].* reached the bound"):
        suggest_design(flexible_joint(), sinusoid(0.5, 1.0, order=1),
                       share=50.0, horizon=5.0)


def test_the_onset_starts_the_reference_at_rest_and_ends_on_it():
    user = sinusoid(0.5, 1.0, order=3)
    s = suggest(flexible_joint(), user, "dsc", horizon=5.0, check=False)
    ref = s.reference
    assert ref is not user and ref.output_labels == user.output_labels
    # all four derivatives zero at t = 0: the plant at rest matches it
    np.testing.assert_allclose(ref.output(0.0, [], []), 0.0, atol=1e-15)
    # onset: 4 lags of T = 1 / (4 w) = 0.25 s; after 5 m T = 5 s the
    # user's reference to 2e-4 of the amplitude (6e-5 measured on yd[3])
    for t in (5.0, 7.3):
        np.testing.assert_allclose(ref.output(t, [], []),
                                   user.output(t, [], []), atol=1e-4)
    # the derivatives are each other's derivatives
    h, t = 1e-6, 0.4
    d = (ref.output(t + h, [], []) - ref.output(t - h, [], [])) / (2 * h)
    np.testing.assert_allclose(d[:-1], ref.output(t, [], [])[1:], rtol=1e-6)
    assert any("lags" in r for r in s.reasons)
    # onset=None: the user's reference itself
    assert suggest(flexible_joint(), user, "dsc", horizon=5.0, check=False,
                   onset=None).reference is user
    with pytest.raises(ValueError, match="onset must be"):
        suggest(flexible_joint(), user, onset="soon", check=False)


@pytest.mark.parametrize("kind, integral", [("dsc", False),
                                            ("decoupled", True)])
@pytest.mark.slow
def test_magnetic_levitation_starts_at_its_rest_and_tracks(kind, integral):
    # the coil current rests at 6.26 A, so z_3 (and z_2, z_1) rest away
    # from 0: the rule starts psi and the reference at the loop's rest and,
    # without integral action, raises the speeds until |e| at rest <= e*/2
    from avscctl.plants.literature import magnetic_levitation
    plant, x0 = magnetic_levitation(), [0.05, 0.0, 6.2642]
    user = sinusoid(0.01, 1.0, offset=0.05, order=1)
    s = suggest(plant, user, kind, integral=integral, x0=x0, horizon=10.0)
    m = run(plant, s.design, reference=s.reference, x0=x0)
    assert m["max_abs_error"] < 0.04 * 0.01
    assert m["peak_u"] < 5 * m["u_needed"]
    assert m["final_psi[0]"] > 1e-4


@pytest.mark.slow
def test_three_tanks_start_at_their_rest_levels_and_track():
    # 10 + sin(0.02 t) cm about rest levels of 10 cm (u* = 2.99 V): with
    # integral action k_I is lowered to what the slow tanks follow
    from avscctl.plants.literature import three_tank
    plant, x0 = three_tank(), [10.0, 10.0, 10.0]
    user = sinusoid(1.0, 0.02, offset=10.0, order=1)
    s = suggest(plant, user, "decoupled", integral=True, x0=x0,
                horizon=400.0)
    assert s.design.integral_gain < 0.1
    m = run(plant, s.design, horizon=400.0, reference=s.reference, x0=x0,
            transient=200.0, points=4001)
    assert m["max_abs_error"] < 0.04 * 1.0
    assert m["peak_u"] < 5 * m["u_needed"]


def test_the_integral_start_holds_z1_at_its_rest():
    # y_s = start + (y_d - start) s(t) - c e^{-k t}: with the plant at rest
    # at start, e = start - y_s and z_1 = e + k int e stays at c
    from avscctl.rules import _onset_reference
    c, k = -0.1, 0.5
    user = sinusoid(1.0, 0.02, offset=10.0, order=1)
    ref = _onset_reference(user, 10.0, 16.7, 3, offset=c, decay=k)
    y0, y1 = ref.output(0.0, [], [])
    assert y0 == pytest.approx(10.0 - c) and y1 == pytest.approx(c * k)
    # z_1(t) = e + k int e with e = 10 - y_s: at t = 2 (the onset's part is
    # still below 1e-4 there)
    t = np.linspace(0.0, 2.0, 2001)
    e = np.array([10.0 - ref.output(tk, [], [])[0] for tk in t])
    integral = np.concatenate([[0.0], np.cumsum((e[1:] + e[:-1]) / 2
                                                * np.diff(t))])
    np.testing.assert_allclose(e + k * integral, c, atol=2e-4)


# --- a plant with a finite escape (issue 31, item 6) ----------------------

def escape_plant():
    # x1' = x1^2 + x2, x2' = x2^3 + u: open loop, x1(0) = 1 escapes at t = 1
    return pure_feedback([lambda xb, x2: xb[0] ** 2 + x2,
                          lambda xb, u: xb[1] ** 3 + u])


@pytest.mark.parametrize("kind", ["dsc", "decoupled", "coupled"])
def test_a_design_for_a_finite_escape_plant_is_checked_over_its_horizon(
        kind):
    import time
    started = time.perf_counter()
    s = suggest(escape_plant(), sinusoid(0.5, 1.0, order=1), kind,
                horizon=10.0)
    assert time.perf_counter() - started < 10
    assert s.checks["run"] == "bounded"
    # what the check ran, run again over the whole horizon: it tracks
    loop = s.closed_loop(escape_plant())
    T = np.linspace(0.0, 10.0, 1001)
    resp = avscctl.simulate(loop, T, X0=avscctl.initial_state(
        loop, [0.0, 0.0]))
    assert resp.success
    e = np.asarray(resp.outputs[loop.output_index["e"]])
    assert np.all(np.isfinite(resp.states))
    assert np.max(np.abs(e[T >= 5.0])) < 0.02


@pytest.mark.slow
def test_a_design_whose_run_escapes_is_refused_naming_the_time():
    import time
    from avscctl import rules
    plant = escape_plant()
    s = suggest(plant, sinusoid(0.5, 1.0, order=1), "dsc", horizon=10.0)
    # the loop started where its own check would see it leave
    started = time.perf_counter()
    with pytest.raises(DesignCheckError, match=r"^check 'run stays "
                       r"bounded' failed over 10 s: .* failed at t = "
                       r"[0-9.e-]+: .*the loop diverged$"):
        rules._checks_of(plant, s.design, s.reference, np.array([5.0, 0.0]),
                         0.0, [0.0, 0.0], 10.0)
    # and from there the rule refuses to suggest one, naming the time
    with pytest.raises(DesignCheckError, match=r"failed at t = 0\.0[0-9]+"):
        suggest(plant, sinusoid(0.5, 1.0, order=1), "dsc", x0=[5.0, 0.0])
    assert time.perf_counter() - started < 10


def test_a_run_that_ends_without_error_but_escaped_is_named():
    from types import SimpleNamespace

    from avscctl.rules import _escape_time
    ok = SimpleNamespace(time=np.array([0.0, 1.0, 2.0]),
                         states=np.ones((2, 3)), outputs=np.ones((3, 3)))
    assert _escape_time(ok) is None
    ok.outputs[1, 2] = np.inf
    assert _escape_time(ok) == 2.0
    ok.states[0, 1] = np.nan
    assert _escape_time(ok) == 1.0
