"""User-defined pure-feedback plants (methods.md section 1).

``x_i' = f_i(x_1..x_i, x_{i+1})`` for i < n, ``x_n' = f_n(x_1..x_n, u)``,
``y = x_1``.
"""

import inspect
import operator

import control as ct
import numpy as np


__all__ = ["PureFeedbackPlant", "pure_feedback", "prefixed"]


def prefixed(name, params):
    """Prefix every parameter name with the block name: ``Da`` -> ``plant_Da``."""
    return {f"{name}_{key}": value for key, value in params.items()}


class PureFeedbackPlant(ct.NonlinearIOSystem):
    """A pure-feedback SISO plant as a python-control block.

    Built by `pure_feedback`; a `control.NonlinearIOSystem` with input ``u``,
    outputs ``y`` and ``x[0]..x[n-1]``, and states ``x[0]..x[n-1]``.

    Attributes
    ----------
    order : int
        Plant order ``n``.
    signs : tuple of int
        Known signs of the control gains ``g_i = df_i/dx_{i+1}``.
    functions : tuple of callables
        The right-hand side per state, as given to `pure_feedback`.
    rhs : callable or None
        The whole right-hand side on floats, if given to `pure_feedback`.
    """

    def __init__(self, updfcn, outfcn, *, order, signs, functions=(),
                 rhs=None, **kwargs):
        super().__init__(updfcn, outfcn, **kwargs)
        self.order = order
        self.signs = signs
        self.functions = tuple(functions)
        self.rhs = rhs


def _label(index):
    return index if isinstance(index, str) else f"functions[{index}]"


