"""Marine shafting (thesis chapter 5, methods.md sections 5-7)."""

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.analysis import steady_rotation
from avscctl.controllers import (ConstantTorque, PIGovernor, ShaftStep,
                                 shaft_decoupled, shaft_dsc, tune_pi)
from avscctl.controllers import shafting as shafting_module
from avscctl.controllers.shafting import twist_frame
from avscctl.metrics import signal
from avscctl.plants import Friction, LoadDrop, PropellerLoad, shafting
from avscctl.rbf import RBFNetwork
from avscctl.scenarios import scenario

W_BAR = 10.0                              # omega_d -> 10 rad/s (methods.md 5)
ADAPTIVE = ["shaft-decoupled", "shaft-decoupled-avsc", "shaft-dsc",
            "shaft-dsc-avsc"]


@pytest.fixture(scope="module")
def results():
    return {name: scenario(name).run()
            for name in ["shaft-open-loop", "shaft-pi", *ADAPTIVE]}


def test_steady_rotation_torque_matches_power_balance():
    # both masses at w: u = kQ w^2 + 2 (Fc tanh(w/ws) + b w) + (c1 + c2) w
    x, u = steady_rotation(shafting(), W_BAR)
    expected = 0.25 * 100 + 2 * (0.5 * np.tanh(100) + 0.2) + 0.1 * 10
    assert u[0] == pytest.approx(expected, rel=1e-10)
    np.testing.assert_allclose(x[1::2], W_BAR)
    # twist carries the propeller's torque: k phi = Q + F + c w at mass 1
    assert 50 * x[2] == pytest.approx(25 + 0.5 * np.tanh(100) + 0.2 + 0.5)


def test_pi_governor_meets_its_margins_on_the_linear_model():
    # second method: python-control's stability margins of C(s) P(s)
    plant = shafting()
    kp, ki = tune_pi(plant, crossover=2.0, phase_margin=60.0)
    lin = avscctl.linearize(plant, steady_rotation(plant, W_BAR))
    loop = ct.tf([kp, ki], [1, 0]) * ct.ss2tf(lin[0, 0])
    gm, pm, wpc, wgc = ct.margin(loop)
    assert wgc == pytest.approx(2.0, rel=1e-3)
    assert pm == pytest.approx(60.0, abs=0.1)
    with pytest.raises(ValueError, match="no PI controller gives"):
        tune_pi(plant, crossover=2.0, phase_margin=10.0)


@pytest.mark.parametrize("name", ADAPTIVE)
@pytest.mark.slow
def test_adaptive_designs_track_with_bounded_effort_and_less_twist(results,
                                                                   name):
    m, open_loop = results[name].metrics, results["shaft-open-loop"].metrics
    resp = results[name].response
    assert np.all(np.isfinite(resp.outputs))
    assert m["max_abs_error"] < 0.02 * W_BAR         # after t = 5 s
    assert m["max_abs_u"] < 2 * 30.0                 # 2x open-loop torque
    assert m["peak_twist_2s"] < open_loop["peak_twist_2s"]
    if "avsc" in name:
        assert m["min_psi"] >= 0


@pytest.mark.slow
def test_pi_baseline_is_reported_and_tracks_slower(results):
    pi, dsc = results["shaft-pi"].metrics, results["shaft-dsc"].metrics
    assert pi["max_abs_error"] < 0.1 * W_BAR
    assert dsc["max_abs_error"] < pi["max_abs_error"]


def drawdown(x):
    """Largest fall of `x` below its running maximum: 0 for a monotone rise."""
    return float(np.max(np.maximum.accumulate(x) - x))


@pytest.mark.slow
def test_open_loop_start_up_oscillates_and_the_controlled_shaft_does_not(
        results):
    # methods.md 5: u = 30 reaches about 10 rad/s and shows the start-up
    # torsional oscillation (thesis fig. 5.5)
    r = scenario("shaft-open-loop").replace(horizon=30.0, transient=20.0).run()
    assert 9.5 < signal(r.response, "y")[-1] < 11
    t = r.response.time
    assert drawdown(signal(r.response, "phi[0]")[t < 2]) > 0.1
    dsc = results["shaft-dsc"].response
    assert drawdown(signal(dsc, "phi[0]")[dsc.time < 2]) < 0.01


