"""Scenario operating points and modes, against closed forms and
python-control."""

import dataclasses

import control as ct
import numpy as np
import pytest

from avscctl.scenarios import scenario
from avscctl.scenarios.linearization import linearize_scenario, modes


def test_modes_match_control_damp():
    rng = np.random.default_rng(4)
    sys = ct.ss(rng.normal(size=(6, 6)), np.zeros((6, 1)), np.eye(6), 0)
    wn, zeta, poles = ct.damp(sys, doprint=False)
    table = modes(poles)
    order = np.lexsort((-poles.imag, -poles.real))
    np.testing.assert_allclose(table["natural_frequency_rad_s"], wn[order])
    np.testing.assert_allclose(table["damping_ratio"], zeta[order])
    assert table["real"].is_monotonic_decreasing


def test_decoupled_loop_at_rest_is_its_linear_part():
    # At the origin with setpoint 0 the bounds psi_i decay to 0 (psi' =
    # -gamma sigma psi) and only alpha_i = -k z_i is left. With k = 3 on
    # x1' = x1 + x2, x2' = x3, x3' = u (the linear part of the plant) the
    # error dynamics have the characteristic polynomial
    # s^3 + 2 s^2 + 6 s + 18: Routh (2 * 6 < 18) says unstable.
    lin = linearize_scenario(scenario("third-order-decoupled"))
    assert lin.kind == "equilibrium" and lin.residual < 1e-12
    eigs = np.sort_complex(np.linalg.eigvals(lin.linear.A))
    expected = np.sort_complex(np.concatenate(
        [np.roots([1, 2, 6, 18]), [-0.5 * 0.05] * 3]))
    np.testing.assert_allclose(eigs, expected, atol=1e-6)
    # so the run does not come to rest there: it stays on a limit cycle
    # that keeps psi > 0
    assert lin.distance > 1e-3


def test_cstr_dsc_equilibrium_agrees_with_control_linearize():
    base = scenario("cstr-dsc")
    sc = base.replace(design=dataclasses.replace(base.design, tau=(0.005,)))
    lin = linearize_scenario(sc)
    assert lin.kind == "equilibrium" and lin.residual < 1e-6
    x1 = lin.point()["plant_x[0]"]
    assert x1 == pytest.approx(0.4472, abs=0.01)
    ours = np.sort_complex(np.linalg.eigvals(lin.linear.A))

    def forward(eps):
        # python-control's forward difference: error O(eps)
        theirs = np.sort_complex(np.linalg.eigvals(ct.linearize(
            lin.system, lin.states, lin.inputs, eps=eps).A))
        return np.max(np.abs(theirs - ours) / np.abs(ours))
    errors = [forward(eps) for eps in (1e-6, 1e-7, 1e-8)]
    # the forward differences converge to our central one, about 10x per
    # decade of eps (its default 1e-6 is 2.7 % off here: delta = 0.05
    # makes the smooth term sharply curved)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-3
    assert 5 < errors[0] / errors[1] < 20 and 5 < errors[1] / errors[2] < 20
    assert lin.modes()["stable"].all()


def test_shaft_pi_steady_rotation_has_the_free_rotation_mode():
    # PI on speed never sees the angles: turning the whole chain by a
    # constant angle is a mode with eigenvalue 0; the rest are stable
    lin = linearize_scenario(scenario("shaft-pi"))
    assert lin.kind == "steady rotation"
    assert lin.time == pytest.approx(scenario("shaft-pi").horizon)
    table = lin.modes()
    assert abs(table["real"][0]) < 1e-8 and abs(table["imag"][0]) < 1e-8
    assert (table["real"][1:] < 0).all()
    # the speeds and the twist are at rest (the ramp has levelled off)
    assert lin.residual < 1e-2


def test_shaft_dsc_steady_rotation_is_stable():
    lin = linearize_scenario(scenario("shaft-dsc"))
    assert lin.modes()["stable"].all()
    # the slowest modes are the sigma-leakage of the weights, -Gamma sigma
    assert lin.modes()["real"][0] == pytest.approx(-1 * 0.01, rel=1e-3)


def test_a_shaft_still_accelerating_is_not_a_steady_rotation():
    from avscctl.analysis import OperatingPointError
    with pytest.raises(OperatingPointError, match="still accelerates"):
        linearize_scenario(scenario("shaft-dsc").with_horizon(2.0))
