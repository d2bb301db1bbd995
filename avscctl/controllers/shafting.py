"""Adaptive NN control of the N-mass shafting chain (methods.md section 6).

Backstepping over the 2N steps of the chain in the twist frame
``(theta_1, omega_1, phi_1, omega_2, .., phi_{N-1}, omega_N)`` with
``phi_j = theta_{j+1} - theta_j``: the absolute angles grow without bound and
cannot be network inputs, the twists and speeds stay on a fixed box. With
0-based block indices i = 0..2N-1 (thesis step i+1):

    step 1         z = theta_1 - theta_d          alpha = -c z + omega_d   (DSC)
                                                  alpha = -c z - NN        (decoupled)
    step 2j        z = omega_j - v_{2j-1}         a = -c z - NN  (twist command,
                                                                  u for j = N)
    step 2j+1      z = phi_j - v_{2j}             alpha = -c z + omega_j + q_2j'
                                                          (DSC)
                                                  alpha = -c z + omega_j - NN
                                                          (decoupled)

where ``v`` is the previous step's filter output ``q`` (DSC) or virtual
control (decoupled). ``NN`` is a full-weight RBF network ``W^T S(Z)`` with
``W' = Gamma (S z - sigma W)`` (the default) or, in the one-parameter AVSC
form, ``-nu(z, psi, beta(Z))`` with ``psi' = gamma (|z| beta - sigma psi)``.
"""

import math
import operator
from dataclasses import dataclass

import control as ct
import numpy as np

from .. import _checks
from ..rbf import BETA_FORMS, RBFNetwork, _add_reduce, beta_from_basis
from ..smooth import SMOOTH_TERMS, smooth_term
from .blocks import (_with_numpy_fallback, filter_block, filter_name,
                     once_per_point, step_name)
from .design import per_step
from .protocol import LoopDesign

__all__ = ["ShaftStep", "ShaftDesign", "shaft_dsc", "shaft_decoupled",
           "twist_frame", "FORMS"]


#: Network forms: full weight vectors, or the one-parameter AVSC bound.
FORMS = ("full", "avsc")


@dataclass(frozen=True)
class ShaftStep:
    """Gains and network of one shafting backstepping step.

    Parameters
    ----------
    c : float
        Feedback gain ``c_i > 0``.
    network : RBFNetwork or None
        The step's network, None for a step without one (DSC odd steps).
    nn_inputs : tuple of str
        Signals forming ``Z_i`` (``x[k]``, ``phi[j]``, ``yd[k]``, ``z[0]``,
        ``psi[k]``).
    gain : float
        ``Gamma_i`` (full weights) or ``gamma_i`` (AVSC) > 0.
    sigma : float
        sigma-modification > 0.
    delta : float
        Smooth-term residual > 0 (AVSC form only).
    """

    c: float
    network: RBFNetwork = None
    nn_inputs: tuple = ()
    gain: float = 1.0
    sigma: float = 0.01
    delta: float = 1.0

    def __post_init__(self):
        for name in ("c", "gain", "sigma", "delta"):
            object.__setattr__(self, name,
                               _checks.positive(name, getattr(self, name)))
        names = tuple(self.nn_inputs)
        if self.network is None:
            if names:
                raise ValueError(f"nn_inputs {names} given for a step "
                                 "without a network")
        elif not isinstance(self.network, RBFNetwork):
            raise TypeError(f"network must be an RBFNetwork or None, got "
                            f"{self.network!r}")
        elif self.network.n_inputs != len(names):
            raise ValueError(
                f"network has {self.network.n_inputs} input(s) but nn_inputs "
                f"names {len(names)} signal(s) {list(names)}: they must match")
        object.__setattr__(self, "nn_inputs", names)


