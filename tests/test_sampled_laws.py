"""Each sampled law held to an independent closed form (issue 22).

`avscctl.controllers.sampled` discretises a design's blocks so:

- a DSC filter ``tau w' + w = a`` exactly for ``a`` held over the period,
  ``w_{k+1} = a_k + (w_k - a_k) e^{-dt/tau}``, and the next block reads the
  filter's own ``w' = (a_k - w_k)/tau`` at ``t_k``;
- the adaptation and integral states (``psi_i``, ``W_i``, ``int e``) by
  forward Euler, ``x_{k+1} = x_k + dt f(x_k)``;
- ``u`` held by a zero-order hold until the next sample.

The references here are computed in this file, not by the package: the
filter's step is the zero-order-hold discretisation scipy computes for the
first-order system (`scipy.signal.cont2discrete`, a matrix exponential),
and the laws are written out from /work/shared/design/methods.md (the RBF
basis 2.13, the bound 2.18, the smooth term and the sigma-modification of
section 3, the DSC steps of 4.3 and 4.4, the shafting DSC steps and
``W' = Gamma (S z - sigma W)`` of section 6, the CSTR of section 5). Only
the design's data (gains, grids, time constants) comes from the package.
"""

import ctypes
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

import avscctl
from avscctl.controllers.sampled import SampledController
from avscctl.scenarios import scenario
from c_controller import CC
from c_controller import build as build_c

# --- the references, from methods.md ---------------------------------------


def zoh_filter(tau, dt):
    """``(Ad, Bd)`` of ``tau w' + w = a`` under a zero-order hold on ``a``:
    ``w_{k+1} = Ad w_k + Bd a_k`` (scipy's matrix exponential)."""
    Ad, Bd, _, _, _ = cont2discrete(
        (np.array([[-1.0 / tau]]), np.array([[1.0 / tau]]),
         np.array([[1.0]]), np.array([[0.0]])), dt, method="zoh")
    return float(Ad[0, 0]), float(Bd[0, 0])


def basis(net, Z):
    # (2.13) s_m(Z) = exp(-sum_d (Z_d - mu_md)^2 / lambda_d^2)
    centers = np.asarray(net.centers, dtype=float)
    width = np.asarray(net.width, dtype=float)
    return np.exp(-np.sum((np.asarray(Z, dtype=float) - centers) ** 2
                          / width ** 2, axis=1))


def beta(S, eps):
    # (2.18) beta(Z) = sum_m sqrt(s_m^2 + eps) + 1
    return float(np.sum(np.sqrt(S ** 2 + eps)) + 1.0)


def nu(z, psi, b, delta):
    # (3) nu = -z (psi beta)^2 / (|z| psi beta + delta)
    pb = psi * b
    return -z * pb ** 2 / (abs(z) * pb + delta)


def cstr_dsc_reference(design, dt, state, x, yd, first=False):
    """One sample of the two-step DSC (4.3), with integral action (4.4) if
    the design has it. `state`: psi1, int_e, omega, psi2. Returns the
    signals at t_k and the state at t_{k+1}."""
    s1, s2 = design.steps
    tau, eps, kI = design.tau[0], design.epsilon, design.integral_gain
    psi1, psi2, omega = state["psi1"], state["psi2"], state["omega"]
    int_e = state.get("int_e", 0.0)
    e = x[0] - yd[0]
    z1 = e + kI * int_e if kI else e                # z_1 = e + k_I int e
    sig = {"x[0]": x[0], "x[1]": x[1], "yd[0]": yd[0], "yd[1]": yd[1],
           "e": e}
    b1 = beta(basis(s1.network, [sig[s] for s in s1.nn_inputs]), eps)
    alpha1 = -s1.k * z1 + nu(z1, psi1, b1, s1.delta)
    dpsi1 = s1.gamma * (abs(z1) * b1 - s1.sigma * psi1)
    if first:
        omega = alpha1                              # omega_1(0) = alpha_1(0)
    omega_dot = (alpha1 - omega) / tau              # the filter's own rate
    z2 = x[1] - omega
    b2 = beta(basis(s2.network, [sig[s] for s in s2.nn_inputs]), eps) \
        + np.sqrt(omega_dot ** 2 + eps)             # beta(Z_2) + sqrt(w'^2+e)
    u = -s2.k * z2 + nu(z2, psi2, b2, s2.delta)
    dpsi2 = s2.gamma * (abs(z2) * b2 - s2.sigma * psi2)
    Ad, Bd = zoh_filter(tau, dt)
    nxt = {"psi1": psi1 + dt * dpsi1, "psi2": psi2 + dt * dpsi2,
           "omega": Ad * omega + Bd * alpha1}
    if kI:
        nxt["int_e"] = int_e + dt * e               # (int e)' = e
    signals = {"e": e, "z[0]": z1, "alpha[0]": alpha1, "psi[0]": psi1,
               "omega[0]": omega, "omega_dot[0]": omega_dot,
               "y_filt[0]": omega - alpha1, "z[1]": z2, "u": u,
               "psi[1]": psi2}
    return signals, nxt


