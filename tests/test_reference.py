"""Reference sources: analytic derivatives checked by a second method."""

import pickle

import numpy as np
import pytest
import scipy.integrate

from avscctl.reference import from_functions, signal_names, sinusoid, smooth_ramp


def numeric_derivatives(ref, t, h=1e-4):
    # central differences of each output: yd[k+1] must match d/dt yd[k]
    up, down = ref.output(t + h, [], []), ref.output(t - h, [], [])
    return (up - down) / (2 * h)


@pytest.mark.parametrize("ref", [
    sinusoid(0.1, 0.5, offset=0.4472, order=3),
    sinusoid(0.5, 1.0, phase=0.3, order=3),
    smooth_ramp(10.0, order=3),
    smooth_ramp(10.0, rate=2.0, integral=True, order=4),
])
@pytest.mark.parametrize("t", [0.0, 0.7, 3.0])
def test_outputs_are_successive_derivatives(ref, t):
    values = ref.output(t, [], [])
    slopes = numeric_derivatives(ref, t)
    np.testing.assert_allclose(slopes[:-1], values[1:], rtol=1e-6, atol=1e-6)


def test_sinusoid_values():
    ref = sinusoid(0.1, 0.5, offset=0.4472, order=1)
    t = 2.0
    np.testing.assert_allclose(ref.output(t, [], []),
                               [0.4472 + 0.1 * np.sin(1.0), 0.05 * np.cos(1.0)])
    assert ref.output_labels == ["yd[0]", "yd[1]"]
    assert ref.ninputs == 0 and ref.nstates == 0


def test_ramp_integral_matches_quadrature():
    ref = smooth_ramp(10.0, integral=True, order=1)
    for t in (0.0, 0.5, 4.0):
        theta, omega = ref.output(t, [], [])
        quad, _ = scipy.integrate.quad(
            lambda s: 10 * (1 - np.exp(-s))**2, 0, t)
        assert theta == pytest.approx(quad, abs=1e-10)
        assert omega == pytest.approx(10 * (1 - np.exp(-t))**2)
    # starts at rest: theta_d(0) = w_d(0) = w_d'(0) = 0, w_d''(0) = 2 w_bar
    np.testing.assert_allclose(
        smooth_ramp(10.0, integral=True, order=3).output(0, [], []),
        [0.0, 0.0, 0.0, 20.0], atol=1e-12)


def test_user_functions():
    ref = from_functions([np.cos, lambda t: -np.sin(t)], name="r")
    np.testing.assert_allclose(ref.output(1.0, [], []),
                               [np.cos(1.0), -np.sin(1.0)])
    assert ref.name == "r"
    assert signal_names(2) == ["yd[0]", "yd[1]", "yd[2]"]


def test_bad_reference_arguments():
    with pytest.raises(ValueError, match="frequency must be > 0"):
        sinusoid(1.0, 0.0)
    with pytest.raises(ValueError, match="amplitude must be finite"):
        sinusoid(np.nan, 1.0)
    with pytest.raises(ValueError, match="order must be >= 0"):
        sinusoid(order=-1)
    with pytest.raises(TypeError, match="order must be an integer"):
        smooth_ramp(order=1.5)
    with pytest.raises(ValueError, match="rate must be > 0"):
        smooth_ramp(rate=-1.0)
    with pytest.raises(TypeError, match=r"functions\[1\] must be callable"):
        from_functions([np.sin, 1.0])
    with pytest.raises(ValueError, match="at least y_d"):
        from_functions([])
    with pytest.raises(TypeError, match="unexpected keyword argument 'freq'"):
        sinusoid(freq=1.0)


def sinusoid_per_call(amplitude, frequency, offset, phase, t, order):
    # the formula as evaluated before its constants were precomputed
    k = np.arange(order + 1)
    out = (amplitude * frequency ** k
           * np.sin(frequency * t + phase + k * np.pi / 2))
    out[0] += offset
    return out


def smooth_ramp_per_call(final, rate, integral, t, order):
    a, w = rate, final
    e1, e2 = np.exp(-a * t), np.exp(-2 * a * t)
    out = np.empty(order + 1)
    start = 0
    if integral:
        out[0] = w * (t + (2 * e1 - e2 / 2 - 1.5) / a)
        start = 1
    for k in range(start, order + 1):
        m = k - start
        if m == 0:
            out[k] = w * (1 - 2 * e1 + e2)
        else:
            out[k] = w * (-2 * (-a) ** m * e1 + (-2 * a) ** m * e2)
    return out