@pytest.mark.parametrize("form", ["full", "avsc"])
def test_dsc_uses_half_the_networks_with_fewer_inputs(form):
    sfx = "" if form == "full" else "-avsc"
    d, b = (scenario(f"shaft-dsc{sfx}").design,
            scenario(f"shaft-decoupled{sfx}").design)
    assert 2 * d.n_networks <= b.n_networks
    dsc_inputs = [s.network.n_inputs for s in d.steps if s.network]
    bs_inputs = [s.network.n_inputs for s in b.steps if s.network]
    assert max(dsc_inputs) < max(bs_inputs)
    assert d.n_nodes < b.n_nodes


@pytest.mark.parametrize("name", ["shaft-decoupled", "shaft-dsc"])
@pytest.mark.parametrize("change", [dict(load_factor=LoadDrop(4.0, 0.7)),
                                    dict(stiffness=40.0)])
@pytest.mark.slow
def test_load_drop_and_stiffness_loss_are_survived(name, change):
    # the controller keeps its design; the plant loses 30 % of its propeller
    # load at t = 4 s, or 20 % of its stiffness (wear)
    sc = scenario(name)
    r = sc.replace(plant_params=change).run()
    t, e = r.response.time, signal(r.response, "e")
    assert np.all(np.isfinite(r.response.outputs))
    assert np.max(np.abs(e[t > 8])) < 0.02 * W_BAR


def test_twist_frame_block():
    frame = twist_frame(3)
    x = np.array([0.1, 5.0, 0.4, 6.0, 0.2, 7.0])
    out = frame.output(0, [], np.concatenate((x, [4.5])))
    np.testing.assert_allclose(out, [0.3, -0.2, 0.5])
    assert frame.output_labels == ["phi[0]", "phi[1]", "e"]


@pytest.mark.slow
def test_one_twist_read_by_the_frame_and_the_metrics(results):
    # the frame's phi outputs and shaft_twists (from the plant's angles)
    # are the plant module's twists of the same floats: bit for bit
    from avscctl.metrics import shaft_twists
    from avscctl.plants.shafting import twists
    assert twists([0.1, 0.4, 0.2]) == [0.4 - 0.1, 0.2 - 0.4]
    resp = results["shaft-dsc"].response
    np.testing.assert_array_equal(
        shaft_twists(resp, scenario("shaft-dsc").system)[0],
        signal(resp, "phi[0]"))


def test_the_stiffness_matrix_is_the_plants():
    # second method: at rest (no speed, so no friction, load or damping)
    # the plant's own law gives J omega' = -K theta
    plant = shafting(3)
    K = plant.stiffness_matrix()
    k1, k2 = plant.stiffness
    np.testing.assert_array_equal(
        K, [[k1, -k1, 0], [-k1, k1 + k2, -k2], [0, -k2, k2]])
    theta = np.array([0.1, 0.4, 0.2])
    x = np.zeros(6)
    x[0::2] = theta
    rates = plant.dynamics(0.0, x, [0.0])[1::2]
    np.testing.assert_allclose(plant.inertias * rates, -K @ theta,
                               rtol=1e-12)
    # natural_frequencies reads it: the same as from the plant's arrays
    np.testing.assert_array_equal(
        avscctl.natural_frequencies(plant), avscctl.natural_frequencies(
            inertias=plant.inertias, stiffness=plant.stiffness))


def test_dsc_step_laws_match_equations():
    d = scenario("shaft-dsc").design
    frame, s1, f1, s2, f2, s3, f3, s4 = d.blocks()
    assert [b.name for b in d.blocks()][1:] == [
        "step1", "filter1", "step2", "filter2", "step3", "filter3", "step4"]
    # step 1: alpha = -c1 z + omega_d
    assert s1.output(0, [], [0.3, 0.5, 2.0]).tolist() == pytest.approx(
        [-0.2, 0.4 + 2.0])
    # step 3: z = phi_1 - q_2, alpha = -c3 z + omega_1 + q_2'
    out = s3.output(0, [], [0.5, 0.4, 9.0, 1.5])
    assert out.tolist() == pytest.approx([0.1, -40 * 0.1 + 9.0 + 1.5])
    # step 4 (full weights): u = -c4 z - W^T S(Z), W' = Gamma (S z - sigma W)
    net = d.steps[3].network
    W = np.linspace(-1, 1, net.n_nodes)
    u_in = [8.0, 7.5, 0.3]                       # omega_2, q_3, phi_1
    S = net.basis([0.3, 8.0])
    z, u, wn = s4.output(0, W, u_in)
    assert z == pytest.approx(0.5)
    assert u == pytest.approx(-200 * 0.5 - W @ S)
    assert wn == pytest.approx(np.linalg.norm(W))
    np.testing.assert_allclose(s4.dynamics(0, W, u_in),
                               50 * (S * 0.5 - 0.01 * W))


