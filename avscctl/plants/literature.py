"""Plants from the literature, in pure-feedback form, that no scenario
here was tuned on: the designs' test of a plant a user brings."""

from __future__ import annotations

from .. import _checks
from .pure_feedback import PureFeedbackPlant, pure_feedback

__all__ = ["flexible_joint"]


def _joint_link(xb, x3, p, m):
    # link: I q1'' = -MgL sin q1 - k (q1 - q2)
    return (-p["MgL"] * m.sin(xb[0]) - p["k"] * (xb[0] - x3)) / p["I"]


def _joint_motor(xb, u, p):
    # motor: J q2'' = k (q1 - q2) + u
    return (p["k"] * (xb[0] - xb[2]) + u) / p["J"]


def flexible_joint(*, MgL: float = 5.0, I: float = 1.0,  # noqa: E741
                   J: float = 1.0, k: float = 40.0,
                   name: str = "plant") -> PureFeedbackPlant:
    """Single-link robot with a flexible joint (Spong, 1987).

    ``x = (q1, q1', q2, q2')``, link angle and speed, motor angle and
    speed: ``x1' = x2``, ``x2' = (-MgL sin x1 - k (x1 - x3)) / I``,
    ``x3' = x4``, ``x4' = (k (x1 - x3) + u) / J``, ``y = x1``. A
    strict-feedback plant whose hidden gains are 1, ``k / I``, 1 and
    ``1 / J``: with the defaults, step 2's is 40 and the others 1. No
    scenario here was tuned on it.

    Parameters
    ----------
    MgL : float
        Gravity torque of the link (N m), >= 0.
    I, J : float
        Link and motor inertias (kg m^2), > 0.
    k : float
        Joint stiffness (N m/rad), > 0.
    name : str
        Block name.

    Returns
    -------
    PureFeedbackPlant
    """
    params = {"MgL": _checks.positive("MgL", MgL, allow_zero=True),
              "I": _checks.positive("I", I), "J": _checks.positive("J", J),
              "k": _checks.positive("k", k)}
    return pure_feedback([lambda xb, x2: x2, _joint_link,
                          lambda xb, x4: x4, _joint_motor],
                         params=params, name=name, key="flexible-joint")