CSTR_STATES = {"step1_psi[0]": "psi1", "step1_int_e": "int_e",
               "filter1_omega[0]": "omega", "step2_psi[1]": "psi2"}


def shaft_dsc_reference(design, dt, state, x, yd, first=False):
    """One sample of the 2-mass shafting DSC (methods.md 6, twist frame),
    full weights or one-parameter. `state`: q (3 filters), w2, w4 (the
    weight vectors, or psi_2 and psi_4)."""
    c = [s.c for s in design.steps]
    tau, full = design.tau, design.form == "full"
    q = list(state["q"])
    phi = x[2] - x[0]                               # phi_1 = theta_2 - theta_1
    sig = {"x[0]": x[0], "x[1]": x[1], "x[2]": x[2], "x[3]": x[3],
           "phi[0]": phi, "yd[0]": yd[0], "yd[1]": yd[1]}

    def network(step, z, w):
        # -W^T S, W' = Gamma (S z - sigma W) | nu, psi' = g (|z| b - s psi)
        S = basis(step.network, [sig[s] for s in step.nn_inputs])
        if full:
            W = np.asarray(w, dtype=float)
            return (-float(W @ S), step.gain * (S * z - step.sigma * W),
                    float(np.sqrt(W @ W)))
        b = beta(S, design.epsilon)
        return (nu(z, w, b, step.delta),
                step.gain * (abs(z) * b - step.sigma * w), w)

    z1 = x[0] - yd[0]                               # theta_1 - theta_d
    a1 = -c[0] * z1 + yd[1]                         # + omega_d
    q[0] = a1 if first else q[0]
    qd0 = (a1 - q[0]) / tau[0]
    z2 = x[1] - q[0]                                # omega_1 - q_1
    nn2, d2, n2 = network(design.steps[1], z2, state["w2"])
    a2 = -c[1] * z2 + nn2                           # the twist command
    q[1] = a2 if first else q[1]
    qd1 = (a2 - q[1]) / tau[1]
    z3 = phi - q[1]
    a3 = -c[2] * z3 + x[1] + qd1                    # + omega_1 + q_2'
    q[2] = a3 if first else q[2]
    qd2 = (a3 - q[2]) / tau[2]
    z4 = x[3] - q[2]                                # omega_2 - q_3
    nn4, d4, n4 = network(design.steps[3], z4, state["w4"])
    u = -c[3] * z4 + nn4
    alphas = [a1, a2, a3]
    key = "W_norm" if full else "psi"
    signals = {"phi[0]": phi, "e": x[1] - yd[1], "z[0]": z1, "z[1]": z2,
               "z[2]": z3, "z[3]": z4, "alpha[0]": a1, "alpha[1]": a2,
               "alpha[2]": a3, "u": u, "q_dot[0]": qd0, "q_dot[1]": qd1,
               "q_dot[2]": qd2, f"{key}[1]": n2, f"{key}[3]": n4}
    for i in range(3):
        signals[f"q[{i}]"] = q[i]
        signals[f"y_filt[{i}]"] = q[i] - alphas[i]
    steps = [zoh_filter(t, dt) for t in tau]
    nxt = {"q": [steps[i][0] * q[i] + steps[i][1] * alphas[i]
                 for i in range(3)],
           "w2": np.asarray(state["w2"], dtype=float) + dt * d2,
           "w4": np.asarray(state["w4"], dtype=float) + dt * d4}
    return signals, nxt


def shaft_vector(labels, state):
    """The reference state in the controller's state order."""
    out = []
    for label in labels:
        block, _, rest = label.partition("_")
        if block.startswith("filter"):
            out.append(state["q"][int(block[6:]) - 1])
        else:
            w = np.ravel(state["w2" if block == "step2" else "w4"])
            out.append(w[int(rest.rpartition("_")[2])] if rest.startswith(
                "W") else w[0])
    return np.array(out)


def shaft_state(design, seed):
    rng = np.random.default_rng(seed)
    full = design.form == "full"
    return {"q": [3.0, 0.4, 2.0],
            "w2": rng.normal(0.0, 1.0, 9) if full else 0.6,
            "w4": rng.normal(0.0, 1.0, 54) if full else 1.4}


