"""A system's state derivative and outputs at a point, by avscctl's plan.

python-control's ``sys.dynamics`` and ``sys.output`` evaluate an
interconnection by fixed-point sweeps, up to ``len(syslist) + 1`` passes
over every block per call. The package's own checks (the design rule's
rests, the linearisation by differences, a scenario's operating point) ask
the same of the `Plan` that `simulate`'s Python path runs: each block once,
in the schedule's order. `Evaluation` prepares it once for many points;
`derivative` and `outputs` are the one-call forms.
"""

from __future__ import annotations

import numpy as np

from .. import _pycontrol
from .plan import Plan

__all__ = ["Evaluation", "derivative", "outputs"]


class Evaluation:
    """The derivative and outputs of `sys`, prepared for many points.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        A block or an `InterconnectedSystem`, continuous-time.
    params : dict, optional
        Parameter values over the system's defaults, as `simulate` and
        python-control's ``dynamics`` take them; applied now, once.

    Examples
    --------
    >>> from avscctl.plants import cstr
    >>> ev = Evaluation(cstr())
    >>> [round(float(v), 6) for v in ev.derivative(0.0, [0.4472, 2.752], [0.0])]
    [1.3e-05, 0.000104]
    """

    def __init__(self, sys, params=None):
        _pycontrol.apply_params(sys, params)
        self.sys = sys
        self.plan = Plan(sys, sys.ninputs or 0)

    def _point(self, x, u):
        x = np.asarray(x, dtype=float).reshape(-1)
        u = np.zeros(0) if u is None else np.asarray(u, float).reshape(-1)
        if x.size != self.plan.nstates or u.size != self.plan.n_ext:
            raise ValueError(
                f"{self.sys.name!r} has {self.plan.nstates} state(s) and "
                f"{self.plan.n_ext} input(s), got x of {x.size} and u of "
                f"{u.size}")
        return x, u

    def derivative(self, t, x, u=None):
        """The state derivative ``dx/dt`` at ``(t, x, u)``.

        Parameters
        ----------
        t : float
        x : array_like, shape (nstates,)
        u : array_like, shape (ninputs,), optional
            The external inputs (none for a system without).

        Returns
        -------
        ndarray, shape (nstates,)
        """
        x, u = self._point(x, u)
        return self.plan.rhs(float(t), x, u)

    def outputs(self, t, x, u=None):
        """The outputs at ``(t, x, u)``.

        Parameters
        ----------
        t : float
        x : array_like, shape (nstates,)
        u : array_like, shape (ninputs,), optional

        Returns
        -------
        ndarray, shape (noutputs,)
        """
        x, u = self._point(x, u)
        return self.plan.outputs(np.array([float(t)]), x[:, None],
                                 u[:, None])[:, 0]


def derivative(sys, t, x, u=None, *, params=None):
    """The state derivative of `sys` at ``(t, x, u)``, each block once.

    What ``sys.dynamics(t, x, u, params)`` returns, by the package's own
    evaluation (`Evaluation`); for many points, prepare an `Evaluation`
    once.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    t : float
    x : array_like
    u : array_like, optional
    params : dict, optional

    Returns
    -------
    ndarray, shape (nstates,)
    """
    return Evaluation(sys, params).derivative(t, x, u)


def outputs(sys, t, x, u=None, *, params=None):
    """The outputs of `sys` at ``(t, x, u)``, each block once.

    What ``sys.output(t, x, u, params)`` returns, by the package's own
    evaluation (`Evaluation`).

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    t : float
    x : array_like
    u : array_like, optional
    params : dict, optional

    Returns
    -------
    ndarray, shape (noutputs,)
    """
    return Evaluation(sys, params).outputs(t, x, u)