def test_decoupled_network_inputs_follow_the_twist_frame():
    d = scenario("shaft-decoupled").design
    assert [s.nn_inputs for s in d.steps] == [
        ("yd[1]",), ("z[0]", "x[1]", "yd[1]"),
        ("z[0]", "x[1]", "phi[0]", "yd[1]"),
        ("z[0]", "x[1]", "phi[0]", "x[3]", "yd[1]")]
    avsc = scenario("shaft-decoupled-avsc").design
    assert avsc.steps[3].nn_inputs[-3:] == ("psi[0]", "psi[1]", "psi[2]")


def test_bad_shaft_designs():
    net = RBFNetwork.grid(-2, 14, 9, 2.0)
    net2 = RBFNetwork.grid([-0.5, -2], [1, 14], [6, 9], [0.3, 2.0])
    good = dict(c=(2, 0.2, 40, 200), tau=(0.01, 0.003, 0.001),
                networks=[net, net2], gain=(1, 50), sigma=0.01)
    shaft_dsc(2, **good)
    with pytest.raises(ValueError, match="step 2: c must be > 0"):
        shaft_dsc(2, **{**good, "c": (2, 0, 40, 200)})
    with pytest.raises(ValueError, match="tau must have length 3"):
        shaft_dsc(2, **{**good, "tau": (0.01, 0.003)})
    with pytest.raises(ValueError, match="networks must hold 2 networks"):
        shaft_dsc(2, **{**good, "networks": [net]})
    with pytest.raises(ValueError, match="step 4: network has 1 input"):
        shaft_dsc(2, **{**good, "networks": [net, net]})
    with pytest.raises(ValueError, match="form must be one of"):
        shaft_dsc(2, **good, form="half")
    with pytest.raises(ValueError, match="n_masses must be >= 2"):
        shaft_decoupled(1, c=1, networks=[net], gain=1, sigma=1)
    with pytest.raises(ValueError, match="nn_inputs .* without a network"):
        ShaftStep(1.0, None, ("x[0]",))
    with pytest.raises(ValueError, match="has order 6 but the dsc design "
                                         "is for order 4"):
        avscctl.closed_loop(shafting(3), shaft_dsc(2, **good),
                            avscctl.reference.smooth_ramp(integral=True,
                                                          order=1))
    with pytest.raises(ValueError, match="kp must be > 0"):
        PIGovernor(0.0, 1.0)
    with pytest.raises(ValueError, match="torque must be finite"):
        ConstantTorque(np.nan)


def test_four_mass_dsc_tracks_without_start_up_spike():
    # methods.md 7 records a ~1e4 N m spike in the first 50 ms for N = 4;
    # the fixed design (gain ordering by doubling, Gamma scaled by the hidden
    # gain k/J) must keep peak |u| below 5x the steady torque
    sc = scenario("shaft4-dsc")
    r = sc.run()
    plant = shafting(**sc.plant_params)
    _, u_steady = steady_rotation(plant, W_BAR)
    assert np.all(np.isfinite(r.response.outputs))
    assert r.metrics["max_abs_error"] < 0.02 * W_BAR
    assert r.metrics["max_abs_u"] < 5 * u_steady[0]
    assert r.metrics["peak_twist_2s"] < scenario("shaft4-open-loop").run(
    ).metrics["peak_twist_2s"]


def test_open_loop_twist_spectrum_peaks_at_the_natural_frequencies():
    # second method for the modal analysis: the start-up of the undamped-ish
    # N = 4 chain rings at its 2nd and 3rd torsional modes (17.3, 28.0 rad/s)
    r = scenario("shaft4-open-loop").run()
    t = r.response.time
    rate = np.gradient(signal(r.response, "phi[0]"), t)
    spectrum = np.abs(np.fft.rfft(rate * np.hanning(rate.size)))
    w = 2 * np.pi * np.fft.rfftfreq(rate.size, t[1] - t[0])
    freqs = avscctl.natural_frequencies(shafting(**scenario(
        "shaft4-open-loop").plant_params))
    for mode in freqs[1:]:
        band = (w > 0.8 * mode) & (w < 1.2 * mode)
        peak = w[band][np.argmax(spectrum[band])]
        assert peak == pytest.approx(mode, abs=2 * np.pi / t[-1])


