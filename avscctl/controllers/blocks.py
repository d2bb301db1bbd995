"""python-control blocks of the AVSC designs: one per step, one per filter.

Step i (1-based, as in methods.md):

    z_1 = x_1 - y_d  (with integral action z_1 = e + k_I int e)
    z_i = x_i - alpha_{i-1}        (backstepping)
    z_i = x_i - omega_{i-1}        (DSC)
    alpha_i = -k_i z_i + nu(z_i, psi_i, beta_i)
    psi_i' = gamma_i (|z_i| beta_i - sigma_i psi_i)

with ``beta_i = beta(Z_i)`` (decoupled), ``beta(Z_i) (1 + sqrt(z_{i-1}^2 +
eps))`` (coupled, i >= 2) or ``beta(Z_i) + sqrt(omega_{i-1}'^2 + eps)``
(DSC, i >= 2). Signals are named 0-based as python-control does: ``z[0]``
is ``z_1``, ``psi[0]`` is ``psi_1``; the last step's alpha is ``u``.
"""

import math
import operator

import control as ct
import numpy as np

from ..rbf import beta_from_basis
from ..smooth import smooth_term

__all__ = ["step_block", "filter_block", "step_name", "filter_name",
           "once_per_point"]


def once_per_point(law, keys):
    """Memoise ``law(t, x, u, params)`` for the last point it was called at.

    python-control calls a block's output and update functions separately at
    the same ``(t, x, u)``; both need the same law (the RBF basis, z, alpha),
    which is then computed once. `keys` are the parameter names the law
    reads, part of the cache key so a parameter change is never missed.

    Parameters
    ----------
    law : callable
        ``law(t, x, u, params)``, a pure function.
    keys : sequence of str

    Returns
    -------
    callable
        Same signature and results as `law`.
    """
    keys = tuple(keys)
    # Key: t, the bytes of x and u, and the parameter values, compared as
    # one tuple (in C, item by item, cheapest first). x and u compare bit
    # for bit (stricter than ==, so 0.0 and -0.0 differ); t and the
    # parameters compare with ==.
    last_key = last_result = None

    def cached(t, x, u, p):
        nonlocal last_key, last_result
        key = (t, x.tobytes(), u.tobytes(), *map(p.get, keys))
        if key != last_key:
            last_result = law(t, x, u, p)
            last_key = key
        return last_result

    return cached


def step_name(i):
    """Block name of step ``i`` (0-based): ``step1``, ``step2``, .."""
    return f"step{i + 1}"


def filter_name(i):
    """Block name of DSC filter ``i`` (0-based): ``filter1``, .."""
    return f"filter{i + 1}"


def _law_inputs(design, i):
    # Signals the step law itself needs, before the network inputs.
    if i == 0:
        return ["x[0]", "yd[0]"]
    if design.kind == "dsc":
        return [f"x[{i}]", f"omega[{i - 1}]", f"omega_dot[{i - 1}]"]
    extra = [f"z[{i - 1}]"] if design.kind == "coupled" else []
    return [f"x[{i}]", f"alpha[{i - 1}]"] + extra


