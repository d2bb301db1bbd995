"""Plants as python-control blocks (methods.md sections 1 and 5)."""

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.plants import (Friction, LoadDrop, PropellerLoad, cstr,
                            pure_feedback, shafting, third_order)


def test_signal_names_and_prefixed_params():
    plant = cstr(name="reactor")
    assert plant.input_labels == ["u"]
    assert plant.output_labels == ["y", "x[0]", "x[1]"]
    assert plant.state_labels == ["x[0]", "x[1]"]
    assert plant.params == {"reactor_Da": 0.072, "reactor_gamma0": 20.0,
                            "reactor_B": 8.0, "reactor_beta": 0.3}
    assert plant.order == 2 and plant.signs is None


def test_cstr_rhs_matches_equations():
    x1, x2, u = 0.3, 1.5, -0.4
    r = 0.072 * (1 - x1) * np.exp(x2 / (1 + x2 / 20))
    expected = [-x1 + r, -1.3 * x2 + 8 * r + 0.3 * u]
    np.testing.assert_allclose(cstr().dynamics(0, [x1, x2], [u]), expected,
                               rtol=1e-14)
    np.testing.assert_allclose(cstr().output(0, [x1, x2], [u]), [x1, x1, x2])


def test_cstr_params_can_be_overridden_at_call_time():
    plant = cstr()
    base = plant.dynamics(0, [0.3, 1.5], [0.0])
    more = plant.dynamics(0, [0.3, 1.5], [0.0], params={"plant_Da": 0.144})
    assert more[0] > base[0]


def test_third_order_rhs():
    x = np.array([0.5, -1.0, 2.0])
    u = 0.7
    expected = [x[0] + x[1] + x[1]**3 / 5, x[0] * x[1] + x[2] + x[2]**3 / 7,
                x[0] * x[1] * x[2] + u + u**3 / 7]
    np.testing.assert_allclose(third_order().dynamics(0, x, [u]), expected)


def test_user_plant_builds_simulates_and_linearises():
    # Not a thesis plant: x1' = -x1 + sin(x1) + x2 + x2^3/3, x2' = -p x2 + u + u^5/5
    plant = pure_feedback(
        [lambda xb, x2: -xb[0] + np.sin(xb[0]) + x2 + x2**3 / 3,
         lambda xb, u, p: -p["a"] * xb[1] + u + u**5 / 5],
        params={"a": 2.0}, name="user")
    assert plant.params == {"user_a": 2.0}
    t = np.linspace(0, 5, 201)
    resp = ct.input_output_response(plant, t, 0.0, [0.5, -0.2])
    assert resp.success and np.all(np.isfinite(resp.states))
    # the origin is an equilibrium at u = 0; the exact Jacobian there
    lin = avscctl.linearize(plant, ([0.0, 0.0], [0.0]))
    np.testing.assert_allclose(lin.A, [[0.0, 1.0], [0.0, -2.0]], atol=1e-9)
    np.testing.assert_allclose(lin.B, [[0.0], [1.0]], atol=1e-9)
    np.testing.assert_allclose(lin.C, [[1, 0], [1, 0], [0, 1]], atol=1e-12)
    # x1 decays with x2 (x1' = -x1 + sin x1 + ... <= x2-terms): bounded
    assert np.max(np.abs(resp.states)) < 1.0


def test_params_given_at_run_time_take_effect_and_then_revert():
    # an override must reach the functions (on the compiled path too, where
    # parameters are symbols of the trace), and a later run without it
    # must see the defaults again
    plant = cstr()
    t = np.linspace(0, 2, 21)
    tight = dict(rtol=1e-9, atol=1e-11)
    base = avscctl.simulate(plant, t, X0=[0.3, 1.5], U=0.0, **tight).states
    more = avscctl.simulate(plant, t, X0=[0.3, 1.5], U=0.0, **tight,
                            params={"plant_Da": 0.144}).states
    assert np.max(np.abs(more - base)) > 1e-2
    ref = ct.input_output_response(plant, t, 0.0, [0.3, 1.5],
                                   params={"plant_Da": 0.144},
                                   solve_ivp_method="LSODA",
                                   solve_ivp_kwargs=tight).states
    np.testing.assert_allclose(more, ref, rtol=1e-6, atol=1e-8)
    again = avscctl.simulate(plant, t, X0=[0.3, 1.5], U=0.0, **tight).states
    np.testing.assert_array_equal(again, base)