@pytest.mark.parametrize("order", [0, 1, 3, 6])
def test_references_equal_their_formulas(order):
    # the law (math on floats) against the formulas by numpy: to rounding
    times = np.random.default_rng(order).uniform(-1, 60, 50)
    for args in [(0.1, 0.5, 0.4472, 0.0), (2.0, 3.3, -1.0, 0.3)]:
        ref = sinusoid(*args[:2], offset=args[2], phase=args[3], order=order)
        for t in times:
            expected = sinusoid_per_call(*args, t, order)
            np.testing.assert_allclose(ref.output(t, [], []), expected,
                                       rtol=1e-13, atol=1e-13 * np.max(
                                           np.abs(expected)))
    for final, rate, integral in [(10.0, 1.0, False), (10.0, 2.0, True),
                                  (-3.0, 0.2, True)]:
        ref = smooth_ramp(final, rate=rate, integral=integral, order=order)
        for t in np.abs(times):
            expected = smooth_ramp_per_call(final, rate, integral, t, order)
            np.testing.assert_allclose(ref.output(t, [], []), expected,
                                       rtol=1e-13, atol=1e-13 * np.max(
                                           np.abs(expected)))


def test_reference_data_pickles_and_calls_as_before():
    from avscctl.reference import _SmoothRamp, _Sinusoid
    for data, expected in [
            (_Sinusoid(0.1, 0.5, 0.4472, 0.0),
             sinusoid_per_call(0.1, 0.5, 0.4472, 0.0, 1.7, 2)),
            (_SmoothRamp(10.0, 1.0, True),
             smooth_ramp_per_call(10.0, 1.0, True, 1.7, 2))]:
        clone = pickle.loads(pickle.dumps(data))
        assert clone == data
        np.testing.assert_array_equal(clone(1.7, 2), expected)


# --- the Erlang ramp: a step through n lags --------------------------------

@pytest.mark.parametrize("stages", [1, 2, 4, 7])
def test_erlang_ramp_is_n_lags_stepped_and_its_derivatives_agree(stages):
    from scipy.integrate import solve_ivp

    from avscctl.reference import erlang_ramp
    T, w = 0.3, 10.0
    ref = erlang_ramp(w, time_constant=T, stages=stages, order=stages + 1,
                      integral=True)
    # an independent method: n first-order lags integrated from rest
    def lags(t, x):
        inputs = np.concatenate([[w], x[:-1]])
        return np.append((inputs[:stages] - x[:stages]) / T, x[stages - 1])
    times = np.linspace(0, 4, 41)
    sol = solve_ivp(lags, (0, 4), np.zeros(stages + 1), t_eval=times,
                    rtol=1e-11, atol=1e-12)
    out = np.array([ref.output(t, [], []) for t in times]).T
    np.testing.assert_allclose(out[1], sol.y[stages - 1], atol=1e-8)
    np.testing.assert_allclose(out[0], sol.y[stages], atol=1e-8)  # integral
    # each output the derivative of the one before (central differences)
    h = 1e-5
    for t in (0.2, 0.9, 2.5):
        up, down = (np.array(ref.output(t + s, [], [])) for s in (h, -h))
        np.testing.assert_allclose((up - down)[:-1] / (2 * h),
                                   np.array(ref.output(t, [], []))[1:],
                                   rtol=1e-6, atol=1e-6)
    # derivatives 1..n-1 of w_d start at zero, the n-th at w / T^n
    at0 = ref.output(0.0, [], [])
    np.testing.assert_array_equal(at0[:stages], 0.0)
    assert at0[stages + 1] == pytest.approx(w / T ** stages)


def test_erlang_ramp_traces_and_checks_its_arguments():
    from avscctl.reference import erlang_ramp
    ref = erlang_ramp(5.0, time_constant=0.5, stages=3, order=3)
    np.testing.assert_allclose(ref.evaluate(0.7, [], [], backend="casadi")[0],
                               ref.output(0.7, [], []), rtol=1e-14)
    with pytest.raises(ValueError, match="stages must be >= 1"):
        erlang_ramp(time_constant=0.5, stages=0)
    with pytest.raises(ValueError, match="time_constant must be > 0"):
        erlang_ramp(time_constant=0.0, stages=2)


def test_an_erlang_start_halves_the_n4_shaft_torque_peak():
    # the N = 4 DSC as designed, with the start-up jerk taken out
    from avscctl.scenarios import scenario
    sc = scenario("shaft4-dsc")
    smooth = sc.run().metrics
    erlang = sc.replace(reference="erlang_ramp", reference_params=dict(
        final=10.0, time_constant=0.2, stages=8, integral=True,
        order=1)).run().metrics
    assert erlang["max_abs_u"] < 0.55 * smooth["max_abs_u"]     # 33.8 vs 68.7
    assert erlang["max_abs_error"] < 0.2                        # 0.156