def step_block(design, i):
    """The block of backstepping step ``i`` (0-based) of `design`.

    Parameters
    ----------
    design : AVSCDesign
    i : int
        Step index, ``0 <= i < design.order``.

    Returns
    -------
    control.NonlinearIOSystem
        States ``psi[i]`` (and ``int_e`` in step 1 with integral action);
        outputs ``z[i]``, ``alpha[i]`` (``u`` for the last step), ``psi[i]``
        (and ``e`` in step 1); parameters ``step{i+1}_k``, ``_gamma``,
        ``_sigma``, ``_delta`` (and ``step1_kI``). Attributes ``fast_law``
        and ``vectorized_output`` (see `avscctl.simulate`).
    """
    step, n, kind = design.steps[i], design.order, design.kind
    name = step_name(i)
    integral = i == 0 and design.integral_gain is not None
    inputs = _law_inputs(design, i)
    inputs += [s for s in step.nn_inputs
               if s not in inputs and not (i == 0 and s == "e")]
    # Network inputs index the list [inputs..., e]: e is internal to step 1
    local_names = inputs + (["e"] if i == 0 else [])
    nn_index = tuple(local_names.index(s) for s in step.nn_inputs)
    net, eps, form = step.network, design.epsilon, design.beta_form
    keys = [f"{name}_{g}" for g in ("k", "gamma", "sigma", "delta")]
    k_k, k_gamma, k_sigma, k_delta = keys
    key_kI = f"{name}_kI"
    coupled = kind == "coupled" and i > 0
    filtered = kind == "dsc" and i > 0
    basis_batch = net._basis_batch                # unchecked: Z is ours
    # Z_i from the local signals: a tuple (or list), in C
    network_input = (operator.itemgetter(*nn_index) if len(nn_index) > 1
                     else lambda local: [local[nn_index[0]]])

    def make_law(sqrt, nu, beta_of, eps_beta):
        # The law of the step, output and derivative together. One body
        # for three uses: Python floats with math (one point, fast), numpy
        # scalars (one point where a float operation raised) and numpy
        # rows (many points: u of shape (n_inputs, N)).
        def law(t, x, u, p):
            if i == 0:
                e = u[0] - u[1]                   # e = x_1 - y_d
                z = e + p[key_kI] * x[1] if integral else e
                local = [*u, e]
            else:
                e = None
                z = u[0] - u[1]                   # z_i = x_i - alpha/omega
                local = u
            beta = beta_of(network_input(local), eps_beta, form)
            if coupled:
                beta = beta * (1 + sqrt(u[2] * u[2] + eps))
            elif filtered:
                beta = beta + sqrt(u[2] * u[2] + eps)
            psi = x[0]
            alpha = -p[k_k] * z + nu(z, psi, beta, p[k_delta])
            # psi' = gamma (|z| beta - sigma psi)
            dpsi = p[k_gamma] * (abs(z) * beta - p[k_sigma] * psi)
            y = [z, alpha, psi, e] if i == 0 else [z, alpha, psi]
            return y, ([dpsi, e] if integral else [dpsi])
        return law

    # (epsilon as a 0-d array: numpy adds it to an array faster than a float)
    law_floats = make_law(math.sqrt, smooth_term(design.smooth, floats=True),
                          net._beta_floats, np.array(eps))
    law_numpy = make_law(np.sqrt, smooth_term(design.smooth),
                         lambda Z, eps, form: beta_from_basis(
                             basis_batch(np.array(Z).T), eps, form), eps)
    fast_law = _with_numpy_fallback(law_floats, law_numpy)

    # python-control passes ndarrays: one point, or columns of points
    # (t, x and u of shapes (N,), (n_states, N), (n_inputs, N))
    law = once_per_point(
        lambda t, x, u, p: fast_law(t, x.tolist(), u.tolist(), p),
        keys + ([key_kI] if integral else []))

    def updfcn(t, x, u, p):
        # one point: python-control asks derivatives point by point
        return law(t, x, u, p)[1]

    def outfcn(t, x, u, p):
        return (law_numpy if u.ndim > 1 else law)(t, x, u, p)[0]

    params = dict(zip(keys, (step.k, step.gamma, step.sigma, step.delta)))
    if integral:
        params[key_kI] = design.integral_gain
    outputs = [f"z[{i}]", "u" if i == n - 1 else f"alpha[{i}]", f"psi[{i}]"]
    if i == 0:
        outputs.append("e")
    states = [f"psi[{i}]"] + (["int_e"] if integral else [])
    block = ct.nlsys(updfcn, outfcn, inputs=inputs, outputs=outputs,
                     states=states, params=params, name=name)
    block.fast_law, block.vectorized_output = fast_law, True
    return block


def _with_numpy_fallback(law_floats, law_numpy):
    """``law_floats``, redone by ``law_numpy`` where a float operation raises.

    Python floats raise (math.exp overflow, division by zero) where numpy
    returns inf or NaN with a warning; the numpy result is what the solver
    and `simulate`'s checks expect from a diverging loop.
    """
    def law(t, x, u, p):
        try:
            return law_floats(t, x, u, p)
        except (ArithmeticError, ValueError):
            return law_numpy(t, np.asarray(x, dtype=float),
                             np.asarray(u, dtype=float), p)
    return law


def filter_block(i, tau, *, signal="omega"):
    """First-order DSC filter ``tau omega' + omega = alpha`` for step ``i``.

    Parameters
    ----------
    i : int
        Index (0-based) of the virtual control ``alpha[i]`` it filters.
    tau : float
        Time constant ``tau > 0``.
    signal : str
        Name of the filter output (``q`` for the shafting controllers, whose
        ``omega`` is the shaft speed).

    Returns
    -------
    control.NonlinearIOSystem
        Input ``alpha[i]``; state ``omega[i]``; outputs ``omega[i]``,
        ``omega_dot[i]`` and ``y_filt[i] = omega[i] - alpha[i]``; parameter
        ``filter{i+1}_tau``. Attributes ``fast_law`` and
        ``vectorized_output`` (see `avscctl.simulate`).
    """
    name = filter_name(i)
    key = f"{name}_tau"
    out = f"{signal}[{i}]"

    def law(t, x, u, p):
        # tau omega' + omega = alpha; floats, numpy scalars or rows alike
        omega, alpha = x[0], u[0]
        rate = (alpha - omega) / p[key]
        return [omega, rate, omega - alpha], [rate]

    def updfcn(t, x, u, p):
        return law(t, x, u, p)[1]

    def outfcn(t, x, u, p):
        return law(t, x, u, p)[0]

    block = ct.nlsys(updfcn, outfcn, inputs=[f"alpha[{i}]"],
                     outputs=[out, f"{signal}_dot[{i}]", f"y_filt[{i}]"],
                     states=[out], params={key: float(tau)}, name=name)
    block.fast_law = _with_numpy_fallback(law, law)
    block.vectorized_output = True
    return block