def twist_frame(n_masses):
    """Static block of the twist frame and the speed error.

    Parameters
    ----------
    n_masses : int

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``x[0]..x[2N-1]`` and ``yd[1]``; outputs ``phi[j] =
        theta_{j+2} - theta_{j+1}`` (j = 0..N-2) and ``e = omega_1 -
        omega_d``. Attributes ``fast_law`` and ``vectorized_output`` (see
        `avscctl.simulate`).
    """
    N = n_masses

    def outfcn(t, x, u, p):
        # one point, or columns of points (u of shape (2N+1, M))
        theta = u[0:2 * N:2]
        # phi_j = theta_{j+1} - theta_j; e = omega_1 - omega_d
        return np.concatenate((theta[1:] - theta[:-1],
                               (u[1] - u[2 * N])[None]))

    def fast_law(t, x, u, p):
        # the same differences on floats (see avscctl.simulate)
        y = [u[2 * j + 2] - u[2 * j] for j in range(N - 1)]
        y.append(u[1] - u[2 * N])
        return y, []

    frame = ct.nlsys(None, outfcn,
                     inputs=[f"x[{k}]" for k in range(2 * N)] + ["yd[1]"],
                     outputs=[f"phi[{j}]" for j in range(N - 1)] + ["e"],
                     name="frame")
    frame.fast_law, frame.vectorized_output = fast_law, True
    return frame


@dataclass(frozen=True)
class ShaftDesign(LoopDesign):
    """Adaptive NN controller of the shafting chain (decoupled or DSC).

    Built by `shaft_dsc` or `shaft_decoupled`.

    Parameters
    ----------
    kind : {"decoupled", "dsc"}
    n_masses : int
    steps : tuple of ShaftStep
        2N steps.
    tau : tuple of float
        DSC filter time constants (2N-1), empty for decoupled.
    form : {"full", "avsc"}
    epsilon : float
        Design constant of ``beta`` (AVSC form).
    beta_form : {"sum", "norm"}
    smooth : {"rational", "tanh"}
    """

    kind: str
    n_masses: int
    steps: tuple
    tau: tuple = ()
    form: str = "full"
    epsilon: float = 0.01
    beta_form: str = "sum"
    smooth: str = "rational"

    def __post_init__(self):
        if self.kind not in ("decoupled", "dsc"):
            raise ValueError(f"kind must be 'decoupled' or 'dsc', got "
                             f"{self.kind!r}")
        N = _checks.count("n_masses", self.n_masses, minimum=2)
        steps = tuple(self.steps)
        if len(steps) != 2 * N or not all(isinstance(s, ShaftStep)
                                          for s in steps):
            raise ValueError(f"steps must hold {2 * N} ShaftStep for "
                             f"{N} masses, got {len(steps)}")
        object.__setattr__(self, "steps", steps)
        if self.kind == "dsc":
            object.__setattr__(self, "tau", tuple(_checks.vector(
                "tau", self.tau, length=2 * N - 1, positive=True)))
        elif len(tuple(self.tau)):
            raise ValueError("tau is only used by DSC")
        _checks.choice("form", self.form, FORMS)
        object.__setattr__(self, "epsilon",
                           _checks.positive("epsilon", self.epsilon))
        _checks.choice("beta_form", self.beta_form, BETA_FORMS)
        _checks.choice("smooth", self.smooth, SMOOTH_TERMS)

    @property
    def order(self):
        """Number of backstepping steps, 2N."""
        return 2 * self.n_masses

    @property
    def n_networks(self):
        """Number of RBF networks."""
        return sum(s.network is not None for s in self.steps)

    @property
    def n_nodes(self):
        """Total RBF nodes."""
        return sum(s.network.n_nodes for s in self.steps if s.network)

    @property
    def n_nn_inputs(self):
        """Total network input dimension."""
        return sum(s.network.n_inputs for s in self.steps if s.network)

    def blocks(self):
        """Frame, step and filter blocks, in signal-flow order.

        Returns
        -------
        list of control.NonlinearIOSystem
        """
        out = [twist_frame(self.n_masses)]
        for i in range(self.order):
            out.append(_step_block(self, i))
            if self.kind == "dsc" and i < self.order - 1:
                out.append(filter_block(i, self.tau[i], signal="q"))
        return out

    def loop_outputs(self, plant):
        """Signals a closed loop exposes.

        Parameters
        ----------
        plant : control.NonlinearIOSystem

        Returns
        -------
        list of str
            Plant outputs, ``yd[0]``, ``yd[1]``, ``e`` (speed error),
            ``phi[j]``, ``z[i]``, ``alpha[i]``, ``u``, the adaptation
            (``W_norm[i]`` or ``psi[i]``) of each step with a network, and
            for DSC ``q[i]``, ``q_dot[i]``, ``y_filt[i]``.
        """
        n = self.order
        names = list(plant.output_labels) + ["yd[0]", "yd[1]", "e"]
        names += [f"phi[{j}]" for j in range(self.n_masses - 1)]
        names += [f"z[{i}]" for i in range(n)]
        names += [f"alpha[{i}]" for i in range(n - 1)] + ["u"]
        names += [_adaptation_signal(self, i) for i, s in
                  enumerate(self.steps) if s.network is not None]
        if self.kind == "dsc":
            for sig in ("q", "q_dot", "y_filt"):
                names += [f"{sig}[{i}]" for i in range(n - 1)]
        return names

    def filtered_signals(self):
        """Pairs (filtered signal, filter state label), in step order.

        Returns
        -------
        list of (str, str)
        """
        if self.kind != "dsc":
            return []
        return [(f"alpha[{i}]", f"{filter_name(i)}_q[{i}]")
                for i in range(self.order - 1)]


