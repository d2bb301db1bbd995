"""User-defined pure-feedback plants (methods.md section 1).

``x_i' = f_i(x_1..x_i, x_{i+1})`` for i < n, ``x_n' = f_n(x_1..x_n, u)``,
``y = x_1``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import Any

import numpy as np

from .._checks import did_you_mean
from ..law import LawSystem
from ..namespaces import FLOATS, NUMPY

__all__ = ["PureFeedbackPlant", "pure_feedback", "prefixed",
           "MissingParameterError"]


def prefixed(name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Prefix every parameter name with the block name: ``Da`` -> ``plant_Da``."""
    return {f"{name}_{key}": value for key, value in params.items()}


class PureFeedbackPlant(LawSystem):
    """A pure-feedback SISO plant as a python-control block.

    Built by `pure_feedback`; a `LawSystem` with input ``u``, outputs ``y``
    and ``x[0]..x[n-1]``, and states ``x[0]..x[n-1]``.

    Attributes
    ----------
    order : int
        Plant order ``n``.
    signs : tuple of int or None
        Known signs of the control gains ``g_i = df_i/dx_{i+1}``, which the
        AVSC designs follow; None when not stated (the designs take +1).
    functions : tuple of callables
        The right-hand side per state, as given to `pure_feedback`.
    """

    def __init__(self, law: Callable[..., tuple], *, order: int,
                 signs: tuple[int, ...] | None,
                 functions: Sequence[Callable[..., Any]],
                 **kwargs: Any) -> None:
        super().__init__(law, **kwargs)
        self.order = order
        self.signs = signs
        self.functions = tuple(functions)


class MissingParameterError(KeyError):
    """A plant function reads a parameter the plant does not have.

    A `KeyError` (code that catches ``KeyError`` for an optional parameter
    still works); its message names the function, the missing key and the
    parameters the plant has.
    """

    def __str__(self):
        # KeyError would show the message in quotes
        return str(self.args[0])


class _Params(dict):
    """A plant's parameters as its functions see them."""

    def __missing__(self, key):
        # named with the function by the law (`_derivative`)
        raise MissingParameterError(key)


def _derivative(index, func, args, m):
    """``x_i' = functions[i](*args)``, checked to be one number."""
    try:
        try:
            value = func(*args)
        except TypeError:
            if m is not FLOATS:
                raise
            # xbar is a list on the float path: a function using it as a
            # vector (xbar ** 2, xbar[:1] + x2) runs on numpy instead, where
            # a vector it returns is named below
            value = func(*_on_numpy(args))
    except MissingParameterError as err:
        key = err.args[0]
        known = tuple(args[2]) if len(args) > 2 else ()
        have = (f"its parameters are {', '.join(map(repr, known))}"
                if known else "it has none")
        raise MissingParameterError(
            f"functions[{index}] reads parameter {key!r}, which the plant "
            f"does not have: {did_you_mean(key, known)}{have} (give it in "
            f"pure_feedback(..., params={{{key!r}: ...}}), or as an argument "
            f"of the plant's factory)") from None
    if type(value) is not float and not _one_number(value, args):
        raise ValueError(
            f"functions[{index}] must return one number, x[{index}]' (the "
            f"derivative of state {index}), got {_described(value)}: return "
            f"a scalar expression (e.g. `x2`, not `np.array([x2])` or "
            f"`[x2]`)")
    return value


def _on_numpy(args):
    # the float path's arguments as numpy values (the numpy namespace's)
    xbar, x_next, *rest = args
    out = [np.asarray(xbar, dtype=float), np.float64(x_next)]
    if rest:
        out.append(_Params({k: np.asarray(v, dtype=float) if isinstance(
            v, list) else v for k, v in rest[0].items()}))
    if len(rest) > 1:
        out.append(NUMPY)
    return out


def _one_number(value, args):
    # a Python or numpy scalar, a 0-d array, a 1x1 CasADi symbol, or on
    # numpy rows of points an array shaped like a state (x[0])
    if isinstance(value, (list, tuple)):
        return False
    shape = getattr(value, "shape", ())
    return shape == () or shape in (getattr(args[0][0], "shape", ()),
                                    getattr(args[1], "shape", ()))


def _described(value):
    # what a function returned, short enough for one line
    shape = (f"length {len(value)}" if isinstance(value, (list, tuple))
             else f"shape {tuple(getattr(value, 'shape', ()))}")
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} of {shape} ({text})"


