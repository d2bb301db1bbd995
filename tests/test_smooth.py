"""Smooth variable-structure terms (methods.md section 3, Lemma 2.2.3)."""

import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from avscctl.smooth import TANH_RESIDUAL, nu, nu_tanh, residual, smooth_term

reals = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=500, deadline=None)
@given(z=st.floats(-1e3, 1e3, **reals), psi=st.floats(0, 1e3, **reals),
       beta=st.floats(1e-3, 1e3, **reals), delta=st.floats(1e-4, 10, **reals))
def test_rational_term_leaves_at_most_delta(z, psi, beta, delta):
    # |z| psi beta + z nu <= delta
    value = abs(z) * psi * beta + z * nu(z, psi, beta, delta)
    # exact: |z|pb delta / (|z|pb + delta) < delta; allow rounding of |z|pb
    assert value <= delta + 1e-14 * abs(z) * psi * beta


@settings(max_examples=500, deadline=None)
@given(z=st.floats(-1e3, 1e3, **reals), psi=st.floats(0, 1e3, **reals),
       beta=st.floats(1e-3, 1e3, **reals), delta=st.floats(1e-4, 10, **reals))
def test_tanh_term_leaves_at_most_0_2785_delta(z, psi, beta, delta):
    value = abs(z) * psi * beta + z * nu_tanh(z, psi, beta, delta)
    assert value <= TANH_RESIDUAL * delta + 1e-14 * abs(z) * psi * beta


def test_tanh_constant_is_the_maximum():
    # max_x |x| - x tanh(x) by a second method (scalar maximisation)
    res = scipy.optimize.minimize_scalar(lambda x: -(x - x * np.tanh(x)),
                                         bounds=(0, 5), method="bounded")
    assert -res.fun == pytest.approx(TANH_RESIDUAL, abs=1e-4)
    assert -res.fun <= TANH_RESIDUAL


def test_terms_oppose_z_and_vanish_at_zero():
    z = np.linspace(-2, 2, 41)
    for f in (nu, nu_tanh):
        v = f(z, 1.3, 2.0, 0.05)
        assert np.all(v * z <= 0)
        assert f(0.0, 1.3, 2.0, 0.05) == 0.0
        # far from the surface both approach -psi beta sign(z)
        assert f(100.0, 1.3, 2.0, 0.05) == pytest.approx(-2.6, rel=1e-3)


def test_rational_term_is_c1_at_zero():
    # slope at 0 from both sides: -(psi beta)^2 / delta
    h = 1e-7
    slope = (nu(h, 1.0, 2.0, 0.1) - nu(-h, 1.0, 2.0, 0.1)) / (2 * h)
    assert slope == pytest.approx(-4.0 / 0.1, rel=1e-5)


def test_lookup_and_residual():
    assert smooth_term("rational") is nu
    assert smooth_term("tanh") is nu_tanh
    assert residual("tanh", 0.1) == pytest.approx(0.02785)
    with pytest.raises(ValueError, match="smooth must be one of"):
        smooth_term("sign")
    with pytest.raises(ValueError, match="delta must be > 0"):
        residual("rational", 0.0)