def _adaptation_signal(design, i):
    return f"W_norm[{i}]" if design.form == "full" else f"psi[{i}]"


def _law_inputs(design, i):
    # Signals the law of step i needs besides its network inputs.
    dsc = design.kind == "dsc"
    prev = f"q[{i - 1}]" if dsc else f"alpha[{i - 1}]"
    if i == 0:
        return ["x[0]", "yd[0]", "yd[1]"]
    if i % 2 == 1:                                # omega_j - v
        return [f"x[{i}]", prev]
    j = i // 2                                    # phi_j - v, plus omega_j
    return [f"phi[{j - 1}]", prev, f"x[{i - 1}]"] + (
        [f"q_dot[{i - 1}]"] if dsc else [])


def _step_block(design, i):
    """The block of step ``i`` (0-based) of `design`.

    One law gives the output and the derivative: ``fast_law`` (see
    `avscctl.simulate`) on lists of floats, which python-control's calls of
    the output and update functions also evaluate (memoised per point by
    `once_per_point`), so both integrate one ODE bit for bit; columns of
    points (``vectorized_output``) by the same operations on ndarrays. The
    full-weight form keeps numpy for its weight vector: the basis by
    ``np.exp`` (math.exp rounds differently) and the sums ``W^T S`` and
    ``|W|^2`` by ``np.add.reduce``, whose pairwise order is the same for
    one point and for the rows of many (a BLAS dot is not: its order
    depends on the strides).
    """
    step, n, name = design.steps[i], design.order, step_name(i)
    dsc, full = design.kind == "dsc", design.form == "full"
    net = step.network
    inputs = _law_inputs(design, i)
    inputs += [s for s in step.nn_inputs if s not in inputs]
    nn_index = tuple(inputs.index(s) for s in step.nn_inputs)
    keys = [f"{name}_{g}" for g in ("c", "gain", "sigma", "delta")]
    k_c, k_gain, k_sigma, k_delta = keys
    eps, form = design.epsilon, design.beta_form
    # known part of alpha: omega_d in DSC step 1, omega_j (+ q') in odd steps
    if i == 0:
        known = (lambda u: u[2]) if dsc else (lambda u: 0.0)
    elif i % 2 == 0:
        known = (lambda u: u[2] + u[3]) if dsc else (lambda u: u[2])
    else:
        known = lambda u: 0.0                      # noqa: E731
    # Z_i from the block input: a tuple (or list) of floats or rows
    network_input = (operator.itemgetter(*nn_index) if len(nn_index) > 1
                     else lambda u: [u[nn_index[0]]])

    if net is None:
        def law(t, x, u, p):
            # floats, numpy scalars or rows alike
            z = u[0] - u[1]
            return [z, -p[k_c] * z + known(u)], []
        fast_law, law_columns = law, law
    elif full:
        basis_1d = net._basis_1d
        basis_batch = net._basis_batch            # unchecked: Z is ours

        def fast_law(t, x, u, p):
            z = u[0] - u[1]
            W = np.array(x, dtype=float)
            S = basis_1d(network_input(u))           # S(Z), unchecked
            # alpha = -c z + known - W^T S(Z)
            alpha = -p[k_c] * z + known(u) - float(_add_reduce(W * S))
            # W' = Gamma (S z - sigma W)
            dW = S * z
            dW -= p[k_sigma] * W
            dW *= p[k_gain]
            norm = math.sqrt(float(_add_reduce(W * W)))
            return [z, alpha, norm], dW.tolist()

        def law_columns(t, x, u, p):
            # x of shape (n_nodes, M), u (n_inputs, M): a row per point
            z = u[0] - u[1]
            W = np.ascontiguousarray(x.T)
            S = basis_batch(np.array(network_input(u), dtype=float).T)
            alpha = -p[k_c] * z + known(u) - _add_reduce(W * S, axis=-1)
            return [z, alpha, np.sqrt(_add_reduce(W * W, axis=-1))], None
    else:
        beta_floats, basis_batch = net._beta_floats, net._basis_batch

        def make_law(nu, beta_of, eps_beta):
            # One body for Python floats with math (one point, fast) and
            # numpy (where a float operation raises; columns of points)
            def law(t, x, u, p):
                z = u[0] - u[1]
                beta = beta_of(network_input(u), eps_beta, form)
                psi = x[0]
                alpha = (-p[k_c] * z + known(u)
                         + nu(z, psi, beta, p[k_delta]))
                # psi' = gamma (|z| beta - sigma psi)
                dpsi = p[k_gain] * (abs(z) * beta - p[k_sigma] * psi)
                return [z, alpha, psi], [dpsi]
            return law

        # (epsilon as a 0-d array: numpy adds it to an array faster)
        law_floats = make_law(smooth_term(design.smooth, floats=True),
                              beta_floats, np.array(eps))
        law_columns = make_law(smooth_term(design.smooth),
                               lambda Z, eps, form: beta_from_basis(
                                   basis_batch(np.array(Z, dtype=float).T),
                                   eps, form), eps)
        fast_law = _with_numpy_fallback(law_floats, law_columns)

    # python-control passes ndarrays: one point (through fast_law, once for
    # the output and the derivative), or columns of points (outputs)
    law = once_per_point(
        lambda t, x, u, p: fast_law(t, x.tolist(), u.tolist(), p), keys)

    def updfcn(t, x, u, p):
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        return law(t, x, u, p)[1]

    def outfcn(t, x, u, p):
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        if u.ndim > 1:
            return law_columns(t, x, u, p)[0]
        return law(t, x, u, p)[0]

    outputs = [f"z[{i}]", "u" if i == n - 1 else f"alpha[{i}]"]
    if net is None:
        states = []
    else:
        outputs.append(_adaptation_signal(design, i))
        states = ([f"W{i + 1}_{m}" for m in range(net.n_nodes)] if full
                  else [f"psi[{i}]"])
    params = dict(zip(keys, (step.c, step.gain, step.sigma, step.delta)))
    if not states:          # a static step: states=[] still means "has none"
        block = ct.nlsys(None, outfcn, inputs=inputs, outputs=outputs,
                         params=params, name=name)
    else:
        block = ct.nlsys(updfcn, outfcn, inputs=inputs, outputs=outputs,
                         states=states, params=params, name=name)
    block.fast_law, block.vectorized_output = fast_law, True
    return block