# --- fast laws: the blocks' own functions, on floats -------------------

def _small_networks(kind, n_masses, form, rng):
    # a few random centres per network: every step kind, cheaply
    if kind == "dsc":
        dims = [1] + [2] * (n_masses - 1)
    else:
        dims = [len(shafting_module._decoupled_nn_inputs(i, form))
                for i in range(2 * n_masses)]
    return [RBFNetwork(rng.uniform(-1.0, 2.0, (5, q)),
                       rng.uniform(0.5, 2.0, q)) for q in dims]


def _design(kind, n_masses, form, smooth="rational", beta_form="sum"):
    rng = np.random.default_rng(11)
    nets = _small_networks(kind, n_masses, form, rng)
    n = 2 * n_masses
    common = dict(networks=nets, form=form, smooth=smooth,
                  beta_form=beta_form, epsilon=0.01)
    if kind == "dsc":
        return shaft_dsc(n_masses, c=np.linspace(1, 3, n),
                         tau=np.linspace(0.01, 0.02, n - 1),
                         gain=np.linspace(1, 2, n_masses), sigma=0.1,
                         delta=0.5, **common)
    return shaft_decoupled(n_masses, c=np.linspace(1, 3, n),
                           gain=np.linspace(1, 2, n), sigma=0.1, delta=0.5,
                           **common)


def _check_fast_law(blk, rng, points=8):
    """fast_law against python-control's output and dynamics, bit for bit,
    at random points; its arguments unchanged."""
    for _ in range(points):
        t = rng.uniform(0.0, 10.0)
        x = rng.uniform(-1.0, 2.0, blk.nstates)
        u = rng.uniform(-1.0, 2.0, blk.ninputs)
        xl, ul = x.tolist(), u.tolist()
        y, dx = blk.fast_law(t, xl, ul, blk.params)
        assert xl == x.tolist() and ul == u.tolist()       # not mutated
        assert isinstance(y, list) and isinstance(dx, list)
        np.testing.assert_array_equal(y, blk.output(t, x, u))
        np.testing.assert_array_equal(
            dx, blk.dynamics(t, x, u) if blk.nstates else [])
        again = blk.fast_law(t, xl, ul, blk.params)
        assert again[0] is not y and again[0] == y          # new lists


