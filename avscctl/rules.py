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
   the ladder, not added on top of it.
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
   psi axes on ``[0, 2 psi_j*]``; the integral axis one centre at ``e = 0``.
7. **Checks**: the loop linearised at rest (setpoint at ``y_d(0)``) with
   psi at 0 and at its expected value ``P_i / beta_i`` must be stable, and
   a short run must stay in the design's envelope; otherwise
   `DesignCheckError` names the check, the step and why.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from . import _checks
from .controllers.design import KINDS
from .controllers.factories import coupled, decoupled, default_nn_inputs, dsc
from .coverage import suggest_networks
from .plants.pure_feedback import PureFeedbackPlant
from .rbf import RBFNetwork

__all__ = ["suggest_design", "suggest", "SuggestedDesign", "DesignCheckError",
           "hidden_gains"]

_FACTORIES = {"decoupled": decoupled, "coupled": coupled, "dsc": dsc}
# nodes of a network: at most about this many, 2..5 per axis
_MAX_NODES = 100
# width of a node over the grid spacing (the README's grids: 1.33 and 1.5)
_WIDTH_RATIO = 1.5
# grid margin around the nominal run (suggest_networks' default)
_MARGIN = 0.2
# the fastest loop speed the default ratio allows (1/s)
_FASTEST = 1e4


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

    def closed_loop(self, plant, reference, **kwargs):
        """`avscctl.closed_loop` of the design on `plant` and `reference`."""
        from .loop import closed_loop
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
        per = _nodes_per_axis(len(names))
        nodes = [1 if s == "e" else per for s in names]
        lo = [-scales.get(s, 1.0) for s in names]
        hi = [scales.get(s, 1.0) for s in names]
        width = [_WIDTH_RATIO * (h - lo_) / max(k - 1, 1)
                 for lo_, h, k in zip(lo, hi, nodes)]
        nets.append(RBFNetwork.grid(lo, hi, nodes, width))
    return nets


def _simulate(loop, T, X0, **kwargs):
    from .simulation import simulate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(loop, T, X0=X0, ignore_errors=True, **kwargs)


def _signal(resp, loop, name):
    return np.asarray(resp.outputs[loop.output_index[name]], dtype=float)


def _step_beta(kind, net, resp, loop, i, names, psi_star, epsilon, form):
    # mean beta_i along the nominal run, psi inputs at their expected values
    Z = np.column_stack([
        np.full(resp.time.size, psi_star[int(s[4:-1])]) if s.startswith("psi[")
        else _signal(resp, loop, s) for s in names])
    beta = net.beta(Z, epsilon, form)
    if i and kind == "dsc":
        # (4.3) beta_i = beta(Z_i) + sqrt(omega_{i-1}'^2 + eps)
        beta = beta + np.sqrt(_signal(resp, loop, f"omega_dot[{i - 1}]") ** 2
                              + epsilon)
    elif i and kind == "coupled":
        # (4.2) beta_i^c = beta_i (1 + sqrt(z_{i-1}^2 + eps))
        beta = beta * (1 + np.sqrt(_signal(resp, loop, f"z[{i - 1}]") ** 2
                                   + epsilon))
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
            lo.append(0.0)
            hi.append(top)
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
    if kind == "dsc":
        kwargs["tau"] = list(tau) if len(tau) else 1.0
    return _FACTORIES[kind](networks, **kwargs)