# known states and samples, inside the design's networks' boxes
CSTR_KNOWN = [({"psi1": 0.7, "int_e": -0.04, "omega": 1.2, "psi2": 1.1},
               (0.35, 1.8), (0.42, 0.03)),
              ({"psi1": 0.2, "int_e": 0.3, "omega": -1.3, "psi2": 0.05},
               (0.5, 1.2), (0.46, -0.04))]
SHAFT_X, SHAFT_YD = (1.0, 4.0, 1.3, 4.5), (1.1, 4.2)


def values(names, given):
    return dict(zip(names, given))


def _close(got, want, what):
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-11 * max(
        1.0, float(np.max(np.abs(want)))), err_msg=what)


# --- (1, 2) the filter's step, and the derivative the next block reads ----

def _samples(name, k):
    # a slowly moving measurement and reference at sample k
    if name.startswith("shaft"):
        th = 0.4 * k * 1e-2
        return ({"x[0]": 1.0 + th, "x[1]": 4.0 + 0.1 * np.sin(k),
                 "x[2]": 1.3 + th, "x[3]": 4.5 - 0.1 * np.cos(k)},
                {"yd[0]": 1.1 + th, "yd[1]": 4.2})
    meas = {"x[0]": 0.35 + 0.01 * np.sin(k), "x[1]": 1.6 + 0.05 * k / 10}
    if name.startswith("third"):
        meas = {"x[0]": 0.2 + 0.01 * k, "x[1]": 0.1 * np.sin(k),
                "x[2]": -0.2 + 0.02 * np.cos(k)}
    return meas, {"yd[0]": 0.42 + 0.01 * np.cos(k), "yd[1]": 0.03}


def _filter_steps(name, ratio, n=12):
    """The controller stepped n samples with dt = ratio * (fastest tau),
    its filter states set away from their inputs after the first: for
    each step, (state before, state after, signals, dt)."""
    design = scenario(name).design
    dt = ratio * min(design.tau)
    ctrl = SampledController(design, dt)
    ctrl.step(*_samples(name, 0))
    labels = ctrl.state_labels
    state = ctrl.state.copy()
    for j, (_, label) in enumerate(design.filtered_signals()):
        state[labels.index(label)] += 0.5 + 0.3 * j     # w_k != a_k
    ctrl.state = state
    for k in range(1, n + 1):
        before = ctrl.state.copy()
        meas, ref = _samples(name, k)
        ctrl.step(meas, ref)
        # the controller's signals at t_k, and what it read
        yield design, labels, before, ctrl.state.copy(), dict(
            ctrl.signals, **meas, **ref), dt


FILTERED = ["cstr-dsc-integral", "third-order-dsc", "shaft-dsc"]
# dt / tau of the fastest filter: Euler (1 - dt/tau) is unstable past 2
RATIOS = [0.1, 1.0, 2.5, 10.0]


@pytest.mark.parametrize("ratio", RATIOS)
@pytest.mark.parametrize("name", FILTERED)
def test_each_filter_step_is_the_zoh_solution_of_its_ode(name, ratio):
    checked = 0
    for design, labels, before, after, signals, dt in _filter_steps(
            name, ratio):
        for (alpha, label), tau in zip(design.filtered_signals(),
                                       design.tau):
            j = labels.index(label)
            a, w = signals[alpha], before[j]
            Ad, Bd = zoh_filter(tau, dt)
            _close(after[j], Ad * w + Bd * a, f"{label} at dt/tau = "
                   f"{dt / tau:g}")
            # the error contracts by e^{-dt/tau} in (0, 1), for any dt
            if abs(w - a) > 1e-6:
                assert 0 < (after[j] - a) / (w - a) < 1
            checked += 1
    assert checked == 12 * len(scenario(name).design.tau)