def test_local_params_follow_the_dict_passed_each_call():
    seen = []
    plant = pure_feedback([lambda xb, u, p: seen.append(dict(p)) or u],
                          params={"a": 1.0, "n": 2}, name="pf")
    x, u = np.array([0.0]), np.array([0.0])
    p = {"pf_a": 1.0, "pf_n": 2}
    plant.updfcn(0, x, u, p)
    plant.updfcn(0, x, u, p)
    p["pf_a"] = 3.0                   # a value changed in place: seen
    plant.updfcn(0, x, u, p)
    plant.updfcn(0, x, u, {"pf_a": 3.0, "pf_n": 2.0})    # 2.0, not 2
    # the same point and values twice: the law runs once (python-control
    # calls the output and update functions at each point); the float path
    # of the law sees floats
    assert seen == [{"a": 1.0, "n": 2.0}, {"a": 3.0, "n": 2.0}]
    assert type(seen[0]["n"]) is float
    one = pure_feedback([lambda xb, u, p: p["a"] * u], params={"a": 2.0},
                        name="one")
    assert one.updfcn(0, x, [1.0], {"one_a": 2.0})[0] == 2.0
    assert one.updfcn(0, x, [1.0], {"one_a": 5.0})[0] == 5.0


def shaft_energy_rate(plant, x, u, d, lf=1.0):
    # power balance: u w_N + sum d_j w_j - sum c w^2 - sum F(w) w - lf Q(w_1) w_1
    w = x[1::2]
    loss = plant.damping * w**2 + Friction()(w) * w
    return (u * w[-1] + d @ w - loss.sum()
            - lf * PropellerLoad()(w[0]) * w[0])


@pytest.mark.parametrize("n", [2, 3, 5])
def test_shafting_obeys_power_balance(n):
    # dE/dt with E = 1/2 sum J w^2 + 1/2 sum k phi^2 equals the input power
    # minus the losses: checks every term of the chain equations at once
    plant = shafting(n, disturbances=True, load_factor=0.7)
    rng = np.random.default_rng(n)
    for _ in range(5):
        x = rng.normal(size=2 * n) * 3
        u, d = rng.normal() * 20, rng.normal(size=n)
        dx = plant.dynamics(0, x, np.concatenate(([u], d)))
        theta, w = x[0::2], x[1::2]
        dE = (plant.inertias * w) @ dx[1::2] + (
            plant.stiffness * np.diff(theta)) @ np.diff(dx[0::2])
        np.testing.assert_allclose(dx[0::2], w)
        assert dE == pytest.approx(shaft_energy_rate(plant, x, u, d, 0.7),
                                   rel=1e-12, abs=1e-10)


def test_lossless_shaft_conserves_energy():
    plant = shafting(3, load=None, friction=None, damping=0.0)
    x0 = [0.0, 1.0, 0.1, -0.5, -0.2, 0.3]
    resp = ct.input_output_response(
        plant, np.linspace(0, 5, 501), 0.0, x0, solve_ivp_method="DOP853",
        solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-12))
    X = resp.states
    E = 0.5 * (plant.inertias @ X[1::2]**2
               + plant.stiffness @ np.diff(X[0::2], axis=0)**2)
    assert np.ptp(E) < 1e-8 * E[0]


def test_shaft_open_loop_reaches_about_10_rad_s():
    # methods.md section 5: u = 30 brings the propeller to about 10 rad/s,
    # where k_Q w^2 + F + damping balance the torque: solve it independently
    plant = shafting()
    resp = ct.input_output_response(plant, np.linspace(0, 40, 401), 30.0,
                                    np.zeros(4), solve_ivp_method="LSODA")
    w_final = resp.outputs[0, -1]
    # steady state: 30 = 0.25 w^2 + 2 (0.5 tanh(w/0.1) + 0.02 w + 0.05 w)
    w_ss = (-0.14 + np.sqrt(0.14**2 + 4 * 0.25 * 29.0)) / 0.5
    assert w_final == pytest.approx(w_ss, rel=1e-3)
    assert 9.5 < w_ss < 11


