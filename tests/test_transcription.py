"""Every block law against an independent transcription of methods.md.

The other law-level tests compare a block's fast path with its
python-control functions, which run the same code, so a wrong formula passes
them. Here each law is written again from the specification
(``shared/design/methods.md``, sections 2-7, and the module docstrings that
methods.md defers to: the twist-frame steps of `avscctl.controllers.shafting`
and the chain of `avscctl.plants.shafting`), in plain numpy, and every block
is evaluated at random points against it. Nothing below calls a function of
the package's laws: the package is read only for data (network centres and
widths, network-input signal names, gains) and for signal labels.

Signals are 0-based as in python-control: ``z[0]`` is z_1, ``x[1]`` is x_2.
"""

import dataclasses
import functools
import math
import re
import zlib

import numpy as np
import pytest

import avscctl
from avscctl import plants, reference
from avscctl.controllers import (AVSCDesign, ConstantTorque, PIGovernor,
                                 ShaftDesign, coupled, decoupled,
                                 default_nn_inputs, dsc, shaft_decoupled,
                                 shaft_dsc)
from avscctl.rbf import RBFNetwork

# --------------------------------------------------------------------------
# Backends: how a block is evaluated
# --------------------------------------------------------------------------

try:
    import casadi                           # noqa: F401
    HAVE_CASADI = True
except ImportError:
    HAVE_CASADI = False

#: python-control's own entry points (``_out``, ``_rhs``), the same on
#: columns of points (the ``vectorized_output`` of the package's blocks,
#: as the simulator computes a response's outputs), and the backends of
#: ``LawSystem.evaluate``. `check_block` checks a block on each of them in
#: one test (a wrong formula fails on all; a backend's namespace that gets
#: one function wrong fails on that one, named in the message).
BACKENDS = ("python-control", "python-control-columns", "floats", "numpy",
            "casadi") if HAVE_CASADI else (
            "python-control", "python-control-columns", "floats", "numpy")

N_POINTS = 20
#: CasADi builds a function per evaluation (~5 ms): the first 8 of the
#: points (the formulas are checked at all 20 on the other backends)
N_POINTS_CASADI = 8
RTOL, ATOL = 1e-10, 1e-12


def _flat(v):
    v = v.full() if hasattr(v, "full") else v        # a casadi DM
    return np.asarray(v, float).ravel()


def evaluate(blk, t, x, u, backend, params=None):
    """(y, dx) as 1-D float arrays; `params` overrides the block's."""
    if backend == "python-control":
        if params is not None:
            # public entry points; they keep `params` as the block's
            # current parameters, so use them on a block of its own
            return (np.asarray(blk.output(t, x, u, params=params),
                               float).ravel(),
                    np.asarray(blk.dynamics(t, x, u, params=params),
                               float).ravel() if blk.nstates
                    else np.zeros(0))
        return (np.asarray(blk._out(t, x, u), float).ravel(),
                np.asarray(blk._rhs(t, x, u), float).ravel() if blk.nstates
                else np.zeros(0))
    extra = {} if params is None else {"params": params}
    return tuple(_flat(v) for v in blk.evaluate(t, x, u, backend=backend,
                                                  **extra))


# --------------------------------------------------------------------------
# Random points
# --------------------------------------------------------------------------

#: Default ranges of the signals, by label (first match wins). psi >= 0;
#: the rest moderate, the RBF inputs around the networks' centres.
RANGES = [
    (r"psi\[\d+\]", (0.0, 3.0)),
    (r"int_e", (-1.0, 1.0)),
    (r"W\d+_\d+", (-1.0, 1.0)),
    (r"x\[\d+\]", (-2.0, 2.0)),
    (r"yd\[\d+\]", (-1.5, 1.5)),
    (r"alpha\[\d+\]", (-3.0, 3.0)),
    (r"(omega|q)\[\d+\]", (-3.0, 3.0)),
    (r"(omega|q)_dot\[\d+\]", (-20.0, 20.0)),
    (r"z\[\d+\]", (-1.0, 1.0)),
    (r"e", (-1.0, 1.0)),
    (r"phi\[\d+\]", (-0.5, 1.0)),
    (r"u", (-5.0, 5.0)),
    (r"d\[\d+\]", (-5.0, 5.0)),
    (r"r", (-1.0, 1.0)),
]

#: The CSTR's domain (methods.md 5): x1 < 1, x2 > -gamma0.
CSTR_RANGES = {r"x\[0\]": (0.0, 0.95), r"x\[1\]": (-1.0, 5.0),
               r"u": (-6.0, 6.0)}

#: The shaft: angles theta_j = x[2j-2] grow, speeds x[2j-1] on [-2, 14],
#: theta_d = yd[0], omega_d = yd[1].
SHAFT_RANGES = {r"x\[\d*[02468]\]": (-5.0, 30.0), r"x\[\d*[13579]\]": (-2.0, 14.0),
                r"yd\[0\]": (0.0, 80.0), r"yd\[1\]": (0.0, 10.0),
                r"u": (-60.0, 60.0), r"alpha\[\d+\]": (-2.0, 14.0),
                r"q\[\d+\]": (-2.0, 14.0)}


def _range(label, ranges):
    for table in (ranges or {}), dict(RANGES):
        for pattern, bounds in table.items():
            if re.fullmatch(pattern, label):
                return bounds
    raise KeyError(f"no range for signal {label!r}")


def draw(label, rng, ranges=None):
    lo, hi = _range(label, ranges)
    return float(rng.uniform(lo, hi))


def seed_of(*key):
    return zlib.crc32(repr(key).encode())