@pytest.mark.parametrize("ratio", [0.1, 2.5])
@pytest.mark.parametrize("name", FILTERED)
def test_the_next_block_reads_the_filters_own_derivative(name, ratio):
    # At t_k the filter gives its state w_k (not w_{k+1}) and the rate
    # (a_k - w_k)/tau of its ODE (not (w_{k+1} - w_k)/dt), and the block
    # after it reads those: its outputs at t_k are its law (the continuous
    # block's, held to methods.md by the tests below and by
    # test_transcription) at w_k and (a_k - w_k)/tau.
    from avscctl.namespaces import FLOATS
    for design, labels, before, _, signals, _ in _filter_steps(name, ratio):
        blocks = design.blocks()
        spans, n = [], 0
        for blk in blocks:
            spans.append(slice(n, n + blk.nstates))
            n += blk.nstates
        for (alpha, label), tau in zip(design.filtered_signals(),
                                       design.tau):
            out = label.partition("_")[2]                 # omega[i], q[i]
            rate = out.replace("[", "_dot[")
            w = before[labels.index(label)]
            assert signals[out] == w
            _close(signals[rate], (signals[alpha] - w) / tau, rate)
            # the next block, on those two values
            j = next(j for j, blk in enumerate(blocks)
                     if blk.name == label.partition("_")[0]) + 1
            blk = blocks[j]
            assert out in blk.input_labels
            read = dict(signals, **{out: w,
                                    rate: (signals[alpha] - w) / tau})
            y, _ = blk.law(0.0, list(before[spans[j]]),
                           [read[s] for s in blk.input_labels],
                           blk.params, FLOATS)
            _close(np.array([signals[s] for s in blk.output_labels]),
                   np.array(y, dtype=float), f"{blk.name} after {label}")


# --- (3) the Euler states and the whole step, against methods.md ----------

@pytest.mark.parametrize("dt", [1e-3, 0.05])        # 0.05 = 2.5 tau
@pytest.mark.parametrize("name", ["cstr-dsc", "cstr-dsc-integral"])
def test_the_cstr_dsc_sample_is_the_methods_md_step(name, dt):
    design = scenario(name).design
    ctrl = SampledController(design, dt)
    labels = ctrl.state_labels
    assert set(labels) <= set(CSTR_STATES)

    def check(state, x, yd, first):
        want, nxt = cstr_dsc_reference(design, dt, state, x, yd, first)
        u = ctrl.step(values(["x[0]", "x[1]"], x),
                      values(["yd[0]", "yd[1]"], yd))
        _close(u, want["u"], "u")
        for sig, value in want.items():
            _close(ctrl.signals[sig], value, sig)
        for j, label in enumerate(labels):
            # psi, int e: x_k + dt f(x_k); omega: the zoh step
            _close(ctrl.state[j], nxt[CSTR_STATES[label]],
                   f"{label} after one sample")

    # the first sample: psi(0) = psi0, int e = 0, the filter settled
    check({"psi1": 0.0, "psi2": 0.0, "omega": 0.0, "int_e": 0.0},
          (0.3, 1.5), (0.4472, 0.05), True)
    assert ctrl.signals["omega_dot[0]"] == 0.0
    for state, x, yd in CSTR_KNOWN:
        ctrl.state = np.array([state[CSTR_STATES[s]] for s in labels])
        check(state, x, yd, False)


@pytest.mark.parametrize("dt", [1e-3, 5e-3])        # 5e-3 = 5 tau_3
@pytest.mark.parametrize("name", ["shaft-dsc", "shaft-dsc-avsc"])
def test_the_shaft_dsc_sample_is_the_methods_md_step(name, dt):
    design = scenario(name).design
    ctrl = SampledController(design, dt)
    labels = ctrl.state_labels
    meas = values(["x[0]", "x[1]", "x[2]", "x[3]"], SHAFT_X)
    ref = values(["yd[0]", "yd[1]"], SHAFT_YD)
    zero = {"q": [0.0] * 3, "w2": np.zeros(9) if design.form == "full"
            else 0.0, "w4": np.zeros(54) if design.form == "full" else 0.0}
    for state, first in ((zero, True), (shaft_state(design, 1), False),
                         (shaft_state(design, 2), False)):
        if not first:
            ctrl.state = shaft_vector(labels, state)
        want, nxt = shaft_dsc_reference(design, dt, state, SHAFT_X,
                                        SHAFT_YD, first)
        u = ctrl.step(meas, ref)
        _close(u, want["u"], "u")
        assert set(want) == set(ctrl.outputs)
        for sig, value in want.items():
            _close(ctrl.signals[sig], value, sig)
        # W (or psi): x_k + dt f(x_k); q: the zoh step of each filter
        expected = shaft_vector(labels, nxt)
        for j, label in enumerate(labels):
            _close(ctrl.state[j], expected[j], f"{label} after one sample")


# --- (4) the zero-order hold in the sampled loop ---------------------------

def cstr_rhs(t, x, u):
    # methods.md 5: the CSTR, Da = 0.072, gamma0 = 20, B = 8, beta = 0.3
    r = 0.072 * (1 - x[0]) * np.exp(x[1] / (1 + x[1] / 20.0))
    return [-x[0] + r, -1.3 * x[1] + 8.0 * r + 0.3 * u]