def _arity(func, index):
    if not callable(func):
        raise TypeError(f"{_label(index)} must be callable, got {func!r}")
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return 2
    positional = [p for p in sig.parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if any(p.kind == p.VAR_POSITIONAL for p in sig.parameters.values()):
        return 3
    if len(positional) not in (2, 3):
        what = ("(x, u) or (x, u, params)" if index == "rhs" else
                "(xbar, x_next) or (xbar, x_next, params)")
        raise TypeError(f"{_label(index)} must take {what}, got signature "
                        f"{sig}")
    return len(positional)


def _local_params(keys, block_keys):
    """``f(block_params)``: the dict ``{key: block_params[block_key]}``.

    Rebuilt only when a value is not the very object it was last time:
    python-control passes the same dict to every call of a run (a new one
    when params are given at simulate time), so the dict is built once per
    run instead of once per call.
    """
    if not keys:
        return lambda block_params: {}
    if len(keys) == 1:
        fetch = lambda p, k=block_keys[0]: (p[k],)        # noqa: E731
    else:
        fetch = operator.itemgetter(*block_keys)          # a tuple, in C
    last = [None, None]                                   # values, dict

    def local_params(block_params):
        values = fetch(block_params)
        # identity, not ==: 1 == 1.0 and array == array would mislead
        if last[0] is None or not all(map(operator.is_, values, last[0])):
            last[0], last[1] = values, dict(zip(keys, values))
        return last[1]

    return local_params


def pure_feedback(functions, *, params=None, signs=None, name="plant",
                  rhs=None):
    """Build a pure-feedback plant from its right-hand-side functions.

    Parameters
    ----------
    functions : sequence of callables, length n
        ``functions[i](xbar, x_next)`` returns ``x_{i+1}'`` (0-based i) from
        ``xbar = x[:i+1]`` and ``x_next = x[i+1]`` (``u`` for the last). A
        function may take a third argument, ``params``: a dict of this
        plant's parameters under their unprefixed names.
    params : dict, optional
        Parameter values; stored in the block as ``{name}_{key}`` so that
        they never collide with other blocks in an interconnect.
    signs : sequence of {+1, -1}, optional
        Known signs of ``g_i = df_i/dx_{i+1}`` (default all +1).
    name : str
        Block name, also the parameter prefix.
    rhs : callable, optional
        The same equations as `functions`, all at once and for Python
        floats: ``rhs(x, u)`` (or ``rhs(x, u, params)``) returns the n
        derivatives from the list `x` of the n states and the float `u`.
        Written with ``math`` and shared subexpressions it is several times
        faster than `functions`, which the block then evaluates only where
        `rhs` raises an arithmetic error (a float overflow, where numpy
        gives inf). Sets the block's ``fast_law`` (see `avscctl.simulate`).

    Returns
    -------
    PureFeedbackPlant
        Input ``u``; outputs ``y`` (= x[0]) and ``x[0]..x[n-1]``. Its output
        function also takes columns of points (``vectorized_output``).

    Raises
    ------
    TypeError
        If `functions` is not a sequence of callables of the right arity.
    ValueError
        If a parameter is not finite or `signs` has the wrong length.

    Examples
    --------
    >>> plant = pure_feedback([lambda xb, x2: xb[0] + x2 + x2**3 / 5,
    ...                        lambda xb, u: xb[0] * xb[1] + u + u**3 / 7])
    >>> plant.dynamics(0, [1.0, 0.0], [1.0]).tolist()
    [1.0, 1.1428571428571428]
    """
    if callable(functions) or isinstance(functions, (str, bytes)):
        got = "one callable" if callable(functions) else repr(functions)
        raise TypeError("functions must be a sequence of callables, one per "
                        f"state, got {got}")
    functions = tuple(functions)
    n = len(functions)
    if n < 1:
        raise ValueError("functions must hold at least one function")
    arities = [_arity(f, i) for i, f in enumerate(functions)]
    if rhs is not None:
        if not callable(rhs):
            raise TypeError(f"rhs must be callable, got {rhs!r}")
        rhs_arity = _arity(rhs, "rhs")
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty string, got {name!r}")
    params = {} if params is None else dict(params)
    for key, value in params.items():
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"parameter {key!r} must be finite, got {value!r}")
    if signs is None:
        signs = (1,) * n
    signs = tuple(int(s) for s in signs)
    if len(signs) != n or any(s not in (1, -1) for s in signs):
        raise ValueError(f"signs must be {n} values of +1 or -1, got {signs}")

    keys = tuple(params)
    prefix = f"{name}_"
    local_params = _local_params(keys, tuple(prefix + k for k in keys))

    def by_functions(x, u, local):
        dx = np.empty(n)
        for i, (f, arity) in enumerate(zip(functions, arities)):
            nxt = x[i + 1] if i + 1 < n else u
            dx[i] = (f(x[:i + 1], nxt, local) if arity == 3
                     else f(x[:i + 1], nxt))
        return dx

    def by_rhs(x, u, local):
        # x: list of floats, u: float; functions where a float op raises
        try:
            return rhs(x, u, local) if rhs_arity == 3 else rhs(x, u)
        except (ArithmeticError, ValueError):
            return by_functions(np.asarray(x, dtype=float), u, local)

    def updfcn(t, x, u, block_params):
        local = local_params(block_params)
        if rhs is None or x.ndim != 1:
            return by_functions(x, u[0], local)
        return by_rhs(x.tolist(), float(u[0]), local)

    def outfcn(t, x, u, block_params):
        # y = x_1, then the full state (one point or columns of points)
        return np.concatenate((x[:1], x))

    def fast_law(t, x, u, block_params):
        # simulate's entry: x a list of floats, u a sequence or None
        y = [x[0], *x]
        if u is None:                         # the output needs no input
            return y, None
        return y, by_rhs(x, float(u[0]), local_params(block_params))

    states = [f"x[{i}]" for i in range(n)]
    plant = PureFeedbackPlant(
        updfcn, outfcn, order=n, signs=signs, functions=functions, rhs=rhs,
        inputs=["u"],
        outputs=["y"] + states, states=states, params=prefixed(name, params),
        name=name)
    plant.vectorized_output = True
    if rhs is not None:
        plant.fast_law = fast_law
    return plant