def points(blk, seed, ranges=None, times=(0.0, 20.0), n=N_POINTS):
    """n random (t, x, u) for `blk`; at the first point every psi is 0."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        t = float(rng.uniform(*times)) if not callable(times) else times(k, rng)
        x = np.array([0.0 if k == 0 and s.startswith("psi") else
                      draw(s, rng, ranges) for s in blk.state_labels])
        u = np.array([draw(s, rng, ranges) for s in blk.input_labels])
        out.append((t, x, u))
    return out


def check_block(blk, law, *, ranges=None, times=(0.0, 20.0), seed=None,
                pts=None, params=None):
    """Compare `blk` with ``law(t, x, u) -> (y, dx)`` (dicts by label) on
    every backend of `BACKENDS`, evaluated with `params` overriding the
    block's parameters (python-control's columns take the block's own
    parameters only, and only a block with a vectorized output)."""
    if pts is None:
        pts = points(blk, seed_of(blk.name, blk.input_labels, seed), ranges,
                     times)
    expected = []
    for t, x, u in pts:
        y, dx = law(t, dict(zip(blk.state_labels, x)),
                    dict(zip(blk.input_labels, u)))
        assert sorted(y) == sorted(blk.output_labels), blk.name
        assert sorted(dx) == sorted(blk.state_labels), blk.name
        expected.append((np.array([y[s] for s in blk.output_labels], float),
                         np.array([dx[s] for s in blk.state_labels], float)))
    checked = []
    for backend in BACKENDS:
        if backend == "python-control-columns":
            if params is None and getattr(blk, "vectorized_output",
                                          False) is True:
                _check_columns(blk, pts, expected)
                checked.append(backend)
            continue
        if backend != "python-control" and not hasattr(type(blk),
                                                       "evaluate"):
            continue                      # a block of python-control's own
        n = N_POINTS_CASADI if backend == "casadi" else len(pts)
        for (t, x, u), (y_exp, dx_exp) in zip(pts[:n], expected[:n]):
            y, dx = evaluate(blk, t, x, u, backend, params)
            where = (f"{blk.name} on {backend} at t={t!r}, "
                     f"x={dict(zip(blk.state_labels, x.tolist()))}, "
                     f"u={dict(zip(blk.input_labels, u.tolist()))}"
                     + (f", params={params}" if params else ""))
            np.testing.assert_allclose(y, y_exp, rtol=RTOL, atol=ATOL,
                                       err_msg=f"{where}: outputs "
                                       f"{blk.output_labels}")
            np.testing.assert_allclose(dx, dx_exp, rtol=RTOL, atol=ATOL,
                                       err_msg=f"{where}: derivatives of "
                                       f"{blk.state_labels}")
        checked.append(backend)
    assert "python-control" in checked and len(checked) >= 2, checked


def _check_columns(blk, pts, expected):
    """python-control's output function on columns of all the points."""
    T = np.array([p[0] for p in pts])
    X = np.array([p[1] for p in pts]).T.reshape(blk.nstates, len(pts))
    U = np.array([p[2] for p in pts]).T.reshape(blk.ninputs, len(pts))
    Y = np.asarray(blk._out(T, X, U), float).reshape(blk.noutputs, -1)
    np.testing.assert_allclose(
        Y, np.array([y for y, _ in expected]).T, rtol=RTOL, atol=ATOL,
        err_msg=f"{blk.name}: outputs {blk.output_labels} on columns")


# --------------------------------------------------------------------------
# The transcription of methods.md (numpy only, nothing from the package)
# --------------------------------------------------------------------------

def rbf_basis(Z, centers, width):
    """(2.13) s_m(Z) = exp(-sum_d (Z_d - mu_md)^2 / lambda_d^2), no factor 2."""
    Z, centers = np.asarray(Z, float), np.asarray(centers, float)
    width = np.broadcast_to(np.asarray(width, float), (centers.shape[1],))
    return np.exp(-np.sum((Z[None, :] - centers) ** 2 / width[None, :] ** 2,
                          axis=1))


def rbf_bound(S, epsilon, form):
    """Section 2: beta = sum_m sqrt(s_m^2 + eps) + 1 ("sum", eq. 2.18), or
    sqrt(l) sqrt(sum_m s_m^2 + eps) + 1 ("norm")."""
    if form == "sum":
        return np.sum(np.sqrt(S ** 2 + epsilon)) + 1.0
    assert form == "norm"
    return np.sqrt(len(S)) * np.sqrt(np.sum(S ** 2) + epsilon) + 1.0


def smooth_vs_term(z, psi, beta, delta, kind):
    """Section 3: nu = -z (psi beta)^2 / (|z| psi beta + delta) ("rational"),
    or -psi beta tanh(psi beta z / delta) ("tanh")."""
    if kind == "rational":
        return -z * (psi * beta) ** 2 / (abs(z) * psi * beta + delta)
    assert kind == "tanh"
    return -psi * beta * np.tanh(psi * beta * z / delta)


def adaptation(z, psi, beta, gamma, sigma):
    """Section 3, sigma-modification: psi' = gamma (|z| beta - sigma psi)."""
    return gamma * (abs(z) * beta - sigma * psi)


def avsc_step_law(design, i):
    """Step i (0-based) of an AVSC design, sections 3 and 4.1-4.4."""
    step, n, kind = design.steps[i], design.order, design.kind
    eps, kI = design.epsilon, design.integral_gain
    centers, width = step.network.centers, step.network.width

    def law(t, x, u):
        if i == 0:
            e = u["x[0]"] - u["yd[0]"]                   # e = x_1 - y_d
            # 4.4: z_1 = e + k_I int e (int e a state, int_e' = e)
            z = e + kI * x["int_e"] if kI is not None else e
        else:
            e = None
            # 4.1/4.2: z_i = x_i - alpha_{i-1}; 4.3: z_i = x_i - omega_{i-1}
            prev = "omega" if kind == "dsc" else "alpha"
            z = u[f"x[{i}]"] - u[f"{prev}[{i - 1}]"]
        Z = [e if s == "e" else u[s] for s in step.nn_inputs]
        beta = rbf_bound(rbf_basis(Z, centers, width), eps, design.beta_form)
        if kind == "coupled" and i > 0:
            # 4.2: beta_i^c = beta(Z_i) (1 + sqrt(z_{i-1}^2 + eps))
            beta = beta * (1.0 + np.sqrt(u[f"z[{i - 1}]"] ** 2 + eps))
        if kind == "dsc" and i > 0:
            # 4.3: beta_i = beta(Z_i) + sqrt(omega_{i-1}'^2 + eps)
            beta = beta + np.sqrt(u[f"omega_dot[{i - 1}]"] ** 2 + eps)
        psi = x[f"psi[{i}]"]
        # 3: alpha_i = -k_i z_i + nu(z_i, psi_i, beta_i); u = alpha_n
        alpha = -step.k * z + smooth_vs_term(z, psi, beta, step.delta,
                                             design.smooth)
        y = {f"z[{i}]": z, "u" if i == n - 1 else f"alpha[{i}]": alpha,
             f"psi[{i}]": psi}
        dx = {f"psi[{i}]": adaptation(z, psi, beta, step.gamma, step.sigma)}
        if i == 0:
            y["e"] = e
            if kI is not None:
                dx["int_e"] = e
        return y, dx

    return law


def filter_law(i, tau, signal="omega"):
    """4.3: tau omega' + omega = alpha; y_i = omega_i - alpha_i."""
    def law(t, x, u):
        omega, alpha = x[f"{signal}[{i}]"], u[f"alpha[{i}]"]
        rate = (alpha - omega) / tau
        return ({f"{signal}[{i}]": omega, f"{signal}_dot[{i}]": rate,
                 f"y_filt[{i}]": omega - alpha}, {f"{signal}[{i}]": rate})
    return law


def twist_frame_law(N):
    """6: phi_j = theta_{j+1} - theta_j; e = omega_1 - omega_d."""
    def law(t, x, u):
        theta = [u[f"x[{2 * j}]"] for j in range(N)]
        y = {f"phi[{j}]": theta[j + 1] - theta[j] for j in range(N - 1)}
        y["e"] = u["x[1]"] - u["yd[1]"]
        return y, {}
    return law