def _check_vectorized(blk, rng, exact):
    T = np.sort(rng.uniform(0.0, 10.0, 6))
    X = rng.uniform(-1.0, 2.0, (blk.nstates, T.size))
    U = rng.uniform(-1.0, 2.0, (blk.ninputs, T.size))
    Y = np.asarray(blk.outfcn(T, X, U, blk.params)).reshape(-1, T.size)
    P = np.column_stack([blk.output(T[k], X[:, k], U[:, k])
                         for k in range(T.size)])
    if exact:
        np.testing.assert_array_equal(Y, P)
    else:                               # np.tanh against math.tanh
        np.testing.assert_allclose(Y, P, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("kind", ["dsc", "decoupled"])
@pytest.mark.parametrize("form", ["full", "avsc"])
@pytest.mark.parametrize("n_masses", [2, 4])
def test_step_and_frame_fast_laws_equal_block_functions(kind, form, n_masses):
    # simulate calls fast_law, python-control the output and update
    # functions: bit for bit one ODE, for every step kind (static, network,
    # DSC and decoupled, full weights and AVSC)
    rng = np.random.default_rng(n_masses)
    for smooth, beta_form in [("rational", "sum"), ("tanh", "norm")]:
        design = _design(kind, n_masses, form, smooth, beta_form)
        blocks = design.blocks()
        assert all(hasattr(b, "fast_law") and b.vectorized_output
                   for b in blocks)
        for blk in blocks:
            _check_fast_law(blk, rng)
            _check_vectorized(blk, rng, exact=smooth == "rational"
                              or form == "full"
                              or not blk.name.startswith("step"))


def test_full_weight_step_fast_law_is_the_weight_law():
    # second method: u = -c z - W^T S(Z), W' = Gamma (S z - sigma W),
    # |W| of the DSC step 4 from the network itself
    d = scenario("shaft-dsc").design
    s4 = d.blocks()[-1]
    net = d.steps[3].network
    W = np.linspace(-1, 1, net.n_nodes)
    u_in = [8.0, 7.5, 0.3]                       # omega_2, q_3, phi_1
    S = net.basis([0.3, 8.0])
    y, dW = s4.fast_law(0.0, W.tolist(), u_in, s4.params)
    np.testing.assert_allclose(y, [0.5, -200 * 0.5 - W @ S,
                                   np.linalg.norm(W)], rtol=1e-14)
    np.testing.assert_allclose(dW, 50 * (S * 0.5 - 0.01 * W), rtol=1e-14,
                               atol=1e-15)


@pytest.mark.parametrize("n_masses", [2, 4])
@pytest.mark.parametrize("disturbances", [False, True])
@pytest.mark.parametrize("load_factor", [None, 0.7, LoadDrop(4.0, 0.3, 2.0)])
def test_plant_fast_law_equals_block_functions(n_masses, disturbances,
                                               load_factor):
    plant = shafting(n_masses, disturbances=disturbances,
                     load_factor=load_factor)
    assert plant.vectorized_output
    rng = np.random.default_rng(n_masses + 2 * disturbances)
    _check_fast_law(plant, rng, points=20)
    _check_vectorized(plant, rng, exact=True)
    x = rng.uniform(-1.0, 2.0, plant.nstates).tolist()
    y, none = plant.fast_law(1.0, x, None, plant.params)   # output only
    assert none is None and y == [x[1], *x]


def _chain_numpy(plant, F, Q, lf, t, x, u):
    # the chain equations of the module docstring, independently
    N = plant.n_masses
    J, k, c = plant.inertias, plant.stiffness, plant.damping
    theta, w = x[0::2], x[1::2]
    tq = -c * w - F(w)
    tq[:-1] += k * (theta[1:] - theta[:-1])
    tq[1:] -= k * (theta[1:] - theta[:-1])
    tq[-1] += u[0]
    tq[0] -= (lf(t) if callable(lf) else lf) * Q(w[0])
    if plant.ninputs > 1:
        tq += u[1:N + 1]
    dx = np.empty(2 * N)
    dx[0::2], dx[1::2] = w, tq / J
    return dx


@pytest.mark.parametrize("models", ["default", "custom"])
def test_plant_fast_law_honours_friction_load_and_disturbances(models):
    # time-varying loss factor, disturbance torques and the friction and
    # load models as given (custom callables too), against the equations
    if models == "default":
        F, Q = Friction(0.7, 0.2, 0.05), PropellerLoad(0.4)
    else:
        F = lambda w: 0.3 * np.arctan(w) + 0.01 * w ** 3    # noqa: E731
        Q = lambda w: 0.2 * w * np.sqrt(1.0 + w * w)         # noqa: E731
    drop = LoadDrop(2.0, 0.4, 1.0)
    plant = shafting(3, friction=F, load=Q, load_factor=drop,
                     disturbances=True)
    rng = np.random.default_rng(9)
    _check_fast_law(plant, rng, points=20)
    for t in (1.0, 2.5, 3.5):                  # before, in, after the drop
        x = rng.normal(size=6) * 3
        u = rng.normal(size=4) * 10
        _, dx = plant.fast_law(t, x.tolist(), u.tolist(), plant.params)
        np.testing.assert_allclose(dx, _chain_numpy(plant, F, Q, drop, t, x,
                                                    u), rtol=1e-13,
                                   atol=1e-13)
    # params given at simulate time are read: a stiffer shaft
    p = dict(plant.params, plant_k=np.array([90.0, 100.0]))
    x = rng.normal(size=6)
    u = rng.normal(size=4)
    _, dx = plant.fast_law(0.0, x.tolist(), u.tolist(), p)
    np.testing.assert_array_equal(dx, plant.updfcn(0.0, x, u, p))
    assert not np.array_equal(dx, plant.dynamics(0.0, x, u))


@pytest.mark.parametrize("name", ["shaft-dsc", "shaft-dsc-avsc",
                                  "shaft-decoupled", "shaft4-pi"])
@pytest.mark.slow
def test_simulate_with_fast_laws_matches_input_output_response(name):
    from avscctl.simulation.plan import Plan as _Plan
    sc = scenario(name)
    loop, X0 = sc.system, sc.initial_state
    loop._update_params(None)
    plan = _Plan(loop, loop.ninputs)
    fast = {b.name for b in plan.blocks if b.law is not None}
    assert {"plant", "frame"} <= fast
    assert all(b.name in fast for b in plan.blocks
               if b.name.startswith("step"))
    T = np.linspace(0.0, 1.0, 101)
    tight = dict(rtol=1e-8, atol=1e-10)
    ours = avscctl.simulate(loop, T, X0=X0, backend="python", **tight)
    theirs = ct.input_output_response(loop, T, 0, X0,
                                      solve_ivp_method="LSODA",
                                      solve_ivp_kwargs=tight)
    scale = np.max(np.abs(theirs.states), axis=1, keepdims=True)
    assert np.all(np.abs(ours.states - theirs.states) <= 1e-5 * scale + 1e-12)
    u0 = np.zeros(loop.ninputs)
    expected = np.column_stack([loop.output(t, x, u0) for t, x in
                                zip(T, ours.states.T)])
    np.testing.assert_allclose(ours.outputs, expected, rtol=1e-12,
                               atol=1e-12)


def test_plant_law_falls_back_to_numpy_where_floats_raise():
    # a zero inertia: Python floats raise ZeroDivisionError, numpy gives
    # inf (with a warning), which simulate reports as not finite
    plant = shafting(2)
    p = {**plant.params, "plant_J": np.array([0.5, 0.0])}
    x, u = [0.0, 1.0, 0.1, 1.0], [2.0]
    with np.errstate(divide="ignore"):
        _, dx = plant.fast_law(0.0, x, u, p)
    assert np.isinf(dx[3]) and np.isfinite(dx[:3]).all()
    ok = {**plant.params}
    np.testing.assert_array_equal(plant.fast_law(0.0, x, u, ok)[1],
                                  plant.dynamics(0.0, x, u))


# --- long shafts: DSC on the 2-mass reduction (issue 14) -------------------

def test_the_reduced_rule_reads_the_plant():
    from avscctl.controllers.reduced import reduced_shaft_dsc, steady_torques
    from avscctl.plants import shafting
    plant = shafting(n_masses=8)
    rule = reduced_shaft_dsc(plant)
    k = np.asarray(plant.stiffness)
    assert rule.model["keq"] == pytest.approx(1 / np.sum(1 / k))
    assert rule.model["Jr"] == pytest.approx(np.sum(plant.inertias[1:]))
    assert rule.measured == ("x[0]", "x[1]", "x[14]", "x[15]")
    assert rule.design.known_speed == "desired"
    # the motor supplies the steady torque: the plant at rest in rotation
    torques = steady_torques(plant, 10.0)
    x = np.zeros(16)
    x[1::2] = 10.0
    x[2::2] = np.cumsum(torques[:-1] / k)         # springs at their twist
    rates = plant.dynamics(0.0, x, [torques[-1]])[1::2]
    np.testing.assert_allclose(rates, 0.0, atol=1e-9)


def _long_shaft_cases(name):
    # the cases: nominal, a 30 % load drop held from t = 4 s, every
    # section 20 % softer (the design is built on the nominal plant)
    from avscctl.scenarios import scenario
    from avscctl.studies.chapter5 import robustness_cases
    sc = scenario(name)
    return {"nominal": sc, **robustness_cases(sc)}


@pytest.mark.parametrize("case", range(3))
@pytest.mark.parametrize("n", [8, 16])
def test_long_shaft_dsc_against_the_targets(n, case):
    from avscctl.scenarios import scenario
    dsc_case = list(_long_shaft_cases(f"shaft{n}-dsc").values())[case]
    dsc = dsc_case.run()
    # the open loop (the nominal steady torque, constant) on the same plant
    open_loop = scenario(f"shaft{n}-open-loop").replace(
        plant_params=dsc_case.plant_params).run().metrics
    m = dsc.metrics
    # the steady torque: the rotation balance of the propeller load
    # kQ w^2 = 25 and three bearings' 0.5 + 0.02 w + 0.05 w at w = 10
    assert open_loop["max_abs_u"] == pytest.approx(25.0 + 3 * 1.2)
    assert m["max_abs_u"] <= 5 * open_loop["max_abs_u"]     # 1.01x
    assert m["peak_twist_2s"] < open_loop["peak_twist_2s"]
    assert np.max(np.abs(dsc.response.states)) < 1e6
    assert m["max_abs_error"] < 0.2                          # speed, after 5 s
    # the PI governor on the same line misses it by far
    if case == 0:
        pi = scenario(f"shaft{n}-pi").run().metrics
        assert pi["max_abs_error"] > 2 * m["max_abs_error"]


def test_marine_line_is_one_ship_at_any_resolution():
    from avscctl.analysis import natural_frequencies
    from avscctl.controllers.reduced import steady_torques
    from avscctl.plants import marine_line
    lines = {n: marine_line(n) for n in (2, 3, 4, 8, 16, 32)}
    for n, line in lines.items():
        J, k = np.array(line["inertias"]), np.array(line["stiffness"])
        assert J.size == n and k.size == n - 1
        assert J.sum() == pytest.approx(2.4)             # 1.0 + 0.6 + 0.8
        assert np.sum(1 / k) == pytest.approx(1 / 40 + 1 / 100)
        assert np.sum(line["damping"]) == pytest.approx(3 * 0.05)
        plant = shafting(n, **line)
        # losses of three bearings and the propeller at any N
        assert steady_torques(plant, 10.0)[-1] == pytest.approx(28.6)
    # the low modes converge (to second order: each lump at the middle of
    # its piece) as the model gets finer
    w = {n: natural_frequencies(shafting(n, **line))
         for n, line in lines.items() if n >= 8}
    limit = natural_frequencies(shafting(128, **marine_line(128)))
    for n in (8, 16, 32):
        np.testing.assert_allclose(w[n][:2], limit[:2],
                                   rtol=4e-3 / (n / 8) ** 2)
    with pytest.raises(TypeError, match="bearing must be a Friction"):
        marine_line(4, bearing=0.5)
    with pytest.raises(ValueError, match="line_stiffness"):
        marine_line(4, line_stiffness=0.0)


def test_friction_per_mass():
    from avscctl.plants import Friction
    plant = shafting(3, friction=[Friction(), None, Friction(1.0, 0.1, 0.0)])
    x = [0.0, 2.0, 0.0, 2.0, 0.0, 2.0]
    dx = plant.dynamics(0.0, x, [0.0])
    c, J = 0.05, plant.inertias
    F = 0.5 * np.tanh(2.0 / 0.1) + 0.02 * 2.0           # Fc tanh(w/ws) + b w
    assert dx[1] * J[0] == pytest.approx(-c * 2 - F - 0.25 * 4)
    assert dx[3] * J[1] == pytest.approx(-c * 2)
    assert dx[5] * J[2] == pytest.approx(-c * 2 - np.tanh(20.0))
    with pytest.raises(ValueError, match="one model per mass"):
        shafting(3, friction=[Friction()])


@pytest.mark.parametrize("chain,n", [("marine line", n) for n in range(2, 17)]
                         + [("default", n) for n in (4, 8, 12, 16)])
def test_the_rule_is_stable_at_rest_and_bounded(chain, n):
    # the rule on the marine line of n masses (and on the softer default
    # chains, where the mode term sets its speed): the loop linearised at t = 0
    # (reference and plant at rest) has every eigenvalue in the left half
    # plane (the slowest, -3.4e-4, is the weights' sigma leak), a 2 s run
    # stays bounded, and the loop frozen at t = 2 s (mid start-up, 3 rad/s)
    # is stable too; that second check fails from speed 6.5 1/s on at N = 8,
    # where 10 s runs diverge, while the check at rest passes up to 8
    import avscctl
    from avscctl.controllers.reduced import reduced_shaft_dsc
    from avscctl.plants import marine_line
    plant = shafting(n, **(marine_line(n) if chain == "marine line" else {}))
    loop = reduced_shaft_dsc(plant).closed_loop(plant)
    x0 = avscctl.initial_state(loop, np.zeros(2 * n))
    A = avscctl.linearize(loop, (x0, np.zeros(loop.ninputs))).A
    assert np.max(np.linalg.eigvals(A).real) < 0
    T = np.linspace(0.0, 2.0, 201)
    resp = avscctl.simulate(loop, T, X0=x0)
    assert np.all(np.isfinite(resp.states))
    assert np.max(np.abs(resp.states)) < 1e3
    frozen = avscctl.linearize(loop, (resp.states[:, -1],
                                      np.zeros(loop.ninputs)), t=T[-1]).A
    assert np.max(np.linalg.eigvals(frozen).real) < 0


def test_dsc_needs_half_the_networks_and_fewer_inputs():
    # the thesis' claim (methods.md 6), over N: DSC has networks only in the
    # N dynamic steps, each of at most 2 inputs; decoupled backstepping one
    # in each of the 2N steps, step i's with i + 1 inputs
    from avscctl.scenarios.shafting import decoupled_size, dsc_size
    for n in range(2, 17):
        dec, dsc = decoupled_size(n), dsc_size(n)
        assert dsc["n_networks"] * 2 == dec["n_networks"] == 2 * n
        assert dsc["n_nn_inputs"] == 2 * n - 1
        assert dec["n_nn_inputs"] == sum(i + 1 for i in range(1, 2 * n + 1)
                                         ) - 1      # step 1 has Z = [w_d]
        assert dsc["max_inputs_per_network"] == 2
        assert dec["max_inputs_per_network"] == 2 * n + 1
        assert dsc["n_nodes"] == 9 + 54 * (n - 1)   # linear in N
        # 5 nodes in step 1, then 3^(i+1) in step i = 2..2N
        assert dec["n_nodes"] == 5 + sum(3 ** (i + 1)
                                         for i in range(2, 2 * n + 1))


def test_the_rule_takes_its_loop_speed_from_the_second_mode():
    from avscctl.controllers.reduced import reduced_shaft_dsc
    from avscctl.plants import marine_line
    # the default N = 8 chain, its modes by hand: K v = w^2 J v
    plant = shafting(8)
    J, k = np.asarray(plant.inertias), np.asarray(plant.stiffness)
    K = np.diag(np.r_[k, 0] + np.r_[0, k]) - np.diag(k, 1) - np.diag(k, -1)
    w = np.sqrt(np.sort(np.linalg.eigvals(K / J[:, None]).real)[1:])
    speeds = reduced_shaft_dsc(plant).model["speeds"]
    assert speeds[0] == pytest.approx(0.15 * w[1]) == pytest.approx(1.478,
                                                                     abs=1e-3)
    assert speeds[3] == pytest.approx(8 * speeds[0])
    # a stiff line: the cap of 2 acts (0.15 w_2 = 4.1); N = 2: no mode left
    for n in (2, 8):
        rule = reduced_shaft_dsc(shafting(n, **marine_line(n)))
        assert rule.model["speeds"][:3] == [2.0] * 3
    assert rule.model["left_out_mode"] * 0.15 > 4


def test_counted_sizes_match_the_built_designs():
    from avscctl.scenarios import scenario
    from avscctl.scenarios.shafting import decoupled_size, dsc_size
    for name, size in (("shaft-decoupled", decoupled_size(2)),
                       ("shaft-decoupled-avsc", decoupled_size(2, "avsc")),
                       ("shaft-dsc", dsc_size(2)),
                       ("shaft4-dsc", dsc_size(4))):
        sc = scenario(name)
        d = sc.design
        assert (d.n_networks, d.n_nodes, d.n_nn_inputs,
                d.max_inputs_per_network) == (
            size["n_networks"], size["n_nodes"], size["n_nn_inputs"],
            size["max_inputs_per_network"]), name
        assert sc.system.nstates == size["n_states"], name
    # N = 4 decoupled: the networks can still be built, not the loop
    from avscctl.scenarios.shafting import _decoupled_networks
    nets = _decoupled_networks("full", 4)
    assert sum(net.n_nodes for net in nets) == decoupled_size(4)["n_nodes"]
    assert decoupled_size(4)["n_nodes"] == 29516
    with pytest.raises(ValueError, match="form"):
        decoupled_size(2, "bogus")
    with pytest.raises(ValueError, match="n_masses"):
        dsc_size(1)


def test_a_long_shaft_linearises_about_its_steady_rotation():
    # a reduced design on a longer plant: the operating point is the
    # plant's steady rotation (all N speeds), the loop the scenario's own
    from avscctl.scenarios import scenario
    from avscctl.scenarios.linearization import linearize_scenario
    lin = linearize_scenario(scenario("shaft8-dsc").replace(horizon=25.0))
    assert lin.kind == "steady rotation"
    index = lin.system.state_index
    speeds = [index[f"plant_x[{i}]"] for i in range(1, 16, 2)]
    np.testing.assert_allclose(lin.states[speeds], 10.0, atol=0.02)
    assert lin.modes()["stable"].all()
