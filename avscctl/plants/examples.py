"""The plants of the thesis studies of chapters 2-4 (methods.md section 5).

Each is a `pure_feedback` plant: its equations once, per state.
"""

from __future__ import annotations

from .. import _checks
from .pure_feedback import PureFeedbackPlant, pure_feedback

__all__ = ["third_order", "cstr", "CSTR_DEFAULTS"]


def third_order(*, name: str = "plant") -> PureFeedbackPlant:
    """Third-order non-affine pure-feedback example.

    ``x1' = x1 + x2 + x2^3/5``, ``x2' = x1 x2 + x3 + x3^3/7``,
    ``x3' = x1 x2 x3 + u + u^3/7``, ``y = x1``. A stand-in for the thesis
    plant (methods.md section 5); every ``g_i >= 1``.

    Parameters
    ----------
    name : str
        Block name.

    Returns
    -------
    PureFeedbackPlant
    """
    return pure_feedback([
        lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5,
        lambda xb, x3: xb[0] * xb[1] + x3 + x3 ** 3 / 7,
        lambda xb, u: xb[0] * xb[1] * xb[2] + u + u ** 3 / 7,
    ], name=name, key="third-order")


#: Uppal-Ray-Poore dimensionless CSTR parameters.
CSTR_DEFAULTS = {"Da": 0.072, "gamma0": 20.0, "B": 8.0, "beta": 0.3}


def _cstr_rate(xb, x2, p, m):
    # Da (1 - x1) exp(x2 / (1 + x2/gamma0)): the reaction rate
    return p["Da"] * (1 - xb[0]) * m.exp(x2 / (1 + x2 / p["gamma0"]))


def cstr(*, Da: float = 0.072, gamma0: float = 20.0, B: float = 8.0,
         beta: float = 0.3, name: str = "plant") -> PureFeedbackPlant:
    """Continuous stirred tank reactor (Uppal, Ray and Poore, 1974).

    ``x1' = -x1 + Da (1-x1) exp(x2 / (1 + x2/gamma0))``,
    ``x2' = -(1+beta) x2 + B Da (1-x1) exp(x2 / (1 + x2/gamma0)) + beta u``,
    ``y = x1`` (conversion); ``x2`` is the dimensionless temperature and
    ``u`` the coolant temperature. Valid for ``x1 < 1`` and
    ``x2 > -gamma0``.

    Parameters
    ----------
    Da, gamma0, B, beta : float
        Damkoehler number, activation energy, heat of reaction and heat
        transfer coefficient; all > 0. Stored as ``{name}_Da`` etc.
    name : str
        Block name, also the parameter prefix.

    Returns
    -------
    PureFeedbackPlant

    Examples
    --------
    >>> plant = cstr()
    >>> sorted(plant.params)
    ['plant_B', 'plant_Da', 'plant_beta', 'plant_gamma0']
    """
    params = {key: _checks.positive(key, value) for key, value in
              dict(Da=Da, gamma0=gamma0, B=B, beta=beta).items()}
    return pure_feedback([
        # x1' = -x1 + rate
        lambda xb, x2, p, m: -xb[0] + _cstr_rate(xb, x2, p, m),
        # x2' = -(1 + beta) x2 + B rate + beta u
        lambda xb, u, p, m: (-(1 + p["beta"]) * xb[1]
                             + p["B"] * _cstr_rate(xb, xb[1], p, m)
                             + p["beta"] * u),
    ], params=params, name=name, key="cstr")