def shaft_step_law(design, i):
    """Step i (0-based) of a shafting design in the twist frame (section 6;
    the step table of avscctl.controllers.shafting's docstring)."""
    step, n, kind = design.steps[i], design.order, design.kind
    is_dsc = kind == "dsc"
    prev = "q" if is_dsc else "alpha"           # the previous step's v

    def law(t, x, u):
        if i == 0:
            # step 1: z = theta_1 - theta_d; DSC alpha = -c z + omega_d
            z = u["x[0]"] - u["yd[0]"]
            known = u["yd[1]"] if is_dsc else 0.0
        elif i % 2 == 1:
            # step 2j: z = omega_j - v_{2j-1}; a = -c z - NN
            z = u[f"x[{i}]"] - u[f"{prev}[{i - 1}]"]
            known = 0.0
        else:
            # step 2j+1: z = phi_j - v_2j; alpha = -c z + omega_j (+ q_2j')
            j = i // 2
            z = u[f"phi[{j - 1}]"] - u[f"{prev}[{i - 1}]"]
            # omega_j measured, or (a reduced design) the desired speed
            # q_{2j-1}: avscctl.controllers.reduced
            speed = (u[f"q[{i - 2}]"] if design.known_speed == "desired"
                     else u[f"x[{i - 1}]"])
            known = speed + (u[f"q_dot[{i - 1}]"] if is_dsc else 0.0)
        out = "u" if i == n - 1 else f"alpha[{i}]"
        if step.network is None:                # DSC odd steps: static
            return {f"z[{i}]": z, out: -step.c * z + known}, {}
        S = rbf_basis([u[s] for s in step.nn_inputs], step.network.centers,
                      step.network.width)
        if design.form == "full":
            # W' = Gamma (S z - sigma W); alpha = -c z + known - W^T S(Z)
            labels = [f"W{i + 1}_{m}" for m in range(len(S))]
            W = np.array([x[s] for s in labels])
            dW = step.gain * (S * z - step.sigma * W)
            return ({f"z[{i}]": z, out: -step.c * z + known - W @ S,
                     f"W_norm[{i}]": np.linalg.norm(W)},
                    dict(zip(labels, dW)))
        # AVSC: NN = -nu(z, psi, beta(Z)), psi' = gamma (|z| beta - sigma psi)
        beta = rbf_bound(S, design.epsilon, design.beta_form)
        psi = x[f"psi[{i}]"]
        alpha = -step.c * z + known + smooth_vs_term(z, psi, beta, step.delta,
                                                     design.smooth)
        return ({f"z[{i}]": z, out: alpha, f"psi[{i}]": psi},
                {f"psi[{i}]": adaptation(z, psi, beta, step.gain, step.sigma)})

    return law


def plant_law(rhs, output_index=0):
    """A plant with states x[0..], outputs y = x[output_index] and the state."""
    def law(t, x, u):
        xs = [x[f"x[{k}]"] for k in range(len(x))]
        dx = rhs(t, xs, u)
        y = {f"x[{k}]": v for k, v in enumerate(xs)}
        y["y"] = xs[output_index]
        return y, {f"x[{k}]": v for k, v in enumerate(dx)}
    return law


def third_order_rhs(t, x, u):
    """5: x1' = x1 + x2 + x2^3/5, x2' = x1 x2 + x3 + x3^3/7,
    x3' = x1 x2 x3 + u + u^3/7."""
    x1, x2, x3 = x
    v = u["u"]
    return [x1 + x2 + x2 ** 3 / 5, x1 * x2 + x3 + x3 ** 3 / 7,
            x1 * x2 * x3 + v + v ** 3 / 7]


def cstr_rhs(Da=0.072, gamma0=20.0, B=8.0, beta=0.3):
    """5: Uppal-Ray-Poore, dimensionless."""
    def rhs(t, x, u):
        x1, x2 = x
        rate = Da * (1 - x1) * np.exp(x2 / (1 + x2 / gamma0))
        return [-x1 + rate, -(1 + beta) * x2 + B * rate + beta * u["u"]]
    return rhs


def shaft_rhs(N, J=None, k=None, c=0.05, kQ=0.25, load=None,
              friction=(0.5, 0.1, 0.02), load_factor=1.0, disturbances=False):
    """5: the chain of N masses, state (theta_1, omega_1, .., omega_N).

    Defaults (methods.md 5 and 7, `avscctl.plants.shafting`'s docstring):
    J = (0.5, 0.3.., 1.0), k = (50, 80..), c = 0.05 to ground,
    Q(w) = kQ |w| w times the loss factor l(t), F(w) = Fc tanh(w/ws) + b w;
    `friction` is one (Fc, ws, b) for every mass or one per mass.
    """
    J = np.broadcast_to([0.5] + [0.3] * (N - 2) + [1.0] if J is None else J,
                        (N,))
    k = np.broadcast_to([50.0] + [80.0] * (N - 2) if k is None else k,
                        (N - 1,))
    c = np.broadcast_to(c, (N,))
    if load is None:
        load = (lambda w: kQ * abs(w) * w) if kQ is not None else None
    if friction is None:
        friction = (0.0, 1.0, 0.0)
    Fc, ws, b = (np.broadcast_to(np.asarray(friction, float).T[i], (N,))
                 for i in range(3))

    def rhs(t, x, u):
        theta, omega = x[0::2], x[1::2]
        lf = load_factor(t) if callable(load_factor) else load_factor
        dx = []
        for j in range(N):
            torque = -c[j] * omega[j] - (Fc[j] * np.tanh(omega[j] / ws[j])
                                         + b[j] * omega[j])
            if j < N - 1:
                torque += k[j] * (theta[j + 1] - theta[j])
            if j > 0:
                torque -= k[j - 1] * (theta[j] - theta[j - 1])
            if j == 0 and load is not None:
                torque -= lf * load(omega[0])
            if j == N - 1:
                torque += u["u"]
            if disturbances:
                torque += u[f"d[{j}]"]
            dx += [omega[j], torque / J[j]]
        return dx

    return rhs


def sinusoid_law(amplitude, frequency, offset=0.0, phase=0.0, order=1):
    """y_d^(k) = A w^k sin(w t + phi + k pi/2), offset on y_d."""
    def law(t, x, u):
        y = {f"yd[{m}]": amplitude * frequency ** m
             * np.sin(frequency * t + phase + m * np.pi / 2)
             for m in range(order + 1)}
        y["yd[0]"] += offset
        return y, {}
    return law


def smooth_ramp_law(final=10.0, rate=1.0, integral=False, order=2):
    """5: omega_d = w (1 - e^{-at})^2 = w (1 - 2 e^{-at} + e^{-2at}); its
    m-th derivative w (-2 (-a)^m e^{-at} + (-2a)^m e^{-2at}); with
    `integral`, theta_d = int_0^t omega_d first."""
    w, a = final, rate

    def law(t, x, u):
        E1, E2 = np.exp(-a * t), np.exp(-2 * a * t)
        series = [w * (1 - 2 * E1 + E2)]
        series += [w * (-2 * (-a) ** m * E1 + (-2 * a) ** m * E2)
                   for m in range(1, order + 1)]
        if integral:
            theta = w * (t - 2 * (1 - E1) / a + (1 - E2) / (2 * a))
            series = [theta] + series
        return {f"yd[{m}]": series[m] for m in range(order + 1)}, {}
    return law