def test_load_drop_changes_propeller_torque_only_in_its_window():
    drop = LoadDrop(start=2.0, factor=0.3, duration=1.0)
    plant = shafting(load_factor=drop)
    x = np.array([0.0, 10.0, 0.5, 10.0])
    before, during = plant.dynamics(1.0, x, [30]), plant.dynamics(2.5, x, [30])
    after = plant.dynamics(3.5, x, [30])
    np.testing.assert_allclose(before, after)
    assert during[1] - before[1] == pytest.approx(0.7 * 0.25 * 100 / 0.5)
    np.testing.assert_allclose(during[2:], before[2:])


def test_shafting_defaults_and_labels():
    plant = shafting(4)
    np.testing.assert_array_equal(plant.inertias, [0.5, 0.3, 0.3, 1.0])
    np.testing.assert_array_equal(plant.stiffness, [50, 80, 80])
    assert plant.output_labels[0] == "y" and plant.noutputs == 9
    assert shafting(2, disturbances=True).input_labels == ["u", "d[0]", "d[1]"]


@pytest.mark.parametrize("factory, kwargs, error, match", [
    (shafting, dict(n_masses=1), ValueError, "n_masses must be >= 2"),
    (shafting, dict(n_masses=2.0), TypeError, "n_masses must be an integer"),
    (shafting, dict(inertias=[0.5, 0.0]), ValueError, "inertias must be > 0"),
    (shafting, dict(inertias=[0.5, -1.0]), ValueError, "inertias"),
    (shafting, dict(inertias=[0.5, 1.0, 2.0]), ValueError,
     "inertias must have length 2"),
    (shafting, dict(stiffness=0.0), ValueError, "stiffness must be > 0"),
    (shafting, dict(stiffness=[50.0, 50.0]), ValueError,
     "stiffness must have length 1"),
    (shafting, dict(stiffness=np.nan), ValueError, "stiffness must be finite"),
    (shafting, dict(damping=-0.1), ValueError, "damping must be >= 0"),
    (shafting, dict(inertias=[np.inf, 1.0]), ValueError,
     "inertias must be finite"),
    (shafting, dict(load_factor=1.5), ValueError, r"load_factor must be in"),
    (shafting, dict(load="quadratic"), TypeError, "load must be callable"),
    (shafting, dict(mass=3), TypeError, "unexpected keyword argument 'mass'"),
    (cstr, dict(Da=0.0), ValueError, "Da must be > 0"),
    (cstr, dict(B=np.nan), ValueError, "B must be finite"),
    (cstr, dict(gama0=20), TypeError, "unexpected keyword argument 'gama0'"),
    (PropellerLoad, dict(kQ=-1), ValueError, "kQ must be >= 0"),
    (Friction, dict(ws=0), ValueError, "ws must be > 0"),
    (LoadDrop, dict(start=1, factor=2), ValueError, r"factor must be in"),
])
def test_bad_plant_arguments(factory, kwargs, error, match):
    with pytest.raises(error, match=match):
        factory(**kwargs)


def test_bad_user_plants():
    with pytest.raises(TypeError, match="functions must be a sequence"):
        pure_feedback(lambda xb, u: u)
    with pytest.raises(TypeError, match=r"functions\[1\] must be callable"):
        pure_feedback([lambda xb, u: u, 3.0])
    with pytest.raises(TypeError, match=r"functions\[0\] must take"):
        pure_feedback([lambda u: u])
    with pytest.raises(ValueError, match="at least one function"):
        pure_feedback([])
    with pytest.raises(ValueError, match="parameter 'a' must be finite"):
        pure_feedback([lambda xb, u, p: u], params={"a": np.nan})
    with pytest.raises(ValueError, match="signs must be 1 values"):
        pure_feedback([lambda xb, u: u], signs=[1, 1])