def _arity(func, index):
    if not callable(func):
        raise TypeError(f"functions[{index}] must be callable, got {func!r}")
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return 2
    positional = [p for p in sig.parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if any(p.kind == p.VAR_POSITIONAL for p in sig.parameters.values()):
        return 3
    if len(positional) not in (2, 3, 4):
        raise TypeError(
            f"functions[{index}] must take (xbar, x_next), (xbar, x_next, "
            f"params) or (xbar, x_next, params, m), got signature {sig}")
    return len(positional)


def pure_feedback(functions: Sequence[Callable[..., Any]], *,
                  params: dict[str, Any] | None = None,
                  signs: Sequence[int] | None = None, name: str = "plant",
                  key: Hashable | None = None) -> PureFeedbackPlant:
    """Build a pure-feedback plant from its right-hand-side functions.

    Parameters
    ----------
    functions : sequence of callables, length n
        ``functions[i](xbar, x_next)`` returns ``x_{i+1}'`` (0-based i), one
        number, from ``xbar = x[:i+1]`` and ``x_next = x[i+1]`` (``u`` for
        the last). ``xbar`` is a list of floats on the fast float path (a
        function that uses it as a vector, ``xbar ** 2``, is run on numpy
        there), a numpy array or a CasADi column elsewhere.
        Written with operators and numpy ufuncs (``np.exp``, ``np.sin``,
        ``abs``), a function also runs on CasADi symbols, so the loop takes
        the compiled path of `avscctl.simulate`. A function may take a
        third argument, ``params`` (a dict of this plant's parameters under
        their unprefixed names), and a fourth, ``m``: the math namespace
        of `avscctl.namespaces` (``m.exp`` is ``math.exp`` on floats,
        ``casadi.exp`` on symbols).
    params : dict, optional
        Parameter values; stored in the block as ``{name}_{key}`` so that
        they never collide with other blocks in an interconnect.
    signs : sequence of {+1, -1}, optional
        Known signs of ``g_i = df_i/dx_{i+1}``: a step whose gain is
        negative drives the other way (`avscctl.controllers.avsc_law`).
        Default: not stated, the designs take +1.
    name : str
        Block name, also the parameter prefix.
    key : hashable, optional
        What makes two plants the same equations (see `LawSystem`): the
        factories of `avscctl.plants` name theirs; by default the function
        objects themselves.

    Returns
    -------
    PureFeedbackPlant
        Input ``u``; outputs ``y`` (= x[0]) and ``x[0]..x[n-1]``.

    Raises
    ------
    TypeError
        If `functions` is not a sequence of callables of the right arity.
    ValueError
        If a parameter is not finite or `signs` has the wrong length; and
        when the plant is evaluated, naming ``functions[i]``, if a function
        returns anything but one number (a list, a tuple, an array of any
        size but 0-d; a 1x1 CasADi symbol is one number).
    MissingParameterError
        A `KeyError`, when the plant is evaluated: a function reads
        ``params[key]`` that the plant does not have; the message names
        ``functions[i]``, the key and the plant's parameters.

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
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty string, got {name!r}")
    params = {} if params is None else dict(params)
    for key, value in params.items():
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"parameter {key!r} must be finite, got {value!r}")
    if signs is not None:
        signs = tuple(signs)
        if len(signs) != n or any(isinstance(s, bool) or s not in (1, -1)
                                  for s in signs):
            raise ValueError(f"signs must be {n} values of +1 or -1, got "
                             f"{signs}")
        signs = tuple(int(s) for s in signs)
    keys = tuple(params)
    block_keys = tuple(f"{name}_{k}" for k in keys)

    def law(t, x, u, p, m):
        # y = x_1, then the full state
        y = [x[0]] + [x[i] for i in range(n)]
        if u is None:                     # the output needs no input
            return y, None
        local = _Params(zip(keys, map(p.__getitem__, block_keys)))
        dx = []
        for i, (f, arity) in enumerate(zip(functions, arities)):
            # x_i' = f_i(x_1..x_i, x_{i+1}), x_{n+1} = u
            args = (x[:i + 1], x[i + 1] if i + 1 < n else u[0], local, m)
            dx.append(_derivative(i, f, args[:arity], m))
        return y, dx

    states = [f"x[{i}]" for i in range(n)]
    return PureFeedbackPlant(
        law, order=n, signs=signs, functions=functions, inputs=["u"],
        outputs=["y"] + states, states=states, params=prefixed(name, params),
        name=name, feedthrough=False,
        key=("pure-feedback", functions if key is None else key, keys))