def test_the_sampled_loop_holds_u_and_the_plant_sees_it_held():
    # The loop closed_loop(..., dt=) builds, simulated on 10 points per
    # period, against a sampled loop written here: the reference controller
    # above at each t_k, the CSTR integrated by scipy with u held.
    sc = scenario("cstr-dsc")
    dt, per, periods = 0.01, 10, 12
    plant = sc.plant_factory(**sc.plant_params)
    ref = sc.reference_factory(**sc.reference_params)
    assert sc.plant == "cstr" and not sc.plant_params
    assert sc.reference_params == dict(amplitude=0.1, frequency=0.5,
                                       offset=0.4472, order=1)
    loop = avscctl.closed_loop(plant, sc.design, ref, dt=dt)
    T = np.linspace(0.0, periods * dt, periods * per + 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, T, X0=avscctl.initial_state(
            loop, sc.x0), rtol=1e-11, atol=1e-13)
    out = dict(zip(loop.output_labels, resp.outputs))
    u = out["u"]
    # held over each [t_k, t_{k+1}), and a new value at every t_k
    for k in range(periods):
        np.testing.assert_array_equal(u[k * per:(k + 1) * per],
                                      u[k * per])
        assert u[(k + 1) * per] != u[k * per]
    # the same loop, written here
    x = np.array(sc.x0, dtype=float)
    state = {"psi1": 0.0, "psi2": 0.0, "omega": 0.0}
    xs, us = [x], []
    for k in range(periods):
        t, t_next = T[k * per], T[(k + 1) * per]
        yd = (0.4472 + 0.1 * np.sin(0.5 * t), 0.05 * np.cos(0.5 * t))
        signals, state = cstr_dsc_reference(sc.design, dt, state, x, yd,
                                            first=k == 0)
        seg = solve_ivp(cstr_rhs, (t, t_next), x, args=(signals["u"],),
                        t_eval=T[k * per:(k + 1) * per + 1][1:],
                        method="RK45", rtol=1e-12, atol=1e-14)
        us += [signals["u"]] * per
        xs += list(seg.y.T)
        x = seg.y[:, -1]
    np.testing.assert_allclose(u[:-1], us, rtol=1e-8)
    np.testing.assert_allclose(np.array([out["x[0]"], out["x[1]"]]).T,
                               np.array(xs), rtol=1e-8, atol=1e-10)


# --- (5) the exported C controller gives the same numbers ------------------



@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("name, dt", [("cstr-dsc-integral", 1e-3),
                                      ("cstr-dsc-integral", 0.05),
                                      ("shaft-dsc", 5e-3)])
@pytest.mark.slow
def test_the_exported_c_gives_the_closed_forms(tmp_path, name, dt):
    design = scenario(name).design
    cname = name.replace("-", "_")
    lib, State, files = build_c(design, dt, tmp_path, cname)
    step, init = getattr(lib, f"{cname}_step"), getattr(lib, f"{cname}_init")
    labels = design.controller(dt).state_labels
    inputs, outputs = files["inputs"], files["outputs"]
    shaft = name.startswith("shaft")
    if shaft:
        reference, x, yd = shaft_dsc_reference, SHAFT_X, SHAFT_YD
        states = [shaft_state(design, 3), shaft_state(design, 4)]
        vector = shaft_vector
        zero = {"q": [0.0] * 3, "w2": np.zeros(9), "w4": np.zeros(54)}
    else:
        reference, (_, x, yd) = cstr_dsc_reference, CSTR_KNOWN[0]
        states = [s for s, _, _ in CSTR_KNOWN]
        zero = {"psi1": 0.0, "psi2": 0.0, "omega": 0.0, "int_e": 0.0}

        def vector(labels, state):
            return np.array([state[CSTR_STATES[s]] for s in labels])
    signals = dict(zip([f"x[{i}]" for i in range(len(x))], x))
    signals.update({"yd[0]": yd[0], "yd[1]": yd[1]})
    sample = (ctypes.c_double * len(inputs))(*[signals[s] for s in inputs])

    def check(s, state, first):
        want, nxt = reference(design, dt, state, x, yd, first)
        u = step(ctypes.byref(s), sample)
        assert s.status == 0
        _close(u, want["u"], "u")
        _close(np.array(s.last), [want[o] for o in outputs], "signals")
        _close(np.array(s.x[:len(labels)]), vector(labels, nxt), "x_next")
        return nxt

    s = State()
    init(ctypes.byref(s))
    nxt = check(s, zero, True)                     # the settling sample
    for _ in range(5):                             # its state carried on
        nxt = check(s, nxt, False)
    for state in states:                           # set to known states
        s.x[:len(labels)] = vector(labels, state).tolist()
        check(s, state, False)