def _dsc_nn_inputs(j):
    # Z_2 = [omega_1]; Z_2j = [phi_{j-1}, omega_j]
    return (f"x[{2 * j - 1}]",) if j == 1 else (f"phi[{j - 2}]",
                                                 f"x[{2 * j - 1}]")


def _decoupled_nn_inputs(i, form):
    # Z_1 = [omega_d]; Z_i = [z_1, twist coordinates 2..i, omega_d]
    if i == 0:
        return ("yd[1]",)
    coords = [f"x[{k}]" if k % 2 else f"phi[{k // 2 - 1}]"
              for k in range(1, i + 1)]
    psis = [f"psi[{k}]" for k in range(i)] if form == "avsc" else []
    return tuple(["z[0]"] + coords + ["yd[1]"] + psis)


def shaft_dsc(n_masses=2, *, c, tau, networks, gain, sigma, delta=1.0,
              form="full", nn_inputs=None, epsilon=0.01, beta_form="sum",
              smooth="rational"):
    """DSC of the shafting chain: 2N-1 filters, networks in the N dynamic
    steps only.

    Parameters
    ----------
    n_masses : int
    c : sequence of float, length 2N
        Feedback gains of the 2N steps.
    tau : float or sequence of float, length 2N-1
        Filter time constants.
    networks : sequence of RBFNetwork, length N
        Networks of the dynamic steps 2, 4, .., 2N.
    gain, sigma, delta : float or sequence of float, length N
        ``Gamma`` (full) or ``gamma`` (AVSC), sigma-modification and
        smooth-term residual of the dynamic steps.
    form : {"full", "avsc"}
    nn_inputs : sequence of sequence of str, length N, optional
        Default ``Z_2 = [omega_1]``, ``Z_2j = [phi_{j-1}, omega_j]``.
    epsilon : float
    beta_form : {"sum", "norm"}
    smooth : {"rational", "tanh"}

    Returns
    -------
    ShaftDesign
    """
    N = _checks.count("n_masses", n_masses, minimum=2)
    c = per_step("c", c, 2 * N)
    networks = list(networks)
    if len(networks) != N:
        raise ValueError(f"networks must hold {N} networks, one per dynamic "
                         f"step (2, 4, .., 2N), got {len(networks)}")
    gain, sigma, delta = (per_step(k, v, N) for k, v in
                          (("gain", gain), ("sigma", sigma), ("delta", delta)))
    if nn_inputs is None:
        nn_inputs = [_dsc_nn_inputs(j) for j in range(1, N + 1)]
    steps = []
    for i in range(2 * N):
        if i % 2 == 0:
            steps.append(ShaftStep(c[i]))
            continue
        j = i // 2
        try:
            steps.append(ShaftStep(c[i], networks[j], nn_inputs[j], gain[j],
                                   sigma[j], delta[j]))
        except (TypeError, ValueError) as err:
            raise type(err)(f"step {i + 1}: {err}") from None
    return ShaftDesign("dsc", N, tuple(steps), tau=per_step("tau", tau, 2 * N - 1),
                       form=form, epsilon=epsilon, beta_form=beta_form,
                       smooth=smooth)