def erlang_ramp_law(final, time_constant, stages, integral=False, order=2):
    """A step of `final` through `stages` lags of `time_constant`: w_d =
    w P(n, t/T) (the regularized incomplete gamma function); its k-th
    derivative w T^-1 d^(k-1)/dt^(k-1) of the Erlang density, by the
    product rule on polynomial times exponential; theta_d = int w_d =
    w (t P(n, s) - n T P(n+1, s))."""
    from numpy.polynomial import Polynomial
    from scipy.special import gammainc
    w, T, n = final, time_constant, stages
    # density in s = t/T: s^(n-1) e^{-s} / (n-1)!, as poly(s) e^{-s}
    density = [Polynomial([0.0] * (n - 1) + [1.0 / math.factorial(n - 1)])]
    for _ in range(order):
        p = density[-1]
        density.append(p.deriv() - p)           # d/ds (p e^{-s})

    def law(t, x, u):
        sv = t / T
        series = [w * gammainc(n, sv)]
        series += [w / T ** k * density[k - 1](sv) * np.exp(-sv)
                   for k in range(1, order + 1)]
        if integral:
            theta = w * (t * gammainc(n, sv) - n * T * gammainc(n + 1, sv))
            series = [theta] + series
        return {f"yd[{m}]": series[m] for m in range(order + 1)}, {}
    return law


def setpoint_law(order):
    """yd[0] = r, derivatives zero."""
    def law(t, x, u):
        y = {f"yd[{m}]": 0.0 for m in range(order + 1)}
        y["yd[0]"] = u["r"]
        return y, {}
    return law


