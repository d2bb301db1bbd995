"""Reference trajectory sources.

Each source is a python-control block with no inputs and no states whose
outputs ``yd[0]..yd[r]`` are ``y_d`` and its first ``r`` derivatives,
computed analytically: a sampled reference given as an input would be
linearly interpolated by python-control, and its derivatives lost.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _checks
from .law import LawSystem
from .namespaces import NUMPY

__all__ = ["sinusoid", "smooth_ramp", "erlang_ramp", "from_functions", "setpoint",
           "signal_names"]


def signal_names(order: int, prefix: str = "yd") -> list[str]:
    """Output names ``yd[0]..yd[order]`` of a reference of that order.

    Parameters
    ----------
    order : int
        Highest derivative.
    prefix : str
        Signal name stem.

    Returns
    -------
    list of str
    """
    return [f"{prefix}[{k}]" for k in range(order + 1)]


def _source(derivatives, order, name):
    order = _checks.count("order", order, minimum=0)
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty string, got {name!r}")

    def law(t, x, u, p, m):
        return derivatives.values(t, order, m), []

    return LawSystem(law, inputs=[], outputs=signal_names(order), name=name,
                     feedthrough=False, key=("reference", derivatives, order))


@dataclass(frozen=True)
class _Sinusoid:
    amplitude: float
    frequency: float
    offset: float
    phase: float

    def __call__(self, t, order):
        return np.array(self.values(t, order, NUMPY), dtype=float)

    def values(self, t, order, m):
        """``[y_d, .., y_d^(order)]`` at `t`, with the namespace `m`."""
        A, w = self.amplitude, self.frequency
        arg = w * t + self.phase
        # d^k/dt^k A sin(w t + phi) = A w^k sin(w t + phi + k pi/2)
        out = [A * w ** k * m.sin(arg + k * math.pi / 2)
               for k in range(order + 1)]
        out[0] = out[0] + self.offset
        return out


def sinusoid(amplitude: float = 1.0, frequency: float = 1.0, *,
             offset: float = 0.0, phase: float = 0.0, order: int = 1,
             name: str = "ref") -> LawSystem:
    """Sinusoid with offset, ``y_d = offset + A sin(w t + phase)``.

    Parameters
    ----------
    amplitude : float
    frequency : float
        Angular frequency ``w > 0`` in rad/s.
    offset, phase : float
    order : int
        Highest derivative output (``yd[order]``).
    name : str
        Block name.

    Returns
    -------
    LawSystem
        Outputs ``yd[0]..yd[order]``.

    Examples
    --------
    >>> ref = sinusoid(0.1, 0.5, offset=0.4472, order=1)
    >>> ref.output(0.0, [], []).round(4).tolist()
    [0.4472, 0.05]
    """
    return _source(_Sinusoid(
        _checks.finite("amplitude", amplitude),
        _checks.positive("frequency", frequency),
        _checks.finite("offset", offset), _checks.finite("phase", phase)),
        order, name)


@dataclass(frozen=True)
class _SmoothRamp:
    final: float
    rate: float
    integral: bool

    def __call__(self, t, order):
        return np.array(self.values(t, order, NUMPY), dtype=float)

    def values(self, t, order, m):
        """``[y_d, .., y_d^(order)]`` at `t`, with the namespace `m`."""
        a, w = self.rate, self.final
        start = 1 if self.integral else 0
        e1, e2 = m.exp(-a * t), m.exp(-2 * a * t)
        # d^k/dt^k w (1-e^{-at})^2 = w (-2 (-a)^k e^{-at} + (-2a)^k e^{-2at}),
        # k >= 1, at outputs start+1..order
        out = [w * (-2 * (-a) ** k * e1 + (-2 * a) ** k * e2)
               for k in range(1, order - start + 1)]
        if start <= order:
            out.insert(0, w * (1 - 2 * e1 + e2))       # w (1 - e^{-at})^2
        if self.integral:
            # int_0^t w (1 - e^{-a s})^2 ds
            out.insert(0, w * (t + (2 * e1 - e2 / 2 - 1.5) / a))
        return out


def smooth_ramp(final: float = 10.0, *, rate: float = 1.0,
                integral: bool = False, order: int = 2,
                name: str = "ref") -> LawSystem:
    """Smooth ramp ``w_d = final (1 - exp(-rate t))^2`` or its integral.

    With ``integral=True`` the output ``yd[0]`` is ``theta_d = int w_d dt``
    (zero at t = 0) and ``yd[1]`` is ``w_d``: the shaft-angle reference of
    the shafting controllers.

    Parameters
    ----------
    final : float
        Final speed ``w_bar``.
    rate : float
        Rate ``a > 0`` of the exponential.
    integral : bool
        Output the integral first.
    order : int
        Highest derivative output.
    name : str
        Block name.

    Returns
    -------
    LawSystem
        Outputs ``yd[0]..yd[order]``.
    """
    return _source(_SmoothRamp(_checks.finite("final", final),
                               _checks.positive("rate", rate), bool(integral)),
                   order, name)


@dataclass(frozen=True)
class _ErlangRamp:
    final: float
    time_constant: float
    stages: int
    integral: bool

    def __call__(self, t, order):
        return np.array(self.values(t, order, NUMPY), dtype=float)

    def values(self, t, order, m):
        """``[y_d, .., y_d^(order)]`` at `t`, with the namespace `m`."""
        w, T, n = self.final, self.time_constant, self.stages
        s = t / T
        e = m.exp(-s)
        # p[j] = s^j / j!, j < n
        p = [1.0 + 0 * s]
        for j in range(1, n):
            p.append(p[-1] * s / j)
        out = []
        if self.integral:
            # int_0^t w_d = w (t - n T + T e^{-s} sum_{j<n} (n - j) s^j/j!)
            out.append(w * (t - n * T + T * e * sum(
                (n - j) * p[j] for j in range(n))))
        # w_d = w (1 - e^{-s} sum_{j<n} s^j / j!)
        out.append(w * (1 - e * sum(p)))
        start = 1 if self.integral else 0
        for k in range(1, order - start + 1):
            # d^k w_d / dt^k = w / T^k e^{-s} sum_i C(k-1, i) (-1)^(k-1-i)
            #                  s^(n-1-i) / (n-1-i)!,  i <= min(k-1, n-1)
            terms = [math.comb(k - 1, i) * (-1) ** (k - 1 - i) * p[n - 1 - i]
                     for i in range(min(k - 1, n - 1) + 1)]
            out.append(w / T ** k * e * sum(terms))
        return out[:order + 1]


def erlang_ramp(final: float = 10.0, *, time_constant: float,
                stages: int, integral: bool = False, order: int = 2,
                name: str = "ref") -> LawSystem:
    """A step through `stages` first-order lags: every derivative below the
    ``stages``-th starts at zero.

    ``w_d = final (1 - e^{-s} sum_{j<n} s^j / j!)``, ``s = t / T``, is the
    response of ``n`` equal lags ``1 / (T p + 1)`` to a step of `final`
    (an Erlang distribution function). Its derivatives of order
    ``1..n-1`` are zero at ``t = 0`` and the ``n``-th is ``final / T^n``:
    a chain of relative degree up to ``n`` starts without the jerk of a
    reference whose derivatives step at ``t = 0`` (the shafting chain of
    N masses has relative degree 2N). All outputs are closed forms.

    Parameters
    ----------
    final : float
        Final value ``w_bar``.
    time_constant : float
        ``T > 0`` of each lag; the ramp takes about ``n T`` to rise.
    stages : int
        Number of lags ``n >= 1``.
    integral : bool
        Output the integral ``theta_d = int_0^t w_d`` first (the shaft
        angle reference), then ``w_d``.
    order : int
        Highest derivative output.
    name : str
        Block name.

    Returns
    -------
    LawSystem
        Outputs ``yd[0]..yd[order]``.

    Examples
    --------
    >>> ref = erlang_ramp(10.0, time_constant=0.2, stages=4, order=4)
    >>> [round(float(v), 9) for v in ref.output(0.0, [], [])]
    [0.0, 0.0, 0.0, 0.0, 6250.0]
    """
    stages = _checks.count("stages", stages, minimum=1)
    return _source(_ErlangRamp(_checks.finite("final", final),
                               _checks.positive("time_constant",
                                                time_constant),
                               stages, bool(integral)), order, name)


@dataclass(frozen=True)
class _Functions:
    functions: tuple

    def __call__(self, t, order):
        return np.array([float(f(t)) for f in self.functions])

    def values(self, t, order, m):
        """The functions at `t` (user functions: numpy ufuncs trace)."""
        return [f(t) for f in self.functions]


def from_functions(functions: Sequence[Callable[..., Any]], *,
                   name: str = "ref") -> LawSystem:
    """Reference from a user function and its derivatives.

    Parameters
    ----------
    functions : sequence of callables
        ``[y_d, y_d', .., y_d^(r)]``, each a function of time.
    name : str
        Block name.

    Returns
    -------
    LawSystem
        Outputs ``yd[0]..yd[r]`` with ``r = len(functions) - 1``.

    Examples
    --------
    >>> ref = from_functions([np.cos, lambda t: -np.sin(t)])
    >>> ref.output_labels
    ['yd[0]', 'yd[1]']
    """
    if callable(functions):
        functions = [functions]
    functions = tuple(functions)
    if not functions:
        raise ValueError("functions must hold at least y_d")
    for i, f in enumerate(functions):
        if not callable(f):
            raise TypeError(f"functions[{i}] must be callable, got {f!r}")
    return _source(_Functions(functions), len(functions) - 1, name)


def setpoint(*, order: int = 1, name: str = "ref") -> LawSystem:
    """Setpoint reference: input ``r``, outputs ``yd[0] = r`` and zero
    derivatives.

    The one reference with an input, so that a closed loop built with it has
    ``r`` as its input: it can be put at an operating point, linearised from
    ``r`` to ``y`` and stepped with `avscctl.step_about`.

    Parameters
    ----------
    order : int
        Highest derivative output (all derivatives are zero).
    name : str
        Block name.

    Returns
    -------
    LawSystem
        Input ``r``; outputs ``yd[0]..yd[order]``.

    Examples
    --------
    >>> setpoint(order=1).output(0.0, [], [0.4472]).tolist()
    [0.4472, 0.0]
    """
    order = _checks.count("order", order, minimum=0)

    def law(t, x, u, p, m):
        # y_d = r, its derivatives zero
        return [u[0]] + [0.0] * order, []

    return LawSystem(law, inputs=["r"], outputs=signal_names(order),
                     name=name, feedthrough=True, key=("setpoint", order))