def shaft_decoupled(n_masses=2, *, c, networks, gain, sigma, delta=1.0,
                    form="full", nn_inputs=None, epsilon=0.01,
                    beta_form="sum", smooth="rational"):
    """Decoupled backstepping of the shafting chain: a network in every step.

    Odd steps' networks cover only the derivative of the previous virtual
    control; the even steps' cover the unknown inertias, stiffness, load and
    friction.

    Parameters
    ----------
    n_masses : int
    c, gain, sigma, delta : float or sequence of float, length 2N
        Feedback gain, ``Gamma``/``gamma``, sigma and residual per step.
    networks : sequence of RBFNetwork, length 2N
    form : {"full", "avsc"}
    nn_inputs : sequence of sequence of str, length 2N, optional
        Default ``Z_1 = [omega_d]``, ``Z_i = [z_1, omega_1, phi_1, ..,
        omega_d]`` (plus ``psi_1..psi_{i-1}`` in the AVSC form).
    epsilon : float
    beta_form : {"sum", "norm"}
    smooth : {"rational", "tanh"}

    Returns
    -------
    ShaftDesign
    """
    N = _checks.count("n_masses", n_masses, minimum=2)
    n = 2 * N
    c, gain, sigma, delta = (per_step(k, v, n) for k, v in (
        ("c", c), ("gain", gain), ("sigma", sigma), ("delta", delta)))
    networks = list(networks)
    if len(networks) != n:
        raise ValueError(f"networks must hold {n} networks, got "
                         f"{len(networks)}")
    if nn_inputs is None:
        nn_inputs = [_decoupled_nn_inputs(i, form) for i in range(n)]
    steps = []
    for i in range(n):
        try:
            steps.append(ShaftStep(c[i], networks[i], nn_inputs[i], gain[i],
                                   sigma[i], delta[i]))
        except (TypeError, ValueError) as err:
            raise type(err)(f"step {i + 1}: {err}") from None
    return ShaftDesign("decoupled", N, tuple(steps), form=form,
                       epsilon=epsilon, beta_form=beta_form, smooth=smooth)