def _rest_check(plant, design, yd0, x0, psi_star):
    """The loop at rest (setpoint ``y_d(0)``), linearised: its equilibrium
    solved from a guess with psi at `psi_star`, and, where that rest has
    ``z = 0`` (so that a frozen psi leaves it an equilibrium), the same
    point with psi frozen at `psi_star`: nu's gain ``(psi beta)^2 / delta``
    in full. Each: (largest real part, that eigenvalue, the state that
    dominates its mode)."""
    from .analysis import linearize, operating_point
    from .loop import closed_loop, initial_state
    from .reference import setpoint
    loop = closed_loop(plant, design, setpoint(order=1), envelope=False)
    guess = np.array(x0, dtype=float)
    guess[0] = yd0
    X = initial_state(loop, guess)
    psi_index = [loop.state_index[f"step{i + 1}_psi[{i}]"]
                 for i in range(len(psi_star))]
    X[psi_index] = psi_star
    try:
        X = np.asarray(operating_point(loop, X, [yd0]).states, dtype=float)
    except Exception:                                  # noqa: BLE001
        pass   # no equilibrium found nearby: linearise at the guess
    points = {"rest": X}
    z = [loop.output_index[f"z[{i}]"] for i in range(len(psi_star))]
    if np.max(np.abs(loop.output(0.0, X, [yd0])[z])) < 1e-9:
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
            check_horizon: float = 2.0) -> SuggestedDesign:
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
        ``Lambda_{i+1} / Lambda_i`` (> 1); default ``min(4, (1e4 /
        Lambda_1)^(1 / (n - 1)))``: the fastest loop at most 1e4 1/s
        (the fifth-order chain at ratio 4, 2.6e4 1/s, ran out of solver
        steps).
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
        Run the checks (stability at rest, a short run).
    check_horizon : float
        Length of the short run (s).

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

    # 1. hidden gains on the region the reference asks for
    region = np.tile(x0, (41, 1))
    region[:, 0] = np.linspace(yd.min(), yd.max(), 41)
    g_region = hidden_gains(plant, region, np.zeros(41))

    # 2. loop speeds: step 1's from the error asked for, then the ladder
    lump = _lump_of_step_1(plant, yd, yd_dot, x0)
    first = 2.0 * max(lump, 1e-3 * amplitude) / e_star
    if ratio is None:
        ratio = min(4.0, (_FASTEST / first) ** (1.0 / max(n - 1, 1)))
    ratio = _checks.positive("ratio", ratio)
    if not ratio > 1:
        raise ValueError(f"ratio must be > 1 (each step faster than the one "
                         f"before), got {ratio:g} (the default is below 1 "
                         f"when Lambda_1 = {first:.3g} 1/s is above "
                         f"{_FASTEST:g}: ask for a larger error_fraction)")
    speeds = first * ratio ** np.arange(n)
    reasons.append(f"Lambda_1 = 2 L_1 / e* = 2 x {lump:.3g} / {e_star:.3g} "
                   f"= {speeds[0]:.4g} 1/s; Lambda_(i+1) = {ratio:.3g} "
                   f"Lambda_i")

    nn_inputs = default_nn_inputs(kind, n, integral)
    scale = max(1.0, float(np.max(np.abs(yd))) * 1.5)
    scales = {"yd[1]": max(1e-3, float(np.max(np.abs(yd_dot)))) * 1.5}
    kI = None
    if integral:
        kI = integral_gain if integral_gain is not None else \
            min(1.0, speeds[0] / ratio)
        kI = _checks.positive("integral_gain", kI)
    tau = 1.0 / (filter_factor * speeds[1:])

    # 3. the nominal run: feedback alone at the full speeds (psi frozen)
    g_abs = np.median(np.abs(g_region), axis=0)
    signs = _signs_of(g_region, "the region around the reference")
    nominal = _build(kind, _placeholder_networks(nn_inputs, {
        **{f"x[{j}]": scale for j in range(n)}, **scales}),
        speeds / g_abs, [1e-9] * n, [1.0] * n, [1.0] * n, tau, signs, kI,
        nn_inputs, epsilon, beta_form)
    from .loop import closed_loop, initial_state
    nloop = closed_loop(plant, nominal, reference, envelope=False)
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
    networks, betas, psi_star = [], [], []
    for i in range(n):
        net = _final_network(base[i], nn_inputs[i], psi_star, amplitude)
        b = _step_beta(kind, net, nresp, nloop, i, nn_inputs[i], psi_star,
                       epsilon, beta_form)
        networks.append(net)
        betas.append(b)
        psi_star.append(P[i] / b)
    betas, psi_star = np.array(betas), np.array(psi_star)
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
    if kind == "dsc":
        reasons.append(f"tau_i = 1 / ({filter_factor:g} Lambda_(i+1))")
    if kI is not None:
        reasons.append(f"k_I = {kI:.3g} (min(1, Lambda_1 / ratio))")
    design = _build(kind, networks, k, gamma, sigma, delta, tau, signs, kI,
                    nn_inputs, epsilon, beta_form)
    out = SuggestedDesign(
        design=design, hidden_gains=tuple(zip(g_lo.tolist(), g_hi.tolist())),
        signs=signs, speeds=tuple(speeds.tolist()), bounds=tuple(P.tolist()),
        betas=tuple(betas.tolist()), error_target=e_star,
        reasons=tuple(reasons))
    if check:
        out.checks.update(_checks_of(plant, design, reference, x0, yd[0],
                                     psi_star, check_horizon))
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
    loop = closed_loop(plant, design, reference)
    T = np.linspace(0.0, horizon, int(100 * horizon) + 1)
    resp = _simulate(loop, T, initial_state(loop, x0))
    if not resp.success:
        raise DesignCheckError(f"check 'short run stays bounded' failed: "
                               f"{resp.message}")
    return {"rest_eigenvalue": {k: v[0] for k, v in rest.items()},
            "run": "bounded"}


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