def band_limited_noise(t, n_signals, bandwidth, seed, n_terms=40):
    """The documented formula of avscctl.plants.perturbations.Noise (std 1):
    frequencies U(0.1, 1) * bandwidth, then phases U(0, 2 pi), from
    default_rng(seed); sqrt(2 / n_terms) sum_k sin(w_k t + phi_k)."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.1, 1.0, (n_signals, n_terms)) * bandwidth
    phase = rng.uniform(0.0, 2 * np.pi, (n_signals, n_terms))
    return np.sqrt(2.0 / n_terms) * np.sum(np.sin(w * t + phase), axis=1)


# --------------------------------------------------------------------------
# Designs (cached: built once per session)
# --------------------------------------------------------------------------

def _random_network(rng, inputs, ranges=None, nodes=(3, 8)):
    """A network with random centres over the inputs' ranges and one width
    per input dimension."""
    lo, hi = np.array([_range(s, ranges) for s in inputs]).T
    n_nodes = int(rng.integers(*nodes))
    centers = rng.uniform(lo, hi, (n_nodes, len(inputs)))
    return RBFNetwork(centers, rng.uniform(0.3, 1.0, len(inputs)) * (hi - lo))


@functools.cache
def avsc_design(kind, integral=False, beta_form="sum", smooth="rational",
                nn_inputs=None):
    """A 3-step design with random gains, networks and epsilon."""
    rng = np.random.default_rng(seed_of(kind, integral, beta_form, smooth,
                                        nn_inputs))
    n = 3
    inputs = nn_inputs or default_nn_inputs(kind, n, integral)
    networks = [_random_network(rng, Z) for Z in inputs]
    gains = dict(k=tuple(rng.uniform(0.5, 5.0, n)),
                 gamma=tuple(rng.uniform(0.1, 3.0, n)),
                 sigma=tuple(rng.uniform(0.01, 0.5, n)),
                 delta=tuple(rng.uniform(0.01, 0.5, n)),
                 epsilon=float(rng.uniform(1e-3, 0.1)),
                 integral_gain=float(rng.uniform(0.5, 2.0)) if integral
                 else None,
                 beta_form=beta_form, smooth=smooth,
                 nn_inputs=[tuple(Z) for Z in inputs])
    if kind == "dsc":
        return dsc(networks, tau=tuple(rng.uniform(1e-3, 0.05, n - 1)),
                   **gains)
    return (decoupled if kind == "decoupled" else coupled)(networks, **gains)


def _shaft_inputs(kind, N, form):
    """Default network inputs of section 6 (and 7 for the psi inputs)."""
    if kind == "dsc":
        # Z_2 = [omega_1], Z_2j = [phi_{j-1}, omega_j]
        return [("x[1]",)] + [(f"phi[{j - 2}]", f"x[{2 * j - 1}]")
                              for j in range(2, N + 1)]
    # Z_1 = [omega_d]; Z_i = [z_1, omega_1, phi_1, omega_2, .., omega_d]
    # (+ psi_1..psi_{i-1} in the one-parameter form)
    out = [("yd[1]",)]
    for i in range(1, 2 * N):
        coords = [f"x[{m}]" if m % 2 else f"phi[{m // 2 - 1}]"
                  for m in range(1, i + 1)]
        psis = [f"psi[{m}]" for m in range(i)] if form == "avsc" else []
        out.append(tuple(["z[0]"] + coords + ["yd[1]"] + psis))
    return out


@functools.cache
def shaft_design(kind, N, form, beta_form="sum", smooth="rational"):
    """A shafting design with random gains and small random networks."""
    rng = np.random.default_rng(seed_of(kind, N, form, beta_form, smooth))
    inputs = _shaft_inputs(kind, N, form)
    networks = [_random_network(rng, Z, SHAFT_RANGES) for Z in inputs]
    m = len(networks)
    common = dict(networks=networks, gain=tuple(rng.uniform(0.5, 20.0, m)),
                  sigma=tuple(rng.uniform(0.01, 2.0, m)),
                  delta=tuple(rng.uniform(0.05, 1.0, m)), form=form,
                  epsilon=float(rng.uniform(1e-4, 0.05)), beta_form=beta_form,
                  smooth=smooth, c=tuple(rng.uniform(0.1, 50.0, 2 * N)))
    if kind == "dsc":
        return shaft_dsc(N, tau=tuple(rng.uniform(1e-3, 0.02, 2 * N - 1)),
                         **common)
    return shaft_decoupled(N, **common)


@functools.cache
def blocks_of(design):
    return {b.name: b for b in design.blocks()}


@functools.cache
def scenario(name):
    return avscctl.scenario(name)


def high_gain_observer_law(n, eps, bounds):
    """The Khalil-Praly high-gain observer with the gains of (s + 1)^n
    (docs/observers.md): xi_i' = xi_{i+1} + C(n, i) / eps^i (y - xi_1),
    xi_n' = C(n, n) / eps^n (y - xi_1); outputs xhat_i = M_i sat(xi_i /
    M_i), then the states."""
    def law(t, x, u):
        xi = [x[f"xi[{i}]"] for i in range(n)]
        err = u["y"] - xi[0]
        dx = {f"xi[{i}]": (xi[i + 1] if i < n - 1 else 0.0)
              + math.comb(n, i + 1) / eps ** (i + 1) * err for i in range(n)}
        y = {f"xhat[{i}]": min(max(xi[i], -bounds[i]), bounds[i])
             for i in range(n)}
        y.update({f"xi[{i}]": xi[i] for i in range(n)})
        return y, dx
    return law


@functools.cache
def scenario_blocks(name):
    return {b.name: b for b in scenario(name).system.syslist}


# --------------------------------------------------------------------------
# Sections 2-4: the AVSC steps and filters of the pure-feedback designs
# --------------------------------------------------------------------------

FORMS = [(b, s) for b in ("sum", "norm") for s in ("rational", "tanh")]
FORM_IDS = [f"{b}-{s}" for b, s in FORMS]


def test_default_network_inputs_follow_section_4():
    """4.1 Z_1 = [x_1, y_d'], Z_i = [x_1..x_i, psi_1..psi_{i-1}, y_d];
    4.3 Z_i = [x_1..x_i]; 4.4 step 1 adds e."""
    for kind in ("decoupled", "coupled"):
        assert default_nn_inputs(kind, 3) == [
            ("x[0]", "yd[1]"), ("x[0]", "x[1]", "psi[0]", "yd[0]"),
            ("x[0]", "x[1]", "x[2]", "psi[0]", "psi[1]", "yd[0]")]
    assert default_nn_inputs("dsc", 3, integral=True) == [
        ("x[0]", "yd[1]", "e"), ("x[0]", "x[1]"), ("x[0]", "x[1]", "x[2]")]


@pytest.mark.parametrize("beta_form,smooth", FORMS, ids=FORM_IDS)
@pytest.mark.parametrize("integral", [False, True], ids=["e", "integral"])
@pytest.mark.parametrize("kind", ["decoupled", "coupled", "dsc"])
def test_first_step_tracks_the_reference(kind, integral, beta_form, smooth):
    """Step 1 of every design: z_1 = x_1 - y_d, or e + k_I int e with
    int_e' = e (4.4); beta(Z_1) alone, no coupling or filter term (3, 4)."""
    design = avsc_design(kind, integral, beta_form, smooth)
    check_block(blocks_of(design)["step1"], avsc_step_law(design, 0))


@pytest.mark.parametrize("beta_form,smooth", FORMS, ids=FORM_IDS)
@pytest.mark.parametrize("i", [1, 2])
def test_decoupled_step_bound_is_the_network_bound(i, beta_form, smooth):
    """4.1: z_i = x_i - alpha_{i-1}, beta_i = beta(Z_i)."""
    design = avsc_design("decoupled", False, beta_form, smooth)
    check_block(blocks_of(design)[f"step{i + 1}"], avsc_step_law(design, i))


@pytest.mark.parametrize("beta_form,smooth", FORMS, ids=FORM_IDS)
@pytest.mark.parametrize("i", [1, 2])
def test_coupled_step_bound_dominates_the_cross_term(i, beta_form, smooth):
    """4.2: beta_i^c = beta(Z_i) (1 + sqrt(z_{i-1}^2 + eps))."""
    design = avsc_design("coupled", False, beta_form, smooth)
    check_block(blocks_of(design)[f"step{i + 1}"], avsc_step_law(design, i))


@pytest.mark.parametrize("beta_form,smooth", FORMS, ids=FORM_IDS)
@pytest.mark.parametrize("i", [1, 2])
def test_dsc_step_bound_adds_filter_derivative(i, beta_form, smooth):
    """4.3: z_i = x_i - omega_{i-1}, beta_i = beta(Z_i) +
    sqrt(omega_{i-1}'^2 + eps)."""
    design = avsc_design("dsc", False, beta_form, smooth)
    check_block(blocks_of(design)[f"step{i + 1}"], avsc_step_law(design, i))


@pytest.mark.parametrize("i", [0, 1])
def test_dsc_filter_is_a_first_order_lag(i):
    """4.3: tau_i omega_i' + omega_i = alpha_i, outputs omega_i, omega_i'
    and the filter error y_i = omega_i - alpha_i."""
    design = avsc_design("dsc")
    check_block(blocks_of(design)[f"filter{i + 1}"],
                filter_law(i, design.tau[i]))


#: Network inputs beyond the defaults: signals of earlier steps and filters
#: (4.1: "may be added as inputs by choice"), some also law inputs.
CUSTOM_INPUTS = {
    "dsc": (("x[0]", "yd[1]", "yd[0]"),
            ("x[1]", "omega_dot[0]", "z[0]", "yd[0]"),
            ("x[2]", "psi[0]", "alpha[1]", "omega[1]")),
    "coupled": (("yd[1]", "x[0]", "yd[2]"),
                ("z[0]", "x[1]", "alpha[0]"),
                ("x[0]", "x[2]", "psi[1]", "z[0]", "yd[2]")),
}


@pytest.mark.parametrize("i", [0, 1, 2])
@pytest.mark.parametrize("kind", sorted(CUSTOM_INPUTS))
def test_step_network_takes_the_chosen_signals(kind, i):
    """4.1/4.3: Z_i is the design's choice of visible signals, in order."""
    design = avsc_design(kind, False, "norm", "tanh", CUSTOM_INPUTS[kind])
    check_block(blocks_of(design)[f"step{i + 1}"], avsc_step_law(design, i))


# --------------------------------------------------------------------------
# Section 6: the shafting controllers
# --------------------------------------------------------------------------

@pytest.mark.parametrize("N", [2, 3, 4])
def test_twist_frame_differences_the_angles(N):
    """6: phi_j = theta_{j+1} - theta_j, e = omega_1 - omega_d."""
    frame = blocks_of(shaft_design("dsc", N, "full"))["frame"] if N < 4 else \
        scenario_blocks("shaft4-dsc")["frame"]
    check_block(frame, twist_frame_law(N), ranges=SHAFT_RANGES)


def test_default_shaft_network_inputs_follow_section_6():
    """6: DSC Z_2 = [omega_1], Z_2j = [phi_{j-1}, omega_j]; decoupled
    Z_1 = [omega_d], Z_i = [z_1, omega_1, phi_1, .., omega_d] (7: + psi)."""
    for kind, N, form in [("dsc", 2, "full"), ("dsc", 3, "avsc"),
                          ("decoupled", 2, "full"), ("decoupled", 2, "avsc"),
                          ("decoupled", 3, "avsc")]:
        design = shaft_design(kind, N, form)
        nets = [s for s in design.steps if s.network is not None]
        # (shaft_design passes no nn_inputs: the package's defaults)
        assert [s.nn_inputs for s in nets] == _shaft_inputs(kind, N, form)
        if kind == "dsc":
            assert [s.network is None for s in design.steps] == \
                [i % 2 == 0 for i in range(2 * N)]


SHAFT_CASES = [("dsc", N, form, b, s) for N in (2, 3)
               for form in ("full", "avsc") for b, s in
               (FORMS if form == "avsc" else [("sum", "rational")])]
SHAFT_CASES += [("decoupled", N, form, b, s) for N in (2, 3)
                for form in ("full", "avsc") for b, s in
                (FORMS if form == "avsc" and N == 2 else
                 [("norm", "tanh") if form == "avsc" else ("sum", "rational")])]


def _shaft_case_id(case):
    kind, N, form, b, s = case
    return f"{kind}-N{N}-{form}" + (f"-{b}-{s}" if form == "avsc" else "")


def _shaft_step_cases(kind_filter):
    out = []
    for case in SHAFT_CASES:
        kind, N = case[:2]
        for i in range(2 * N):
            if kind_filter(kind, i):
                out.append(pytest.param(*case, i, id=f"{_shaft_case_id(case)}"
                                        f"-step{i + 1}"))
    return out


@pytest.mark.parametrize("kind,N,form,beta_form,smooth,i", _shaft_step_cases(
    lambda kind, i: kind == "dsc" and i % 2 == 0))
def test_shaft_dsc_odd_steps_are_static_kinematics(kind, N, form, beta_form,
                                                   smooth, i):
    """6: step 1 alpha = -c z + omega_d; step 2j+1 z = phi_j - q_2j,
    alpha = -c z + omega_j + q_2j' (no network, no state)."""
    design = shaft_design(kind, N, form, beta_form, smooth)
    check_block(blocks_of(design)[f"step{i + 1}"], shaft_step_law(design, i),
                ranges=SHAFT_RANGES)


@pytest.mark.parametrize("kind,N,form,beta_form,smooth,i", _shaft_step_cases(
    lambda kind, i: kind == "dsc" and i % 2 == 1))
def test_shaft_dsc_even_steps_approximate_the_dynamics(kind, N, form,
                                                       beta_form, smooth, i):
    """6: step 2j z = omega_j - q_{2j-1}, a = -c z - W^T S(Z),
    W' = Gamma (S z - sigma W), output |W|; or the AVSC form
    a = -c z + nu(z, psi, beta(Z)), psi' = gamma (|z| beta - sigma psi)."""
    design = shaft_design(kind, N, form, beta_form, smooth)
    check_block(blocks_of(design)[f"step{i + 1}"], shaft_step_law(design, i),
                ranges=SHAFT_RANGES)


@pytest.mark.parametrize("kind,N,form,beta_form,smooth,i", _shaft_step_cases(
    lambda kind, i: kind == "decoupled"))
def test_shaft_decoupled_steps_have_a_network_each(kind, N, form, beta_form,
                                                   smooth, i):
    """6: decoupled backstepping, z_1 = theta_1 - theta_d, z = omega_j -
    alpha, z = phi_j - alpha; alpha = -c z (+ omega_j in odd steps) - NN."""
    design = shaft_design(kind, N, form, beta_form, smooth)
    check_block(blocks_of(design)[f"step{i + 1}"], shaft_step_law(design, i),
                ranges=SHAFT_RANGES)


@pytest.mark.parametrize("N", [2, 3])
def test_shaft_filters_are_first_order_lags(N):
    """6 (4.3): 2N-1 filters tau q' + q = alpha, outputs q, q', q - alpha."""
    design = shaft_design("dsc", N, "full")
    for i in range(2 * N - 1):
        check_block(blocks_of(design)[f"filter{i + 1}"],
                    filter_law(i, design.tau[i], "q"),
                    ranges=SHAFT_RANGES)


# --------------------------------------------------------------------------
# Section 5: the plants
# --------------------------------------------------------------------------

def _user_functions():
    # a pure-feedback plant of order 3 (eq. 2.1), non-affine, with params
    return [lambda xb, x2, p: p["a"] * np.sin(xb[0]) + x2 + p["b"] * x2 ** 3,
            lambda xb, x3: xb[0] * xb[1] + np.tanh(x3) + 2 * x3,
            lambda xb, u, p: xb[2] * np.cos(xb[1]) + p["a"] * u
            + u ** 3 / 9]


def _user_rhs(t, x, u, a=0.7, b=0.2):
    # the same equations, written again: x_i' = f_i(xbar_i, x_{i+1})
    x1, x2, x3 = x
    v = u["u"]
    return [a * np.sin(x1) + x2 + b * x2 ** 3,
            x1 * x2 + np.tanh(x3) + 2 * x3,
            x3 * np.cos(x2) + a * v + v ** 3 / 9]


def _user_functions_of_m():
    # the same, written on the math namespace m (a fourth argument)
    return [lambda xb, x2, p, m: p["a"] * m.sin(xb[0]) + x2 + p["b"] * x2 ** 3,
            lambda xb, x3, p, m: xb[0] * xb[1] + m.tanh(x3) + 2 * x3,
            lambda xb, u, p, m: xb[2] * m.cos(xb[1]) + p["a"] * u
            + u ** 3 / 9]


def _user_plant(case):
    params = {"a": 0.7, "b": 0.2}
    if case == "functions":
        return plants.pure_feedback(_user_functions(), params=params,
                                    name="tank")
    if case == "namespace":
        try:
            return plants.pure_feedback(_user_functions_of_m(), params=params,
                                        name="tank")
        except TypeError as err:
            pytest.skip(f"functions of (xbar, x_next, params, m): {err}")
    raise ValueError(case)


@pytest.mark.parametrize("case", ["functions", "namespace"])
def test_user_plant_is_its_functions(case):
    """5 (user plants) and 1: x_i' = f_i(x_1..x_i, x_{i+1}), y = x_1."""
    plant = _user_plant(case)
    assert plant.params == {"tank_a": 0.7, "tank_b": 0.2}
    check_block(plant, plant_law(_user_rhs))


def test_third_order_plant_section_5():
    check_block(plants.third_order(), plant_law(third_order_rhs),
                ranges={"u": (-3.0, 3.0)})


@pytest.mark.parametrize("params", [{}, dict(Da=0.09, gamma0=15.0, B=7.0,
                                             beta=0.5)],
                         ids=["uppal-ray-poore", "other"])
def test_cstr_plant_section_5(params):
    check_block(plants.cstr(**params), plant_law(cstr_rhs(**params)),
                ranges=CSTR_RANGES)


def _quartic_load(w):
    return 0.05 * w ** 3 + 0.1 * w


#: (factory keywords, transcription keywords)
SHAFT_PLANTS = {
    "N2": ({}, {}),
    "N3": (dict(n_masses=3), {}),
    "N2-disturbances": (dict(disturbances=True), dict(disturbances=True)),
    "N3-disturbances": (dict(n_masses=3, disturbances=True),
                        dict(disturbances=True)),
    "N2-load-drop": (dict(load_factor=plants.LoadDrop(3.0, 0.3, 2.0)),
                     dict(load_factor=lambda t: 0.3 if 3.0 <= t < 5.0
                          else 1.0)),
    "N3-load-drop-to-end": (dict(n_masses=3,
                                 load_factor=plants.LoadDrop(4.0, 0.0)),
                            dict(load_factor=lambda t: 0.0 if t >= 4.0
                                 else 1.0)),
    "N4-thesis": (dict(n_masses=4, inertias=(0.5, 0.3, 0.3, 1.0),
                       stiffness=(50.0, 80.0, 80.0)), {}),
    "N2-models": (dict(inertias=(0.7, 1.3), stiffness=40.0,
                       damping=(0.1, 0.02), load=_quartic_load,
                       friction=plants.Friction(0.3, 0.2, 0.01),
                       load_factor=0.6, disturbances=True),
                  dict(J=(0.7, 1.3), k=40.0, c=(0.1, 0.02),
                       load=_quartic_load, friction=(0.3, 0.2, 0.01),
                       load_factor=0.6, disturbances=True)),
    "N2-propeller-only": (dict(load=plants.PropellerLoad(0.4), friction=None),
                          dict(kQ=0.4, friction=None)),
    "N2-no-load": (dict(load=None), dict(kQ=None)),
}


def _shaft_times(k, rng):
    # t = 3 and 4 exactly: the start of the drops (LoadDrop's [start, end))
    return (3.0, 4.0)[k] if k < 2 else float(rng.uniform(0.0, 10.0))


@pytest.mark.parametrize("case", list(SHAFT_PLANTS))
def test_shafting_plant_is_the_chain_of_section_5(case):
    """5: theta_j' = omega_j; J_j omega_j' = springs - c_j omega_j - F -
    l(t) Q (mass 1) + u (mass N) + d_j."""
    kwargs, spec = SHAFT_PLANTS[case]
    N = kwargs.get("n_masses", 2)
    if "J" not in spec and "inertias" in kwargs:
        spec = dict(spec, J=kwargs["inertias"], k=kwargs["stiffness"])
    check_block(plants.shafting(**kwargs), plant_law(shaft_rhs(N, **spec), 1),
                ranges=SHAFT_RANGES, times=_shaft_times)


# --------------------------------------------------------------------------
# References
# --------------------------------------------------------------------------

@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_sinusoid_reference_derivatives(order):
    """y_d^(k) = A w^k sin(w t + phi + k pi/2), the offset on y_d only."""
    rng = np.random.default_rng(seed_of("sinusoid", order))
    A, w, off, ph = (float(rng.uniform(0.1, 2.0)), float(rng.uniform(0.2, 3)),
                     float(rng.uniform(-1, 1)), float(rng.uniform(-3, 3)))
    ref = reference.sinusoid(A, w, offset=off, phase=ph, order=order)
    check_block(ref, sinusoid_law(A, w, off, ph, order),
                times=(0.0, 30.0))


@pytest.mark.parametrize("integral", [False, True], ids=["speed", "angle"])
@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_smooth_ramp_reference_derivatives(order, integral):
    """5: omega_d = w (1 - e^{-at})^2 and derivatives; theta_d = int first."""
    ref = reference.smooth_ramp(7.5, rate=1.3, integral=integral, order=order)
    check_block(ref, smooth_ramp_law(7.5, 1.3, integral, order),
                times=(0.0, 8.0))


@pytest.mark.parametrize("order", [0, 1, 2])
def test_setpoint_reference(order):
    check_block(reference.setpoint(order=order), setpoint_law(order))


# --------------------------------------------------------------------------
# Perturbations
# --------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["cstr", "shaft-disturbances"])
def test_input_saturation_clips_the_actuator(case):
    """x' = f(x, sat(u)), sat(u) = min(max(u, -limit), limit); the
    disturbance inputs and the outputs are untouched."""
    if case == "cstr":
        plant, limit, rhs, ranges = (plants.cstr(), 2.5, cstr_rhs(),
                                     CSTR_RANGES)
    else:
        plant, limit = plants.shafting(disturbances=True), 35.0
        rhs, ranges = shaft_rhs(2, disturbances=True), SHAFT_RANGES

    def saturated(t, x, u):
        return rhs(t, x, dict(u, u=min(max(u["u"], -limit), limit)))

    check_block(plants.input_saturation(plant, limit),
                plant_law(saturated, 1 if case != "cstr" else 0),
                ranges=ranges)


@pytest.mark.parametrize("case", ["third-order", "shaft"])
def test_measurement_noise_adds_band_limited_noise(case):
    """y = g(x) + std * noise(t); the dynamics are untouched."""
    if case == "third-order":
        plant, rhs, out, ranges = (plants.third_order(), third_order_rhs, 0,
                                   {"u": (-3.0, 3.0)})
        std, bandwidth, seed = np.array([0.1, 0.0, 0.2, 0.05]), 30.0, 3
    else:
        plant, rhs, out, ranges = (plants.shafting(), shaft_rhs(2), 1,
                                   SHAFT_RANGES)
        std, bandwidth, seed = 0.2, 50.0, 0
    clean = plant_law(rhs, out)
    labels = plant.output_labels

    def noisy(t, x, u):
        y, dx = clean(t, x, u)
        n = np.broadcast_to(std, (len(labels),)) * band_limited_noise(
            t, len(labels), bandwidth, seed)
        return {s: y[s] + n[m] for m, s in enumerate(labels)}, dx

    blk = plants.measurement_noise(plant, std, bandwidth=bandwidth, seed=seed)
    check_block(blk, noisy, ranges=ranges)


# --------------------------------------------------------------------------
# Baselines
# --------------------------------------------------------------------------

@pytest.mark.parametrize("N", [2, 4])
def test_constant_torque_is_open_loop(N):
    """Thesis fig. 5.5: u = 30 N m (here 27.5)."""
    blocks = {b.name: b for b in ConstantTorque(27.5, N).blocks()}
    check_block(blocks["engine"], lambda t, x, u: ({"u": 27.5}, {}))
    check_block(blocks["frame"], twist_frame_law(N),
                ranges=SHAFT_RANGES)


@pytest.mark.parametrize("N", [2, 3])
def test_pi_governor_on_propeller_speed(N):
    """u = -kp e - ki int e, int_e' = e, e = omega_1 - omega_d."""
    kp, ki = 3.7, 1.9
    blocks = {b.name: b for b in PIGovernor(kp, ki, N).blocks()}
    check_block(blocks["pi"], lambda t, x, u: (
        {"u": -kp * u["e"] - ki * x["int_e"]}, {"int_e": u["e"]}),
        ranges={"e": (-5.0, 5.0), "int_e": (-3.0, 3.0)})
    check_block(blocks["frame"], twist_frame_law(N),
                ranges=SHAFT_RANGES)


# --------------------------------------------------------------------------
# Every block of every built-in scenario (methods.md 7)
# --------------------------------------------------------------------------

def _scenario_law(name, blk):
    """The transcription of block `blk` of scenario `name`, and its ranges;
    a design on a reduced model reads the plant outputs `measured` names
    as its x[i]."""
    law, ranges = _scenario_law_named(name, blk)
    sc = scenario(name)
    measured = sc.measured
    if not measured or blk.name in ("plant", "ref", "observer"):
        return law, ranges
    own = {sig: f"x[{i}]" for i, sig in enumerate(measured)}
    if sc.observer is not None:
        # output feedback: the steps read the observer's estimates, y and
        # y' on the chain's box
        own = {f"xhat[{i}]": f"x[{i}]" for i in range(sc.design.order)}
        ranges = {**(ranges or {}), r"xhat\[0\]": (0.0, 0.95),
                  r"xhat\[\d\]": (-0.5, 0.5)}
    return (lambda t, x, u: law(t, x, {own.get(k, k): v
                                       for k, v in u.items()})), ranges


def _scenario_law_named(name, blk):
    sc = scenario(name)
    design = sc.design
    ranges = {"cstr": CSTR_RANGES, "shafting": SHAFT_RANGES}.get(sc.plant)
    if blk.name == "ref":
        p = dict(sc.reference_params)
        if sc.reference == "sinusoid":
            law = sinusoid_law(p.pop("amplitude", 1.0), p.pop("frequency", 1.0),
                               p.pop("offset", 0.0), p.pop("phase", 0.0),
                               p.pop("order", 1))
        elif sc.reference == "erlang_ramp":
            law = erlang_ramp_law(p.pop("final", 10.0), p.pop("time_constant"),
                                  p.pop("stages"), p.pop("integral", False),
                                  p.pop("order", 2))
        else:
            law = smooth_ramp_law(p.pop("final", 10.0), p.pop("rate", 1.0),
                                  p.pop("integral", False), p.pop("order", 2))
        assert not p, f"untranscribed reference parameters {p}"
        return law, ranges
    if blk.name == "plant":
        p = dict(sc.plant_params)
        if sc.plant == "cstr":
            return plant_law(cstr_rhs(**p)), ranges
        if sc.plant == "third_order":
            assert not p
            return plant_law(third_order_rhs), {"u": (-3.0, 3.0)}
        N = p.pop("n_masses", 2)
        spec = dict(J=p.pop("inertias", None), k=p.pop("stiffness", None))
        if "damping" in p:
            spec["c"] = p.pop("damping")
        if "friction" in p:
            spec["friction"] = [(f.Fc, f.ws, f.b) for f in p.pop("friction")]
        assert not p, f"untranscribed plant parameters {p}"
        return plant_law(shaft_rhs(N, **spec), 1), ranges
    if blk.name == "observer":
        spec = dict(sc.observer)
        assert spec.pop("type") == "high_gain"
        law = high_gain_observer_law(spec.pop("n"), spec.pop("epsilon"),
                                     spec.pop("bounds"))
        assert not spec, f"untranscribed observer settings {spec}"
        return law, {r"y": (0.2, 0.7), r"xi\[\d\]": (-3.0, 3.0)}
    if blk.name == "frame":
        return twist_frame_law(design.n_masses), ranges
    if blk.name == "engine":
        return (lambda t, x, u: ({"u": design.torque}, {})), ranges
    if blk.name == "pi":
        kp, ki = design.kp, design.ki
        return (lambda t, x, u: ({"u": -kp * u["e"] - ki * x["int_e"]},
                                 {"int_e": u["e"]})), ranges
    kind, i = re.fullmatch(r"(step|filter)(\d+)", blk.name).groups()
    i = int(i) - 1
    if isinstance(design, ShaftDesign):
        return (shaft_step_law(design, i) if kind == "step"
                else filter_law(i, design.tau[i], "q")), ranges
    assert isinstance(design, AVSCDesign)
    return (avsc_step_law(design, i) if kind == "step"
            else filter_law(i, design.tau[i])), ranges


SCENARIO_BLOCKS = [pytest.param(name, blk, id=f"{name}-{blk}")
                   for name in avscctl.scenario_names()
                   for blk in scenario_blocks(name)]


@pytest.mark.parametrize("name,block", SCENARIO_BLOCKS)
def test_scenario_block_follows_methods(name, block):
    """Every block of the closed loops of methods.md 7, with their own data."""
    blk = scenario_blocks(name)[block]
    law, ranges = _scenario_law(name, blk)
    times = (0.0, scenario(name).horizon)
    check_block(blk, law, ranges=ranges, times=times, seed=name)


# --------------------------------------------------------------------------
# Parameters: every gain is a block parameter, and overriding it changes the
# law (sweeps and python-control's params= rely on this)
# --------------------------------------------------------------------------

def _scaled(rng, value):
    return value * float(rng.uniform(0.5, 2.0))


def _param_case(case, rng):
    """(fresh block, parameter overrides, transcription, ranges)."""
    what, _, rest = case.partition(":")
    if what in ("decoupled", "coupled", "dsc"):
        design = avsc_design(what, True, "norm", "tanh")
        blocks = {b.name: b for b in design.blocks()}      # fresh blocks
        if rest.startswith("filter"):
            i = int(rest[6:]) - 1
            tau = _scaled(rng, design.tau[i])
            return (blocks[rest], {f"{rest}_tau": tau}, filter_law(i, tau),
                    None)
        i = int(rest[4:]) - 1
        step = design.steps[i]
        new = {g: _scaled(rng, getattr(step, g))
               for g in ("k", "gamma", "sigma", "delta")}
        params = {f"{rest}_{g}": v for g, v in new.items()}
        steps = list(design.steps)
        steps[i] = dataclasses.replace(step, **new)
        changes = dict(steps=tuple(steps))
        if i == 0:
            changes["integral_gain"] = params["step1_kI"] = _scaled(
                rng, design.integral_gain)
        return (blocks[rest], params,
                avsc_step_law(dataclasses.replace(design, **changes), i), None)
    if what in ("shaft-dsc-avsc", "shaft-decoupled-full"):
        kind, form = what.split("-")[1:]
        design = shaft_design(kind, 2, form, "norm", "tanh")
        blocks = {b.name: b for b in design.blocks()}
        if rest.startswith("filter"):
            i = int(rest[6:]) - 1
            tau = _scaled(rng, design.tau[i])
            return (blocks[rest], {f"{rest}_tau": tau},
                    filter_law(i, tau, "q"), SHAFT_RANGES)
        i = int(rest[4:]) - 1
        step = design.steps[i]
        new = {g: _scaled(rng, getattr(step, g))
               for g in ("c", "gain", "sigma", "delta")}
        steps = list(design.steps)
        steps[i] = dataclasses.replace(step, **new)
        return (blocks[rest], {f"{rest}_{g}": v for g, v in new.items()},
                shaft_step_law(dataclasses.replace(design,
                                                   steps=tuple(steps)), i),
                SHAFT_RANGES)
    if what == "cstr":
        new = {g: _scaled(rng, v) for g, v in
               dict(Da=0.072, gamma0=20.0, B=8.0, beta=0.3).items()}
        return (plants.cstr(), {f"plant_{g}": v for g, v in new.items()},
                plant_law(cstr_rhs(**new)), CSTR_RANGES)
    if what == "shafting":
        J, k, c = (rng.uniform(0.3, 1.5, 3), rng.uniform(30.0, 90.0, 2),
                   rng.uniform(0.0, 0.2, 3))
        return (plants.shafting(3), {"plant_J": J, "plant_k": k,
                                     "plant_c": c},
                plant_law(shaft_rhs(3, J=J, k=k, c=c), 1), SHAFT_RANGES)
    assert what == "pi"
    kp, ki = float(rng.uniform(0.5, 5.0)), float(rng.uniform(0.5, 5.0))
    blk = {b.name: b for b in PIGovernor(1.0, 1.0, 2).blocks()}["pi"]
    return (blk, {"pi_kp": kp, "pi_ki": ki}, lambda t, x, u: (
        {"u": -kp * u["e"] - ki * x["int_e"]}, {"int_e": u["e"]}), None)


PARAM_CASES = ([f"{kind}:step{i}" for kind in ("decoupled", "coupled", "dsc")
                for i in (1, 2, 3)] + ["dsc:filter1", "dsc:filter2"]
               + [f"shaft-dsc-avsc:step{i}" for i in (1, 2, 3, 4)]
               + ["shaft-dsc-avsc:filter2"]
               + [f"shaft-decoupled-full:step{i}" for i in (1, 2, 3, 4)]
               + ["cstr", "shafting", "pi"])


@pytest.mark.parametrize("case", PARAM_CASES)
def test_block_parameters_are_the_gains_of_its_law(case):
    """Every gain of a block is one of its parameters (prefixed by the
    block's name), and a value given at evaluation time is the one used."""
    rng = np.random.default_rng(seed_of("params", case))
    blk, params, law, ranges = _param_case(case, rng)
    assert sorted(blk.params) == sorted(params), blk.name
    check_block(blk, law, ranges=ranges, params=params)
