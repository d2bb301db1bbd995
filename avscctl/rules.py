"""A design rule for a user's pure-feedback plant (issue 21).

`suggest_design` derives every gain of an AVSC design (decoupled, coupled
or DSC, with or without integral action) from the plant's own equations
and the reference, then checks what it proposes. The rule, in the order it
runs (docs/design_rule.md has the measurements behind each choice):

1. **Hidden gains** ``g_i = df_i/dx_{i+1}``: exact Jacobians of the plant's
   law traced into CasADi (central differences of ``plant.dynamics`` when
   it does not trace), at points with ``x_1`` over the reference's range
   and the other states at the initial point, then again along a nominal
   run. Their sign must not change there; it becomes the design's
   ``signs``.
2. **Loop speeds** ``Lambda_i``: step 1's from the error asked for,
   ``Lambda_1 = 2 L_1 / e*`` with ``L_1 = max |f_1(y_d, 0) - y_d'|`` (the
   lump step 1 must cancel) and ``e* = error_fraction * amplitude``;
   ``Lambda_{i+1} = ratio * Lambda_i``. ``Lambda_i`` is the speed of step i
   with psi at its adapted value: the smooth term ``nu`` has the linear
   gain ``(psi beta)^2 / delta`` near ``z = 0``, and that gain is part of
   the ladder, not added on top of it. Where `x0` is a rest of the plant
   (``f(x0, u*) = 0``) with ``x0_(i+1) != 0`` (levels, a coil current),
   the loop rests with ``z_i != 0``: ``alpha_i = x*_(i+1) - z_(i+1)``, and
   feedback alone leaves ``z_i = -s_i alpha_i / k_i``, from the last step
   back, so ``e = z_1`` at rest. Without integral action ``Lambda_1`` is
   raised (by 10 % steps, the ratio following the fastest-loop cap) until
   that ``|e| <= e*/2``.
3. **Feedback** ``k_i = Lambda_i / ((1 + share) |g_i|)``: the feedback
   carries ``1 / (1 + share)`` of the speed at rest, the smooth term the
   rest once psi has adapted.
4. **Smooth term and adaptation**: with ``P_i`` the bound ``psi_i beta_i``
   has to reach (twice the largest ``|x_{i+1}|``, ``|u|`` for the last
   step, of a nominal run) and ``beta_i`` its mean along that run,
   ``delta_i = P_i^2 / (share k_i)`` (so that ``nu``'s gain at rest is
   ``share k_i``), ``sigma_i = beta_i^2 / (share k_i)`` (so that the
   sigma-modification holds psi near ``P_i / beta_i`` instead of letting it
   grow), ``gamma_i = 1 / (4 sigma_i T_a)`` (psi settles in about ``T_a``).
5. **Filters** (DSC): ``tau_i = 1 / (filter_factor Lambda_{i+1})``, faster
   than the step each feeds.
6. **Networks**: grids from the nominal run (`avscctl.suggest_networks`);
   psi axes on ``[0, 2 psi_j*]`` (one centre at psi_j* where two per axis
   would exceed about 100 nodes); the integral axis one centre at
   ``e = 0``.
7. **Start** (``onset``): the suggested reference `SuggestedDesign.
   reference` is the user's started at the loop's rest, ``y_s = y_0 +
   (y_d - y_0) s(t)`` with ``s`` the step response of ``m = max(n, 2)``
   lags (every derivative up to the m-th zero at t = 0): a fast ladder
   otherwise kicks (``y_d'(0) = 0.5`` with the plant still: ``|u| = 9e3``
   against 1.4 needed on the flexible joint). ``y_0 = x0_1 - z_1`` and
   ``psi_i(0)`` are the loop's rest with the plant pinned at `x0`
   (solved; feedback alone's rest with psi(0) = 0 where no solution is
   found); with integral action ``y_s`` also carries ``- z_1 e^{-k_I t}``
   so that ``z_1 = e + k_I int e`` starts, and stays, at its rest while
   the integrator (at 0) takes it over, and ``k_I`` is lowered until
   ``k_I^i |z_1| / (g_1 .. g_i) <= 0.1 |x*_(i+1)|``. The nominal run
   starts the same way (feedback alone's rest).
8. **Checks**: the loop linearised at rest (setpoint at ``y_d(0)``) with
   psi at 0 and at its expected value ``P_i / beta_i`` must be stable, and
   a short run must stay in the design's envelope; otherwise
   `DesignCheckError` names the check, the step and why.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from . import _checks
from .controllers.design import KINDS
from .controllers.kinds import kind_named
from .controllers.factories import avsc_design, default_nn_inputs
from .coverage import suggest_networks
from .namespaces import NUMPY
from .plants.pure_feedback import PureFeedbackPlant
from .rbf import RBFNetwork
from .simulation.evaluation import Evaluation, outputs

__all__ = ["suggest_design", "suggest", "SuggestedDesign", "DesignCheckError",
           "onset_reference", "onset_of",
           "hidden_gains"]

# nodes of a network: at most about this many, 2..5 per axis
_MAX_NODES = 100
# width of a node over the grid spacing (the README's grids: 1.33 and 1.5)
_WIDTH_RATIO = 1.5
# grid margin around the nominal run (suggest_networks' default)
_MARGIN = 0.2
# the fastest loop speed the default ratio allows (1/s): DSC, and the
# backstepping kinds, whose unfiltered chain is stiffer (measured on the
# fifth-order chain, decoupled: fastest 1e4 (ratio 3.08), CVODES too much
# work at t = 15.6 s of 20 after 71 s; 6.4e3 (ratio 2.75) 11.5 s, tracks)
_FASTEST = 1e4
_FASTEST_BACKSTEPPING = 6.5e3


class DesignCheckError(RuntimeError):
    """A suggested design failed one of its checks (stability at rest, or a
    short run leaving the design's compact set)."""


@dataclass(frozen=True)
class SuggestedDesign:
    """A design and why each of its numbers was chosen.

    Attributes
    ----------
    design : AVSCDesign
    hidden_gains : tuple of (float, float)
        ``(min, max)`` of ``g_i`` over the region and the nominal run.
    signs : tuple of int
    speeds : tuple of float
        Loop speeds ``Lambda_i`` (1/s) with psi adapted.
    bounds : tuple of float
        ``P_i``, the value ``psi_i beta_i`` is expected to reach.
    betas : tuple of float
        Mean ``beta_i`` (with the kind's bound term) along the nominal run.
    error_target : float
        ``e*``, the tracking error the speeds are chosen for.
    reasons : tuple of str
        One line per choice.
    checks : dict
        ``rest_eigenvalue`` (largest real part, psi at 0 and adapted) and
        ``run`` (the short run's outcome).
    seconds : float
        Wall time of the rule, plant to checked design.
    reference : control.NonlinearIOSystem
        The reference the design was checked on: the user's, started by
        the onset `suggest` describes (``onset=None``: the user's
        unchanged). Track this one: after the onset (``5 m T``, `suggest`)
        it is the user's to within 1e-3 of the amplitude.
    """

    design: object
    hidden_gains: tuple
    signs: tuple
    speeds: tuple
    bounds: tuple
    betas: tuple
    error_target: float
    reasons: tuple
    checks: dict = field(default_factory=dict)
    seconds: float = 0.0
    reference: object = None

    def closed_loop(self, plant, reference=None, **kwargs):
        """`avscctl.closed_loop` of the design on `plant` and `reference`
        (default: the suggested `reference`, the user's with its onset)."""
        from .loop import closed_loop
        if reference is None:
            reference = self.reference
        elif self.reference is not None and reference is not self.reference:
            warnings.warn(
                "the design was checked on SuggestedDesign.reference (the "
                "reference started at the plant's rest); a reference whose "
                "derivatives do not match the plant at t = 0 kicks the "
                "ladder and may leave the design's envelope: call "
                "closed_loop(plant) to use the suggested one", stacklevel=2)
        return closed_loop(plant, self.design, reference, **kwargs)


def hidden_gains(plant: PureFeedbackPlant, states, inputs) -> np.ndarray:
    """``g_i = df_i/dx_{i+1}`` (``df_n/du`` for the last) at many points.

    Exact: the plant's law traced into CasADi and differentiated; central
    differences of ``plant.dynamics`` (relative step 1e-6) when the law
    does not trace.

    Parameters
    ----------
    plant : PureFeedbackPlant
    states : array_like, shape (N, n)
    inputs : array_like, shape (N,)

    Returns
    -------
    ndarray, shape (N, n)
    """
    X = np.atleast_2d(np.asarray(states, dtype=float))
    U = np.asarray(inputs, dtype=float).reshape(-1)
    n = plant.order
    try:
        jac = _traced_jacobian(plant)
        J = np.array(jac(X.T, U[None, :]))          # (n, (n + 1) N)
        J = J.reshape(n, X.shape[0], n + 1)  # per point
        return np.stack([J[i, :, i + 1] for i in range(n)], axis=1)
    except Exception:                                  # noqa: BLE001
        # a law that does not trace: differences of the numeric dynamics
        return _difference_gains(plant, X, U)


def _traced_jacobian(plant):
    import casadi as ca
    n = plant.order
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", 1)
    _, dx = plant.trace(ca.SX(0.0), x, u, dict(plant.params))
    J = ca.jacobian(dx, ca.vertcat(x, u))
    return _mapped(ca.Function("g", [x, u], [J]))


def _mapped(f):
    # evaluate f at the columns of X and U, results side by side
    def run(X, U):
        return f.map(X.shape[1])(X, U)
    return run


def _difference_gains(plant, X, U):
    n = plant.order
    out = np.empty((X.shape[0], n))
    for k, (x, u) in enumerate(zip(X, U)):
        for i in range(n):
            if i < n - 1:
                h = 1e-6 * max(1.0, abs(x[i + 1]))
                xp, xm = x.copy(), x.copy()
                xp[i + 1] += h
                xm[i + 1] -= h
                out[k, i] = (plant.dynamics(0, xp, [u])[i]
                             - plant.dynamics(0, xm, [u])[i]) / (2 * h)
            else:
                h = 1e-6 * max(1.0, abs(u))
                out[k, i] = (plant.dynamics(0, x, [u + h])[i]
                             - plant.dynamics(0, x, [u - h])[i]) / (2 * h)
    return out


def _reference_samples(reference, horizon):
    # y_d and its derivatives over the horizon: rows yd[0], yd[1], ..
    if getattr(reference, "ninputs", None) != 0 or reference.nstates:
        raise TypeError("reference must be a source without inputs or "
                        "states (avscctl.reference.sinusoid, smooth_ramp, "
                        f"from_functions), got {reference!r}")
    labels = list(reference.output_labels)
    if "yd[1]" not in labels:
        raise ValueError("reference must give yd[1] (order >= 1): step 1's "
                         "network reads y_d'")
    t = np.linspace(0.0, horizon, 801)
    Y = np.column_stack([reference.output(tk, [], []) for tk in t])
    return t, Y


@dataclass(frozen=True)
class _Onset:
    """``y_s = y_0 + (y_d - y_0) s(t)``, ``s = 1 - e^{-t/T} sum_{j<m}
    (t/T)^j / j!`` (m equal lags' step response): ``s(0) = 0`` and its
    derivatives 1..m-1 vanish at 0, so every derivative of ``y_s`` up to
    the m-th starts at zero (``y_s(0) = y_0``)."""

    inner: object          # the reference's derivatives, or a callable
    start: float
    time_constant: float
    stages: int
    offset: float = 0.0
    decay: float = 0.0

    def _inner(self, t, order, m):
        if hasattr(self.inner, "values"):
            return self.inner.values(t, order, m)
        return list(self.inner(t, order))

    def values(self, t, order, m):
        T, n = self.time_constant, self.stages
        tau = t / T
        ex = m.exp(-tau)
        # s^(j) = -T^-j e^-tau q_j(tau), q_0 = sum_{j<n} tau^j/j!,
        # q_(j+1) = q_j' - q_j
        q = np.polynomial.Polynomial([1.0 / math.factorial(j)
                                      for j in range(n)])
        s = []
        for j in range(order + 1):
            val = sum(c * tau ** p for p, c in enumerate(q.coef))
            s.append((1 - ex * val) if j == 0 else -ex * val / T ** j)
            q = q.deriv() - q
        y = self._inner(t, order, m)
        d = [y[0] - self.start] + list(y[1:order + 1])
        out = []
        for k in range(order + 1):
            out.append(sum(math.comb(k, j) * d[k - j] * s[j]
                           for j in range(k + 1)))
        out[0] = out[0] + self.start
        if self.offset:
            c, a = self.offset, self.decay
            ea = m.exp(-a * t)
            out = [o - c * (-a) ** k * ea for k, o in enumerate(out)]
        return out


def _onset_reference(reference, start, time_constant, stages, offset=0.0,
                     decay=0.0):
    """`reference` started at `start` with all derivatives up to the
    `stages`-th at zero (`_Onset`); the same outputs and order."""
    from .reference import _source
    key = getattr(reference, "law_key", None)
    order = len(reference.output_labels) - 1
    if isinstance(key, tuple) and len(key) == 3 and key[0] == "reference" \
            and hasattr(key[1], "values"):
        inner = key[1]
    else:
        def inner(t, order, _ref=reference):
            return np.asarray(_ref.output(float(t), [], []), dtype=float)
    return _source(_Onset(inner, float(start), float(time_constant),
                          int(stages), float(offset), float(decay)), order,
                   reference.name)


def onset_reference(reference, start, time_constant, stages, offset=0.0,
                    decay=0.0):
    """`reference` started at `start`, its first `stages` derivatives at
    zero: ``y_s = y_0 + (y_d - y_0) s(t)`` with ``s`` the step response of
    `stages` equal lags of `time_constant`, less ``offset e^{-decay t}``
    (the start `suggest` gives a loop with integral action).

    Parameters
    ----------
    reference : control.NonlinearIOSystem
        A source of ``yd[0] .. yd[r]`` (`avscctl.reference`).
    start : float
    time_constant : float
    stages : int
    offset, decay : float

    Returns
    -------
    LawSystem
        The same outputs as `reference`.
    """
    return _onset_reference(reference, start, time_constant, stages,
                            offset, decay)


def onset_of(reference):
    """The parameters of a reference from `onset_reference` (a dict of its
    keywords but `reference`), or None for any other reference."""
    key = getattr(reference, "law_key", None)
    onset = key[1] if isinstance(key, tuple) and len(key) == 3 else None
    if not isinstance(onset, _Onset):
        return None
    return {"start": onset.start, "time_constant": onset.time_constant,
            "stages": onset.stages, "offset": onset.offset,
            "decay": onset.decay}


def _lump_of_step_1(plant, yd, yd_dot, x0):
    # L_1 = max |f_1(y_d, x_2 = x0_2) - y_d'|: what step 1 must cancel
    rows = np.tile(np.asarray(x0, dtype=float), (yd.size, 1))
    rows[:, 0] = yd
    f1 = np.array([plant.dynamics(0, x, [0.0])[0] for x in rows])
    return float(np.max(np.abs(f1 - yd_dot)))


def _nodes_per_axis(dim):
    # about _MAX_NODES nodes, 2..5 per axis
    return int(min(5, max(2, np.floor(_MAX_NODES ** (1.0 / dim) + 1e-9))))


def _placeholder_networks(nn_inputs, scales):
    # the structure (node counts) for the nominal run; the boxes are
    # replaced from that run
    nets = []
    for names in nn_inputs:
        # the integral axis one centre; where 2 per axis would already
        # exceed _MAX_NODES (backstepping step i reads 2i signals: 1024
        # nodes at step 5 of the fifth-order chain, whose nominal run then
        # took minutes), the psi axes one centre too: psi enters Z_i only
        # as an argument of alpha_(i-1)', slow next to the states
        free = [s for s in names if s != "e"]
        if 2 ** len(free) > _MAX_NODES:
            free = [s for s in free if not s.startswith("psi[")]
        per = _nodes_per_axis(len(free))
        nodes = [per if s in free else 1 for s in names]
        lo = [-scales.get(s, 1.0) for s in names]
        hi = [scales.get(s, 1.0) for s in names]
        width = [_WIDTH_RATIO * (h - lo_) / max(k - 1, 1)
                 for lo_, h, k in zip(lo, hi, nodes)]
        nets.append(RBFNetwork.grid(lo, hi, nodes, width))
    return nets


def _simulate(loop, T, X0, **kwargs):
    # compiled (CVODES) only, so that a run that stalls fails in seconds
    # (the Python path's retry of a stalled CVODES run spends a budget of
    # 5e4 evaluations: 80 s on the fifth-order chain); the Python path
    # only for a loop that does not trace
    from .simulation import simulate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return simulate(loop, T, X0=X0, ignore_errors=True,
                            backend="casadi", **kwargs)
        except (ValueError, TypeError, NotImplementedError):
            return simulate(loop, T, X0=X0, ignore_errors=True, **kwargs)


def _signal(resp, loop, name):
    return np.asarray(resp.outputs[loop.output_index[name]], dtype=float)


def _step_beta(kind, net, resp, loop, i, names, psi_star, epsilon, form):
    # mean beta_i along the nominal run, psi inputs at their expected values
    Z = np.column_stack([
        np.full(resp.time.size, psi_star[int(s[4:-1])]) if s.startswith("psi[")
        else _signal(resp, loop, s) for s in names])
    beta = net.beta(Z, epsilon, form)
    # the kind's own bound term (methods.md 4.2, 4.3), on the run's signals
    strategy = kind_named(kind)
    u = [_signal(resp, loop, s) for s in strategy.law_inputs(i)]
    beta = strategy.bound_term(i)(beta, u, epsilon, NUMPY)
    return float(np.mean(beta))


def _final_network(net, names, psi_star, amplitude):
    # the nominal run's grid, psi axes on [0, 2 psi*], e one centre at 0
    axes = net.axes()
    width = np.broadcast_to(net.width, (net.n_inputs,)).astype(float)
    lo, hi, nodes, w = [], [], [], []
    for d, s in enumerate(names):
        a = axes[d]
        if s.startswith("psi["):
            top = 2 * psi_star[int(s[4:-1])]
            # one centre: at psi*, the middle of [0, 2 psi*]
            lo.append(0.0 if a.size > 1 else top / 2)
            hi.append(top if a.size > 1 else top / 2)
            nodes.append(a.size)
            w.append(_WIDTH_RATIO * top / max(a.size - 1, 1))
        elif s == "e":
            lo.append(0.0)
            hi.append(0.0)
            nodes.append(1)
            w.append(amplitude)
        else:
            lo.append(float(a[0]))
            hi.append(float(a[-1]))
            nodes.append(a.size)
            w.append(float(width[d]))
    return RBFNetwork.grid(lo, hi, nodes, w)


def _build(kind, networks, k, gamma, sigma, delta, tau, signs, integral_gain,
           nn_inputs, epsilon, beta_form, psi0=0.0):
    kwargs = dict(k=list(k), gamma=list(gamma), sigma=list(sigma),
                  delta=list(delta), nn_inputs=nn_inputs, signs=signs,
                  integral_gain=integral_gain, epsilon=epsilon,
                  beta_form=beta_form, psi0=psi0)
    if kind_named(kind).filtered:
        kwargs["tau"] = list(tau) if len(tau) else 1.0
    return avsc_design(kind, networks, **kwargs)


def _plant_rest_input(plant, x0):
    """``u*`` with ``f(x0, u*) = 0`` if `x0` is a rest of the plant (each
    ``|x_i'|`` below 1e-4 of the state's scale), else None."""
    from scipy.optimize import brentq, fsolve
    x0 = np.asarray(x0, dtype=float)
    scale = 1e-4 * max(1.0, float(np.max(np.abs(x0))))

    def last(u):
        return float(plant.dynamics(0.0, x0, [u])[-1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = float(fsolve(lambda v: [last(v[0])], [0.0], xtol=1e-12)[0])
        for lo, hi in ((-1.0, 1.0), (-1e3, 1e3)):
            if abs(last(u)) <= scale:
                break
            try:
                u = brentq(last, lo, hi, xtol=1e-14)
            except (ValueError, RuntimeError):
                pass
    dx = np.asarray(plant.dynamics(0.0, x0, [u]), dtype=float)
    return u if np.all(np.isfinite(dx)) and np.max(np.abs(dx)) <= scale \
        else None


def _feedback_rest(x0, u_rest, k, signs):
    """``z_i`` of feedback alone (``alpha_i = -s_i k_i z_i``) at the plant's
    rest ``(x0, u*)``: ``alpha_i = x*_(i+1) - z_(i+1)``, from the last step
    back. Returns ``(z, alpha)``."""
    nexts = list(np.asarray(x0, dtype=float)[1:]) + [float(u_rest)]
    n = len(k)
    z, alpha = np.zeros(n), np.zeros(n)
    nxt = 0.0
    for i in reversed(range(n)):
        alpha[i] = nexts[i] - nxt
        z[i] = -signs[i] * alpha[i] / k[i]
        nxt = z[i]
    return z, alpha


def _feedback_rest_z1(x0, u_rest, k, signs):
    return float(_feedback_rest(x0, u_rest, k, signs)[0][0])


def _integral_gain_at_rest(x0, u_rest, z1, g, share=0.1):
    """The largest ``k_I`` with ``k_I^i |z_1| / (g_1 .. g_i) <= share
    |x*_(i+1)|`` for every step whose rest value ``x*_(i+1)`` (``u*``) is
    not 0. The integrator, started at 0, takes the rest's ``z_1`` over at
    the rate k_I (`_Onset`'s ``z_1 e^{-k_I t}``): ``e`` and ``y_d'``, inputs
    of step 1's network, move by ``z_1`` in about ``1 / k_I`` and the chain
    follows; x_(i+1) moves by about ``k_I^i |z_1| / (g_1 .. g_i)``."""
    nexts = list(np.asarray(x0, dtype=float)[1:]) + [float(u_rest)]
    out = np.inf
    if not z1 > 0:
        return out
    for i, v in enumerate(nexts):
        if abs(v) > 0:
            out = min(out, (share * abs(v) * float(np.prod(g[:i + 1])) / z1)
                      ** (1.0 / (i + 1)))
    return out


def _setpoint_with_rate():
    """A reference with inputs ``r, r1`` and outputs ``yd[0] = r``,
    ``yd[1] = r1``: the start of `_Onset` with integral action has
    ``y_d'(0) = k_I z_1 != 0``, which step 1's network reads."""
    from .law import LawSystem

    def law(t, x, u, p, m):
        return [u[0], u[1]], []
    return LawSystem(law, inputs=["r", "r1"], outputs=["yd[0]", "yd[1]"],
                     name="ref", feedthrough=True,
                     key=("rules-setpoint-with-rate",))


def _rest_guess(loop, x0, psi, omega=None, integral=None):
    """A guess of the loop's rest for `operating_point`: the plant at `x0`,
    psi at `psi`, each DSC filter at `omega` (default the rest value of
    the state it feeds, ``x0_(i+1)``; `initial_state`'s ``alpha_i(0)``
    with a setpoint input of 0 is far off), the integrator at `integral`,
    other controller states at 0."""
    X = np.zeros(loop.nstates)
    for j, v in enumerate(np.asarray(x0, dtype=float)):
        X[loop.state_index[f"plant_x[{j}]"]] = v
    for i, p in enumerate(psi):
        X[loop.state_index[f"step{i + 1}_psi[{i}]"]] = p
    for i in range(len(psi) - 1):
        label = f"filter{i + 1}_omega[{i}]"
        if label in loop.state_index:
            X[loop.state_index[label]] = (float(np.asarray(x0)[i + 1])
                                          if omega is None else omega[i])
    if integral is not None and "step1_int_e" in loop.state_index:
        X[loop.state_index["step1_int_e"]] = integral
    return X


def _rest_start(plant, design, x0, u_rest, psi_guess):
    """The loop at rest with its plant pinned at its rest ``x0`` (input
    ``u*``): ``(z_1, psi, found)`` there. A plant that rests with
    ``x_(i+1) != 0`` (the tanks' levels, the levitation current) rests
    with ``z_i != 0``; a reference started at ``x0[0] - z_1`` with psi
    starting at these psi starts the loop at this rest instead of kicking
    it. Unknowns: the controller's states and the setpoint; equations:
    their derivatives and ``x_n' = 0`` (the other plant derivatives vanish
    at ``x0`` whatever the controller does). Guesses: psi at `psi_guess`
    (at 0, where nu is flat in psi, the root finders do not move), the
    filters at the rest of feedback alone (`_feedback_rest`) or at
    ``x0_(i+1)``."""
    from scipy.optimize import root
    from .loop import closed_loop
    n = design.order
    k = [s.k for s in design.steps]
    z, alpha = _feedback_rest(x0, u_rest, k, design.signs or (1,) * n)
    kI = design.integral_gain
    loop = closed_loop(plant, design, _setpoint_with_rate(), envelope=False)
    ev = Evaluation(loop)
    r0 = float(x0[0]) - z[0]

    def inputs(r):
        # y_d'(0) of the start: k_I z_1 with integral action, else 0
        return [r, 0.0 if kI is None else kI * (float(x0[0]) - r)]
    guesses = [_rest_guess(loop, x0, psi_guess, omega=omega)
               for omega in (alpha[:-1], None)]
    X = guesses[0]
    plant_idx = [loop.state_index[f"plant_x[{j}]"] for j in range(n)]
    psi_index = [loop.state_index[f"step{i + 1}_psi[{i}]"] for i in range(n)]
    # with integral action the integrator is pinned at 0 (where
    # initial_state starts it) and e = z_1: the start, not a rest, of a
    # loop whose reference then decays by z_1 e^{-k_I t} (`_Onset`)
    pinned = plant_idx + [loop.state_index[s] for s in ("step1_int_e",)
                          if s in loop.state_index]
    ctrl = [j for j in range(loop.nstates) if j not in pinned]
    rows = ctrl + [plant_idx[-1]]

    def residual(v):
        Xv = X.copy()
        Xv[ctrl] = v[:-1]
        return ev.derivative(0.0, Xv, inputs(v[-1]))[rows]
    # psi's rest for the feedback-alone z: psi' = gamma (|z| beta - sigma
    # psi) at psi = 0 gives |z| beta
    zero = _rest_guess(loop, x0, np.zeros(n), omega=alpha[:-1])
    dpsi = ev.derivative(0.0, zero, inputs(r0))[psi_index]
    psi_fb = np.maximum(dpsi / np.array([s.gamma * s.sigma
                                         for s in design.steps]), 0.0)
    guesses.insert(0, _rest_guess(loop, x0, psi_fb, omega=alpha[:-1]))
    scale = max(1.0, float(np.max(np.abs(x0))))
    best = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for guess in guesses:
            v0 = np.append(guess[ctrl], r0)
            for method in ("hybr", "lm"):
                try:
                    sol = root(residual, v0, method=method, tol=1e-12)
                    res = float(np.max(np.abs(residual(sol.x))))
                except Exception:                      # noqa: BLE001
                    continue
                if np.isfinite(res) and (best is None or res < best[1]):
                    best = (sol.x, res)
            if best is not None and best[1] <= 1e-9 * scale:
                break
    if (best is None or best[1] > 1e-7 * scale) and kI is not None:
        return 0.0, np.zeros(n), False
    if best is None or best[1] > 1e-7 * scale:
        # the whole loop's rest at the setpoint r0 (the plant free)
        from .analysis import operating_point
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                Xr = np.asarray(operating_point(loop, guesses[1], inputs(r0))
                                .states, dtype=float)
        except Exception:                              # noqa: BLE001
            return 0.0, np.zeros(n), False
        r = r0
    else:
        Xr = X.copy()
        Xr[ctrl] = best[0][:-1]
        r = float(best[0][-1])
    z1 = float(ev.outputs(0.0, Xr, inputs(r))[loop.output_index["z[0]"]])
    psi = Xr[psi_index]
    if np.any(psi < -1e-12):
        return 0.0, np.zeros(n), False
    return z1, np.maximum(psi, 0.0), True


def _rest_check(plant, design, yd0, x0, psi_star):
    """The loop at rest (setpoint ``y_d(0)``), linearised: its equilibrium
    solved from a guess with psi at `psi_star`, and, where that rest has
    ``z = 0`` (so that a frozen psi leaves it an equilibrium), the same
    point with psi frozen at `psi_star`: nu's gain ``(psi beta)^2 / delta``
    in full. Each: (largest real part, that eigenvalue, the state that
    dominates its mode)."""
    from .analysis import linearize, operating_point
    from .loop import closed_loop
    from .reference import setpoint
    loop = closed_loop(plant, design, setpoint(order=1), envelope=False)
    guess = np.array(x0, dtype=float)
    guess[0] = yd0
    X = _rest_guess(loop, guess, psi_star)
    psi_index = [loop.state_index[f"step{i + 1}_psi[{i}]"]
                 for i in range(len(psi_star))]
    try:
        X = np.asarray(operating_point(loop, X, [yd0]).states, dtype=float)
    except Exception:                                  # noqa: BLE001
        pass   # no equilibrium found nearby: linearise at the guess
    points = {"rest": X}
    z = [loop.output_index[f"z[{i}]"] for i in range(len(psi_star))]
    if np.max(np.abs(outputs(loop, 0.0, X, [yd0])[z])) < 1e-9:
        frozen = X.copy()
        frozen[psi_index] = psi_star
        points["rest, psi adapted"] = frozen
    out = {}
    for label, point in points.items():
        lin = linearize(loop, (point, [yd0]))
        ev, vec = np.linalg.eig(lin.A)
        j = int(np.argmax(ev.real))
        worst = loop.state_labels[int(np.argmax(np.abs(vec[:, j])))]
        out[label] = (float(ev.real[j]), complex(ev[j]), worst)
    return out


def suggest(plant: PureFeedbackPlant, reference: ct.NonlinearIOSystem,
            kind: str = "dsc", *, integral: bool = False,
            x0=None, horizon: float = 10.0, error_fraction: float = 0.02,
            ratio: float | None = None, share: float = 1.0,
            adaptation_time: float = 0.5, filter_factor: float = 5.0,
            integral_gain: float | None = None, epsilon: float = 0.01,
            beta_form: str = "sum", check: bool = True,
            check_horizon: float | None = None,
            onset="auto") -> SuggestedDesign:
    """A checked AVSC design for `plant` and `reference`, with its reasons.

    Parameters
    ----------
    plant : PureFeedbackPlant
        From `avscctl.plants.pure_feedback` (or a factory built on it).
    reference : control.NonlinearIOSystem
        A source of ``yd[0], yd[1], ..`` without inputs
        (`avscctl.reference.sinusoid`), of the order the kind needs.
    kind : {"decoupled", "coupled", "dsc"}
    integral : bool
        Integral action ``z_1 = e + k_I int e`` (methods.md 4.4).
    x0 : array_like, shape (n,), optional
        Initial plant state of the nominal and check runs; default zeros.
    horizon : float
        Nominal run (s): the region of the hidden gains and the grids.
    error_fraction : float
        ``e* = error_fraction * amplitude`` of the reference: step 1's
        speed is chosen for it.
    ratio : float, optional
        ``Lambda_{i+1} / Lambda_i`` (> 1); default ``min(4, (F /
        Lambda_1)^(1 / (n - 1)))``: the fastest loop at most F = 1e4 1/s
        for DSC (the fifth-order chain at ratio 4, 2.6e4 1/s, ran out of
        solver steps), 6.5e3 for decoupled and coupled (their unfiltered
        chain at 1e4 stalled CVODES on the fifth-order chain).
    share : float
        ``rho``: the smooth term's gain at rest over the feedback's, once
        psi has adapted (> 0).
    adaptation_time : float
        ``T_a`` (s): psi settles in about this time.
    filter_factor : float
        DSC filters this many times faster than the step they feed.
    integral_gain : float, optional
        ``k_I``; default ``min(1, Lambda_1 / ratio)``.
    epsilon : float
        ``beta``'s design constant.
    beta_form : {"sum", "norm"}
    check : bool
        Run the checks (stability at rest, a run of the whole design).
    check_horizon : float, optional
        Length of the check run (s); default `horizon`: an escape later
        than a short run (a finite escape of the plant, psi drifting out)
        is refused too, at about a tenth of a second more.
    onset : "auto", float or None
        How the suggested reference starts. A reference whose derivatives
        do not match the plant at rest at t = 0 (``y_d'(0) = 0.5`` with
        the plant still) kicks a fast ladder: the input peaks at the
        product of the speeds times the mismatch (9e3 against 1.4 needed
        on the flexible joint). The rule therefore tracks ``y_s = y_0 +
        (y_d - y_0) s(t)``, ``s`` the step response of ``m = max(n, 2)``
        equal lags of time constant ``T`` (`_Onset`): ``y_s(0) = y_0``
        (the rest output of the loop, `x0`'s output when it rests
        without offset) and its first m derivatives zero at t = 0, equal
        to ``y_d`` (and its derivatives) within 1e-3 of the amplitude after
        ``5 m T`` (2e-4 for m = 4).
        ``"auto"``: ``T = 1 / (m w)``, ``w = max|y_d'| / amplitude`` (the
        onset takes about one radian of the reference); a float: the onset's
        duration ``m T`` in seconds; None: the user's reference unchanged.
        The suggested reference is `SuggestedDesign.reference`.

    Returns
    -------
    SuggestedDesign

    Raises
    ------
    TypeError
        If `plant` is not a `PureFeedbackPlant` or `reference` has inputs.
    ValueError
        If `kind` is unknown, or a hidden gain changes sign over the region.
    DesignCheckError
        If a check fails: its message names the check, the step and why.
    """
    start = time.perf_counter()
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if not isinstance(plant, PureFeedbackPlant):
        raise TypeError("plant must be a PureFeedbackPlant (avscctl.plants."
                        f"pure_feedback), got {type(plant).__name__}: the rule"
                        " reads g_i = df_i/dx_(i+1) from its equations")
    horizon = _checks.positive("horizon", horizon)
    error_fraction = _checks.positive("error_fraction", error_fraction)
    share = _checks.positive("share", share)
    adaptation_time = _checks.positive("adaptation_time", adaptation_time)
    filter_factor = _checks.positive("filter_factor", filter_factor)
    n = plant.order
    x0 = np.zeros(n) if x0 is None else _checks.vector(
        "x0", x0, length=n, broadcast=False)
    t, Yd = _reference_samples(reference, horizon)
    yd, yd_dot = Yd[0], Yd[1]
    amplitude = float((yd.max() - yd.min()) / 2) or max(abs(yd[0]), 1.0)
    e_star = error_fraction * amplitude
    reasons = []
    stages = max(n, 2)
    if onset is None or onset is False:
        onset_T = None
    elif isinstance(onset, str):
        if onset != "auto":
            raise ValueError(f"onset must be 'auto', a duration (s) or None,"
                             f" got {onset!r}")
        rate = max(float(np.max(np.abs(yd_dot))) / amplitude, 1e-6)
        onset_T = 1.0 / (stages * rate)
    else:
        onset_T = _checks.positive("onset", onset) / stages

    def started(z1=0.0, kI=None):
        # the user's reference, or its onset from the rest output x0[0]
        # minus z_1 (z_1 the loop's rest value): without integral action
        # from x0[0] - z_1; with it minus z_1 e^{-k_I t}, so that
        # z_1 = e + k_I int e starts, and stays, at its rest value
        if onset_T is None:
            return reference
        if kI is None:
            return _onset_reference(reference, float(x0[0]) - z1, onset_T,
                                    stages)
        return _onset_reference(reference, float(x0[0]), onset_T, stages,
                                offset=z1, decay=kI)
    ref = started()

    # 1. hidden gains on the region the reference asks for
    region = np.tile(x0, (41, 1))
    region[:, 0] = np.linspace(yd.min(), yd.max(), 41)
    g_region = hidden_gains(plant, region, np.zeros(41))

    # 2. loop speeds: step 1's from the error asked for, then the ladder
    g_abs = np.median(np.abs(g_region), axis=0)
    signs = _signs_of(g_region, "the region around the reference")
    u_rest = _plant_rest_input(plant, x0)
    lump = _lump_of_step_1(plant, yd, yd_dot, x0)
    first = 2.0 * max(lump, 1e-3 * amplitude) / e_star
    given_ratio = ratio

    fastest = _FASTEST if kind_named(kind).filtered else \
        _FASTEST_BACKSTEPPING

    def ladder(lam):
        r = given_ratio if given_ratio is not None else \
            min(4.0, (fastest / lam) ** (1.0 / max(n - 1, 1)))
        return _checks.positive("ratio", r)
    ratio = ladder(first)
    if not ratio > 1:
        raise ValueError(f"ratio must be > 1 (each step faster than the one "
                         f"before), got {ratio:g} (the default is below 1 "
                         f"when Lambda_1 = {first:.3g} 1/s is above "
                         f"{fastest:g}: ask for a larger error_fraction)")
    reasons.append(f"Lambda_1 = 2 L_1 / e* = 2 x {lump:.3g} / {e_star:.3g} "
                   f"= {first:.4g} 1/s")

    def rest_z1(lam):
        # z_1 = e at the plant's rest under feedback alone, k_i = Lambda_i /
        # ((1 + share) g_i): the offset the rest's x_(i+1) != 0 leaves
        sp = lam * ladder(lam) ** np.arange(n)
        return _feedback_rest_z1(x0, u_rest, sp / ((1 + share) * g_abs),
                                 signs)
    if u_rest is not None and not integral:
        # without integral action the rest's offsets stay in e: raise the
        # speeds until |e| at rest <= e*/2 (it falls like a product of
        # the k_i)
        lam, e_rest = first, abs(rest_z1(first))
        while e_rest > e_star / 2 and ladder(lam * 1.1) > 1.05 \
                and lam < 1e3 * first:
            lam *= 1.1
            e_rest = abs(rest_z1(lam))
        if lam > first:
            reasons.append(f"Lambda_1 raised to {lam:.4g} 1/s: |e| at rest "
                           f"(feedback alone) {e_rest:.3g} <= e*/2 (it was "
                           f"{abs(rest_z1(first)):.3g})")
        first = lam
        ratio = ladder(first)
    speeds = first * ratio ** np.arange(n)
    reasons.append(f"Lambda_(i+1) = {ratio:.3g} Lambda_i: "
                   + ", ".join(f"{s:.4g}" for s in speeds) + " 1/s")

    nn_inputs = default_nn_inputs(kind, n, integral)
    scale = max(1.0, float(np.max(np.abs(yd))) * 1.5)
    scales = {"yd[1]": max(1e-3, float(np.max(np.abs(yd_dot)))) * 1.5}
    kI = None
    if integral:
        kI = integral_gain
        if kI is None:
            kI = min(1.0, speeds[0] / ratio)
            if u_rest is not None:
                kI_rest = _integral_gain_at_rest(
                    x0, u_rest, abs(rest_z1(first)), g_abs)
                if kI_rest < kI:
                    kI = kI_rest
                    reasons.append(
                        f"k_I = {kI:.3g}: the integrator takes the rest's "
                        f"z_1 = {rest_z1(first):.3g} over at the rate k_I; "
                        f"x_(i+1) then moves by about k_I^i |z_1| / (g_1 .. "
                        f"g_i), kept <= 10 % of its rest value")
        kI = _checks.positive("integral_gain", kI)
    tau = 1.0 / (filter_factor * speeds[1:])

    # 3. the nominal run: feedback alone at the full speeds (psi frozen)
    nominal = _build(kind, _placeholder_networks(nn_inputs, {
        **{f"x[{j}]": scale for j in range(n)}, **scales}),
        speeds / g_abs, [1e-9] * n, [1.0] * n, [1.0] * n, tau, signs, kI,
        nn_inputs, epsilon, beta_form)
    from .loop import closed_loop, initial_state
    # a plant resting with x_(i+1) != 0 rests with z_i != 0: the nominal
    # run's reference starts at that rest's output, so that the run starts
    # at the loop's rest instead of kicking it with z_i(0) = x_(i+1)(0)
    if u_rest is not None and onset_T is not None:
        ref = started(_feedback_rest_z1(x0, u_rest, speeds / g_abs, signs),
                      kI)
    nloop = closed_loop(plant, nominal, ref, envelope=False)
    T = np.linspace(0.0, horizon, int(50 * horizon) + 1)
    nresp = _simulate(nloop, T, initial_state(nloop, x0), bound=1e6)
    if not nresp.success or not np.all(np.isfinite(nresp.outputs)):
        raise DesignCheckError(
            f"nominal run (feedback k_i = Lambda_i / |g_i| alone, speeds "
            f"{np.round(speeds, 3).tolist()} 1/s) failed: {nresp.message}; "
            f"the plant may leave the region where it is pure-feedback, or "
            f"need slower speeds (a larger error_fraction)")
    Xn = np.column_stack([_signal(nresp, nloop, f"x[{j}]") for j in range(n)])
    un = _signal(nresp, nloop, "u")
    g_run = hidden_gains(plant, Xn, un)
    g_all = np.vstack([g_region, g_run])
    signs = _signs_of(g_all, "the nominal run")
    g_lo, g_hi = np.min(np.abs(g_all), axis=0), np.max(np.abs(g_all), axis=0)
    # the geometric middle of the range: the speed is off by at most
    # sqrt(g_max / g_min) either way
    g_mid = np.sqrt(g_lo * g_hi)
    k = speeds / ((1 + share) * g_mid)
    reasons.append("k_i = Lambda_i / ((1 + share) sqrt(g_min g_max)): g in "
                   + ", ".join(f"[{a:.3g}, {b:.3g}]"
                               for a, b in zip(g_lo, g_hi)))

    # 4. the bound psi beta must reach: twice the largest x_(i+1) (u)
    # (the whole run, start-up included: taken from the steady part only,
    # delta is so small that psi's start-up overshoot, times the DSC
    # filter-derivative term, makes nu's gain 1e4 times share k_i and the
    # loop too stiff to integrate; docs/design_rule.md)
    nexts = np.column_stack([Xn[:, 1:], un[:, None]])
    P = 2.0 * np.maximum(np.max(np.abs(nexts), axis=0), 1e-3)
    base = suggest_networks(nresp, nloop, margin=_MARGIN)
    networks: list = []
    beta_list: list[float] = []
    psi_list: list[float] = []
    for i in range(n):
        net = _final_network(base[i], nn_inputs[i], psi_list, amplitude)
        b = _step_beta(kind, net, nresp, nloop, i, nn_inputs[i], psi_list,
                       epsilon, beta_form)
        networks.append(net)
        beta_list.append(b)
        psi_list.append(P[i] / b)
    betas, psi_star = np.array(beta_list), np.array(psi_list)
    delta = P ** 2 / (share * k)
    sigma = betas ** 2 / (share * k)
    gamma = 1.0 / (4.0 * sigma * adaptation_time)
    reasons.append("delta_i = P_i^2 / (share k_i), P_i = 2 max|x_(i+1)| = "
                   + ", ".join(f"{p:.3g}" for p in P)
                   + ": nu's gain at rest (psi beta)^2 / delta = share k_i")
    reasons.append("sigma_i = beta_i^2 / (share k_i), beta_i = "
                   + ", ".join(f"{b:.3g}" for b in betas)
                   + ": psi's equilibrium |z| beta / sigma stays near "
                   "P_i / beta_i")
    reasons.append(f"gamma_i = 1 / (4 sigma_i T_a), T_a = "
                   f"{adaptation_time:g} s: psi settles in about T_a")
    if kind_named(kind).filtered:
        reasons.append(f"tau_i = 1 / ({filter_factor:g} Lambda_(i+1))")
    if kI is not None:
        reasons.append(f"k_I = {kI:.3g} (min(1, Lambda_1 / ratio, the "
                       f"rest's bound))")
    design = _build(kind, networks, k, gamma, sigma, delta, tau, signs, kI,
                    nn_inputs, epsilon, beta_form)
    y_start = float(x0[0])
    if u_rest is not None and onset_T is not None:
        # start the loop at its rest: psi_i(0) at the rest's psi, the
        # reference at the rest's output minus z_1 (z_1 != 0 where the
        # plant rests with x_(i+1) != 0)
        z1_rest, psi_rest, found = _rest_start(plant, design, x0, u_rest,
                                               psi_star)
        if not found:
            # the rest of feedback alone (psi = 0), exact for psi(0) = 0:
            # psi then adapts from there without a kick
            # (with integral action too: the integrator, starting at 0,
            # then takes z_1 over at the rate k_I)
            z1_rest = _feedback_rest_z1(x0, u_rest, k, signs)
        y_start = float(x0[0]) - z1_rest
        ref = started(z1_rest, kI)
        if found:
            design = _build(kind, networks, k, gamma, sigma, delta, tau,
                            signs, kI, nn_inputs, epsilon, beta_form,
                            psi0=list(psi_rest))
            if np.any(psi_rest > 0):
                reasons.append("psi_i(0) = psi at the loop's rest = "
                               + ", ".join(f"{p:.3g}" for p in psi_rest))
    if onset_T is not None:
        reasons.append(f"reference started from {y_start:.4g} (the loop's "
                       f"rest output {float(x0[0]):.4g} minus z_1 there) by "
                       f"{stages} lags of T = {onset_T:.3g} s: its first "
                       f"{stages} derivatives start at zero")
    out = SuggestedDesign(
        design=design, hidden_gains=tuple(zip(g_lo.tolist(), g_hi.tolist())),
        signs=signs, speeds=tuple(speeds.tolist()), bounds=tuple(P.tolist()),
        betas=tuple(betas.tolist()), error_target=e_star,
        reasons=tuple(reasons), reference=ref)
    if check:
        out.checks.update(_checks_of(
            plant, design, ref, x0, yd[0], psi_star, horizon if
            check_horizon is None else _checks.positive("check_horizon",
                                                        check_horizon)))
    return dataclasses.replace(out, seconds=time.perf_counter() - start)


def _signs_of(g, where):
    s = np.sign(g)
    for i in range(g.shape[1]):
        if np.any(s[:, i] == 0) or np.any(s[:, i] != s[0, i]):
            raise ValueError(
                f"hidden gain g_{i + 1} = df_{i + 1}/dx_{i + 2} changes sign "
                f"or vanishes on {where} (from {g[:, i].min():.3g} to "
                f"{g[:, i].max():.3g}): the plant is not pure-feedback there;"
                f" keep the reference in a region where it is")
    return tuple(int(v) for v in s[0])


def _checks_of(plant, design, reference, x0, yd0, psi_star, horizon):
    rest = _rest_check(plant, design, yd0, x0, psi_star)
    for label, (re, ev, worst) in rest.items():
        if re >= 0:
            raise DesignCheckError(
                f"check 'stable at rest' failed ({label}): the loop "
                f"linearised at y_d = {yd0:g} has the eigenvalue {ev:.4g} "
                f"(its largest component: {worst}); the loop speeds do not "
                f"ladder (raise ratio, filter_factor, or lower share)")
    from .loop import closed_loop, initial_state
    loop = closed_loop(plant, design, reference)     # in its envelope
    T = np.linspace(0.0, horizon, int(100 * horizon) + 1)
    resp = _simulate(loop, T, initial_state(loop, x0))
    if not resp.success:
        raise DesignCheckError(f"check 'run stays bounded' failed over "
                               f"{horizon:g} s: {resp.message}")
    escape = _escape_time(resp)
    if escape is not None:
        raise DesignCheckError(
            f"check 'run stays bounded' failed over {horizon:g} s: the loop "
            f"escapes at t = {escape:.6g} s (a signal is no longer finite)")
    return {"rest_eigenvalue": {k: v[0] for k, v in rest.items()},
            "run": "bounded"}


def _escape_time(resp):
    """The first time of `resp` with a state or output not finite, or
    None: a run the solver ended without an error can still have escaped
    (the Python path of a run that ignores errors)."""
    values = np.vstack([np.atleast_2d(np.asarray(resp.states, float)),
                        np.atleast_2d(np.asarray(resp.outputs, float))])
    bad = ~np.all(np.isfinite(values), axis=0)
    return float(np.asarray(resp.time)[np.argmax(bad)]) if bad.any() \
        else None


def suggest_design(plant: PureFeedbackPlant,
                   reference: ct.NonlinearIOSystem, kind: str = "dsc", *,
                   integral: bool = False, **options):
    """An AVSC design derived from the plant's equations, checked.

    `suggest` with its report dropped; the keywords are `suggest`'s.

    Parameters
    ----------
    plant : PureFeedbackPlant
    reference : control.NonlinearIOSystem
    kind : {"decoupled", "coupled", "dsc"}
    integral : bool
    **options
        `suggest`'s keywords (``x0``, ``horizon``, ``error_fraction``, ..).

    Returns
    -------
    AVSCDesign
        As `avscctl.controllers.dsc`, `decoupled` or `coupled` return.
    """
    return suggest(plant, reference, kind, integral=integral,
                   **options).design
